//! Orbit Ephemeris Message (CCSDS 502.0-B-3) in and out.
//!
//! **Out**: a trajectory as states `X Y Z X_DOT Y_DOT Z_DOT` (km, km/s) in
//! `REF_FRAME = ITRF` (or an inertial frame, [`OemWriteOptions::frame`]) about
//! `CENTER_NAME = EARTH`, `TIME_SYSTEM = UTC`, and optionally the 6×6 covariance of the
//! first state in the same frame (ITRF's mapped by the linear map [R 0; Ṙ R] of
//! [`earth_orientation::from_itrf_jacobian`]). The model's
//! positions over its sphere convert exactly to Earth-fixed Cartesian coordinates
//! (`geodesy::spherical_to_ecef_km`, `state_velocity_ecef_km_s`: the state is
//! Earth-relative in every model, so its velocity is the ITRF velocity);
//! [`ecef_jacobian`] is the exact Jacobian of that conversion, through which a
//! covariance of (v, gamma, psi, h, lat, lon) becomes one of (x, y, z, ẋ, ẏ, ż):
//! P = J C Jᵀ.
//!
//! **In**: an ephemeris from another tracker as a position track. Earth-fixed frames
//! (`ITRF`, `ITRF-93`, `ITRF-97`, `ITRF2000`, ..., `ITRF2020`, `EFG`) as they are;
//! `EME2000` (`J2000`), `GCRF`, `ICRF` and `TEME` converted to ITRF at each state's
//! epoch ([`crate::earth_orientation`]: IAU 2006/2000A with the bundled IERS EOP); other
//! frames (TOD, MOD, ...) are refused by name. Velocities are not used. A covariance block gives the per-point
//! sigmas of the states nearest it in time: its 3×3 position part, rotated into the
//! local (east, north, up) frame of the model sphere at the point
//! (`COV_REF_FRAME` Earth-fixed, or `RTN`/`RSW`/`RIC` and `TNW` from that state's
//! position and velocity), gives `sigma_v = sqrt(P_uu)` and
//! `sigma_h = sqrt((P_ee + P_nn) / 2)`. The fit weighs north and east with one sigma
//! and no correlation: this keeps each point's expected chi-square (3) and its
//! vertical weight exactly, and replaces the horizontal error ellipse by a circle of
//! the same mean variance (an elongated ellipse's long axis gets too much weight, its
//! short axis too little) and drops the horizontal-vertical correlations.

use std::path::Path;

use ccsds_ndm::common::{OdmHeader, StateVectorAcc};
use ccsds_ndm::messages::oem::{
    Oem, OemBody, OemCovarianceMatrix, OemData, OemMetadata, OemSegment,
};
use ccsds_ndm::traits::Ndm;
use ccsds_ndm::types::{
    Position, PositionCovariance, PositionVelocityCovariance, Velocity, VelocityCovariance,
};
use hifitime::{Epoch, TimeScale};
use nalgebra::{Matrix3, Matrix6, Vector3};

use super::{
    check_xml_syntax, encoding_of, format_epoch, ndm_error, parse_epoch, time_scale,
    with_xml_root_attributes, Encoding, Lines,
};
use crate::earth_orientation::{self, Inertial};
use crate::error::InputError;
use crate::geodesy;
use crate::limits::{self, PositionFix, Quantity};
use crate::model::state::idx;
use crate::track::types::{Geodetic, Observation, Track};

/// One state of an ephemeris: time after the epoch, Earth-fixed position and velocity.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct EcefState {
    /// Seconds after the message's epoch.
    pub t_s: f64,
    /// ITRF position (km).
    pub p_km: [f64; 3],
    /// ITRF velocity (km/s).
    pub v_km_s: [f64; 3],
}

/// The Earth-fixed position and velocity of the model state
/// `x = [v, gamma, psi, h, lat, lon]` (idx order) over a sphere of radius
/// `radius_km`.
pub fn ecef_of_state(x: &[f64; 6], radius_km: f64) -> ([f64; 3], [f64; 3]) {
    (
        geodesy::state_position_ecef_km(x, radius_km),
        geodesy::state_velocity_ecef_km_s(x),
    )
}

