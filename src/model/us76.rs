//! U.S. Standard Atmosphere 1976 (NOAA-S/T 76-1562, NASA-TM-X-74335), 0 to 1000 km
//! geometric altitude, with the analytic density slope needed by the variational
//! equations of the trajectory fitter.
//!
//! # Method
//!
//! * **Below 86 km** (Part 1, sections 1.2-1.3): the standard's exact hydrostatic
//!   formulation. Geometric altitude `z` is converted to geopotential altitude
//!   `H = r0 z / (r0 + z)` (eq. 18, `r0 = 6356.766 km`); the seven layers of Table 4
//!   (bases 0, 11, 20, 32, 47, 51, 71 km', molecular-scale temperature gradients
//!   -6.5, 0, +1.0, +2.8, 0, -2.8, -2.0 K/km') give the molecular-scale temperature
//!   `T_M` (eq. 23), the pressure (eqs. 33a/33b) and the density
//!   `rho = P M0 / (R* T_M)` (eq. 42). Layer-base temperatures and pressures are
//!   computed once from `T0 = 288.15 K`, `P0 = 101325 Pa`, `g0' = 9.80665`,
//!   `R* = 8314.32 J/(kmol K)`, `M0 = 28.9644 kg/kmol` (Table 2). The density slope
//!   is the exact derivative `d ln rho/dz = -(g0' M0/R* + L_M)/T_M * (r0/(r0+z))^2`.
//!   It jumps at the layer boundaries (where the lapse rate jumps); that kink is part
//!   of the standard. The reported *kinetic* temperature between 80 and 86 km applies
//!   the molecular-weight ratio `M/M0` of Table 8 (linear between its 0.5 km
//!   entries), `T = T_M M/M0` (eq. 22); density and pressure don't depend on it.
//!   The formula of the first layer is analytic below 0 km, so it is simply used
//!   there (tested down to -5 km).
//!
//! * **86 to 1000 km**: the published density column of Table I (Part 4, geometric
//!   altitude pages, document pp. 68-73) at the 101 altitudes of `RHO_TABLE`
//!   (1 km steps to 100 km, 2 km to 150 km, 5 km to 300 km, then 10-25 km steps),
//!   interpolated by a natural cubic spline in `ln rho` (C2 in altitude). The slope
//!   returned is the analytic derivative of that spline times `rho`. The first knot
//!   is replaced by the hydrostatic value at 86 km (6.95775e-6 vs. the printed
//!   6.958e-6, 0.004 %), so the density is exactly continuous at 86 km. The slope
//!   is not: `d ln rho/dz` goes from -0.16748 /km just below 86 km (the -2 K/km'
//!   molecular-scale lapse rate) to -0.17787 /km just above (isothermal kinetic
//!   temperature; Table I itself gives ln(rho86/rho87) = 0.1779 /km). That 6 % jump
//!   comes from the standard (its temperature gradient jumps at 86 km), of the same
//!   kind as the jumps at the layer boundaries below 86 km, so it is not smoothed
//!   away.
//!   Temperature above 86 km is the standard's kinetic temperature, eqs. 25-31
//!   (isothermal 186.8673 K to 91 km, elliptical to 110 km, +12 K/km to 120 km, then
//!   `T = 1000 - 640 exp(-0.01875 xi)` with `xi = (z - 120)(r0 + 120)/(r0 + z)`).
//!   Pressure above 86 km is the ideal-gas law `P = rho R* T / M` with the mean
//!   molecular weight `M` interpolated (natural cubic spline in `ln M`) from
//!   `M = rho R* T / P` evaluated on the printed Table I values at 27 altitudes
//!   (`PT_TABLE`); its 86 km knot is Table 8's `M/M0 = 0.999579`, which makes the
//!   pressure exactly continuous at 86 km. This reproduces the printed pressures at
//!   those 27 altitudes (to 2e-4, the density interpolation at 350/450 km) and
//!   within 0.04 % at the off-grid printed rows checked (88-97 km); leave-one-out
//!   checks suggest ~0.1 % below 500 km and up to ~1 % between the 100-km rows
//!   above. It is consistent with `rho` and `T` by construction.
//!
//! * **Above 1000 km**: `ln rho` (and `ln M`, floored at the molecular weight of
//!   atomic hydrogen) continue linearly with the spline's end slope, i.e. the last
//!   segment's exponential decay with a continuous slope (the spline is natural, so
//!   even C2). Temperature keeps the exponential formula (-> 1000 K).
//!
//! Evaluation cost: a handful of comparisons, one `powf`/`exp` below 86 km, a binary
//! search over 101 knots and one `exp` above; no allocation. The spline coefficients
//! are computed once (first call) into a `std::sync::OnceLock`.
//! No function here panics, for any input (NaN in gives NaN out).
//!
//! # Why hand-written
//!
//! No well-kept Rust crate provides the 1976 standard up to 1000 km with analytic
//! density slopes. (`cargo search` is not available through this project's registry
//! mirror; the crates found through docs.rs are `atmus` 0.2.x, a US76 port returning
//! `f32` pressure/temperature only and tested below 80 km, and `standard-atmosphere`
//! 0.1.0, ISA/US76 pressure-altitude and flight-level conversions for the lower
//! atmosphere. Neither covers 86-1000 km nor gives `d rho/dz`.)
//!
//! Sound speed: `sqrt(gamma R* T / M0)`, `gamma = 1.4` (eq. 50), with the
//! molecular-scale temperature below 86 km (as the standard does) and, above 86 km,
//! simply the same formula with the kinetic temperature (not physical there; the
//! Mach number is only meaningful low in the atmosphere anyway).

