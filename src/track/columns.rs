//! Tracks as named columns: a CSV's (docs/formats.md, "Track CSV"), or arrays in
//! memory (the Python bindings' DataFrames and dicts of arrays). One reader for
//! both: which columns make which kind of track ([`Layout::of`], from the header
//! alone), and each row made into an observation by the constructors of
//! [`crate::limits`] ([`Layout::observation`]). The CSV reader (`csv.rs`) only
//! splits lines into cells and says where each stands.

use std::path::Path;

use crate::error::InputError;
use crate::limits::{self, PositionFix, Quantity, RadarFix, Refused};

use super::options::LoadOptions;
use super::types::{datum_in_force, Format, Geodetic, Observation, Track};

/// One cell of a row: text (a CSV's field, a string column) or a number (a float
/// column in memory).
#[derive(Clone, Debug, PartialEq)]
pub enum Cell<'a> {
    /// Text, read as a number (or a time) where the column needs one.
    Text(std::borrow::Cow<'a, str>),
    /// A number as it is.
    Number(f64),
}

/// A column of a track given in memory: numbers, or text (`time_utc`).
#[derive(Clone, Debug, PartialEq)]
pub enum Column {
    /// Floats (NaN, an empty cell, is refused where a value is needed).
    Numbers(Vec<f64>),
    /// Strings.
    Texts(Vec<String>),
}

impl Column {
    /// Its length.
    pub fn len(&self) -> usize {
        match self {
            Column::Numbers(v) => v.len(),
            Column::Texts(v) => v.len(),
        }
    }

    /// Whether it has no rows.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    fn cell(&self, row: usize) -> Cell<'_> {
        match self {
            Column::Numbers(v) => Cell::Number(v[row]),
            Column::Texts(v) => Cell::Text(std::borrow::Cow::Borrowed(&v[row])),
        }
    }
}

/// Where a table's cells stand, for messages: a file's lines and fields, or a
/// table's rows and column names.
pub(super) trait Place {
    /// The error at `row` (a 1-based line or row), at column index `col` if any.
    fn error(&self, row: usize, col: Option<usize>, message: String) -> InputError;
    /// How a message names column `c` of `header`: "column `alt_km` (field 4)" in
    /// a file, "column `alt_km`" in memory.
    fn column(&self, header: &[String], c: usize) -> String;
    /// What a row is called: "line" or "row".
    fn unit(&self) -> &'static str;
}

/// A file's lines: errors at file:line:column, columns named with their field.
pub(super) struct FileLines<'a>(pub &'a Path);

impl Place for FileLines<'_> {
    fn error(&self, row: usize, col: Option<usize>, message: String) -> InputError {
        InputError::at_line(self.0, row, col.map(|c| c + 1), message)
    }
    fn column(&self, header: &[String], c: usize) -> String {
        format!("column `{}` (field {})", header[c], c + 1)
    }
    fn unit(&self) -> &'static str {
        "line"
    }
}

/// An in-memory table's rows: errors at "row N", columns named alone.
pub(super) struct TableRows<'a>(pub &'a Path);

impl Place for TableRows<'_> {
    fn error(&self, row: usize, col: Option<usize>, message: String) -> InputError {
        InputError::at_row(self.0, row, col.map(|c| c + 1), message)
    }
    fn column(&self, header: &[String], c: usize) -> String {
        format!("column `{}`", header[c])
    }
    fn unit(&self) -> &'static str {
        "row"
    }
}

/// The columns of a position track.
struct PositionColumns {
    lat: usize,
    lon: usize,
    alt: usize,
    sigma: Option<usize>,
    sigma_h: Option<usize>,
    sigma_v: Option<usize>,
}

/// The columns of a radar track.
struct RadarColumns {
    /// None: angles only (an optical sensor's azimuth and elevation).
    range: Option<usize>,
    /// Azimuth and elevation, or right ascension and declination (`radec`).
    az: usize,
    el: usize,
    /// `ra_deg`, `dec_deg` (in the layout's `frame`) instead of `az_deg`,
    /// `el_deg`; their sigma, `sigma_angle_deg`, is one on the sky.
    radec: bool,
    range_rate: Option<usize>,
    /// sigma_range_km, sigma_az_deg, sigma_el_deg, sigma_range_rate_km_s.
    sigma: [Option<usize>; 4],
    /// site_lat_deg, site_lon_deg, site_alt_km (else the options' site).
    site: Option<[usize; 3]>,
}