/// The exact Jacobian ∂(x, y, z, ẋ, ẏ, ż) / ∂(v, gamma, psi, h, lat, lon) of
/// [`ecef_of_state`] (columns in idx order; km, km/s over km/s, rad, km).
///
/// With the sphere's local frame e, n, u at (lat, lon) (`geodesy::enu_rows`),
/// p = (R + h) u and v_ecef = v cos γ sin ψ e + v cos γ cos ψ n + v sin γ u:
/// ∂p/∂h = u, ∂p/∂lat = (R + h) n, ∂p/∂lon = (R + h) cos lat e; ∂u/∂lat = n,
/// ∂n/∂lat = −u, ∂e/∂lat = 0, ∂e/∂lon = sin lat n − cos lat u, ∂n/∂lon = −sin lat e,
/// ∂u/∂lon = cos lat e.
pub fn ecef_jacobian(x: &[f64; 6], radius_km: f64) -> Matrix6<f64> {
    use idx::*;
    let (sl, cl) = x[LAT].sin_cos();
    let (sg, cg) = x[GAMMA].sin_cos();
    let (sp, cp) = x[PSI].sin_cos();
    let rows = geodesy::enu_rows(x[LAT], x[LON]);
    let e = Vector3::from(rows[0]);
    let n = Vector3::from(rows[1]);
    let u = Vector3::from(rows[2]);
    let r = radius_km + x[H];
    let v = x[V];
    let (ve, vn, vu) = (v * cg * sp, v * cg * cp, v * sg);
    let mut j = Matrix6::zeros();
    let mut set = |col: usize, dp: Vector3<f64>, dv: Vector3<f64>| {
        for i in 0..3 {
            j[(i, col)] = dp[i];
            j[(3 + i, col)] = dv[i];
        }
    };
    let zero = Vector3::zeros();
    set(V, zero, e * (cg * sp) + n * (cg * cp) + u * sg);
    set(
        GAMMA,
        zero,
        e * (-v * sg * sp) + n * (-v * sg * cp) + u * (v * cg),
    );
    set(PSI, zero, e * (v * cg * cp) + n * (-v * cg * sp));
    set(H, u, zero);
    set(LAT, n * r, n * vu - u * vn);
    set(
        LON,
        e * (r * cl),
        n * (ve * sl) - u * (ve * cl) + e * (vu * cl - vn * sl),
    );
    j
}

/// How to write an OEM.
#[derive(Clone, Debug, PartialEq)]
pub struct OemWriteOptions {
    /// `OBJECT_NAME`.
    pub object_name: String,
    /// `OBJECT_ID` (an international designator where known).
    pub object_id: String,
    /// `ORIGINATOR`.
    pub originator: String,
    /// `CREATION_DATE` (UTC).
    pub creation: Epoch,
    /// Header comments.
    pub comments: Vec<String>,
    /// KVN or XML.
    pub encoding: Encoding,
    /// `REF_FRAME`: None for ITRF, or an inertial frame the states (and the
    /// covariance, through the same linear map) are converted to.
    pub frame: Option<Inertial>,
}

/// The 21 lower-triangular entries of a 6×6 matrix, row by row (502.0-B-3 §5.2.5:
/// CX_X; CY_X CY_Y; CZ_X CZ_Y CZ_Z; CX_DOT_X ... CX_DOT_X_DOT; ...).
pub fn lower_triangle(m: &Matrix6<f64>) -> [f64; 21] {
    let mut out = [0.0; 21];
    let mut k = 0;
    for i in 0..6 {
        for j in 0..=i {
            out[k] = 0.5 * (m[(i, j)] + m[(j, i)]);
            k += 1;
        }
    }
    out
}

