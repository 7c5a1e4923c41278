//! Re-entry Data Message (CCSDS 508.1-B-1) out: the impact prediction of a fit.
//!
//! What goes where (508.1-B-1 tables 3-1 to 3-3; every mandatory keyword is written):
//!
//! - header: `CCSDS_RDM_VERS = 1.0`, `CREATION_DATE`, `ORIGINATOR`, `MESSAGE_ID` (M);
//! - metadata: `OBJECT_NAME`, `INTERNATIONAL_DESIGNATOR` (M; `UNKNOWN` unless given),
//!   `CONTROLLED_REENTRY = UNKNOWN` (M: a maneuvering vehicle's intent is not known),
//!   `CENTER_NAME = EARTH`, `TIME_SYSTEM = UTC`, `EPOCH_TZERO` (M) = the epoch of the
//!   last track point, `REF_FRAME = ITRF` (of the state vector), the models
//!   (`GRAVITY_MODEL`, `ATMOSPHERIC_MODEL`, `N_BODY_PERTURBATIONS = NONE`,
//!   `SOLAR_RAD_PRESSURE = NO`, `EARTH_TIDES = NO`, `INTRACK_THRUST = NO`),
//!   `DRAG_PARAMETERS_SOURCE`, `REENTRY_UNCERTAINTY_METHOD` and
//!   `IMPACT_UNCERTAINTY_METHOD` (`STOCHASTIC` for Monte-Carlo, else `ANALYTICAL`),
//!   `REENTRY_DISINTEGRATION = NONE` (a point mass: no break-up is modelled);
//! - atmospheric re-entry: the vehicle is tracked inside the atmosphere, so the only
//!   altitude it crosses after `EPOCH_TZERO` that the prediction gives is the ground:
//!   `REENTRY_ALTITUDE = 0` km (the fit's ground), `ORBIT_LIFETIME` (M) = the time to
//!   impact in days, `NOMINAL_REENTRY_EPOCH` = the impact epoch, and the 95 % window
//!   (nominal + mean offset ± 1.96 sigma of the impact time) as
//!   `REENTRY_WINDOW_START/END`, `ORBIT_LIFETIME_WINDOW_START/END` (days) with
//!   `ORBIT_LIFETIME_CONFIDENCE_LEVEL = 95` (%), resolving to the same values as 3.5.8
//!   and 3.5.9 ask;
//! - ground impact: `NOMINAL_IMPACT_EPOCH`, `IMPACT_WINDOW_START/END` (the same 95 %
//!   window), `IMPACT_REF_FRAME = ITRF` (3.5.10), `NOMINAL_IMPACT_LON/LAT` (deg,
//!   geodetic WGS-84, from the impact's Earth-fixed point), `NOMINAL_IMPACT_ALT` (m
//!   above the ellipsoid, when the fit's ground is the ellipsoid: 0; for the model
//!   sphere the impact lies up to 21 km below the ellipsoid, outside the keyword's
//!   range −430.5..8848 m, and it is left out with a comment), and the 95 % ellipse as
//!   confidence interval 1: `IMPACT_1_CONFIDENCE = 95`, `IMPACT_1_START_LON/LAT` and
//!   `IMPACT_1_STOP_LON/LAT` the ends of its major axis (uprange first, by the last
//!   heading), `IMPACT_1_CROSS_TRACK` its full minor axis (km);
//! - state vector and covariance (ITRF, km, km/s) at the last track point;
//! - spacecraft parameters: `BALLISTIC_COEFF` (kg/m²) of the last segment, its sigma
//!   in the block's `COMMENT` (the standard has no keyword for it);
//! - OD parameters: `TIME_LASTOB_START/END`, `ACTUAL_OD_SPAN` (d), `OBS_AVAILABLE`,
//!   `OBS_USED`, `RESIDUALS_ACCEPTED` (%), `WEIGHTED_RMS` (sqrt of χ² per weighted row).