/// What a table's columns hold.
enum Kind {
    Position(PositionColumns),
    Radar(RadarColumns),
}

/// Which columns make which kind of track: found by name, from the header alone.
pub(super) struct Layout {
    /// The names (a byte-order mark and blanks trimmed).
    header: Vec<String>,
    /// The time column, and whether it is `time_utc` (else `t_s`).
    time: usize,
    utc: bool,
    kind: Kind,
    /// The inertial frame of `ra_deg`/`dec_deg` (a CSV's `# frame:` line).
    pub(super) frame: Option<crate::earth_orientation::Inertial>,
}

/// Columns that belong to a radar track only.
const RADAR_ONLY: [&str; 9] = [
    "sigma_angle_deg",
    "site_lat_deg",
    "site_lon_deg",
    "site_alt_km",
    "range_rate_km_s",
    "sigma_range_km",
    "sigma_az_deg",
    "sigma_el_deg",
    "sigma_range_rate_km_s",
];

impl Layout {
    /// The layout of `header` (names as given), or the error and the column it is
    /// about: a name twice, no time, positions and radar mixed, a sigma or site
    /// column without its partners, a radar track without its site or sigmas.
    pub fn of(header: &[&str], o: &LoadOptions) -> Result<Layout, (Option<usize>, String)> {
        let header: Vec<String> = header
            .iter()
            .map(|h| h.trim_start_matches('\u{feff}').trim().to_string())
            .collect();
        for (i, h) in header.iter().enumerate() {
            if header[i + 1..].contains(h) {
                return Err((Some(i), format!("column `{h}` is given twice")));
            }
        }
        let col = |name: &str| header.iter().position(|h| h == name);
        let found = || header.join(", ");
        let (time, utc) = match (col("t_s"), col("time_utc")) {
            (Some(c), None) => (c, false),
            (None, Some(c)) => (c, true),
            (Some(_), Some(_)) => {
                return Err((None, "give the time as t_s or time_utc, not both".into()))
            }
            (None, None) => {
                return Err((
                    None,
                    format!("missing column `t_s` or `time_utc` (found: {})", found()),
                ))
            }
        };
        let radec = col("ra_deg").is_some() || col("dec_deg").is_some();
        let radar = radec
            || col("range_km").is_some()
            || col("az_deg").is_some()
            || col("el_deg").is_some();
        let need = |name: &str, what: &str| {
            col(name).ok_or_else(|| {
                (
                    None,
                    format!(
                        "missing column `{name}` (a {what} track needs {}; found: {})",
                        if radar {
                            "range_km, az_deg, el_deg"
                        } else {
                            "lat_deg, lon_deg, alt_km"
                        },
                        found()
                    ),
                )
            })
        };
        let kind = if radar {
            Kind::Radar(radar_layout(&col, &need, radec, utc, o)?)
        } else {
            for name in RADAR_ONLY {
                if let Some(c) = col(name) {
                    return Err((Some(c), format!("column `{name}` belongs to a radar track (range_km, az_deg, el_deg), and this one gives positions")));
                }
            }
            let pc = PositionColumns {
                lat: need("lat_deg", "position")?,
                lon: need("lon_deg", "position")?,
                alt: need("alt_km", "position")?,
                sigma: col("sigma_km"),
                sigma_h: col("sigma_h_km"),
                sigma_v: col("sigma_v_km"),
            };
            if pc.sigma_h.is_some() != pc.sigma_v.is_some() {
                return Err((
                    None,
                    "give both sigma_h_km and sigma_v_km, or sigma_km".into(),
                ));
            }
            if pc.sigma.is_some() && pc.sigma_h.is_some() {
                return Err((
                    None,
                    "give sigma_km or sigma_h_km/sigma_v_km, not both".into(),
                ));
            }
            Kind::Position(pc)
        };
        Ok(Layout {
            header,
            time,
            utc,
            kind,
            frame: None,
        })
    }

    /// Whether the angles are right ascension and declination, which need a frame.
    pub(super) fn needs_frame(&self) -> bool {
        matches!(&self.kind, Kind::Radar(r) if r.radec)
    }

    /// The number of columns.
    pub fn width(&self) -> usize {
        self.header.len()
    }

    /// The column's name as messages give it ("column `alt_km` (field 4)").
    fn named(&self, place: &dyn Place, c: usize) -> String {
        place.column(&self.header, c)
    }