/// The covariance block of the crate's OEM model from a 6×6 matrix (km², km²/s,
/// km²/s²).
fn oem_covariance(
    epoch: ccsds_ndm::types::Epoch,
    frame: &str,
    m: &Matrix6<f64>,
    comment: Vec<String>,
) -> OemCovarianceMatrix {
    let c = lower_triangle(m);
    let p = |x: f64| PositionCovariance::new(x, None);
    let pv = |x: f64| PositionVelocityCovariance::new(x, None);
    let vv = |x: f64| VelocityCovariance::new(x, None);
    OemCovarianceMatrix {
        comment,
        epoch,
        cov_ref_frame: Some(frame.to_string()),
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

/// Writes `states` (ITRF, at `t_s` after `epoch0`) as a one-segment OEM in UTC, in
/// ITRF or the inertial frame `o.frame`, with `covariance` (given in ITRF, km and
/// km/s) at the first state's epoch if given, in the same frame.
pub fn write_oem(
    epoch0: Epoch,
    states: &[EcefState],
    covariance: Option<(&Matrix6<f64>, Vec<String>)>,
    o: &OemWriteOptions,
    out: &mut dyn std::io::Write,
) -> std::io::Result<()> {
    let other = |m: String| std::io::Error::other(m);
    if states.is_empty() {
        return Err(other("an OEM needs at least one state".into()));
    }
    let ep = |t_s: f64| -> std::io::Result<ccsds_ndm::types::Epoch> {
        format_epoch(super::epoch_plus(epoch0, t_s), TimeScale::UTC)
            .parse()
            .map_err(|e| other(format!("{e}")))
    };
    let (t_first, t_last) = (states[0].t_s, states[states.len() - 1].t_s);
    let frame_name = o.frame.map_or("ITRF", Inertial::ccsds_name);
    let mut comments = o.comments.clone();
    if let Some(f) = o.frame {
        comments.push(format!(
            "states and covariance converted from ITRF to {} (IAU 2006/2000A, satkit 0.24.2, IERS EOP finals2000A bundled with reentry-fit)",
            f.ccsds_name()
        ));
        comments.extend(earth_orientation::coverage_note(super::epoch_plus(
            epoch0, t_last,
        )));
    }
    let metadata = OemMetadata::builder()
        .object_name(o.object_name.clone())
        .object_id(o.object_id.clone())
        .center_name("EARTH")
        .ref_frame(frame_name)
        .time_system("UTC")
        .start_time(ep(t_first)?)
        .useable_start_time(ep(t_first)?)
        .useable_stop_time(ep(t_last)?)
        .stop_time(ep(t_last)?)
        .build();
    let mut state_vector = Vec::with_capacity(states.len());
    for s in states {
        let (p, v) = match o.frame {
            Some(f) => {
                earth_orientation::from_itrf(f, super::epoch_plus(epoch0, s.t_s), s.p_km, s.v_km_s)
                    .map_err(other)?
            }
            None => (s.p_km, s.v_km_s),
        };
        state_vector.push(StateVectorAcc {
            epoch: ep(s.t_s)?,
            x: Position::new(p[0], None),
            y: Position::new(p[1], None),
            z: Position::new(p[2], None),
            x_dot: Velocity::new(v[0], None),
            y_dot: Velocity::new(v[1], None),
            z_dot: Velocity::new(v[2], None),
            x_ddot: None,
            y_ddot: None,
            z_ddot: None,
        });
    }
    let covariance_matrix = match covariance {
        Some((m, comment)) => {
            let m = match o.frame {
                Some(f) => {
                    let j = earth_orientation::from_itrf_jacobian(
                        f,
                        super::epoch_plus(epoch0, t_first),
                    )
                    .map_err(other)?;
                    j * m * j.transpose()
                }
                None => *m,
            };
            vec![oem_covariance(ep(t_first)?, frame_name, &m, comment)]
        }
        None => Vec::new(),
    };
    let oem = Oem::builder()
        .header(
            OdmHeader::builder()
                .comment(comments)
                .creation_date(ep_abs(o.creation)?)
                .originator(o.originator.clone())
                .build(),
        )
        .body(
            OemBody::builder()
                .segment(vec![OemSegment {
                    metadata,
                    data: OemData::builder()
                        .state_vector(state_vector)
                        .covariance_matrix(covariance_matrix)
                        .build(),
                }])
                .build(),
        )
        .build();
    let text = match o.encoding {
        Encoding::Kvn => oem.to_kvn().map(|t| super::with_kvn_comments_wrapped(&t)),
        Encoding::Xml => oem.to_xml().map(|x| with_xml_root_attributes(&x, "oem")),
    }
    .map_err(|e| other(e.to_string()))?;
    out.write_all(text.as_bytes())
}

/// A UTC epoch as the crate's epoch text.
pub(crate) fn ep_abs(e: Epoch) -> std::io::Result<ccsds_ndm::types::Epoch> {
    format_epoch(e, TimeScale::UTC)
        .parse()
        .map_err(|e| std::io::Error::other(format!("{e}")))
}

/// Whether `frame` is an Earth-fixed frame this reader takes (ITRF realizations, EFG).
fn earth_fixed(frame: &str) -> bool {
    let f = frame.trim().to_ascii_uppercase();
    f.starts_with("ITRF") || f == "EFG"
}

/// A position track read from an OEM, and notes for the user.
#[derive(Clone, Debug, PartialEq)]
pub struct OemTrack {
    /// The track (t = 0 at the first state).
    pub track: Track,
    /// What the reader did that the user should know.
    pub notes: Vec<String>,
}

/// Reads an OEM file (KVN or XML) as a position track; see the module documentation.
/// `radius_km` is the model sphere's.
pub fn read_oem(path: &Path, radius_km: f64) -> Result<OemTrack, InputError> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        InputError::whole_file(path, format!("cannot read orbit ephemeris message: {e}"))
    })?;
    parse_oem(path, &text, radius_km)
}

