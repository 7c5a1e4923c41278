//! A climatology as the fit's base air (docs/model.md, "Climatology base air"): the
//! NRLMSISE-00 model at the track's date and place, tabulated in altitude, for the
//! density correction to correct by as much as the real air departs from it.
//!
//! The model is the `satkit` crate's (0.24.2, MIT), a translation of the C code of
//! NRLMSISE-00 (Picone et al. 2002, J. Geophys. Res. 107(A12), 1468), with its full
//! lower atmosphere (`gtd7d`, below 72.5 km too). It is called without space
//! weather: F10.7 = F10.7a = 150 and Ap = 4, the crate's defaults. Below 100 km the
//! solar and geomagnetic activity move the density by less than 0.15 in ln rho
//! (NRLMSISE-00 at the bundled profiles' indices, up to F10.7 = 250 and Ap = 150,
//! against these); the re-entry's drag is flown below that.
//!
//! Measured against the bundled NRLMSIS 2.0 profiles (another model, at each
//! profile's date, place and indices): within 0.11 in ln rho from 0 to 70 km and
//! within 0.33 from 70 to 130 km (the unit test below asserts 0.12 and 0.35).
//! The exponential air is 0.45 to 0.64 off the same profiles.
//!
//! Hand-written here: only the choice of where and when to take the air. A track
//! flies 10 000 km in 25 minutes, and the air it flies through at 40 km is not
//! the air at its start, so the profile at altitude h is the model's at the time
//! and place the track first comes down to h (above its first point, its first
//! point's; below its last, its last's), unless the user gives one place and time.

use std::sync::Arc;

use hifitime::Epoch;

use crate::error::Error;
use crate::geodesy::{ecef_to_spherical, spherical_to_ecef_km};
use crate::model::atmosphere_table::{AtmosphereTable, TableOrigin};
use crate::track::Track;

/// The table's top (km) and step (km): those of the bundled NRLMSIS 2.0 profiles.
pub const TOP_KM: f64 = 200.0;
/// Altitude step of the table (km).
pub const STEP_KM: f64 = 0.5;

/// The crate's solar and geomagnetic indices, for the report.
pub const INDICES: &str = "F10.7 = F10.7a = 150, Ap = 4";

/// What `--atmosphere nrlmsise00[:UTC[,LAT,LON]]` asks for: the date and the place
/// of the air, each from the track when not given.
#[derive(Clone, Debug, PartialEq)]
pub struct Climatology {
    /// The UTC time of the air (ISO-8601), else the track's epoch plus each
    /// altitude's time.
    pub epoch_utc: Option<String>,
    /// Geodetic latitude and longitude of the air (deg), else where the track
    /// flies each altitude.
    pub place_deg: Option<(f64, f64)>,
    /// `--atmosphere auto`: the climatology for a track that gives its date, the
    /// options' own air for one that does not.
    pub only_if_dated: bool,
}

impl Climatology {
    /// `--atmosphere auto`, the default: NRLMSISE-00 where and when a dated track
    /// flies each altitude, in place of the thesis's exponential air (a base air
    /// the options chose otherwise, US76, a table or none, stays: `replaces`);
    /// an undated track keeps the options' air.
    pub const fn auto() -> Self {
        Climatology {
            epoch_utc: None,
            place_deg: None,
            only_if_dated: true,
        }
    }

    /// Whether this request replaces the base air `atmosphere`: `nrlmsise00`
    /// always; `auto` only the exponential air (the default's), so that a library
    /// caller's US76, table or vacuum is not replaced by the default.
    pub fn replaces(&self, atmosphere: &crate::model::Atmosphere) -> bool {
        !self.only_if_dated || matches!(atmosphere, crate::model::Atmosphere::Exponential { .. })
    }

    /// The request of an `--atmosphere` value, if it names the climatology:
    /// `nrlmsise00`, `nrlmsise00:UTC` or `nrlmsise00:UTC,LAT,LON`, or `auto`.
    pub fn parse(spec: &str) -> Result<Option<Climatology>, Error> {
        if spec == "auto" {
            return Ok(Some(Climatology::auto()));
        }
        let Some(rest) = spec.strip_prefix("nrlmsise00") else {
            return Ok(None);
        };
        let usage = |why: &str| {
            Error::Usage(format!(
                "--atmosphere {spec}: {why}; expected nrlmsise00, nrlmsise00:UTC or nrlmsise00:UTC,LAT,LON (e.g. nrlmsise00:2025-04-15T09:00:00Z,30,-150)"
            ))
        };
        if rest.is_empty() {
            return Ok(Some(Climatology {
                epoch_utc: None,
                place_deg: None,
                only_if_dated: false,
            }));
        }
        let Some(args) = rest.strip_prefix(':') else {
            return Err(usage("not a model name"));
        };
        let parts: Vec<&str> = args.split(',').map(str::trim).collect();
        let epoch = crate::utc::parse_iso(parts[0]).map_err(|e| usage(&e))?;
        let place_deg = match parts.len() {
            1 => None,
            3 => {
                let num = |s: &str, what: &str, limit: f64| match s.parse::<f64>() {
                    Ok(x) if x.is_finite() && x.abs() <= limit => Ok(x),
                    _ => Err(usage(&format!(
                        "{what} '{s}' is not a number within ±{limit}"
                    ))),
                };
                Some((
                    num(parts[1], "latitude", 90.0)?,
                    num(parts[2], "longitude", 360.0)?,
                ))
            }
            _ => return Err(usage("give a time, or a time, a latitude and a longitude")),
        };
        Ok(Some(Climatology {
            epoch_utc: Some(crate::utc::iso_text(epoch)),
            place_deg,
            only_if_dated: false,
        }))
    }

