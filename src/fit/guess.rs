//! The starting point of a fit, from the track alone: a cubic fit of the first
//! points for the state, a coarse scan of ballistic coefficient and L/D over the
//! first window for the aerodynamics.

use nalgebra::{DMatrix, DVector};
use rayon::prelude::*;

use super::evaluate::{FitModel, Sigma};
use super::params::ModelParams;
use crate::model::Aero;
use crate::track::Observation;

/// Least-squares polynomial of degree `deg` through (t, y); returns the value and the
/// first derivative at t = 0.
fn poly_value_slope(t: &[f64], y: &[f64], deg: usize) -> (f64, f64) {
    let n = t.len();
    let deg = deg.min(n.saturating_sub(1)).max(1);
    let span = t.iter().fold(0.0_f64, |m, &x| m.max(x.abs())).max(1e-9);
    let a = DMatrix::from_fn(n, deg + 1, |i, k| (t[i] / span).powi(k as i32));
    let b = DVector::from_column_slice(y);
    let c = a
        .svd(true, true)
        .solve(&b, 1e-12)
        .unwrap_or_else(|_| DVector::zeros(deg + 1));
    (c[0], c[1] / span)
}

/// Initial state (v, gamma, psi, h, lat, lon) at the first observation, from a cubic
/// fit of altitude, latitude and (unwrapped) longitude over the first points:
/// v_N = (Re + h) lat', v_E = (Re + h) cos(lat) lon', v_U = h'.
pub fn initial_state(obs: &[Observation], radius_km: f64) -> [f64; 6] {
    let t0 = obs[0].t_s;
    let n = obs
        .iter()
        .take_while(|o| o.t_s - t0 <= 40.0)
        .count()
        .max(8)
        .min(obs.len());
    let pts = &obs[..n];
    let t: Vec<f64> = pts.iter().map(|o| o.t_s - t0).collect();
    let mut lon = Vec::with_capacity(n);
    let mut prev = pts[0].lon_rad;
    let mut acc = pts[0].lon_rad;
    for o in pts {
        let d = (o.lon_rad - prev + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
            - std::f64::consts::PI;
        acc += d;
        prev = o.lon_rad;
        lon.push(acc);
    }
    let deg = if n >= 8 { 3 } else { 2 };
    let (h, dh) = poly_value_slope(&t, &pts.iter().map(|o| o.alt_km).collect::<Vec<_>>(), deg);
    let (lat, dlat) = poly_value_slope(&t, &pts.iter().map(|o| o.lat_rad).collect::<Vec<_>>(), deg);
    let (lon0, dlon) = poly_value_slope(&t, &lon, deg);
    let r = radius_km + h;
    let (vn, ve, vu) = (r * dlat, r * lat.cos() * dlon, dh);
    let vh = vn.hypot(ve);
    // Inside the drivers' bounds (`params::bounds`): a wild first point (an outlier
    // thousands of km off, found by the fuzzer) must not start the fit at 1000 km/s
    // straight up, where every flight of the aerodynamic scan crawls through a
    // million tiny steps. A guess inside the bounds is unchanged.
    let pole = crate::propagate::POLE_LIMIT_RAD - 1e-3;
    let finite_or = |x: f64, d: f64| if x.is_finite() { x } else { d };
    [
        finite_or((vh * vh + vu * vu).sqrt(), 0.1).clamp(0.1, 30.0),
        finite_or(vu.atan2(vh), 0.0).clamp(-1.5, 1.5),
        finite_or(ve.atan2(vn), 0.0),
        finite_or(h, 0.0).clamp(-5.0, 2000.0),
        finite_or(lat, 0.0).clamp(-pole, pole),
        finite_or(lon0, 0.0),
    ]
}

/// Ballistic coefficients (kg/m²) and L/D ratios of the coarse aerodynamic scan.
const BETAS_KG_M2: [f64; 8] = [50.0, 100.0, 200.0, 400.0, 800.0, 1600.0, 3200.0, 6400.0];
const LIFT_TO_DRAG: [f64; 7] = [0.0, 0.25, 0.5, 0.75, 1.0, 1.5, 2.5];

/// The (CL, CD) of the grid point whose flight, from `x0`, fits `obs` best.
pub fn aero_by_scan(
    model: &FitModel,
    t0_s: f64,
    x0: [f64; 6],
    obs: &[Observation],
    sigma: &[Sigma],
) -> Aero {
    let t_end = obs.last().map_or(t0_s + 1.0, |o| o.t_s);
    let grid: Vec<Aero> = BETAS_KG_M2
        .iter()
        .flat_map(|&beta| {
            let cd = model.propagator.vehicle.mass_per_area_kg_m2 / beta;
            LIFT_TO_DRAG
                .iter()
                .map(move |&e| Aero::unbanked(e * cd, cd))
        })
        .collect();
    let costs: Vec<f64> = grid
        .par_iter()
        .map(|aero| {
            let p = ModelParams::new(t0_s, x0, aero.clone());
            match model.integrate(&p, t_end, false) {
                Ok(run) => model.residuals(&run, obs, sigma, &[], &[]).0.norm_squared(),
                Err(_) => f64::INFINITY,
            }
        })
        .collect();
    let best = costs
        .iter()
        .enumerate()
        .min_by(|a, b| a.1.total_cmp(b.1))
        .map_or(0, |(i, _)| i);
    grid[best].clone()
}
