//! Track CSV files (docs/formats.md, "Track CSV"): read (lines split into cells,
//! the `# datum:` and `# heading_rate:` lines; the columns read by `columns.rs`)
//! and written.

use std::io::Write;
use std::path::Path;

use crate::error::InputError;
use crate::geodesy;

use super::columns::{Cell, FileLines, Layout};
use super::options::LoadOptions;
use super::types::{
    datum_in_force, utc_field, Format, Geodetic, Track, DATUM_COMMENT, FRAME_COMMENT,
    HEADING_RATE_COMMENT,
};

/// Reads a track CSV with the default options (its `# datum:` line says the datum;
/// without one, WGS-84).
pub fn read_csv(path: &Path) -> Result<Track, InputError> {
    read_csv_with(path, &LoadOptions::default())
}

/// Reads a track CSV (docs/formats.md, "Track CSV"): time as `t_s` or
/// `time_utc` (ISO-8601, parsed with hifitime; t = 0 at the first row, leap seconds
/// counted); either positions `lat_deg, lon_deg, alt_km` (optional `sigma_km` or
/// `sigma_h_km` + `sigma_v_km`) or radar measurements `range_km, az_deg, el_deg`
/// (optional `range_rate_km_s`; sigmas `sigma_range_km, sigma_az_deg, sigma_el_deg,
/// sigma_range_rate_km_s` or options; the site from `site_lat_deg, site_lon_deg,
/// site_alt_km` columns or the options). Columns are found by name in any order;
/// `#` comment lines, CRLF line ends and a UTF-8 byte-order mark are accepted.
pub fn read_csv_with(path: &Path, o: &LoadOptions) -> Result<Track, InputError> {
    let bytes = std::fs::read(path)
        .map_err(|e| InputError::whole_file(path, format!("cannot read track: {e}")))?;
    parse_csv_with(path, &bytes, o)
}

/// Parses track CSV text with the default options; `path` names it in errors.
pub fn parse_csv(path: &Path, bytes: &[u8]) -> Result<Track, InputError> {
    parse_csv_with(path, bytes, &LoadOptions::default())
}

/// Splits one line of a track CSV into its cells (trimmed). A line without
/// quotes splits on its commas exactly as the csv crate would (its Trim::All trims
/// Unicode whitespace, as str::trim does), and building a csv reader per line was
/// a tenth of a fit's time; a quoted line goes to the crate. Each line is split on
/// its own: the crate's record positions do not count the blank lines it skips, and
/// messages must give the file's line.
fn split_line<'a>(
    path: &Path,
    line_no: usize,
    line: &'a [u8],
) -> Result<Vec<Cell<'a>>, InputError> {
    use std::borrow::Cow;
    if !line.contains(&b'"') {
        if let Ok(text) = std::str::from_utf8(line) {
            return Ok(text
                .split(',')
                .map(|t| Cell::Text(Cow::Borrowed(t.trim())))
                .collect());
        }
    }
    let mut rdr = csv::ReaderBuilder::new()
        .has_headers(false)
        .trim(csv::Trim::All)
        .flexible(true)
        .from_reader(line);
    match rdr.records().next() {
        Some(Ok(rec)) => Ok(rec
            .iter()
            .map(|t| Cell::Text(Cow::Owned(t.to_string())))
            .collect()),
        Some(Err(e)) => Err(InputError::at_line(
            path,
            line_no,
            None,
            format!("malformed CSV: {e}"),
        )),
        None => Ok(Vec::new()),
    }
}