/// A state of the message, in the order read.
struct Pt {
    epoch: Epoch,
    /// ITRF position (km) and velocity (km/s).
    p: [f64; 3],
    v: [f64; 3],
    /// The state as given, when the segment's frame is inertial (its RTN and TNW
    /// covariance axes are built from it).
    inertial: Option<(Inertial, [f64; 3], [f64; 3])>,
    line: usize,
    /// Its segment's index.
    seg: usize,
    /// The covariance it takes its sigmas from (an index into the covariances).
    cov: Option<usize>,
}

/// A position covariance of the message.
struct Cov {
    epoch: Epoch,
    /// The position block (km²).
    p: Matrix3<f64>,
    /// The frame it is given in.
    frame: String,
    line: usize,
}

/// Parses the OEM `text`; `path` names it in errors.
pub fn parse_oem(path: &Path, text: &str, radius_km: f64) -> Result<OemTrack, InputError> {
    let enc = encoding_of(text);
    if enc == Encoding::Xml {
        check_xml_syntax(path, text)?;
    }
    let prepared = super::text::prepare(path, text, "oem")?;
    if enc == Encoding::Kvn {
        check_kvn_covariance(path, &prepared)?;
    }
    let text = prepared.text.as_str();
    let oem = match enc {
        Encoding::Xml => Oem::from_xml(text),
        Encoding::Kvn => Oem::from_kvn(text),
    }
    .map_err(|e| prepared.place(ndm_error(path, text, &e)))?;
    let lines = prepared.lines();
    let mut notes = prepared.notes.clone();
    let mut pts: Vec<Pt> = Vec::new();
    let mut covs: Vec<Cov> = Vec::new();
    for (k, seg) in oem.body.segment.iter().enumerate() {
        read_segment(path, &lines, k, seg, &mut pts, &mut covs, &mut notes)?;
    }
    if pts.is_empty() {
        // Every state outside its segment's useable span: say so (their notes).
        let why = notes
            .iter()
            .filter(|n| n.contains("outside USEABLE_START_TIME"))
            .cloned()
            .collect::<Vec<_>>();
        return Err(InputError::whole_file(
            path,
            if why.is_empty() {
                "the ephemeris has no states".to_string()
            } else {
                format!("the ephemeris has no states to read: {}", why.join("; "))
            },
        ));
    }
    merge_segments(path, &mut pts, &mut notes)?;
    assign_covariances(&mut pts, &covs, &mut notes);
    let e0 = pts[0].epoch;
    let points = pts
        .iter()
        .map(|pt| observation(path, pt, &covs, e0, radius_km))
        .collect::<Result<Vec<_>, _>>()?;
    Ok(OemTrack {
        track: Track {
            epoch_utc: Some(super::track_epoch_text(e0)),
            ..super::tdm::ccsds_track(path, points)
        },
        notes,
    })
}

/// Checks the rows of each KVN covariance block: row i of the lower triangle holds
/// i numbers (502.0-B-3 §5.2.5). The crate points at `COVARIANCE_START` for a short
/// or long row; this names the row.
fn check_kvn_covariance(path: &Path, p: &super::text::Prepared) -> Result<(), InputError> {
    let mut row: Option<usize> = None;
    for (i, line) in p.text.lines().enumerate() {
        let key = line
            .split([' ', '='])
            .next()
            .unwrap_or("")
            .to_ascii_uppercase();
        match key.as_str() {
            "COVARIANCE_START" | "COVARIANCE_STOP" => {
                row = None;
                continue;
            }
            "EPOCH" => {
                row = Some(0);
                continue;
            }
            "COV_REF_FRAME" | "COMMENT" => continue,
            _ => {}
        }
        let Some(r) = row.as_mut() else { continue };
        *r += 1;
        let n = line.split_whitespace().count();
        if *r > 6 || n != *r {
            let msg = if *r > 6 {
                format!("a seventh covariance row ({n} values): a block is EPOCH, COV_REF_FRAME (optional) and six rows")
            } else {
                format!(
                    "covariance row {r} has {n} value(s), expected {r} (the lower triangle, row by row: 502.0-B-3 §5.2.5)"
                )
            };
            return Err(p.place(InputError::at_line(path, i + 1, Some(1), msg)));
        }
    }
    Ok(())
}

