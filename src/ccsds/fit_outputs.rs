//! The CCSDS outputs of a fit (docs/ccsds.md): the fitted trajectory as an OEM
//! (`--oem`) and the impact prediction as an RDM (`--rdm`). The writers of
//! `oem.rs` and `rdm.rs` take plain values; the one place that takes them out of a
//! fit's result is [`fit_values`].

use std::path::{Path, PathBuf};

use hifitime::{Epoch, TimeScale};
use nalgebra::Matrix6;

use super::oem::{self, EcefState, OemWriteOptions};
use super::rdm::{self, RdmInputs};
use super::{self as msg, Encoding};
use crate::error::Error;
use crate::fit::report::FitReport;
use crate::fit::FitResult;
use crate::geodesy;
use crate::io::write_atomically;
use crate::model::state::{core_of, CORE_DIM};
use crate::track::Track;

/// What to write of a fit as CCSDS messages, and what they say of it.
#[derive(Clone, Debug, PartialEq)]
pub struct CcsdsOutputs {
    /// Write the fitted trajectory as an OEM here (502.0-B-3, ITRF, UTC; 1-s grid,
    /// covariance at the first epoch); XML if the name ends in .xml (`--oem`).
    pub oem: Option<PathBuf>,
    /// Write the impact prediction as an RDM here (508.1-B-1; needs the impact
    /// prediction); XML if the name ends in .xml (`--rdm`).
    pub rdm: Option<PathBuf>,
    /// UTC of t_s = 0 for a track given in t_s only (`--epoch`).
    pub epoch: Option<String>,
    /// `REF_FRAME` of the OEM: None for ITRF, or an inertial frame (`--oem-frame`).
    pub oem_frame: Option<crate::earth_orientation::Inertial>,
    /// OBJECT_NAME of the OEM and RDM.
    pub object_name: String,
    /// OBJECT_ID of the OEM and INTERNATIONAL_DESIGNATOR of the RDM.
    pub object_id: String,
    /// ORIGINATOR of the messages written.
    pub originator: String,
    /// CREATION_DATE of the messages (UTC); None: now.
    pub creation: Option<Epoch>,
}

impl Default for CcsdsOutputs {
    fn default() -> Self {
        CcsdsOutputs {
            oem: None,
            rdm: None,
            epoch: None,
            oem_frame: None,
            object_name: "REENTRY VEHICLE".into(),
            object_id: "UNKNOWN".into(),
            originator: "REENTRY-FIT".into(),
            creation: None,
        }
    }
}

impl CcsdsOutputs {
    /// Whether any message is to be written.
    pub fn any(&self) -> bool {
        self.oem.is_some() || self.rdm.is_some()
    }
}

/// CREATION_DATE from a `SOURCE_DATE_EPOCH` value (Unix seconds, so that a run
/// can be reproduced byte for byte): the front ends read the variable and pass
/// it here; None (unset or not a number) is now.
pub fn creation_date(source_date_epoch: Option<&str>) -> Epoch {
    source_date_epoch
        .and_then(|s| s.trim().parse::<f64>().ok())
        .map(|s| Epoch::from_unix_seconds(s.floor()).to_time_scale(TimeScale::UTC))
        .unwrap_or_else(now)
}

/// The current time (UTC), to the second.
fn now() -> Epoch {
    let unix_s = std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0.0, |d| d.as_secs() as f64);
    Epoch::from_unix_seconds(unix_s).to_time_scale(TimeScale::UTC)
}

/// KVN, or XML for a name ending in `.xml`.
pub fn encoding_for(path: &Path) -> Encoding {
    if path
        .extension()
        .is_some_and(|e| e.eq_ignore_ascii_case("xml"))
    {
        Encoding::Xml
    } else {
        Encoding::Kvn
    }
}

/// The UTC epoch of t_s = 0 for the outputs: the track's, or `--epoch`.
fn output_epoch(a: &CcsdsOutputs, epoch_utc: Option<&str>) -> Result<Option<Epoch>, Error> {
    match (epoch_utc, &a.epoch) {
        (Some(_), Some(_)) => Err(Error::Usage(
            "--epoch: the track gives its own UTC times".into(),
        )),
        (Some(e), None) => msg::epoch_from_track(e).map(Some).map_err(Error::Usage),
        (None, Some(e)) => {
            let text =
                crate::track::parse_utc(e).map_err(|m| Error::Usage(format!("--epoch: {m}")))?;
            msg::epoch_from_track(&text).map(Some).map_err(Error::Usage)
        }
        (None, None) => Ok(None),
    }
}

