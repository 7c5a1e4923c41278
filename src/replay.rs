//! Replay of an MCAP run log into a Rerun recording (issue 4): timeline
//! `flight_time` (s); a map (observed GeoPoints, fitted GeoLineStrings); a 3-D view
//! in a local east/north/up frame in metres at the first observed point (not
//! Earth-centred: the viewer's 32-bit floats would lose metres at 6e6 m); time
//! series of altitude, speed, flight-path angle, dynamic pressure and residuals; the
//! maneuvers as TextLog entries and marked points; and a blueprint laying it out.
//!
//! Every channel is read as its message type (`crate::messages`). A channel with a
//! message that does not read (a missing field, a wrong type) is not converted, and
//! [`replay`] names it (channel, message, log time, field) in what it returns; the
//! others are converted all the same, as the readable part of a damaged log is.

use rerun::blueprint::{
    Blueprint, Horizontal, MapView, Spatial3DView, TextLogView, TimeSeriesView, Vertical,
};
use rerun::{RecordingStream, TimeColumn};

use crate::fit::report::ManeuverReport;
use crate::io::mcap_track::{read_channel, TopicMessages};
use crate::messages::foxglove::LogLevel;
use crate::messages::{finite, BadMessage, Channel, Message, LOG, OBSERVED, RESIDUALS};
use crate::runlog::{ImpactMessage, IMPACT, MANEUVERS};

/// The timeline of every entity.
pub const TIMELINE: &str = "flight_time";

/// The layout: map and 3-D view side by side over the time series and the log.
pub fn blueprint() -> Blueprint {
    layout(false)
}

/// [`blueprint`], with a view of a live run's looks (`reentry-fit watch --log`:
/// the fitted altitude at each look's last point with its sigma, the look's
/// compute time and χ²/dof) when `live`.
pub fn layout(live: bool) -> Blueprint {
    let mut series = vec![
        TimeSeriesView::new("Flight")
            .with_origin("/plots/flight")
            .into(),
        TimeSeriesView::new("Residuals / sigma")
            .with_origin("/plots/residuals")
            .into(),
        TimeSeriesView::new("Air: rho / rho_model")
            .with_origin("/plots/atmosphere")
            .into(),
        TimeSeriesView::new("Aerodynamics: factors against Mach")
            .with_origin("/plots/aerodynamics")
            .into(),
        TimeSeriesView::new("Bank (deg)")
            .with_origin("/plots/bank")
            .into(),
    ];
    if live {
        series.push(
            TimeSeriesView::new("Live looks")
                .with_origin("/plots/live")
                .into(),
        );
    }
    series.push(
        TextLogView::new("Maneuvers and log")
            .with_origin("/log")
            .into(),
    );
    Blueprint::new(Vertical::new([
        Horizontal::new([
            MapView::new("Ground track").with_origin("/map").into(),
            Spatial3DView::new("Local east/north/up (m)")
                .with_origin("/world")
                .into(),
        ])
        .into(),
        Horizontal::new(series).into(),
    ]))
    .with_auto_views(false)
}

/// Local east/north/up (m) of (lat, lon [deg], alt [m]) about an origin, on the
/// sphere of radius `re_m`.
pub struct Enu {
    origin: [f64; 3],
    rot: [[f64; 3]; 3],
    re_m: f64,
}

impl Enu {
    /// The frame at (lat0, lon0 [deg], alt0 [m]).
    pub fn new(lat0: f64, lon0: f64, alt0: f64, re_m: f64) -> Self {
        let (sp, cp) = lat0.to_radians().sin_cos();
        let (sl, cl) = lon0.to_radians().sin_cos();
        let mut e = Enu {
            origin: [0.0; 3],
            rot: [
                [-sl, cl, 0.0],
                [-sp * cl, -sp * sl, cp],
                [cp * cl, cp * sl, sp],
            ],
            re_m,
        };
        e.origin = e.ecef(lat0, lon0, alt0);
        e
    }

    fn ecef(&self, lat: f64, lon: f64, alt: f64) -> [f64; 3] {
        let r = self.re_m + alt;
        let (sp, cp) = lat.to_radians().sin_cos();
        let (sl, cl) = lon.to_radians().sin_cos();
        [r * cp * cl, r * cp * sl, r * sp]
    }

