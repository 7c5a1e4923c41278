//! Named tracking stations: a TDM names its participants but gives no coordinates
//! (CCSDS 503.0-B-2 §3.3.2: they belong in the ICD), so they come from the command line
//! (`--site NAME=LAT,LON,ALT`) or a sites file (`--sites FILE.toml`).
//!
//! Sites file: `[[site]]` tables with `name`, `lat_deg`, `lon_deg`, `alt_km` (WGS-84
//! geodetic latitude, longitude, height above the ellipsoid) and optional 1-sigmas
//! `sigma_range_km`, `sigma_angle_deg` (azimuth and elevation) and
//! `sigma_range_rate_km_s`:
//!
//! ```toml
//! [[site]]
//! name = "KWAJALEIN"
//! lat_deg = 9.3947
//! lon_deg = 167.4792
//! alt_km = 0.01
//! sigma_range_km = 0.03
//! sigma_angle_deg = 0.02
//! ```

use std::path::Path;

use serde::Deserialize;
use toml::Spanned;

use crate::error::InputError;
use crate::geodesy::Site;

/// A tracking station with its name (as the TDM's `PARTICIPANT_n` gives it) and its
/// own measurement 1-sigmas, where known.
#[derive(Clone, Debug, PartialEq)]
pub struct NamedSite {
    /// The participant name (compared without regard to case and surrounding blanks).
    pub name: String,
    /// Where it stands (WGS-84).
    pub site: Site,
    /// 1-sigma of range (km), azimuth and elevation (rad), range rate (km/s), if given.
    pub sigma: [Option<f64>; 4],
}

/// Finds the site named `name` (case-insensitive).
pub fn find<'a>(sites: &'a [NamedSite], name: &str) -> Option<&'a NamedSite> {
    sites
        .iter()
        .find(|s| s.name.trim().eq_ignore_ascii_case(name.trim()))
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawFile {
    #[serde(default)]
    site: Vec<RawSite>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSite {
    name: Spanned<String>,
    lat_deg: Spanned<f64>,
    lon_deg: Spanned<f64>,
    alt_km: Spanned<f64>,
    sigma_range_km: Option<Spanned<f64>>,
    sigma_angle_deg: Option<Spanned<f64>>,
    sigma_range_rate_km_s: Option<Spanned<f64>>,
}

/// Reads a sites file (see the module documentation). Errors name the file, line and
/// column: unknown or missing keys, a latitude not strictly between -90 and 90,
/// values not finite, sigmas not > 0, a name given twice.
pub fn read_sites_toml(path: &Path) -> Result<Vec<NamedSite>, InputError> {
    let text = std::fs::read_to_string(path)
        .map_err(|e| InputError::whole_file(path, format!("cannot read sites file: {e}")))?;
    parse_sites_toml(path, &text)
}

/// Parses sites-file text; `path` names it in errors.
pub fn parse_sites_toml(path: &Path, text: &str) -> Result<Vec<NamedSite>, InputError> {
    let raw: RawFile = toml::from_str(text).map_err(|e| match e.span() {
        Some(span) => InputError::at_offset(path, text, span.start, e.message().to_string()),
        None => InputError::whole_file(path, e.message().to_string()),
    })?;
    let at = |offset: usize, msg: String| InputError::at_offset(path, text, offset, msg);
    let mut out: Vec<NamedSite> = Vec::new();
    for s in raw.site {
        let name = s.name.get_ref().trim().to_string();
        if name.is_empty() {
            return Err(at(s.name.span().start, "site name is empty".into()));
        }
        if find(&out, &name).is_some() {
            return Err(at(
                s.name.span().start,
                format!("site `{name}` is given twice"),
            ));
        }
        let finite = |v: &Spanned<f64>, key: &str| -> Result<f64, InputError> {
            let x = *v.get_ref();
            if x.is_finite() {
                Ok(x)
            } else {
                Err(at(
                    v.span().start,
                    format!("{key} must be finite (got {x})"),
                ))
            }
        };
        let lat = finite(&s.lat_deg, "lat_deg")?;
        let lon = finite(&s.lon_deg, "lon_deg")?;
        let alt = finite(&s.alt_km, "alt_km")?;
        let site = crate::limits::site(lat.to_radians(), lon.to_radians(), alt).map_err(|r| {
            let (key, at_) = match r.quantity {
                crate::limits::Quantity::SiteLatitude => ("lat_deg", s.lat_deg.span().start),
                crate::limits::Quantity::SiteLongitude => ("lon_deg", s.lon_deg.span().start),
                _ => ("alt_km", s.alt_km.span().start),
            };
            at(at_, format!("{key}: {}", r.why))
        })?;
        let sigma = |v: &Option<Spanned<f64>>, key: &str| -> Result<Option<f64>, InputError> {
            match v {
                None => Ok(None),
                Some(v) => {
                    let x = finite(v, key)?;
                    if x > 0.0 {
                        Ok(Some(x))
                    } else {
                        Err(at(v.span().start, format!("{key} must be > 0 (got {x})")))
                    }
                }
            }
        };
        let angle = sigma(&s.sigma_angle_deg, "sigma_angle_deg")?.map(f64::to_radians);
        out.push(NamedSite {
            name,
            site,
            sigma: [
                sigma(&s.sigma_range_km, "sigma_range_km")?,
                angle,
                angle,
                sigma(&s.sigma_range_rate_km_s, "sigma_range_rate_km_s")?,
            ],
        });
    }
    Ok(out)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sites_file_reads_and_refuses_unknown_keys_with_their_line() {
        let p = Path::new("sites.toml");
        let s = parse_sites_toml(
            p,
            "[[site]]\nname = \"A\"\nlat_deg = 10\nlon_deg = 20\nalt_km = 0.1\nsigma_angle_deg = 0.02\n\n[[site]]\nname = \"B\"\nlat_deg = -10\nlon_deg = -160\nalt_km = 0\n",
        )
        .unwrap();
        assert_eq!(s.len(), 2);
        assert!((s[0].sigma[1].unwrap() - 0.02f64.to_radians()).abs() < 1e-18);
        assert_eq!(s[1].sigma, [None; 4]);
        assert!(find(&s, " b ").is_some());
        let e = parse_sites_toml(
            p,
            "[[site]]\nname = \"A\"\nlat_deg = 10\nlon_deg = 20\naltitude_km = 0.1\n",
        )
        .unwrap_err();
        assert_eq!(e.line, Some(5), "{e}");
        assert!(e.to_string().contains("altitude_km"), "{e}");
        let e = parse_sites_toml(
            p,
            "[[site]]\nname = \"A\"\nlat_deg = 90\nlon_deg = 20\nalt_km = 0\n",
        )
        .unwrap_err();
        assert_eq!(e.line, Some(3), "{e}");
        let e = parse_sites_toml(
            p,
            "[[site]]\nname = \"A\"\nlat_deg = 9\nlon_deg = 20\nalt_km = 0\nsigma_range_km = 0\n",
        )
        .unwrap_err();
        assert_eq!(e.line, Some(6), "{e}");
    }
}
