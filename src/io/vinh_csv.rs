//! The CSV of the first-order Vinh relations.

use std::io::Write;

use crate::model::vinh::VinhPoint;

/// Column names.
pub const COLUMNS: [&str; 8] = [
    "lift_to_drag",
    "u",
    "v_km_s",
    "alt_km",
    "gamma_deg",
    "range_km",
    "time_s",
    "decel_g",
];

/// One row per point.
pub fn write(table: &[VinhPoint], out: &mut dyn Write) -> std::io::Result<()> {
    let mut w = csv::Writer::from_writer(out);
    w.write_record(COLUMNS)?;
    for p in table {
        super::write_f64_record(
            &mut w,
            &[
                p.lift_to_drag,
                p.u,
                p.v_km_s,
                p.alt_km,
                p.gamma_deg,
                p.range_km,
                p.time_s,
                p.decel_g,
            ],
        )?;
    }
    w.flush()
}
