//! Reading a table atmosphere (docs/formats.md, "Table atmosphere CSV"): columns
//! `alt_km`, `density_kg_m3` and optionally `temperature_k`, found by name; `#`
//! comment lines (the first one, if any, is kept as the table's provenance); CRLF
//! line ends and a UTF-8 byte-order mark accepted. Errors name the file, the line
//! and the column.

use std::path::Path;
use std::sync::Arc;

use crate::error::InputError;
use crate::model::AtmosphereTable;

/// The columns a table may have.
const COLUMNS: [&str; 3] = ["alt_km", "density_kg_m3", "temperature_k"];

/// The model atmosphere that `spec` names, as `--atmosphere` takes it:
/// `exponential` (the thesis's), `us76`, `table:FILE` (a CSV read by [`read`]), or
/// `auto` and `nrlmsise00[:…]` (the exponential here; the climatology made for the
/// track when the fit starts, `crate::climatology`).
pub fn atmosphere(spec: &str) -> Result<crate::model::Atmosphere, crate::error::Error> {
    use crate::model::Atmosphere;
    Ok(match spec {
        "exponential" => Atmosphere::default(),
        "us76" => Atmosphere::Us76,
        // Made for the track when the fit starts (`FitOptions::climatology`,
        // `crate::climatology`); checked here, the exponential air in the meantime.
        c if c == "auto" || c.starts_with("nrlmsise00") => {
            crate::climatology::Climatology::parse(c)?;
            Atmosphere::default()
        }
        other => match other.strip_prefix("table:") {
            Some(file) if !file.is_empty() => Atmosphere::Table(read(Path::new(file))?),
            _ => {
                return Err(crate::error::Error::Usage(format!(
                    "--atmosphere {other}: expected auto, exponential, us76, table:FILE or nrlmsise00[:UTC[,LAT,LON]]"
                )))
            }
        },
    })
}

/// Reads and checks the table atmosphere in `path` (altitudes strictly increasing,
/// densities and temperatures positive, at least
/// [`crate::model::atmosphere_table::MIN_ROWS`] rows).
pub fn read(path: &Path) -> Result<Arc<AtmosphereTable>, InputError> {
    let bytes = std::fs::read(path)
        .map_err(|e| InputError::file(path, format!("cannot read the atmosphere table: {e}")))?;
    parse(path, &bytes)
}

