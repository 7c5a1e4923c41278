//! The screen before the fit with the Mach correction (`--mach-correction auto`,
//! docs/model.md, "Choosing it"): whether the drift could win the choice at all,
//! predicted from one Jacobian at the fit without it.
//!
//! At the solution without the correction, with the correction's coefficients
//! added at zero (their prior mean), the whitened residuals r and Jacobian J give
//! the linear model χ²(δ) = |r + J δ|² = c + 2 gᵀδ + δᵀ N δ (N = JᵀJ, g = Jᵀr,
//! c = rᵀr, the observations' rows and the priors' kept apart). The fit with the
//! correction may also drop switches the drift takes up (its elimination), so
//! every subset S' of the switches is asked: a switch left out joins its
//! segment's coefficients to the segment before (δ_after = (v_before − v_after +
//! s_before δ_before) / s_after in each driver's normalized units, its time held),
//! an affine map δ = T z + t₀ onto the remaining drivers z, and
//!
//! ```text
//! N' = Tᵀ N T,  g' = Tᵀ (g + N t₀),  c' = c + 2 gᵀ t₀ + t₀ᵀ N t₀,
//! z* = −N'⁻¹ g',  k_eff = k' − tr(N'⁻¹ N'_prior),
//! BIC(S') = χ²_obs(z*) + (k_eff + |S'|) ln n
//! ```
//!
//! (the choice's BIC, `mach_choice`: the observations' χ², the drivers the data
//! determine, each switch time charged once more). The least of these over S'
//! bounds what the fit with the correction can reach, to the linearization's
//! accuracy: a nested least-squares problem loses χ² with every constraint, and
//! the fit with the correction keeps one of these subsets.
//!
//! Subsets are enumerated only over the switches the drift could replace: one
//! whose removal alone raises the predicted χ² by more than every switch's
//! freedom together could save (`FIRM_SWITCH`) is kept in every subset (the
//! fixture's three steps raise it by thousands). Hand-written: the enumeration
//! and the affine merge are specific to this model's parameter layout; the
//! algebra is nalgebra's.

use nalgebra::{DMatrix, DVector};

/// The linear model of the fit with the Mach correction at the fit without it:
/// normal equations of the observations' rows and of the priors' rows, in the
/// drivers' normalized units.
#[derive(Clone, Debug)]
pub(crate) struct Linearized {
    /// J_oᵀ J_o.
    pub n_obs: DMatrix<f64>,
    /// J_pᵀ J_p.
    pub n_prior: DMatrix<f64>,
    /// J_oᵀ r_o.
    pub g_obs: DVector<f64>,
    /// J_pᵀ r_p.
    pub g_prior: DVector<f64>,
    /// r_oᵀ r_o (the priors' constant is not needed: only the observations'
    /// χ² is reported).
    pub c_obs: f64,
}

/// One driver of a segment's schedule as the screen merges it: its index among
/// the free columns, its value and its scale (one normalized unit).
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct SegmentDriver {
    /// Index among the linear model's columns.
    pub column: usize,
    /// Its value at the linearization point.
    pub value: f64,
    /// One normalized unit of it.
    pub scale: f64,
}

/// The schedule's drivers as the screen sees them: per segment, its drivers of
/// each kind (L/D, ln CD[, lateral L/D], the same kinds in every segment); per
/// switch, its time's column when free.
#[derive(Clone, Debug, Default)]
pub(crate) struct Schedule {
    /// Per segment, its drivers, kind by kind (None: that kind is not free).
    pub segments: Vec<Vec<Option<SegmentDriver>>>,
    /// Per switch k (between segments k and k + 1), its time's column.
    pub switches: Vec<Option<usize>>,
}

/// What the screen predicts for one subset of the switches.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(crate) struct Prediction {
    /// The switches kept, bit k for switch k.
    pub kept: u64,
    /// The observations' χ² at the linear model's minimum.
    pub chi2_obs: f64,
    /// The drivers the data determine there.
    pub effective_parameters: f64,
    /// χ²_obs + (k_eff + kept switches) ln n.
    pub bic: f64,
}

/// A switch whose removal alone raises the predicted χ² by more than this many
/// times ln n per switch of the schedule is kept in every subset: no freedom
/// that dropping switches saves (at most a segment's drivers, the time and its
/// second charge, 4 to 5 per switch) could pay for it.
const FIRM_SWITCH: f64 = 6.0;

/// Most switches a screen enumerates the subsets of (2^12 solves of about 60
/// drivers); with more left after the firm ones, no prediction.
const MAX_SOFT_SWITCHES: usize = 12;