use ccsds_ndm::common::{
    AtmosphericReentryParameters, GroundImpactParameters, OdParameters, OpmCovarianceMatrix,
    RdmSpacecraftParameters, StateVector,
};
use ccsds_ndm::messages::rdm::{Rdm, RdmBody, RdmData, RdmHeader, RdmMetadata, RdmSegment};
use ccsds_ndm::traits::Ndm;
use ccsds_ndm::types::{
    BallisticCoeff, ControlledType, DayInterval, DayIntervalRequired, DisintegrationType,
    ImpactUncertaintyType, LatitudeRequired, LongitudeRequired, NonNegativeDouble, Percentage,
    PercentageRequired, Position, PositionCovariance, PositionRequired, PositionVelocityCovariance,
    PositiveInteger, ReentryUncertaintyMethodType, Velocity, VelocityCovariance, YesNo,
};
use hifitime::Epoch;
use nalgebra::Matrix6;

use super::oem::{ep_abs, lower_triangle, EcefState};
use super::{with_xml_root_attributes, Encoding};

/// The numbers of an RDM, all plain values.
#[derive(Clone, Debug, PartialEq)]
pub struct RdmInputs {
    /// `OBJECT_NAME`.
    pub object_name: String,
    /// `INTERNATIONAL_DESIGNATOR`.
    pub international_designator: String,
    /// `ORIGINATOR`.
    pub originator: String,
    /// `MESSAGE_ID`.
    pub message_id: String,
    /// `CREATION_DATE` (UTC).
    pub creation: Epoch,
    /// `EPOCH_TZERO` and the state's epoch: the last track point (UTC).
    pub epoch_tzero: Epoch,
    /// Nominal impact epoch.
    pub impact_epoch: Epoch,
    /// 1-sigma of the impact time (s) and the mean offset of the samples (s).
    pub impact_sigma_t_s: f64,
    /// Mean offset of the impact time from the nominal (s; 0 when linearized).
    pub impact_mean_t_s: f64,
    /// Nominal impact point, WGS-84 geodetic latitude and longitude (deg).
    pub impact_lat_deg: f64,
    /// Longitude (deg, −180..180).
    pub impact_lon_deg: f64,
    /// Height of the impact point above the WGS-84 ellipsoid (m).
    pub impact_alt_m: f64,
    /// The ends of the 95 % ellipse's major axis (geodetic lat, lon in deg), uprange
    /// first.
    pub ellipse_ends_deg: [(f64, f64); 2],
    /// The full minor axis of the 95 % ellipse (km).
    pub cross_track_km: f64,
    /// Whether the spread is Monte-Carlo (else linearized).
    pub stochastic: bool,
    /// The state at the last track point (t_s ignored).
    pub state: EcefState,
    /// Its covariance (ITRF, km, km/s), if bounded.
    pub covariance: Option<Matrix6<f64>>,
    /// Ballistic coefficient of the last segment (kg/m²) and its 1-sigma.
    pub ballistic_kg_m2: (f64, f64),
    /// `GRAVITY_MODEL`, `ATMOSPHERIC_MODEL`.
    pub gravity_model: String,
    /// The atmosphere.
    pub atmospheric_model: String,
    /// First and last observation epochs.
    pub obs_span: (Epoch, Epoch),
    /// Observations in the track, and used (not edited out).
    pub obs: (u32, u32),
    /// sqrt(χ² / weighted rows).
    pub weighted_rms: f64,
    /// Comments for the header (assumptions, models).
    pub comments: Vec<String>,
    /// Comments for the ground-impact block.
    pub impact_comments: Vec<String>,
}

