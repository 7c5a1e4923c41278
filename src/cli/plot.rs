//! `reentry-fit plot TRAJECTORY.csv [--compare OTHER.csv] --out-dir DIR
//! [--format png|svg|both]` and `reentry-fit vinh [--lift-to-drag LIST] --out-dir DIR`.

use std::path::{Path, PathBuf};

use clap::{Args, ValueEnum};
use reentry_fit::error::{Error, EXIT_OK};
use reentry_fit::io::{trajectory_csv, vinh_csv, write_atomically};
use reentry_fit::model::vinh::VinhParams;
use reentry_fit::plot::{trajectory_plots, vinh_plots, Figure, Format};

/// Image format.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum FormatArg {
    /// PNG (1000 × 700).
    Png,
    /// SVG.
    Svg,
    /// Both.
    Both,
}

impl From<FormatArg> for Format {
    fn from(f: FormatArg) -> Self {
        match f {
            FormatArg::Png => Format::Png,
            FormatArg::Svg => Format::Svg,
            FormatArg::Both => Format::Both,
        }
    }
}

#[derive(Debug, Args)]
pub struct PlotArgs {
    /// Trajectory CSV (as `simulate` writes it).
    trajectory: PathBuf,
    /// A second trajectory to overlay, with a legend. Repeatable.
    #[arg(long, value_name = "OTHER.csv")]
    compare: Vec<PathBuf>,
    /// Where the images go (created if needed).
    #[arg(long, value_name = "DIR")]
    out_dir: PathBuf,
    /// Image format.
    #[arg(long, value_enum, default_value = "png")]
    format: FormatArg,
}

#[derive(Debug, Args)]
pub struct VinhArgs {
    /// L/D values, comma-separated.
    #[arg(
        long,
        value_name = "LIST",
        value_delimiter = ',',
        default_value = "0.1,1.725,3.35,4.975,6.6",
        allow_negative_numbers = true
    )]
    lift_to_drag: Vec<f64>,
    /// Where the CSV and images go (created if needed).
    #[arg(long, value_name = "DIR")]
    out_dir: PathBuf,
    /// Image format.
    #[arg(long, value_enum, default_value = "png")]
    format: FormatArg,
}

fn create_dir(dir: &Path) -> Result<(), Error> {
    std::fs::create_dir_all(dir).map_err(|source| Error::Output {
        path: dir.to_path_buf(),
        source,
    })
}

/// Writes every figure; returns how many files.
/// Writes every figure into `dir` (the library's `plot::write_all`).
pub fn write_all(figures: &[Figure], dir: &Path, format: Format) -> Result<usize, Error> {
    reentry_fit::plot::write_all(figures, dir, format)
}

pub fn run_plot(a: &PlotArgs) -> Result<i32, Error> {
    let mut tables = vec![trajectory_csv::read(&a.trajectory)?];
    for c in &a.compare {
        tables.push(trajectory_csv::read(c)?);
    }
    let n = write_all(
        &trajectory_plots::figures(&tables),
        &a.out_dir,
        a.format.into(),
    )?;
    eprintln!("{n} images in {}", a.out_dir.display());
    Ok(EXIT_OK)
}

pub fn run_vinh(a: &VinhArgs) -> Result<i32, Error> {
    if a.lift_to_drag.is_empty() || a.lift_to_drag.iter().any(|e| !(e.is_finite() && *e > 0.0)) {
        return Err(Error::Usage(format!(
            "--lift-to-drag needs positive values (got {:?})",
            a.lift_to_drag
        )));
    }
    let table = VinhParams::default().table(&a.lift_to_drag);
    create_dir(&a.out_dir)?;
    write_atomically(&a.out_dir.join("vinh.csv"), |w| vinh_csv::write(&table, w))?;
    let n = write_all(&vinh_plots::figures(&table), &a.out_dir, a.format.into())?;
    eprintln!("vinh.csv and {n} images in {}", a.out_dir.display());
    Ok(EXIT_OK)
}
