//! The residuals CSV of a fit: `t_s`, observed − model north/east/up (km), and the
//! same divided by their sigmas.

use std::io::Write;

use crate::fit::FitResult;
use crate::track::Track;

/// Column names of a position track.
pub const COLUMNS: [&str; 8] = [
    "t_s",
    "north_km",
    "east_km",
    "up_km",
    "north_norm",
    "east_norm",
    "up_norm",
    "edited",
];

/// Column names of a radar track: the position residuals are those of the point
/// the measurement implies, the normalized ones the measurements' own (with
/// `range_rate_norm` after `el_norm` when range rate is measured).
pub const RADAR_COLUMNS: [&str; 8] = [
    "t_s",
    "north_km",
    "east_km",
    "up_km",
    "range_norm",
    "az_norm",
    "el_norm",
    "edited",
];

/// Writes one row per observation; `edited` is 1 for a point the fit left out as an
/// outlier.
pub fn write(track: &Track, res: &FitResult, out: &mut dyn Write) -> std::io::Result<()> {
    let mut w = csv::Writer::from_writer(out);
    let rr = track.has_range_rate();
    let mut header: Vec<&str> = if track.is_radar() {
        RADAR_COLUMNS.to_vec()
    } else {
        COLUMNS.to_vec()
    };
    if rr {
        header.insert(7, "range_rate_norm");
    }
    w.write_record(&header)?;
    let edited = res.edited_mask(track.points.len());
    for (((o, r), z), e) in track
        .points
        .iter()
        .zip(&res.residuals_km)
        .zip(&res.normalized)
        .zip(edited)
    {
        super::write_f64_record(
            &mut w,
            &[
                o.t_s,
                r[0],
                r[1],
                r[2],
                z[0],
                z[1],
                z[2],
                f64::from(u8::from(e)),
            ],
        )?;
    }
    w.flush()
}
