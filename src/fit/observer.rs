//! Watching a fit as it runs: the observer trait (progress bars, logs), the record of
//! every least-squares iteration, and the adapter that hands argmin's per-iteration
//! calls to an observer. The fit itself prints nothing: its diagnostics go through
//! the `log` crate (target `reentry_fit::fit`), and the caller decides what to show.

use std::sync::Arc;

use argmin::core::observers::Observe;
use argmin::core::{State, KV};

use super::lm::{IterationRecord, LmState};

/// Watches a fit as it runs. Every method has a no-op default.
pub trait FitObserver: Send + Sync {
    /// A least-squares run starts on the first `points` of `total` observations.
    fn window(&self, _end_s: f64, _points: usize, _total: usize) {}
    /// One least-squares iteration ended.
    fn iteration(&self, _record: &IterationRecord) {}
    /// A maneuver was proposed at `t_s` (it still has to pass its refit).
    fn candidate(&self, _t_s: f64) {}
}

/// Forwards argmin's per-iteration calls to a [`FitObserver`].
pub(crate) struct ArgminObserver(pub(crate) Arc<dyn FitObserver>);

impl Observe<LmState> for ArgminObserver {
    fn observe_iter(&mut self, state: &LmState, _kv: &KV) -> Result<(), argmin::core::Error> {
        self.0.iteration(&IterationRecord {
            iter: state.get_iter(),
            cost: state.get_cost(),
            lambda: f64::NAN,
            step_inf: f64::NAN,
            trials: 0,
            x: Vec::new(),
        });
        Ok(())
    }
}

/// One least-squares iteration of a fit, for logs.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SolverLogEntry {
    /// Which least-squares run (0, 1, ...).
    pub run: usize,
    /// End of the track window it fitted (s).
    pub window_end_s: f64,
    /// Iteration within the run.
    pub iteration: u64,
    /// Cost ½ χ².
    pub cost: f64,
    /// Damping.
    pub lambda: f64,
    /// Largest step component (normalized units).
    pub step_inf: f64,
    /// Free driver values after the iteration.
    pub drivers: Vec<(String, f64)>,
}