/// Parses table-atmosphere text; `path` names it in errors.
pub fn parse(path: &Path, bytes: &[u8]) -> Result<Arc<AtmosphereTable>, InputError> {
    let bytes = bytes.strip_prefix(b"\xEF\xBB\xBF").unwrap_or(bytes);
    let text = std::str::from_utf8(bytes).map_err(|e| {
        let (line, column) = crate::error::line_column(
            &String::from_utf8_lossy(&bytes[..e.valid_up_to()]),
            e.valid_up_to(),
        );
        InputError::at_line(path, line, Some(column), "the file is not UTF-8 text")
    })?;
    let mut provenance: Option<String> = None;
    let mut header: Option<(usize, Vec<String>)> = None;
    let mut index = [None; 3];
    let (mut alt, mut rho, mut temp) = (Vec::new(), Vec::new(), Vec::new());
    let mut lines_of_rows = Vec::new();
    for (i, raw) in text.lines().enumerate() {
        let line_no = i + 1;
        let line = raw.trim_end_matches('\r').trim();
        if line.is_empty() {
            continue;
        }
        if let Some(c) = line.strip_prefix('#') {
            if provenance.is_none() && header.is_none() {
                provenance = Some(c.trim().to_string());
            }
            continue;
        }
        let fields: Vec<&str> = line.split(',').map(str::trim).collect();
        let Some((_, names)) = &header else {
            for (c, name) in fields.iter().enumerate() {
                match COLUMNS.iter().position(|k| k == name) {
                    Some(k) if index[k].is_none() => index[k] = Some(c),
                    Some(_) => {
                        return Err(InputError::at_line(
                            path,
                            line_no,
                            Some(c + 1),
                            format!("column `{name}` is given twice"),
                        ))
                    }
                    None => {
                        return Err(InputError::at_line(
                            path,
                            line_no,
                            Some(c + 1),
                            format!(
                                "unknown column `{name}` (a table atmosphere has alt_km, density_kg_m3 and optionally temperature_k)"
                            ),
                        ))
                    }
                }
            }
            for k in 0..2 {
                if index[k].is_none() {
                    return Err(InputError::at_line(
                        path,
                        line_no,
                        None,
                        format!("missing column `{}`", COLUMNS[k]),
                    ));
                }
            }
            header = Some((line_no, fields.iter().map(|s| s.to_string()).collect()));
            continue;
        };
        if fields.len() != names.len() {
            return Err(InputError::at_line(
                path,
                line_no,
                None,
                format!("{} fields, the header has {}", fields.len(), names.len()),
            ));
        }
        let number = |k: usize| -> Result<Option<f64>, InputError> {
            let Some(c) = index[k] else { return Ok(None) };
            fields[c].parse::<f64>().map(Some).map_err(|_| {
                InputError::at_line(
                    path,
                    line_no,
                    Some(c + 1),
                    format!(
                        "column `{}`: cannot read {:?} as a number",
                        COLUMNS[k], fields[c]
                    ),
                )
            })
        };
        alt.push(number(0)?.expect("alt_km is required"));
        rho.push(number(1)?.expect("density_kg_m3 is required"));
        if let Some(t) = number(2)? {
            temp.push(t);
        }
        lines_of_rows.push(line_no);
    }
    if header.is_none() {
        return Err(InputError::file(
            path,
            "the whole file: no header line (alt_km,density_kg_m3[,temperature_k])",
        ));
    }
    let label = match &provenance {
        Some(p) => format!("{} ({p})", path.display()),
        None => path.display().to_string(),
    };
    let temperature = index[2].map(|_| temp);
    AtmosphereTable::new(label, alt, rho, temperature)
        .map(Arc::new)
        .map_err(|e| {
            let line = lines_of_rows
                .get(e.row)
                .copied()
                .or(header.as_ref().map(|h| h.0))
                .unwrap_or(1);
            let column = e
                .column
                .and_then(|name| COLUMNS.iter().position(|k| *k == name))
                .and_then(|k| index[k])
                .map(|c| c + 1);
            InputError::at_line(path, line, column, e.message)
        })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn parse_str(text: &str) -> Result<Arc<AtmosphereTable>, InputError> {
        parse(Path::new("air.csv"), text.as_bytes())
    }

    #[test]
    fn reads_columns_by_name_with_comments_and_provenance() {
        let t = parse_str(
            "\u{feff}# NRLMSIS 2.0 at some date\r\ntemperature_k,alt_km,density_kg_m3\r\n288,0,1.2\n280,1,1.1\n# a comment\n270,2,1.0\n260,3,0.9\n",
        )
        .unwrap();
        assert!(t.label.contains("NRLMSIS 2.0 at some date"), "{}", t.label);
        assert!(t.has_temperature());
        assert!((t.density_kg_m3(1.0) - 1.1).abs() < 1e-12);
    }

    #[test]
    fn bad_tables_name_file_line_and_column() {
        for (text, line, column, words) in [
            (
                "alt_km,density_kg_m3\n0,1\n1,0.9\n1,0.8\n2,0.7\n",
                4,
                Some(1),
                "increase",
            ),
            (
                "alt_km,density_kg_m3\n0,1\n1,0.9\n2,-0.8\n3,0.7\n",
                4,
                Some(2),
                "positive",
            ),
            (
                "alt_km,density_kg_m3\n0,1\n1,0.9\n2,x\n3,0.7\n",
                4,
                Some(2),
                "cannot read",
            ),
            ("alt_km,density_kg_m3\n0,1\n1,0.9\n", 3, None, "at least"),
            ("alt_km,rho\n0,1\n", 1, Some(2), "unknown column"),
            ("alt_km\n0\n", 1, None, "missing column"),
            ("alt_km,density_kg_m3\n0,1,2\n", 2, None, "fields"),
        ] {
            let e = parse_str(text).unwrap_err();
            assert_eq!((e.line, e.column), (Some(line), column), "{text:?}: {e}");
            assert!(e.message.contains(words), "{text:?}: {e}");
        }
        let e = parse_str("# only a comment\n").unwrap_err();
        assert!(e.to_string().contains("the whole file"), "{e}");
    }
}
