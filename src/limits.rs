//! What the readers accept: the ranges outside which a value is refused as bad
//! input instead of being flown or fitted (issue 13, "hostile input"), and the one
//! constructor of each kind of observation that applies them ([`position`],
//! [`radar`], and [`site`] for a radar's site). Every track reader (CSV, MCAP, TDM,
//! OEM, in-memory columns) and `synth` build their observations with these, so a
//! value means the same wherever it comes from; a reader only says where the
//! refused value stands (its column, keyword or field: [`Refused::quantity`]).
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

/// Longest gap between two rows of one track (s): a day, the longest flight a fit
/// flies by default (`scenario::DEFAULT_MAX_FLIGHT_S`), and far longer than a
/// re-entry from 120 km (tens of minutes). Rows a day apart are two tracks.
pub const MAX_TRACK_GAP_S: f64 = 86_400.0;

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
        Err(format!("{what}: {}", outside(x, lo, hi, unit)))
    }
}

/// "`x` `unit` is outside `lo` to `hi` `unit`", the numbers in shortest round-trip
/// form (exponent form for the tiny and the huge).
fn outside(x: f64, lo: f64, hi: f64, unit: &str) -> String {
    let u = if unit.is_empty() {
        String::new()
    } else {
        format!(" {unit}")
    };
    format!("{x:?}{u} is outside {lo:?} to {hi:?}{u}")
}

/// A position sigma (km) in [`MIN_SIGMA_KM`, `MAX_SIGMA_KM`].
pub fn sigma_km(what: &str, x: f64) -> Result<f64, String> {
    in_range(what, x, MIN_SIGMA_KM, MAX_SIGMA_KM, "km")
}

/// A time (s) of at most [`MAX_ABS_TIME_S`] in magnitude.
pub fn time_s(what: &str, x: f64) -> Result<f64, String> {
    in_range(what, x, -MAX_ABS_TIME_S, MAX_ABS_TIME_S, "s")
}

/// The quantity of an observation a constructor refused.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Quantity {
    /// The time.
    Time,
    /// Latitude of a position.
    Latitude,
    /// Longitude of a position.
    Longitude,
    /// Altitude of a position.
    Altitude,
    /// Horizontal 1-sigma of a position.
    SigmaH,
    /// Vertical 1-sigma of a position.
    SigmaV,
    /// Latitude of a radar site.
    SiteLatitude,
    /// Longitude of a radar site.
    SiteLongitude,
    /// Height of a radar site.
    SiteAltitude,
    /// Slant range.
    Range,
    /// Azimuth.
    Azimuth,
    /// Elevation.
    Elevation,
    /// Range rate.
    RangeRate,
    /// 1-sigma of the range.
    SigmaRange,
    /// 1-sigma of the azimuth.
    SigmaAzimuth,
    /// 1-sigma of the elevation.
    SigmaElevation,
    /// 1-sigma of the range rate.
    SigmaRangeRate,
}

/// A value an observation constructor refused: which quantity, and why (the value
/// and the range it must lie in, in the units of the files: degrees, km, km/s, s).
/// The reader prefixes where the value stands.
#[derive(Clone, Debug, PartialEq)]
pub struct Refused {
    /// What was refused.
    pub quantity: Quantity,
    /// Why, e.g. "95 deg is not strictly between -90 and 90 deg".
    pub why: String,
}

impl std::fmt::Display for Refused {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.why)
    }
}

/// An angle (rad) in degrees for a message: to nine decimals, without trailing
/// zeros (a degree value read from a file comes back as it was written).
fn deg(x_rad: f64) -> String {
    let d = x_rad.to_degrees();
    if !d.is_finite() {
        return format!("{d}");
    }
    let r = (d * 1e9).round() / 1e9;
    format!("{r}")
}

/// `x` within `[lo, hi]`, else refused as `q`.
fn within(q: Quantity, x: f64, lo: f64, hi: f64, unit: &str) -> Result<f64, Refused> {
    if x.is_finite() && x >= lo && x <= hi {
        Ok(x)
    } else {
        Err(Refused {
            quantity: q,
            why: outside(x, lo, hi, unit),
        })
    }
}

/// An angle `x_rad` within `[lo_deg, hi_deg]` (inclusive), else refused as `q`.
fn angle_within(q: Quantity, x_rad: f64, lo_deg: f64, hi_deg: f64) -> Result<f64, Refused> {
    let d = x_rad.to_degrees();
    if x_rad.is_finite() && d >= lo_deg && d <= hi_deg {
        Ok(x_rad)
    } else {
        Err(Refused {
            quantity: q,
            why: format!("{} deg is outside {lo_deg} to {hi_deg} deg", deg(x_rad)),
        })
    }
}

/// A latitude strictly inside (-90, 90) deg (the equations are singular at the
/// poles, and a site's local north is not defined there), else refused as `q`.
fn latitude(q: Quantity, x_rad: f64) -> Result<f64, Refused> {
    if x_rad.is_finite() && x_rad.to_degrees().abs() < 90.0 {
        Ok(x_rad)
    } else {
        Err(Refused {
            quantity: q,
            why: format!("{} deg is not strictly between -90 and 90 deg", deg(x_rad)),
        })
    }
}

