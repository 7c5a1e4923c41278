//! An analysis of one track: load it, fit it, report it (with the impact when
//! asked). What `reentry-fit fit` does before it writes anything, and what
//! `batch` and the Python bindings do for each track: every front end is a shell
//! around [`Analysis::run`].
//!
//! ```
//! use reentry_fit::analysis::Analysis;
//! let a = Analysis::default();
//! let outcome = a.run("fixtures/thesis-marv-1hz.csv", None).unwrap();
//! assert_eq!(outcome.report.maneuvers.len(), 3);
//! assert_eq!(outcome.exit_code(), 0);
//! ```

use std::sync::Arc;

use crate::error::{Error, EXIT_NOT_CONVERGED, EXIT_OK};
use crate::fit::impact::{predict_impact, ImpactOptions};
use crate::fit::report::FitReport;
use crate::fit::{fit_observed, FitObserver, FitOptions, FitResult};
use crate::track::{load, LoadOptions, Source, Track};

/// How to analyse a track: how to read it, how to fit it, and whether (and how)
/// to predict its impact.
#[derive(Clone, Debug, Default)]
pub struct Analysis {
    /// How to read the track.
    pub load: LoadOptions,
    /// How to fit it.
    pub fit: FitOptions,
    /// The impact prediction's draws, when one is asked for (`--predict-impact`).
    pub impact: Option<ImpactOptions>,
}

/// A finished analysis: the track read, the fit and its report (impact prediction
/// and notes included), nothing written yet.
#[derive(Clone, Debug)]
pub struct Outcome {
    /// The track as read (its datum in force, its notes).
    pub track: Track,
    /// The fit (its options, the datum in force among them).
    pub result: FitResult,
    /// Its report, as `--json` writes it.
    pub report: FitReport,
}

impl Outcome {
    /// The exit code of the fit: 0 converged, 3 not.
    pub fn exit_code(&self) -> i32 {
        if self.report.converged {
            EXIT_OK
        } else {
            EXIT_NOT_CONVERGED
        }
    }
}

impl Analysis {
    /// Checks every option alone (the load options, the fit options, the impact's
    /// draws): what can be refused before any file is read.
    pub fn validate(&self) -> Result<(), Error> {
        self.load.validate()?;
        self.fit.validate()?;
        if let Some(i) = &self.impact {
            i.validate()?;
        }
        // One sphere: the positions are read onto the one the fit flies over.
        if self.load.radius_km != self.fit.earth.radius_km {
            return Err(Error::Usage(format!(
                "the track is read onto a sphere of {} km (LoadOptions::radius_km) and fitted over one of {} km (FitOptions::earth): give both the same radius",
                self.load.radius_km, self.fit.earth.radius_km
            )));
        }
        Ok(())
    }

    /// Loads the track of `source` ([`crate::track::load`]: the reader by the
    /// content), fits it ([`crate::fit::fit`]; `observer` sees its progress) and
    /// reports it, with the impact prediction when asked (a prediction that fails
    /// is the report's `impact_error`, not an error).
    pub fn run<'a>(
        &self,
        source: impl Into<Source<'a>>,
        observer: Option<Arc<dyn FitObserver>>,
    ) -> Result<Outcome, Error> {
        self.validate()?;
        let track = load(source, &self.load)?.track;
        self.run_track(track, observer)
    }

    /// [`Analysis::run`] of a track already loaded.
    pub fn run_track(
        &self,
        track: Track,
        observer: Option<Arc<dyn FitObserver>>,
    ) -> Result<Outcome, Error> {
        self.validate()?;
        let result = fit_observed(&track, &self.fit, observer)?;
        let mut report = FitReport::from(&result);
        if let Some(i) = &self.impact {
            report.set_impact(&result, predict_impact(&result, i));
        }
        Ok(Outcome {
            track,
            result,
            report,
        })
    }
}
