//! Gravity models.

use super::constants::G_THESIS_KM_S2;

/// Gravitational acceleration as a function of radius.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Gravity {
    /// Constant g (docs/model.md, "Gravity"; the thesis's 9.81e-3 km/s²).
    Constant {
        /// g (km/s²).
        g_km_s2: f64,
    },
    /// g = mu / r².
    InverseSquare {
        /// mu (km³/s²).
        mu_km3_s2: f64,
    },
}

impl Default for Gravity {
    fn default() -> Self {
        Gravity::Constant {
            g_km_s2: G_THESIS_KM_S2,
        }
    }
}

impl Gravity {
    /// g (km/s²) at radius `r_km`.
    #[inline]
    pub fn accel_km_s2(&self, r_km: f64) -> f64 {
        match *self {
            Gravity::Constant { g_km_s2 } => g_km_s2,
            Gravity::InverseSquare { mu_km3_s2 } => mu_km3_s2 / (r_km * r_km),
        }
    }

    /// g (km/s²) and dg/dr (1/s²) at radius `r_km`.
    #[inline]
    pub fn accel_and_slope(&self, r_km: f64) -> (f64, f64) {
        match *self {
            Gravity::Constant { g_km_s2 } => (g_km_s2, 0.0),
            Gravity::InverseSquare { mu_km3_s2 } => {
                let g = mu_km3_s2 / (r_km * r_km);
                (g, -2.0 * g / r_km)
            }
        }
    }
}