impl Linearized {
    /// The linear model of the whitened rows `r`, Jacobian `jac` (normalized
    /// units), the last `prior_rows` of them the priors'.
    pub fn of(r: &DVector<f64>, jac: &DMatrix<f64>, prior_rows: usize) -> Self {
        let obs = jac.nrows() - prior_rows;
        let (jo, jp) = (jac.rows(0, obs), jac.rows(obs, prior_rows));
        let (ro, rp) = (r.rows(0, obs), r.rows(obs, prior_rows));
        Linearized {
            n_obs: super::lm::gram(&jo.into_owned()),
            n_prior: jp.tr_mul(&jp),
            g_obs: jo.tr_mul(&ro),
            g_prior: jp.tr_mul(&rp),
            c_obs: ro.norm_squared(),
        }
    }

    /// The prediction for the switches in `kept` (bit k: switch k kept), over
    /// `rows` weighted observation rows; None where the merged normal matrix is
    /// not positive definite.
    pub fn predict(&self, schedule: &Schedule, kept: u64, rows: usize) -> Option<Prediction> {
        let k = self.n_obs.nrows();
        // Each column maps to one reduced column with a factor, or to none (a
        // dropped switch's time, held); t0 is the affine part.
        let mut group = 0usize;
        let mut merged: Vec<Option<(usize, f64)>> = (0..k).map(|c| Some((c, 1.0))).collect();
        let mut t0 = DVector::zeros(k);
        for (j, seg) in schedule.segments.iter().enumerate().skip(1) {
            if kept & (1 << (j - 1)) != 0 {
                group = j;
                continue;
            }
            if let Some(c) = schedule.switches[j - 1] {
                merged[c] = None;
            }
            for (kind, d) in seg.iter().enumerate() {
                let (Some(d), Some(g)) = (d, schedule.segments[group][kind]) else {
                    continue;
                };
                merged[d.column] = Some((g.column, g.scale / d.scale));
                t0[d.column] = (g.value - d.value) / d.scale;
            }
        }
        // Reduced indices: the columns that map to themselves.
        let mut reduced = vec![usize::MAX; k];
        let mut kr = 0;
        for c in 0..k {
            if merged[c] == Some((c, 1.0)) {
                reduced[c] = kr;
                kr += 1;
            }
        }
        let map: Vec<Option<(usize, f64)>> = merged
            .iter()
            .map(|m| m.map(|(c, f)| (reduced[c], f)))
            .collect();
        let part = |n: &DMatrix<f64>, g: &DVector<f64>, c: f64| {
            let nt0 = n * &t0;
            let mut nr = DMatrix::<f64>::zeros(kr, kr);
            let mut gr = DVector::<f64>::zeros(kr);
            for i in 0..k {
                let Some((a, fi)) = map[i] else { continue };
                gr[a] += fi * (g[i] + nt0[i]);
                for l in 0..k {
                    if let Some((b, fl)) = map[l] {
                        nr[(a, b)] += fi * fl * n[(i, l)];
                    }
                }
            }
            (nr, gr, c + 2.0 * g.dot(&t0) + t0.dot(&nt0))
        };
        let (no, go, co) = part(&self.n_obs, &self.g_obs, self.c_obs);
        let (np, gp, _) = part(&self.n_prior, &self.g_prior, 0.0);
        let mut n = &no + &np;
        let floor = 1e-12 * n.diagonal().max().max(f64::MIN_POSITIVE);
        for i in 0..kr {
            n[(i, i)] += floor;
        }
        let chol = n.cholesky()?;
        let z = -chol.solve(&(&go + &gp));
        let chi2_obs = (co + 2.0 * go.dot(&z) + z.dot(&(&no * &z))).max(0.0);
        let effective_parameters = kr as f64 - chol.solve(&np).trace();
        let switches = kept.count_ones() as f64;
        let ln_n = (rows.max(2) as f64).ln();
        Some(Prediction {
            kept,
            chi2_obs,
            effective_parameters,
            bic: chi2_obs + (effective_parameters + switches) * ln_n,
        })
    }

