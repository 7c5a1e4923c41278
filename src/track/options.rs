//! What a track file itself may not say, for [`super::load`] and the readers
//! ([`LoadOptions`]): the model sphere, the datum of its positions, radar sites,
//! stations and sigmas; checked alone and against the track read with them.

use crate::ccsds::sites::NamedSite;
use crate::geodesy::Site;

use super::types::{Geodetic, Track};

/// What a track file itself may not say, for [`super::load`] and the readers: the
/// model sphere, the datum of its positions, radar sites, stations and sigmas.
#[derive(Clone, Debug, PartialEq)]
pub struct LoadOptions {
    /// Radius of the model sphere (km).
    pub radius_km: f64,
    /// Datum of geodetic positions; None: as the file's `# datum:` line says, and
    /// WGS-84 when it says nothing (what a sensor writes). `--geodetic` sets it.
    pub geodetic: Option<Geodetic>,
    /// Radar site for a CSV track without `site_*` columns (`--site LAT,LON,ALT`).
    pub site: Option<Site>,
    /// The stations of a TDM, by participant name (`--site NAME=LAT,LON,ALT`,
    /// `--sites FILE.toml`).
    pub stations: Vec<NamedSite>,
    /// Radar 1-sigmas overriding the file's: range (km), azimuth and elevation
    /// (rad), range rate (km/s).
    pub radar_sigma: [Option<f64>; 4],
    /// Keep only the points at or after this time (s, the track's `t_s`):
    /// `--t-start`.
    pub t_start_s: Option<f64>,
    /// Keep only the points at or before this time (s): `--t-end`, to predict the
    /// impact from what was seen up to then.
    pub t_end_s: Option<f64>,
    /// What a TDM's two-way `RANGE` counts (`--two-way-range`).
    pub two_way_range: crate::ccsds::tdm::TwoWayRange,
}

impl Default for LoadOptions {
    fn default() -> Self {
        LoadOptions {
            radius_km: crate::model::constants::EARTH_RADIUS_KM,
            geodetic: None,
            site: None,
            stations: Vec::new(),
            radar_sigma: [None; 4],
            t_start_s: None,
            t_end_s: None,
            two_way_range: crate::ccsds::tdm::TwoWayRange::Half,
        }
    }
}

impl LoadOptions {
    /// Keeps the points of `track` inside [`t_start_s`, `t_end_s`], with a note;
    /// fewer than two left is an error naming the span.
    pub(crate) fn window(&self, track: &mut Track) -> Result<(), crate::error::Error> {
        if self.t_start_s.is_none() && self.t_end_s.is_none() {
            return Ok(());
        }
        let (lo, hi) = (
            self.t_start_s.unwrap_or(f64::NEG_INFINITY),
            self.t_end_s.unwrap_or(f64::INFINITY),
        );
        let (t0, t1) = track.span_s();
        let before = track.points.len();
        track.points.retain(|p| p.t_s >= lo && p.t_s <= hi);
        let kept = track.points.len();
        if kept < 2 {
            return Err(crate::error::Error::Usage(format!(
                "--t-start/--t-end keep {kept} of the {before} points of {} (its times run from {t0} to {t1} s)",
                track.source.display()
            )));
        }
        let (k0, k1) = track.span_s();
        track.notes.push(format!(
            "Part of the track fitted (--t-start/--t-end): {kept} of its {before} points, t = {k0} to {k1} s of {t0} to {t1} s."
        ));
        Ok(())
    }

    /// Checks the options alone (the radius and every radar sigma positive and
    /// finite, in the range a file's may have): the messages name the command-line
    /// options that set the fields.
    pub fn validate(&self) -> Result<(), crate::error::Error> {
        use crate::error::Error;
        use crate::limits;
        if !(self.radius_km.is_finite() && self.radius_km > 0.0) {
            return Err(Error::Usage(format!(
                "the model sphere's radius must be a positive number of km (got {})",
                self.radius_km
            )));
        }
        let names = [
            "--sigma-range-km",
            "--sigma-angle-deg",
            "--sigma-angle-deg",
            "--sigma-range-rate-km-s",
        ];
        for (k, s) in self.radar_sigma.iter().enumerate() {
            let Some(s) = *s else { continue };
            // Angles are held in radians and given in degrees (to nine decimals,
            // as written).
            let given = if k == 1 || k == 2 {
                (s.to_degrees() * 1e9).round() / 1e9
            } else {
                s
            };
            if !(given.is_finite() && given > 0.0) {
                return Err(Error::Usage(format!(
                    "{} must be a positive number (got {given})",
                    names[k]
                )));
            }
            let (lo, hi, unit) = match k {
                0 => (limits::MIN_SIGMA_KM, limits::MAX_SIGMA_KM, "km"),
                1 | 2 => (
                    limits::MIN_SIGMA_ANGLE_DEG,
                    limits::MAX_SIGMA_ANGLE_DEG,
                    "deg",
                ),
                _ => (
                    limits::MIN_SIGMA_RANGE_RATE_KM_S,
                    limits::MAX_SIGMA_RANGE_RATE_KM_S,
                    "km/s",
                ),
            };
            limits::in_range(names[k], given, lo, hi, unit).map_err(Error::Usage)?;
        }
        for (name, t) in [("--t-start", self.t_start_s), ("--t-end", self.t_end_s)] {
            if let Some(t) = t {
                limits::time_s(name, t).map_err(Error::Usage)?;
            }
        }
        if let (Some(a), Some(b)) = (self.t_start_s, self.t_end_s) {
            if b <= a {
                return Err(Error::Usage(format!(
                    "--t-end ({b}) must be after --t-start ({a})"
                )));
            }
        }
        // A site made by code (`Site::wgs84`) gets the rule a file's gets.
        let sites = self.site.iter().map(|s| ("--site".to_string(), s)).chain(
            self.stations
                .iter()
                .map(|n| (format!("station {}", n.name), &n.site)),
        );
        for (what, s) in sites {
            limits::site(s.lat_rad, s.lon_rad, s.alt_km)
                .map_err(|r| Error::Usage(format!("{what}: {}", r.why)))?;
        }
        Ok(())
    }

    /// Refuses options that would not act on `track`, read with them: a site or
    /// radar sigmas for a position track, a site for a track whose `site_*` columns
    /// name other sites, a range-rate sigma for a track without range rate. (The
    /// messages name the command-line options that set the fields.)
    pub fn check_against(&self, track: &Track) -> Result<(), crate::error::Error> {
        use crate::error::Error;
        let radar_sigma = self.radar_sigma.iter().any(Option::is_some);
        if !track.is_radar() {
            if self.site.is_some() || radar_sigma {
                return Err(Error::Usage(format!(
                    "--site and the radar sigma options apply to radar tracks; {} gives positions",
                    track.source.display()
                )));
            }
            return Ok(());
        }
        let site_used = self.site.is_some_and(|s| {
            track
                .points
                .iter()
                .all(|p| p.radar.is_none_or(|r| r.site == s))
        });
        if self.site.is_some() && !site_used {
            return Err(Error::Usage(format!(
                "--site: {} gives its own sites (site_lat_deg/site_lon_deg/site_alt_km); remove the option or the track's sites",
                track.source.display()
            )));
        }
        if self.radar_sigma[3].is_some() && !track.has_range_rate() {
            return Err(Error::Usage(
                "--sigma-range-rate-km-s: the track measures no range rate".into(),
            ));
        }
        Ok(())
    }
}