/// Two states of one epoch closer than this (km) are one state written twice.
const REPEAT_KM: f64 = 1e-3;

/// Reads segment `k`: its metadata checked, its states and covariances appended.
fn read_segment(
    path: &Path,
    lines: &Lines,
    k: usize,
    seg: &OemSegment,
    pts: &mut Vec<Pt>,
    covs: &mut Vec<Cov>,
    notes: &mut Vec<String>,
) -> Result<(), InputError> {
    let m = &seg.metadata;
    let at = |key: &str, msg: String| InputError::at_line(path, lines.meta(k, key), None, msg);
    if !m.center_name.trim().eq_ignore_ascii_case("EARTH") {
        return Err(at(
            "CENTER_NAME",
            format!("CENTER_NAME = {}: only EARTH is read", m.center_name),
        ));
    }
    let inertial = Inertial::from_ccsds(&m.ref_frame);
    if !earth_fixed(&m.ref_frame) && inertial.is_none() {
        return Err(at(
            "REF_FRAME",
            format!("REF_FRAME = {}: read are the Earth-fixed frames (ITRF, ITRF2014, ..., EFG) and the inertial EME2000 (J2000), GCRF, ICRF and TEME (converted to ITRF: docs/ccsds.md)", m.ref_frame),
        ));
    }
    if let Some(f) = inertial {
        notes.push(format!(
            "segment {}: REF_FRAME = {} converted to ITRF at each state's epoch (IAU 2006/2000A, satkit 0.24.2, with the bundled IERS EOP: docs/ccsds.md)",
            k + 1,
            f.ccsds_name()
        ));
    }
    if m.ref_frame_epoch.is_some() {
        notes.push(format!(
            "segment {}: REF_FRAME_EPOCH ignored (an Earth-fixed frame)",
            k + 1
        ));
    }
    let scale = time_scale(&m.time_system).ok_or_else(|| {
        at(
            "TIME_SYSTEM",
            format!(
                "TIME_SYSTEM = {}: only UTC, TAI, GPS and TT are read",
                m.time_system
            ),
        )
    })?;
    // The span the ephemeris is meant for (502.0-B-3 §5.2.3): states outside it
    // (a propagation's lead-in, an overlap with the next segment) are not read.
    let useable = |key: &str, e: &Option<ccsds_ndm::types::Epoch>| {
        e.as_ref()
            .map(|e| parse_epoch(e.as_str(), scale).map_err(|m| at(key, format!("{key}: {m}"))))
            .transpose()
    };
    let from = useable("USEABLE_START_TIME", &m.useable_start_time)?;
    let to = useable("USEABLE_STOP_TIME", &m.useable_stop_time)?;
    let mut outside = 0usize;
    for (j, s) in seg.data.state_vector.iter().enumerate() {
        let line = lines.data(k, j);
        let epoch = parse_epoch(s.epoch.as_str(), scale)
            .map_err(|e| InputError::at_line(path, line, None, e))?;
        if from.is_some_and(|f| super::seconds_between(f, epoch) < 0.0)
            || to.is_some_and(|t| super::seconds_between(epoch, t) < 0.0)
        {
            outside += 1;
            continue;
        }
        let p = [s.x.value, s.y.value, s.z.value];
        let v = [s.x_dot.value, s.y_dot.value, s.z_dot.value];
        if !p.iter().chain(&v).all(|x| x.is_finite()) {
            return Err(InputError::at_line(
                path,
                line,
                None,
                "a state value is not finite",
            ));
        }
        if (p[0] * p[0] + p[1] * p[1] + p[2] * p[2]).sqrt() < 1000.0 {
            return Err(InputError::at_line(path, line, None, "a position less than 1000 km from the Earth's centre: not an Earth-fixed position in km"));
        }
        let (p, v, given) = match inertial {
            Some(f) => {
                let (pi, vi) = earth_orientation::to_itrf(f, epoch, p, v)
                    .map_err(|e| InputError::at_line(path, line, None, e))?;
                (pi, vi, Some((f, p, v)))
            }
            None => (p, v, None),
        };
        pts.push(Pt {
            epoch,
            p,
            v,
            inertial: given,
            line,
            seg: k,
            cov: None,
        });
    }
    if inertial.is_some() {
        // Where the segment's epochs stand in the bundled EOP (one note, the worst).
        let seg_pts = &pts[pts
            .len()
            .saturating_sub(seg.data.state_vector.len() - outside)..];
        if let Some(n) = seg_pts
            .iter()
            .rev()
            .chain(seg_pts.iter().take(1))
            .find_map(|pt| earth_orientation::coverage_note(pt.epoch))
        {
            notes.push(format!("segment {}: {n}", k + 1));
        }
    }
    if outside > 0 {
        notes.push(format!(
            "segment {}: {outside} state(s) outside USEABLE_START_TIME..USEABLE_STOP_TIME not read",
            k + 1
        ));
    }
    for (j, c) in seg.data.covariance_matrix.iter().enumerate() {
        let line = lines
            .segments
            .get(k)
            .and_then(|s| s.covariance.get(j))
            .copied()
            .unwrap_or(0);
        let epoch = parse_epoch(c.epoch.as_str(), scale)
            .map_err(|e| InputError::at_line(path, line, None, e))?;
        let frame = c
            .cov_ref_frame
            .clone()
            .unwrap_or_else(|| m.ref_frame.clone());
        let p = Matrix3::new(
            c.cx_x.value,
            c.cy_x.value,
            c.cz_x.value,
            c.cy_x.value,
            c.cy_y.value,
            c.cz_y.value,
            c.cz_x.value,
            c.cz_y.value,
            c.cz_z.value,
        );
        covs.push(Cov {
            epoch,
            p,
            frame,
            line,
        });
    }
    Ok(())
}

