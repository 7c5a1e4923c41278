//! The track's types: [`Track`], its [`Observation`]s (a position, or a radar
//! measurement with the position it implies), the datum of its positions, and UTC
//! time stamps. Every reader imports these from here; this imports nothing of
//! the crate but the geodesy of a radar's site.

use std::path::PathBuf;

use crate::geodesy::Site;

/// One radar measurement: range, azimuth and elevation (and optionally range rate)
/// from a site, with their 1-sigmas.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RadarObs {
    /// The site (WGS-84 geodetic).
    pub site: Site,
    /// Slant range (km).
    pub range_km: f64,
    /// Azimuth, clockwise from the site's geodetic north (rad).
    pub az_rad: f64,
    /// Elevation above the site's horizontal plane (rad).
    pub el_rad: f64,
    /// Range rate (km/s), if measured.
    pub range_rate_km_s: Option<f64>,
    /// 1-sigma of range (km), azimuth (rad), elevation (rad), range rate (km/s).
    pub sigma: [f64; 4],
}

/// One observation: a position, or a radar measurement with the position it
/// implies (for the initial guess, plots and logs; the fit uses the measurement).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Observation {
    /// Time (s).
    pub t_s: f64,
    /// Latitude on the model sphere, geocentric (rad).
    pub lat_rad: f64,
    /// Longitude (rad).
    pub lon_rad: f64,
    /// Altitude above the model sphere (km).
    pub alt_km: f64,
    /// Horizontal (north and east) 1-sigma, if the file gives one (km).
    pub sigma_h_km: Option<f64>,
    /// Vertical 1-sigma, if the file gives one (km).
    pub sigma_v_km: Option<f64>,
    /// 1-based line in the source file (0 if not from a file).
    pub line: usize,
    /// The radar measurement this point comes from, if it is one.
    pub radar: Option<RadarObs>,
}

/// How geodetic positions in a track are to be read.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Geodetic {
    /// Latitude and altitude on the model sphere (the thesis's model).
    Sphere,
    /// WGS-84 geodetic latitude and height above the ellipsoid, converted exactly
    /// (through Earth-fixed Cartesian coordinates) to the model sphere's
    /// geocentric latitude and altitude. What a sensor writes, and so what a track
    /// that does not say is read as.
    #[default]
    Wgs84,
}

impl Geodetic {
    /// The name a `# datum:` line and `--geodetic` use.
    pub fn name(self) -> &'static str {
        match self {
            Geodetic::Sphere => "sphere",
            Geodetic::Wgs84 => "wgs84",
        }
    }
}

/// An observed track, times never decreasing (rows of several sensors may share
/// one instant).
#[derive(Clone, Debug, PartialEq)]
pub struct Track {
    /// Where it came from (`<memory>` for a track given as columns).
    pub source: PathBuf,
    /// The points.
    pub points: Vec<Observation>,
    /// The UTC epoch of t = 0 when the file gave `time_utc` (its first time), as
    /// ISO-8601.
    pub epoch_utc: Option<String>,
    /// The datum its positions were given in, which every reader sets (the
    /// options', else what the file says, else its format's default:
    /// [`datum_in_force`]); None for a track made by code. The points are on the
    /// sphere whatever it is (the readers convert); a fit flies its air and ground
    /// on it (None: on its options' Earth's); `write_csv` writes the positions in
    /// it (the sphere when None).
    pub datum: Option<Geodetic>,
    /// Why `datum` is what it is, in words (`--geodetic`, the file's line, the
    /// format's default): a fit's report says it.
    pub datum_reason: Option<String>,
    /// What the file's `# heading_rate:` line says the track was made with (synth
    /// writes it for a scenario flown with the thesis's sign), if it has one.
    pub heading_rate: Option<crate::model::HeadingRate>,
    /// What reading it found that the analyst should know, one sentence each: a
    /// reader's corrections and assumptions (a TDM's light time, an OEM's
    /// covariances, a damaged MCAP index). A fit's report carries them.
    pub notes: Vec<String>,
    /// Whether some of its sigmas were given by the options ([`super::LoadOptions`]'s
    /// radar sigmas) rather than by the file.
    pub sigmas_from_options: bool,
}

impl Track {
    /// A track of `points` from `source`, without an epoch.
    pub fn new(source: PathBuf, points: Vec<Observation>) -> Self {
        Track {
            source,
            points,
            epoch_utc: None,
            datum: None,
            datum_reason: None,
            heading_rate: None,
            notes: Vec::new(),
            sigmas_from_options: false,
        }
    }

    /// The track of its first `n` points (all of them if it has fewer), with the
    /// same source, epoch, datum and notes: the track as it stood when its `n`-th
    /// point arrived.
    pub fn first(&self, n: usize) -> Track {
        Track {
            source: self.source.clone(),
            points: self.points[..n.min(self.points.len())].to_vec(),
            epoch_utc: self.epoch_utc.clone(),
            datum: self.datum,
            datum_reason: self.datum_reason.clone(),
            heading_rate: self.heading_rate,
            notes: self.notes.clone(),
            sigmas_from_options: self.sigmas_from_options,
        }
    }

