//! The nine-component state vector of SPEC §2, in its order and units.

/// Index of each component in the state vector.
pub mod idx {
    /// Earth-relative speed v (km/s).
    pub const V: usize = 0;
    /// Flight-path angle gamma, positive up (rad).
    pub const GAMMA: usize = 1;
    /// Heading psi, clockwise from north (rad).
    pub const PSI: usize = 2;
    /// Altitude h above the sphere (km).
    pub const H: usize = 3;
    /// Along-track distance s (km).
    pub const S: usize = 4;
    /// Distance travelled north n (km).
    pub const N: usize = 5;
    /// Distance travelled east e (km).
    pub const E: usize = 6;
    /// Latitude (rad).
    pub const LAT: usize = 7;
    /// Longitude (rad).
    pub const LON: usize = 8;
}

/// Number of state components.
pub const DIM: usize = 9;

/// The state vector `[v, gamma, psi, h, s, n, e, lat, lon]` (km/s, rad, rad, km, km,
/// km, km, rad, rad).
pub type State = [f64; DIM];
