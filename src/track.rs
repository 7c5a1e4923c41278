//! Observed tracks: time-stamped geodetic positions with optional per-point sigmas
//! (docs/formats.md, "Track CSV"), read from CSV.

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::error::InputError;
use crate::geodesy::{self, Site};
use crate::limits;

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

/// An observed track, time strictly increasing.
#[derive(Clone, Debug, PartialEq)]
pub struct Track {
    /// Where it came from.
    pub source: PathBuf,
    /// The points.
    pub points: Vec<Observation>,
    /// The UTC epoch of t = 0 when the file gave `time_utc` (its first time), as
    /// ISO-8601.
    pub epoch_utc: Option<String>,
    /// The datum the file says its positions are in (its `# datum:` line; an MCAP
    /// log's `frame_id`), None when it does not say. The points are on the sphere
    /// whatever it is (the reader converts, see [`ReadOptions::geodetic`]);
    /// `write_csv` writes the positions in it (sphere when None).
    pub datum: Option<Geodetic>,
    /// What the file's `# heading_rate:` line says the track was made with (synth
    /// writes it for a scenario flown with the thesis's sign), if it has one.
    pub heading_rate: Option<crate::model::HeadingRate>,
}

impl Track {
    /// A track of `points` from `source`, without an epoch.
    pub fn new(source: PathBuf, points: Vec<Observation>) -> Self {
        Track {
            source,
            points,
            epoch_utc: None,
            datum: None,
            heading_rate: None,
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

/// The `# datum:` comment line that says in which datum a track's positions are.
pub const DATUM_COMMENT: &str = "datum:";
/// The `# heading_rate:` comment line that says which heading-rate sign made a
/// synthetic track.
pub const HEADING_RATE_COMMENT: &str = "heading_rate:";

/// What the file itself may not say: the radar site, sigmas, the geodetic datum.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReadOptions {
    /// Radius of the model sphere (km).
    pub radius_km: f64,
    /// Datum of geodetic positions; None: as the file's `# datum:` line says, and
    /// WGS-84 when it says nothing (what a sensor writes). `--geodetic` sets it.
    pub geodetic: Option<Geodetic>,
    /// Radar site for files without `site_*` columns.
    pub site: Option<Site>,
    /// Radar 1-sigmas overriding the file's: range (km), azimuth and elevation
    /// (rad), range rate (km/s).
    pub radar_sigma: [Option<f64>; 4],
}

impl Default for ReadOptions {
    fn default() -> Self {
        ReadOptions {
            radius_km: crate::model::constants::EARTH_RADIUS_KM,
            geodetic: None,
            site: None,
            radar_sigma: [None; 4],
        }
    }
}

impl ReadOptions {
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
                "--site: {} gives its sites in site_lat_deg/site_lon_deg/site_alt_km columns; remove the option or the columns",
                track.source.display()
            )));
        }
        if self.radar_sigma[3].is_some() && !track.has_range_rate() {
            return Err(Error::Usage(
                "--sigma-range-rate-km-s: the track has no range_rate_km_s column".into(),
            ));
        }
        Ok(())
    }
}

/// The ISO-8601 UTC time (`…Z`) `t_s` SI seconds after the epoch `epoch_utc`
/// (leap seconds counted, through TAI), or None if the epoch does not parse.
pub fn utc_at(epoch_utc: &str, t_s: f64) -> Option<String> {
    use std::str::FromStr;
    let e = hifitime::Epoch::from_str(epoch_utc)
        .ok()?
        .to_time_scale(hifitime::TimeScale::TAI);
    let t = (e + hifitime::Duration::from_seconds(t_s)).to_time_scale(hifitime::TimeScale::UTC);
    Some(t.to_string().replace(" UTC", "Z"))
}

/// The `time_utc` field of a row `t_s` after the epoch, for the writers.
fn utc_field(epoch_utc: &str, t_s: f64) -> std::io::Result<String> {
    utc_at(epoch_utc, t_s).ok_or_else(|| std::io::Error::other(format!("bad epoch {epoch_utc}")))
}