    /// The least predicted BIC over the subsets of the switches the drift could
    /// replace (the firm ones always kept), over `rows` weighted observation
    /// rows; None where there are too many such switches to enumerate or a
    /// solve fails.
    pub fn least_bic(&self, schedule: &Schedule, rows: usize) -> Option<Prediction> {
        let m = schedule.switches.len();
        if m >= 64 || schedule.segments.len() != m + 1 {
            return None;
        }
        let all = if m == 0 { 0 } else { u64::MAX >> (64 - m) };
        let whole = self.predict(schedule, all, rows)?;
        let ln_n = (rows.max(2) as f64).ln();
        let soft: Vec<usize> = (0..m)
            .filter(|&s| {
                self.predict(schedule, all & !(1 << s), rows)
                    .is_none_or(|p| p.chi2_obs - whole.chi2_obs < FIRM_SWITCH * m as f64 * ln_n)
            })
            .collect();
        if soft.len() > MAX_SOFT_SWITCHES {
            return None;
        }
        let mut best = whole;
        for bits in 1u64..(1 << soft.len()) {
            let dropped = soft
                .iter()
                .enumerate()
                .filter(|(i, _)| bits & (1 << i) != 0)
                .fold(0u64, |acc, (_, &s)| acc | (1 << s));
            let p = self.predict(schedule, all & !dropped, rows)?;
            if p.bic < best.bic {
                best = p;
            }
        }
        Some(best)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A piecewise-constant signal's least squares, by hand: two segments of
    /// levels (columns 0 and 1) on 200 rows, a weak "drift" column 2 held by a
    /// prior row. Dropping the switch must give the χ² of one common level,
    /// which is known in closed form, and keeping it the χ² of two.
    #[test]
    fn a_dropped_switch_merges_its_segment_into_the_one_before() {
        let n = 200;
        let (lo, hi) = (10.0, 13.0);
        // Whitened rows, unit sigma; the residual at the linearization point
        // r = model − y with the model's levels at (lo, hi).
        let y: Vec<f64> = (0..n)
            .map(|i| {
                // Unit-variance noise (whitened rows), a deterministic draw.
                let e = ((i * 7919 % 101) as f64 / 101.0 - 0.5) * 3.4;
                if i < n / 2 {
                    lo + e
                } else {
                    hi + e
                }
            })
            .collect();
        let mut jac = DMatrix::zeros(n + 1, 3);
        let mut r = DVector::zeros(n + 1);
        for i in 0..n {
            let seg = usize::from(i >= n / 2);
            jac[(i, seg)] = 1.0;
            jac[(i, 2)] = 1e-5 * i as f64;
            r[i] = [lo, hi][seg] - y[i];
        }
        jac[(n, 2)] = 1.0;
        let lin = Linearized::of(&r, &jac, 1);
        let schedule = Schedule {
            segments: vec![
                vec![Some(SegmentDriver {
                    column: 0,
                    value: lo,
                    scale: 1.0,
                })],
                vec![Some(SegmentDriver {
                    column: 1,
                    value: hi,
                    scale: 1.0,
                })],
            ],
            switches: vec![None],
        };
        let both = lin.predict(&schedule, 1, n).unwrap();
        let one = lin.predict(&schedule, 0, n).unwrap();
        // Without the drift column's freedom (its leverage is small), the
        // closed forms: the spread about each half's mean, about the common
        // mean.
        let mean = |s: &[f64]| s.iter().sum::<f64>() / s.len() as f64;
        let ss = |s: &[f64]| {
            let m = mean(s);
            s.iter().map(|v| (v - m).powi(2)).sum::<f64>()
        };
        let two = ss(&y[..n / 2]) + ss(&y[n / 2..]);
        let common = ss(&y);
        assert!(
            both.chi2_obs <= two + 1e-9 && both.chi2_obs > 0.9 * two,
            "{both:?} {two}"
        );
        assert!(
            one.chi2_obs <= common + 1e-9 && one.chi2_obs > common - 0.2 * two,
            "{one:?} {common}"
        );
        assert!(one.chi2_obs > both.chi2_obs + 1.0);
        // Another formulation: the merged and the two-level models as explicit
        // designs in y (levels and the drift, the prior's row stacked below),
        // solved by SVD; χ² of the observations' rows and the hat matrix's
        // trace over them.
        let explicit = |levels: usize| {
            let mut a = DMatrix::zeros(n + 1, levels + 1);
            let mut b = DVector::zeros(n + 1);
            for i in 0..n {
                a[(
                    i,
                    if levels == 2 {
                        usize::from(i >= n / 2)
                    } else {
                        0
                    },
                )] = 1.0;
                a[(i, levels)] = 1e-5 * i as f64;
                b[i] = y[i];
            }
            a[(n, levels)] = 1.0;
            let svd = a.clone().svd(true, true);
            let x = svd.solve(&b, 1e-14).unwrap();
            let res = &a * &x - &b;
            let chi2 = res.rows(0, n).norm_squared();
            let u = svd.u.unwrap();
            let k_eff: f64 = (0..n).map(|i| u.row(i).norm_squared()).sum();
            (chi2, k_eff)
        };
        let (chi2_one, k_one) = explicit(1);
        let (chi2_two, k_two) = explicit(2);
        assert!(
            (one.chi2_obs - chi2_one).abs() < 1e-8 * chi2_one,
            "{one:?} {chi2_one}"
        );
        assert!(
            (both.chi2_obs - chi2_two).abs() < 1e-8 * chi2_two,
            "{both:?} {chi2_two}"
        );
        assert!(
            (one.effective_parameters - k_one).abs() < 1e-8,
            "{one:?} {k_one}"
        );
        assert!(
            (both.effective_parameters - k_two).abs() < 1e-8,
            "{both:?} {k_two}"
        );
        // One level, or two, and a drift the data see little of: k_eff near 1
        // and 2.
        assert!((one.effective_parameters - 1.0).abs() < 1.0, "{one:?}");
        assert!(both.effective_parameters > one.effective_parameters + 0.99);
        // The step (3 on noise of sd 1, 200 rows: Δχ² about 450) is firm: the
        // least BIC keeps it.
        let best = lin.least_bic(&schedule, n).unwrap();
        assert_eq!(best.kept, 1);
    }
}
