//! Observed tracks: time-stamped geodetic positions with optional per-point sigmas
//! (SPEC §6), read from CSV.

use std::io::Write;
use std::path::{Path, PathBuf};

use crate::error::InputError;

/// One observed position.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Observation {
    /// Time (s).
    pub t_s: f64,
    /// Latitude (rad).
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
}

/// An observed track, time strictly increasing.
#[derive(Clone, Debug, PartialEq)]
pub struct Track {
    /// Where it came from.
    pub source: PathBuf,
    /// The points.
    pub points: Vec<Observation>,
}

impl Track {
    /// True when every point carries its own sigmas.
    pub fn has_sigmas(&self) -> bool {
        self.points
            .iter()
            .all(|p| p.sigma_h_km.is_some() && p.sigma_v_km.is_some())
    }

    /// First and last time (s).
    pub fn span_s(&self) -> (f64, f64) {
        (
            self.points.first().map_or(f64::NAN, |p| p.t_s),
            self.points.last().map_or(f64::NAN, |p| p.t_s),
        )
    }
}

fn column_index(headers: &csv::StringRecord, name: &str) -> Option<usize> {
    headers
        .iter()
        .position(|h| h.trim_start_matches('\u{feff}').trim() == name)
}

/// Reads a geodetic track CSV: columns `t_s, lat_deg, lon_deg, alt_km` found by name
/// in any order, optional `sigma_km` or `sigma_h_km` + `sigma_v_km`; `#` comment
/// lines, CRLF line ends and a UTF-8 byte-order mark are accepted.
pub fn read_csv(path: &Path) -> Result<Track, InputError> {
    let bytes = std::fs::read(path)
        .map_err(|e| InputError::file(path, format!("cannot read track: {e}")))?;
    parse_csv(path, &bytes)
}

