//! Fitting an observed track: parameter drivers, the model with sensitivities, the
//! Levenberg–Marquardt solver, the maneuver scan and the report.

pub mod detect;
pub mod editing;
pub mod evaluate;
pub mod guess;
pub mod impact;
pub mod lm;
pub mod params;
pub mod report;
pub mod scan;

pub use detect::{
    fit_track, fit_track_observed, Detection, FitObserver, FitOptions, FitResult, Fixed,
    SigmaSource,
};
pub use evaluate::JacobianMethod;