/// A 1-sigma: `+inf` (no weight: the row is not fitted) or within `[lo, hi]`.
fn sigma_within(q: Quantity, s: f64, lo: f64, hi: f64, unit: &str) -> Result<f64, Refused> {
    if s == f64::INFINITY {
        return Ok(s);
    }
    if s.is_nan() || s <= 0.0 {
        return Err(Refused {
            quantity: q,
            why: format!("a sigma must be > 0 (got {s})"),
        });
    }
    within(q, s, lo, hi, unit)
}

/// A position as a reader or `synth` has it, in the datum its file names: angles
/// in radians, the altitude above the sphere or the ellipsoid.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PositionFix {
    /// Time (s).
    pub t_s: f64,
    /// Latitude (rad): geocentric on the sphere, or WGS-84 geodetic.
    pub lat_rad: f64,
    /// Longitude (rad).
    pub lon_rad: f64,
    /// Altitude above the sphere, or height above the ellipsoid (km).
    pub alt_km: f64,
    /// Horizontal 1-sigma (km), if given.
    pub sigma_h_km: Option<f64>,
    /// Vertical 1-sigma (km), if given.
    pub sigma_v_km: Option<f64>,
    /// Where it stands in its source (a 1-based line or row; 0 if made in memory).
    pub line: usize,
}

/// The observation of a position: time within [`MAX_ABS_TIME_S`], latitude
/// strictly inside (-90, 90) deg, longitude in [`LON_RANGE_DEG`], altitude in
/// [`ALT_RANGE_KM`] above its datum, sigmas in [`MIN_SIGMA_KM`, `MAX_SIGMA_KM`];
/// WGS-84 positions converted exactly (through Earth-fixed Cartesian coordinates)
/// to the model sphere of `radius_km`.
pub fn position(
    fix: PositionFix,
    datum: crate::track::types::Geodetic,
    radius_km: f64,
) -> Result<crate::track::types::Observation, Refused> {
    use Quantity::*;
    within(Time, fix.t_s, -MAX_ABS_TIME_S, MAX_ABS_TIME_S, "s")?;
    let (lon_lo, lon_hi) = LON_RANGE_DEG;
    let (alt_lo, alt_hi) = ALT_RANGE_KM;
    let (mut lat, mut lon, mut alt) = (
        latitude(Latitude, fix.lat_rad)?,
        angle_within(Longitude, fix.lon_rad, lon_lo, lon_hi)?,
        within(Altitude, fix.alt_km, alt_lo, alt_hi, "km")?,
    );
    let sigma = |q, s: Option<f64>| {
        s.map(|s| {
            if s.is_finite() {
                sigma_within(q, s, MIN_SIGMA_KM, MAX_SIGMA_KM, "km")
            } else {
                Err(Refused {
                    quantity: q,
                    why: format!("a sigma must be a finite number of km (got {s})"),
                })
            }
        })
        .transpose()
    };
    let sigma_h_km = sigma(SigmaH, fix.sigma_h_km)?;
    let sigma_v_km = sigma(SigmaV, fix.sigma_v_km)?;
    if datum == crate::track::types::Geodetic::Wgs84 {
        let p = crate::geodesy::wgs84_to_ecef_km(lat, lon, alt);
        (lat, lon, alt) = crate::geodesy::ecef_to_spherical(p, radius_km);
    }
    Ok(crate::track::types::Observation {
        t_s: fix.t_s,
        lat_rad: lat,
        lon_rad: lon,
        alt_km: alt,
        sigma_h_km,
        sigma_v_km,
        line: fix.line,
        radar: None,
    })
}

/// A radar site at WGS-84 geodetic latitude `lat_rad` (strictly inside (-90, 90)
/// deg), longitude `lon_rad` (in [`LON_RANGE_DEG`]) and height `alt_km` above the
/// ellipsoid (in [`ALT_RANGE_KM`]).
pub fn site(lat_rad: f64, lon_rad: f64, alt_km: f64) -> Result<crate::geodesy::Site, Refused> {
    use Quantity::*;
    let (lon_lo, lon_hi) = LON_RANGE_DEG;
    let (alt_lo, alt_hi) = ALT_RANGE_KM;
    Ok(crate::geodesy::Site::wgs84(
        latitude(SiteLatitude, lat_rad)?,
        angle_within(SiteLongitude, lon_rad, lon_lo, lon_hi)?,
        within(SiteAltitude, alt_km, alt_lo, alt_hi, "km")?,
    ))
}

