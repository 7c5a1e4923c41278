//! Observed tracks: time-stamped positions, or radar measurements, with their
//! sigmas, on the model sphere.
//!
//! [`load`] reads a track from a file, bytes or columns in memory, by its content:
//! a track CSV (`csv.rs`, its columns read by `columns.rs`), an MCAP log
//! (`crate::io::mcap_track`), a CCSDS TDM or OEM (`crate::ccsds`). The types are
//! in `types.rs`, which every reader imports (and no reader imports this module:
//! nothing here is imported back).

pub mod angles;
mod columns;
mod csv;
pub mod gaps;
mod load;
pub(crate) mod options;
pub(crate) mod types;

pub use columns::{track_from_columns, Cell, Column};
pub use csv::{parse_csv, parse_csv_with, read_csv, read_csv_with, wrap_lon_rad, write_csv};
pub use load::{load, Loaded, Source};
pub use options::LoadOptions;
pub use types::{
    datum_in_force, parse_utc, utc_at, Format, Geodetic, Observation, RadarObs, Track,
    DATUM_COMMENT, HEADING_RATE_COMMENT,
};
