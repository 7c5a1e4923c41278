//! The state vector of the equations of motion (docs/model.md, "State"), in one
//! index scheme for every model that flies it.
//!
//! The nine components are stored with the six the dynamics depend on first —
//! v, gamma, psi, h, lat, lon — and the three distances that only integrate the
//! ground track after them — s, n, e. The fit integrates the first six alone (the
//! *core* state, [`CORE_DIM`]), so a core state is a prefix of the full one and the
//! same [`idx`] constants index both. (The order of the model's definition,
//! v, gamma, psi, h, s, n, e, lat, lon, is the order of the trajectory CSV's
//! columns; files name their columns, so the storage order is ours to choose.)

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
    /// Latitude (geocentric, on the model sphere) (rad).
    pub const LAT: usize = 4;
    /// Longitude (rad).
    pub const LON: usize = 5;
    /// Along-track distance s (km).
    pub const S: usize = 6;
    /// Distance travelled north n (km).
    pub const N: usize = 7;
    /// Distance travelled east e (km).
    pub const E: usize = 8;
}

/// Number of state components.
pub const DIM: usize = 9;

/// Number of components the dynamics depend on (v, gamma, psi, h, lat, lon): the
/// state the fit integrates, a prefix of [`State`].
pub const CORE_DIM: usize = 6;

/// The state vector `[v, gamma, psi, h, lat, lon, s, n, e]` (km/s, rad, rad, km, rad,
/// rad, km, km, km).
pub type State = [f64; DIM];

/// The core state `[v, gamma, psi, h, lat, lon]`, indexed by the same [`idx`].
pub type CoreState = [f64; CORE_DIM];

/// The full state whose core is `core`, with the distances s, n, e at zero (their
/// origin at the core state's time).
pub fn from_core(core: &CoreState) -> State {
    let mut y = [0.0; DIM];
    y[..CORE_DIM].copy_from_slice(core);
    y
}

/// The core of a full state.
pub fn core_of(y: &State) -> CoreState {
    let mut x = [0.0; CORE_DIM];
    x.copy_from_slice(&y[..CORE_DIM]);
    x
}
