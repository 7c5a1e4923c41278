//! Adaptive explicit Runge–Kutta integration: the Dormand–Prince 5(4) pair with
//! ode45-style error control, Hairer's continuous extension (dense output) and event
//! location on it.
//!
//! Why a compact integrator of our own rather than a crate (see ARCHITECTURE.md):
//! `ode_solvers` fixes the state to a compile-time `SVector`, has no event location
//! and no evaluation counter; `diffsol` is built around implicit methods and sparse
//! matrices and is heavy for a nine-state system. What the project needs is small:
//! a runtime-sized state (the fit integrates 9 + 9·p variational states with the same
//! stepper), dense output, a stop exactly at a given time (restart at each switch of
//! the aerodynamic schedule), an event on the dense output, and the count of
//! right-hand-side evaluations. That is these few hundred lines.

mod dopri5;
mod root;

pub use dopri5::{
    integrate, DenseOutput, ErrorNorm, EventFn, IntegrateError, Outcome, Settings, Stats,
};
pub use root::find_root;

/// A first-order system y' = f(t, y) whose size is known at run time.
pub trait OdeSystem {
    /// Number of state components.
    fn dim(&self) -> usize;
    /// Writes f(t, y) into `dydt` (length `dim()`).
    fn rhs(&self, t: f64, y: &[f64], dydt: &mut [f64]);
    /// How many leading components the step-size control watches (all by default).
    /// A state augmented with its variational equations controls the error of the
    /// state alone, so that its steps, and its solution, are those of the bare state.
    fn error_dim(&self) -> usize {
        self.dim()
    }
}

/// Mixed error tolerances: a step is accepted when every component's local error
/// estimate is below `max(rel · max(|y_old|, |y_new|), abs)`, as in MATLAB's ode45.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Tolerances {
    /// Relative tolerance (ode45's `RelTol`; the thesis used 1e-7).
    pub rel: f64,
    /// Absolute tolerance (ode45's `AbsTol`; the thesis used 1e-10).
    pub abs: f64,
}

impl Default for Tolerances {
    fn default() -> Self {
        Tolerances {
            rel: 1e-7,
            abs: 1e-10,
        }
    }
}