    /// The base air for `track`: NRLMSISE-00 every [`STEP_KM`] from 0 to
    /// [`TOP_KM`], at the time and place this request gives or the track's (see
    /// the module's doc). A track without a date, and no date given, is refused,
    /// or for `auto` keeps the options' air (None).
    pub fn table_for(&self, track: &Track) -> Result<Option<Arc<AtmosphereTable>>, Error> {
        let given = match &self.epoch_utc {
            Some(e) => Some(crate::utc::parse_iso(e).map_err(Error::Usage)?),
            None => None,
        };
        let track_epoch = match &track.epoch_utc {
            Some(e) => Some(crate::utc::parse_iso(e).map_err(Error::Usage)?),
            None => None,
        };
        let Some(epoch) = given.or(track_epoch) else {
            if self.only_if_dated {
                return Ok(None);
            }
            return Err(Error::Usage(format!(
                "--atmosphere nrlmsise00: {} has no date (no time_utc column): give the air's time, nrlmsise00:UTC or nrlmsise00:UTC,LAT,LON",
                track.source.display()
            )));
        };
        if track.points.is_empty() {
            return Err(Error::Usage(
                "--atmosphere nrlmsise00: the track has no points".into(),
            ));
        }
        // A place is given only with a time (`parse`): then one air for all.
        let path = match self.place_deg {
            Some(_) => None,
            None => Some(TrackPath::of(track)),
        };
        let n = (TOP_KM / STEP_KM).round() as usize + 1;
        let (mut alt, mut rho, mut temp) = (Vec::new(), Vec::new(), Vec::new());
        for i in 0..n {
            let h = i as f64 * STEP_KM;
            let (when, lat, lon) = match &path {
                None => {
                    let (lat, lon) = self.place_deg.expect("no path only with a place");
                    (epoch, lat, lon)
                }
                Some(path) => {
                    let (t_s, lat, lon) = path.at(h);
                    // `nrlmsise00:UTC` dates the track's first point.
                    let from = if given.is_some() {
                        t_s - track.points[0].t_s
                    } else {
                        t_s
                    };
                    (crate::utc::epoch_plus(epoch, from), lat, lon)
                }
            };
            let (d, t) = nrlmsise00_kg_m3_k(h, lat, lon, when);
            alt.push(h);
            rho.push(d);
            temp.push(t);
        }
        let rho = smoothed(&rho);
        let label = self.label(track);
        let table = AtmosphereTable::new(label, alt, rho, Some(temp))
            .map_err(|e| Error::Usage(format!("NRLMSISE-00 gave a bad profile: {}", e.message)))?;
        Ok(Some(Arc::new(table.with_origin(TableOrigin::Climatology))))
    }

    /// The table's provenance, short (the report's `base_model`, an RDM's
    /// `ATMOSPHERIC_MODEL`): the rest is [`Climatology::note`].
    pub(crate) fn label(&self, track: &Track) -> String {
        let when = match (&self.epoch_utc, &track.epoch_utc) {
            (Some(e), _) | (None, Some(e)) => e.as_str(),
            (None, None) => "?",
        };
        match self.place_deg {
            Some((lat, lon)) => format!("NRLMSISE-00 at {when}, lat {lat} deg, lon {lon} deg"),
            None => format!("NRLMSISE-00 along the track from {when}"),
        }
    }

    /// Whether a fit of `track` over `atmosphere` would fly this climatology:
    /// it replaces that air ([`Climatology::replaces`]) and the track or the
    /// request is dated (an undated `nrlmsise00` request is refused instead).
    pub fn applies_to(&self, track: &Track, atmosphere: &crate::model::Atmosphere) -> bool {
        self.replaces(atmosphere) && (self.epoch_utc.is_some() || track.epoch_utc.is_some())
    }