/// A site written `LAT_DEG,LON_DEG,ALT_KM` (WGS-84; `--site`, `--radar`), checked by
/// [`site`]; the message says what is wrong.
pub fn parse_site(text: &str) -> Result<crate::geodesy::Site, String> {
    let v: Vec<f64> = text
        .split(',')
        .map(|x| x.trim().parse::<f64>())
        .collect::<Result<_, _>>()
        .map_err(|_| "not three numbers (expected LAT_DEG,LON_DEG,ALT_KM)".to_string())?;
    let [lat, lon, alt] = v[..] else {
        return Err("not three numbers (expected LAT_DEG,LON_DEG,ALT_KM)".into());
    };
    site(lat.to_radians(), lon.to_radians(), alt).map_err(|r| {
        let what = match r.quantity {
            Quantity::SiteLatitude => "the latitude",
            Quantity::SiteLongitude => "the longitude",
            _ => "the height",
        };
        format!("{what}: {} (expected LAT_DEG,LON_DEG,ALT_KM)", r.why)
    })
}

/// A radar measurement as a reader or `synth` has it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RadarFix {
    /// Time (s).
    pub t_s: f64,
    /// The site (from [`site`]).
    pub site: crate::geodesy::Site,
    /// Slant range (km).
    pub range_km: f64,
    /// Azimuth, clockwise from the site's geodetic north (rad).
    pub az_rad: f64,
    /// Elevation above the site's horizontal plane (rad).
    pub el_rad: f64,
    /// Range rate (km/s), if measured.
    pub range_rate_km_s: Option<f64>,
    /// 1-sigma of range (km), azimuth and elevation (rad), range rate (km/s);
    /// `+inf` for a row that carries no weight (the range rate's when it is not
    /// measured, whatever is given).
    pub sigma: [f64; 4],
    /// Where it stands in its source (a 1-based line or row; 0 if made in memory).
    pub line: usize,
}

/// The observation of a radar measurement, with the position it implies on the
/// model sphere of `radius_km`: time within [`MAX_ABS_TIME_S`], range in
/// (0, [`MAX_RANGE_KM`]], azimuth in [-360, 360] deg, elevation in [-90, 90] deg,
/// range rate within ±[`MAX_RANGE_RATE_KM_S`], each sigma `+inf` or in its range.
pub fn radar(fix: RadarFix, radius_km: f64) -> Result<crate::track::types::Observation, Refused> {
    use Quantity::*;
    within(Time, fix.t_s, -MAX_ABS_TIME_S, MAX_ABS_TIME_S, "s")?;
    let range_km = fix.range_km;
    // NaN: angles only (an optical sensor); the position is triangulated later
    // (`track::angles`) and the range row carries no weight.
    let angles_only = range_km.is_nan();
    if !angles_only && !(range_km > 0.0 && range_km <= MAX_RANGE_KM) {
        return Err(Refused {
            quantity: Range,
            why: format!("a range must be > 0 km and at most {MAX_RANGE_KM} km (got {range_km})"),
        });
    }
    let az_rad = angle_within(Azimuth, fix.az_rad, -360.0, 360.0)?;
    let el_rad = angle_within(Elevation, fix.el_rad, -90.0, 90.0)?;
    let range_rate_km_s = fix
        .range_rate_km_s
        .map(|r| {
            within(
                RangeRate,
                r,
                -MAX_RANGE_RATE_KM_S,
                MAX_RANGE_RATE_KM_S,
                "km/s",
            )
        })
        .transpose()?;
    let [sr, sa, se, srr] = fix.sigma;
    // Angle sigmas are checked in degrees, as the files give them (the bounds
    // come back exactly from radians).
    let angle_sigma = |q, s: f64| {
        sigma_within(
            q,
            s.to_degrees(),
            MIN_SIGMA_ANGLE_DEG,
            MAX_SIGMA_ANGLE_DEG,
            "deg",
        )
        .map(|_| s)
    };
    let sigma = [
        if angles_only {
            f64::INFINITY
        } else {
            sigma_within(SigmaRange, sr, MIN_SIGMA_KM, MAX_SIGMA_KM, "km")?
        },
        angle_sigma(SigmaAzimuth, sa)?,
        angle_sigma(SigmaElevation, se)?,
        if range_rate_km_s.is_some() {
            sigma_within(
                SigmaRangeRate,
                srr,
                MIN_SIGMA_RANGE_RATE_KM_S,
                MAX_SIGMA_RANGE_RATE_KM_S,
                "km/s",
            )?
        } else {
            f64::INFINITY
        },
    ];
    let (lat, lon, alt) = if angles_only {
        (f64::NAN, f64::NAN, f64::NAN)
    } else {
        let p = crate::geodesy::radar_to_ecef_km(&fix.site, range_km, az_rad, el_rad);
        crate::geodesy::ecef_to_spherical(p, radius_km)
    };
    Ok(crate::track::types::Observation {
        t_s: fix.t_s,
        lat_rad: lat,
        lon_rad: lon,
        alt_km: alt,
        sigma_h_km: None,
        sigma_v_km: None,
        line: fix.line,
        radar: Some(crate::track::types::RadarObs {
            site: fix.site,
            range_km,
            az_rad,
            el_rad,
            range_rate_km_s,
            sigma,
        }),
    })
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