    /// The column a refused quantity was read from.
    fn column_of(&self, q: Quantity) -> Option<usize> {
        use Quantity::*;
        match (&self.kind, q) {
            (_, Time) => Some(self.time),
            (Kind::Position(p), Latitude) => Some(p.lat),
            (Kind::Position(p), Longitude) => Some(p.lon),
            (Kind::Position(p), Altitude) => Some(p.alt),
            (Kind::Position(p), SigmaH) => p.sigma.or(p.sigma_h),
            (Kind::Position(p), SigmaV) => p.sigma.or(p.sigma_v),
            (Kind::Radar(r), SiteLatitude) => r.site.map(|s| s[0]),
            (Kind::Radar(r), SiteLongitude) => r.site.map(|s| s[1]),
            (Kind::Radar(r), SiteAltitude) => r.site.map(|s| s[2]),
            (Kind::Radar(r), Range) => r.range,
            (Kind::Radar(r), Azimuth) => Some(r.az),
            (Kind::Radar(r), Elevation) => Some(r.el),
            (Kind::Radar(r), RangeRate) => r.range_rate,
            (Kind::Radar(r), SigmaRange) => r.sigma[0],
            (Kind::Radar(r), SigmaAzimuth) => r.sigma[1],
            (Kind::Radar(r), SigmaElevation) => r.sigma[2],
            (Kind::Radar(r), SigmaRangeRate) => r.sigma[3],
            _ => None,
        }
    }

    /// The observation of `row` (its 1-based line or row `at`): every value
    /// parsed, then made by `limits::position` or `limits::radar`. `epoch0` is the
    /// first row's UTC epoch (set by the first row of a `time_utc` table).
    pub fn observation(
        &self,
        row: &[Cell],
        at: usize,
        place: &dyn Place,
        datum: Geodetic,
        o: &LoadOptions,
        epoch0: &mut Option<hifitime::Epoch>,
    ) -> Result<Observation, InputError> {
        let cells = Cells {
            layout: self,
            row,
            at,
            place,
        };
        let t_s = if self.utc {
            cells.utc(self.time, epoch0)?
        } else {
            cells.number(self.time)?
        };
        let refused = |r: Refused| {
            let c = self.column_of(r.quantity);
            let what = c.map_or_else(|| "an option".to_string(), |c| self.named(place, c));
            place.error(at, c, format!("{what}: {}", r.why))
        };
        match &self.kind {
            Kind::Position(pc) => {
                let (sigma_h_km, sigma_v_km) = match (pc.sigma, pc.sigma_h, pc.sigma_v) {
                    (Some(c), _, _) => {
                        let s = cells.number(c)?;
                        (Some(s), Some(s))
                    }
                    (None, Some(h), Some(v)) => (Some(cells.number(h)?), Some(cells.number(v)?)),
                    _ => (None, None),
                };
                let fix = PositionFix {
                    t_s,
                    lat_rad: cells.number(pc.lat)?.to_radians(),
                    lon_rad: cells.number(pc.lon)?.to_radians(),
                    alt_km: cells.number(pc.alt)?,
                    sigma_h_km,
                    sigma_v_km,
                    line: at,
                };
                limits::position(fix, datum, o.radius_km).map_err(refused)
            }
            Kind::Radar(rc) => {
                let site = match rc.site {
                    Some([a, b, c]) => limits::site(
                        cells.number(a)?.to_radians(),
                        cells.number(b)?.to_radians(),
                        cells.number(c)?,
                    )
                    .map_err(refused)?,
                    None => o.site.expect("checked at the header"),
                };
                let range_rate_km_s = rc.range_rate.map(|c| cells.number(c)).transpose()?;
                let mut sigma = [f64::INFINITY; 4];
                for (k, slot) in sigma.iter_mut().enumerate() {
                    if (k == 3 && rc.range_rate.is_none()) || (k == 0 && rc.range.is_none()) {
                        continue;
                    }
                    let from_file = rc.sigma[k].map(|c| cells.number(c)).transpose()?.map(|s| {
                        if k == 1 || k == 2 {
                            s.to_radians()
                        } else {
                            s
                        }
                    });
                    *slot = o.radar_sigma[k]
                        .or(from_file)
                        .expect("checked at the header");
                }
                let (mut az_rad, mut el_rad) = (
                    cells.number(rc.az)?.to_radians(),
                    cells.number(rc.el)?.to_radians(),
                );
                if rc.radec {
                    // Right ascension and declination: the direction turned to the
                    // site's azimuth and elevation at the row's UTC instant, the
                    // on-sky sigma spread as the TDM reader does (ccsds::tdm).
                    let frame = self.frame.expect("checked by the reader");
                    let epoch0 = epoch0.expect("set by the row's time_utc");
                    let e = crate::utc::epoch_plus(epoch0, t_s);
                    (az_rad, el_rad) =
                        crate::earth_orientation::radec_to_azel(frame, e, &site, az_rad, el_rad)
                            .map_err(|m| place.error(at, Some(rc.az), m))?;
                    sigma[1] /= el_rad.cos().max(1e-3);
                }
                let fix = RadarFix {
                    t_s,
                    site,
                    // NaN: angles only (limits::radar, then track::angles).
                    range_km: rc.range.map_or(Ok(f64::NAN), |c| cells.number(c))?,
                    az_rad,
                    el_rad,
                    range_rate_km_s,
                    sigma,
                    line: at,
                };
                limits::radar(fix, o.radius_km).map_err(refused)
            }
        }
    }

