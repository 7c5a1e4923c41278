//! `reentry-fit synth SCENARIO.toml --dt S --sigma-km X --seed N [--t-start T]
//! [--t-end T] --out TRACK.csv`.

use std::path::PathBuf;

use clap::Args;
use reentry_fit::error::{Error, EXIT_OK};
use reentry_fit::io::write_atomically;
use reentry_fit::scenario::Scenario;
use reentry_fit::synth::{synthesize, synthesize_radar, truth, RadarSynth, SynthOptions};
use reentry_fit::track;
use reentry_fit::trajectory::Trajectory;

use super::{positive, HeadingArg};

#[derive(Debug, Args)]
pub struct SynthArgs {
    /// Scenario file (TOML).
    scenario: PathBuf,
    /// Sampling interval (s).
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    dt: f64,
    /// Gaussian noise on north, east and up (km, 1 sigma) of a position track.
    #[arg(long, value_name = "X", allow_negative_numbers = true)]
    sigma_km: Option<f64>,
    /// Make a radar track instead: range, azimuth, elevation (and range rate with
    /// --sigma-range-rate-km-s) from a site at LAT_DEG,LON_DEG,ALT_KM (WGS-84).
    /// Repeatable: each sample comes from the site that sees the vehicle highest.
    #[arg(long, value_name = "LAT,LON,ALT", allow_negative_numbers = true)]
    radar: Vec<String>,
    /// Radar range noise (km, 1 sigma; default 0.03).
    #[arg(long, value_name = "KM", allow_negative_numbers = true)]
    sigma_range_km: Option<f64>,
    /// Radar azimuth and elevation noise (deg, 1 sigma; default 0.02).
    #[arg(long, value_name = "DEG", allow_negative_numbers = true)]
    sigma_angle_deg: Option<f64>,
    /// Radar range-rate noise (km/s, 1 sigma); without it no range rate is made.
    #[arg(long, value_name = "KM_S")]
    sigma_range_rate_km_s: Option<f64>,
    /// Lowest elevation a radar tracks at (deg; default 1).
    #[arg(long, value_name = "DEG", allow_negative_numbers = true)]
    min_elevation_deg: Option<f64>,
    /// Write times as ISO-8601 UTC (`time_utc`), t = 0 at this epoch.
    #[arg(long, value_name = "UTC")]
    epoch: Option<String>,
    /// Seed of the noise (the same seed, the same track, on every machine).
    #[arg(long, value_name = "N", default_value_t = 1)]
    seed: u64,
    /// First sample time (s; default: the scenario's start).
    #[arg(long, value_name = "T", allow_negative_numbers = true)]
    t_start: Option<f64>,
    /// Last sample time at most (s; default: the ground).
    #[arg(long, value_name = "T", allow_negative_numbers = true)]
    t_end: Option<f64>,
    /// Override the scenario's heading-rate sign.
    #[arg(long, value_enum)]
    heading_rate: Option<HeadingArg>,
    /// The track file to write; the truth goes to the same name with .truth.json.
    #[arg(long, value_name = "TRACK.csv")]
    out: PathBuf,
    /// Also log the track and the true flight as MCAP (`/track/observed`, and
    /// `/track/radar` for a radar track, are then an input the fit reads like the CSV).
    #[arg(long, value_name = "FILE.mcap")]
    log: Option<PathBuf>,
    #[command(flatten)]
    ccsds: super::ccsds::CcsdsSynthArgs,
}