use std::sync::OnceLock;

/// Effective Earth radius for the geopotential conversion, km (Part 1, eq. 18).
const R0_KM: f64 = 6356.766;
/// Sea-level gravity g0' (Table 2), m/s^2.
const G0_M_S2: f64 = 9.80665;
/// Universal gas constant R* (Table 2), J/(kmol K).
const RSTAR_J_KMOL_K: f64 = 8314.32;
/// Sea-level mean molecular weight M0, kg/kmol.
const M0_KG_KMOL: f64 = 28.9644;
/// Sea-level temperature, K (Table 2).
const T0_K: f64 = 288.15;
/// Sea-level pressure, Pa (Table 2).
const P0_PA: f64 = 101_325.0;
/// Ratio of specific heats (Table 2).
const GAMMA: f64 = 1.40;
/// Molecular weight of atomic hydrogen (Table 3), kg/kmol; floor of `M` above 1000 km.
const M_HYDROGEN_KG_KMOL: f64 = 1.00797;
/// g0' M0 / R* in K per geopotential km.
const GMR_K_PER_KM: f64 = G0_M_S2 * M0_KG_KMOL / RSTAR_J_KMOL_K * 1000.0;
/// Geometric altitude where the tabulated upper atmosphere takes over, km.
const Z_86_KM: f64 = 86.0;

/// Table 4: base geopotential altitudes H_b of the seven layers, km'.
const LAYER_BASE_H_KM: [f64; 7] = [0.0, 11.0, 20.0, 32.0, 47.0, 51.0, 71.0];
/// Table 4: molecular-scale temperature gradients L_M,b, K/km'.
const LAYER_LAPSE_K_PER_KM: [f64; 7] = [-6.5, 0.0, 1.0, 2.8, 0.0, -2.8, -2.0];

/// Table 8: M/M0 at geometric altitudes 80.0, 80.5, ..., 86.0 km.
const M_RATIO_80_86: [f64; 13] = [
    1.000000, 0.999996, 0.999989, 0.999971, 0.999941, 0.999909, 0.999870, 0.999829, 0.999786,
    0.999741, 0.999694, 0.999641, 0.999579,
];

/// Number of density knots above 86 km.
const N_RHO: usize = 101;

/// U.S. Standard Atmosphere 1976, Part 4, Table I (geometric altitude pages,
/// document pp. 68-73): (geometric altitude km, mass density kg/m^3) as printed.
const RHO_TABLE: [(f64, f64); N_RHO] = [
    (86.0, 6.958e-6),
    (87.0, 5.824e-6),
    (88.0, 4.875e-6),
    (89.0, 4.081e-6),
    (90.0, 3.416e-6),
    (91.0, 2.860e-6),
    (92.0, 2.393e-6),
    (93.0, 2.000e-6),
    (94.0, 1.670e-6),
    (95.0, 1.393e-6),
    (96.0, 1.162e-6),
    (97.0, 9.685e-7),
    (98.0, 8.071e-7),
    (99.0, 6.725e-7),
    (100.0, 5.604e-7),
    (102.0, 3.935e-7),
    (104.0, 2.769e-7),
    (106.0, 1.954e-7),
    (108.0, 1.381e-7),
    (110.0, 9.708e-8),
    (112.0, 6.838e-8),
    (114.0, 4.975e-8),
    (116.0, 3.720e-8),
    (118.0, 2.847e-8),
    (120.0, 2.222e-8),
    (122.0, 1.767e-8),
    (124.0, 1.428e-8),
    (126.0, 1.171e-8),
    (128.0, 9.717e-9),
    (130.0, 8.152e-9),
    (132.0, 6.904e-9),
    (134.0, 5.897e-9),
    (136.0, 5.074e-9),
    (138.0, 4.396e-9),
    (140.0, 3.831e-9),
    (142.0, 3.358e-9),
    (144.0, 2.958e-9),
    (146.0, 2.618e-9),
    (148.0, 2.326e-9),
    (150.0, 2.076e-9),
    (155.0, 1.585e-9),
    (160.0, 1.233e-9),
    (165.0, 9.750e-10),
    (170.0, 7.815e-10),
    (175.0, 6.339e-10),
    (180.0, 5.194e-10),
    (185.0, 4.295e-10),
    (190.0, 3.581e-10),
    (195.0, 3.006e-10),
    (200.0, 2.541e-10),
    (205.0, 2.160e-10),
    (210.0, 1.846e-10),
    (215.0, 1.585e-10),
    (220.0, 1.367e-10),
    (225.0, 1.184e-10),
    (230.0, 1.029e-10),
    (235.0, 8.979e-11),
    (240.0, 7.858e-11),
    (245.0, 6.898e-11),
    (250.0, 6.073e-11),
    (255.0, 5.360e-11),
    (260.0, 4.742e-11),
    (265.0, 4.206e-11),
    (270.0, 3.738e-11),
    (275.0, 3.329e-11),
    (280.0, 2.971e-11),
    (285.0, 2.656e-11),
    (290.0, 2.378e-11),
    (295.0, 2.133e-11),
    (300.0, 1.916e-11),
    (310.0, 1.552e-11),
    (320.0, 1.264e-11),
    (340.0, 8.503e-12),
    (360.0, 5.805e-12),
    (380.0, 4.013e-12),
    (400.0, 2.803e-12),
    (420.0, 1.975e-12),
    (440.0, 1.402e-12),
    (460.0, 1.002e-12),
    (480.0, 7.208e-13),
    (500.0, 5.215e-13),
    (525.0, 3.509e-13),
    (550.0, 2.384e-13),
    (575.0, 1.637e-13),
    (600.0, 1.137e-13),
    (625.0, 7.998e-14),
    (650.0, 5.712e-14),
    (675.0, 4.148e-14),
    (700.0, 3.070e-14),
    (725.0, 2.318e-14),
    (750.0, 1.788e-14),
    (775.0, 1.410e-14),
    (800.0, 1.136e-14),
    (825.0, 9.339e-15),
    (850.0, 7.824e-15),
    (875.0, 6.664e-15),
    (900.0, 5.759e-15),
    (925.0, 5.038e-15),
    (950.0, 4.453e-15),
    (975.0, 3.968e-15),
    (1000.0, 3.561e-15),
];