/// Merges the segments in time; a state repeated at a segment boundary (same epoch
/// and position) is kept once.
fn merge_segments(
    path: &Path,
    pts: &mut Vec<Pt>,
    notes: &mut Vec<String>,
) -> Result<(), InputError> {
    pts.sort_by(|a, b| super::seconds_between(b.epoch, a.epoch).total_cmp(&0.0));
    let before = pts.len();
    // The same state at a boundary, written twice (to a metre: another frame's
    // round trip, the last digits of another writer): read once.
    let dist = |a: &Pt, b: &Pt| {
        ((a.p[0] - b.p[0]).powi(2) + (a.p[1] - b.p[1]).powi(2) + (a.p[2] - b.p[2]).powi(2)).sqrt()
    };
    pts.dedup_by(|b, a| super::seconds_between(a.epoch, b.epoch) == 0.0 && dist(a, b) <= REPEAT_KM);
    if pts.len() < before {
        notes.push(format!(
            "{} state(s) repeated at segment boundaries (within {} m) read once",
            before - pts.len(),
            REPEAT_KM * 1e3
        ));
    }
    // The same epoch with another position: two solutions of one time, which the
    // fit cannot both believe.
    for w in pts.windows(2) {
        if super::seconds_between(w[0].epoch, w[1].epoch) == 0.0 {
            let d = ((w[1].p[0] - w[0].p[0]).powi(2)
                + (w[1].p[1] - w[0].p[1]).powi(2)
                + (w[1].p[2] - w[0].p[2]).powi(2))
            .sqrt();
            let (first, second) = (w[0].line.min(w[1].line), w[0].line.max(w[1].line));
            let advice = if w[0].seg == w[1].seg {
                "two states of one time in one segment, whose epochs must increase (502.0-B-3, the ephemeris data lines): keep one"
            } else {
                "two ephemerides of one time (overlapping segments); give each segment's USEABLE_START_TIME/USEABLE_STOP_TIME, or keep one"
            };
            return Err(InputError::at_line(
                path,
                second,
                None,
                format!(
                    "this state has the epoch of the state at line {first} and lies {:.3} m from it: {advice}",
                    d * 1e3
                ),
            ));
        }
    }
    Ok(())
}

