//! The significance tests of a switch (docs/model.md, "GLR scan", "Final
//! elimination"): the F ratio of nested least-squares fits, Wald's test of the
//! change of the aerodynamic drivers across a switch, and the test of its L/D
//! change alone, each with the Bonferroni bound over the candidate times a scan
//! looked at.
//!
//! Why an L/D test: a density error multiplies lift and drag alike, so it can
//! change the apparent ballistic coefficient but never L/D. With the density
//! correction free, a step of the ballistic coefficient alone at constant L/D is
//! what the air itself does where the flight descends through a feature of the
//! density profile sharper than the prior's correlation length; an aerodynamic
//! maneuver (a change of the angle of attack, a flap) changes L/D. So a switch is a
//! maneuver when its L/D change is significant: a 1-dof test, F(1, d); or when its
//! L/D and drag together change by more than any feature of real air can at a
//! step ([`wald_beyond_air_test`]: a stage or a heat shield shed, a drag brake, or
//! both changed at once).

use nalgebra::{DMatrix, DVector};
use statrs::distribution::{ContinuousCDF, FisherSnedecor};

use super::window::WindowFit;

/// F(2, d) upper tail, P(F > f) = (1 + 2f/d)^(−d/2).
pub fn f2_tail(f: f64, d: f64) -> f64 {
    (1.0 + 2.0 * f / d).powf(-0.5 * d)
}

/// F(m, d) upper tail P(F > f): the closed form for m = 2, statrs's regularized
/// incomplete beta otherwise.
pub fn f_tail(m: f64, f: f64, d: f64) -> f64 {
    if m == 2.0 {
        return f2_tail(f, d);
    }
    if f.is_nan() || f <= 0.0 {
        return 1.0;
    }
    match FisherSnedecor::new(m, d) {
        Ok(dist) => dist.sf(f),
        Err(_) => f64::NAN,
    }
}

/// The F ratio of two nested fits that differ by a switch of `m` coefficients (2,
/// or 3 with the bank fitted: `ModelParams::per_segment`; the switch time is the
/// candidates'), F = (Δχ²/m) / (χ²_with / d), and its Bonferroni bound over
/// `candidates`: min(candidates · P(F(m, d) > F), 1). `chi2_without` is the χ² of
/// the fit without the switch, `chi2_with` the one with it (or its prediction).
pub fn nested_f_test(
    chi2_without: f64,
    chi2_with: f64,
    m: usize,
    d: f64,
    candidates: usize,
) -> (f64, f64) {
    let m = m as f64;
    let f = (chi2_without - chi2_with) / m / (chi2_with.max(f64::MIN_POSITIVE) / d);
    (f, bonferroni(m, f, d, candidates))
}

/// min(candidates · P(F(m, d) > f), 1), with f floored at 0.
pub fn bonferroni(m: f64, f: f64, d: f64, candidates: usize) -> f64 {
    (f_tail(m, f.max(0.0), d) * candidates as f64).min(1.0)
}

/// Wald's test of a linear function of the free drivers of a fit: the rows of `a`
/// (normalized units) and the values `delta` (physical) of m differences.
/// F = δᵀ Cov(δ)⁻¹ δ / m against F(m, d), with Cov from the fit's Jacobian, its
/// observations' rows scaled by the reduced χ² and the prior's not (as the
/// covariance, `Detector::finish`). Returns F and the Bonferroni bound over
/// `candidates`.
fn wald(fit: &WindowFit, rows: &[(Vec<f64>, f64)], candidates: usize) -> (f64, f64) {
    if rows.is_empty() {
        return (0.0, 1.0);
    }
    let m = rows.len();
    let Some(cov) = covariance_of(fit, rows) else {
        return (f64::INFINITY, 0.0);
    };
    let delta = DVector::from_fn(m, |i, _| rows[i].1);
    let Some(cinv) = cov.try_inverse() else {
        return (f64::INFINITY, 0.0);
    };
    let w = (delta.transpose() * cinv * &delta)[0];
    let f = w / m as f64;
    (f, bonferroni(m as f64, f, fit.dof(), candidates))
}

/// The covariance of the linear functions `rows` (normalized units) of a fit's
/// free drivers, as [`wald`] uses it: the observations' rows of the Jacobian
/// scaled by the reduced χ², the prior's not. None when JᵀJ is not positive
/// definite.
fn covariance_of(fit: &WindowFit, rows: &[(Vec<f64>, f64)]) -> Option<DMatrix<f64>> {
    let s2 = fit.chi2() / fit.dof();
    let s2 = if s2.is_finite() && s2 > 0.0 { s2 } else { 1.0 };
    let mut jac = fit.jac.clone();
    let obs_rows = jac.nrows().saturating_sub(fit.prior_rows);
    jac.rows_mut(0, obs_rows).scale_mut(1.0 / s2.sqrt());
    let chol = super::lm::gram(&jac).cholesky()?;
    let a = DMatrix::from_fn(rows.len(), fit.free.len(), |i, j| rows[i].0[j]);
    Some(&a * chol.solve(&a.transpose()))
}