/// Parses track CSV text (see [`read_csv_with`]); `path` names it in errors.
pub fn parse_csv_with(path: &Path, bytes: &[u8], o: &LoadOptions) -> Result<Track, InputError> {
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    crate::io::text::utf8(path, bytes)?;
    let Comments {
        datum: file_datum,
        heading_rate,
        frame,
    } = read_comment_lines(path, bytes)?;
    let (datum, datum_reason) = datum_in_force(o.geodetic, file_datum, Format::Csv);
    // Physical lines, numbered as in the file, without comments and blank lines.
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
    let header = split_line(path, header_line, header_bytes)?;
    let names: Vec<&str> = header
        .iter()
        .map(|c| match c {
            Cell::Text(t) => t.as_ref(),
            Cell::Number(_) => "",
        })
        .collect();
    let mut layout = Layout::of(&names, o)
        .map_err(|(c, m)| InputError::at_line(path, header_line, c.map(|c| c + 1), m))?;
    let mut notes = Vec::new();
    match (layout.needs_frame(), frame) {
        (true, None) => {
            return Err(InputError::at_line(
                path,
                header_line,
                None,
                "ra_deg and dec_deg need their inertial frame: add a `# frame: EME2000` line (or GCRF, ICRF, TEME) before the header",
            ))
        }
        (false, Some((_, line))) => {
            return Err(InputError::at_line(
                path,
                line,
                None,
                "a `# frame:` line names the frame of ra_deg and dec_deg columns, and this track has none",
            ))
        }
        (true, Some((f, _))) => {
            layout.frame = Some(f);
            notes.push(format!("right ascension and declination in {} read as the topocentric direction and turned into azimuth and elevation at each row's time_utc (IAU 2006/2000A with the bundled EOP); sigma_angle_deg is on the sky: elevation sigma it, azimuth sigma it over cos(elevation); aberration is not removed (give corrected angles)", f.ccsds_name()));
        }
        (false, None) => {}
    }
    let place = FileLines(path);
    let width = layout.width();
    let rows = lines.map(|(n, l)| {
        let cells = split_line(path, n, l)?;
        if cells.len() > width {
            return Err(InputError::at_line(
                path,
                n,
                Some(width + 1),
                format!(
                    "{} fields, the header (line {header_line}) has {width}: a field too many (a decimal comma, or a column without a name?)",
                    cells.len()
                ),
            ));
        }
        Ok((n, cells))
    });
    let (points, epoch_utc) = layout.read(rows, &place, datum, o)?;
    if points.is_empty() {
        return Err(InputError::at_line(
            path,
            header_line,
            None,
            "the track has a header but no data row after it",
        ));
    }
    Ok(Track {
        epoch_utc,
        datum: Some(datum),
        datum_reason: Some(datum_reason),
        heading_rate,
        notes,
        ..Track::new(path.to_path_buf(), points)
    })
}

/// What a track file's comment lines say.
struct Comments {
    /// `# datum:`.
    datum: Option<Geodetic>,
    /// `# heading_rate:`.
    heading_rate: Option<crate::model::HeadingRate>,
    /// `# frame:`, and its line.
    frame: Option<(crate::earth_orientation::Inertial, usize)>,
}

/// The `# datum: sphere|wgs84`, `# heading_rate: correct|thesis` and `# frame:
/// EME2000|GCRF|ICRF|TEME` comment lines of a track file (each at most once), with
/// errors at their lines.
fn read_comment_lines(path: &Path, bytes: &[u8]) -> Result<Comments, InputError> {
    use crate::earth_orientation::Inertial;
    use crate::model::HeadingRate;
    let (mut datum, mut heading) = (None, None);
    let (mut datum_line, mut heading_line) = (0, 0);
    let mut frame: Option<(Inertial, usize)> = None;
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
        } else if let Some(v) = body.strip_prefix(FRAME_COMMENT) {
            if let Some((_, first)) = frame {
                return Err(twice(FRAME_COMMENT, first));
            }
            let f = Inertial::from_ccsds(v).ok_or_else(|| {
                InputError::at_line(
                    path,
                    line,
                    None,
                    format!("`# frame: {}`: the frame of ra_deg/dec_deg is EME2000 (J2000), GCRF, ICRF or TEME", v.trim()),
                )
            })?;
            frame = Some((f, line));
        }
    }
    Ok(Comments {
        datum,
        heading_rate: heading,
        frame,
    })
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
        // Without the line the same numbers are WGS-84 geodetic, and the track says so.
        let w = parse("t_s,lat_deg,lon_deg,alt_km\n0,25,-140,100\n").unwrap();
        assert_eq!(w.datum, Some(Geodetic::Wgs84));
        assert!(w.datum_reason.unwrap().contains("no `# datum:` line"));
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