/// Gives each state the covariance nearest it in time.
fn assign_covariances(pts: &mut [Pt], covs: &[Cov], notes: &mut Vec<String>) {
    if covs.is_empty() {
        return;
    }
    for pt in pts.iter_mut() {
        pt.cov = covs
            .iter()
            .enumerate()
            .min_by(|a, b| {
                super::seconds_between(a.1.epoch, pt.epoch)
                    .abs()
                    .total_cmp(&super::seconds_between(b.1.epoch, pt.epoch).abs())
            })
            .map(|(c, _)| c);
    }
    let exact = pts
        .iter()
        .filter(|p| {
            p.cov
                .is_some_and(|c| super::seconds_between(covs[c].epoch, p.epoch) == 0.0)
        })
        .count();
    if exact < pts.len() {
        notes.push(format!(
            "{} of {} states have no covariance at their own epoch: they take the sigmas of the covariance nearest in time",
            pts.len() - exact,
            pts.len()
        ));
    }
    notes.push("per-point sigmas from the covariance: sigma_v = sqrt(P_up,up), sigma_h = sqrt((P_east,east + P_north,north)/2) in the model sphere's local frame (docs/ccsds.md)".into());
}

/// The observation of state `pt` (t = 0 at `e0`): its position on the model
/// sphere, its sigmas from its covariance in the local frame.
fn observation(
    path: &Path,
    pt: &Pt,
    covs: &[Cov],
    e0: Epoch,
    radius_km: f64,
) -> Result<Observation, InputError> {
    let (lat, lon, alt) = geodesy::ecef_to_spherical(pt.p, radius_km);
    let (sigma_h_km, sigma_v_km) = match pt.cov {
        None => (None, None),
        Some(c) => {
            let Cov {
                p,
                frame,
                line,
                epoch,
            } = &covs[c];
            let rot = frame_to_ecef(frame, pt, *epoch)
                .map_err(|e| InputError::at_line(path, *line, None, e))?
                .ok_or_else(|| {
                    InputError::at_line(path, *line, None, format!("COV_REF_FRAME = {frame}: read are Earth-fixed frames, EME2000, GCRF, ICRF, TEME, and RTN (RSW, RIC) or TNW"))
                })?;
            let enu = Matrix3::from_row_slice(&geodesy::enu_rows(lat, lon).concat());
            let r = enu * rot;
            let local = r * p * r.transpose();
            let (pe, pn, pu) = (local[(0, 0)], local[(1, 1)], local[(2, 2)]);
            if !(pe > 0.0
                && pn > 0.0
                && pu > 0.0
                && pe.is_finite()
                && pn.is_finite()
                && pu.is_finite())
            {
                return Err(InputError::at_line(
                    path,
                    *line,
                    None,
                    "the position covariance is not positive (a variance <= 0 or not finite)",
                ));
            }
            (Some((0.5 * (pe + pn)).sqrt()), Some(pu.sqrt()))
        }
    };
    let fix = PositionFix {
        t_s: super::seconds_between(e0, pt.epoch),
        lat_rad: lat,
        lon_rad: lon,
        alt_km: alt,
        sigma_h_km,
        sigma_v_km,
        line: pt.line,
    };
    limits::position(fix, Geodetic::Sphere, radius_km).map_err(|r| {
        let (line, what) = match r.quantity {
            Quantity::SigmaH | Quantity::SigmaV => (
                pt.cov.map_or(pt.line, |c| covs[c].line),
                "the position sigma from the covariance",
            ),
            Quantity::Altitude => (pt.line, "the altitude above the model sphere"),
            Quantity::Time => (pt.line, "the time after the first state"),
            _ => (pt.line, "the position"),
        };
        InputError::at_line(path, line, None, format!("{what}: {}", r.why))
    })
}