/// The row of the difference "column `b` − column `a`" in normalized units, and its
/// value, when either is free.
fn difference(fit: &WindowFit, a: usize, b: usize) -> Option<(Vec<f64>, f64)> {
    let idx = |c: usize| fit.free.iter().position(|&f| f == c);
    let (ia, ib) = (idx(a), idx(b));
    if ia.is_none() && ib.is_none() {
        return None;
    }
    let mut row = vec![0.0; fit.free.len()];
    if let Some(i) = ia {
        row[i] = -fit.scales[i];
    }
    if let Some(i) = ib {
        row[i] = fit.scales[i];
    }
    Some((row, fit.params.get(b) - fit.params.get(a)))
}

/// Wald's test of switch `k` of a fit: is the change of the free ones of
/// (L/D, ln CD[, lateral L/D]) across it significant (F(m, d), m of them free)?
pub(crate) fn wald_switch_test(fit: &WindowFit, k: usize, candidates: usize) -> (f64, f64) {
    let p = &fit.params;
    let rows: Vec<(Vec<f64>, f64)> = p
        .step_columns(k)
        .into_iter()
        .zip(p.step_columns(k + 1))
        .filter_map(|(a, b)| difference(fit, a, b))
        .collect();
    wald(fit, &rows, candidates)
}

/// Wald's test of the lift's change across switch k of a fit: of L/D, F(1, d), or
/// with the bank fitted of the lift vector (its vertical and lateral L/D), F(2, d):
/// what tells a maneuver from the air (see the module's doc; a density error
/// scales the lift vector's length with the drag, never its direction or L/D).
pub(crate) fn wald_lift_to_drag_test(fit: &WindowFit, k: usize, candidates: usize) -> (f64, f64) {
    wald(fit, &lift_rows(fit, k), candidates)
}

/// The rows of the lift's change across switch k, the free ones of L/D and, with
/// the bank fitted, the lateral L/D: the lift tests' rows.
fn lift_rows(fit: &WindowFit, k: usize) -> Vec<(Vec<f64>, f64)> {
    let p = &fit.params;
    let mut pairs = vec![(p.col_ld(k), p.col_ld(k + 1))];
    if let (Some(a), Some(b)) = (p.col_lateral(k), p.col_lateral(k + 1)) {
        pairs.push((a, b));
    }
    pairs
        .into_iter()
        .filter_map(|(a, b)| difference(fit, a, b))
        .collect()
}

/// The largest change of ln rho that real air makes within the altitudes a step's
/// time resolves (a few hundred metres at most): 0.25, a factor of 1.28. The
/// density correction's prior is smoother than real air (correlation 7 km), so a
/// step of ln CD alone may be the air ([`wald_lift_to_drag_test`]); but the air's
/// features sharper than that are gravity waves and tides, a few to 20 % in
/// density in the mesosphere and lower thermosphere, never a factor of 1.3 within
/// a kilometre.
pub const SHARP_AIR_LN: f64 = 0.25;

/// Wald's test of switch k of a fit against everything the air can do at a step:
/// L/D (and, with the bank fitted, the lateral L/D) unchanged and the drag's
/// change within [`SHARP_AIR_LN`]. With θ = (δL/D[, δlateral], δ ln CD) across
/// the switch, C its covariance from the fit and the null set
/// N = {(0[, 0], c) : |c| ≤ A},
///
/// W = min over N of (θ − θ₀)ᵀ C⁻¹ (θ − θ₀),  F = W / m,
///
/// m the free components, against W's tail at N's least favourable point
/// ([`beyond_air_tail`], between ½χ²(m−1) + ½χ²(m) and χ²(m)). The minimum is at
/// c = clamp((C⁻¹θ)_D / (C⁻¹)_DD, −A, A) (W is convex in c). With c free
/// W is the L/D test's statistic ([`wald_lift_to_drag_test`]), and with L/D held
/// W = max(|δ| − A, 0)² / Var(δ): so W is at least either, and a step that
/// changes both (the fixture's 400-s step: L/D +124 %, CD ×0.19) passes before
/// either alone does. A deployed drag brake, a stage shed, or a change of
/// attitude that moves L/D too little to test on its own, is a maneuver by this
/// test. Returns F and the Bonferroni bound over `candidates` ((0, 1) when ln CD
/// is held on both sides; (NaN, 1) for a fit that did not converge).
pub(crate) fn wald_beyond_air_test(fit: &WindowFit, k: usize, candidates: usize) -> (f64, f64) {
    // Wald's test linearizes at a solution: a fit stopped by its iteration limit
    // may be far from one (a x0.8 jettison's candidate 48 s early was accepted so,
    // with the wrong sign of the step).
    if !fit.converged {
        return (f64::NAN, 1.0);
    }
    let p = &fit.params;
    let Some(drag) = difference(fit, p.col_ln_cd(k), p.col_ln_cd(k + 1)) else {
        return (0.0, 1.0);
    };
    let mut rows = lift_rows(fit, k);
    rows.push(drag);
    let m = rows.len();
    let Some(cinv) = covariance_of(fit, &rows).and_then(|c| c.try_inverse()) else {
        return (f64::INFINITY, 0.0);
    };
    let theta = DVector::from_fn(m, |i, _| rows[i].1);
    let Some(w) = beyond_air_statistic(&theta, &cinv, SHARP_AIR_LN) else {
        return (f64::INFINITY, 0.0);
    };
    let a = SHARP_AIR_LN * cinv[(m - 1, m - 1)].sqrt();
    let tail = beyond_air_tail(w, m, a, fit.dof());
    (w / m as f64, (tail * candidates as f64).min(1.0))
}