/// Longest `--object-name`, `--object-id`, `--originator` (characters): with the
/// longest keyword the writers pad to, a line stays within 254.
const MAX_NAME_CHARS: usize = 200;

/// Refuses, before the fit runs, CCSDS output options that cannot act.
pub fn check(a: &CcsdsOutputs, track: &Track, predict_impact: bool) -> Result<(), Error> {
    if a.rdm.is_some() && !predict_impact {
        return Err(Error::Usage(
            "--rdm writes the impact prediction: give --predict-impact too".into(),
        ));
    }
    if a.epoch.is_some() && a.oem.is_none() && a.rdm.is_none() {
        return Err(Error::Usage(
            "--epoch sets the UTC of t_s = 0 for --oem and --rdm".into(),
        ));
    }
    // A KVN line is at most 254 characters (keyword, padding, " = ", value).
    for (option, value) in [
        ("--object-name", &a.object_name),
        ("--object-id", &a.object_id),
        ("--originator", &a.originator),
    ] {
        if value.chars().count() > MAX_NAME_CHARS {
            return Err(Error::Usage(format!(
                "{option}: {} characters; a CCSDS KVN line holds at most {} (keep it within {MAX_NAME_CHARS})",
                value.chars().count(),
                super::MAX_KVN_LINE
            )));
        }
    }
    let e = output_epoch(a, track.epoch_utc.as_deref())?;
    if e.is_none() && (a.oem.is_some() || a.rdm.is_some()) {
        return Err(Error::Usage(
            "--oem and --rdm need calendar times: the track gives t_s only; give --epoch UTC (the UTC of t_s = 0)".into(),
        ));
    }
    Ok(())
}

/// What the OEM and RDM writers take from a fit: plain values.
struct FitValues {
    /// The fitted flight on the 1-s grid of fit.csv (t_s of the track).
    states: Vec<EcefState>,
    /// Covariance of the first state in ITRF (None if a state driver is unbounded).
    cov_first: Option<Matrix6<f64>>,
    /// State and covariance at the last track point.
    last: EcefState,
    cov_last: Option<Matrix6<f64>>,
}

/// Takes the fitted trajectory and the state covariances out of `res` (the one place
/// that knows `FitResult`'s fields).
fn fit_values(res: &FitResult, t_last: f64) -> Result<FitValues, Error> {
    let r = res.propagator.earth.radius_km;
    let traj = res.trajectory()?;
    let x6 = core_of;
    let states: Vec<EcefState> = traj
        .sample(1.0)
        .iter()
        .map(|s| {
            let (p, v) = oem::ecef_of_state(&x6(&s.state), r);
            EcefState {
                t_s: s.t_s,
                p_km: p,
                v_km_s: v,
            }
        })
        .collect();
    // The six states and their covariance at time t (FitResult::state_covariance_at),
    // the covariance carried to ITRF by the exact Jacobian.
    let cov_state_at = |t: f64| -> Option<([f64; CORE_DIM], Matrix6<f64>)> {
        let (x, c6) = res.state_covariance_at(t)?;
        let j = oem::ecef_jacobian(&x, r);
        Some((x, j * c6 * j.transpose()))
    };
    let (_, first) = cov_state_at(res.params.t0_s).unzip();
    let (x_last, last) = cov_state_at(t_last).unzip();
    let x_last = x_last.unwrap_or_else(|| x6(&traj.state_at(t_last)));
    let (p, v) = oem::ecef_of_state(&x_last, r);
    let finite = |m: Option<Matrix6<f64>>| m.filter(|m| m.iter().all(|v| v.is_finite()));
    Ok(FitValues {
        states,
        cov_first: finite(first),
        last: EcefState {
            t_s: t_last,
            p_km: p,
            v_km_s: v,
        },
        cov_last: finite(last),
    })
}

