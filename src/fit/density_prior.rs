//! The prior of the density correction (docs/model.md, "Density correction"): how
//! far the real air may be from the model's, as a Gaussian on the correction's
//! coefficients, entered in the least squares as pseudo-observations.
//!
//! delta(h) = ln(rho_true / rho_model) is a smooth function of altitude. Its
//! coefficients c_k (one per knot h_k of the cubic B-spline) have the prior
//!
//! ```text
//! c ~ N(0, K),  K_ij = sigma² exp(−(h_i − h_j)² / (2 l²)) (+ 1e-6 sigma² on the diagonal)
//! ```
//!
//! a squared-exponential Gaussian process sampled at the knots, with sigma the
//! typical error of the base model in ln(rho) and l its correlation length in
//! altitude. With K = L Lᵀ (Cholesky) the pseudo-observations are r = L⁻¹ c: they
//! add cᵀ K⁻¹ c to the χ², one row per coefficient, and their Jacobian L⁻¹ to the
//! fit's, so that the covariance, the χ² and the tests all carry the prior.
//! (The prior is on the coefficients; the B-spline's value at a knot,
//! (c_{k−1} + 4 c_k + c_{k+1}) / 6, then has a prior sd within 7 % of sigma.)

use nalgebra::{DMatrix, DVector};

use super::params::{Column, ModelParams};
use crate::model::atmosphere_table::TableOrigin;
use crate::model::{Atmosphere, DensityCorrection};

/// Prior sd of ln(rho/rho_model) for the thesis's exponential model: its own
/// departure from the U.S. Standard Atmosphere 1976 over 0–120 km (up to 0.48 in
/// ln rho, at 80 km; docs/model.md) and the spread of real air about a standard
/// (the bundled NRLMSIS profiles' sd about their mean: 0.05 to 0.18 in ln rho, the
/// largest at 60 km) in quadrature, sqrt(0.48² + 0.18²) = 0.51, rounded: 0.5. (The
/// profiles' own departures from the exponential model have an rms of 0.26 and
/// reach 0.45 to 0.64.)
pub const SIGMA_LN_EXPONENTIAL: f64 = 0.5;

/// Prior sd of ln(rho/rho_model) for a standard atmosphere (US76) or a table: the
/// real air departs from a standard by 10 to 40 % with season, latitude, local time
/// and solar activity (docs/model.md, "Real air"): 0.3 in ln rho.
pub const SIGMA_LN_STANDARD: f64 = 0.3;

/// Prior sd of ln(rho/rho_model) over a climatology at the track's date and
/// place (`--atmosphere nrlmsise00`, `crate::climatology`): NRLMSISE-00 is within
/// 0.11 in ln rho of the bundled NRLMSIS 2.0 profiles to 70 km and within 0.33
/// from 70 to 130 km; real air's departures from a climatology at a known date
/// and place (tides, planetary and gravity waves, the day's weather) are 5 to
/// 18 % (docs/model.md, "Real air"). 0.2 holds the two models' differences below
/// 70 km within 0.6 sd and their largest above it at 1.7 sd.
pub const SIGMA_LN_CLIMATOLOGY: f64 = 0.2;

/// Correlation length of the density error in altitude (km): the vertical scale of
/// the real air's departures (a few scale heights).
pub const CORRELATION_KM: f64 = 7.0;

/// Knot spacing of the correction (km): about one scale height.
pub const KNOT_SPACING_KM: f64 = 5.0;

