//! Fitting an observed track: parameter drivers, the model with sensitivities, the
//! Levenberg–Marquardt solver, the maneuver scan and its tests, the detector that
//! drives them, the result and the report.

pub mod aero;
pub mod air;
pub mod bank_choice;
pub mod budget;
pub mod density_prior;
pub mod detector;
pub(crate) mod drift_screen;
pub mod editing;
pub mod evaluate;
pub mod guess;
pub mod impact;
pub mod lm;
pub mod mach_choice;
pub mod mach_prior;
pub mod observer;
pub mod options;
pub mod params;
pub mod profile;
pub mod report;
pub mod result;
pub mod roll_merge;
pub mod run;
pub mod scan;
pub mod significance;
pub mod tall_qr;
pub(crate) mod window;

pub use evaluate::JacobianMethod;
pub use impact::{predict_impact, ImpactOptions};
pub use observer::{FitObserver, SolverLogEntry};
pub use options::{
    BankFit, DensityCorrectionOptions, FitOptions, Fixed, MachCorrectionOptions, RollRate,
    SigmaSource,
};
pub use result::{Detection, FitResult, SegmentSigmas};
pub use run::{fit, fit_observed};