/// Number of pressure knots above 86 km.
const N_PT: usize = 27;

/// U.S. Standard Atmosphere 1976, Part 4, Table I (geometric altitude):
/// (altitude km, kinetic temperature K, pressure Pa, density kg/m^3) as printed.
/// Used for the mean molecular weight `M = rho R* T / P` above 86 km.
const PT_TABLE: [(f64, f64, f64, f64); N_PT] = [
    (86.0, 186.87, 3.7338e-1, 6.958e-6),
    (90.0, 186.87, 1.8359e-1, 3.416e-6),
    (95.0, 188.42, 7.5966e-2, 1.393e-6),
    (100.0, 195.08, 3.2011e-2, 5.604e-7),
    (105.0, 208.84, 1.4481e-2, 2.325e-7),
    (110.0, 240.00, 7.1042e-3, 9.708e-8),
    (115.0, 300.00, 4.0096e-3, 4.289e-8),
    (120.0, 360.00, 2.5382e-3, 2.222e-8),
    (130.0, 469.27, 1.2505e-3, 8.152e-9),
    (140.0, 559.63, 7.2028e-4, 3.831e-9),
    (150.0, 634.39, 4.5422e-4, 2.076e-9),
    (160.0, 696.29, 3.0395e-4, 1.233e-9),
    (170.0, 747.57, 2.1210e-4, 7.815e-10),
    (180.0, 790.07, 1.5271e-4, 5.194e-10),
    (190.0, 825.31, 1.1266e-4, 3.581e-10),
    (200.0, 854.56, 8.4736e-5, 2.541e-10),
    (250.0, 941.33, 2.4767e-5, 6.073e-11),
    (300.0, 976.01, 8.7704e-6, 1.916e-11),
    (350.0, 990.06, 3.4498e-6, 7.014e-12),
    (400.0, 995.83, 1.4518e-6, 2.803e-12),
    (450.0, 998.22, 6.4468e-7, 1.184e-12),
    (500.0, 999.24, 3.0236e-7, 5.215e-13),
    (600.0, 999.85, 8.2130e-8, 1.137e-13),
    (700.0, 999.97, 3.1908e-8, 3.070e-14),
    (800.0, 999.99, 1.7036e-8, 1.136e-14),
    (900.0, 1000.0, 1.0873e-8, 5.759e-15),
    (1000.0, 1000.0, 7.5138e-9, 3.561e-15),
];

/// Properties of the U.S. Standard Atmosphere 1976 at one geometric altitude.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Us76Point {
    /// Mass density, kg/m^3 (eq. 42 below 86 km; Table I interpolated above).
    pub density_kg_m3: f64,
    /// d(density)/d(geometric altitude) in kg/m^3 per km: the exact derivative of
    /// the density function implemented here (for variational equations). It is
    /// continuous wherever the density is smooth; it jumps, as in the standard, at
    /// the layer boundaries below 86 km and at 86 km itself.
    pub density_slope_kg_m3_per_km: f64,
    /// Kinetic temperature, K (`T_M M/M0`, eqs. 22-23 below 86 km with Table 8
    /// between 80 and 86 km; eqs. 25-31 above 86 km).
    pub temperature_k: f64,
    /// Pressure, Pa (eqs. 33a/33b below 86 km; `rho R* T / M` above, with `M`
    /// interpolated from Table I).
    pub pressure_pa: f64,
    /// Speed of sound `sqrt(gamma R* T / M0)`, `gamma = 1.4`, in m/s (eq. 50).
    /// Below 86 km with the molecular-scale temperature, as the standard defines it;
    /// above 86 km this keeps using `sqrt(1.4 * 8314.32/28.9644 * T)` with the
    /// kinetic temperature (not physical there: M is no longer M0 and the gas is not
    /// a continuum; Mach number is only meaningful low anyway).
    pub speed_of_sound_m_s: f64,
}