/// Why the prior sd `sigma_ln` holds for a fit over `base`: `given` when the
/// user set it (`--density-sigma`), else the default's source (issue 24: the
/// report says which priors were used and why).
pub fn sigma_source(base: &Atmosphere, given: bool) -> &'static str {
    match (given, base) {
        (true, _) => "given (--density-sigma)",
        (false, Atmosphere::Table(t)) if t.origin == TableOrigin::Climatology => {
            "the default over a climatology at the track's date and place: NRLMSISE-00 is within 0.11 in ln rho of NRLMSIS 2.0 below 70 km and 0.33 to 130 km at the bundled profiles' dates and places, and real air departs from a climatology by 5 to 18 % (docs/model.md \"Climatology base air\")"
        }
        (false, Atmosphere::Exponential { .. }) => {
            "the default over an exponential air: the thesis's exponential air is 45 to 64 % off NRLMSIS 2.0 somewhere between 0 and 120 km (the bundled profiles, docs/model.md \"Real air\")"
        }
        (false, _) => {
            "the default over a standard or tabulated air: real air departs from a standard by 10 to 40 % with season, latitude, local time and solar activity (docs/model.md \"Real air\")"
        }
    }
}

/// The prior sd for a base model.
pub fn default_sigma_ln(base: &Atmosphere) -> f64 {
    match base {
        Atmosphere::Exponential { .. } => SIGMA_LN_EXPONENTIAL,
        Atmosphere::Table(t) if t.origin == TableOrigin::Climatology => SIGMA_LN_CLIMATOLOGY,
        _ => SIGMA_LN_STANDARD,
    }
}

/// A squared-exponential Gaussian prior on the coefficients of one B-spline grid,
/// ready to whiten: what the density correction's prior and the Mach
/// correction's (`fit::mach_prior`) are made of.
#[derive(Clone, Debug)]
pub struct KernelPrior {
    /// L⁻¹, with K = L Lᵀ the prior covariance of the coefficients.
    whitening: DMatrix<f64>,
    /// Independent functions on the same knots sharing the kernel (their
    /// coefficients one after the other): 1 for the density, 2 for the Mach
    /// correction's d and l.
    blocks: usize,
}

impl KernelPrior {
    /// K_ij = sigma² exp(−(x_i − x_j)² / (2 l²)) (+ 1e-6 sigma² on the diagonal)
    /// over the knots `knots`, l = `correlation` (units of the knots).
    pub fn new(knots: &[f64], sigma: f64, correlation: f64) -> Self {
        let n = knots.len();
        let s2 = sigma * sigma;
        let k = DMatrix::from_fn(n, n, |i, j| {
            let d = knots[i] - knots[j];
            s2 * (-(d * d) / (2.0 * correlation * correlation)).exp()
                + if i == j { 1e-6 * s2 } else { 0.0 }
        });
        let l = k
            .cholesky()
            .expect("a squared-exponential kernel with a jitter is positive definite")
            .l();
        let whitening = l
            .solve_lower_triangular(&DMatrix::identity(n, n))
            .expect("L is triangular with a positive diagonal");
        KernelPrior {
            whitening,
            blocks: 1,
        }
    }

    /// The same prior on `blocks` independent functions of the same knots.
    pub fn repeated(self, blocks: usize) -> Self {
        KernelPrior { blocks, ..self }
    }

    /// Number of pseudo-observation rows (one per coefficient).
    pub fn rows(&self) -> usize {
        self.blocks * self.whitening.nrows()
    }

    /// The pseudo-observations r = L⁻¹ c of `coefficients` (block by block), and
    /// (if `jacobian`) their Jacobian with respect to the columns `cols` of `p` in
    /// normalized units (`scales`): L⁻¹'s column m within its block for a column
    /// that `index` maps to coefficient m, zero for the others.
    pub fn residuals(
        &self,
        coefficients: &[f64],
        index: impl Fn(Column) -> Option<usize>,
        p: &ModelParams,
        cols: &[usize],
        scales: &[f64],
        jacobian: bool,
    ) -> (DVector<f64>, Option<DMatrix<f64>>) {
        assert_eq!(
            coefficients.len(),
            self.rows(),
            "the drivers' grid is the prior's"
        );
        let n = self.whitening.nrows();
        let r = DVector::from_iterator(
            self.rows(),
            coefficients.chunks(n).flat_map(|c| {
                (&self.whitening * DVector::from_column_slice(c))
                    .data
                    .as_vec()
                    .clone()
            }),
        );
        let j = jacobian.then(|| {
            let mut j = DMatrix::zeros(self.rows(), cols.len());
            for (k, (&col, &s)) in cols.iter().zip(scales).enumerate() {
                if let Some(m) = index(p.column(col)) {
                    let (block, m) = (m / n, m % n);
                    for i in 0..n {
                        j[(block * n + i, k)] = self.whitening[(i, m)] * s;
                    }
                }
            }
            j
        });
        (r, j)
    }
}