    /// Reads `rows` (each with its 1-based line or row) into a track's points and
    /// UTC epoch: times strictly increasing.
    pub fn read<'r, I>(
        &self,
        rows: I,
        place: &dyn Place,
        datum: Geodetic,
        o: &LoadOptions,
    ) -> Result<(Vec<Observation>, Option<String>), InputError>
    where
        I: IntoIterator<Item = Result<(usize, Vec<Cell<'r>>), InputError>>,
    {
        let mut points: Vec<Observation> = Vec::new();
        let mut epoch0 = None;
        for row in rows {
            let (at, cells) = row?;
            let obs = self.observation(&cells, at, place, datum, o, &mut epoch0)?;
            if let Some(prev) = points.last() {
                if obs.t_s < prev.t_s {
                    return Err(place.error(
                        at,
                        Some(self.time),
                        format!("column `{}`: time {} s is before the previous point's {} s ({} {}); times must not decrease (rows of one time from several sites may share it)", self.header[self.time], obs.t_s, prev.t_s, place.unit(), prev.line),
                    ));
                }
                if obs.t_s == prev.t_s {
                    // Several sensors at one instant: one epoch of measurements.
                    if let Some(why) = same_instant_refusal(&points, &obs) {
                        return Err(place.error(at, Some(self.time), why));
                    }
                }
            }
            points.push(obs);
        }
        // Angles-only rows: their positions from pairs of sites.
        super::angles::locate(&mut points, o.radius_km)
            .map_err(|(line, m)| place.error(line, None, m))?;
        let epoch = epoch0.map(crate::utc::iso_text);
        Ok((points, epoch))
    }
}

/// Why `obs` may not share its time with the rows before it of that time, if it may
/// not: a radar row from a site that already measured at that time, or a position
/// row repeating one of that time (several sensors' positions at one instant are
/// kept; an identical row is a repeated line).
fn same_instant_refusal(points: &[Observation], obs: &Observation) -> Option<String> {
    let same: Vec<&Observation> = points
        .iter()
        .rev()
        .take_while(|p| p.t_s == obs.t_s)
        .collect();
    for p in same {
        match (p.radar, obs.radar) {
            (Some(a), Some(b)) if a.site == b.site => {
                return Some(format!(
                    "time {} s: the site of line {} already measured at this time (one row per site and time; rows of one time from other sites are kept)",
                    obs.t_s, p.line
                ))
            }
            (None, None) if p.lat_rad == obs.lat_rad && p.lon_rad == obs.lon_rad && p.alt_km == obs.alt_km => {
                return Some(format!(
                    "time {} s: the position of line {} again (a repeated row)",
                    obs.t_s, p.line
                ))
            }
            _ => {}
        }
    }
    None
}

/// The cells of one row, read with the messages of its place.
struct Cells<'a, 'r> {
    layout: &'a Layout,
    row: &'a [Cell<'r>],
    at: usize,
    place: &'a dyn Place,
}

impl Cells<'_, '_> {
    fn err(&self, c: usize, why: String) -> InputError {
        self.place.error(
            self.at,
            Some(c),
            format!("{}: {why}", self.layout.named(self.place, c)),
        )
    }

