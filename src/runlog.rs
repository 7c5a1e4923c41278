//! What a run logs to MCAP (issue 4): the observed track, the fitted trajectory and
//! states, the residuals, the maneuvers, the predicted impact, the run's messages,
//! its metadata and its report and solver iterations. Functions here only turn
//! finished values into the typed messages of [`crate::messages`];
//! [`crate::io::mcap_log`] writes them.
//!
//! What is read of a fit (`FitResult`, `FitReport`) is read in
//! [`messages_from_fit`] and the three functions it calls (and, for the
//! attachments and the summary lines, in [`write_fit_log`]) only.

use std::collections::BTreeMap;
use std::path::Path;

use sha2::{Digest, Sha256};

use crate::error::Error;
use crate::fit::impact::ImpactPrediction;
use crate::fit::report::FitReport;
use crate::fit::report::ManeuverReport;
use crate::fit::FitResult;
use crate::io::mcap_log::McapLog;
use crate::messages::foxglove::{Color, LocationFix, Log, PositionCovarianceType, Time, Vector3};
use crate::messages::{
    finite, Channel, Message, RadarMeasurement, Residual, State, LOG, OBSERVED, RADAR, RESIDUALS,
};
use crate::model::state::idx;
use crate::track::{Observation, Track};
use crate::trajectory::Trajectory;

/// Severity of a `/log` message: Foxglove's log levels.
pub use crate::messages::foxglove::LogLevel as Level;

/// The colour of a flown trajectory's fixes (and of its line in the replay).
pub const TRAJECTORY_COLOR: Color = Color {
    r: 1.0,
    g: 0x88 as f64 / 255.0,
    b: 0.0,
    a: 1.0,
};

/// The detected maneuvers, each at its time: the report's own maneuvers.
pub const MANEUVERS: Channel<ManeuverReport> = Channel::new("/maneuvers");
/// The predicted impact, at the impact time: the report's prediction and its
/// ellipses' outlines.
pub const IMPACT: Channel<ImpactMessage> = Channel::new("/impact");

impl Message for ManeuverReport {
    const SCHEMA_NAME: &'static str = "reentry.Maneuver";
}

/// The predicted impact as the log has it: the report's `impact` (the same type,
/// the same fields) and its 95 % ellipses as [lat_deg, lon_deg] outlines.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
pub struct ImpactMessage {
    /// The prediction, field for field as the report gives it.
    #[serde(flatten)]
    pub prediction: ImpactPrediction,
    /// The linearized 95 % ellipse as [lat_deg, lon_deg] vertices (not closed).
    pub ellipse_95_linearized_outline: Vec<[f64; 2]>,
    /// The Monte-Carlo 95 % ellipse likewise; null without the draws (and absent in
    /// logs of an earlier version).
    #[serde(default)]
    pub ellipse_95_monte_carlo_outline: Option<Vec<[f64; 2]>>,
}

impl Message for ImpactMessage {
    const SCHEMA_NAME: &'static str = "reentry.Impact";
}