    /// True when every point carries its own sigmas.
    pub fn has_sigmas(&self) -> bool {
        self.points
            .iter()
            .all(|p| p.radar.is_some() || (p.sigma_h_km.is_some() && p.sigma_v_km.is_some()))
    }

    /// True when some point is a radar measurement.
    pub fn is_radar(&self) -> bool {
        self.points.iter().any(|p| p.radar.is_some())
    }

    /// True when some radar point measures range rate.
    pub fn has_range_rate(&self) -> bool {
        self.points
            .iter()
            .any(|p| p.radar.is_some_and(|r| r.range_rate_km_s.is_some()))
    }

    /// First and last time (s).
    pub fn span_s(&self) -> (f64, f64) {
        (
            self.points.first().map_or(f64::NAN, |p| p.t_s),
            self.points.last().map_or(f64::NAN, |p| p.t_s),
        )
    }
}

/// The `# datum:` comment line that says in which datum a track's positions are.
pub const DATUM_COMMENT: &str = "datum:";
/// The `# heading_rate:` comment line that says which heading-rate sign made a
/// synthetic track.
pub const HEADING_RATE_COMMENT: &str = "heading_rate:";
/// The `# frame:` comment line that names the inertial frame of a track's right
/// ascension and declination columns (`EME2000`, `GCRF`, `ICRF`, `TEME`).
pub const FRAME_COMMENT: &str = "frame:";

/// The format of a track.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Format {
    /// A track CSV.
    Csv,
    /// An MCAP run log's `/track/observed` (and `/track/radar`).
    Mcap,
    /// A CCSDS Tracking Data Message (KVN or XML).
    Tdm,
    /// A CCSDS Orbit Ephemeris Message (KVN or XML).
    Oem,
    /// Named columns in memory (never a file's content).
    Columns,
}

impl Format {
    /// Its name in messages.
    pub fn name(self) -> &'static str {
        match self {
            Format::Csv => "CSV",
            Format::Mcap => "MCAP",
            Format::Tdm => "CCSDS TDM",
            Format::Oem => "CCSDS OEM",
            Format::Columns => "in-memory table",
        }
    }
}

/// The datum in force of a track in `format` and why: `given` (the options'), else
/// what the track `said`, else WGS-84 for a CSV, MCAP or in-memory track (what a
/// sensor writes) and the sphere for a CCSDS one (whose positions are not
/// geodetic).
pub fn datum_in_force(
    given: Option<Geodetic>,
    said: Option<Geodetic>,
    format: Format,
) -> (Geodetic, String) {
    match (given, said) {
        (Some(g), _) => (g, "given by --geodetic".to_string()),
        (None, Some(g)) => (
            g,
            match format {
                Format::Mcap => format!("the log's frame_id \"{}\"", g.name()),
                Format::Columns => format!("given with the columns (datum=\"{}\")", g.name()),
                _ => format!("the track's `# datum: {}` line", g.name()),
            },
        ),
        (None, None) => match format {
            Format::Tdm | Format::Oem => (Geodetic::Sphere, "a CCSDS message's positions are not geodetic: the air and ground on the model sphere (--geodetic wgs84 for the ellipsoid)".to_string()),
            Format::Mcap => (Geodetic::Wgs84, "the log's frame_id does not name a datum: read as WGS-84, what a sensor writes (--geodetic sphere for positions on the model sphere)".to_string()),
            Format::Columns => (Geodetic::Wgs84, "the columns do not say their datum: read as WGS-84, what a sensor writes (datum=\"sphere\" for positions on the model sphere)".to_string()),
            Format::Csv => (Geodetic::Wgs84, "the track has no `# datum:` line: read as WGS-84, what a sensor writes (--geodetic sphere for positions on the model sphere)".to_string()),
        },
    }
}

/// The median interval (s) between the track's distinct epochs (1 s for fewer than
/// two): rows of several sensors at one instant are one epoch, not a zero interval.
pub fn median_spacing_s(points: &[Observation]) -> f64 {
    let times: Vec<f64> = points.iter().map(|p| p.t_s).collect();
    crate::track::gaps::median_interval_s(&times).unwrap_or(1.0)
}

/// The ISO-8601 UTC time (`…Z`) `t_s` SI seconds after the epoch `epoch_utc`
/// (leap seconds counted, through TAI), or None if the epoch does not parse.
pub fn utc_at(epoch_utc: &str, t_s: f64) -> Option<String> {
    let e = crate::utc::parse_iso(epoch_utc)
        .ok()?
        .to_time_scale(hifitime::TimeScale::TAI);
    Some(crate::utc::iso_text(
        e + hifitime::Duration::from_seconds(t_s),
    ))
}

/// The `time_utc` field of a row `t_s` after the epoch, for the writers.
pub(crate) fn utc_field(epoch_utc: &str, t_s: f64) -> std::io::Result<String> {
    utc_at(epoch_utc, t_s).ok_or_else(|| std::io::Error::other(format!("bad epoch {epoch_utc}")))
}

/// Parses an ISO-8601 time (UTC unless it names another scale or an offset).
pub fn parse_utc(text: &str) -> Result<String, String> {
    crate::utc::parse_iso(text)
        .map(crate::utc::iso_text)
        .map_err(|e| format!("cannot read {text:?} as an ISO-8601 UTC time such as 2026-12-13T11:15:38.250Z ({e})"))
}
