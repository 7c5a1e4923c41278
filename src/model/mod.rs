//! The physics of docs/model.md: equations of motion, Earth, atmosphere, gravity, the
//! aerodynamic schedule and the derived quantities. No I/O, no CLI, no integrator.

pub mod aero;
pub mod atmosphere;
pub mod atmosphere_table;
pub mod bspline;
pub mod constants;
pub mod density_correction;
pub mod derived;
pub mod dynamics;
pub mod earth;
pub mod gravity;
pub mod mach_correction;
pub mod roll;
pub mod spline;
pub mod state;
pub mod trig;
pub mod us76;
pub mod variational;
pub mod vinh;

pub use aero::{Aero, MachFactors, Schedule};
pub use atmosphere::Atmosphere;
pub use atmosphere_table::AtmosphereTable;
pub use density_correction::DensityCorrection;
pub use derived::Derived;
pub use dynamics::{EntryDynamics, HeadingRate, Vehicle};
pub use earth::{AltitudeDatum, Earth};
pub use gravity::Gravity;
pub use mach_correction::MachCorrection;
pub use state::State;
