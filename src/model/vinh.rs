//! Vinh's first-order relations for a shallow equilibrium glide (docs/model.md, "Vinh shallow-glide relations"; Vinh,
//! Busemann & Culp, "Hypersonic and Planetary Entry Flight Mechanics", ch. 7):
//!
//! ```text
//! flight-path angle   gamma          = -2 / (E beta r0 u)
//! altitude-velocity   beta r0 eta    = (1/u - 1) / E
//! range to v -> 0     s / r0         = (E/2) ln(1 / (1 - u))
//! time to v -> 0      t sqrt(g0/r0)  = (E/2) ln((1 + sqrt u) / (1 - sqrt u))
//! deceleration        a / g0         = (1 - u) / E
//! ```
//!
//! with beta = 1/H, r0 = Re + h0, g0 = mu / r0², E = L/D, u = v² / (g0 r0) and
//! eta = (rho_s S CD / (2 m beta)) exp(-beta h).

use super::constants::{EARTH_RADIUS_KM, MU_EARTH_KM3_S2};

/// The parameters of the relations; the defaults are the thesis's.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VinhParams {
    /// beta = 1/H (1/km); thesis 0.14.
    pub inverse_scale_height_per_km: f64,
    /// Reference altitude h0 (km); thesis 122.
    pub h0_km: f64,
    /// Sea-level density rho_s (kg/m³); thesis 1.217.
    pub rho_sea_level_kg_m3: f64,
    /// Mass (kg); thesis 8500.
    pub mass_kg: f64,
    /// Reference area (m²); thesis 10.
    pub area_m2: f64,
    /// Drag coefficient; thesis 1.
    pub cd: f64,
    /// Earth radius (km).
    pub radius_km: f64,
    /// Gravitational parameter for g0 = mu / r0² (km³/s²).
    pub mu_km3_s2: f64,
}

impl Default for VinhParams {
    fn default() -> Self {
        VinhParams {
            inverse_scale_height_per_km: 0.14,
            h0_km: 122.0,
            rho_sea_level_kg_m3: 1.217,
            mass_kg: 8500.0,
            area_m2: 10.0,
            cd: 1.0,
            radius_km: EARTH_RADIUS_KM,
            mu_km3_s2: MU_EARTH_KM3_S2,
        }
    }
}

/// One point of the relations.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct VinhPoint {
    /// L/D.
    pub lift_to_drag: f64,
    /// u = v² / (g0 r0).
    pub u: f64,
    /// Speed (km/s).
    pub v_km_s: f64,
    /// Altitude of the equilibrium glide (km).
    pub alt_km: f64,
    /// Flight-path angle (deg).
    pub gamma_deg: f64,
    /// Range still to fly until v -> 0 (km).
    pub range_km: f64,
    /// Time still to fly until v -> 0 (s).
    pub time_s: f64,
    /// Deceleration (in g0).
    pub decel_g: f64,
}

impl VinhParams {
    /// r0 = Re + h0 (km).
    pub fn r0_km(&self) -> f64 {
        self.radius_km + self.h0_km
    }

    /// g0 = mu / r0² (km/s²).
    pub fn g0_km_s2(&self) -> f64 {
        self.mu_km3_s2 / self.r0_km().powi(2)
    }

    /// The relations at L/D `e` and speed ratio `u` (0 < u < 1).
    pub fn point(&self, e: f64, u: f64) -> VinhPoint {
        let beta = self.inverse_scale_height_per_km;
        let r0 = self.r0_km();
        let g0 = self.g0_km_s2();
        // rho_s S CD / (2 m beta), dimensionless: beta in 1/m.
        let k0 =
            self.rho_sea_level_kg_m3 * self.area_m2 * self.cd / (2.0 * self.mass_kg * beta * 1e-3);
        let eta = (1.0 / u - 1.0) / (e * beta * r0);
        let su = u.sqrt();
        VinhPoint {
            lift_to_drag: e,
            u,
            v_km_s: (u * g0 * r0).sqrt(),
            alt_km: (k0 / eta).ln() / beta,
            gamma_deg: (-2.0 / (e * beta * r0 * u)).to_degrees(),
            range_km: r0 * 0.5 * e * (1.0 / (1.0 - u)).ln(),
            time_s: 0.5 * e * ((1.0 + su) / (1.0 - su)).ln() / (g0 / r0).sqrt(),
            decel_g: (1.0 - u) / e,
        }
    }

    /// The relations on u = 0.005, 0.010, ..., 0.995 for each L/D.
    pub fn table(&self, lift_to_drag: &[f64]) -> Vec<VinhPoint> {
        lift_to_drag
            .iter()
            .flat_map(|&e| (1..200).map(move |k| (e, k as f64 * 0.005)))
            .map(|(e, u)| self.point(e, u))
            .collect()
    }
}
