//! What the readers accept: the ranges outside which a value is refused as bad
//! input instead of being flown or fitted (issue 13, "hostile input"). Every reader
//! and option check uses these, so a value means the same wherever it comes from.
//!
//! The ranges are wide (they hold every real re-entry track and scenario by orders of
//! magnitude) but finite: a sigma of 1e-300 km makes every residual overflow, a time
//! of 1e300 s leaves no room for a step, a billion rows do not fit in memory. Each
//! bound is documented in docs/formats.md.

/// Largest time (s) of a track row, a scenario's start or end, in magnitude:
/// about 31.7 years, far beyond any flight, and still resolving 1e-7 s.
pub const MAX_ABS_TIME_S: f64 = 1e9;

/// Longest flight a scenario may ask for (`max_flight_s`, `end_t_s - t_s`): 30 days.
pub const MAX_FLIGHT_S: f64 = 30.0 * 86_400.0;

/// Most rows of one trajectory or track written at once (ten million: about 2 GB of
/// CSV): `simulate --step` and `synth --dt` refuse a finer grid.
pub const MAX_OUTPUT_ROWS: f64 = 1e7;

/// Smallest position sigma (km): one millimetre. Below it nothing a sensor reports
/// is meaningful and the whitened residuals of a fit lose their range.
pub const MIN_SIGMA_KM: f64 = 1e-6;
/// Largest position or range sigma (km).
pub const MAX_SIGMA_KM: f64 = 1e4;
/// Smallest angle sigma (deg): 3.6e-6 arcsec.
pub const MIN_SIGMA_ANGLE_DEG: f64 = 1e-9;
/// Largest angle sigma (deg).
pub const MAX_SIGMA_ANGLE_DEG: f64 = 180.0;
/// Smallest range-rate sigma (km/s): 1 µm/s.
pub const MIN_SIGMA_RANGE_RATE_KM_S: f64 = 1e-9;
/// Largest range-rate sigma (km/s).
pub const MAX_SIGMA_RANGE_RATE_KM_S: f64 = 100.0;

/// Largest range-rate magnitude (km/s): more than four times escape speed.
pub const MAX_RANGE_RATE_KM_S: f64 = 50.0;
/// Largest slant range (km): a quarter of the way to the Moon.
pub const MAX_RANGE_KM: f64 = 1e5;
/// Altitudes of a track point, above the sphere or the ellipsoid (km): from a
/// little under the ground (the sphere stands 21 km above the ellipsoid at the
/// poles) to 10 000 km.
pub const ALT_RANGE_KM: (f64, f64) = (-100.0, 10_000.0);
/// Longitudes of a track point (deg): one turn, [-180, 180] (a track crossing the
/// antimeridian goes from 179.9 to -179.9).
pub const LON_RANGE_DEG: (f64, f64) = (-180.0, 180.0);

/// Speeds of a trajectory row (km/s) that `plot` accepts.
pub const SPEED_RANGE_KM_S: (f64, f64) = (0.0, 100.0);

/// Checks that `x` lies in `[lo, hi]`; the message names `what` and the range.
pub fn in_range(what: &str, x: f64, lo: f64, hi: f64, unit: &str) -> Result<f64, String> {
    if x.is_finite() && x >= lo && x <= hi {
        Ok(x)
    } else {
        // Debug: shortest round trip, in exponent form for the tiny and the huge.
        let u = if unit.is_empty() {
            String::new()
        } else {
            format!(" {unit}")
        };
        Err(format!("{what}: {x:?}{u} is outside {lo:?} to {hi:?}{u}"))
    }
}

/// A position sigma (km) in [`MIN_SIGMA_KM`, `MAX_SIGMA_KM`].
pub fn sigma_km(what: &str, x: f64) -> Result<f64, String> {
    in_range(what, x, MIN_SIGMA_KM, MAX_SIGMA_KM, "km")
}

/// A time (s) of at most [`MAX_ABS_TIME_S`] in magnitude.
pub fn time_s(what: &str, x: f64) -> Result<f64, String> {
    in_range(what, x, -MAX_ABS_TIME_S, MAX_ABS_TIME_S, "s")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn ranges_name_the_value_and_the_bounds() {
        assert_eq!(sigma_km("sigma_km", 0.05), Ok(0.05));
        let e = sigma_km("sigma_km", 1e-300).unwrap_err();
        assert!(
            e.contains("1e-300 km") && e.contains("1e-6 to 10000.0 km"),
            "{e}"
        );
        assert!(time_s("t_s", f64::NAN).is_err());
        assert!(time_s("t_s", 1e300).is_err());
        assert_eq!(time_s("t_s", -5.0), Ok(-5.0));
    }
}
