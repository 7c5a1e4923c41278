//! Constants of the thesis's model (docs/model.md, "Constants") and of the optional models.

/// Earth radius of the thesis's spherical Earth (km).
pub const EARTH_RADIUS_KM: f64 = 6378.0;
/// The thesis's constant gravity (km/s²).
pub const G_THESIS_KM_S2: f64 = 9.81e-3;
/// Earth's gravitational parameter for inverse-square gravity (km³/s²).
pub const MU_EARTH_KM3_S2: f64 = 398_600.441_8;
/// The thesis's sea-level density (kg/m³).
pub const RHO_SEA_LEVEL_THESIS_KG_M3: f64 = 1.752;
/// The thesis's density scale height (km).
pub const SCALE_HEIGHT_THESIS_KM: f64 = 6.7;
/// Standard gravity, the unit of the load factor (m/s²).
pub const G0_M_S2: f64 = 9.80665;
/// Sutton–Graves constant for Earth air, q = K sqrt(rho / Rn) v³ (SI units).
pub const SUTTON_GRAVES_K: f64 = 1.7415e-4;
/// The thesis vehicle's mass per reference area, 4536 kg / 18.73 m² (kg/m²).
pub const THESIS_MASS_PER_AREA_KG_M2: f64 = 4536.0 / 18.73;
/// Earth's rotation rate (rad/s), for the rotating-Earth option.
pub const EARTH_ROTATION_RAD_S: f64 = 7.292_115_9e-5;
