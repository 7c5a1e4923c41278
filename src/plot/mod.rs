//! Pictures: the thesis's trajectory plots, fit diagnostics and the first-order Vinh
//! figures. Plots only read data (trajectory tables, a fit result, closed forms);
//! they never run a simulation.

pub mod detection_plots;
pub mod figure;
pub mod fit_plots;
pub mod trajectory_plots;
pub mod vinh_plots;

pub use figure::{Figure, Format, Panel, Series, Style};