/// The Gaussian prior of the density correction's coefficients.
#[derive(Clone, Debug)]
pub struct DensityPrior {
    /// Prior sd of delta (ln rho).
    pub sigma_ln: f64,
    /// Correlation length (km).
    pub correlation_km: f64,
    kernel: KernelPrior,
}

impl DensityPrior {
    /// The prior of the coefficients of `grid`.
    pub fn new(grid: &DensityCorrection, sigma_ln: f64, correlation_km: f64) -> Self {
        let knots: Vec<f64> = (0..grid.len()).map(|k| grid.knot(k)).collect();
        DensityPrior {
            sigma_ln,
            correlation_km,
            kernel: KernelPrior::new(&knots, sigma_ln, correlation_km),
        }
    }

    /// Number of pseudo-observation rows (one per coefficient).
    pub fn rows(&self) -> usize {
        self.kernel.rows()
    }

    /// The prior sd of delta at a knot (for reports).
    pub fn sigma_at_knots(&self) -> f64 {
        self.sigma_ln
    }

    /// The pseudo-observations r = L⁻¹ c of `p`'s coefficients, and (if `jacobian`)
    /// their Jacobian with respect to the columns `cols` in normalized units
    /// (`scales`): L⁻¹'s columns for the density columns among them, zero for the
    /// others.
    pub fn residuals(
        &self,
        p: &ModelParams,
        cols: &[usize],
        scales: &[f64],
        jacobian: bool,
    ) -> (DVector<f64>, Option<DMatrix<f64>>) {
        let index = |c| match c {
            Column::Density(m) => Some(m),
            _ => None,
        };
        self.kernel
            .residuals(p.density.coefficients(), index, p, cols, scales, jacobian)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Aero;

    /// The pseudo-observations' χ² is cᵀ K⁻¹ c: for coefficients drawn as the
    /// prior says it averages one per coefficient.
    #[test]
    fn whitened_prior_has_unit_chi2_per_coefficient() {
        use rand::SeedableRng;
        use rand_distr::{Distribution, StandardNormal};
        let grid = DensityCorrection::grid_over(0.0, 120.0, KNOT_SPACING_KM);
        let prior = DensityPrior::new(&grid, 0.3, CORRELATION_KM);
        let n = grid.len();
        let s2 = 0.09;
        let k = DMatrix::from_fn(n, n, |i, j| {
            let d = grid.knot(i) - grid.knot(j);
            s2 * (-(d * d) / (2.0 * CORRELATION_KM * CORRELATION_KM)).exp()
                + if i == j { 1e-6 * s2 } else { 0.0 }
        });
        let l = k.cholesky().unwrap().l();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(5);
        let mut total = 0.0;
        let draws = 400;
        for _ in 0..draws {
            let z = DVector::from_fn(n, |_, _| StandardNormal.sample(&mut rng));
            let mut p = ModelParams::new(0.0, [0.0; 6], Aero::unbanked(0.5, 1.0));
            p.density = grid;
            p.density
                .coefficients_mut()
                .copy_from_slice((&l * z).as_slice());
            total += prior.residuals(&p, &[], &[], false).0.norm_squared();
        }
        let per = total / (draws * n) as f64;
        assert!((per - 1.0).abs() < 0.05, "chi2 per coefficient {per}");
    }
}