/// Parses track CSV text; `path` names it in errors.
pub fn parse_csv(path: &Path, bytes: &[u8]) -> Result<Track, InputError> {
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    // Physical lines, numbered as in the file, without comments and blank lines.
    // Each line is split by the csv crate on its own: its record positions do not
    // count the blank lines it skips, and messages must give the file's line.
    let split = |line_no: usize, line: &[u8]| -> Result<csv::StringRecord, InputError> {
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
        .ok_or_else(|| InputError::file(path, "the track is empty (no header line)"))?;
    let headers = split(header_line, header_bytes)?;
    let need = |name: &str| {
        column_index(&headers, name).ok_or_else(|| {
            InputError::at_line(
                path,
                header_line,
                None,
                format!(
                    "missing column `{name}` (a track needs t_s, lat_deg, lon_deg, alt_km; found: {})",
                    headers.iter().collect::<Vec<_>>().join(", ")
                ),
            )
        })
    };
    let (ct, clat, clon, calt) = (
        need("t_s")?,
        need("lat_deg")?,
        need("lon_deg")?,
        need("alt_km")?,
    );
    let cs = column_index(&headers, "sigma_km");
    let csh = column_index(&headers, "sigma_h_km");
    let csv_ = column_index(&headers, "sigma_v_km");
    if csh.is_some() != csv_.is_some() {
        return Err(InputError::at_line(
            path,
            header_line,
            None,
            "give both sigma_h_km and sigma_v_km, or sigma_km".to_string(),
        ));
    }
    if cs.is_some() && csh.is_some() {
        return Err(InputError::at_line(
            path,
            header_line,
            None,
            "give sigma_km or sigma_h_km/sigma_v_km, not both".to_string(),
        ));
    }
    let mut points: Vec<Observation> = Vec::new();
    for (line, text) in lines {
        let rec = split(line, text)?;
        let field = |c: usize| -> Result<f64, InputError> {
            let name = &headers[c];
            let text = rec.get(c).ok_or_else(|| {
                InputError::at_line(
                    path,
                    line,
                    Some(c + 1),
                    format!("column `{name}` (field {}) is missing", c + 1),
                )
            })?;
            let x: f64 = text.parse().map_err(|_| {
                InputError::at_line(
                    path,
                    line,
                    Some(c + 1),
                    format!(
                        "column `{name}` (field {}): cannot read {text:?} as a number",
                        c + 1
                    ),
                )
            })?;
            if !x.is_finite() {
                return Err(InputError::at_line(
                    path,
                    line,
                    Some(c + 1),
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
                Err(InputError::at_line(
                    path,
                    line,
                    Some(c + 1),
                    format!(
                        "column `{}` (field {}): a sigma must be > 0 (got {x})",
                        &headers[c],
                        c + 1
                    ),
                ))
            }
        };
        let t_s = field(ct)?;
        let lat_deg = field(clat)?;
        if lat_deg.abs() >= 90.0 {
            return Err(InputError::at_line(
                path,
                line,
                Some(clat + 1),
                format!(
                    "column `lat_deg` (field {}): {lat_deg} is not strictly between -90 and 90",
                    clat + 1
                ),
            ));
        }
        let (sigma_h_km, sigma_v_km) = match (cs, csh, csv_) {
            (Some(c), _, _) => {
                let s = positive(c)?;
                (Some(s), Some(s))
            }
            (None, Some(h), Some(v)) => (Some(positive(h)?), Some(positive(v)?)),
            _ => (None, None),
        };
        if let Some(prev) = points.last() {
            if t_s <= prev.t_s {
                return Err(InputError::at_line(
                    path,
                    line,
                    Some(ct + 1),
                    format!("column `t_s`: time {t_s} is not after the previous point's {} (line {}); times must be strictly increasing", prev.t_s, prev.line),
                ));
            }
        }
        points.push(Observation {
            t_s,
            lat_rad: lat_deg.to_radians(),
            lon_rad: field(clon)?.to_radians(),
            alt_km: field(calt)?,
            sigma_h_km,
            sigma_v_km,
            line,
        });
    }
    if points.is_empty() {
        return Err(InputError::file(path, "the track has no points"));
    }
    Ok(Track {
        source: path.to_path_buf(),
        points,
    })
}

/// Writes a track as CSV (`t_s,lat_deg,lon_deg,alt_km[,sigma_km]`) after `#` comment
/// lines, values in shortest round-trip form.
pub fn write_csv(track: &Track, comments: &[String], out: &mut dyn Write) -> std::io::Result<()> {
    for c in comments {
        writeln!(out, "# {c}")?;
    }
    let with_sigma = track.has_sigmas();
    let uniform = with_sigma && track.points.iter().all(|p| p.sigma_h_km == p.sigma_v_km);
    let mut w = csv::Writer::from_writer(out);
    let mut header = vec!["t_s", "lat_deg", "lon_deg", "alt_km"];
    if uniform {
        header.push("sigma_km");
    } else if with_sigma {
        header.extend(["sigma_h_km", "sigma_v_km"]);
    }
    w.write_record(&header)?;
    let mut b: [ryu::Buffer; 6] = std::array::from_fn(|_| ryu::Buffer::new());
    for p in &track.points {
        let [b0, b1, b2, b3, b4, b5] = &mut b;
        let mut rec = vec![
            crate::io::fmt_f64(b0, p.t_s).to_string(),
            crate::io::fmt_f64(b1, p.lat_rad.to_degrees()).to_string(),
            crate::io::fmt_f64(b2, p.lon_rad.to_degrees()).to_string(),
            crate::io::fmt_f64(b3, p.alt_km).to_string(),
        ];
        if with_sigma {
            rec.push(crate::io::fmt_f64(b4, p.sigma_h_km.unwrap_or(f64::NAN)).to_string());
            if !uniform {
                rec.push(crate::io::fmt_f64(b5, p.sigma_v_km.unwrap_or(f64::NAN)).to_string());
            }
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
        let t = parse("\u{feff}# a comment\r\nalt_km,t_s,lon_deg,lat_deg\r\n# another\r\n100,0,-140,25\r\n99.5,1,-139.9,25.1\r\n").unwrap();
        assert_eq!(t.points.len(), 2);
        assert_eq!(t.points[1].t_s, 1.0);
        assert_eq!(t.points[1].alt_km, 99.5);
        assert!((t.points[1].lat_rad.to_degrees() - 25.1).abs() < 1e-12);
        assert_eq!(t.points[1].line, 5);
        assert!(!t.has_sigmas());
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
