//! Synthetic tracks: a simulated flight sampled on a grid with Gaussian position
//! noise, and the truth it was made from.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use serde::Serialize;

use crate::error::Error;
use crate::geodesy::{self, Site};
use crate::limits::{self, PositionFix, RadarFix};
use crate::model::state::{core_of, idx};
use crate::track::{wrap_lon_rad, Geodetic, Observation, Track};
use crate::trajectory::Trajectory;
use crate::views::{SegmentView, StateView, TimedState};

/// How to sample and perturb.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SynthOptions {
    /// Sampling interval (s).
    pub dt_s: f64,
    /// 1-sigma noise on north, east and up (km).
    pub sigma_km: f64,
    /// Seed of the noise (ChaCha8): same seed, same track, on every machine.
    pub seed: u64,
    /// First sample time (default: the flight's start).
    pub t_start_s: Option<f64>,
    /// Last sample time at most (default: the flight's end).
    pub t_end_s: Option<f64>,
}

/// The first and last sample time of `o` within the flight.
fn sampled_span(traj: &Trajectory, o: &SynthOptions) -> (f64, f64) {
    let t0 = o
        .t_start_s
        .unwrap_or(traj.t_start_s())
        .max(traj.t_start_s());
    (t0, o.t_end_s.unwrap_or(traj.t_end_s()).min(traj.t_end_s()))
}

/// Samples `traj` at `t_start + i dt` up to `t_end` and adds independent Gaussian
/// errors of `sigma_km` on the local north, east and up axes (north and east turned
/// into latitude and longitude at the sample's radius).
///
/// Every sample is made by `limits::position`, as a reader makes it: a sample a
/// reader would refuse is an error.
pub fn synthesize(traj: &Trajectory, o: &SynthOptions) -> Result<Track, Error> {
    let (t0, t1) = sampled_span(traj, o);
    let mut rng = ChaCha8Rng::seed_from_u64(o.seed);
    let mut points = Vec::new();
    let mut i = 0usize;
    loop {
        let t = t0 + i as f64 * o.dt_s;
        if t > t1 + 1e-9 {
            break;
        }
        let t = t.min(t1);
        let y = traj.state_at(t);
        let r = traj.earth.radius_km + y[idx::H];
        let mut n = || -> f64 { StandardNormal.sample(&mut rng) };
        let (dn, de, du) = (o.sigma_km * n(), o.sigma_km * n(), o.sigma_km * n());
        let fix = PositionFix {
            t_s: t,
            lat_rad: y[idx::LAT] + dn / r,
            lon_rad: wrap_lon_rad(y[idx::LON] + de / (r * y[idx::LAT].cos())),
            alt_km: y[idx::H] + du,
            sigma_h_km: Some(o.sigma_km),
            sigma_v_km: Some(o.sigma_km),
            line: 0,
        };
        points.push(
            limits::position(fix, Geodetic::Sphere, traj.earth.radius_km)
                .map_err(|r| refused(t, r))?,
        );
        i += 1;
    }
    Ok(synthetic_track(traj, points))
}

/// A sample the readers would refuse: synth writes no track they cannot read.
fn refused(t_s: f64, r: limits::Refused) -> Error {
    Error::Usage(format!(
        "the sample at t = {t_s} s would be refused by a reader: {:?}: {}",
        r.quantity, r.why
    ))
}

/// A synthetic track of `points` that says what made it: the datum of its flight's
/// air and ground (the `# datum:` line `write_csv` writes; positions are written in
/// it) and the heading-rate sign it was flown with (the `# heading_rate:` line).
fn synthetic_track(traj: &Trajectory, points: Vec<Observation>) -> Track {
    Track {
        datum: Some(match traj.earth.altitude_datum {
            crate::model::AltitudeDatum::Sphere => Geodetic::Sphere,
            crate::model::AltitudeDatum::Wgs84 => Geodetic::Wgs84,
        }),
        heading_rate: Some(traj.heading_rate),
        ..Track::new("<synth>".into(), points)
    }
}

/// Radar sites and their noise, for [`synthesize_radar`].
#[derive(Clone, Debug, PartialEq)]
pub struct RadarSynth {
    /// The sites; each sample is taken by the one that sees the vehicle highest.
    pub sites: Vec<Site>,
    /// 1-sigma of range (km), azimuth (rad), elevation (rad), range rate (km/s).
    pub sigma: [f64; 4],
    /// Whether range rate is measured.
    pub range_rate: bool,
    /// Lowest elevation a site tracks at (rad); below it from every site, no sample.
    pub min_elevation_rad: f64,
}

