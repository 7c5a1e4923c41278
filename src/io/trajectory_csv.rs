//! The trajectory CSV (docs/formats.md, "Trajectory CSV").

use std::io::Write;

use crate::model::{state::idx, Derived};
use crate::trajectory::{Sample, Trajectory};

/// Column names, with units.
pub const COLUMNS: [&str; 16] = [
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
];

/// The values of the [`COLUMNS`] at one output sample of `traj`.
pub fn row(traj: &Trajectory, s: &Sample) -> [f64; 16] {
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

/// Reads a trajectory CSV (the columns of [`COLUMNS`] needed by the plots must be
/// there; others are kept). Errors name the file, line and column.
pub fn read(path: &std::path::Path) -> Result<TrajectoryTable, crate::error::InputError> {
    use crate::error::InputError;
    let text = std::fs::read_to_string(path)
        .map_err(|e| InputError::file(path, format!("cannot read trajectory: {e}")))?;
    let mut lines = text
        .lines()
        .enumerate()
        .map(|(i, l)| (i + 1, l.trim_end_matches('\r')))
        .filter(|(_, l)| !l.trim().is_empty() && !l.trim_start().starts_with('#'));
    let (hl, header) = lines
        .next()
        .ok_or_else(|| InputError::file(path, "the trajectory is empty"))?;
    let names: Vec<String> = header
        .split(',')
        .map(|s| s.trim().trim_start_matches('\u{feff}').to_string())
        .collect();
    for need in [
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
    ] {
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
        rows.push(row);
    }
    if rows.is_empty() {
        return Err(InputError::file(path, "the trajectory has no rows"));
    }
    Ok(TrajectoryTable {
        source: path.to_path_buf(),
        names,
        rows,
    })
}
