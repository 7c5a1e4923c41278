//! Fitting an observed track: parameter drivers, the model with sensitivities, the
//! Levenberg–Marquardt solver, the maneuver scan and the report.

pub mod detect;
pub mod evaluate;
pub mod guess;
pub mod lm;
pub mod params;
pub mod scan;

pub use detect::{fit_track, Detection, FitOptions, FitResult, Fixed, SigmaSource};