/// The radar settings of `--radar` and its options (defaults: 30 m, 0.02 deg, no
/// range rate, 1 deg elevation), or None for a position track.
fn radar_settings(a: &SynthArgs) -> Result<Option<RadarSynth>, Error> {
    let radar_only = a.sigma_range_km.is_some()
        || a.sigma_angle_deg.is_some()
        || a.sigma_range_rate_km_s.is_some()
        || a.min_elevation_deg.is_some();
    if a.radar.is_empty() {
        if radar_only {
            return Err(Error::Usage(
                "--sigma-range-km, --sigma-angle-deg, --sigma-range-rate-km-s and --min-elevation-deg make a radar track: give --radar LAT,LON,ALT too".into(),
            ));
        }
        return Ok(None);
    }
    if a.sigma_km.is_some() {
        return Err(Error::Usage(
            "--sigma-km is the noise of a position track; a radar track takes --sigma-range-km, --sigma-angle-deg and --sigma-range-rate-km-s".into(),
        ));
    }
    let min_elevation_deg = a.min_elevation_deg.unwrap_or(1.0);
    if !(-90.0..90.0).contains(&min_elevation_deg) {
        return Err(Error::Usage(format!(
            "--min-elevation-deg {min_elevation_deg}: must lie in [-90, 90)"
        )));
    }
    let sites = a
        .radar
        .iter()
        .map(|s| super::parse_site("--radar", s))
        .collect::<Result<Vec<_>, _>>()?;
    let rr = a
        .sigma_range_rate_km_s
        .map(|s| positive("--sigma-range-rate-km-s", s))
        .transpose()?;
    let angle_rad = positive("--sigma-angle-deg", a.sigma_angle_deg.unwrap_or(0.02))?.to_radians();
    Ok(Some(RadarSynth {
        sites,
        sigma: [
            positive("--sigma-range-km", a.sigma_range_km.unwrap_or(0.03))?,
            angle_rad,
            angle_rad,
            rr.unwrap_or(f64::INFINITY),
        ],
        range_rate: rr.is_some(),
        min_elevation_rad: min_elevation_deg.to_radians(),
    }))
}

/// The comment lines of the track file: what it was made from, and how its UTC
/// times relate to the scenario's.
fn comments(
    a: &SynthArgs,
    scenario: &Scenario,
    file: &str,
    o: &SynthOptions,
    radar: Option<&RadarSynth>,
    track: &track::Track,
) -> Vec<String> {
    let noise = match radar {
        None => format!("sigma {} km on north/east/up", o.sigma_km),
        Some(r) => format!(
            "radar from {} site(s), sigma {} km in range, {} deg in angles{}",
            r.sites.len(),
            a.sigma_range_km.unwrap_or(0.03),
            a.sigma_angle_deg.unwrap_or(0.02),
            a.sigma_range_rate_km_s
                .map_or(String::new(), |s| format!(", {s} km/s in range rate"))
        ),
    };
    let mut comments = vec![
        format!(
            "synthetic track: {} ({file}), every {} s, {noise}, seed {}",
            scenario.name, o.dt_s, o.seed
        ),
        "made by: reentry-fit synth (truth in the .truth.json file beside this one)".to_string(),
    ];
    if let Some(e) = &track.epoch_utc {
        let t_first = track.points.first().map_or(0.0, |p| p.t_s);
        comments.push(format!(
            "time_utc = {e} + t_s of the scenario; a reader counts t from the first row, {t_first} s after that epoch (the truth file's times are the scenario's t_s)"
        ));
    }
    comments
}

/// The MCAP log of a synthetic track: the track, the true flight, the comments,
/// the run's metadata and the truth as an attachment.
fn write_log(
    a: &SynthArgs,
    path: &std::path::Path,
    track: &track::Track,
    traj: &Trajectory,
    truth: &reentry_fit::synth::Truth,
    o: &SynthOptions,
    comments: &[String],
) -> Result<(), Error> {
    use reentry_fit::io::mcap_log::McapLog;
    use reentry_fit::runlog;
    let mut l = McapLog::create(path)?;
    runlog::declare(&mut l, "/truth", true, false)?;
    let track = reentry_fit::track::Track {
        source: a.out.clone(),
        ..track.clone()
    };
    runlog::log_track(&mut l, &track)?;
    runlog::log_trajectory(&mut l, "/truth", traj, 1.0)?;
    for c in comments {
        runlog::log_line(&mut l, track.span_s().0, runlog::Level::Info, c)?;
    }
    l.metadata(
        "reentry.run",
        runlog::run_metadata(
            Some(&std::env::args().collect::<Vec<_>>().join(" ")),
            Some(&a.scenario),
            &[
                ("dt_s", o.dt_s.to_string()),
                ("sigma_km", o.sigma_km.to_string()),
                ("seed", o.seed.to_string()),
            ],
        ),
    )?;
    l.attachment(
        "truth.json",
        "application/json",
        serde_json::to_vec_pretty(truth)
            .map_err(std::io::Error::other)
            .map_err(|source| Error::Output {
                path: path.to_path_buf(),
                source,
            })?,
    )?;
    l.finish()
}