/// Units of the RDM's numeric keywords (508.1-B-1 table 3-3), written in brackets
/// after each value in KVN. `ccsds-ndm` writes KVN values without units, but the
/// standard's "units required" keywords (`ORBIT_LIFETIME`, `REENTRY_ALTITUDE`,
/// `ORBIT_LIFETIME_WINDOW_*`, the confidence levels; schema types `…TypeUR`) need
/// them: an independent reader (python `ccsds-ndm`) refuses `ORBIT_LIFETIME` without
/// `[d]`. Every unit-bearing keyword gets its unit, so nothing is left to a default.
const KVN_UNITS: [(&str, &str); 50] = [
    ("ORBIT_LIFETIME", "d"),
    ("REENTRY_ALTITUDE", "km"),
    ("ORBIT_LIFETIME_WINDOW_START", "d"),
    ("ORBIT_LIFETIME_WINDOW_END", "d"),
    ("ORBIT_LIFETIME_CONFIDENCE_LEVEL", "%"),
    ("NOMINAL_IMPACT_LON", "deg"),
    ("NOMINAL_IMPACT_LAT", "deg"),
    ("NOMINAL_IMPACT_ALT", "m"),
    ("IMPACT_1_CONFIDENCE", "%"),
    ("IMPACT_1_START_LON", "deg"),
    ("IMPACT_1_START_LAT", "deg"),
    ("IMPACT_1_STOP_LON", "deg"),
    ("IMPACT_1_STOP_LAT", "deg"),
    ("IMPACT_1_CROSS_TRACK", "km"),
    ("X", "km"),
    ("Y", "km"),
    ("Z", "km"),
    ("X_DOT", "km/s"),
    ("Y_DOT", "km/s"),
    ("Z_DOT", "km/s"),
    ("CX_X", "km**2"),
    ("CY_X", "km**2"),
    ("CY_Y", "km**2"),
    ("CZ_X", "km**2"),
    ("CZ_Y", "km**2"),
    ("CZ_Z", "km**2"),
    ("CX_DOT_X", "km**2/s"),
    ("CX_DOT_Y", "km**2/s"),
    ("CX_DOT_Z", "km**2/s"),
    ("CX_DOT_X_DOT", "km**2/s**2"),
    ("CY_DOT_X", "km**2/s"),
    ("CY_DOT_Y", "km**2/s"),
    ("CY_DOT_Z", "km**2/s"),
    ("CY_DOT_X_DOT", "km**2/s**2"),
    ("CY_DOT_Y_DOT", "km**2/s**2"),
    ("CZ_DOT_X", "km**2/s"),
    ("CZ_DOT_Y", "km**2/s"),
    ("CZ_DOT_Z", "km**2/s"),
    ("CZ_DOT_X_DOT", "km**2/s**2"),
    ("CZ_DOT_Y_DOT", "km**2/s**2"),
    ("CZ_DOT_Z_DOT", "km**2/s**2"),
    ("BALLISTIC_COEFF", "kg/m**2"),
    ("ACTUAL_OD_SPAN", "d"),
    ("RESIDUALS_ACCEPTED", "%"),
    ("DRAG_PARAMETERS_ALTITUDE", "km"),
    ("WET_MASS", "kg"),
    ("DRY_MASS", "kg"),
    ("DRAG_AREA", "m**2"),
    ("SOLAR_RAD_AREA", "m**2"),
    ("RCS", "m**2"),
];

/// Appends `[unit]` to every KVN line whose keyword has one in [`KVN_UNITS`].
pub fn with_kvn_units(kvn: &str) -> String {
    let mut out = String::with_capacity(kvn.len() + kvn.len() / 10);
    for line in kvn.lines() {
        out.push_str(line);
        if let Some((key, value)) = line.split_once('=') {
            let key = key.trim();
            if !value.contains('[') {
                if let Some((_, unit)) = KVN_UNITS.iter().find(|(k, _)| *k == key) {
                    out.push_str(" [");
                    out.push_str(unit);
                    out.push(']');
                }
            }
        }
        out.push('\n');
    }
    out
}

/// The 95 % two-sided normal quantile.
pub const Z_95: f64 = 1.959_963_984_540_054;

fn io(e: impl std::fmt::Display) -> std::io::Error {
    std::io::Error::other(e.to_string())
}