    fn cell(&self, c: usize) -> Result<Cell<'_>, InputError> {
        self.row.get(c).cloned().ok_or_else(|| {
            self.place.error(
                self.at,
                Some(c),
                format!("{} is missing", self.layout.named(self.place, c)),
            )
        })
    }

    /// A finite number.
    fn number(&self, c: usize) -> Result<f64, InputError> {
        let x = match self.cell(c)? {
            Cell::Number(x) => x,
            Cell::Text(text) => text
                .as_ref()
                .parse()
                .map_err(|_| self.err(c, format!("cannot read {text:?} as a number")))?,
        };
        if x.is_finite() {
            Ok(x)
        } else {
            Err(self.err(c, format!("{x} is not finite")))
        }
    }

    /// A `time_utc` cell: seconds after the first row's epoch (set by it).
    fn utc(&self, c: usize, epoch0: &mut Option<hifitime::Epoch>) -> Result<f64, InputError> {
        let cell = self.cell(c)?;
        let text: &str = match &cell {
            Cell::Text(t) => t,
            Cell::Number(x) => {
                return Err(self.err(
                    c,
                    format!(
                    "{x} is a number, not an ISO-8601 UTC time such as 2026-12-13T11:15:38.250Z"
                ),
                ))
            }
        };
        // A date alone would read as midnight: a time of day is required.
        if !text.contains(':') {
            return Err(self.err(
                c,
                format!("{text:?} has no time of day (expected e.g. 2026-12-13T11:15:38.250Z)"),
            ));
        }
        let e = crate::utc::parse_iso(&text.to_ascii_uppercase()).map_err(|e| {
            self.err(c, format!("cannot read {text:?} as an ISO-8601 UTC time such as 2026-12-13T11:15:38.250Z ({e})"))
        })?;
        let e = e.to_time_scale(hifitime::TimeScale::TAI);
        let e0 = *epoch0.get_or_insert(e);
        let t = (e - e0).to_seconds();
        limits::time_s("column `time_utc`: seconds after the first row", t)
            .map_err(|m| self.place.error(self.at, Some(c), m))
    }
}

/// The radar columns of `header`'s layout ([`Layout::of`]): `col` finds a column,
/// `need` one that must be there; `radec` when the angles are ra_deg/dec_deg,
/// `utc` when the time is `time_utc`.
fn radar_layout(
    col: &dyn Fn(&str) -> Option<usize>,
    need: &dyn Fn(&str, &str) -> Result<usize, (Option<usize>, String)>,
    radec: bool,
    utc: bool,
    o: &LoadOptions,
) -> Result<RadarColumns, (Option<usize>, String)> {
    if col("lat_deg").is_some() {
        return Err((None, "a track gives positions (lat_deg, lon_deg, alt_km) or radar measurements (range_km, az_deg, el_deg), not both".into()));
    }
    let site = match [col("site_lat_deg"), col("site_lon_deg"), col("site_alt_km")] {
        [Some(a), Some(b), Some(c)] => Some([a, b, c]),
        [None, None, None] => None,
        _ => return Err((None, "give all three site columns site_lat_deg, site_lon_deg, site_alt_km, or none (and --site)".into())),
    };
    if site.is_none() && o.site.is_none() {
        return Err((None, "a radar track needs its site: columns site_lat_deg, site_lon_deg, site_alt_km or the option --site LAT_DEG,LON_DEG,ALT_KM".into()));
    }
    // Azimuth and elevation without range: an angles-only (optical) track.
    let angles_only = col("range_km").is_none();
    if angles_only {
        for name in ["sigma_range_km", "range_rate_km_s"] {
            if let Some(c) = col(name) {
                return Err((Some(c), format!("column `{name}` without `range_km`: an angles-only track gives az_deg and el_deg only")));
            }
        }
    }
    let (az, el, sigma_az, sigma_el) = if radec {
        radec_columns(&col, utc)?
    } else {
        if let Some(c) = col("sigma_angle_deg") {
            return Err((Some(c), "column `sigma_angle_deg` is the on-sky sigma of ra_deg and dec_deg; azimuth and elevation take sigma_az_deg and sigma_el_deg".into()));
        }
        (
            need("az_deg", "radar")?,
            need("el_deg", "radar")?,
            col("sigma_az_deg"),
            col("sigma_el_deg"),
        )
    };
    let rc = RadarColumns {
        range: if angles_only {
            None
        } else {
            Some(need("range_km", "radar")?)
        },
        az,
        el,
        radec,
        range_rate: col("range_rate_km_s"),
        sigma: [
            col("sigma_range_km"),
            sigma_az,
            sigma_el,
            col("sigma_range_rate_km_s"),
        ],
        site,
    };
    if rc.range_rate.is_none() && rc.sigma[3].is_some() {
        return Err((
            None,
            "column `sigma_range_rate_km_s` without `range_rate_km_s`".into(),
        ));
    }
    let (az_name, el_name) = if radec {
        (
            "right ascension (sigma_angle_deg, on the sky, or --sigma-angle-deg)",
            "declination (sigma_angle_deg or --sigma-angle-deg)",
        )
    } else {
        (
            "azimuth (sigma_az_deg or --sigma-angle-deg)",
            "elevation (sigma_el_deg or --sigma-angle-deg)",
        )
    };
    let names = [
        "range (sigma_range_km or --sigma-range-km)",
        az_name,
        el_name,
        "range rate (sigma_range_rate_km_s or --sigma-range-rate-km-s)",
    ];
    for (k, name) in names.iter().enumerate() {
        if (k == 3 && rc.range_rate.is_none()) || (k == 0 && rc.range.is_none()) {
            continue;
        }
        if rc.sigma[k].is_none() && o.radar_sigma[k].is_none() {
            return Err((
                None,
                format!(
                    "a radar track needs the 1-sigma of each measurement: none given for {name}"
                ),
            ));
        }
    }
    Ok(rc)
}

