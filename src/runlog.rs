//! What a run logs to MCAP (issue 4): the observed track, the fitted trajectory and
//! states, the residuals, the maneuvers, the run's messages, its metadata and its
//! report and solver iterations. Functions here only turn values into messages;
//! [`crate::io::mcap_log`] writes them.

use std::collections::BTreeMap;
use std::path::Path;

use serde_json::{json, Value};
use sha2::{Digest, Sha256};

use crate::error::Error;
use crate::fit::report::FitReport;
use crate::fit::FitResult;
use crate::io::mcap_log::{numeric_schema, stamp, McapLog, LOCATION_FIX_SCHEMA, LOG_SCHEMA};
use crate::io::trajectory_csv::COLUMNS as STATE_COLUMNS;
use crate::model::state::idx;
use crate::track::Track;
use crate::trajectory::Trajectory;

/// Topic of the observed track.
pub const OBSERVED: &str = "/track/observed";
/// Topic of a radar track's measurements (one `reentry.RadarMeasurement` per point,
/// at the same log time as its implied position on `/track/observed`).
pub const RADAR: &str = "/track/radar";
/// Fields of a `reentry.RadarMeasurement` (degrees, km, km/s; a range-rate field
/// is null when the point has no range rate, a sigma null when it is unbounded).
pub const RADAR_FIELDS: [&str; 11] = [
    "site_lat_deg",
    "site_lon_deg",
    "site_alt_km",
    "range_km",
    "az_deg",
    "el_deg",
    "range_rate_km_s",
    "sigma_range_km",
    "sigma_az_deg",
    "sigma_el_deg",
    "sigma_range_rate_km_s",
];
/// Topic of the run's messages.
pub const LOG: &str = "/log";
/// Topic of the detected maneuvers.
pub const MANEUVERS: &str = "/maneuvers";
/// Topic of the predicted impact (one `reentry.Impact` at the impact time).
pub const IMPACT: &str = "/impact";
/// Topic of the residuals.
pub const RESIDUALS: &str = "/fit/residuals";
/// Schema of the residual messages.
/// Schema of the residual messages: every field a position or a radar track's
/// residuals may carry (each message has those of `residuals_csv::columns`).
pub const RESIDUAL_FIELDS: [&str; 12] = crate::io::residuals_csv::ALL_COLUMNS;

/// Severity of a `/log` message (foxglove.Log levels).
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Level {
    /// 2.
    Info,
    /// 3.
    Warning,
}

/// The `reentry.run` metadata: version, command line, input file and its SHA-256.
pub fn run_metadata(input: Option<&Path>, settings: &[(&str, String)]) -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    m.insert("tool".into(), "reentry-fit".into());
    m.insert("version".into(), env!("CARGO_PKG_VERSION").into());
    m.insert(
        "command_line".into(),
        std::env::args().collect::<Vec<_>>().join(" "),
    );
    if let Some(p) = input {
        m.insert("input_file".into(), p.display().to_string());
        if let Ok(bytes) = std::fs::read(p) {
            let digest = Sha256::digest(&bytes);
            m.insert(
                "input_sha256".into(),
                digest.iter().map(|b| format!("{b:02x}")).collect(),
            );
        }
    }
    for (k, v) in settings {
        m.insert((*k).to_string(), v.clone());
    }
    m
}

/// Declares the standard channels this crate writes.
pub fn declare(
    log: &mut McapLog,
    prefix: &str,
    with_track: bool,
    with_fit: bool,
) -> Result<(), Error> {
    if with_track {
        log.channel(OBSERVED, "foxglove.LocationFix", LOCATION_FIX_SCHEMA)?;
    }
    log.channel(
        &format!("{prefix}/trajectory"),
        "foxglove.LocationFix",
        LOCATION_FIX_SCHEMA,
    )?;
    log.channel(
        &format!("{prefix}/state"),
        "reentry.State",
        &numeric_schema("reentry.State", &STATE_COLUMNS),
    )?;
    if with_fit {
        log.channel(
            RESIDUALS,
            "reentry.Residual",
            &numeric_schema("reentry.Residual", &RESIDUAL_FIELDS),
        )?;
        log.channel(MANEUVERS, "reentry.Maneuver", &json!({"title": "reentry.Maneuver", "type": "object", "description": "A detected maneuver: the fields of the report's maneuvers[] entries"}).to_string())?;
    }
    log.channel(LOG, "foxglove.Log", LOG_SCHEMA)?;
    Ok(())
}