/// How soon after the last observation a cut window starts (s): 508.1-B-1's schema
/// wants `ORBIT_LIFETIME_WINDOW_START` > 0.
const WINDOW_AFTER_LAST_S: f64 = 1e-3;

/// The 95 % window of the impact time: nominal + mean offset ± 1.96 sigma, starting
/// no earlier than the last observation (`epoch_tzero`: the vehicle was seen aloft
/// then, so it cannot have landed before; [`WINDOW_AFTER_LAST_S`] after it). Whether
/// the start was moved is the third value.
fn impact_window(r: &RdmInputs) -> (Epoch, Epoch, bool) {
    let centre = super::epoch_plus(r.impact_epoch, r.impact_mean_t_s);
    let half = Z_95 * r.impact_sigma_t_s;
    let start = super::epoch_plus(centre, -half);
    let end = super::epoch_plus(centre, half);
    let earliest = super::epoch_plus(r.epoch_tzero, WINDOW_AFTER_LAST_S);
    if super::seconds_between(earliest, start) < 0.0 {
        let end = if super::seconds_between(earliest, end) < 0.0 {
            earliest
        } else {
            end
        };
        (earliest, end, true)
    } else {
        (start, end, false)
    }
}

/// The RDM comment that says the window was cut at the last observation.
const WINDOW_CUT: &str = "the 95 % window (nominal + mean +/- 1.96 sigma) would start before the last observation: it starts at the last observation's epoch (the vehicle was seen aloft then; 1 ms after it, as the schema wants a window start > 0)";

/// Days of `s` seconds.
fn days(s: f64) -> f64 {
    s / 86_400.0
}

/// The atmospheric re-entry block: reaching the ground, with its 95 % window.
fn atmospheric(r: &RdmInputs) -> std::io::Result<AtmosphericReentryParameters> {
    let dt = |e: Epoch| super::seconds_between(r.epoch_tzero, e);
    let (w0, w1, _) = impact_window(r);
    let life = dt(r.impact_epoch);
    if life.is_nan() || life <= 0.0 {
        return Err(io("the impact is not after the last track point"));
    }
    let comment = vec!["the vehicle is tracked inside the atmosphere: re-entry here is reaching the ground (REENTRY_ALTITUDE = 0 km, the fit's ground)".to_string()];
    // Every window keyword is written: a value the crate refuses is an error here,
    // not a keyword silently left out.
    Ok(AtmosphericReentryParameters {
        comment,
        orbit_lifetime: DayIntervalRequired::new(days(life)).map_err(io)?,
        reentry_altitude: PositionRequired::new(0.0),
        orbit_lifetime_window_start: Some(DayIntervalRequired::new(days(dt(w0))).map_err(io)?),
        orbit_lifetime_window_end: Some(DayIntervalRequired::new(days(dt(w1))).map_err(io)?),
        nominal_reentry_epoch: Some(ep_abs(r.impact_epoch)?),
        reentry_window_start: Some(ep_abs(w0)?),
        reentry_window_end: Some(ep_abs(w1)?),
        orbit_lifetime_confidence_level: Some(PercentageRequired::new(95.0).map_err(io)?),
    })
}