pub fn run(a: &SynthArgs) -> Result<i32, Error> {
    let track = make(a)?;
    eprintln!(
        "{}: {} points from {} to {} s; truth in {}",
        a.out.display(),
        track.points.len(),
        track.span_s().0,
        track.span_s().1,
        a.out.with_extension("truth.json").display()
    );
    Ok(EXIT_OK)
}

/// What [`run`] does without printing (the Python bindings): makes and writes the
/// track, its truth and the other files asked for; the track.
pub fn make(a: &SynthArgs) -> Result<track::Track, Error> {
    if a.sigma_km.is_none() && a.radar.is_empty() {
        return Err(Error::Usage(
            "give the noise of a position track (--sigma-km X, km) or make a radar track (--radar LAT,LON,ALT with --sigma-range-km and --sigma-angle-deg)".into(),
        ));
    }
    let o = SynthOptions {
        dt_s: positive("--dt", a.dt)?,
        sigma_km: match a.sigma_km {
            Some(s) => positive("--sigma-km", s)?,
            None => 0.0,
        },
        seed: a.seed,
        t_start_s: a.t_start,
        t_end_s: a.t_end,
    };
    if let (Some(s), Some(e)) = (a.t_start, a.t_end) {
        if e <= s {
            return Err(Error::Usage(format!(
                "--t-end ({e}) must be after --t-start ({s})"
            )));
        }
    }
    super::ccsds::check_synth_args(&a.ccsds, !a.radar.is_empty(), a.epoch.is_some())?;
    let mut scenario = Scenario::load(&a.scenario)?;
    if let Some(h) = a.heading_rate {
        scenario.propagator.heading_rate = h.into();
    }
    let radar = radar_settings(a)?;
    let traj = scenario.fly()?;
    let span = a.t_end.unwrap_or(traj.t_end_s()).min(traj.t_end_s())
        - a.t_start.unwrap_or(traj.t_start_s()).max(traj.t_start_s());
    if span / o.dt_s > reentry_fit::limits::MAX_OUTPUT_ROWS {
        return Err(Error::Usage(format!(
            "--dt {} would make more than 10 million points over {span} s",
            o.dt_s
        )));
    }
    let mut track = match &radar {
        None => synthesize(&traj, &o)?,
        Some(r) => synthesize_radar(&traj, &o, r)?,
    };
    if let Some(e) = &a.epoch {
        track.epoch_utc = Some(
            reentry_fit::track::parse_utc(e).map_err(|m| Error::Usage(format!("--epoch: {m}")))?,
        );
    }
    if track.points.len() < 2 {
        return Err(Error::Usage(match &radar {
            Some(r) => format!(
                "{} radar sample(s): no --radar site sees the vehicle above {} deg elevation long enough; place sites under the ground track (see docs/cli.md, synth)",
                track.points.len(),
                r.min_elevation_rad.to_degrees()
            ),
            None => format!(
                "the sampled span holds {} point(s): check --t-start/--t-end against the flight ({} to {} s)",
                track.points.len(),
                traj.t_start_s(),
                traj.t_end_s()
            ),
        }));
    }
    let file = a.scenario.display().to_string();
    let mut t = truth(&scenario.name, &file, &traj, &track, &o);
    t.roll_rate_deg_s = scenario.roll_rate_rad_s.map(f64::to_degrees);
    let comments = comments(a, &scenario, &file, &o, radar.as_ref(), &track);
    let truth_path = a.out.with_extension("truth.json");
    write_atomically(&a.out, |w| track::write_csv(&track, &comments, w))?;
    super::ccsds::write_synth_outputs(&a.ccsds, &track, &traj, &comments)?;
    write_atomically(&truth_path, |w| {
        serde_json::to_writer_pretty(&mut *w, &t).map_err(std::io::Error::other)?;
        writeln!(w)
    })?;
    if let Some(path) = &a.log {
        write_log(a, path, &track, &traj, &t, &o, &comments)?;
    }
    Ok(track)
}