    /// What the report's notes say of the base air: why, where, the indices.
    pub fn note(&self) -> String {
        let why = if self.only_if_dated {
            " (--atmosphere auto: the track is dated)"
        } else {
            ""
        };
        let where_ = match self.place_deg {
            Some(_) => "at the one time and place given",
            None => "at each altitude where and when the track flies it (the mean of its points within 2.5 km of knots 5 km apart, linear between)",
        };
        format!(
            "Base air: the NRLMSISE-00 climatology{why} (satkit 0.24.2; {INDICES}, no space weather read), {where_}, ln rho averaged over 4 km; the density correction's prior over it is {} in ln rho (docs/model.md, \"Climatology base air\").",
            crate::fit::density_prior::SIGMA_LN_CLIMATOLOGY
        )
    }
}

/// Altitude spacing (km) of the track's path in altitude ([`TrackPath`]).
const PATH_SPACING_KM: f64 = 5.0;

/// Where and when the track flies each altitude, as a continuous function of
/// altitude: at knots every [`PATH_SPACING_KM`], the mean time and the mean
/// direction of the observations within half a spacing (a knot without any
/// takes its nearest neighbour's: the first point's above the track, the last's
/// below), linear between knots. The first crossing of an altitude would do for
/// a vehicle that only descends, but a skip revisits altitudes 1000 km on, and a
/// jump in the place of the air would be a jump in its density at one altitude,
/// which the table's spline turns into a wiggle of the density's slope (a fit
/// over such a table stalled, "damping exhausted"). The points' altitudes are
/// above the model sphere: on a WGS-84 track they differ from the air's
/// geodetic altitude by up to 21 km toward the poles, where the place is then
/// taken a little early or late along the track (the table's altitude is the
/// air's either way).
struct TrackPath {
    /// Per knot: time (s) and the unit vector of the mean direction.
    knots: Vec<(f64, [f64; 3])>,
}

impl TrackPath {
    fn of(track: &Track) -> TrackPath {
        // A point's time and the unit vector of its direction.
        let at = |p: &crate::track::Observation| {
            (p.t_s, spherical_to_ecef_km(p.lat_rad, p.lon_rad, 0.0, 1.0))
        };
        let n = (TOP_KM / PATH_SPACING_KM).round() as usize + 1;
        let mut sums = vec![(0.0, [0.0; 3], 0usize); n];
        for p in &track.points {
            let k = (p.alt_km / PATH_SPACING_KM).round();
            if (0.0..n as f64).contains(&k) {
                let (t, u) = at(p);
                let s = &mut sums[k as usize];
                s.0 += t;
                (0..3).for_each(|j| s.1[j] += u[j]);
                s.2 += 1;
            }
        }
        // Knots without points: above the highest filled one the first point's,
        // below the lowest the last point's, between the nearest filled below's.
        let top = sums.iter().rposition(|s| s.2 > 0);
        let first = at(&track.points[0]);
        let mut below = at(track.points.last().expect("a track has points"));
        let knots = sums
            .iter()
            .enumerate()
            .map(|(k, &(t, u, c))| {
                if c > 0 {
                    let norm = (u[0] * u[0] + u[1] * u[1] + u[2] * u[2]).sqrt();
                    below = (t / c as f64, u.map(|x| x / norm));
                    below
                } else if top.is_none_or(|top| k > top) {
                    first
                } else {
                    below
                }
            })
            .collect();
        TrackPath { knots }
    }

    /// Time (s), latitude and longitude (deg) of the air at `alt_km`.
    fn at(&self, alt_km: f64) -> (f64, f64, f64) {
        let x = (alt_km / PATH_SPACING_KM).clamp(0.0, (self.knots.len() - 1) as f64);
        let i = (x.floor() as usize).min(self.knots.len() - 2);
        let w = x - i as f64;
        let (t0, a) = self.knots[i];
        let (t1, b) = self.knots[i + 1];
        let v = [0, 1, 2].map(|j| a[j] + w * (b[j] - a[j]));
        let (lat, lon, _) = ecef_to_spherical(v, 0.0);
        (t0 + w * (t1 - t0), lat.to_degrees(), lon.to_degrees())
    }
}

/// Half-width of the smoothing of ln rho (table rows): 2 km.
const SMOOTHING_ROWS: usize = 4;

/// `rho` with ln rho averaged over ±[`SMOOTHING_ROWS`] rows (fewer at the
/// ends, symmetric). NRLMSISE-00 joins its lower and upper atmospheres at
/// 72.5 km with a kink in ln rho (its slope changes by 0.007/km within a
/// row); the table's spline rings about it, and the fit's integrator, adapting
/// its steps to that ringing, makes the cost rough at the tolerance's level:
/// fits over the raw table stalled ("damping exhausted") where fits over an
/// NRLMSIS 2.0 table converged. A 4-km mean moves a scale-height profile by
/// (4 km)² / 24 × |(ln rho)''| < 0.002 in ln rho.
fn smoothed(rho: &[f64]) -> Vec<f64> {
    let ln: Vec<f64> = rho.iter().map(|r| r.ln()).collect();
    let n = ln.len();
    (0..n)
        .map(|i| {
            let w = SMOOTHING_ROWS.min(i).min(n - 1 - i);
            let sum: f64 = ln[i - w..=i + w].iter().sum();
            (sum / (2 * w + 1) as f64).exp()
        })
        .collect()
}

