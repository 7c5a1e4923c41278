//! The 3-DOF point-mass equations of motion over a spherical Earth (SPEC §2, after
//! Vinh, "Hypersonic and Planetary Entry Flight Mechanics", ch. 2, non-rotating).

use super::{state::idx, trig::sin_cos_n, Aero, Earth};
use crate::integrate::OdeSystem;

/// Sign convention of the great-circle term of the heading rate.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum HeadingRate {
    /// psi' = … + (v/r) cos(gamma) sin(psi) tan(lat): heading from north, correct.
    #[default]
    Correct,
    /// psi' = … − (v/r) cos(gamma) sin(psi) tan(lat): the sign the thesis's code
    /// carried, kept to reproduce its published trajectories.
    Thesis,
}

impl HeadingRate {
    /// Sign applied to the great-circle term.
    pub fn sign(self) -> f64 {
        match self {
            HeadingRate::Correct => 1.0,
            HeadingRate::Thesis => -1.0,
        }
    }
}

/// What of the vehicle enters the dynamics or the derived quantities.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Vehicle {
    /// Mass per reference area m/S (kg/m²). Only CD S/m and CL S/m are observable.
    pub mass_per_area_kg_m2: f64,
    /// Nose radius for the Sutton–Graves heating rate (m).
    pub nose_radius_m: f64,
}

impl Default for Vehicle {
    /// The thesis vehicle: 4536 kg over 18.73 m², 1 m nose radius.
    fn default() -> Self {
        Vehicle {
            mass_per_area_kg_m2: super::constants::THESIS_MASS_PER_AREA_KG_M2,
            nose_radius_m: 1.0,
        }
    }
}

/// The nine-state equations of SPEC §2 for one segment of the schedule:
///
/// ```text
/// v'     = -k CD v² - g sin(gamma)
/// gamma' = k CL v cos(sigma) + (v/r - g/v) cos(gamma)
/// psi'   = k CL v sin(sigma) / cos(gamma) ± (v/r) cos(gamma) sin(psi) tan(lat)
/// h'     = v sin(gamma)
/// s'     = v cos(gamma)
/// n'     = v cos(gamma) cos(psi)
/// e'     = v cos(gamma) sin(psi)
/// lat'   = v cos(gamma) cos(psi) / r
/// lon'   = v cos(gamma) sin(psi) / (r cos(lat))
/// ```
///
/// with r = Re + h and k = rho S / (2 m) (1/km).
#[derive(Clone, Copy, Debug)]
pub struct EntryDynamics {
    earth: Earth,
    heading_sign: f64,
    /// rho [kg/m³] → k [1/km]: 1e3 / (2 m/S).
    k_per_rho: f64,
    cd: f64,
    cl_cos_bank: f64,
    cl_sin_bank: f64,
}

impl EntryDynamics {
    /// The equations for `earth`, `vehicle` and one segment `aero`.
    pub fn new(earth: &Earth, vehicle: &Vehicle, aero: &Aero, heading: HeadingRate) -> Self {
        let (sb, cb) = aero.bank_rad.sin_cos();
        EntryDynamics {
            earth: *earth,
            heading_sign: heading.sign(),
            k_per_rho: 1e3 / (2.0 * vehicle.mass_per_area_kg_m2),
            cd: aero.cd,
            cl_cos_bank: aero.cl * cb,
            cl_sin_bank: aero.cl * sb,
        }
    }
}

impl OdeSystem for EntryDynamics {
    fn dim(&self) -> usize {
        super::state::DIM
    }

    #[inline]
    fn rhs(&self, _t: f64, y: &[f64], d: &mut [f64]) {
        let v = y[idx::V];
        let ([sg, sp, sl], [cg, cp, cl]) = sin_cos_n([y[idx::GAMMA], y[idx::PSI], y[idx::LAT]]);
        let h = y[idx::H];
        let r = self.earth.radius_km + h;
        let g = self.earth.gravity.accel_km_s2(r);
        let k = self.k_per_rho * self.earth.atmosphere.density_kg_m3(h);
        let kv = k * v;
        let v_r = v / r;
        let ground = v * cg;
        d[idx::V] = -kv * v * self.cd - g * sg;
        d[idx::GAMMA] = kv * self.cl_cos_bank + (v_r - g / v) * cg;
        d[idx::PSI] = kv * self.cl_sin_bank / cg + self.heading_sign * v_r * cg * sp * sl / cl;
        d[idx::H] = v * sg;
        d[idx::S] = ground;
        d[idx::N] = ground * cp;
        d[idx::E] = ground * sp;
        d[idx::LAT] = ground * cp / r;
        d[idx::LON] = ground * sp / (r * cl);
    }
}