/// Samples `traj` like [`synthesize`] but as radar measurements: range, azimuth,
/// elevation (and range rate) from the site that sees the vehicle highest, each
/// with independent Gaussian noise. Four normal draws per grid time whether or not
/// a site sees it, so one seed gives the same noise at the same times whatever the
/// sites.
///
/// Every sample is made by `limits::radar`, as a reader makes it: a sample a reader
/// would refuse is an error.
pub fn synthesize_radar(
    traj: &Trajectory,
    o: &SynthOptions,
    radar: &RadarSynth,
) -> Result<Track, Error> {
    let (t0, t1) = sampled_span(traj, o);
    let mut rng = ChaCha8Rng::seed_from_u64(o.seed);
    let radius = traj.earth.radius_km;
    let mut points = Vec::new();
    let mut i = 0usize;
    loop {
        let t = t0 + i as f64 * o.dt_s;
        i += 1;
        if t > t1 + 1e-9 {
            break;
        }
        let t = t.min(t1);
        let y = traj.state_at(t);
        let x = [
            y[idx::V],
            y[idx::GAMMA],
            y[idx::PSI],
            y[idx::H],
            y[idx::LAT],
            y[idx::LON],
        ];
        let noise: [f64; 4] = std::array::from_fn(|_| StandardNormal.sample(&mut rng));
        let best = radar
            .sites
            .iter()
            .map(|s| (s, geodesy::radar_predict(s, &x, radius)))
            .max_by(|a, b| a.1.el_rad.total_cmp(&b.1.el_rad));
        let Some((site, m)) = best else { break };
        if m.el_rad < radar.min_elevation_rad {
            continue;
        }
        let s = radar.sigma;
        let range_km = m.range_km + s[0] * noise[0];
        let az_rad = (m.az_rad + s[1] * noise[1]).rem_euclid(std::f64::consts::TAU);
        let el_rad = m.el_rad + s[2] * noise[2];
        // Noise cannot carry the elevation over the zenith (a reader refuses it).
        if el_rad.abs() > std::f64::consts::FRAC_PI_2 {
            continue;
        }
        let fix = RadarFix {
            t_s: t,
            site: *site,
            range_km,
            az_rad,
            el_rad,
            range_rate_km_s: radar
                .range_rate
                .then(|| m.range_rate_km_s + s[3] * noise[3]),
            sigma: if radar.range_rate {
                s
            } else {
                [s[0], s[1], s[2], f64::INFINITY]
            },
            line: 0,
        };
        points.push(limits::radar(fix, radius).map_err(|r| refused(t, r))?);
    }
    Ok(synthetic_track(traj, points))
}

/// What a synthetic track was made from (`TRACK.truth.json`).
#[derive(Clone, Debug, Serialize)]
pub struct Truth {
    /// Scenario name.
    pub scenario: String,
    /// Scenario file.
    pub scenario_file: String,
    /// "correct" or "thesis".
    pub heading_rate: String,
    /// m/S (kg/m²).
    pub mass_per_area_kg_m2: f64,
    /// Switch times inside the sampled span (s).
    pub switch_times_s: Vec<f64>,
    /// Segments flown inside the sampled span.
    pub segments: Vec<SegmentView>,
    /// True state at the first sample (altitude above the sphere).
    pub initial_state: TimedState,
    /// When the flight ended (s).
    pub flight_end_s: f64,
    /// Noise and sampling.
    pub sampling: TruthSampling,
    /// The vehicle's roll rate (deg/s) when its bank changes were rolls centred
    /// on the switch times (`model::roll`); absent when they were steps.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub roll_rate_deg_s: Option<f64>,
}

/// How the track was sampled.
#[derive(Clone, Debug, Serialize)]
pub struct TruthSampling {
    /// Interval (s).
    pub dt_s: f64,
    /// Noise per axis (km).
    pub sigma_km: f64,
    /// Seed.
    pub seed: u64,
    /// Number of points.
    pub points: usize,
}

/// The truth of `track`, made from `traj` with `o`.
pub fn truth(name: &str, file: &str, traj: &Trajectory, track: &Track, o: &SynthOptions) -> Truth {
    let (t0, t1) = track.span_s();
    let sch = &traj.schedule;
    let first = sch.segment_index(t0);
    let last = sch.segment_index(t1);
    let segments = (first..=last)
        .map(|j| {
            SegmentView::new(
                if j == first {
                    t0
                } else {
                    sch.switch_times_s[j - 1]
                },
                if j == last { t1 } else { sch.switch_times_s[j] },
                &sch.segments[j],
                traj.vehicle.mass_per_area_kg_m2,
            )
        })
        .collect();
    let y = traj.state_at(t0);
    Truth {
        scenario: name.to_string(),
        scenario_file: file.to_string(),
        heading_rate: match traj.heading_rate {
            crate::model::HeadingRate::Correct => "correct".into(),
            crate::model::HeadingRate::Thesis => "thesis".into(),
        },
        mass_per_area_kg_m2: traj.vehicle.mass_per_area_kg_m2,
        switch_times_s: sch.switch_times_s[first..last].to_vec(),
        segments,
        initial_state: TimedState {
            t_s: t0,
            state: StateView::of(&core_of(&y), y[idx::H]),
        },
        flight_end_s: traj.t_end_s(),
        sampling: TruthSampling {
            dt_s: o.dt_s,
            sigma_km: o.sigma_km,
            seed: o.seed,
            points: track.points.len(),
        },
        roll_rate_deg_s: None,
    }
}
