//! Inertial frames of the CCSDS messages (EME2000, GCRF, ICRF, TEME) to and from the
//! Earth-fixed ITRF the tool works in.
//!
//! The rotation is the `satkit` crate's (0.24.2, MIT/Apache-2.0): the IAU 2006/2000A
//! precession-nutation with the CIO-based chain of the IERS Conventions 2010
//! (GCRF → CIRS → TIRS → ITRF, the Earth rotation angle from UT1, polar motion), the
//! constant frame bias to EME2000 (J2000 mean equator and equinox), and TEME through
//! GMST 1982 (Vallado et al. 2006, eq. 3-90). ICRF is GCRF's axes (the barycentric
//! and geocentric systems differ in origin, not orientation). Velocities carry the
//! Earth's rotation, v_ITRF = R v_GCRF − ω × r (satkit treats polar motion as static,
//! ~1 mm/s).
//!
//! **Earth orientation parameters** (UT1 − UTC, polar motion, dX/dY) come from the IERS
//! `finals2000A.all` bundled in `data/eop/` (observed to 2026-12-03, predicted to
//! 2027-12-10; rows from 2000-01-01), compiled into the binary and loaded once: no file
//! and no network at run time. Measured against the published Vallado example
//! (AAS 06-134): 0.28 m in position (the example holds the day's 0 h EOP, the
//! table is interpolated to the hour; between the inertial frames 2 cm). Without EOP the error would be up to ~0.4 km at
//! the equator (UT1 − UTC up to 0.9 s), so [`coverage_note`] says when an epoch lies
//! past the table's observed rows.

use std::sync::Once;

use hifitime::{Epoch, TimeScale};
use satkit::{Frame, Instant};

/// The bundled IERS EOP table (`data/eop/README.md`).
const FINALS_2000A: &[u8] = include_bytes!("../data/eop/finals2000A.all");

/// An inertial frame a CCSDS message may name.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Inertial {
    /// Mean equator and equinox of J2000.0 (`EME2000`, `J2000`).
    Eme2000,
    /// Geocentric Celestial Reference Frame.
    Gcrf,
    /// International Celestial Reference Frame (the axes of GCRF).
    Icrf,
    /// True equator, mean equinox (the frame of SGP4's states).
    Teme,
}

impl Inertial {
    /// The frame a CCSDS `REF_FRAME` value names (SANA's names; case and blanks
    /// ignored), or None for an Earth-fixed or unknown one.
    pub fn from_ccsds(name: &str) -> Option<Inertial> {
        match name.trim().to_ascii_uppercase().as_str() {
            "EME2000" | "J2000" => Some(Inertial::Eme2000),
            "GCRF" => Some(Inertial::Gcrf),
            "ICRF" => Some(Inertial::Icrf),
            "TEME" => Some(Inertial::Teme),
            _ => None,
        }
    }

    /// Its CCSDS `REF_FRAME` name.
    pub fn ccsds_name(self) -> &'static str {
        match self {
            Inertial::Eme2000 => "EME2000",
            Inertial::Gcrf => "GCRF",
            Inertial::Icrf => "ICRF",
            Inertial::Teme => "TEME",
        }
    }

    fn satkit(self) -> Frame {
        match self {
            Inertial::Eme2000 => Frame::EME2000,
            Inertial::Gcrf => Frame::GCRF,
            Inertial::Icrf => Frame::ICRF,
            Inertial::Teme => Frame::TEME,
        }
    }
}

/// Loads the bundled EOP table into satkit, once per process.
fn load_eop() {
    static ONCE: Once = Once::new();
    ONCE.call_once(|| {
        // Our notes say where an epoch stands in the table; satkit's own one-time
        // warnings (to stderr when no logger is set) would repeat them.
        satkit::earth_orientation_params::disable_eop_time_warning();
        satkit::earth_orientation_params::init_from_bytes(FINALS_2000A)
            .expect("the bundled finals2000A.all parses (a test checks it)");
    });
}

/// satkit's instant of `e` (TAI microseconds since 1970-01-01 TAI).
pub(crate) fn satkit_instant(e: Epoch) -> Instant {
    let origin = Epoch::from_gregorian(1970, 1, 1, 0, 0, 0, 0, TimeScale::TAI);
    let ns = (e.to_time_scale(TimeScale::TAI) - origin).total_nanoseconds();
    Instant::new(((ns + 500) / 1000) as i64)
}

fn vec3(a: [f64; 3]) -> satkit::Vector3 {
    satkit::Vector3::from_array(a)
}

fn arr(v: &satkit::Vector3) -> [f64; 3] {
    [v[0], v[1], v[2]]
}

