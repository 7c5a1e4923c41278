//! The planet: its radius, gravity and atmosphere.

use super::{constants::EARTH_RADIUS_KM, Atmosphere, Gravity};

/// A spherical, non-rotating Earth (SPEC §2–§3).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Earth {
    /// Radius Re (km); altitude is measured above this sphere.
    pub radius_km: f64,
    /// Gravity model.
    pub gravity: Gravity,
    /// Atmosphere model.
    pub atmosphere: Atmosphere,
}

impl Default for Earth {
    /// The thesis's Earth: Re = 6378 km, constant g, exponential atmosphere.
    fn default() -> Self {
        Earth {
            radius_km: EARTH_RADIUS_KM,
            gravity: Gravity::default(),
            atmosphere: Atmosphere::default(),
        }
    }
}
