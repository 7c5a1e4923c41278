//! File output. Every file is written under a temporary name beside its target and
//! renamed on success, so a failed run never leaves a half-written file.

pub mod atmosphere_csv;
pub mod atomic;
pub mod mcap_log;
pub mod mcap_track;
pub mod residuals_csv;
pub mod text;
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

/// Writes one CSV record of numbers in shortest round-trip form.
pub fn write_f64_record<W: std::io::Write>(
    w: &mut csv::Writer<W>,
    values: &[f64],
) -> csv::Result<()> {
    let mut buf = ryu::Buffer::new();
    let fields: Vec<String> = values
        .iter()
        .map(|&x| fmt_f64(&mut buf, x).to_string())
        .collect();
    w.write_record(&fields)
}