/// Position (km) and velocity (km/s) at `e` from frame `from` to `to`.
fn transform(
    from: Frame,
    to: Frame,
    e: Epoch,
    p_km: [f64; 3],
    v_km_s: [f64; 3],
) -> Result<([f64; 3], [f64; 3]), String> {
    load_eop();
    let (p, v) = satkit::frametransform::transform_state(
        from,
        to,
        &satkit_instant(e),
        &vec3(p_km),
        &vec3(v_km_s),
    )
    .map_err(|err| format!("{from:?} to {to:?}: {err}"))?;
    Ok((arr(&p), arr(&v)))
}

/// Position (km) and velocity (km/s) in `frame` at `e` as ITRF.
pub fn to_itrf(
    frame: Inertial,
    e: Epoch,
    p_km: [f64; 3],
    v_km_s: [f64; 3],
) -> Result<([f64; 3], [f64; 3]), String> {
    transform(frame.satkit(), Frame::ITRF, e, p_km, v_km_s)
}

/// ITRF position (km) and velocity (km/s) at `e` in `frame`.
pub fn from_itrf(
    frame: Inertial,
    e: Epoch,
    p_km: [f64; 3],
    v_km_s: [f64; 3],
) -> Result<([f64; 3], [f64; 3]), String> {
    transform(Frame::ITRF, frame.satkit(), e, p_km, v_km_s)
}

/// The 6×6 matrix of the linear map (p, v) in ITRF → (p, v) in `frame` at `e`
/// ([R 0; Ṙ R]), each column the map of a unit vector: a covariance P in ITRF is
/// J P Jᵀ in `frame`.
pub fn from_itrf_jacobian(frame: Inertial, e: Epoch) -> Result<nalgebra::Matrix6<f64>, String> {
    let mut j = nalgebra::Matrix6::zeros();
    for c in 0..6 {
        let mut x = [0.0; 6];
        x[c] = 1.0;
        let (p, v) = from_itrf(frame, e, [x[0], x[1], x[2]], [x[3], x[4], x[5]])?;
        for r in 0..3 {
            j[(r, c)] = p[r];
            j[(r + 3, c)] = v[r];
        }
    }
    Ok(j)
}

/// The 3×3 rotation of positions from `frame` to ITRF at `e`.
pub fn rotation_to_itrf(frame: Inertial, e: Epoch) -> Result<nalgebra::Matrix3<f64>, String> {
    let mut m = nalgebra::Matrix3::zeros();
    for c in 0..3 {
        let mut x = [0.0; 3];
        x[c] = 1.0;
        let (p, _) = to_itrf(frame, e, x, [0.0; 3])?;
        for r in 0..3 {
            m[(r, c)] = p[r];
        }
    }
    Ok(m)
}

/// The azimuth and elevation (rad) from `site` of the topocentric direction whose
/// right ascension and declination in `frame` at `e` are `ra_rad`, `dec_rad`: the
/// unit vector turned to ITRF ([`rotation_to_itrf`]), then seen in the site's local
/// frame. Aberration is not removed (the caller's angles are corrected ones).
pub fn radec_to_azel(
    frame: Inertial,
    e: Epoch,
    site: &crate::geodesy::Site,
    ra_rad: f64,
    dec_rad: f64,
) -> Result<(f64, f64), String> {
    let u = [
        dec_rad.cos() * ra_rad.cos(),
        dec_rad.cos() * ra_rad.sin(),
        dec_rad.sin(),
    ];
    let ui = rotation_to_itrf(frame, e)? * nalgebra::Vector3::from(u);
    let s = crate::geodesy::radar_to_ecef_km(site, 0.0, 0.0, 0.0);
    let far = [0, 1, 2].map(|c| s[c] + 1000.0 * ui[c]);
    let (_, az, el) = crate::geodesy::radar_from_ecef(site, far);
    Ok((az, el))
}