/// The ground-impact block: the nominal point and the 95 % ellipse.
fn ground_impact(r: &RdmInputs) -> std::io::Result<GroundImpactParameters> {
    let (w0, w1, cut) = impact_window(r);
    let lat = |x: f64| LatitudeRequired::new(x).map_err(io);
    let lon = |x: f64| LongitudeRequired::new(x).map_err(io);
    let pct = |x: f64| PercentageRequired::new(x).map_err(io);
    let alt_ok = (-430.5..=8848.0).contains(&r.impact_alt_m);
    // (The crate writes this block's comments; it drops the re-entry block's.)
    let mut comment = r.impact_comments.clone();
    if cut {
        comment.push(WINDOW_CUT.into());
    }
    Ok(GroundImpactParameters {
        comment,
        nominal_impact_epoch: Some(ep_abs(r.impact_epoch)?),
        impact_window_start: Some(ep_abs(w0)?),
        impact_window_end: Some(ep_abs(w1)?),
        impact_ref_frame: Some("ITRF".into()),
        nominal_impact_lon: Some(lon(r.impact_lon_deg)?),
        nominal_impact_lat: Some(lat(r.impact_lat_deg)?),
        nominal_impact_alt: if alt_ok {
            Some(ccsds_ndm::types::AltitudeRequired::new(r.impact_alt_m).map_err(io)?)
        } else {
            None
        },
        impact_1_confidence: Some(pct(95.0)?),
        impact_1_start_lon: Some(lon(r.ellipse_ends_deg[0].1)?),
        impact_1_start_lat: Some(lat(r.ellipse_ends_deg[0].0)?),
        impact_1_stop_lon: Some(lon(r.ellipse_ends_deg[1].1)?),
        impact_1_stop_lat: Some(lat(r.ellipse_ends_deg[1].0)?),
        impact_1_cross_track: Some(Position::new(r.cross_track_km, None)),
        ..GroundImpactParameters::default()
    })
}

/// The state vector at the last track point.
fn state_vector(r: &RdmInputs) -> std::io::Result<StateVector> {
    let s = &r.state;
    Ok(StateVector::builder()
        .epoch(ep_abs(r.epoch_tzero)?)
        .x(Position::new(s.p_km[0], None))
        .y(Position::new(s.p_km[1], None))
        .z(Position::new(s.p_km[2], None))
        .x_dot(Velocity::new(s.v_km_s[0], None))
        .y_dot(Velocity::new(s.v_km_s[1], None))
        .z_dot(Velocity::new(s.v_km_s[2], None))
        .comment(vec![
            "fitted state at the last track point (ITRF)".to_string()
        ])
        .build())
}

/// The covariance block of the state at the last track point.
fn covariance(m: &Matrix6<f64>) -> OpmCovarianceMatrix {
    let c = lower_triangle(m);
    let p = |x: f64| PositionCovariance::new(x, None);
    let pv = |x: f64| PositionVelocityCovariance::new(x, None);
    let vv = |x: f64| VelocityCovariance::new(x, None);
    OpmCovarianceMatrix {
        comment: vec!["covariance of the state at the last track point from the fit's covariance of every free driver (initial state, CL/CD, switch times), ITRF".into()],
        cov_ref_frame: Some("ITRF".into()),
        cx_x: p(c[0]),
        cy_x: p(c[1]),
        cy_y: p(c[2]),
        cz_x: p(c[3]),
        cz_y: p(c[4]),
        cz_z: p(c[5]),
        cx_dot_x: pv(c[6]),
        cx_dot_y: pv(c[7]),
        cx_dot_z: pv(c[8]),
        cx_dot_x_dot: vv(c[9]),
        cy_dot_x: pv(c[10]),
        cy_dot_y: pv(c[11]),
        cy_dot_z: pv(c[12]),
        cy_dot_x_dot: vv(c[13]),
        cy_dot_y_dot: vv(c[14]),
        cz_dot_x: pv(c[15]),
        cz_dot_y: pv(c[16]),
        cz_dot_z: pv(c[17]),
        cz_dot_x_dot: vv(c[18]),
        cz_dot_y_dot: vv(c[19]),
        cz_dot_z_dot: vv(c[20]),
    }
}

/// The OD parameters: the observations' span and counts, the weighted RMS.
fn od_parameters(r: &RdmInputs) -> std::io::Result<OdParameters> {
    let span_s = super::seconds_between(r.obs_span.0, r.obs_span.1);
    Ok(OdParameters {
        comment: Vec::new(),
        time_lastob_start: Some(ep_abs(r.obs_span.0)?),
        time_lastob_end: Some(ep_abs(r.obs_span.1)?),
        recommended_od_span: None,
        actual_od_span: DayInterval::new(days(span_s), None).ok(),
        obs_available: PositiveInteger::new(r.obs.0).ok(),
        obs_used: PositiveInteger::new(r.obs.1).ok(),
        tracks_available: None,
        tracks_used: None,
        residuals_accepted: Percentage::new(100.0 * r.obs.1 as f64 / r.obs.0.max(1) as f64, None)
            .ok(),
        weighted_rms: NonNegativeDouble::new(r.weighted_rms).ok(),
    })
}