/// The rotation from covariance frame `frame` to ECEF at a state (p, v): identity for
/// Earth-fixed frames; an inertial frame's rotation to ITRF at the covariance's epoch
/// `cov_epoch`; RTN (= RSW = RIC: R = p̂, N = (p × v)^, T = N × R) and TNW
/// (T = v̂, W = (p × v)^, N = W × T) from the state, columns the frame's axes in ECEF.
fn frame_to_ecef(frame: &str, pt: &Pt, cov_epoch: Epoch) -> Result<Option<Matrix3<f64>>, String> {
    let f = frame.trim().to_ascii_uppercase();
    if earth_fixed(&f) {
        return Ok(Some(Matrix3::identity()));
    }
    // An inertial covariance is a statement at its own epoch: rotated to ITRF there,
    // it is then used as an ITRF one (as an ITRF block is for the states near it).
    if let Some(i) = Inertial::from_ccsds(&f) {
        return earth_orientation::rotation_to_itrf(i, cov_epoch).map(Some);
    }
    // RTN and TNW of the state as given: in an inertial segment, its inertial state,
    // the axes then rotated to ITRF.
    let (p, v, to_ecef) = match pt.inertial {
        Some((i, p, v)) => (p, v, earth_orientation::rotation_to_itrf(i, pt.epoch)?),
        None => (pt.p, pt.v, Matrix3::identity()),
    };
    let (p, v) = (Vector3::from(p), Vector3::from(v));
    let w = p.cross(&v).normalize();
    let axes = match f.as_str() {
        "RTN" | "RSW" | "RIC" => {
            let r = p.normalize();
            let t = w.cross(&r);
            Matrix3::from_columns(&[r, t, w])
        }
        "TNW" => {
            let t = v.normalize();
            let n = w.cross(&t);
            Matrix3::from_columns(&[t, n, w])
        }
        _ => return Ok(None),
    };
    Ok(Some(to_ecef * axes))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ecef_jacobian_matches_central_differences() {
        let r = 6378.0;
        let x = [6.9, -0.02, 1.1, 85.0, 0.6, -2.3];
        let j = ecef_jacobian(&x, r);
        let steps = [1e-5, 1e-7, 1e-7, 1e-4, 1e-8, 1e-8];
        for c in 0..6 {
            let f = |s: f64| {
                let mut y = x;
                y[c] += s * steps[c];
                let (p, v) = ecef_of_state(&y, r);
                [p[0], p[1], p[2], v[0], v[1], v[2]]
            };
            let (a, b) = (f(1.0), f(-1.0));
            for i in 0..6 {
                let fd = (a[i] - b[i]) / (2.0 * steps[c]);
                assert!(
                    (fd - j[(i, c)]).abs() <= 1e-6 * (1.0 + fd.abs()),
                    "d[{i}]/d[{c}]: analytic {} fd {fd}",
                    j[(i, c)]
                );
            }
        }
    }

    /// Every point of an ephemeris with a covariance takes sigmas (the one nearest
    /// in time), none without: a track's points all have them or none do.
    #[test]
    fn sigmas_are_every_points_or_none() {
        let r = 6378.0;
        let states: Vec<EcefState> = (0..5)
            .map(|i| {
                let x = [
                    7.0,
                    -0.05,
                    0.9,
                    100.0 - i as f64,
                    0.4,
                    -2.4 + 0.001 * i as f64,
                ];
                let (p, v) = ecef_of_state(&x, r);
                EcefState {
                    t_s: i as f64,
                    p_km: p,
                    v_km_s: v,
                }
            })
            .collect();
        let o = OemWriteOptions {
            object_name: "V".into(),
            object_id: "X".into(),
            originator: "T".into(),
            creation: Epoch::from_gregorian_utc(2026, 1, 1, 0, 0, 0, 0),
            comments: Vec::new(),
            encoding: Encoding::Kvn,
            frame: None,
        };
        let epoch0 = Epoch::from_gregorian_utc(2026, 1, 1, 12, 0, 0, 0);
        let cov = Matrix6::from_diagonal_element(1e-4);
        for with_cov in [false, true] {
            let mut text = Vec::new();
            let c = with_cov.then(|| (&cov, Vec::new()));
            write_oem(epoch0, &states, c, &o, &mut text).unwrap();
            let t = parse_oem(Path::new("t.oem"), &String::from_utf8(text).unwrap(), r)
                .unwrap()
                .track;
            let with = t.points.iter().filter(|p| p.sigma_h_km.is_some()).count();
            assert_eq!(with, if with_cov { t.points.len() } else { 0 });
            assert_eq!(t.points.len(), 5);
        }
    }

    #[test]
    fn lower_triangle_is_row_by_row() {
        let m = Matrix6::from_fn(|i, j| (10 * i.max(j) + i.min(j)) as f64);
        let t = lower_triangle(&m);
        assert_eq!(t[0], 0.0);
        assert_eq!(t[1], 10.0);
        assert_eq!(t[2], 11.0);
        assert_eq!(t[20], 55.0);
    }
}