/// One `foxglove.LocationFix` per observed point, log time = observation time;
/// the covariance is the point's sigmas (ENU, m²) when it has them. A radar track
/// also gets its measurements on [`RADAR`], so that a refit of the log fits them
/// and not the positions they imply.
pub fn log_track(log: &mut McapLog, track: &Track) -> Result<(), Error> {
    if track.is_radar() {
        log.channel(
            RADAR,
            "reentry.RadarMeasurement",
            &numeric_schema("reentry.RadarMeasurement", &RADAR_FIELDS),
        )?;
    }
    for o in &track.points {
        if let Some(r) = &o.radar {
            let finite = |x: f64| if x.is_finite() { json!(x) } else { Value::Null };
            let [sr, sa, se, srr] = r.sigma;
            let values = [
                json!(r.site.lat_rad.to_degrees()),
                json!(r.site.lon_rad.to_degrees()),
                json!(r.site.alt_km),
                json!(r.range_km),
                json!(r.az_rad.to_degrees()),
                json!(r.el_rad.to_degrees()),
                r.range_rate_km_s.map_or(Value::Null, |x| json!(x)),
                finite(sr),
                finite(sa.to_degrees()),
                finite(se.to_degrees()),
                finite(srr),
            ];
            let msg: serde_json::Map<String, Value> = RADAR_FIELDS
                .iter()
                .map(|f| (*f).to_string())
                .zip(values)
                .collect();
            log.message(RADAR, o.t_s, &Value::Object(msg))?;
        }
        let (cov, kind) = match (o.sigma_h_km, o.sigma_v_km) {
            (Some(h), Some(v)) => {
                let (h2, v2) = ((h * 1e3).powi(2), (v * 1e3).powi(2));
                (vec![h2, 0.0, 0.0, 0.0, h2, 0.0, 0.0, 0.0, v2], 2)
            }
            _ => (vec![0.0; 9], 0),
        };
        log.message(
            OBSERVED,
            o.t_s,
            &json!({
                "timestamp": stamp(o.t_s),
                "frame_id": "sphere",
                "latitude": o.lat_rad.to_degrees(),
                "longitude": o.lon_rad.to_degrees(),
                "altitude": o.alt_km * 1e3,
                "position_covariance": cov,
                "position_covariance_type": kind,
            }),
        )?;
    }
    Ok(())
}

/// The trajectory on a `step_s` grid: `PREFIX/trajectory` (LocationFix with
/// velocity) and `PREFIX/state` (every trajectory column).
pub fn log_trajectory(
    log: &mut McapLog,
    prefix: &str,
    traj: &Trajectory,
    step_s: f64,
) -> Result<(), Error> {
    let (topic_fix, topic_state) = (format!("{prefix}/trajectory"), format!("{prefix}/state"));
    for s in traj.sample(step_s) {
        let y = &s.state;
        let (sg, cg) = y[idx::GAMMA].sin_cos();
        let (sp, cp) = y[idx::PSI].sin_cos();
        let v = y[idx::V] * 1e3;
        log.message(
            &topic_fix,
            s.t_s,
            &json!({
                "timestamp": stamp(s.t_s),
                "frame_id": "sphere",
                "latitude": y[idx::LAT].to_degrees(),
                "longitude": y[idx::LON].to_degrees(),
                "altitude": y[idx::H] * 1e3,
                "position_covariance": vec![0.0; 9],
                "position_covariance_type": 0,
                "velocity_enu_m_s": [v * cg * sp, v * cg * cp, v * sg],
            }),
        )?;
        let vals = crate::io::trajectory_csv::row(traj, &s);
        let obj: serde_json::Map<String, Value> = STATE_COLUMNS
            .iter()
            .zip(vals)
            .map(|(k, v)| ((*k).to_string(), json!(v)))
            .collect();
        log.message(&topic_state, s.t_s, &Value::Object(obj))?;
    }
    Ok(())
}