/// A note when `e` lies where the bundled EOP are IERS predictions or past the table
/// (held at its last row), with what that costs; None inside the observed rows.
pub fn coverage_note(e: Epoch) -> Option<String> {
    use satkit::earth_orientation_params::{status, EopStatus};
    load_eop();
    let what = match status(&satkit_instant(e)) {
        EopStatus::Observed => return None,
        EopStatus::Predicted => "IERS predictions (observed values end 2026-12-03): UT1 - UTC good to a few ms, positions to metres",
        EopStatus::Extrapolated => "past the bundled table (its last row, 2027-12-10, held): positions may be off by tens to hundreds of metres",
        EopStatus::BeforeTable | EopStatus::NotLoaded => "before the bundled table (it starts 2000-01-01): UT1 = UTC and no polar motion, positions off by up to ~0.4 km",
    };
    Some(format!(
        "Earth orientation at {}: {what} (data/eop/README.md)",
        crate::utc::iso_text(e)
    ))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn epoch(text: &str) -> Epoch {
        crate::utc::parse_iso(text).unwrap()
    }

    /// Vallado, Seago & Seidelmann (AAS 06-134) and Vallado's example 3-15, as
    /// Orekit's `ITRFProviderTest.testAASReferenceLEO` and Skyfield's tests quote
    /// them: one LEO state at 2004-04-06T07:51:28.386009Z in ITRF, GCRF, EME2000 and
    /// TEME. The example holds the day's 0h EOP (UT1 - UTC -0.4399619 s, xp
    /// -0.140682", yp 0.333309"); the bundled table is interpolated between days, so
    /// at 07:51 UT1 - UTC is 0.47 ms earlier and the pole ~1 mas off: 0.28 m at this
    /// point (measured), within the 0.5 m asserted. Between the inertial frames the
    /// Earth's rotation cancels, and the example is matched to 2 cm.
    #[test]
    fn the_vallado_example_is_matched() {
        let e = epoch("2004-04-06T07:51:28.386009Z");
        let itrf = (
            [-1033.4793830, 7901.2952754, 6380.3565958],
            [-3.225636520, -2.872451450, 5.531924446],
        );
        let cases = [
            (
                Inertial::Gcrf,
                [5102.5089579, 6123.0114038, 6378.1369252],
                [-4.743220156, 0.790536497, 5.533755728],
            ),
            (
                Inertial::Eme2000,
                [5102.5090383, 6123.0119758, 6378.1363118],
                [-4.743219766, 0.790536344, 5.533756084],
            ),
            (
                Inertial::Teme,
                [5094.18016210, 6127.64465950, 6380.34453270],
                [-4.746131487, 0.785818041, 5.531931288],
            ),
        ];
        let dist = |a: [f64; 3], b: [f64; 3]| {
            ((a[0] - b[0]).powi(2) + (a[1] - b[1]).powi(2) + (a[2] - b[2]).powi(2)).sqrt()
        };
        for (frame, p, v) in cases {
            let (pi, vi) = to_itrf(frame, e, p, v).unwrap();
            let (dp, dv) = (dist(pi, itrf.0), dist(vi, itrf.1));
            assert!(
                dp < 5e-4 && dv < 5e-7,
                "{frame:?} to ITRF: {dp} km, {dv} km/s"
            );
            let (po, vo) = from_itrf(frame, e, itrf.0, itrf.1).unwrap();
            assert!(
                dist(po, p) < 5e-4 && dist(vo, v) < 5e-7,
                "ITRF to {frame:?}"
            );
            // Round trip.
            let (pb, vb) = to_itrf(frame, e, po, vo).unwrap();
            assert!(dist(pb, itrf.0) < 1e-9 && dist(vb, itrf.1) < 1e-12);
            // From TEME to this frame through ITRF: the Earth's rotation cancels.
            let teme = (
                [5094.18016210, 6127.64465950, 6380.34453270],
                [-4.746131487, 0.785818041, 5.531931288],
            );
            let (pt, vt) = to_itrf(Inertial::Teme, e, teme.0, teme.1).unwrap();
            let (pf, vf) = from_itrf(frame, e, pt, vt).unwrap();
            assert!(
                dist(pf, p) < 2e-5 && dist(vf, v) < 2e-8,
                "TEME to {frame:?}: {} km",
                dist(pf, p)
            );
            // The Jacobian is the same linear map.
            let j = from_itrf_jacobian(frame, e).unwrap();
            let x = nalgebra::Vector6::new(
                itrf.0[0], itrf.0[1], itrf.0[2], itrf.1[0], itrf.1[1], itrf.1[2],
            );
            let y = j * x;
            assert!(dist([y[0], y[1], y[2]], po) < 1e-9 && dist([y[3], y[4], y[5]], vo) < 1e-12);
        }
        // ICRF has GCRF's axes.
        let a = from_itrf(Inertial::Icrf, e, itrf.0, itrf.1).unwrap();
        let b = from_itrf(Inertial::Gcrf, e, itrf.0, itrf.1).unwrap();
        assert!(dist(a.0, b.0) < 1e-9);
        assert_eq!(coverage_note(e), None);
        assert!(coverage_note(epoch("1999-06-01T00:00:00Z"))
            .unwrap()
            .contains("before the bundled table"));
        assert!(coverage_note(epoch("2027-06-01T00:00:00Z"))
            .unwrap()
            .contains("predictions"));
        assert_eq!(Inertial::from_ccsds(" j2000 "), Some(Inertial::Eme2000));
        assert_eq!(Inertial::from_ccsds("ITRF"), None);
    }
}