/// The upper tail of [`wald_beyond_air_test`]'s W at the least favourable point
/// of the air's set, bounded: with V the statistic of the m − 1 lift rows
/// (χ²(m−1) under the null) and ĉ the drag's estimate given them (independent of
/// V, sd σ = 1/√(C⁻¹)_DD), W = V + T, T = dist(ĉ, [−A, A])² / σ². T's tail is
/// largest with the truth at an end of the bound, where
/// P(T > y) = Φ̄(√y) + Φ̄(2a + √y) ≤ (1 + ρ) Φ̄(√y), a = A/σ, ρ = e^(−2a²) (Mills:
/// Φ̄(s + t) ≤ Φ̄(s) e^(−st − t²/2)), so
///
/// P(W > w) ≤ (1 + ρ)/2 · P(χ²(m) > w) + (1 − ρ)/2 · P(χ²(m−1) > w),
///
/// between the mixture ½χ²(m−1) + ½χ²(m) of a bound far off (a large) and χ²(m)
/// of a bound lost in the noise (a → 0). The χ² tails are F(k, d)'s with the
/// scale estimated (W is χ²-distributed over s²/σ²); a comes from the estimated
/// scale too, within a few per cent of the true one at the thousands of degrees
/// of freedom of a track. Tested by simulation below.
fn beyond_air_tail(w: f64, m: usize, a: f64, d: f64) -> f64 {
    let rho = (-2.0 * a * a).exp();
    let whole = f_tail(m as f64, w / m as f64, d);
    let rest = if m > 1 {
        f_tail((m - 1) as f64, w / (m - 1) as f64, d)
    } else {
        0.0
    };
    0.5 * (1.0 + rho) * whole + 0.5 * (1.0 - rho) * rest
}

