//! The significance tests of a switch (docs/model.md, "GLR scan", "Final
//! elimination"): the F ratio of nested least-squares fits with its F(2, d) tail,
//! and Wald's test of the change of (CL, CD) across a switch, each with the
//! Bonferroni bound over the candidate times a scan looked at.

use nalgebra::{DMatrix, DVector};

use super::window::WindowFit;

/// F(2, d) upper tail, P(F > f) = (1 + 2f/d)^(−d/2).
pub fn f2_tail(f: f64, d: f64) -> f64 {
    (1.0 + 2.0 * f / d).powf(-0.5 * d)
}

/// The F ratio of two nested fits that differ by a switch (two parameters),
/// F = (Δχ²/2) / (χ²_with / d), and its Bonferroni bound over `candidates`:
/// min(candidates · P(F(2, d) > F), 1). `chi2_without` is the χ² of the fit
/// without the switch, `chi2_with` the one with it (or its prediction).
pub fn nested_f_test(chi2_without: f64, chi2_with: f64, d: f64, candidates: usize) -> (f64, f64) {
    let f = 0.5 * (chi2_without - chi2_with) / (chi2_with.max(f64::MIN_POSITIVE) / d);
    (f, bonferroni(f, d, candidates))
}

/// min(candidates · P(F(2, d) > f), 1), with f floored at 0.
pub fn bonferroni(f: f64, d: f64, candidates: usize) -> f64 {
    (f2_tail(f.max(0.0), d) * candidates as f64).min(1.0)
}

/// Wald's test of switch `k` of a fit: is the change of the free ones of
/// (L/D, ln CD) across it significant? F = Δᵀ Cov(Δ)⁻¹ Δ / m with m the number of free
/// differences, against the F(2, d) tail. Returns the F ratio and its Bonferroni
/// bound over `candidates`.
pub(crate) fn wald_switch_test(fit: &WindowFit, k: usize, candidates: usize) -> (f64, f64) {
    let p = &fit.params;
    let pairs = [
        (p.col_ld(k), p.col_ld(k + 1)),
        (p.col_ln_cd(k), p.col_ln_cd(k + 1)),
    ];
    let idx = |c: usize| fit.free.iter().position(|&f| f == c);
    // Rows of A (the difference, in normalized units) and Δ (physical).
    let mut rows: Vec<(Vec<f64>, f64)> = Vec::new();
    for (a, b) in pairs {
        let (ia, ib) = (idx(a), idx(b));
        if ia.is_none() && ib.is_none() {
            continue;
        }
        let mut row = vec![0.0; fit.free.len()];
        if let Some(i) = ia {
            row[i] = -fit.scales[i];
        }
        if let Some(i) = ib {
            row[i] = fit.scales[i];
        }
        rows.push((row, p.get(b) - p.get(a)));
    }
    if rows.is_empty() {
        return (0.0, 1.0);
    }
    let m = rows.len();
    let d = fit.dof();
    let s2 = fit.chi2() / d;
    let jtj = super::lm::gram(&fit.jac);
    let Some(chol) = jtj.cholesky() else {
        return (f64::INFINITY, 0.0);
    };
    let a = DMatrix::from_fn(m, fit.free.len(), |i, j| rows[i].0[j]);
    let cov = &a * chol.solve(&a.transpose()) * s2;
    let delta = DVector::from_fn(m, |i, _| rows[i].1);
    let Some(cinv) = cov.try_inverse() else {
        return (f64::INFINITY, 0.0);
    };
    let w = (delta.transpose() * cinv * &delta)[0];
    let f = w / m as f64;
    // TODO(issue 12): for m = 1 (CL or CD fixed) the F(2, d) tail is not an upper
    // bound of the F(1, d) one.
    (f, (f2_tail(f, d) * candidates as f64).min(1.0))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The closed-form F(2, d) tail at d → ∞ is the χ²(2) tail e^(−f).
    #[test]
    fn f2_tail_tends_to_the_chi2_tail() {
        for f in [0.5, 2.0, 7.0] {
            let t = f2_tail(f, 1e9);
            assert!((t - (-f).exp()).abs() < 1e-6 * (-f).exp(), "{f}: {t}");
        }
    }
}