/// Writes the fit's `--oem` and `--rdm` outputs.
pub fn write(
    a: &CcsdsOutputs,
    track: &Track,
    res: &FitResult,
    report: &FitReport,
) -> Result<(), Error> {
    if a.oem.is_none() && a.rdm.is_none() {
        return Ok(());
    }
    let epoch0 = output_epoch(a, track.epoch_utc.as_deref())?
        .ok_or_else(|| Error::Usage("--oem and --rdm need calendar times: the track gives t_s only; give --epoch UTC (the UTC of t_s = 0)".into()))?;
    let creation = a.creation.unwrap_or_else(now);
    let t_last = track.span_s().1;
    let v = fit_values(res, t_last)?;
    let models = format!(
        "models: 3-DOF point mass over a sphere of {} km, gravity {}, atmosphere {}, rotation {} rad/s, altitude datum {}; {}; piecewise-constant L/D and CD fitted by weighted least squares (reentry-fit {})",
        report.model.earth_radius_km,
        report.model.gravity,
        report.model.atmosphere,
        report.model.rotation_rad_s,
        report.model.altitude_datum,
        if report.atmosphere.correction {
            "the air's density corrected by a smooth fitted factor of altitude"
        } else {
            "no density correction"
        },
        env!("CARGO_PKG_VERSION")
    );
    if let Some(path) = &a.oem {
        write_oem_output(a, track, &v, (epoch0, creation), &models, path)?;
    }
    if let Some(path) = &a.rdm {
        write_rdm_output(a, track, res, report, &v, (epoch0, creation), models, path)?;
    }
    Ok(())
}

/// `--oem`: the fitted trajectory on the 1-s grid, with the initial state's
/// covariance.
fn write_oem_output(
    a: &CcsdsOutputs,
    track: &Track,
    v: &FitValues,
    (epoch0, creation): (Epoch, Epoch),
    models: &str,
    path: &std::path::Path,
) -> Result<(), Error> {
    let cov = v.cov_first.as_ref().map(|m| {
        (
            m,
            vec!["covariance of the fitted initial state (v, gamma, psi, h, lat, lon drivers) through the exact Jacobian of the sphere-to-ITRF conversion".to_string()],
        )
    });
    let mut comments = vec![
        format!(
            "fitted trajectory of {} on a 1-s grid",
            track.source.display()
        ),
        models.to_string(),
    ];
    if v.cov_first.is_none() {
        comments
            .push("no covariance: an initial-state driver is not determined by the data".into());
    }
    let o = OemWriteOptions {
        object_name: a.object_name.clone(),
        object_id: a.object_id.clone(),
        originator: a.originator.clone(),
        creation,
        comments,
        encoding: encoding_for(path),
        frame: a.oem_frame,
    };
    write_atomically(path, |w| oem::write_oem(epoch0, &v.states, cov, &o, w))?;
    Ok(())
}