/// Parses an ISO-8601 time (UTC unless it names another scale or an offset).
pub fn parse_utc(text: &str) -> Result<String, String> {
    use std::str::FromStr;
    hifitime::Epoch::from_str(text.trim())
        .map(|e| {
            e.to_time_scale(hifitime::TimeScale::UTC)
                .to_string()
                .replace(" UTC", "Z")
        })
        .map_err(|e| format!("cannot read {text:?} as an ISO-8601 UTC time such as 2026-12-13T11:15:38.250Z ({e})"))
}

fn column_index(headers: &csv::StringRecord, name: &str) -> Option<usize> {
    headers
        .iter()
        .position(|h| h.trim_start_matches('\u{feff}').trim() == name)
}

/// Reads a track CSV with the default options (positions on the model sphere).
pub fn read_csv(path: &Path) -> Result<Track, InputError> {
    read_csv_with(path, &ReadOptions::default())
}

/// Reads a track CSV (docs/formats.md, "Track CSV"): time as `t_s` or
/// `time_utc` (ISO-8601, parsed with hifitime; t = 0 at the first row, leap seconds
/// counted); either positions `lat_deg, lon_deg, alt_km` (optional `sigma_km` or
/// `sigma_h_km` + `sigma_v_km`) or radar measurements `range_km, az_deg, el_deg`
/// (optional `range_rate_km_s`; sigmas `sigma_range_km, sigma_az_deg, sigma_el_deg,
/// sigma_range_rate_km_s` or options; the site from `site_lat_deg, site_lon_deg,
/// site_alt_km` columns or the options). Columns are found by name in any order;
/// `#` comment lines, CRLF line ends and a UTF-8 byte-order mark are accepted.
pub fn read_csv_with(path: &Path, o: &ReadOptions) -> Result<Track, InputError> {
    let bytes = std::fs::read(path)
        .map_err(|e| InputError::whole_file(path, format!("cannot read track: {e}")))?;
    parse_csv_with(path, &bytes, o)
}

/// Parses track CSV text with the default options; `path` names it in errors.
pub fn parse_csv(path: &Path, bytes: &[u8]) -> Result<Track, InputError> {
    parse_csv_with(path, bytes, &ReadOptions::default())
}