/// Properties of the U.S. Standard Atmosphere 1976 at geometric altitude `alt_km`
/// (km above sea level). Below 0 km the first layer's formula is extrapolated
/// (finite down to well below -5 km); above 1000 km `ln rho` continues with the
/// table's end slope. Never panics.
pub fn us76(alt_km: f64) -> Us76Point {
    let tables = tables();
    if alt_km < Z_86_KM {
        let low = lower(&tables.layers, alt_km);
        let temperature_k = low.t_m_k * m_ratio_80_86(alt_km);
        Us76Point {
            density_kg_m3: low.rho_kg_m3,
            density_slope_kg_m3_per_km: low.rho_kg_m3 * low.dln_rho_dz_per_km,
            temperature_k,
            pressure_pa: low.p_pa,
            speed_of_sound_m_s: (GAMMA * RSTAR_J_KMOL_K / M0_KG_KMOL * low.t_m_k).sqrt(),
        }
    } else {
        let (ln_rho, dln_rho) = tables.ln_rho.eval(alt_km);
        let rho = ln_rho.exp();
        let temperature_k = kinetic_temperature_upper_k(alt_km);
        let (ln_m, _) = tables.ln_m.eval(alt_km);
        let m_kg_kmol = ln_m.exp().max(M_HYDROGEN_KG_KMOL);
        Us76Point {
            density_kg_m3: rho,
            density_slope_kg_m3_per_km: rho * dln_rho,
            temperature_k,
            pressure_pa: rho * RSTAR_J_KMOL_K * temperature_k / m_kg_kmol,
            speed_of_sound_m_s: (GAMMA * RSTAR_J_KMOL_K / M0_KG_KMOL * temperature_k).sqrt(),
        }
    }
}

/// Density only, kg/m^3 (fast path; the same value as `us76(alt_km).density_kg_m3`).
/// Geometric altitude in km.
pub fn us76_density_kg_m3(alt_km: f64) -> f64 {
    let tables = tables();
    if alt_km < Z_86_KM {
        lower(&tables.layers, alt_km).rho_kg_m3
    } else {
        tables.ln_rho.eval(alt_km).0.exp()
    }
}

/// Density (kg/m^3) and its exact slope d(rho)/d(altitude) (kg/m^3 per km) at
/// geometric altitude `alt_km` (fast path; the same values as [`us76`]).
pub fn us76_density_and_slope(alt_km: f64) -> (f64, f64) {
    let tables = tables();
    if alt_km < Z_86_KM {
        let low = lower(&tables.layers, alt_km);
        (low.rho_kg_m3, low.rho_kg_m3 * low.dln_rho_dz_per_km)
    } else {
        let (ln_rho, dln_rho) = tables.ln_rho.eval(alt_km);
        let rho = ln_rho.exp();
        (rho, rho * dln_rho)
    }
}

/// Hydrostatic state below 86 km.
struct Lower {
    t_m_k: f64,
    p_pa: f64,
    rho_kg_m3: f64,
    dln_rho_dz_per_km: f64,
}

/// Layer index b (0..=6) for geopotential altitude `h_km` (Table 4); values below
/// 0 km' use layer 0, values above 84.852 km' layer 6.
#[inline]
fn layer_index(h_km: f64) -> usize {
    let mut b = 0;
    while b < 6 && h_km >= LAYER_BASE_H_KM[b + 1] {
        b += 1;
    }
    b
}

/// Eqs. 18, 23, 33a/33b, 42 of the standard, and the exact d ln(rho)/dz.
#[inline]
fn lower(layers: &Layers, alt_km: f64) -> Lower {
    let denom = R0_KM + alt_km;
    let h_km = R0_KM * alt_km / denom;
    let b = layer_index(h_km);
    let lapse = LAYER_LAPSE_K_PER_KM[b];
    let t_b = layers.base_t_k[b];
    let dh = h_km - LAYER_BASE_H_KM[b];
    let t_m_k = t_b + lapse * dh;
    let p_pa = if lapse == 0.0 {
        layers.base_p_pa[b] * (-GMR_K_PER_KM * dh / t_b).exp()
    } else {
        layers.base_p_pa[b] * (t_b / t_m_k).powf(GMR_K_PER_KM / lapse)
    };
    let rho_kg_m3 = p_pa * M0_KG_KMOL / (RSTAR_J_KMOL_K * t_m_k);
    let dh_dz = (R0_KM / denom) * (R0_KM / denom);
    Lower {
        t_m_k,
        p_pa,
        rho_kg_m3,
        dln_rho_dz_per_km: -(GMR_K_PER_KM + lapse) / t_m_k * dh_dz,
    }
}

