//! The residuals CSV of a fit: `t_s`, observed − model north/east/up (km), and the
//! same divided by their sigmas.

use std::io::Write;

use crate::fit::FitResult;
use crate::track::Track;

/// Column names.
pub const COLUMNS: [&str; 7] = [
    "t_s",
    "north_km",
    "east_km",
    "up_km",
    "north_norm",
    "east_norm",
    "up_norm",
];

/// Writes one row per observation.
pub fn write(track: &Track, res: &FitResult, out: &mut dyn Write) -> std::io::Result<()> {
    let mut w = csv::Writer::from_writer(out);
    w.write_record(COLUMNS)?;
    for ((o, r), z) in track
        .points
        .iter()
        .zip(&res.residuals_km)
        .zip(&res.normalized)
    {
        super::write_f64_record(&mut w, &[o.t_s, r[0], r[1], r[2], z[0], z[1], z[2]])?;
    }
    w.flush()
}