/// The `reentry.run` metadata: version, the command line when the run had one
/// (`command_line`, as the CLI was called), input file and its SHA-256, and
/// `settings` (the options).
pub fn run_metadata(
    command_line: Option<&str>,
    input: Option<&Path>,
    settings: &[(&str, String)],
) -> BTreeMap<String, String> {
    let mut m = BTreeMap::new();
    m.insert("tool".into(), "reentry-fit".into());
    m.insert("version".into(), env!("CARGO_PKG_VERSION").into());
    if let Some(c) = command_line {
        m.insert("command_line".into(), c.to_string());
    }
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

/// The options of a fit as the log's metadata records them: the solver, every
/// option of [`FitOptions`](crate::fit::FitOptions) (defaults filled in), the
/// models.
pub fn fit_settings(opts: &crate::fit::FitOptions) -> Vec<(&'static str, String)> {
    use crate::fit::JacobianMethod;
    let dc = &opts.density_correction;
    let mc = &opts.mach_correction;
    vec![
        (
            "solver",
            "Levenberg-Marquardt (argmin Executor)".to_string(),
        ),
        (
            "jacobian",
            match opts.jacobian {
                JacobianMethod::Variational => "variational equations",
                JacobianMethod::CentralDifference => "central differences",
            }
            .to_string(),
        ),
        ("rel_tol", opts.settings.tol.rel.to_string()),
        ("abs_tol", opts.settings.tol.abs.to_string()),
        ("false_alarm", opts.false_alarm.to_string()),
        ("max_maneuvers", opts.max_maneuvers.to_string()),
        ("mass_per_area_kg_m2", opts.mass_per_area_kg_m2.to_string()),
        (
            "sigma_km",
            opts.sigma_km
                .map_or("from the track".into(), |s| s.to_string()),
        ),
        (
            "heading_rate",
            match opts.heading {
                crate::model::HeadingRate::Correct => "correct",
                crate::model::HeadingRate::Thesis => "thesis",
            }
            .to_string(),
        ),
        (
            "bank",
            match opts.bank {
                crate::fit::BankFit::Zero => "zero",
                crate::fit::BankFit::Free => "free",
                crate::fit::BankFit::Auto => "auto",
            }
            .to_string(),
        ),
        (
            "roll_rate",
            match opts.roll_rate {
                crate::fit::RollRate::Step => "step".to_string(),
                crate::fit::RollRate::Free => "free".to_string(),
                crate::fit::RollRate::Known(deg_s) => format!("{deg_s} deg/s"),
            },
        ),
        ("max_iterations", opts.max_iterations.to_string()),
        ("fixed", format!("{:?}", opts.fixed)),
        ("known_switches_s", format!("{:?}", opts.known_switches_s)),
        (
            "max_integrations",
            opts.work_limit.max_integrations.to_string(),
        ),
        ("time_limit_s", opts.work_limit.time_limit_s.to_string()),
        ("atmosphere", opts.earth.atmosphere.describe()),
        ("earth", {
            let m = crate::fit::report::ModelReport::of(&opts.earth);
            format!(
                "sphere of {} km, gravity {}, rotation {} rad/s, altitude datum {}",
                m.earth_radius_km, m.gravity, m.rotation_rad_s, m.altitude_datum
            )
        }),
        (
            "density_correction",
            if dc.enabled {
                format!(
                    "on: prior sd {} in ln rho, correlation {} km, knots every {} km",
                    dc.sigma_ln.map_or_else(
                        || crate::fit::density_prior::default_sigma_ln(&opts.earth.atmosphere)
                            .to_string(),
                        |x| x.to_string()
                    ),
                    dc.correlation_km,
                    dc.knot_spacing_km
                )
            } else {
                "off".to_string()
            },
        ),
        (
            "mach_correction",
            if mc.enabled || mc.auto {
                format!(
                    "{}: prior sd {} in ln CD and ln L/D, correlation {} in ln Mach, knots every {}",
                    if mc.auto { "auto" } else { "on" },
                    mc.sigma_ln,
                    mc.correlation_ln_mach,
                    mc.knot_spacing_ln_mach
                )
            } else {
                "off".to_string()
            },
        ),
    ]
}

/// Declares the standard channels up front, so that a reader sees them even when
/// they stay empty: the observed track (`with_track`), `PREFIX/trajectory` and
/// `PREFIX/state`, the residuals and maneuvers (`with_fit`), and the log. (Writing
/// declares a channel too.)
pub fn declare(
    log: &mut McapLog,
    prefix: &str,
    with_track: bool,
    with_fit: bool,
) -> Result<(), Error> {
    if with_track {
        log.declare(&OBSERVED)?;
    }
    log.declare(&crate::messages::trajectory(prefix))?;
    log.declare(&crate::messages::state(prefix))?;
    if with_fit {
        log.declare(&RESIDUALS)?;
        log.declare(&MANEUVERS)?;
    }
    log.declare(&LOG)
}

/// A fix at `t_s` on the model sphere (frame `sphere`): degrees and metres, no
/// covariance.
fn fix(t_s: f64, lat_rad: f64, lon_rad: f64, alt_km: f64) -> LocationFix {
    LocationFix {
        timestamp: Time::from_seconds(t_s),
        frame_id: "sphere".into(),
        latitude: lat_rad.to_degrees(),
        longitude: lon_rad.to_degrees(),
        altitude: alt_km * 1e3,
        position_covariance: [0.0; 9],
        position_covariance_type: PositionCovarianceType::Unknown,
        heading: None,
        velocity: None,
        color: None,
        metadata: Vec::new(),
    }
}

/// The fix of an observation: its covariance is its sigmas (ENU, m², diagonal) when
/// it has them.
pub fn observed_fix(o: &Observation) -> LocationFix {
    let mut f = fix(o.t_s, o.lat_rad, o.lon_rad, o.alt_km);
    if let (Some(h), Some(v)) = (o.sigma_h_km, o.sigma_v_km) {
        let (h2, v2) = ((h * 1e3).powi(2), (v * 1e3).powi(2));
        f.position_covariance = [h2, 0.0, 0.0, 0.0, h2, 0.0, 0.0, 0.0, v2];
        f.position_covariance_type = PositionCovarianceType::DiagonalKnown;
    }
    f
}

/// The radar measurement of an observation, if it is one (a sigma that is not
/// finite is null: unbounded).
pub fn radar_measurement(o: &Observation) -> Option<RadarMeasurement> {
    let r = o.radar.as_ref()?;
    let [sr, sa, se, srr] = r.sigma;
    Some(RadarMeasurement {
        site_lat_deg: r.site.lat_rad.to_degrees(),
        site_lon_deg: r.site.lon_rad.to_degrees(),
        site_alt_km: r.site.alt_km,
        range_km: r.range_km.is_finite().then_some(r.range_km),
        az_deg: r.az_rad.to_degrees(),
        el_deg: r.el_rad.to_degrees(),
        range_rate_km_s: r.range_rate_km_s,
        sigma_range_km: finite(sr),
        sigma_az_deg: finite(sa.to_degrees()),
        sigma_el_deg: finite(se.to_degrees()),
        sigma_range_rate_km_s: r.range_rate_km_s.and(finite(srr)),
    })
}

/// One `foxglove.LocationFix` per observed point on [`OBSERVED`], log time =
/// observation time. A radar track also gets its measurements on [`RADAR`], so that
/// a refit of the log fits them and not the positions they imply.
pub fn log_track(log: &mut McapLog, track: &Track) -> Result<(), Error> {
    log_epoch(log, track)?;
    log_points(log, &track.points)
}

/// The track's UTC epoch, when it has one, as a
/// [`TRACK_EPOCH`](crate::io::mcap_log::TRACK_EPOCH) metadata record.
pub fn log_epoch(log: &mut McapLog, track: &Track) -> Result<(), Error> {
    match &track.epoch_utc {
        Some(e) => log.metadata(
            crate::io::mcap_log::TRACK_EPOCH,
            std::collections::BTreeMap::from([("epoch_utc".to_string(), e.clone())]),
        ),
        None => Ok(()),
    }
}

/// [`log_track`] of some points (a live log's, as they arrive).
pub fn log_points(log: &mut McapLog, points: &[Observation]) -> Result<(), Error> {
    for o in points {
        if let Some(m) = radar_measurement(o) {
            log.write(&RADAR, o.t_s, &m)?;
        }
        log.write(&OBSERVED, o.t_s, &observed_fix(o))?;
    }
    Ok(())
}

/// The trajectory on a `step_s` grid: `PREFIX/trajectory` (fixes with the
/// heading and the Earth-relative velocity, east/north/up in m/s, in Foxglove's own
/// optional fields) and `PREFIX/state` (every trajectory column).
pub fn log_trajectory(
    log: &mut McapLog,
    prefix: &str,
    traj: &Trajectory,
    step_s: f64,
) -> Result<(), Error> {
    let (fixes, states) = (
        crate::messages::trajectory(prefix),
        crate::messages::state(prefix),
    );
    for s in traj.sample(step_s) {
        let y = &s.state;
        let (sg, cg) = y[idx::GAMMA].sin_cos();
        let (sp, cp) = y[idx::PSI].sin_cos();
        let v_m_s = y[idx::V] * 1e3;
        let mut f = fix(s.t_s, y[idx::LAT], y[idx::LON], y[idx::H]);
        f.heading = Some(y[idx::PSI]);
        f.velocity = Some(Vector3 {
            x: v_m_s * cg * sp,
            y: v_m_s * cg * cp,
            z: v_m_s * sg,
        });
        f.color = Some(TRAJECTORY_COLOR);
        log.write(&fixes, s.t_s, &f)?;
        log.write(&states, s.t_s, &state_message(traj, &s))?;
    }
    Ok(())
}

/// The `reentry.State` of a sample: the trajectory CSV's row, field for column
/// (test `state_messages_carry_the_trajectory_columns`).
pub fn state_message(traj: &Trajectory, s: &crate::trajectory::Sample) -> State {
    let [t_s, v_km_s, gamma_rad, psi_deg, alt_km, s_km, n_km, e_km, lat_deg, lon_deg, q_pa, load_g, cl, cd, heat_w_m2, mach, bank_deg] =
        crate::io::trajectory_csv::row(traj, s);
    State {
        t_s,
        v_km_s,
        gamma_rad,
        psi_deg,
        alt_km,
        s_km,
        n_km,
        e_km,
        lat_deg,
        lon_deg,
        q_pa,
        load_g,
        cl,
        cd,
        heat_w_m2,
        mach,
        bank_deg,
    }
}

/// A `/log` line at `t_s`.
pub fn log_line(log: &mut McapLog, t_s: f64, level: Level, message: &str) -> Result<(), Error> {
    log.write(
        &LOG,
        t_s,
        &Log {
            timestamp: Time::from_seconds(t_s),
            level,
            message: message.to_string(),
            name: "reentry-fit".into(),
            file: String::new(),
            line: 0,
        },
    )
}

/// The messages of a fit: one residual per observation, the maneuvers (each with its
/// time) and the predicted impact.
#[derive(Clone, Debug, PartialEq)]
pub struct FitMessages {
    /// One per observation, in track order.
    pub residuals: Vec<Residual>,
    /// By time: the report's.
    pub maneuvers: Vec<ManeuverReport>,
    /// When the impact was predicted.
    pub impact: Option<ImpactMessage>,
    /// The fitted density factor on the 1-s grid (with the density correction).
    pub atmosphere: Vec<crate::messages::AirFactor>,
    /// The fitted aerodynamic factors on the 1-s grid (with the Mach correction).
    pub aerodynamics: Vec<crate::messages::AeroFactor>,
    /// The fitted bank on the 1-s grid (with the bank fitted).
    pub bank: Vec<crate::messages::Bank>,
}

/// The messages of a fit of `track`. Every read of the fit's result and report
/// that the log needs is here and in the four functions below.
pub fn messages_from_fit(track: &Track, res: &FitResult, report: &FitReport) -> FitMessages {
    FitMessages {
        residuals: residual_messages(track, res),
        maneuvers: report.maneuvers.clone(),
        impact: impact_message(report, res.propagator.earth.radius_km),
        atmosphere: air_messages(res),
        aerodynamics: aero_messages(res),
        bank: bank_messages(res, report),
    }
}

/// One `reentry.AeroFactor` per second of the fitted flight (none without the Mach
/// correction).
fn aero_messages(res: &FitResult) -> Vec<crate::messages::AeroFactor> {
    crate::fit::aero::flown_ln_mach(res, res.params.t0_s, res.run.t_end(), 1.0)
        .into_iter()
        .filter_map(|(t_s, u)| {
            let f = crate::fit::aero::factor_at(res, u.exp())?;
            let l = f.lift_to_drag_factor.ln();
            let s = f.sigma_ln_lift_to_drag;
            let bounded = s.is_finite();
            Some(crate::messages::AeroFactor {
                t_s,
                mach: f.mach,
                lift_to_drag_factor: finite(f.lift_to_drag_factor)?,
                lift_to_drag_lo_1sigma: bounded.then(|| finite((l - s).exp())).flatten(),
                lift_to_drag_hi_1sigma: bounded.then(|| finite((l + s).exp())).flatten(),
                cd_factor: finite(f.cd_factor)?,
            })
        })
        .collect()
}

/// One `reentry.Bank` per second of the fitted flight, from the report's
/// segments (none with the bank held at zero).
fn bank_messages(res: &FitResult, report: &FitReport) -> Vec<crate::messages::Bank> {
    if !res.params.lateral {
        return Vec::new();
    }
    let (t0, t1) = (res.params.t0_s, res.run.t_end());
    let n = ((t1 - t0) / 1.0).floor() as usize;
    (0..=n)
        .map(|i| t0 + i as f64)
        .filter_map(|t_s| {
            let s = report
                .segments
                .iter()
                .rfind(|s| s.segment.start_s <= t_s)
                .or(report.segments.first())?;
            // The bank flown: a roll's while one is under way (its band the
            // segment's in force).
            let (bank, sigma) = (res.params.bank_rad_at(t_s).to_degrees(), s.sigma.bank_deg);
            let band = |k: f64| {
                sigma
                    .is_finite()
                    .then(|| finite(bank + k * 1.96 * sigma))
                    .flatten()
            };
            Some(crate::messages::Bank {
                t_s,
                bank_deg: finite(bank)?,
                bank_lo_95_deg: band(-1.0),
                bank_hi_95_deg: band(1.0),
                lift_to_drag: finite(s.segment.lift_to_drag)?,
            })
        })
        .collect()
}

/// One `reentry.AirFactor` per second of the fitted flight (none without the
/// density correction).
fn air_messages(res: &FitResult) -> Vec<crate::messages::AirFactor> {
    crate::fit::air::flown_altitudes(res, 1.0)
        .into_iter()
        .filter_map(|(t_s, h)| {
            let f = crate::fit::air::factor_at(res, h)?;
            f.factor.is_finite().then_some(())?;
            let bounded = f.sigma_ln.is_finite();
            Some(crate::messages::AirFactor {
                t_s,
                alt_km: h,
                factor: f.factor,
                factor_lo_1sigma: bounded.then(|| finite(f.band_1sigma[0])).flatten(),
                factor_hi_1sigma: bounded.then(|| finite(f.band_1sigma[1])).flatten(),
                prior_lo_1sigma: (-f.prior_sigma_ln).exp(),
                prior_hi_1sigma: f.prior_sigma_ln.exp(),
            })
        })
        .collect()
}

/// One `reentry.Residual` per observation of `track`.
fn residual_messages(track: &Track, res: &FitResult) -> Vec<Residual> {
    let edited = res.residuals.edited_mask();
    track
        .points
        .iter()
        .zip(&res.residuals.km)
        .zip(&res.residuals.normalized)
        .zip(edited)
        .map(|(((o, r), z), edited)| {
            let (pos, radar) = (o.radar.is_none().then_some(()), o.radar.as_ref());
            let rate_measured =
                radar.is_some_and(|m| m.range_rate_km_s.is_some() && m.sigma[3].is_finite());
            Residual {
                t_s: o.t_s,
                north_km: r[0],
                east_km: r[1],
                up_km: r[2],
                north_norm: pos.and(finite(z[0])),
                east_norm: pos.and(finite(z[1])),
                up_norm: pos.and(finite(z[2])),
                range_norm: radar.and(finite(z[0])),
                az_norm: radar.and(finite(z[1])),
                el_norm: radar.and(finite(z[2])),
                range_rate_norm: if rate_measured { finite(z[3]) } else { None },
                edited,
            }
        })
        .collect()
}

/// The report's impact (if predicted) with its ellipses' outlines on the sphere of
/// `earth_radius_km`.
fn impact_message(report: &FitReport, earth_radius_km: f64) -> Option<ImpactMessage> {
    let r = earth_radius_km;
    report.impact.as_ref().map(|imp| {
        // The ellipse's vertices (72) around its centre; none when not finite.
        let outline = |s: &crate::fit::impact::ImpactSpread| -> Vec<[f64; 2]> {
            let (lat, lon) = crate::fit::impact::point_at_offset(
                imp.lat_deg,
                imp.lon_deg,
                s.mean_north_km,
                s.mean_east_km,
                r,
            );
            let ring: Vec<[f64; 2]> = s
                .ellipse_95
                .outline(lat, lon, r, 72)
                .into_iter()
                .map(|(a, b)| [a, b])
                .collect();
            if ring.iter().flatten().all(|x| x.is_finite()) {
                ring
            } else {
                Vec::new()
            }
        };
        ImpactMessage {
            prediction: imp.clone(),
            ellipse_95_linearized_outline: outline(&imp.linearized),
            ellipse_95_monte_carlo_outline: imp.monte_carlo.as_ref().map(outline),
        }
    })
}

/// Everything a fit logs: track, fitted trajectory and states on the 1-s grid,
/// residuals, maneuvers, impact, the summary lines, metadata (the options, and
/// the command line when the run had one), and the report and solver iterations
/// as attachments.
pub fn write_fit_log(
    path: &Path,
    track: &Track,
    res: &FitResult,
    traj: &Trajectory,
    report: &FitReport,
    command_line: Option<&str>,
) -> Result<(), Error> {
    let mut log = McapLog::create(path)?;
    log_fit(&mut log, (track, true), res, traj, report, command_line)?;
    log.finish()
}

/// What [`write_fit_log`] writes, into `log`; the observed track only when the
/// flag beside it is true (a live log has logged its points as they came).
pub fn log_fit(
    log: &mut McapLog,
    (track, with_track): (&Track, bool),
    res: &FitResult,
    traj: &Trajectory,
    report: &FitReport,
    command_line: Option<&str>,
) -> Result<(), Error> {
    let msgs = messages_from_fit(track, res, report);
    declare(log, "/fit", true, true)?;
    if let Some(imp) = &msgs.impact {
        log.write(&IMPACT, imp.prediction.t_s, imp)?;
    }
    if with_track {
        log_track(log, track)?;
    }
    log_trajectory(log, "/fit", traj, 1.0)?;
    for r in &msgs.residuals {
        log.write(&RESIDUALS, r.t_s, r)?;
    }
    for m in &msgs.maneuvers {
        log.write(&MANEUVERS, m.t_s, m)?;
    }
    for a in &msgs.atmosphere {
        log.write(&crate::messages::ATMOSPHERE, a.t_s, a)?;
    }
    for a in &msgs.aerodynamics {
        log.write(&crate::messages::AERODYNAMICS, a.t_s, a)?;
    }
    for b in &msgs.bank {
        log.write(&crate::messages::BANK, b.t_s, b)?;
    }
    let t_end = track.span_s().1;
    for line in report.summary().lines() {
        let level = if line.contains("WARNING") || line.contains("NOT CONVERGE") {
            Level::Warning
        } else {
            Level::Info
        };
        log_line(log, t_end, level, line.trim())?;
    }
    for m in &msgs.maneuvers {
        log_line(log, m.t_s, Level::Info, &m.log_line())?;
    }
    log.metadata(
        "reentry.run",
        run_metadata(
            command_line,
            Some(&track.source),
            &fit_settings(&res.options),
        ),
    )?;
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
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn state_messages_carry_the_trajectory_columns() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("data/scenarios/thesis-marv.toml");
        let scenario = crate::scenario::Scenario::load(&path).unwrap();
        let traj = scenario.fly().unwrap();
        let samples = traj.sample(100.0);
        assert!(samples.len() > 10);
        for s in &samples {
            let row = crate::io::trajectory_csv::row(&traj, s);
            let msg = serde_json::to_value(state_message(&traj, s)).unwrap();
            let obj = msg.as_object().unwrap();
            assert_eq!(obj.len(), crate::io::trajectory_csv::COLUMNS.len());
            for (name, x) in crate::io::trajectory_csv::COLUMNS.iter().zip(row) {
                assert_eq!(obj[*name].as_f64(), Some(x), "{name}");
            }
        }
    }
}
