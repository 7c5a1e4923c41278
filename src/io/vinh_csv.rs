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
    let mut b: [ryu::Buffer; 8] = std::array::from_fn(|_| ryu::Buffer::new());
    for p in table {
        let vals = [
            p.lift_to_drag,
            p.u,
            p.v_km_s,
            p.alt_km,
            p.gamma_deg,
            p.range_km,
            p.time_s,
            p.decel_g,
        ];
        let mut it = b.iter_mut();
        let rec: Vec<&str> = vals
            .iter()
            .map(|&x| super::fmt_f64(it.next().expect("a buffer per column"), x))
            .collect();
        w.write_record(&rec)?;
    }
    w.flush()
}
