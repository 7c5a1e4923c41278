//! Pictures: the thesis's trajectory plots, fit diagnostics and the first-order Vinh
//! figures. Plots only read data values (trajectory rows, a fit result, closed
//! forms); they never run a simulation.

pub mod figure;

pub use figure::{Figure, Format, Panel, Series, Style};