    /// East, north, up (m).
    pub fn of(&self, lat: f64, lon: f64, alt: f64) -> [f32; 3] {
        let p = self.ecef(lat, lon, alt);
        let d = [
            p[0] - self.origin[0],
            p[1] - self.origin[1],
            p[2] - self.origin[2],
        ];
        std::array::from_fn(|i| {
            (self.rot[i][0] * d[0] + self.rot[i][1] * d[1] + self.rot[i][2] * d[2]) as f32
        })
    }
}

fn scalar_series(
    rec: &RecordingStream,
    path: &str,
    points: &[(f64, f64)],
) -> Result<(), rerun::RecordingStreamError> {
    if points.is_empty() {
        return Ok(());
    }
    let times = TimeColumn::new_duration_secs(TIMELINE, points.iter().map(|p| p.0));
    rec.send_columns(
        path,
        [times],
        rerun::Scalars::new(points.iter().map(|p| p.1)).columns_of_unit_batches()?,
    )
}

/// A named scalar field of a message (None: null in this one).
type Field<M> = (&'static str, fn(&M) -> Option<f64>);

/// One scalar series `prefix/NAME` per (NAME, field) of `fields`, over the
/// messages that have the field (a null one is left out).
fn field_series<M>(
    rec: &RecordingStream,
    prefix: &str,
    messages: &[(f64, M)],
    fields: &[Field<M>],
) -> Result<(), rerun::RecordingStreamError> {
    for (name, get) in fields {
        let pts: Vec<(f64, f64)> = messages
            .iter()
            .filter_map(|(t, m)| get(m).map(|v| (*t, v)))
            .collect();
        scalar_series(rec, &format!("{prefix}/{name}"), &pts)?;
    }
    Ok(())
}

/// The messages of `channel`, or none (and the reason added to `bad`) when one of
/// them does not read.
fn typed<M: Message>(
    topics: &TopicMessages,
    channel: &Channel<M>,
    bad: &mut Vec<BadMessage>,
) -> Vec<(f64, M)> {
    read_channel(topics, channel).unwrap_or_else(|e| {
        bad.push(e);
        Vec::new()
    })
}

/// "1.234" with `decimals`, or "unbounded" for a value the log has as null.
fn or_unbounded(x: Option<f64>, decimals: usize) -> String {
    x.map_or("unbounded".into(), |v| format!("{v:.decimals$}"))
}

/// The channels a replay reads, each decoded as its message type.
struct Log {
    observed: Vec<(f64, crate::messages::foxglove::LocationFix)>,
    /// The prefix of the flown trajectory's channels (`/fit`, `/sim`, `/truth`).
    state_prefix: &'static str,
    states: Vec<(f64, crate::messages::State)>,
    residuals: Vec<(f64, crate::messages::Residual)>,
    maneuvers: Vec<(f64, ManeuverReport)>,
    impacts: Vec<(f64, ImpactMessage)>,
    logs: Vec<(f64, crate::messages::foxglove::Log)>,
    air: Vec<(f64, crate::messages::AirFactor)>,
    aero: Vec<(f64, crate::messages::AeroFactor)>,
    bank: Vec<(f64, crate::messages::Bank)>,
    live: Vec<(f64, crate::live::log::LiveUpdate)>,
}

impl Log {
    /// Every channel of `topics`; a channel whose messages do not read is empty,
    /// and why is added to `bad`.
    fn read(topics: &TopicMessages, bad: &mut Vec<BadMessage>) -> Self {
        let observed = typed(topics, &OBSERVED, bad);
        let (state_prefix, states) = crate::messages::TRAJECTORY_PREFIXES
            .iter()
            .map(|p| (*p, typed(topics, &crate::messages::state(p), bad)))
            .find(|(_, s)| !s.is_empty())
            .unwrap_or(("/fit", Vec::new()));
        Log {
            observed,
            state_prefix,
            states,
            residuals: typed(topics, &RESIDUALS, bad),
            maneuvers: typed(topics, &MANEUVERS, bad),
            impacts: typed(topics, &IMPACT, bad),
            logs: typed(topics, &LOG, bad),
            air: typed(topics, &crate::messages::ATMOSPHERE, bad),
            aero: typed(topics, &crate::messages::AERODYNAMICS, bad),
            bank: typed(topics, &crate::messages::BANK, bad),
            live: typed(topics, &crate::live::log::UPDATES, bad),
        }
    }

    /// The local frame's origin: the first observed point, else the first state.
    fn origin(&self) -> Option<(f64, f64, f64)> {
        self.observed
            .first()
            .map(|(_, f)| (f.latitude, f.longitude, f.altitude))
            .or_else(|| {
                self.states
                    .first()
                    .map(|(_, s)| (s.lat_deg, s.lon_deg, s.alt_km * 1e3))
            })
    }
}

/// Logs the readable part of `topics` (as `io::mcap_track::read_all` gives) into
/// `rec`; the state channel may be `/fit/state`, `/sim/state` or `/truth/state`.
/// Returns the channels not converted because a message did not read.
pub fn replay(
    rec: &RecordingStream,
    topics: &TopicMessages,
) -> Result<Vec<BadMessage>, rerun::RecordingStreamError> {
    replay_part(rec, topics, None).map(|(bad, _)| bad)
}

/// The local frame's origin (lat, lon in deg, alt in m): the first observed point.
pub type Origin = (f64, f64, f64);

/// [`replay`] of a part of a log (a growing log's new messages, `replay
/// --follow`), in the local frame about `origin` when given (else the part's own
/// first point); returns the origin used (None: the part has no point yet, and
/// nothing of it was logged but its live looks and log lines).
pub fn replay_part(
    rec: &RecordingStream,
    topics: &TopicMessages,
    origin: Option<Origin>,
) -> Result<(Vec<BadMessage>, Option<Origin>), rerun::RecordingStreamError> {
    let mut bad = Vec::new();
    let log = Log::read(topics, &mut bad);
    let re_m = crate::model::constants::EARTH_RADIUS_KM * 1e3;
    live_series(rec, &log.live)?;
    let Some((lat0, lon0, alt0)) = origin.or_else(|| log.origin()) else {
        log_lines(rec, &log.logs)?;
        return Ok((bad, None));
    };
    let enu = Enu::new(lat0, lon0, alt0, re_m);
    observed_points(rec, &enu, &log.observed)?;
    flown_path(rec, &enu, log.state_prefix, &log.states)?;
    fitted_series(rec, &log)?;
    maneuver_marks(rec, &enu, &log.maneuvers, &log.states)?;
    impact_marks(rec, &log.impacts)?;
    log_lines(rec, &log.logs)?;
    Ok((bad, Some((lat0, lon0, alt0))))
}

/// A live run's looks as time series at their data times: the fitted altitude at
/// the last point with its 1-sigma, the look's compute time (s) and χ²/dof.
fn live_series(
    rec: &RecordingStream,
    looks: &[(f64, crate::live::log::LiveUpdate)],
) -> Result<(), rerun::RecordingStreamError> {
    let fields: [Field<crate::live::log::LiveUpdate>; 4] = [
        ("alt_km", |u| u.alt_km),
        ("sigma_alt_km", |u| u.sigma_alt_km),
        ("compute_s", |u| Some(u.compute_s)),
        ("chi2_reduced", |u| u.chi2_reduced),
    ];
    field_series(rec, "plots/live", looks, &fields)
}

/// The observed points on the map and in the local frame.
fn observed_points(
    rec: &RecordingStream,
    enu: &Enu,
    observed: &[(f64, crate::messages::foxglove::LocationFix)],
) -> Result<(), rerun::RecordingStreamError> {
    if observed.is_empty() {
        return Ok(());
    }
    let times = || TimeColumn::new_duration_secs(TIMELINE, observed.iter().map(|p| p.0));
    let latlon: Vec<(f64, f64)> = observed
        .iter()
        .map(|(_, f)| (f.latitude, f.longitude))
        .collect();
    let n = latlon.len();
    rec.send_columns(
        "map/observed",
        [times()],
        rerun::GeoPoints::from_lat_lon(latlon)
            .with_radii(vec![rerun::Radius::new_ui_points(2.0); n])
            .columns_of_unit_batches()?,
    )?;
    let xyz: Vec<[f32; 3]> = observed
        .iter()
        .map(|(_, f)| enu.of(f.latitude, f.longitude, f.altitude))
        .collect();
    rec.send_columns(
        "world/observed",
        [times()],
        rerun::Points3D::new(xyz).columns_of_unit_batches()?,
    )?;
    Ok(())
}

/// The flown trajectory as a line on the map and in the local frame, and its
/// altitude, speed, flight-path angle and dynamic pressure as time series.
fn flown_path(
    rec: &RecordingStream,
    enu: &Enu,
    state_prefix: &str,
    states: &[(f64, crate::messages::State)],
) -> Result<(), rerun::RecordingStreamError> {
    if states.is_empty() {
        return Ok(());
    }
    let color = |c: crate::messages::foxglove::Color| {
        let byte = |x: f64| (x.clamp(0.0, 1.0) * 255.0).round() as u32;
        (byte(c.r) << 24) | (byte(c.g) << 16) | (byte(c.b) << 8) | byte(c.a)
    };
    let path_color = color(crate::runlog::TRAJECTORY_COLOR);
    let latlon: Vec<(f64, f64)> = states.iter().map(|(_, s)| (s.lat_deg, s.lon_deg)).collect();
    let xyz: Vec<[f32; 3]> = states
        .iter()
        .map(|(_, s)| enu.of(s.lat_deg, s.lon_deg, s.alt_km * 1e3))
        .collect();
    let name = &state_prefix[1..];
    rec.log_static(
        format!("map/{name}"),
        &rerun::GeoLineStrings::from_lat_lon([latlon]).with_colors([path_color]),
    )?;
    rec.log_static(
        format!("world/{name}"),
        &rerun::LineStrips3D::new([xyz]).with_colors([path_color]),
    )?;
    let series: [Field<crate::messages::State>; 4] = [
        ("altitude_km", |s| Some(s.alt_km)),
        ("speed_km_s", |s| Some(s.v_km_s)),
        ("flight_path_angle_deg", |s| Some(s.gamma_rad.to_degrees())),
        ("dynamic_pressure_kpa", |s| Some(s.q_pa * 1e-3)),
    ];
    field_series(rec, "plots/flight", states, &series)?;
    // The bank flown by a simulation or a truth (its rolls among it), when it is
    // not zero all along (a fit's is `/fit/bank`'s).
    if state_prefix != "/fit" && states.iter().any(|(_, s)| s.bank_deg != 0.0) {
        let flown: [Field<crate::messages::State>; 1] = [("flown_deg", |s| Some(s.bank_deg))];
        field_series(rec, "plots/bank", states, &flown)?;
    }
    Ok(())
}

/// The fitted air and aerodynamics along the flight, and the normalized residuals.
fn fitted_series(rec: &RecordingStream, log: &Log) -> Result<(), rerun::RecordingStreamError> {
    // The fitted air along the flight: the factor, its 1-sigma band and the prior's.
    let air_series: [Field<crate::messages::AirFactor>; 5] = [
        ("factor", |a| Some(a.factor)),
        ("factor_lo_1sigma", |a| a.factor_lo_1sigma),
        ("factor_hi_1sigma", |a| a.factor_hi_1sigma),
        ("prior_lo_1sigma", |a| Some(a.prior_lo_1sigma)),
        ("prior_hi_1sigma", |a| Some(a.prior_hi_1sigma)),
    ];
    field_series(rec, "plots/atmosphere", &log.air, &air_series)?;
    // The fitted aerodynamics along the flight: the L/D factor with its band, the
    // CD factor, and the Mach number they are at.
    let aero_series: [Field<crate::messages::AeroFactor>; 5] = [
        ("lift_to_drag_factor", |a| Some(a.lift_to_drag_factor)),
        ("lift_to_drag_lo_1sigma", |a| a.lift_to_drag_lo_1sigma),
        ("lift_to_drag_hi_1sigma", |a| a.lift_to_drag_hi_1sigma),
        ("cd_factor", |a| Some(a.cd_factor)),
        ("mach", |a| Some(a.mach)),
    ];
    field_series(rec, "plots/aerodynamics", &log.aero, &aero_series)?;
    // The fitted bank with its 95 % band.
    let bank_series: [Field<crate::messages::Bank>; 3] = [
        ("fitted_deg", |b| Some(b.bank_deg)),
        ("fitted_lo_95_deg", |b| b.bank_lo_95_deg),
        ("fitted_hi_95_deg", |b| b.bank_hi_95_deg),
    ];
    field_series(rec, "plots/bank", &log.bank, &bank_series)?;
    // North/east/up for a position track; range/az/el (and range rate) for radar.
    let axes: [Field<crate::messages::Residual>; 7] = [
        ("north", |r| r.north_norm),
        ("east", |r| r.east_norm),
        ("up", |r| r.up_norm),
        ("range", |r| r.range_norm),
        ("az", |r| r.az_norm),
        ("el", |r| r.el_norm),
        ("range_rate", |r| r.range_rate_norm),
    ];
    field_series(rec, "plots/residuals", &log.residuals, &axes)
}

/// Each maneuver as a log line and a mark on the fitted path (the state nearest
/// in time).
fn maneuver_marks(
    rec: &RecordingStream,
    enu: &Enu,
    maneuvers: &[(f64, ManeuverReport)],
    states: &[(f64, crate::messages::State)],
) -> Result<(), rerun::RecordingStreamError> {
    for (t, m) in maneuvers {
        rec.set_duration_secs(TIMELINE, *t);
        rec.log(
            "log/maneuvers",
            &rerun::TextLog::new(m.log_line()).with_level(rerun::TextLogLevel::WARN),
        )?;
        let Some((_, s)) = states
            .iter()
            .min_by(|a, b| (a.0 - t).abs().total_cmp(&(b.0 - t).abs()))
        else {
            continue;
        };
        let (lat, lon, alt) = (s.lat_deg, s.lon_deg, s.alt_km * 1e3);
        rec.log(
            "map/maneuvers",
            &rerun::GeoPoints::from_lat_lon([(lat, lon)])
                .with_radii([rerun::Radius::new_ui_points(8.0)])
                .with_colors([0xFF0000FF]),
        )?;
        rec.log(
            "world/maneuvers",
            &rerun::Points3D::new([enu.of(lat, lon, alt)])
                .with_radii([rerun::Radius::new_ui_points(8.0)])
                .with_colors([0xFF0000FF]),
        )?;
    }
    Ok(())
}

/// The predicted impact: its point and 95 % ellipses on the map, and a log line.
fn impact_marks(
    rec: &RecordingStream,
    impacts: &[(f64, ImpactMessage)],
) -> Result<(), rerun::RecordingStreamError> {
    for (t, msg) in impacts {
        let imp = &msg.prediction;
        rec.set_duration_secs(TIMELINE, *t);
        rec.log(
            "map/impact/nominal",
            &rerun::GeoPoints::from_lat_lon([(imp.lat_deg, imp.lon_deg)])
                .with_radii([rerun::Radius::new_ui_points(8.0)])
                .with_colors([0x00AAFFFF]),
        )?;
        for (name, ring, color) in [
            (
                "ellipse_95_linearized",
                Some(&msg.ellipse_95_linearized_outline),
                0x00AAFFFF_u32,
            ),
            (
                "ellipse_95_monte_carlo",
                msg.ellipse_95_monte_carlo_outline.as_ref(),
                0xAA00FFFF_u32,
            ),
        ] {
            let Some(ring) = ring.filter(|r| r.len() > 2) else {
                continue;
            };
            let closed: Vec<(f64, f64)> = ring
                .iter()
                .chain(ring.first())
                .map(|p| (p[0], p[1]))
                .collect();
            rec.log(
                format!("map/impact/{name}"),
                &rerun::GeoLineStrings::from_lat_lon([closed]).with_colors([color]),
            )?;
        }
        let e = &imp.linearized.ellipse_95;
        let text = format!(
            "predicted impact (no further maneuver): t = {:.2} s, lat {:.5}, lon {:.5} deg; 95 % ellipse {} x {} km",
            imp.t_s,
            imp.lat_deg,
            imp.lon_deg,
            or_unbounded(finite(e.semi_major_km), 3),
            or_unbounded(finite(e.semi_minor_km), 3),
        );
        rec.log(
            "log/impact",
            &rerun::TextLog::new(text).with_level(rerun::TextLogLevel::INFO),
        )?;
    }
    Ok(())
}

/// The run's `/log` lines at their levels.
fn log_lines(
    rec: &RecordingStream,
    logs: &[(f64, crate::messages::foxglove::Log)],
) -> Result<(), rerun::RecordingStreamError> {
    for (t, l) in logs {
        rec.set_duration_secs(TIMELINE, *t);
        let level = match l.level {
            LogLevel::Warning => rerun::TextLogLevel::WARN,
            LogLevel::Error | LogLevel::Fatal => rerun::TextLogLevel::ERROR,
            LogLevel::Debug => rerun::TextLogLevel::DEBUG,
            LogLevel::Info | LogLevel::Unknown => rerun::TextLogLevel::INFO,
        };
        rec.log(
            "log/run",
            &rerun::TextLog::new(l.message.as_str()).with_level(level),
        )?;
    }
    Ok(())
}
