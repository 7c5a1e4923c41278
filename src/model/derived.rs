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
        let mach = v_m_s / earth.atmosphere.speed_of_sound_m_s(h_air);
        // CL and CD in force: the segment's times its factors at this Mach number
        // (as the dynamics fly them).
        let (fl, fd) = aero.mach.as_ref().map_or((1.0, 1.0), |m| m.at(mach));
        // (L/m, D/m) = q S/m (CL, CD), in m/s².
        let accel_m_s2 = q_pa / vehicle.mass_per_area_kg_m2 * (aero.cl * fl).hypot(aero.cd * fd);
        Derived {
            q_pa,
            load_g: accel_m_s2 / G0_M_S2,
            heat_w_m2: SUTTON_GRAVES_K * (rho / vehicle.nose_radius_m).sqrt() * v_m_s.powi(3),
            mach,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::spline::NaturalSpline;
    use crate::model::MachFactors;
    use std::sync::Arc;

    /// The load factor is that of the coefficients in force: a CD factor of 2 at
    /// every Mach number doubles the drag part, as the dynamics fly it.
    #[test]
    fn load_factor_uses_the_mach_factors() {
        let earth = Earth::default();
        let vehicle = Vehicle::default();
        let plain = Aero::unbanked(0.0, 1.0);
        let doubled = Aero {
            mach: Some(Arc::new(MachFactors {
                cl: None,
                cd: Some(NaturalSpline::new(vec![1.0, 30.0], vec![2.0, 2.0])),
            })),
            ..plain.clone()
        };
        let y = [6.0, -0.01, 1.0, 60.0, 0.4, -2.4, 0.0, 0.0, 0.0];
        let a = Derived::at(&earth, &vehicle, &plain, &y);
        let b = Derived::at(&earth, &vehicle, &doubled, &y);
        assert!(
            (b.load_g / a.load_g - 2.0).abs() < 1e-12,
            "{} vs {}",
            b.load_g,
            a.load_g
        );
        assert_eq!(a.mach, b.mach);
    }
}