/// [`wald_beyond_air_test`]'s W: the least of (θ − θ₀)ᵀ P (θ − θ₀) over θ₀ with
/// its components zero but the last, which is within ±`a`; `p` the inverse
/// covariance. None when P's last diagonal is not positive.
fn beyond_air_statistic(theta: &DVector<f64>, p: &DMatrix<f64>, a: f64) -> Option<f64> {
    let d = theta.len() - 1;
    if !(p[(d, d)] > 0.0) {
        return None;
    }
    let c = ((p * theta)[d] / p[(d, d)]).clamp(-a, a);
    let mut off = theta.clone();
    off[d] -= c;
    Some((off.transpose() * p * &off)[0])
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The distance to the air's set: with the drag alone, the shifted null's
    /// max(|δ| − A, 0)² / Var; with the drag's bound removed, the L/D part's
    /// marginal statistic δ_LDᵀ C_LD⁻¹ δ_LD; and at least either, and more when
    /// both components stand out.
    #[test]
    fn beyond_air_is_the_distance_to_what_the_air_can_do() {
        let var = 0.04;
        let one = |delta: f64| {
            let p = DMatrix::from_element(1, 1, 1.0 / var);
            beyond_air_statistic(&DVector::from_element(1, delta), &p, 0.25).unwrap()
        };
        assert!((one(-0.65) - 0.16 / var).abs() < 1e-12);
        assert!(one(0.2).abs() < 1e-15);
        // L/D and ln CD with correlation 0.5.
        let c = DMatrix::from_row_slice(2, 2, &[0.09, 0.5 * 0.3 * 0.2, 0.5 * 0.3 * 0.2, 0.04]);
        let p = c.clone().try_inverse().unwrap();
        let theta = DVector::from_row_slice(&[0.7, -1.0]);
        let ld_alone = 0.7f64.powi(2) / 0.09;
        let free_drag = beyond_air_statistic(&theta, &p, f64::INFINITY).unwrap();
        assert!(
            (free_drag - ld_alone).abs() < 1e-9,
            "{free_drag} vs {ld_alone}"
        );
        let w = beyond_air_statistic(&theta, &p, 0.25).unwrap();
        let drag_alone = (1.0f64 - 0.25).powi(2) / 0.04;
        assert!(
            w > ld_alone.max(drag_alone),
            "{w}: {ld_alone}, {drag_alone}"
        );
        // The minimum over the bounded null: no c in [-A, A] comes closer.
        for i in 0..=50 {
            let cc = -0.25 + 0.01 * i as f64;
            let off = DVector::from_row_slice(&[0.7, -1.0 - cc]);
            assert!((off.transpose() * &p * &off)[0] >= w - 1e-12);
        }
    }

    /// The tail of W holds at the least favourable truth, an end of the air's
    /// bound, by simulation (seeded, 200 000 draws each): L/D and ln CD
    /// correlated 0.5, the truth at (0, 0.25), the drag's sd 0.2 (the bound 1.4
    /// of its conditional sds, ρ 0.016) and 0.6 (0.48, ρ 0.63): the bound is at or
    /// above the frequency of W > w at every w, within 30 % of it at sd 0.2, and
    /// below χ²(2)'s tail; with the truth inside the bound W exceeds less often.
    #[test]
    fn beyond_air_tail_bounds_w_at_the_least_favourable_truth() {
        use rand::SeedableRng;
        use rand_distr::{Distribution, StandardNormal};
        for (sd, tight) in [(0.2_f64, 1.3), (0.6, 2.0)] {
            let (sl, r) = (0.3_f64, 0.5);
            let c = DMatrix::from_row_slice(2, 2, &[sl * sl, r * sl * sd, r * sl * sd, sd * sd]);
            let chol = c.clone().cholesky().unwrap();
            let p = c.try_inverse().unwrap();
            let a = 0.25 * p[(1, 1)].sqrt();
            let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(11);
            let draws = 200_000;
            let (mut w_end, mut w_mid) = (Vec::new(), Vec::new());
            for _ in 0..draws {
                let z = DVector::from_fn(2, |_, _| StandardNormal.sample(&mut rng));
                let e = chol.l() * z;
                let at_end = DVector::from_row_slice(&[e[0], 0.25 + e[1]]);
                let inside = DVector::from_row_slice(&[e[0], 0.1 + e[1]]);
                w_end.push(beyond_air_statistic(&at_end, &p, 0.25).unwrap());
                w_mid.push(beyond_air_statistic(&inside, &p, 0.25).unwrap());
            }
            for w in [1.0, 3.0, 6.0, 9.0, 12.0] {
                let freq = |v: &[f64]| v.iter().filter(|&&x| x > w).count() as f64 / draws as f64;
                let (end, mid) = (freq(&w_end), freq(&w_mid));
                let bound = beyond_air_tail(w, 2, a, 1e9);
                let se = (end / draws as f64).sqrt();
                let what = format!("sd {sd}, w {w}: frequency {end}, bound {bound}");
                assert!(end <= bound + 3.0 * se, "{what}");
                assert!(bound <= tight * end + 3.0 * se, "{what}");
                assert!(bound < f_tail(2.0, w / 2.0, 1e9), "{what}");
                assert!(mid <= end + 3.0 * se, "{what}: inside {mid}");
            }
        }
    }

    /// The closed-form F(2, d) tail at d → ∞ is the χ²(2) tail e^(−f).
    #[test]
    fn f2_tail_tends_to_the_chi2_tail() {
        for f in [0.5, 2.0, 7.0] {
            let t = f2_tail(f, 1e9);
            assert!((t - (-f).exp()).abs() < 1e-6 * (-f).exp(), "{f}: {t}");
        }
    }

    /// F(1, d) is the square of Student's t: P(F(1, d) > t²) = P(|T_d| > t); at
    /// large d the two-sided normal tail (1.96 → 0.05), and the closed form agrees
    /// with the general one at m = 2.
    #[test]
    fn f1_tail_is_the_two_sided_normal_tail_at_large_d() {
        assert!((f_tail(1.0, 1.959964f64.powi(2), 1e6) - 0.05).abs() < 1e-4);
        assert!((f_tail(1.0, 3.290527f64.powi(2), 1e6) - 0.001).abs() < 1e-5);
        let general = FisherSnedecor::new(2.0, 50.0).unwrap().sf(3.0);
        assert!((f2_tail(3.0, 50.0) - general).abs() < 1e-12);
    }
}
