//! The trajectory CSV of SPEC §6.

use std::io::Write;

use crate::model::{state::idx, Derived};
use crate::trajectory::Trajectory;

/// Column names, with units.
pub const COLUMNS: [&str; 15] = [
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
];

/// Writes `traj` sampled every `step_s` seconds (plus its last instant), one row per
/// output time, values in shortest round-trip form. At a switch time the row carries
/// the new segment's coefficients.
pub fn write(traj: &Trajectory, step_s: f64, out: &mut dyn Write) -> std::io::Result<()> {
    let mut w = csv::Writer::from_writer(out);
    w.write_record(COLUMNS)?;
    let mut bufs: [ryu::Buffer; 15] = std::array::from_fn(|_| ryu::Buffer::new());
    for s in traj.sample(step_s) {
        let y = &s.state;
        let aero = &traj.schedule.segments[s.segment];
        let d = Derived::at(&traj.earth, &traj.vehicle, aero, y);
        let vals = [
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
        ];
        let mut it = bufs.iter_mut();
        let fields: Vec<&str> = vals
            .iter()
            .map(|&x| super::fmt_f64(it.next().expect("one buffer per column"), x))
            .collect();
        w.write_record(&fields)?;
    }
    w.flush()?;
    Ok(())
}
