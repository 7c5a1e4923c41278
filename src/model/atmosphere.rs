//! Atmospheric density models.

use super::constants::{RHO_SEA_LEVEL_THESIS_KG_M3, SCALE_HEIGHT_THESIS_KM};

/// Density as a function of altitude.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Atmosphere {
    /// rho = rho_s exp(-h / H) (docs/model.md, "Exponential atmosphere"; thesis: rho_s = 1.752 kg/m³, H = 6.7 km).
    Exponential {
        /// Sea-level density rho_s (kg/m³).
        rho_sea_level_kg_m3: f64,
        /// Scale height H (km).
        scale_height_km: f64,
    },
    /// No atmosphere (for the conservation tests and analytic limits).
    Vacuum,
    /// The U.S. Standard Atmosphere 1976, 0–1000 km (see [`super::us76`]).
    Us76,
}

impl Default for Atmosphere {
    fn default() -> Self {
        Atmosphere::Exponential {
            rho_sea_level_kg_m3: RHO_SEA_LEVEL_THESIS_KG_M3,
            scale_height_km: SCALE_HEIGHT_THESIS_KM,
        }
    }
}

impl Atmosphere {
    /// Density (kg/m³) at altitude `alt_km`.
    #[inline]
    pub fn density_kg_m3(&self, alt_km: f64) -> f64 {
        match *self {
            Atmosphere::Exponential {
                rho_sea_level_kg_m3,
                scale_height_km,
                // -1/H does not wait for the altitude: one division off the
                // evaluation's critical path.
            } => rho_sea_level_kg_m3 * (alt_km * (-1.0 / scale_height_km)).exp(),
            Atmosphere::Vacuum => 0.0,
            Atmosphere::Us76 => super::us76::us76_density_kg_m3(alt_km),
        }
    }

    /// Density (kg/m³) and its altitude derivative (kg/m³ per km), for the
    /// variational equations.
    #[inline]
    pub fn density_and_slope(&self, alt_km: f64) -> (f64, f64) {
        match *self {
            Atmosphere::Exponential {
                scale_height_km, ..
            } => {
                let rho = self.density_kg_m3(alt_km);
                (rho, -rho / scale_height_km)
            }
            Atmosphere::Vacuum => (0.0, 0.0),
            Atmosphere::Us76 => super::us76::us76_density_and_slope(alt_km),
        }
    }
}
