//! Pictures: the thesis's trajectory plots, fit diagnostics and the first-order Vinh
//! figures. Plots only read data (trajectory tables, a fit result, closed forms);
//! they never run a simulation.

pub mod detection_plots;
pub mod figure;
pub mod fit_plots;
pub mod trajectory_plots;
pub mod vinh_plots;

pub use figure::{Figure, Format, Panel, Series, Style};

/// Writes every figure of `figures` into `dir` (created if needed) in `format`;
/// returns the number of files written.
pub fn write_all(
    figures: &[Figure],
    dir: &std::path::Path,
    format: Format,
) -> Result<usize, crate::error::Error> {
    std::fs::create_dir_all(dir).map_err(|source| crate::error::Error::Output {
        path: dir.to_path_buf(),
        source,
    })?;
    let mut n = 0;
    for f in figures {
        n += f.write(dir, format)?.len();
    }
    Ok(n)
}
