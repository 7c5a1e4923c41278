//! What the fit learned about the air (docs/model.md, "Density correction"): the
//! fitted factor rho/rho_model = exp(delta(h)) with its 1-sigma, on a grid over the
//! altitudes the fitted flight flew and along the flight itself, next to the prior's.
//!
//! delta(h) = Σ_k c_k N_k(h) is linear in the coefficients, so its sd at h is
//! sqrt(nᵀ C n) with n the four basis values acting at h and C the coefficients'
//! covariance (the fit's, or the prior's squared-exponential kernel); the factor's
//! 1-sigma band is exp(delta ± sd), which is asymmetric as a log-normal's is.

use serde::Serialize;

use super::FitResult;
use crate::model::state::idx;

/// Altitude step of the report's grid (km).
pub const GRID_STEP_KM: f64 = 2.0;

/// Where the data constrain the air: the fitted sd below this fraction of the
/// prior's (elsewhere the factor is the prior's guess, 1 ± prior).
pub const CONSTRAINED_FRACTION: f64 = 0.7;

/// The fitted factor at one altitude.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct AirFactor {
    /// Air altitude (km, above the model's altitude datum).
    pub alt_km: f64,
    /// rho/rho_model = exp(delta).
    pub factor: f64,
    /// 1-sigma of delta = ln(factor), from the fit's covariance.
    pub sigma_ln: f64,
    /// exp(delta − sigma_ln), exp(delta + sigma_ln).
    pub band_1sigma: [f64; 2],
    /// The prior's 1-sigma of delta at this altitude.
    pub prior_sigma_ln: f64,
    /// Whether the data constrain the factor here (sigma_ln below
    /// [`CONSTRAINED_FRACTION`] of the prior's).
    pub constrained: bool,
}

/// The prior of the correction as the report gives it.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct PriorReport {
    /// Prior sd of delta = ln(rho/rho_model) at a knot.
    pub sigma_ln: f64,
    /// Its correlation length in altitude (km): squared-exponential kernel.
    pub correlation_km: f64,
    /// Knot spacing of the cubic B-splines (km).
    pub knot_spacing_km: f64,
    /// The knots' span (km).
    pub knots_km: [f64; 2],
    /// Why its sd (`fit::density_prior::sigma_source`).
    pub source: &'static str,
}

/// The report's `atmosphere` block.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct AtmosphereReport {
    /// The base model (as `model.atmosphere`).
    pub base_model: String,
    /// Whether the density correction was fitted.
    pub correction: bool,
    /// Its prior (with the correction).
    pub prior: Option<PriorReport>,
    /// The air altitudes the fitted flight spans, over the track (km).
    pub flown_alt_km: [f64; 2],
    /// The fitted factor every [`GRID_STEP_KM`] over the flown altitudes (empty
    /// without the correction).
    pub profile: Vec<AirFactor>,
    /// The constrained grid point where the factor is farthest from 1 (in ln).
    pub largest_departure: Option<AirFactor>,
}

/// The fitted factor at air altitude `alt_km` (None without a correction).
pub fn factor_at(res: &FitResult, alt_km: f64) -> Option<AirFactor> {
    let prior = res.density_prior.as_ref()?;
    let grid = &res.params.density;
    if grid.is_empty() {
        return None;
    }
    let b = grid.basis(alt_km);
    let mut cols = Vec::with_capacity(4);
    let mut values = Vec::with_capacity(4);
    let mut knots = Vec::with_capacity(4);
    for i in 0..4 {
        let k = b.first + i as isize;
        if k >= 0 && (k as usize) < grid.len() && b.value[i] != 0.0 {
            cols.push(res.params.col_density(k as usize));
            values.push(b.value[i]);
            knots.push(grid.knot(k as usize));
        }
    }
    let (delta, _) = grid.value_and_slope(alt_km);
    let sigma_ln = res.sigma_of_function(&cols, &values);
    let l2 = 2.0 * prior.correlation_km * prior.correlation_km;
    let mut prior_var = 0.0;
    for (i, (&ni, &hi)) in values.iter().zip(&knots).enumerate() {
        for (&nj, &hj) in values[..=i].iter().zip(&knots) {
            let k = prior.sigma_ln * prior.sigma_ln * (-(hi - hj) * (hi - hj) / l2).exp();
            prior_var += if hi == hj {
                ni * nj * k
            } else {
                2.0 * ni * nj * k
            };
        }
    }
    let prior_sigma_ln = prior_var.max(0.0).sqrt();
    Some(AirFactor {
        alt_km,
        factor: delta.exp(),
        sigma_ln,
        band_1sigma: [(delta - sigma_ln).exp(), (delta + sigma_ln).exp()],
        prior_sigma_ln,
        constrained: sigma_ln < CONSTRAINED_FRACTION * prior_sigma_ln,
    })
}