/// One `reentry.Residual` per observation.
pub fn log_residuals(log: &mut McapLog, track: &Track, res: &FitResult) -> Result<(), Error> {
    let names = crate::io::residuals_csv::columns(track);
    for row in crate::io::residuals_csv::rows(track, res) {
        let obj: serde_json::Map<String, Value> = names
            .iter()
            .zip(&row)
            .map(|(k, v)| ((*k).to_string(), json!(v)))
            .collect();
        log.message(RESIDUALS, row[0], &Value::Object(obj))?;
    }
    Ok(())
}

/// One `reentry.Maneuver` per detection, at its time.
pub fn log_maneuvers(log: &mut McapLog, report: &FitReport) -> Result<(), Error> {
    for m in &report.maneuvers {
        log.message(
            MANEUVERS,
            m.t_s,
            &serde_json::to_value(m).expect("report serializes"),
        )?;
    }
    Ok(())
}

/// A `/log` line at `t_s`.
pub fn log_line(log: &mut McapLog, t_s: f64, level: Level, message: &str) -> Result<(), Error> {
    log.message(
        LOG,
        t_s,
        &json!({
            "timestamp": stamp(t_s),
            "level": match level { Level::Info => 2, Level::Warning => 3 },
            "message": message,
            "name": "reentry-fit",
            "file": "",
            "line": 0,
        }),
    )
}

/// Everything a fit logs: track, fitted trajectory and states on the 1-s grid,
/// residuals, maneuvers, the summary lines, metadata, and the report and solver
/// iterations as attachments.
#[allow(clippy::too_many_arguments)]
pub fn write_fit_log(
    path: &Path,
    track: &Track,
    res: &FitResult,
    traj: &Trajectory,
    report: &FitReport,
    settings: &[(&str, String)],
) -> Result<(), Error> {
    let mut log = McapLog::create(path)?;
    declare(&mut log, "/fit", true, true)?;
    if let Some(imp) = &report.impact {
        log.channel(IMPACT, "reentry.Impact", &json!({"title": "reentry.Impact", "type": "object", "description": "The predicted impact: the report's impact object, and the 95 % ellipses as [lat_deg, lon_deg] outlines"}).to_string())?;
        let mut v = serde_json::to_value(imp).expect("impact serializes");
        let r = res.propagator.earth.radius_km;
        let outline = |s: &crate::fit::impact::ImpactSpread| -> Vec<[f64; 2]> {
            let (lat, lon) = crate::fit::impact::point_at_offset(
                imp.lat_deg,
                imp.lon_deg,
                s.mean_north_km,
                s.mean_east_km,
                r,
            );
            s.ellipse_95
                .outline(lat, lon, r, 72)
                .into_iter()
                .map(|(a, b)| [a, b])
                .collect()
        };
        v["ellipse_95_linearized_outline"] = json!(outline(&imp.linearized));
        if let Some(mc) = &imp.monte_carlo {
            v["ellipse_95_monte_carlo_outline"] = json!(outline(mc));
        }
        log.message(IMPACT, imp.t_s, &v)?;
    }
    log_track(&mut log, track)?;
    log_trajectory(&mut log, "/fit", traj, 1.0)?;
    log_residuals(&mut log, track, res)?;
    log_maneuvers(&mut log, report)?;
    let t_end = track.span_s().1;
    for line in report.summary().lines() {
        let level = if line.contains("WARNING") || line.contains("NOT CONVERGE") {
            Level::Warning
        } else {
            Level::Info
        };
        log_line(&mut log, t_end, level, line.trim())?;
    }
    for m in &report.maneuvers {
        log_line(
            &mut log,
            m.t_s,
            Level::Info,
            &format!(
                "maneuver at t = {:.3} ± {:.3} s: L/D {:.4} -> {:.4}",
                m.t_s, m.sigma_s, m.lift_to_drag_before, m.lift_to_drag_after
            ),
        )?;
    }
    log.metadata("reentry.run", run_metadata(Some(&track.source), settings))?;
    log.attachment(
        "report.json",
        "application/json",
        serde_json::to_vec_pretty(report).expect("report serializes"),
    )?;
    log.attachment(
        "solver_iterations.json",
        "application/json",
        serde_json::to_vec(&res.solver_log).expect("log serializes"),
    )?;
    log.finish()
}
