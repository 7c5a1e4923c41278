//! reentry-fit: simulate the 3-DOF re-entry model of a 2005 AFIT thesis on
//! maneuvering re-entry vehicles, and (in later modules) fit observed tracks with it.
//!
//! Layers, bottom up (see ARCHITECTURE.md): [`integrate`] knows only ODEs; [`model`]
//! knows only physics; [`propagate`] flies a schedule and yields a [`trajectory`];
//! [`scenario`] reads a scenario file; [`io`] writes files. [`cli`] is the front end
//! (the command line's argument types and commands), shared by the binary, `batch` and
//! the Python bindings; it is the one module that prints.

// The front end names the library `reentry_fit::…`, as it did inside the binary.
extern crate self as reentry_fit;

pub mod analysis;
pub mod batch;
pub mod ccsds;
pub mod cli;
pub mod error;
pub mod fit;
pub mod geodesy;
pub mod integrate;
pub mod io;
pub mod limits;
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
pub mod views;