/// Table 8 molecular-weight ratio M/M0 (1 below 80 km, linear between the 0.5 km
/// entries from 80 to 86 km).
#[inline]
fn m_ratio_80_86(alt_km: f64) -> f64 {
    if alt_km.is_nan() {
        return f64::NAN;
    }
    if alt_km <= 80.0 {
        return 1.0;
    }
    let x = ((alt_km - 80.0) * 2.0).min(12.0);
    // x is in (0, 12]; the cast truncates towards zero and is clamped to a valid index.
    let i = (x as usize).min(11);
    let f = x - i as f64;
    M_RATIO_80_86[i] + (M_RATIO_80_86[i + 1] - M_RATIO_80_86[i]) * f
}

/// Kinetic temperature above 86 km (eqs. 25-31 of the standard), K.
#[inline]
fn kinetic_temperature_upper_k(alt_km: f64) -> f64 {
    /// Isothermal 86-91 km value T7 = T9, K.
    const T9_K: f64 = 186.8673;
    if alt_km < 91.0 {
        T9_K
    } else if alt_km < 110.0 {
        // Elliptical segment, eq. 27: Tc = 263.1905 K, A = -76.3232 K, a = -19.9429 km.
        let u = (alt_km - 91.0) / -19.9429;
        263.1905 - 76.3232 * (1.0 - u * u).max(0.0).sqrt()
    } else if alt_km < 120.0 {
        // Eq. 29: L_K = 12 K/km from T10 = 240 K at 110 km.
        240.0 + 12.0 * (alt_km - 110.0)
    } else {
        // Eq. 31: T = Tinf - (Tinf - T10) exp(-lambda xi).
        let xi = (alt_km - 120.0) * (R0_KM + 120.0) / (R0_KM + alt_km);
        1000.0 - (1000.0 - 360.0) * (-0.01875 * xi).exp()
    }
}

/// Natural cubic spline through (x_i, y_i) with second derivatives `m`, linearly
/// extrapolated (with the end slopes) outside the knots.
struct Spline<const N: usize> {
    x: [f64; N],
    y: [f64; N],
    m: [f64; N],
    slope_first: f64,
    slope_last: f64,
}

impl<const N: usize> Spline<N> {
    /// Natural cubic spline (second derivative 0 at both ends), tridiagonal solve.
    /// Requires N >= 3 and strictly increasing x (guaranteed by the const tables).
    fn natural(x: [f64; N], y: [f64; N]) -> Self {
        let mut m = [0.0; N];
        // Thomas algorithm on the interior equations i = 1..N-2:
        // h_{i-1} m_{i-1} + 2 (h_{i-1} + h_i) m_i + h_i m_{i+1} = 6 (s_i - s_{i-1}).
        let mut c_prime = [0.0; N];
        let mut d_prime = [0.0; N];
        for i in 1..N - 1 {
            let h0 = x[i] - x[i - 1];
            let h1 = x[i + 1] - x[i];
            let rhs = 6.0 * ((y[i + 1] - y[i]) / h1 - (y[i] - y[i - 1]) / h0);
            let diag = 2.0 * (h0 + h1) - h0 * c_prime[i - 1];
            c_prime[i] = h1 / diag;
            d_prime[i] = (rhs - h0 * d_prime[i - 1]) / diag;
        }
        for i in (1..N - 1).rev() {
            m[i] = d_prime[i] - c_prime[i] * m[i + 1];
        }
        let h_first = x[1] - x[0];
        let h_last = x[N - 1] - x[N - 2];
        let slope_first = (y[1] - y[0]) / h_first - h_first * (2.0 * m[0] + m[1]) / 6.0;
        let slope_last =
            (y[N - 1] - y[N - 2]) / h_last + h_last * (m[N - 2] + 2.0 * m[N - 1]) / 6.0;
        Spline {
            x,
            y,
            m,
            slope_first,
            slope_last,
        }
    }

    /// Value and first derivative at `z`.
    #[inline]
    fn eval(&self, z: f64) -> (f64, f64) {
        if z >= self.x[N - 1] {
            return (
                self.y[N - 1] + self.slope_last * (z - self.x[N - 1]),
                self.slope_last,
            );
        }
        if z < self.x[0] {
            return (
                self.y[0] + self.slope_first * (z - self.x[0]),
                self.slope_first,
            );
        }
        // Number of knots <= z is in 1..=N-1 here (NaN never reaches this point, but
        // would give 0 and is clamped too); segment i spans [x_i, x_{i+1}].
        let i = self
            .x
            .partition_point(|&xi| xi <= z)
            .saturating_sub(1)
            .min(N - 2);
        let h = self.x[i + 1] - self.x[i];
        let a = (self.x[i + 1] - z) / h;
        let b = 1.0 - a;
        let (m0, m1) = (self.m[i], self.m[i + 1]);
        let value = a * self.y[i]
            + b * self.y[i + 1]
            + ((a * a * a - a) * m0 + (b * b * b - b) * m1) * (h * h) / 6.0;
        let slope = (self.y[i + 1] - self.y[i]) / h
            + ((1.0 - 3.0 * a * a) * m0 + (3.0 * b * b - 1.0) * m1) * h / 6.0;
        (value, slope)
    }
}

