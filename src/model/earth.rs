//! The planet: its radius, gravity and atmosphere.

use super::{constants::EARTH_RADIUS_KM, Atmosphere, Gravity};

/// A spherical Earth (SPEC §2–§3), non-rotating unless `rotation_rad_s` is set.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Earth {
    /// Radius Re (km); altitude is measured above this sphere.
    pub radius_km: f64,
    /// Gravity model.
    pub gravity: Gravity,
    /// Atmosphere model.
    pub atmosphere: Atmosphere,
    /// Rotation rate omega (rad/s) about the polar axis; 0 for the thesis's
    /// non-rotating Earth, `EARTH_ROTATION_RAD_S` for Vinh's full equations. The
    /// state is Earth-relative either way.
    pub rotation_rad_s: f64,
}

impl Default for Earth {
    /// The thesis's Earth: Re = 6378 km, constant g, exponential atmosphere.
    fn default() -> Self {
        Earth {
            radius_km: EARTH_RADIUS_KM,
            gravity: Gravity::default(),
            atmosphere: Atmosphere::default(),
            rotation_rad_s: 0.0,
        }
    }
}
