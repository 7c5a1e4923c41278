//! Quantities derived from the state for output (docs/model.md, "Derived quantities").

use super::{
    constants::{G0_M_S2, SUTTON_GRAVES_K},
    state::idx,
    Aero, Earth, Vehicle,
};

/// Loads and heating at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Derived {
    /// Dynamic pressure q = rho v² / 2 (Pa).
    pub q_pa: f64,
    /// Load factor sqrt((L/m)² + (D/m)²) / g0, g0 = 9.80665 m/s² (g).
    pub load_g: f64,
    /// Sutton–Graves stagnation heating 1.7415e-4 sqrt(rho / Rn) v³ (W/m², SI inside).
    pub heat_w_m2: f64,
    /// Mach number v / a(h), with the speed of sound a of a table atmosphere's
    /// temperature, else of the U.S. Standard Atmosphere 1976 at the altitude (the
    /// exponential model has no temperature).
    pub mach: f64,
}

impl Derived {
    /// The derived quantities at state `y` under segment `aero`.
    pub fn at(earth: &Earth, vehicle: &Vehicle, aero: &Aero, y: &[f64]) -> Self {
        let (sl, cl) = y[idx::LAT].sin_cos();
        let (h_air, _) = earth.air_altitude_km(y[idx::H], sl, cl);
        let rho = earth.density_kg_m3(h_air);
        let v_m_s = y[idx::V] * 1e3;
        let q_pa = 0.5 * rho * v_m_s * v_m_s;
        // (L/m, D/m) = q S/m (CL, CD), in m/s².
        let accel_m_s2 = q_pa / vehicle.mass_per_area_kg_m2 * aero.cl.hypot(aero.cd);
        Derived {
            q_pa,
            load_g: accel_m_s2 / G0_M_S2,
            heat_w_m2: SUTTON_GRAVES_K * (rho / vehicle.nose_radius_m).sqrt() * v_m_s.powi(3),
            mach: v_m_s / earth.atmosphere.speed_of_sound_m_s(h_air),
        }
    }
}