/// The columns of right ascension and declination (as azimuth and elevation's
/// slots: ra, dec, and the on-sky sigma twice), or why not: they need each other,
/// `time_utc` (the sky turns) and no azimuth or elevation beside them.
fn radec_columns(
    col: &dyn Fn(&str) -> Option<usize>,
    utc: bool,
) -> Result<(usize, usize, Option<usize>, Option<usize>), (Option<usize>, String)> {
    for name in ["az_deg", "el_deg", "sigma_az_deg", "sigma_el_deg"] {
        if let Some(c) = col(name) {
            return Err((Some(c), format!("column `{name}` beside ra_deg/dec_deg: a track gives azimuth and elevation or right ascension and declination, not both")));
        }
    }
    let (Some(ra), Some(dec)) = (col("ra_deg"), col("dec_deg")) else {
        return Err((None, "give both ra_deg and dec_deg".into()));
    };
    if !utc {
        return Err((None, "right ascension and declination need the time as time_utc (the sky turns with the Earth; t_s says no instant)".into()));
    }
    let sigma = col("sigma_angle_deg");
    Ok((ra, dec, sigma, sigma))
}

/// A track from named columns in memory, read as a CSV of the same columns is
/// (every check and message, rows counted from 1): `source` names it in messages
/// (`<memory>`), `datum` is what the table says its positions are in (a CSV's
/// `# datum:` line), `o.geodetic` overriding it.
pub fn track_from_columns(
    source: &Path,
    columns: &[(String, Column)],
    datum: Option<Geodetic>,
    o: &LoadOptions,
) -> Result<Track, InputError> {
    let names: Vec<&str> = columns.iter().map(|(n, _)| n.as_str()).collect();
    let place = TableRows(source);
    let layout = Layout::of(&names, o).map_err(|(c, m)| {
        let mut e = InputError::file(source, format!("the columns: {m}"));
        e.column = c.map(|c| c + 1);
        e
    })?;
    let rows = columns.first().map_or(0, |(_, c)| c.len());
    if let Some((name, c)) = columns.iter().find(|(_, c)| c.len() != rows) {
        return Err(InputError::file(
            source,
            format!(
                "the columns: `{name}` has {} rows, `{}` {rows}: the columns differ in length",
                c.len(),
                columns[0].0
            ),
        ));
    }
    if rows == 0 {
        return Err(InputError::file(
            source,
            "the columns: the track has no rows",
        ));
    }
    if layout.needs_frame() {
        return Err(InputError::file(
            source,
            "the columns: ra_deg and dec_deg need their inertial frame, which columns in memory cannot state: give the track as a CSV with a `# frame: EME2000` line (or GCRF, ICRF, TEME), or a TDM",
        ));
    }
    let cells = (0..rows).map(|r| Ok((r + 1, columns.iter().map(|(_, c)| c.cell(r)).collect())));
    let (used, reason) = datum_in_force(o.geodetic, datum, Format::Columns);
    let (points, epoch_utc) = layout.read(cells, &place, used, o)?;
    Ok(Track {
        epoch_utc,
        datum: Some(used),
        datum_reason: Some(reason),
        ..Track::new(source.to_path_buf(), points)
    })
}
