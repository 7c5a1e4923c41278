//! `reentry-fit batch TRACKS... --out-dir D [--jobs N] [fit options]`: the command
//! line of the library's [`reentry_fit::batch`] (many tracks fitted in parallel,
//! one report per track, a summary table), with a progress bar.

use std::path::PathBuf;

use clap::Args;

use reentry_fit::batch::{exit_code, expand_inputs, fit_all, write_summary, Status, SummaryRow};
use reentry_fit::error::Error;

use super::fit::FitOptionArgs;

/// `reentry-fit batch`.
#[derive(Debug, Args)]
#[command(
    after_help = "Examples:\n  reentry-fit batch fixtures/ --out-dir batch-out --jobs 2\n  reentry-fit batch 'runs/2026-*.csv' --out-dir batch-out --max-maneuvers 4"
)]
pub struct BatchArgs {
    /// Tracks: files, directories (their track files, recursively: .csv, .mcap,
    /// .tdm, .oem, and any file that holds a CCSDS TDM or OEM or an MCAP log) or
    /// glob patterns (quoted, e.g. 'runs/*.txt': every file they match).
    #[arg(required = true, value_name = "TRACKS")]
    pub tracks: Vec<String>,
    /// Write each track's report.json under DIR/NAME/, and DIR/summary.csv and
    /// DIR/summary.jsonl.
    #[arg(long, value_name = "DIR", help_heading = "Outputs")]
    pub out_dir: PathBuf,
    /// Tracks fitted at once (default: the available cores).
    #[arg(long, value_name = "N")]
    pub jobs: Option<usize>,
    #[command(flatten)]
    pub options: FitOptionArgs,
}

/// `reentry-fit batch`: returns the exit code (see the module's doc).
pub fn run(a: &BatchArgs) -> Result<i32, Error> {
    // The options are checked once, before any fit (a track-dependent check, e.g.
    // a --switch outside a track, is that track's failure).
    let analysis = a.options.analysis()?;
    analysis.validate()?;
    let jobs = match a.jobs {
        Some(0) => return Err(Error::Usage("--jobs 0: give at least 1".into())),
        Some(n) => n,
        None => std::thread::available_parallelism().map_or(1, |n| n.get()),
    };
    let inputs = expand_inputs(&a.tracks, &a.out_dir)?;
    let bar = indicatif::ProgressBar::new(inputs.len() as u64);
    bar.set_style(
        indicatif::ProgressStyle::with_template(
            "{bar:40} {pos}/{len} tracks [{elapsed_precise}, ETA {eta}] {msg}",
        )
        .expect("valid template"),
    );
    let show = |row: &SummaryRow| {
        if let Some(e) = &row.error {
            let msg = if e.contains(&row.file) {
                e.clone()
            } else {
                format!("{}: {e}", row.file)
            };
            bar.suspend(|| eprintln!("reentry-fit: error: {msg}"));
        }
        bar.set_message(row.name.clone());
        bar.inc(1);
    };
    let rows = fit_all(&inputs, &a.out_dir, &analysis, jobs, &show)?;
    bar.finish_and_clear();
    write_summary(&a.out_dir, &rows)?;
    let count = |s: Status| rows.iter().filter(|r| r.status == s).count();
    println!(
        "{} tracks: {} converged, {} not converged, {} bad input, {} failed ({} resumed); summary in {}",
        rows.len(),
        count(Status::Converged),
        count(Status::NotConverged),
        count(Status::BadInput),
        count(Status::Failed),
        rows.iter().filter(|r| r.resumed).count(),
        a.out_dir.join("summary.csv").display()
    );
    Ok(exit_code(rows.iter().map(|r| r.exit_code)))
}
