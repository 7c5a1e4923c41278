//! The files a fit writes (docs/formats.md): the JSON report, the `--out-dir`
//! folder (the fitted trajectory, the residuals, the report, the run log, the
//! figures), the MCAP run log, and the CCSDS OEM and RDM. Each is written
//! atomically (a temporary file renamed when complete). `reentry-fit fit`, `batch`
//! and the Python bindings write through [`Outputs::write`].

use std::io::Write;
use std::path::PathBuf;

use crate::analysis::{Analysis, Outcome};
use crate::ccsds::fit_outputs::{self, CcsdsOutputs};
use crate::error::Error;
use crate::fit::report::FitReport;
use crate::io::{residuals_csv, trajectory_csv, write_atomically};

/// What to write of a fit.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Outputs {
    /// The JSON report (`--json`).
    pub json: Option<PathBuf>,
    /// `fit.csv` (the fitted trajectory on a 1-s grid), `residuals.csv`,
    /// `report.json`, `run.mcap` (unless `log` says elsewhere) and `plots/`
    /// (`--out-dir`).
    pub out_dir: Option<PathBuf>,
    /// The MCAP run log (`--log`; default with `out_dir`: `DIR/run.mcap`).
    pub log: Option<PathBuf>,
    /// The CCSDS messages.
    pub ccsds: CcsdsOutputs,
    /// The command line the run was given, recorded in the log's metadata when
    /// there is one (the CLI's; a library or Python run has none: its options are
    /// recorded either way).
    pub command_line: Option<String>,
}

/// Writes `report` as `--json` does (pretty JSON and a final newline).
pub fn write_report_json(report: &FitReport, w: &mut dyn Write) -> std::io::Result<()> {
    serde_json::to_writer_pretty(&mut *w, report).map_err(std::io::Error::other)?;
    writeln!(w)
}

impl Outputs {
    /// The run log's path: `log`, else `DIR/run.mcap` with an `out_dir`.
    pub fn log_path(&self) -> Option<PathBuf> {
        self.log
            .clone()
            .or_else(|| self.out_dir.as_ref().map(|d| d.join("run.mcap")))
    }

    /// Refuses, before the fit, outputs that cannot be written of a fit of
    /// `track` (`predict_impact`: whether an impact is to be predicted): an RDM
    /// without the impact, CCSDS messages without calendar times.
    pub fn check(&self, track: &crate::track::Track, predict_impact: bool) -> Result<(), Error> {
        fit_outputs::check(&self.ccsds, track, predict_impact)
    }

    /// The whole of a fit that writes: `analysis` checked, the track of `source`
    /// loaded, these outputs checked against it (before the fit: an RDM without an
    /// impact, CCSDS messages without calendar times), the analysis run
    /// (`observer` sees the fit's progress) and the outputs written. What
    /// `reentry-fit fit` and the Python bindings do.
    pub fn run<'a>(
        &self,
        analysis: &Analysis,
        source: impl Into<crate::track::Source<'a>>,
        observer: Option<std::sync::Arc<dyn crate::fit::FitObserver>>,
    ) -> Result<Outcome, Error> {
        analysis.validate()?;
        let track = crate::track::load(source, &analysis.load)?.track;
        self.check(&track, analysis.impact.is_some())?;
        let outcome = analysis.run_track(track, observer)?;
        self.write(&outcome)?;
        Ok(outcome)
    }

    /// Writes every output asked for of `outcome`.
    pub fn write(&self, outcome: &Outcome) -> Result<(), Error> {
        let Outcome {
            track,
            result: res,
            report,
        } = outcome;
        let json = |w: &mut dyn Write| write_report_json(report, w);
        if let Some(path) = &self.json {
            write_atomically(path, json)?;
        }
        fit_outputs::write(&self.ccsds, track, res, report)?;
        let log_path = self.log_path();
        if self.out_dir.is_none() && log_path.is_none() {
            return Ok(());
        }
        // The nine-state fitted flight, integrated only for the outputs that show it.
        let traj = res.trajectory()?;
        if let Some(dir) = &self.out_dir {
            std::fs::create_dir_all(dir).map_err(|source| Error::Output {
                path: dir.clone(),
                source,
            })?;
            write_atomically(&dir.join("fit.csv"), |w| {
                trajectory_csv::write(&traj, 1.0, w)
            })?;
            write_atomically(&dir.join("residuals.csv"), |w| {
                residuals_csv::write(track, res, w)
            })?;
            write_atomically(&dir.join("report.json"), json)?;
            let figures =
                crate::plot::fit_plots::figures(track, res, &traj, report.impact.as_ref());
            crate::plot::write_all(&figures, &dir.join("plots"), crate::plot::Format::Png)?;
        }
        if let Some(path) = &log_path {
            crate::runlog::write_fit_log(
                path,
                track,
                res,
                &traj,
                report,
                self.command_line.as_deref(),
            )?;
        }
        Ok(())
    }
}
