//! File output. Every file is written under a temporary name beside its target and
//! renamed on success, so a failed run never leaves a half-written file.

pub mod atomic;
pub mod mcap_log;
pub mod mcap_track;
pub mod residuals_csv;
pub mod trajectory_csv;
pub mod vinh_csv;

pub use atomic::write_atomically;

/// Shortest round-trip text of an `f64` (ryu): parsing it gives the same bits back.
pub fn fmt_f64(buf: &mut ryu::Buffer, x: f64) -> &str {
    if x.is_finite() {
        buf.format_finite(x)
    } else if x.is_nan() {
        "NaN"
    } else if x > 0.0 {
        "inf"
    } else {
        "-inf"
    }
}
