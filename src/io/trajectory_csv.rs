//! The trajectory CSV (docs/formats.md, "Trajectory CSV").

use std::io::Write;

use crate::model::{state::idx, Derived};
use crate::trajectory::{Sample, Trajectory};

/// Column names, with units.
pub const COLUMNS: [&str; 17] = [
    "t_s",
    "v_km_s",
    "gamma_rad",
    "psi_deg",
    "alt_km",
    "s_km",
    "n_km",
    "e_km",
    "lat_deg",
    "lon_deg",
    "q_pa",
    "load_g",
    "cl",
    "cd",
    "heat_w_m2",
    "mach",
    "bank_deg",
];

/// The values of the [`COLUMNS`] at one output sample of `traj`.
pub fn row(traj: &Trajectory, s: &Sample) -> [f64; 17] {
    let y = &s.state;
    let aero = &traj.schedule.segments[s.segment];
    let d = Derived::at(&traj.earth, &traj.vehicle, aero, y);
    [
        s.t_s,
        y[idx::V],
        y[idx::GAMMA],
        y[idx::PSI].to_degrees(),
        y[idx::H],
        y[idx::S],
        y[idx::N],
        y[idx::E],
        y[idx::LAT].to_degrees(),
        y[idx::LON].to_degrees(),
        d.q_pa,
        d.load_g,
        aero.cl,
        aero.cd,
        d.heat_w_m2,
        d.mach,
        traj.bank_rad_at(s.t_s, s.segment).to_degrees(),
    ]
}

/// Writes `traj` sampled every `step_s` seconds (plus its last instant), one row per
/// output time, values in shortest round-trip form. At a switch time the row carries
/// the new segment's coefficients.
pub fn write(traj: &Trajectory, step_s: f64, out: &mut dyn Write) -> std::io::Result<()> {
    let mut w = csv::Writer::from_writer(out);
    w.write_record(COLUMNS)?;
    for s in traj.sample(step_s) {
        super::write_f64_record(&mut w, &row(traj, &s))?;
    }
    w.flush()?;
    Ok(())
}

/// Refuses a row whose needed columns are not finite, or whose speed or altitude no
/// flight has.
fn check_row(
    path: &std::path::Path,
    line: usize,
    names: &[String],
    row: &[f64],
) -> Result<(), crate::error::InputError> {
    use crate::limits::{in_range, ALT_RANGE_KM, SPEED_RANGE_KM_S};
    for (c, name) in names.iter().enumerate() {
        let x = row[c];
        let checked = match name.as_str() {
            "v_km_s" => in_range(
                "column `v_km_s`",
                x,
                SPEED_RANGE_KM_S.0,
                SPEED_RANGE_KM_S.1,
                "km/s",
            ),
            "alt_km" => in_range("column `alt_km`", x, ALT_RANGE_KM.0, ALT_RANGE_KM.1, "km"),
            n if PLOT_COLUMNS.contains(&n) && !x.is_finite() => {
                Err(format!("column `{n}`: {x} is not finite"))
            }
            _ => Ok(x),
        };
        checked.map_err(|m| crate::error::InputError::at_line(path, line, Some(c + 1), m))?;
    }
    Ok(())
}

/// A trajectory CSV read back: named columns of numbers.
#[derive(Clone, Debug, PartialEq)]
pub struct TrajectoryTable {
    /// Where it came from.
    pub source: std::path::PathBuf,
    /// Column names.
    pub names: Vec<String>,
    /// Rows.
    pub rows: Vec<Vec<f64>>,
}

impl TrajectoryTable {
    /// The values of column `name`.
    pub fn column(&self, name: &str) -> Option<Vec<f64>> {
        let i = self.names.iter().position(|n| n == name)?;
        Some(self.rows.iter().map(|r| r[i]).collect())
    }
}

/// The columns `plot` needs.
pub const PLOT_COLUMNS: [&str; 10] = [
    "t_s",
    "v_km_s",
    "gamma_rad",
    "alt_km",
    "s_km",
    "n_km",
    "e_km",
    "lat_deg",
    "lon_deg",
    "q_pa",
];

/// Reads a trajectory CSV (the columns of [`PLOT_COLUMNS`] must be there; others are
/// kept). Errors name the file, line and column. The needed columns must be
/// finite, the speed in [`crate::limits::SPEED_RANGE_KM_S`] and the altitude in
/// [`crate::limits::ALT_RANGE_KM`]: a table no flight makes is refused, not drawn.
pub fn read(path: &std::path::Path) -> Result<TrajectoryTable, crate::error::InputError> {
    use crate::error::InputError;
    let text = crate::io::text::read_utf8(path, "trajectory")?;
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim_end_matches('\r')))
        .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
    let (hl, header) = lines
        .next()
        .ok_or_else(|| InputError::whole_file(path, "the trajectory is empty"))?;
    let names: Vec<String> = header
        .split(',')
        .map(|s| s.trim().trim_start_matches('\u{feff}').to_string())
        .collect();
    for need in PLOT_COLUMNS {
        if !names.iter().any(|n| n == need) {
            return Err(InputError::at_line(
                path,
                hl,
                None,
                format!("missing column `{need}`"),
            ));
        }
    }
    let mut rows = Vec::new();
    for (ln, line) in lines {
        let fields: Vec<&str> = line.split(',').collect();
        if fields.len() != names.len() {
            return Err(InputError::at_line(
                path,
                ln,
                None,
                format!("{} fields, the header has {}", fields.len(), names.len()),
            ));
        }
        let row = fields
            .iter()
            .enumerate()
            .map(|(c, f)| {
                f.trim().parse::<f64>().map_err(|_| {
                    InputError::at_line(
                        path,
                        ln,
                        Some(c + 1),
                        format!("column `{}`: cannot read {f:?} as a number", names[c]),
                    )
                })
            })
            .collect::<Result<Vec<f64>, _>>()?;
        check_row(path, ln, &names, &row)?;
        rows.push(row);
    }
    if rows.is_empty() {
        return Err(InputError::at_line(
            path,
            hl,
            None,
            "the trajectory has a header but no rows after it",
        ));
    }
    Ok(TrajectoryTable {
        source: path.to_path_buf(),
        names,
        rows,
    })
}
