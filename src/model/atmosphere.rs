//! Atmospheric density models (docs/model.md, "Atmospheres").

use std::sync::Arc;

use super::atmosphere_table::AtmosphereTable;
use super::constants::{RHO_SEA_LEVEL_THESIS_KG_M3, SCALE_HEIGHT_THESIS_KM};

/// Density as a function of altitude.
#[derive(Clone, Debug, PartialEq)]
pub enum Atmosphere {
    /// rho = rho_s exp(-h / H) (docs/model.md, "Exponential atmosphere"; thesis:
    /// rho_s = 1.752 kg/m³, H = 6.7 km).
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
    /// A tabulated profile (see [`super::atmosphere_table`]), shared.
    Table(Arc<AtmosphereTable>),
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
    /// Density (kg/m³) at altitude `alt_km`, multiplied by exp(`delta`) (a density
    /// correction's ln factor; 0 for the model itself). The exponential and the
    /// table fold `delta` into their one exponential.
    #[inline]
    pub fn density_times_exp(&self, alt_km: f64, delta: f64) -> f64 {
        match self {
            Atmosphere::Exponential {
                rho_sea_level_kg_m3,
                scale_height_km,
                // -1/H does not wait for the altitude: one division off the
                // evaluation's critical path.
            } => rho_sea_level_kg_m3 * (alt_km * (-1.0 / scale_height_km) + delta).exp(),
            Atmosphere::Vacuum => 0.0,
            Atmosphere::Us76 => {
                let rho = super::us76::us76_density_kg_m3(alt_km);
                if delta == 0.0 {
                    rho
                } else {
                    rho * delta.exp()
                }
            }
            Atmosphere::Table(t) => (t.ln_density_and_slope(alt_km).0 + delta).exp(),
        }
    }

    /// Density (kg/m³) at altitude `alt_km`.
    #[inline]
    pub fn density_kg_m3(&self, alt_km: f64) -> f64 {
        self.density_times_exp(alt_km, 0.0)
    }

    /// Density (kg/m³) and its altitude derivative (kg/m³ per km), for the
    /// variational equations.
    #[inline]
    pub fn density_and_slope(&self, alt_km: f64) -> (f64, f64) {
        match self {
            Atmosphere::Exponential {
                scale_height_km, ..
            } => {
                let rho = self.density_kg_m3(alt_km);
                (rho, -rho / scale_height_km)
            }
            Atmosphere::Vacuum => (0.0, 0.0),
            Atmosphere::Us76 => super::us76::us76_density_and_slope(alt_km),
            Atmosphere::Table(t) => {
                let (ln_rho, s) = t.ln_density_and_slope(alt_km);
                let rho = ln_rho.exp();
                (rho, rho * s)
            }
        }
    }

    /// Speed of sound (m/s) at `alt_km`: from a table's temperature when it gives
    /// one, else the U.S. Standard Atmosphere 1976's (the exponential model has no
    /// temperature).
    pub fn speed_of_sound_m_s(&self, alt_km: f64) -> f64 {
        if let Atmosphere::Table(t) = self {
            if let Some(a) = t.speed_of_sound_m_s(alt_km) {
                return a;
            }
        }
        super::us76::us76(alt_km).speed_of_sound_m_s
    }

    /// The model in words, for reports.
    pub fn describe(&self) -> String {
        match self {
            Atmosphere::Exponential {
                rho_sea_level_kg_m3,
                scale_height_km,
            } => format!(
                "exponential rho_s = {rho_sea_level_kg_m3} kg/m^3, H = {scale_height_km} km"
            ),
            Atmosphere::Vacuum => "vacuum".into(),
            Atmosphere::Us76 => "U.S. Standard Atmosphere 1976".into(),
            Atmosphere::Table(t) => format!("table {}", t.label),
        }
    }
}