/// (t, air altitude) of the fitted flight every `step_s` over the track.
pub fn flown_altitudes(res: &FitResult, step_s: f64) -> Vec<(f64, f64)> {
    let earth = &res.propagator.earth;
    res.sample_states(res.params.t0_s, res.run.t_end(), step_s)
        .into_iter()
        .map(|(t, x)| {
            let (sl, cl) = x[idx::LAT].sin_cos();
            (t, earth.air_altitude_km(x[idx::H], sl, cl).0)
        })
        .collect()
}

impl AtmosphereReport {
    /// The block of `res`.
    pub fn of(res: &FitResult) -> Self {
        let flown = flown_altitudes(res, 1.0);
        let (lo, hi) = flown
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &(_, h)| {
                (a.min(h), b.max(h))
            });
        let grid = &res.params.density;
        let prior = res.density_prior.as_ref().map(|p| PriorReport {
            sigma_ln: p.sigma_ln,
            correlation_km: p.correlation_km,
            knot_spacing_km: grid.dx,
            knots_km: [grid.knot(0), grid.knot(grid.len().saturating_sub(1))],
            source: super::density_prior::sigma_source(
                &res.propagator.earth.atmosphere,
                res.options.density_correction.sigma_ln.is_some(),
            ),
        });
        // The flown span's ends and the multiples of the step between them (none
        // within half a step of an end).
        let mut profile = Vec::new();
        if lo.is_finite() {
            profile.extend(factor_at(res, lo));
            let mut h = (lo / GRID_STEP_KM).ceil() * GRID_STEP_KM;
            while h < hi - 0.5 * GRID_STEP_KM {
                if h > lo + 0.5 * GRID_STEP_KM {
                    profile.extend(factor_at(res, h));
                }
                h += GRID_STEP_KM;
            }
            if hi > lo {
                profile.extend(factor_at(res, hi));
            }
        }
        let largest_departure = profile
            .iter()
            .filter(|f| f.constrained)
            .max_by(|a, b| a.factor.ln().abs().total_cmp(&b.factor.ln().abs()))
            .copied();
        AtmosphereReport {
            base_model: res.propagator.earth.atmosphere.describe(),
            correction: prior.is_some(),
            prior,
            flown_alt_km: [lo, hi],
            profile,
            largest_departure,
        }
    }

    /// One line for the summary: how far from the model the air was.
    pub fn summary_line(&self) -> String {
        let Some(prior) = &self.prior else {
            return format!("air: {} as it is (density correction off)", self.base_model);
        };
        let constrained: Vec<&AirFactor> = self.profile.iter().filter(|f| f.constrained).collect();
        let Some(d) = &self.largest_departure else {
            return format!(
                "air: {}, density correction fitted: the data do not constrain it (prior sd {:.0} % in ln rho)",
                self.base_model,
                100.0 * prior.sigma_ln
            );
        };
        // Altitudes as shown: a flight ending a few metres below the datum reads 0.
        let shown = |h: f64| if h.abs() < 0.5 { 0.0 } else { h };
        let (a, b) = (
            shown(constrained[0].alt_km),
            shown(constrained[constrained.len() - 1].alt_km),
        );
        let (fmin, fmax) = constrained
            .iter()
            .fold((f64::INFINITY, 0.0f64), |(x, y), f| {
                (x.min(f.factor), y.max(f.factor))
            });
        format!(
            "air: {}, density correction fitted: rho/rho_model {fmin:.3} to {fmax:.3} over {a:.0}-{b:.0} km, farthest {:+.1} % (± {:.1} %) at {:.0} km (prior sd {:.0} % in ln rho)",
            self.base_model,
            100.0 * (d.factor - 1.0),
            100.0 * d.sigma_ln * d.factor,
            d.alt_km,
            100.0 * prior.sigma_ln
        )
    }
}