/// NRLMSISE-00's total mass density (kg/m³) and temperature (K) at `alt_km`,
/// geodetic `lat_deg`, `lon_deg`, at `when` (the crate's default indices).
pub fn nrlmsise00_kg_m3_k(alt_km: f64, lat_deg: f64, lon_deg: f64, when: Epoch) -> (f64, f64) {
    let t = crate::earth_orientation::satkit_instant(when);
    satkit::nrlmsise::nrlmsise(alt_km, Some(lat_deg), Some(lon_deg), Some(&t), false)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each bundled NRLMSIS 2.0 profile against NRLMSISE-00 at its date and
    /// place: another model's air, within 0.12 in ln rho to 70 km and 0.35 to
    /// 130 km (what the module's doc states). With the hemispheres swapped (the
    /// season turned over) the test fails: the bounds see a wrong convention.
    #[test]
    fn nrlmsise00_follows_the_bundled_nrlmsis_2_profiles() {
        let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("data/atmospheres");
        let mut files: Vec<_> = std::fs::read_dir(&dir)
            .expect("data/atmospheres is there")
            .map(|e| e.unwrap().path())
            .filter(|p| p.extension().is_some_and(|x| x == "csv"))
            .collect();
        files.sort();
        assert_eq!(files.len(), 6);
        let worst = |path: &std::path::Path, lat_sign: f64| -> (f64, f64) {
            let text = std::fs::read_to_string(path).unwrap();
            let head = text.lines().next().unwrap();
            // "# NRLMSIS 2.0 at 2024-05-11T12:00Z, geodetic lat -20 deg, lon 100 deg, ..."
            let at = head.split(" at ").nth(1).unwrap();
            let when = crate::utc::parse_iso(&format!("{}:00Z", &at[..16])).unwrap();
            let words: Vec<&str> = head.split_whitespace().collect();
            let after = |w: &str| -> f64 {
                let i = words.iter().position(|x| *x == w).unwrap();
                words[i + 1].parse().unwrap()
            };
            let (lat, lon) = (lat_sign * after("lat"), after("lon"));
            let (mut low, mut high) = (0.0_f64, 0.0_f64);
            for line in text.lines().skip(2) {
                let v: Vec<f64> = line.split(',').map(|x| x.parse().unwrap()).collect();
                if v[0] > 130.0 {
                    break;
                }
                let (d, _) = nrlmsise00_kg_m3_k(v[0], lat, lon, when);
                let e = (d / v[1]).ln().abs();
                if v[0] <= 70.0 {
                    low = low.max(e);
                } else {
                    high = high.max(e);
                }
            }
            (low, high)
        };
        let mut swapped_fails = false;
        for path in &files {
            let (low, high) = worst(path, 1.0);
            eprintln!("{}: {low:.3} to 70 km, {high:.3} to 130 km", path.display());
            assert!(low < 0.12, "{}: {low} to 70 km", path.display());
            assert!(high < 0.35, "{}: {high} to 130 km", path.display());
            let (low, high) = worst(path, -1.0);
            swapped_fails |= low >= 0.12 || high >= 0.35;
        }
        assert!(swapped_fails, "the hemispheres swapped still pass");
    }

    #[test]
    fn the_request_is_parsed_or_refused_with_its_form() {
        assert_eq!(Climatology::parse("exponential").unwrap(), None);
        assert!(Climatology::parse("auto").unwrap().unwrap().only_if_dated);
        let c = Climatology::parse("nrlmsise00").unwrap().unwrap();
        assert_eq!(c.epoch_utc, None);
        let c = Climatology::parse("nrlmsise00:2025-04-15T09:00:00Z,30,-150")
            .unwrap()
            .unwrap();
        assert_eq!(c.place_deg, Some((30.0, -150.0)));
        assert!(c.epoch_utc.unwrap().starts_with("2025-04-15T09:00:00"));
        for bad in [
            "nrlmsise00x",
            "nrlmsise00:noon",
            "nrlmsise00:2025-04-15T09:00:00Z,30",
            "nrlmsise00:2025-04-15T09:00:00Z,95,0",
        ] {
            let e = Climatology::parse(bad).unwrap_err().to_string();
            assert!(e.contains("nrlmsise00:UTC,LAT,LON"), "{bad}: {e}");
        }
    }
}
