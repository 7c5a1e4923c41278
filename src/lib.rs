//! reentry-fit: reconstruct the trajectory of an atmospheric re-entry vehicle from
//! tracking data and find when it maneuvered, with the 3-DOF point-mass model of a
//! 2005 AFIT thesis on maneuvering re-entry vehicles (docs/model.md).
//!
//! # Using the library
//!
//! Load a track (the reader is chosen by the content: track CSV, MCAP log, CCSDS
//! TDM or OEM; or columns in memory), fit it, report it:
//!
//! ```
//! use reentry_fit::{fit, load, FitOptions, FitReport, LoadOptions};
//!
//! let loaded = load("fixtures/thesis-marv-1hz.csv", &LoadOptions::default())?;
//! let options = FitOptions {
//!     max_maneuvers: 4,
//!     ..FitOptions::default()
//! }
//! .validated()?; // the command line's checks of these options
//! let result = fit(&loaded.track, &options)?;
//! let report = FitReport::from(&result);
//! assert_eq!(report.maneuvers.len(), 3);
//! for m in &report.maneuvers {
//!     println!("maneuver at {:.2} ± {:.2} s", m.t_s, m.sigma_s);
//! }
//! # Ok::<(), reentry_fit::Error>(())
//! ```
//!
//! [`Analysis`] does the three steps at once (and the impact prediction, when
//! asked; [`Analysis::validate`] checks every option, the load's and the impact's
//! too), as `batch` does; [`outputs::Outputs::run`] also writes what the command
//! line writes, as `reentry-fit fit` and the Python bindings do.
//!
//! # Layers
//!
//! Bottom up (ARCHITECTURE.md has the code map and the invariants):
//!
//! - [`integrate`] knows only ODEs (Dormand–Prince 5(4) with dense output and
//!   events); [`model`] only physics (the equations, the Earth, the air, the
//!   aerodynamics, the variational equations); [`propagate`] flies a schedule with
//!   both and yields a [`trajectory`].
//! - [`geodesy`] converts WGS-84, Earth-fixed and sphere coordinates and models a
//!   radar's measurements; [`limits`] holds what inputs may be and makes every
//!   observation; [`error`] the errors and their exit codes.
//! - Inputs: [`track`] (observed tracks, read by their content: CSV here, MCAP by
//!   [`io::mcap_track`], CCSDS by [`ccsds`]), [`scenario`] (scenario files).
//! - [`fit`]: the estimator (drivers, the model with sensitivities, the
//!   Levenberg–Marquardt runs, the scan, the detector, the composition of fits in
//!   [`fit::run`], the result, the report, the impact).
//! - Outputs: [`io`] (CSV files, atomic writes, MCAP), [`messages`] and [`runlog`]
//!   (the run log), [`plot`] (figures), [`summary`], [`synth`] (synthetic tracks),
//!   [`views`] (what reports and truths share), [`replay`] (MCAP into Rerun).
//! - Above them: [`analysis`] (load, fit, report), [`outputs`] (write what a fit
//!   writes), [`batch`] (many tracks on a thread pool).
//! - [`cli`]: the command line, a shell over the library (clap's argument types
//!   turned into the library's options in one place, `cli::fit::FitOptionArgs::analysis`);
//!   the one module that prints or reads the environment.

// The front end names the library `reentry_fit::…`, as it did inside the binary.
extern crate self as reentry_fit;

pub mod analysis;
pub mod batch;
pub mod ccsds;
pub mod check;
pub mod cli;
pub mod climatology;
pub mod earth_orientation;
pub mod error;
pub mod fit;
pub mod geodesy;
pub mod integrate;
pub mod io;
pub mod limits;
pub mod live;
pub mod messages;
pub mod model;
pub mod outputs;
pub mod plot;
pub mod propagate;
#[cfg(feature = "replay")]
pub mod replay;
pub mod runlog;
pub mod scenario;
pub mod summary;
pub mod synth;
pub mod track;
pub mod trajectory;
pub mod utc;
pub mod views;

pub use analysis::{Analysis, Outcome};
pub use error::Error;
pub use fit::report::FitReport;
pub use fit::{fit, predict_impact, FitOptions, FitResult, ImpactOptions};
pub use track::{load, LoadOptions, Loaded, Track};

/// The README's Rust examples ("Using the library"), compiled and run by `cargo
/// test` as doc tests.
#[cfg(doctest)]
#[doc = include_str!("../README.md")]
pub struct ReadmeDoctests;
