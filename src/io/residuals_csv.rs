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

/// Every column a residual row may have, position or radar (the log's schema).
pub const ALL_COLUMNS: [&str; 12] = [
    "t_s",
    "north_km",
    "east_km",
    "up_km",
    "north_norm",
    "east_norm",
    "up_norm",
    "range_norm",
    "az_norm",
    "el_norm",
    "range_rate_norm",
    "edited",
];

/// The columns of `track`'s residuals: [`COLUMNS`], or [`RADAR_COLUMNS`] with
/// `range_rate_norm` before `edited` when range rate is measured.
pub fn columns(track: &Track) -> Vec<&'static str> {
    let mut header: Vec<&'static str> = if track.is_radar() {
        RADAR_COLUMNS.to_vec()
    } else {
        COLUMNS.to_vec()
    };
    if track.has_range_rate() {
        header.insert(7, "range_rate_norm");
    }
    header
}

/// The values of [`columns`] for each observation.
pub fn rows(track: &Track, res: &FitResult) -> Vec<Vec<f64>> {
    let rr = track.has_range_rate();
    let edited = res.residuals.edited_mask();
    track
        .points
        .iter()
        .zip(&res.residuals.km)
        .zip(&res.residuals.normalized)
        .zip(edited)
        .map(|(((o, r), z), e)| {
            let mut row = vec![o.t_s, r[0], r[1], r[2], z[0], z[1], z[2]];
            if rr {
                row.push(z[3]);
            }
            row.push(f64::from(u8::from(e)));
            row
        })
        .collect()
}

/// Writes one row per observation; `edited` is 1 for a point the fit left out as an
/// outlier.
pub fn write(track: &Track, res: &FitResult, out: &mut dyn Write) -> std::io::Result<()> {
    let mut w = csv::Writer::from_writer(out);
    w.write_record(columns(track))?;
    for row in rows(track, res) {
        super::write_f64_record(&mut w, &row)?;
    }
    w.flush()
}