/// The metadata: object, frames, models and uncertainty methods.
fn metadata(r: &RdmInputs) -> std::io::Result<RdmMetadata> {
    Ok(RdmMetadata::builder()
        .object_name(r.object_name.clone())
        .international_designator(r.international_designator.clone())
        .controlled_reentry(ControlledType::Unknown)
        .center_name("EARTH")
        .time_system("UTC")
        .epoch_tzero(ep_abs(r.epoch_tzero)?)
        .ref_frame("ITRF")
        .gravity_model(r.gravity_model.clone())
        .atmospheric_model(r.atmospheric_model.clone())
        .n_body_perturbations("NONE")
        .solar_rad_pressure("NO")
        .earth_tides("NO")
        .intrack_thrust(YesNo::No)
        .drag_parameters_source("FIT: estimated from the track by reentry-fit")
        .reentry_uncertainty_method(if r.stochastic {
            ReentryUncertaintyMethodType::Stochastic
        } else {
            ReentryUncertaintyMethodType::Analytical
        })
        .reentry_disintegration(DisintegrationType::None)
        .impact_uncertainty_method(if r.stochastic {
            ImpactUncertaintyType::Stochastic
        } else {
            ImpactUncertaintyType::Analytical
        })
        .build())
}

/// Writes the RDM of `r` in `encoding`.
pub fn write_rdm(
    r: &RdmInputs,
    encoding: Encoding,
    out: &mut dyn std::io::Write,
) -> std::io::Result<()> {
    let (beta, sigma_beta) = r.ballistic_kg_m2;
    let spacecraft = RdmSpacecraftParameters {
        comment: vec![format!(
            "ballistic coefficient m/(CD S) of the last fitted segment, 1-sigma {sigma_beta} kg/m**2 (only CD S/m is observable)"
        )],
        ballistic_coeff: Some(BallisticCoeff::new(beta, None)),
        ..RdmSpacecraftParameters::default()
    };
    let data = RdmData {
        comment: Vec::new(),
        atmospheric_reentry_parameters: atmospheric(r)?,
        ground_impact_parameters: Some(ground_impact(r)?),
        state_vector: Some(state_vector(r)?),
        covariance_matrix: r.covariance.as_ref().map(covariance),
        spacecraft_parameters: Some(spacecraft),
        od_parameters: Some(od_parameters(r)?),
        user_defined_parameters: None,
    };
    let rdm = Rdm::builder()
        .header(
            RdmHeader::builder()
                .comment(r.comments.clone())
                .creation_date(ep_abs(r.creation)?)
                .originator(r.originator.clone())
                .message_id(r.message_id.clone())
                .build(),
        )
        .body(RdmBody {
            segment: Box::new(RdmSegment {
                metadata: metadata(r)?,
                data,
            }),
        })
        .build();
    let text = match encoding {
        Encoding::Kvn => rdm
            .to_kvn()
            .map(|t| super::with_kvn_comments_wrapped(&with_kvn_units(&t))),
        Encoding::Xml => rdm.to_xml().map(|x| with_xml_root_attributes(&x, "rdm")),
    }
    .map_err(io)?;
    out.write_all(text.as_bytes())
}

#[cfg(test)]
mod tests {
    use super::*;