/// Layer-base molecular-scale temperatures and pressures (Table 4 bases).
struct Layers {
    base_t_k: [f64; 7],
    base_p_pa: [f64; 7],
}

/// Everything computed once.
struct Tables {
    layers: Layers,
    ln_rho: Spline<N_RHO>,
    ln_m: Spline<N_PT>,
}

fn tables() -> &'static Tables {
    static TABLES: OnceLock<Tables> = OnceLock::new();
    TABLES.get_or_init(Tables::new)
}

impl Tables {
    fn new() -> Self {
        let mut base_t_k = [T0_K; 7];
        let mut base_p_pa = [P0_PA; 7];
        for b in 1..7 {
            let lapse = LAYER_LAPSE_K_PER_KM[b - 1];
            let dh = LAYER_BASE_H_KM[b] - LAYER_BASE_H_KM[b - 1];
            let t_prev = base_t_k[b - 1];
            let t_next = t_prev + lapse * dh;
            base_p_pa[b] = if lapse == 0.0 {
                base_p_pa[b - 1] * (-GMR_K_PER_KM * dh / t_prev).exp()
            } else {
                base_p_pa[b - 1] * (t_prev / t_next).powf(GMR_K_PER_KM / lapse)
            };
            base_t_k[b] = t_next;
        }
        let layers = Layers {
            base_t_k,
            base_p_pa,
        };
        let rho_86 = lower(&layers, Z_86_KM).rho_kg_m3;

        let x_rho = RHO_TABLE.map(|(z, _)| z);
        let mut y_rho = RHO_TABLE.map(|(_, rho)| rho.ln());
        y_rho[0] = rho_86.ln();

        let x_m = PT_TABLE.map(|(z, _, _, _)| z);
        let mut y_m = PT_TABLE.map(|(_, t, p, rho)| (rho * RSTAR_J_KMOL_K * t / p).ln());
        y_m[0] = (M0_KG_KMOL * M_RATIO_80_86[12]).ln();

        Tables {
            layers,
            ln_rho: Spline::natural(x_rho, y_rho),
            ln_m: Spline::natural(x_m, y_m),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn rel_err(value: f64, reference: f64) -> f64 {
        (value / reference - 1.0).abs()
    }

    /// Geometric altitude (km) of geopotential altitude `h_km` (inverse of eq. 18).
    fn geometric_km(h_km: f64) -> f64 {
        R0_KM * h_km / (R0_KM - h_km)
    }

    /// U.S. Standard Atmosphere 1976, NOAA-S/T 76-1562, Part 4, Table I, geometric
    /// altitude pages (document pp. 53-67): (altitude km, kinetic temperature K,
    /// pressure mb, density kg/m^3) as printed.
    const TABLE_I_BELOW_86: [(f64, f64, f64, f64); 23] = [
        (0.0, 288.150, 1.01325e3, 1.2250e0),
        (1.0, 281.651, 8.9876e2, 1.1117e0),
        (2.0, 275.154, 7.9501e2, 1.0066e0),
        (5.0, 255.676, 5.4048e2, 7.3643e-1),
        (10.0, 223.252, 2.6499e2, 4.1351e-1),
        (11.0, 216.774, 2.2699e2, 3.6480e-1),
        (15.0, 216.650, 1.2111e2, 1.9476e-1),
        (20.0, 216.650, 5.5293e1, 8.8910e-2),
        (25.0, 221.552, 2.5492e1, 4.0084e-2),
        (30.0, 226.509, 1.1970e1, 1.8410e-2),
        (32.0, 228.490, 8.8906e0, 1.3555e-2),
        (36.0, 239.282, 4.9852e0, 7.2579e-3),
        (40.0, 250.350, 2.8714e0, 3.9957e-3),
        (45.0, 264.164, 1.4910e0, 1.9663e-3),
        (47.4, 270.650, 1.1022e0, 1.4187e-3),
        (50.0, 270.650, 7.9779e-1, 1.0269e-3),
        (55.0, 260.771, 4.2525e-1, 5.6810e-4),
        (60.0, 247.021, 2.1958e-1, 3.0968e-4),
        (65.0, 233.292, 1.0929e-1, 1.6321e-4),
        (70.0, 219.585, 5.2209e-2, 8.2829e-5),
        (75.0, 208.399, 2.3881e-2, 3.9921e-5),
        (80.0, 198.639, 1.0524e-2, 1.8458e-5),
        (85.0, 188.893, 4.4568e-3, 8.2196e-6),
    ];

    /// Same source, pp. 68-73: printed densities (km, kg/m^3) at altitudes that are
    /// NOT knots of the interpolation (so they test it), from the 5-km rows.
    const TABLE_I_OFF_KNOT: [(f64, f64); 4] = [
        (105.0, 2.325e-7),
        (115.0, 4.289e-8),
        (350.0, 7.014e-12),
        (450.0, 1.184e-12),
    ];

    /// Same source: printed densities at knots (km, kg/m^3).
    const TABLE_I_KNOTS: [(f64, f64); 13] = [
        (86.0, 6.958e-6),
        (90.0, 3.416e-6),
        (95.0, 1.393e-6),
        (100.0, 5.604e-7),
        (110.0, 9.708e-8),
        (120.0, 2.222e-8),
        (150.0, 2.076e-9),
        (200.0, 2.541e-10),
        (300.0, 1.916e-11),
        (500.0, 5.215e-13),
        (700.0, 3.070e-14),
        (900.0, 5.759e-15),
        (1000.0, 3.561e-15),
    ];

    #[test]
    fn density_pressure_temperature_below_86_km_match_table_i() {
        for &(z, t_k, p_mb, rho) in &TABLE_I_BELOW_86 {
            let pt = us76(z);
            // The number of docs/measurements.md: within 5e-5 of the 5 printed figures.
            assert!(
                rel_err(pt.density_kg_m3, rho) < 5e-5,
                "rho at {z} km: {} vs {rho}",
                pt.density_kg_m3
            );
            assert!(
                rel_err(pt.pressure_pa, p_mb * 100.0) < 1e-4,
                "P at {z} km: {} vs {}",
                pt.pressure_pa,
                p_mb * 100.0
            );
            // Printed to 1e-3 K. The 85 km row as transcribed (188.893 K) equals T_M;
            // this module reports the kinetic T = T_M M/M0 there (Table 8: 0.999694).
            let t_k = if z == 85.0 { t_k * 0.999694 } else { t_k };
            assert!(
                (pt.temperature_k - t_k).abs() < 2e-3,
                "T at {z} km: {} vs {t_k}",
                pt.temperature_k
            );
        }
    }

    #[test]
    fn density_above_86_km_matches_table_i() {
        // At knots: exact (86 km: the hydrostatic value, 0.004 % from the print).
        for &(z, rho) in &TABLE_I_KNOTS {
            let got = us76_density_kg_m3(z);
            assert!(rel_err(got, rho) < 1e-4, "rho at {z} km: {got} vs {rho}");
        }
        // Between knots: the number of docs/measurements.md, within 2.5e-4 of the print (the
        // largest, 2.1e-4, at 450 km).
        for &(z, rho) in &TABLE_I_OFF_KNOT {
            let got = us76_density_kg_m3(z);
            assert!(rel_err(got, rho) < 2.5e-4, "rho at {z} km: {got} vs {rho}");
        }
    }

    #[test]
    fn temperature_and_pressure_above_86_km_match_table_i() {
        for &(z, t_k, p_pa, _) in &PT_TABLE {
            let pt = us76(z);
            // Temperatures printed to 0.01 K.
            assert!(
                (pt.temperature_k - t_k).abs() < 0.01,
                "T at {z} km: {} vs {t_k}",
                pt.temperature_k
            );
            // 5e-4: at 350 and 450 km the density itself is interpolated (2e-4).
            assert!(
                rel_err(pt.pressure_pa, p_pa) < 5e-4,
                "P at {z} km: {} vs {p_pa}",
                pt.pressure_pa
            );
        }
        // Off-knot pressures from the same printed table (5-km rows), interpolated.
        // (km, Pa), Table I 0.5-km rows (printed in mb: 2.6173e-3 mb etc.).
        for &(z, p_pa) in &[
            (88.0, 2.6173e-1),
            (91.0, 1.5381e-1),
            (93.0, 1.0801e-1),
            (97.0, 5.3571e-2),
        ] {
            let got = us76(z).pressure_pa;
            println!(
                "P at {z} km: {got:.5e} vs {p_pa:.4e}: {:+.2e}",
                got / p_pa - 1.0
            );
            assert!(rel_err(got, p_pa) < 1e-3, "P at {z} km: {got} vs {p_pa}");
        }
    }

    #[test]
    fn temperatures_at_layer_bases_and_top() {
        // Table 4: T_M at the geopotential layer bases (geometric altitude of H_b).
        let expected = [288.15, 216.65, 216.65, 228.65, 270.65, 270.65, 214.65];
        for (b, &t) in expected.iter().enumerate() {
            let z = geometric_km(LAYER_BASE_H_KM[b]);
            let got = us76(z).temperature_k;
            assert!(
                (got - t).abs() < 1e-9,
                "T at H = {} km': {got} vs {t}",
                LAYER_BASE_H_KM[b]
            );
        }
        assert!((us76(86.0).temperature_k - 186.8673).abs() < 1e-3);
        assert!((us76(86.0 - 1e-9).temperature_k - 186.8673).abs() < 1e-3);
        assert!((us76(1000.0).temperature_k - 1000.0).abs() < 0.01);
        // Sea level, Table I: 340.29 m/s.
        assert!((us76(0.0).speed_of_sound_m_s - 340.294).abs() < 1e-3);
    }

    #[test]
    fn continuous_at_86_km() {
        let below = us76(86.0 - 1e-9);
        let above = us76(86.0);
        assert!(rel_err(below.density_kg_m3, above.density_kg_m3) < 1e-9);
        assert!(rel_err(below.pressure_pa, above.pressure_pa) < 1e-6);
        assert!((below.temperature_k - above.temperature_k).abs() < 1e-3);
        assert!(rel_err(below.speed_of_sound_m_s, above.speed_of_sound_m_s) < 5e-4);
        // Documented slope jump of the standard: -0.1667 /km below, about -0.179 /km above.
        let s_below = below.density_slope_kg_m3_per_km / below.density_kg_m3;
        let s_above = above.density_slope_kg_m3_per_km / above.density_kg_m3;
        println!("d ln rho/dz at 86 km: below {s_below:.5} /km, above {s_above:.5} /km");
        assert!((s_below + 0.16748).abs() < 1e-4, "{s_below}");
        assert!((s_above + 0.1788).abs() < 1e-3, "{s_above}");
    }

    #[test]
    fn slope_matches_central_difference() {
        let mut kinks: Vec<f64> = LAYER_BASE_H_KM[1..]
            .iter()
            .map(|&h| geometric_km(h))
            .collect();
        kinks.push(Z_86_KM);
        let step = 1e-4;
        let mut zs: Vec<f64> = (0..=11_050)
            .map(|i| -5.0 + 0.1 * f64::from(i) + 0.0123)
            .collect();
        for &(z, _) in &RHO_TABLE {
            zs.extend([z, z - 1e-3, z + 1e-3]);
        }
        for &k in &kinks {
            zs.extend([k - 1e-3, k + 1e-3, k - 0.05, k + 0.05]);
        }
        zs.extend([0.0, -5.0, 1000.0, 1000.0 + 1e-3, 1100.0]);
        let mut checked = 0;
        for z in zs {
            if kinks.iter().any(|&k| (z - k).abs() < 2.0 * step) {
                continue;
            }
            let (_, slope) = us76_density_and_slope(z);
            let fd = (us76_density_kg_m3(z + step) - us76_density_kg_m3(z - step)) / (2.0 * step);
            assert!(
                rel_err(slope, fd) < 1e-5,
                "slope at {z} km: {slope} vs fd {fd}"
            );
            checked += 1;
        }
        assert!(checked > 11_000);
    }

    #[test]
    fn density_strictly_decreasing_and_finite() {
        let mut prev = f64::INFINITY;
        for i in 0..=110_500 {
            let z = -5.0 + 0.01 * f64::from(i);
            let pt = us76(z);
            for v in [
                pt.density_kg_m3,
                pt.density_slope_kg_m3_per_km,
                pt.temperature_k,
                pt.pressure_pa,
                pt.speed_of_sound_m_s,
            ] {
                assert!(v.is_finite(), "non-finite at {z} km: {pt:?}");
            }
            assert!(pt.density_kg_m3 > 0.0 && pt.pressure_pa > 0.0 && pt.temperature_k > 0.0);
            assert!(pt.density_kg_m3 < prev, "not decreasing at {z} km");
            assert!(
                pt.density_slope_kg_m3_per_km < 0.0,
                "slope not negative at {z} km"
            );
            prev = pt.density_kg_m3;
        }
    }

    #[test]
    fn fast_paths_agree_with_full_evaluation() {
        for i in 0..=2_210 {
            let z = -5.0 + 0.5 * f64::from(i) + 0.01;
            let pt = us76(z);
            assert_eq!(us76_density_kg_m3(z), pt.density_kg_m3);
            assert_eq!(
                us76_density_and_slope(z),
                (pt.density_kg_m3, pt.density_slope_kg_m3_per_km)
            );
        }
    }

    #[test]
    fn extreme_inputs_do_not_panic() {
        for z in [
            f64::NAN,
            f64::INFINITY,
            f64::NEG_INFINITY,
            -6356.766,
            -1.0e4,
            -100.0,
            1.0e5,
            f64::MAX,
            f64::MIN,
        ] {
            let _ = us76(z);
            let _ = us76_density_kg_m3(z);
            let _ = us76_density_and_slope(z);
        }
        // Above 1000 km: continued exponential decay with the end slope.
        let (r1, s1) = us76_density_and_slope(1000.0);
        let (r2, s2) = us76_density_and_slope(1500.0);
        assert!(r2 > 0.0 && r2 < r1 && s2 < 0.0);
        assert!(rel_err(s2 / r2, s1 / r1) < 1e-12);
    }

    /// Prints the comparison table (cargo test -- --nocapture report_table).
    #[test]
    fn report_table() {
        let mut rows: Vec<(f64, f64)> = TABLE_I_BELOW_86.iter().map(|r| (r.0, r.3)).collect();
        rows.extend(TABLE_I_KNOTS);
        rows.extend(TABLE_I_OFF_KNOT);
        rows.sort_by(|a, b| a.0.total_cmp(&b.0));
        for (z, rho) in rows {
            let got = us76_density_kg_m3(z);
            println!(
                "{z:7.1} km  rho {got:.5e}  table {rho:.4e}  rel {:+.2e}",
                got / rho - 1.0
            );
        }
    }
}
