//! The work limit of one fit: at most so many model integrations and so much wall
//! time (docs/model.md, "Work limit").
//!
//! A fit's cost is bounded by its structure (windows × phases × candidates × runs ×
//! iterations × trials), but that bound is astronomically loose: hostile input (an
//! absurd sigma, a gap of a day, a measurement no flight can make) can keep it
//! busy for hours. The limit makes the worst case small and explicit. It is counted
//! where [`FitModel`](super::evaluate::FitModel) counts its integrations and
//! checked before each least-squares run; past it every integration is refused at
//! once, the run in progress ends, and the fit stops with the last complete
//! solution, flagged (not converged, a note saying why, exit code 3).
//!
//! The integration count is deterministic: a fit stopped by it stops at the same
//! point on every machine. The wall-time limit is a safety net and is not.

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::OnceLock;
use std::time::{Duration, Instant};

/// Default most integrations of one fit (`--max-work`). The 1-Hz thesis-marv
/// fixture's fit takes 218 (`tests/load.rs`): this is more than ten times what any
/// bundled or tested track needs with the variational equations (with central
/// differences the fixture's profile intervals reach it).
pub const DEFAULT_MAX_INTEGRATIONS: usize = 50_000;

/// Default wall-time limit of one fit (s) (`--time-limit`).
pub const DEFAULT_TIME_LIMIT_S: f64 = 900.0;

/// How much work one fit may do.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct WorkLimit {
    /// Most model integrations (each of the state with its sensitivities, or one
    /// flight of central differences), all least-squares runs together.
    pub max_integrations: usize,
    /// Most wall time (s), from the start of the fit.
    pub time_limit_s: f64,
}

impl Default for WorkLimit {
    fn default() -> Self {
        WorkLimit {
            max_integrations: DEFAULT_MAX_INTEGRATIONS,
            time_limit_s: DEFAULT_TIME_LIMIT_S,
        }
    }
}

impl WorkLimit {
    /// No limit (for a caller that bounds the work itself).
    pub fn unlimited() -> Self {
        WorkLimit {
            max_integrations: usize::MAX,
            time_limit_s: f64::INFINITY,
        }
    }

    /// Checks the limit's own values (the messages name the options).
    pub fn validate(&self) -> Result<(), String> {
        if self.max_integrations == 0 {
            return Err("--max-work must be at least 1 integration".into());
        }
        if self.time_limit_s.is_nan() || self.time_limit_s <= 0.0 {
            return Err(format!(
                "--time-limit must be a positive number of seconds (got {})",
                self.time_limit_s
            ));
        }
        Ok(())
    }
}

/// A running limit: when the fit started, and why it stopped once it has.
#[derive(Debug)]
pub struct Budget {
    limit: WorkLimit,
    start: Instant,
    exceeded: OnceLock<String>,
    /// Set once the fit has stopped, for the few integrations that make its result
    /// (the solution over the whole track): they are not refused.
    released: AtomicBool,
}

impl Default for Budget {
    fn default() -> Self {
        Budget::start(WorkLimit::unlimited())
    }
}

impl Clone for Budget {
    fn clone(&self) -> Self {
        let b = Budget {
            limit: self.limit,
            start: self.start,
            exceeded: OnceLock::new(),
            released: AtomicBool::new(self.released.load(Ordering::Relaxed)),
        };
        if let Some(why) = self.exceeded.get() {
            let _ = b.exceeded.set(why.clone());
        }
        b
    }
}

impl Budget {
    /// Starts counting now.
    pub fn start(limit: WorkLimit) -> Self {
        Budget {
            limit,
            start: Instant::now(),
            exceeded: OnceLock::new(),
            released: AtomicBool::new(false),
        }
    }

    /// Lets integrations through again (the reason stays): the fit has stopped and
    /// makes its result.
    pub fn release(&self) {
        self.released.store(true, Ordering::Relaxed);
    }

    /// The limit in force.
    pub fn limit(&self) -> WorkLimit {
        self.limit
    }

    /// `Err(why)` once `integrations` (done so far) or the elapsed time is past the
    /// limit; the first reason is kept.
    pub fn check(&self, integrations: usize) -> Result<(), String> {
        if self.released.load(Ordering::Relaxed) {
            return Ok(());
        }
        if let Some(why) = self.exceeded.get() {
            return Err(why.clone());
        }
        let why = if integrations >= self.limit.max_integrations {
            format!(
                "the work limit of {} model integrations was reached (--max-work)",
                self.limit.max_integrations
            )
        } else if self.limit.time_limit_s.is_finite()
            && self.start.elapsed() >= Duration::from_secs_f64(self.limit.time_limit_s)
        {
            format!(
                "the time limit of {} s was reached after {integrations} integrations (--time-limit)",
                self.limit.time_limit_s
            )
        } else {
            return Ok(());
        };
        Err(self.exceeded.get_or_init(|| why).clone())
    }

    /// Why the fit was stopped, if it was.
    pub fn exceeded(&self) -> Option<&str> {
        self.exceeded.get().map(String::as_str)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn budget_refuses_past_the_integration_limit_and_keeps_the_reason() {
        let b = Budget::start(WorkLimit {
            max_integrations: 3,
            time_limit_s: f64::INFINITY,
        });
        assert!(b.check(2).is_ok());
        let why = b.check(3).unwrap_err();
        assert!(why.contains("3 model integrations"), "{why}");
        assert_eq!(b.check(0).unwrap_err(), why);
        assert_eq!(b.exceeded(), Some(why.as_str()));
    }

    #[test]
    fn budget_refuses_past_the_time_limit() {
        let b = Budget::start(WorkLimit {
            max_integrations: usize::MAX,
            time_limit_s: 1e-9,
        });
        std::thread::sleep(Duration::from_millis(2));
        assert!(b.check(0).unwrap_err().contains("time limit"));
    }

    #[test]
    fn work_limit_validates_its_values() {
        assert!(WorkLimit::default().validate().is_ok());
        assert!(WorkLimit {
            max_integrations: 0,
            ..WorkLimit::default()
        }
        .validate()
        .is_err());
        assert!(WorkLimit {
            time_limit_s: f64::NAN,
            ..WorkLimit::default()
        }
        .validate()
        .is_err());
    }
}