    fn inputs(mean_t_s: f64, sigma_t_s: f64, alt_m: f64, comment: &str) -> RdmInputs {
        let e = |t: f64| {
            super::super::epoch_plus(Epoch::from_gregorian_utc(2026, 12, 24, 12, 0, 0, 0), t)
        };
        RdmInputs {
            object_name: "V".into(),
            international_designator: "UNKNOWN".into(),
            originator: "TEST".into(),
            message_id: "1".into(),
            creation: e(0.0),
            epoch_tzero: e(100.0),
            impact_epoch: e(100.5),
            impact_sigma_t_s: sigma_t_s,
            impact_mean_t_s: mean_t_s,
            impact_lat_deg: 30.0,
            impact_lon_deg: -100.0,
            impact_alt_m: alt_m,
            ellipse_ends_deg: [(29.9, -100.1), (30.1, -99.9)],
            cross_track_km: 1.0,
            stochastic: false,
            state: EcefState {
                t_s: 100.0,
                p_km: [6378.0, 0.0, 10.0],
                v_km_s: [-0.1, 1.0, 0.0],
            },
            covariance: None,
            ballistic_kg_m2: (5000.0, 10.0),
            gravity_model: "mu/r^2".into(),
            atmospheric_model: "exponential".into(),
            obs_span: (e(0.0), e(100.0)),
            obs: (100, 100),
            weighted_rms: 1.0,
            comments: vec![comment.into()],
            impact_comments: vec![],
        }
    }

    fn kvn(r: &RdmInputs) -> String {
        let mut out = Vec::new();
        write_rdm(r, Encoding::Kvn, &mut out).unwrap();
        String::from_utf8(out).unwrap()
    }

    /// The message's comments as one text (a long one is wrapped over lines).
    fn comments(text: &str) -> String {
        text.lines()
            .filter_map(|l| l.trim_start().strip_prefix("COMMENT "))
            .collect::<Vec<_>>()
            .join(" ")
    }

    fn value<'a>(text: &'a str, key: &str) -> Option<&'a str> {
        text.lines()
            .find(|l| l.split_once('=').is_some_and(|(k, _)| k.trim() == key))
            .map(|l| l.split_once('=').unwrap().1.trim())
    }

    /// An impact 0.5 s after the last observation with a 2-s sigma: the 95 % window
    /// would start 3.4 s before it; it starts at it, says so, and every window
    /// keyword is written (ORBIT_LIFETIME_WINDOW_START = 0, not left out).
    #[test]
    fn the_window_starts_no_earlier_than_the_last_observation() {
        let text = kvn(&inputs(0.0, 2.0, 120.0, "short"));
        let start = value(&text, "ORBIT_LIFETIME_WINDOW_START").unwrap_or_else(|| panic!("{text}"));
        let days: f64 = start.split_whitespace().next().unwrap().parse().unwrap();
        assert!(
            (days * 86_400.0 - WINDOW_AFTER_LAST_S).abs() < 1e-9,
            "{start}"
        );
        let epoch = |k: &str| {
            let v = value(&text, k).unwrap();
            super::super::parse_epoch(v, hifitime::TimeScale::UTC).unwrap()
        };
        for k in ["REENTRY_WINDOW_START", "IMPACT_WINDOW_START"] {
            let after = super::super::seconds_between(epoch("EPOCH_TZERO"), epoch(k));
            assert!((after - WINDOW_AFTER_LAST_S).abs() < 1e-9, "{k}: {after}");
        }
        assert!(
            comments(&text).contains("it starts at the last observation's epoch"),
            "{text}"
        );
        // A window after the last observation is the plain one.
        let text = kvn(&inputs(10.0, 2.0, 120.0, "short"));
        assert!(!comments(&text).contains("it starts at the last observation's epoch"));
    }

    /// No line of the message passes 254 characters, a long comment wrapped.
    #[test]
    fn lines_stay_within_254_characters() {
        let long = "word ".repeat(150) + &"x".repeat(300);
        let text = kvn(&inputs(10.0, 2.0, 9000.0, &long));
        let widest = text.lines().map(|l| l.chars().count()).max().unwrap();
        assert!(widest <= super::super::MAX_KVN_LINE, "{widest}");
        let words: usize = text
            .lines()
            .filter(|l| l.trim_start().starts_with("COMMENT"))
            .map(|l| l.matches("word").count())
            .sum();
        assert_eq!(words, 150);
    }
}