/// Parses track CSV text (see [`read_csv_with`]); `path` names it in errors.
pub fn parse_csv_with(path: &Path, bytes: &[u8], o: &ReadOptions) -> Result<Track, InputError> {
    use std::str::FromStr;
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    crate::io::text::utf8(path, bytes)?;
    let (file_datum, heading_rate) = read_comment_lines(path, bytes)?;
    let datum = o.geodetic.or(file_datum).unwrap_or_default();
    // Physical lines, numbered as in the file, without comments and blank lines.
    // Each line is split by the csv crate on its own: its record positions do not
    // count the blank lines it skips, and messages must give the file's line.
    let split = |line_no: usize, line: &[u8]| -> Result<csv::StringRecord, InputError> {
        // A line without quotes splits on its commas exactly as the csv crate
        // would (its Trim::All trims Unicode whitespace, as str::trim does), and
        // building a csv reader per line was a tenth of a fit's time; a quoted line
        // goes to the crate.
        if !line.contains(&b'"') {
            if let Ok(text) = std::str::from_utf8(line) {
                return Ok(text.split(',').map(str::trim).collect());
            }
        }
        let mut rdr = csv::ReaderBuilder::new()
            .has_headers(false)
            .trim(csv::Trim::All)
            .flexible(true)
            .from_reader(line);
        match rdr.records().next() {
            Some(Ok(rec)) => Ok(rec),
            Some(Err(e)) => Err(InputError::at_line(
                path,
                line_no,
                None,
                format!("malformed CSV: {e}"),
            )),
            None => Ok(csv::StringRecord::new()),
        }
    };
    let mut lines = bytes
        .split(|&b| b == b'\n')
        .enumerate()
        .map(|(i, l)| (i + 1, l.strip_suffix(b"\r").unwrap_or(l)))
        .filter(|(_, l)| {
            let body = l.trim_ascii();
            !body.is_empty() && !body.starts_with(b"#")
        });
    let (header_line, header_bytes) = lines
        .next()
        .ok_or_else(|| InputError::whole_file(path, "the track is empty (no header line)"))?;
    let headers = split(header_line, header_bytes)?;
    let found = || headers.iter().collect::<Vec<_>>().join(", ");
    let header_err = |msg: String| InputError::at_line(path, header_line, None, msg);
    for (i, h) in headers.iter().enumerate() {
        let h = h.trim_start_matches('\u{feff}').trim();
        if headers
            .iter()
            .skip(i + 1)
            .any(|g| g.trim_start_matches('\u{feff}').trim() == h)
        {
            return Err(InputError::at_line(
                path,
                header_line,
                Some(i + 1),
                format!("column `{h}` is given twice"),
            ));
        }
    }
    let col = |name: &str| column_index(&headers, name);
    // Time.
    let (ct, utc) = match (col("t_s"), col("time_utc")) {
        (Some(c), None) => (c, false),
        (None, Some(c)) => (c, true),
        (Some(_), Some(_)) => {
            return Err(header_err(
                "give the time as t_s or time_utc, not both".to_string(),
            ))
        }
        (None, None) => {
            return Err(header_err(format!(
                "missing column `t_s` or `time_utc` (found: {})",
                found()
            )))
        }
    };
    // Positions or radar.
    let radar = col("range_km").is_some() || col("az_deg").is_some() || col("el_deg").is_some();
    let need = |name: &str, what: &str| {
        col(name).ok_or_else(|| {
            header_err(format!(
                "missing column `{name}` (a {what} track needs {}; found: {})",
                if radar {
                    "range_km, az_deg, el_deg"
                } else {
                    "lat_deg, lon_deg, alt_km"
                },
                found()
            ))
        })
    };
    struct PosCols {
        lat: usize,
        lon: usize,
        alt: usize,
        s: Option<usize>,
        sh: Option<usize>,
        sv: Option<usize>,
    }
    struct RadarCols {
        range: usize,
        az: usize,
        el: usize,
        rr: Option<usize>,
        sigma: [Option<usize>; 4],
        site: Option<[usize; 3]>,
    }
    let (pos, rad) = if radar {
        if col("lat_deg").is_some() {
            return Err(header_err(
                "a track gives positions (lat_deg, lon_deg, alt_km) or radar measurements (range_km, az_deg, el_deg), not both".into(),
            ));
        }
        let site_cols = [col("site_lat_deg"), col("site_lon_deg"), col("site_alt_km")];
        let site = match site_cols {
            [Some(a), Some(b), Some(c)] => Some([a, b, c]),
            [None, None, None] => None,
            _ => {
                return Err(header_err(
                    "give all three site columns site_lat_deg, site_lon_deg, site_alt_km, or none (and --site)".into(),
                ))
            }
        };
        if site.is_none() && o.site.is_none() {
            return Err(header_err(
                "a radar track needs its site: columns site_lat_deg, site_lon_deg, site_alt_km or the option --site LAT_DEG,LON_DEG,ALT_KM".into(),
            ));
        }
        let rc = RadarCols {
            range: need("range_km", "radar")?,
            az: need("az_deg", "radar")?,
            el: need("el_deg", "radar")?,
            rr: col("range_rate_km_s"),
            sigma: [
                col("sigma_range_km"),
                col("sigma_az_deg"),
                col("sigma_el_deg"),
                col("sigma_range_rate_km_s"),
            ],
            site,
        };
        if rc.rr.is_none() && rc.sigma[3].is_some() {
            return Err(header_err(
                "column `sigma_range_rate_km_s` without `range_rate_km_s`".into(),
            ));
        }
        let names = [
            "range (sigma_range_km or --sigma-range-km)",
            "azimuth (sigma_az_deg or --sigma-angle-deg)",
            "elevation (sigma_el_deg or --sigma-angle-deg)",
            "range rate (sigma_range_rate_km_s or --sigma-range-rate-km-s)",
        ];
        for (k, name) in names.iter().enumerate() {
            if k == 3 && rc.rr.is_none() {
                continue;
            }
            if rc.sigma[k].is_none() && o.radar_sigma[k].is_none() {
                return Err(header_err(format!(
                    "a radar track needs the 1-sigma of each measurement: none given for {name}"
                )));
            }
        }
        (None, Some(rc))
    } else {
        for name in [
            "site_lat_deg",
            "site_lon_deg",
            "site_alt_km",
            "range_rate_km_s",
            "sigma_range_km",
            "sigma_az_deg",
            "sigma_el_deg",
            "sigma_range_rate_km_s",
        ] {
            if col(name).is_some() {
                return Err(header_err(format!(
                    "column `{name}` belongs to a radar track (range_km, az_deg, el_deg), and this one gives positions"
                )));
            }
        }
        let pc = PosCols {
            lat: need("lat_deg", "position")?,
            lon: need("lon_deg", "position")?,
            alt: need("alt_km", "position")?,
            s: col("sigma_km"),
            sh: col("sigma_h_km"),
            sv: col("sigma_v_km"),
        };
        if pc.sh.is_some() != pc.sv.is_some() {
            return Err(header_err(
                "give both sigma_h_km and sigma_v_km, or sigma_km".to_string(),
            ));
        }
        if pc.s.is_some() && pc.sh.is_some() {
            return Err(header_err(
                "give sigma_km or sigma_h_km/sigma_v_km, not both".to_string(),
            ));
        }
        (Some(pc), None)
    };
    let mut points: Vec<Observation> = Vec::new();
    let mut epoch0: Option<hifitime::Epoch> = None;
    for (line, text) in lines {
        let rec = split(line, text)?;
        let at = |c: usize, msg: String| InputError::at_line(path, line, Some(c + 1), msg);
        if rec.len() > headers.len() {
            return Err(at(
                headers.len(),
                format!(
                    "{} fields, the header (line {header_line}) has {}: a field too many (a decimal comma, or a column without a name?)",
                    rec.len(),
                    headers.len()
                ),
            ));
        }
        let raw = |c: usize| -> Result<&str, InputError> {
            rec.get(c).ok_or_else(|| {
                at(
                    c,
                    format!("column `{}` (field {}) is missing", &headers[c], c + 1),
                )
            })
        };
        let field = |c: usize| -> Result<f64, InputError> {
            let name = &headers[c];
            let text = raw(c)?;
            let x: f64 = text.parse().map_err(|_| {
                at(
                    c,
                    format!(
                        "column `{name}` (field {}): cannot read {text:?} as a number",
                        c + 1
                    ),
                )
            })?;
            if !x.is_finite() {
                return Err(at(
                    c,
                    format!("column `{name}` (field {}): {text} is not finite", c + 1),
                ));
            }
            Ok(x)
        };
        let positive = |c: usize| -> Result<f64, InputError> {
            let x = field(c)?;
            if x > 0.0 {
                Ok(x)
            } else {
                Err(at(
                    c,
                    format!(
                        "column `{}` (field {}): a sigma must be > 0 (got {x})",
                        &headers[c],
                        c + 1
                    ),
                ))
            }
        };
        // A value within [lo, hi] (the ranges of `crate::limits`).
        let ranged = |c: usize, lo: f64, hi: f64, unit: &str| -> Result<f64, InputError> {
            let x = field(c)?;
            limits::in_range(&format!("column `{}`", &headers[c]), x, lo, hi, unit)
                .map_err(|m| at(c, m))
        };
        let sigma_in = |c: usize, lo: f64, hi: f64, unit: &str| -> Result<f64, InputError> {
            positive(c)?;
            ranged(c, lo, hi, unit)
        };
        let latitude = |c: usize| -> Result<f64, InputError> {
            let d = field(c)?;
            if d.abs() >= 90.0 {
                return Err(at(
                    c,
                    format!(
                        "column `{}` (field {}): {d} is not strictly between -90 and 90",
                        &headers[c],
                        c + 1
                    ),
                ));
            }
            Ok(d.to_radians())
        };
        let t_s = if utc {
            let text = raw(ct)?;
            // A date alone would read as midnight: a time of day is required.
            if !text.contains(':') {
                return Err(at(
                    ct,
                    format!(
                        "column `time_utc` (field {}): {text:?} has no time of day (expected e.g. 2026-12-13T11:15:38.250Z)",
                        ct + 1
                    ),
                ));
            }
            let upper = text.to_ascii_uppercase();
            let e = hifitime::Epoch::from_str(&upper).map_err(|e| {
                at(
                    ct,
                    format!(
                        "column `time_utc` (field {}): cannot read {text:?} as an ISO-8601 UTC time such as 2026-12-13T11:15:38.250Z ({e})",
                        ct + 1
                    ),
                )
            })?;
            let e = e.to_time_scale(hifitime::TimeScale::TAI);
            let e0 = *epoch0.get_or_insert(e);
            let t = (e - e0).to_seconds();
            limits::time_s("column `time_utc`: seconds after the first row", t)
                .map_err(|m| at(ct, m))?
        } else {
            limits::time_s("column `t_s`", field(ct)?).map_err(|m| at(ct, m))?
        };
        if let Some(prev) = points.last() {
            if t_s <= prev.t_s {
                return Err(at(
                    ct,
                    format!("column `{}`: time {t_s} s is not after the previous point's {} s (line {}); times must be strictly increasing", &headers[ct], prev.t_s, prev.line),
                ));
            }
        }
        let obs = if let Some(pc) = &pos {
            let (sigma_h_km, sigma_v_km) = match (pc.s, pc.sh, pc.sv) {
                (Some(c), _, _) => {
                    let s = sigma_in(c, limits::MIN_SIGMA_KM, limits::MAX_SIGMA_KM, "km")?;
                    (Some(s), Some(s))
                }
                (None, Some(h), Some(v)) => (
                    Some(sigma_in(
                        h,
                        limits::MIN_SIGMA_KM,
                        limits::MAX_SIGMA_KM,
                        "km",
                    )?),
                    Some(sigma_in(
                        v,
                        limits::MIN_SIGMA_KM,
                        limits::MAX_SIGMA_KM,
                        "km",
                    )?),
                ),
                _ => (None, None),
            };
            let (lon_lo, lon_hi) = limits::LON_RANGE_DEG;
            let (alt_lo, alt_hi) = limits::ALT_RANGE_KM;
            let (mut lat, mut lon, mut alt) = (
                latitude(pc.lat)?,
                ranged(pc.lon, lon_lo, lon_hi, "deg")?.to_radians(),
                ranged(pc.alt, alt_lo, alt_hi, "km")?,
            );
            if datum == Geodetic::Wgs84 {
                let p = geodesy::wgs84_to_ecef_km(lat, lon, alt);
                (lat, lon, alt) = geodesy::ecef_to_spherical(p, o.radius_km);
            }
            Observation {
                t_s,
                lat_rad: lat,
                lon_rad: lon,
                alt_km: alt,
                sigma_h_km,
                sigma_v_km,
                line,
                radar: None,
            }
        } else {
            let rc = rad
                .as_ref()
                .expect("radar columns when no position columns");
            let site = match rc.site {
                Some([a, b, c]) => Site::wgs84(
                    latitude(a)?,
                    ranged(b, limits::LON_RANGE_DEG.0, limits::LON_RANGE_DEG.1, "deg")?
                        .to_radians(),
                    ranged(c, limits::ALT_RANGE_KM.0, limits::ALT_RANGE_KM.1, "km")?,
                ),
                None => o.site.expect("checked at the header"),
            };
            let range_km = field(rc.range)?;
            if range_km <= 0.0 || range_km > limits::MAX_RANGE_KM {
                return Err(at(
                    rc.range,
                    format!(
                        "column `range_km` (field {}): a range must be > 0 km and at most {} km (got {range_km})",
                        rc.range + 1,
                        limits::MAX_RANGE_KM
                    ),
                ));
            }
            let az = field(rc.az)?;
            if !(-360.0..=360.0).contains(&az) {
                return Err(at(
                    rc.az,
                    format!(
                        "column `az_deg` (field {}): {az} is outside -360..360",
                        rc.az + 1
                    ),
                ));
            }
            let az_rad = az.to_radians();
            let el = field(rc.el)?;
            if el.abs() > 90.0 {
                return Err(at(
                    rc.el,
                    format!(
                        "column `el_deg` (field {}): {el} is outside -90..90",
                        rc.el + 1
                    ),
                ));
            }
            let el_rad = el.to_radians();
            let range_rate_km_s = rc
                .rr
                .map(|c| {
                    let m = limits::MAX_RANGE_RATE_KM_S;
                    ranged(c, -m, m, "km/s")
                })
                .transpose()?;
            let mut sigma = [f64::INFINITY; 4];
            for (k, slot) in sigma.iter_mut().enumerate() {
                if k == 3 && rc.rr.is_none() {
                    continue;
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
                let from_file = rc.sigma[k].map(|c| sigma_in(c, lo, hi, unit)).transpose()?;
                let s = o.radar_sigma[k].or(from_file.map(|s| {
                    if k == 1 || k == 2 {
                        s.to_radians()
                    } else {
                        s
                    }
                }));
                *slot = s.expect("checked at the header");
            }
            let p = geodesy::radar_to_ecef_km(&site, range_km, az_rad, el_rad);
            let (lat, lon, alt) = geodesy::ecef_to_spherical(p, o.radius_km);
            Observation {
                t_s,
                lat_rad: lat,
                lon_rad: lon,
                alt_km: alt,
                sigma_h_km: None,
                sigma_v_km: None,
                line,
                radar: Some(RadarObs {
                    site,
                    range_km,
                    az_rad,
                    el_rad,
                    range_rate_km_s,
                    sigma,
                }),
            }
        };
        points.push(obs);
    }
    if points.is_empty() {
        return Err(InputError::at_line(
            path,
            header_line,
            None,
            "the track has a header but no data row after it",
        ));
    }
    Ok(Track {
        source: path.to_path_buf(),
        points,
        epoch_utc: epoch0.map(|e| {
            e.to_time_scale(hifitime::TimeScale::UTC)
                .to_string()
                .replace(" UTC", "Z")
        }),
        datum: file_datum,
        heading_rate,
    })
}

/// The `# datum: sphere|wgs84` and `# heading_rate: correct|thesis` comment lines
/// of a track file (each at most once), with errors at their lines.
fn read_comment_lines(
    path: &Path,
    bytes: &[u8],
) -> Result<(Option<Geodetic>, Option<crate::model::HeadingRate>), InputError> {
    use crate::model::HeadingRate;
    let (mut datum, mut heading) = (None, None);
    let (mut datum_line, mut heading_line) = (0, 0);
    for (i, l) in bytes.split(|&b| b == b'\n').enumerate() {
        let text = String::from_utf8_lossy(l);
        let Some(body) = text.trim().strip_prefix('#') else {
            continue;
        };
        let body = body.trim();
        let line = i + 1;
        let twice = |key: &str, first: usize| {
            InputError::at_line(
                path,
                line,
                None,
                format!("a second `# {key}` line (the first is line {first})"),
            )
        };
        if let Some(v) = body.strip_prefix(DATUM_COMMENT) {
            if datum.is_some() {
                return Err(twice(DATUM_COMMENT, datum_line));
            }
            datum = Some(match v.trim() {
                "sphere" => Geodetic::Sphere,
                "wgs84" => Geodetic::Wgs84,
                other => {
                    return Err(InputError::at_line(
                        path,
                        line,
                        None,
                        format!("`# datum: {other}`: the datum is `sphere` (geocentric on the model sphere) or `wgs84` (WGS-84 geodetic)"),
                    ))
                }
            });
            datum_line = line;
        } else if let Some(v) = body.strip_prefix(HEADING_RATE_COMMENT) {
            if heading.is_some() {
                return Err(twice(HEADING_RATE_COMMENT, heading_line));
            }
            heading = Some(match v.trim() {
                "correct" => HeadingRate::Correct,
                "thesis" => HeadingRate::Thesis,
                other => {
                    return Err(InputError::at_line(
                        path,
                        line,
                        None,
                        format!("`# heading_rate: {other}`: the sign is `correct` or `thesis`"),
                    ))
                }
            });
            heading_line = line;
        }
    }
    Ok((datum, heading))
}

/// Writes a track as CSV (`t_s,lat_deg,lon_deg,alt_km[,sigma_km]`) after `#` comment
/// lines, values in shortest round-trip form.
///
/// After `comments` come the `# datum:` line (the track's [`Track::datum`], sphere
/// if it has none: positions are written in it, WGS-84 geodetic converted exactly
/// from the sphere) and, when the track says, the `# heading_rate:` line. Longitudes
/// are written in [-180, 180].
///
/// A radar track is written as `t_s,range_km,az_deg,el_deg[,range_rate_km_s]`, its
/// sigmas and the site of every row (`site_lat_deg,site_lon_deg,site_alt_km`).
pub fn write_csv(track: &Track, comments: &[String], out: &mut dyn Write) -> std::io::Result<()> {
    for c in comments {
        writeln!(out, "# {c}")?;
    }
    let datum = track.datum.unwrap_or(Geodetic::Sphere);
    writeln!(out, "# {DATUM_COMMENT} {}", datum.name())?;
    if let Some(h) = track.heading_rate {
        let name = match h {
            crate::model::HeadingRate::Correct => "correct",
            crate::model::HeadingRate::Thesis => "thesis",
        };
        writeln!(out, "# {HEADING_RATE_COMMENT} {name}")?;
    }
    if track.is_radar() {
        return write_radar_csv(track, out);
    }
    let with_sigma = track.has_sigmas();
    let uniform = with_sigma && track.points.iter().all(|p| p.sigma_h_km == p.sigma_v_km);
    let mut w = csv::Writer::from_writer(out);
    let utc = track.epoch_utc.as_deref();
    let mut header = vec![
        if utc.is_some() { "time_utc" } else { "t_s" },
        "lat_deg",
        "lon_deg",
        "alt_km",
    ];
    if uniform {
        header.push("sigma_km");
    } else if with_sigma {
        header.extend(["sigma_h_km", "sigma_v_km"]);
    }
    w.write_record(&header)?;
    let mut b: [ryu::Buffer; 6] = std::array::from_fn(|_| ryu::Buffer::new());
    for p in &track.points {
        let [b0, b1, b2, b3, b4, b5] = &mut b;
        let (lat, lon, alt) = match datum {
            Geodetic::Sphere => (p.lat_rad, wrap_lon_rad(p.lon_rad), p.alt_km),
            Geodetic::Wgs84 => geodesy::ecef_to_wgs84(geodesy::spherical_to_ecef_km(
                p.lat_rad,
                p.lon_rad,
                p.alt_km,
                crate::model::constants::EARTH_RADIUS_KM,
            )),
        };
        let mut rec = vec![
            crate::io::fmt_f64(b0, p.t_s).to_string(),
            crate::io::fmt_f64(b1, lat.to_degrees()).to_string(),
            crate::io::fmt_f64(b2, lon.to_degrees()).to_string(),
            crate::io::fmt_f64(b3, alt).to_string(),
        ];
        if with_sigma {
            rec.push(crate::io::fmt_f64(b4, p.sigma_h_km.unwrap_or(f64::NAN)).to_string());
            if !uniform {
                rec.push(crate::io::fmt_f64(b5, p.sigma_v_km.unwrap_or(f64::NAN)).to_string());
            }
        }
        if let Some(e) = utc {
            rec[0] = utc_field(e, p.t_s)?;
        }
        w.write_record(&rec)?;
    }
    w.flush()
}

/// A longitude (rad) in [-pi, pi]; one already there is returned unchanged, to the
/// bit.
pub fn wrap_lon_rad(lon: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    if (-PI..=PI).contains(&lon) {
        lon
    } else {
        let w = (lon + PI).rem_euclid(TAU) - PI;
        if w < -PI {
            w + TAU
        } else {
            w
        }
    }
}

fn write_radar_csv(track: &Track, out: &mut dyn Write) -> std::io::Result<()> {
    let rr = track.has_range_rate();
    let mut w = csv::Writer::from_writer(out);
    let utc = track.epoch_utc.as_deref();
    let mut header = vec![
        if utc.is_some() { "time_utc" } else { "t_s" },
        "range_km",
        "az_deg",
        "el_deg",
    ];
    if rr {
        header.push("range_rate_km_s");
    }
    header.extend(["sigma_range_km", "sigma_az_deg", "sigma_el_deg"]);
    if rr {
        header.push("sigma_range_rate_km_s");
    }
    header.extend(["site_lat_deg", "site_lon_deg", "site_alt_km"]);
    w.write_record(&header)?;
    let mut buf = ryu::Buffer::new();
    for p in &track.points {
        let Some(m) = &p.radar else {
            return Err(std::io::Error::other(
                "a track mixes radar and position points; only one kind can be written",
            ));
        };
        let mut values = vec![
            p.t_s,
            m.range_km,
            m.az_rad.to_degrees(),
            m.el_rad.to_degrees(),
        ];
        if rr {
            values.push(m.range_rate_km_s.unwrap_or(f64::NAN));
        }
        values.extend([m.sigma[0], m.sigma[1].to_degrees(), m.sigma[2].to_degrees()]);
        if rr {
            values.push(m.sigma[3]);
        }
        values.extend([
            m.site.lat_rad.to_degrees(),
            wrap_lon_rad(m.site.lon_rad).to_degrees(),
            m.site.alt_km,
        ]);
        let mut rec: Vec<String> = values
            .iter()
            .map(|&v| crate::io::fmt_f64(&mut buf, v).to_string())
            .collect();
        if let Some(e) = utc {
            rec[0] = utc_field(e, p.t_s)?;
        }
        w.write_record(&rec)?;
    }
    w.flush()
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse(text: &str) -> Result<Track, InputError> {
        parse_csv(Path::new("t.csv"), text.as_bytes())
    }

    #[test]
    fn columns_by_name_comments_crlf_and_bom() {
        let t = parse("\u{feff}# a comment\r\nalt_km,t_s,lon_deg,lat_deg\r\n# datum: sphere\r\n100,0,-140,25\r\n99.5,1,-139.9,25.1\r\n").unwrap();
        assert_eq!(t.points.len(), 2);
        assert_eq!(t.points[1].t_s, 1.0);
        assert_eq!(t.points[1].alt_km, 99.5);
        assert!((t.points[1].lat_rad.to_degrees() - 25.1).abs() < 1e-12);
        assert_eq!(t.points[1].line, 5);
        assert!(!t.has_sigmas());
        assert_eq!(t.datum, Some(Geodetic::Sphere));
        // Without the line the same numbers are WGS-84 geodetic.
        let w = parse("t_s,lat_deg,lon_deg,alt_km\n0,25,-140,100\n").unwrap();
        assert_eq!(w.datum, None);
        assert!((w.points[0].alt_km - 100.0).abs() > 1.0);
    }

    #[test]
    fn errors_name_line_and_column() {
        let e = parse("t_s,lat_deg,lon_deg\n0,1,2\n").unwrap_err();
        assert!(e.to_string().contains("alt_km"), "{e}");
        let e = parse("t_s,lat_deg,lon_deg,alt_km\n0,1,2,3\n1,1,x,3\n").unwrap_err();
        assert_eq!((e.line, e.column), (Some(3), Some(3)));
        assert!(e.to_string().starts_with("t.csv:3:3:"), "{e}");
        let e = parse("t_s,lat_deg,lon_deg,alt_km\n0,1,2,3\n0,1,2,3\n").unwrap_err();
        assert_eq!(e.line, Some(3));
        let e = parse("t_s,lat_deg,lon_deg,alt_km\n0,1,2,inf\n").unwrap_err();
        assert!(e.to_string().contains("not finite"), "{e}");
        let e = parse("t_s,lat_deg,lon_deg,alt_km,sigma_km\n0,1,2,3,0\n").unwrap_err();
        assert!(e.to_string().contains("sigma"), "{e}");
        let e = parse("t_s,lat_deg,lon_deg,alt_km,sigma_h_km\n0,1,2,3,1\n").unwrap_err();
        assert!(e.to_string().contains("sigma_v_km"), "{e}");
    }
}