/// `--rdm`: the re-entry prediction (impact epoch, point, ellipse, window), the
/// ballistic coefficient, and the state and covariance at the last track point.
#[allow(clippy::too_many_arguments)]
fn write_rdm_output(
    a: &CcsdsOutputs,
    track: &Track,
    res: &FitResult,
    report: &FitReport,
    v: &FitValues,
    (epoch0, creation): (Epoch, Epoch),
    models: String,
    path: &std::path::Path,
) -> Result<(), Error> {
    let (t_first, t_last) = track.span_s();
    let Some(p) = report.impact.as_ref() else {
        return Err(Error::Fit(format!(
            "--rdm: no impact prediction ({})",
            report.impact_error.as_deref().unwrap_or("none was made")
        )));
    };
    let mc = p.monte_carlo.as_ref();
    let spread = mc.unwrap_or(&p.linearized);
    let r = res.propagator.earth.radius_km;
    // The impact point in ITRF, then WGS-84 geodetic.
    let lat0 = p.lat_deg.to_radians();
    let (sl, cl) = lat0.sin_cos();
    let h_ground = -res.propagator.earth.air_altitude_km(0.0, sl, cl).0;
    let to_geodetic = |lat_deg: f64, lon_deg: f64| {
        let (s, c) = lat_deg.to_radians().sin_cos();
        let h = -res.propagator.earth.air_altitude_km(0.0, s, c).0;
        let q = geodesy::spherical_to_ecef_km(lat_deg.to_radians(), lon_deg.to_radians(), h, r);
        let (la, lo, al) = geodesy::ecef_to_wgs84(q);
        (
            la.to_degrees(),
            geodesy::wrap_angle_rad(lo).to_degrees(),
            al,
        )
    };
    let (lat_gd, lon_gd, alt_km) = {
        let q = geodesy::spherical_to_ecef_km(lat0, p.lon_deg.to_radians(), h_ground, r);
        let (la, lo, al) = geodesy::ecef_to_wgs84(q);
        (
            la.to_degrees(),
            geodesy::wrap_angle_rad(lo).to_degrees(),
            al,
        )
    };
    // Ends of the 95 % ellipse's major axis, uprange first by the last heading.
    let el = &spread.ellipse_95;
    let az = el.major_axis_azimuth_deg.to_radians();
    let heading = {
        let rows = geodesy::enu_rows(lat0, p.lon_deg.to_radians());
        let vv = v.last.v_km_s;
        let ve: f64 = (0..3).map(|i| rows[0][i] * vv[i]).sum();
        let vn: f64 = (0..3).map(|i| rows[1][i] * vv[i]).sum();
        ve.atan2(vn)
    };
    let sign = if (az - heading).cos() >= 0.0 {
        1.0
    } else {
        -1.0
    };
    let (cn, ce) = (spread.mean_north_km, spread.mean_east_km);
    let end = |s: f64| {
        let (la, lo) = crate::fit::impact::point_at_offset(
            p.lat_deg,
            p.lon_deg,
            cn + s * el.semi_major_km * az.cos(),
            ce + s * el.semi_major_km * az.sin(),
            r,
        );
        to_geodetic(la, lo)
    };
    let (a0, a1) = (end(-sign), end(sign));
    let last_seg = report.segments.last().expect("a fit has a segment");
    let kept = track.points.len() - res.residuals.edited.len();
    let mut impact_comments = vec![
        format!("assumption: {}", p.assumption),
        format!(
            "95 % ellipse ({}): semi-axes {} km x {} km, major axis at azimuth {} deg; the impact window is nominal + mean +/- 1.96 sigma of the impact time",
            if mc.is_some() { format!("Monte-Carlo, {} draws, seed {}", p.samples, p.seed) } else { "linearized".to_string() },
            el.semi_major_km,
            el.semi_minor_km,
            el.major_axis_azimuth_deg
        ),
    ];
    let alt_m = alt_km * 1000.0;
    if !(-430.5..=8848.0).contains(&alt_m) {
        impact_comments.push(format!(
            "the fit's ground is the model sphere, {} m from the WGS-84 ellipsoid here: NOMINAL_IMPACT_ALT is left out (use --geodetic wgs84 for an impact on the ellipsoid); latitudes are geodetic, of the impact's Earth-fixed point",
            alt_m
        ));
    }
    let inputs = RdmInputs {
        object_name: a.object_name.clone(),
        international_designator: a.object_id.clone(),
        originator: a.originator.clone(),
        message_id: format!(
            "{}-{}",
            a.originator,
            msg::format_epoch(creation, TimeScale::UTC)
                .replace(['-', ':'], "")
                .split('.')
                .next()
                .unwrap_or("")
        ),
        creation,
        epoch_tzero: msg::epoch_plus(epoch0, t_last),
        impact_epoch: msg::epoch_plus(epoch0, p.t_s),
        impact_sigma_t_s: spread.sigma_t_s,
        impact_mean_t_s: spread.mean_t_s,
        impact_lat_deg: lat_gd,
        impact_lon_deg: lon_gd,
        impact_alt_m: alt_m,
        ellipse_ends_deg: [(a0.0, a0.1), (a1.0, a1.1)],
        cross_track_km: 2.0 * el.semi_minor_km,
        stochastic: mc.is_some(),
        state: v.last,
        covariance: v.cov_last,
        ballistic_kg_m2: (
            last_seg.segment.ballistic_coefficient_kg_m2,
            last_seg.sigma.ballistic_coefficient_kg_m2,
        ),
        gravity_model: report.model.gravity.clone(),
        atmospheric_model: report.model.atmosphere.clone(),
        obs_span: (
            msg::epoch_plus(epoch0, t_first),
            msg::epoch_plus(epoch0, t_last),
        ),
        obs: (track.points.len() as u32, kept as u32),
        weighted_rms: res.chi2_reduced().sqrt(),
        comments: vec![
            format!(
                "re-entry prediction from a fit of {}",
                track.source.display()
            ),
            format!("assumption: {}", p.assumption),
            models,
        ],
        impact_comments,
    };
    write_atomically(path, |w| rdm::write_rdm(&inputs, encoding_for(path), w))?;
    Ok(())
}
