//! What the fit learned about the aerodynamics' drift with Mach number
//! (docs/model.md, "Mach correction"): the fitted factors of CD and of L/D with
//! their 1-sigma on a grid over the Mach numbers the fitted flight flew, next to
//! the prior's, and the L/D each segment flew.
//!
//! d(u) and l(u) are linear in their coefficients, d(u) = Σ_k c_k w_k(u) with
//! w_k(u) = N_k(u) − N_k(u_a), so their sd at u is sqrt(wᵀ C w) with C the
//! coefficients' covariance. The prior's sd of the anchored function is that of
//! the squared-exponential process's difference, sigma sqrt(2 (1 − ρ(u − u_a))),
//! ρ(x) = exp(−x² / (2 l²)) (the B-splines' smoothing of the process neglected).

use serde::Serialize;

use super::params::ModelParams;
use super::FitResult;
use crate::model::state::idx;

/// ln(Mach) step of the report's grid.
pub const GRID_STEP_LN_MACH: f64 = 0.1;

/// The fitted factors at one Mach number.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct MachFactor {
    /// Mach number.
    pub mach: f64,
    /// CD / CD_segment = exp(d).
    pub cd_factor: f64,
    /// 1-sigma of d = ln(cd_factor).
    pub sigma_ln_cd: f64,
    /// (L/D) / (L/D)_segment = exp(l).
    pub lift_to_drag_factor: f64,
    /// 1-sigma of l.
    pub sigma_ln_lift_to_drag: f64,
    /// The prior's 1-sigma of d and of l at this Mach number.
    pub prior_sigma_ln: f64,
}

/// The prior of the Mach correction as the report gives it.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct MachPriorReport {
    /// Prior sd of d and of l at a knot.
    pub sigma_ln: f64,
    /// Correlation length in ln(Mach): squared-exponential kernel.
    pub correlation_ln_mach: f64,
    /// Knot spacing of the cubic B-splines in ln(Mach).
    pub knot_spacing_ln_mach: f64,
    /// Why these values: the defaults' sources, or the user's options.
    pub source: &'static str,
}

/// The Mach prior's `source` for a fit with `opts`.
fn mach_prior_source(opts: &super::options::MachCorrectionOptions) -> &'static str {
    let d = super::options::MachCorrectionOptions::default();
    if (
        opts.sigma_ln,
        opts.correlation_ln_mach,
        opts.knot_spacing_ln_mach,
    ) == (d.sigma_ln, d.correlation_ln_mach, d.knot_spacing_ln_mach)
    {
        "the defaults: sd 10 % (above Mach 5 coefficients change little with Mach, Anderson 2006 sec. 4.8, but databases drift by 5 to 10 % over a flight), correlation 0.5 in ln Mach with knots 0.35 apart, at most 16 (a database's table changes between breakpoints a factor of 1.5 to 2 apart, with corners: issue 24)"
    } else {
        "given (--mach-sigma, --mach-correlation, --mach-knot-spacing)"
    }
}

/// The report's `aerodynamics` block.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct AerodynamicsReport {
    /// Whether the Mach correction was fitted.
    pub mach_correction: bool,
    /// The Mach number where both factors are one: the segments' CL, CD and L/D
    /// are theirs at this Mach number (the first tracked one).
    pub anchor_mach: Option<f64>,
    /// Its prior (with the correction).
    pub prior: Option<MachPriorReport>,
    /// The Mach numbers the fitted flight spans over the track.
    pub flown_mach: [f64; 2],
    /// The fitted factors every [`GRID_STEP_LN_MACH`] in ln(Mach) over the flown
    /// Mach numbers (empty without the correction).
    pub profile: Vec<MachFactor>,
    /// With `--mach-correction auto`: the two fits compared and the one kept.
    pub choice: Option<super::mach_choice::MachChoice>,
}

/// (t, ln Mach) of the fitted flight every `step_s` from `t0_s` to `t1_s`, with
/// the fit's speed of sound (the Mach correction's spline, else none: empty).
pub fn flown_ln_mach(res: &FitResult, t0_s: f64, t1_s: f64, step_s: f64) -> Vec<(f64, f64)> {
    let mach = &res.params.mach;
    if mach.is_empty() {
        return Vec::new();
    }
    let earth = &res.propagator.earth;
    res.sample_states(t0_s, t1_s, step_s)
        .into_iter()
        .map(|(t, x)| {
            let (sl, cl) = x[idx::LAT].sin_cos();
            let h_air = earth.air_altitude_km(x[idx::H], sl, cl).0;
            (t, mach.ln_mach(x[idx::V], h_air).0)
        })
        .collect()
}

/// The columns and weights w_k(u) of d (`drag`) or l at u = ln(M).
fn weights(p: &ModelParams, u: f64, drag: bool) -> (Vec<usize>, Vec<f64>) {
    let mach = &p.mach;
    let n = if drag {
        mach.drag.len()
    } else {
        mach.lift_to_drag.len()
    };
    let first_col = if drag {
        p.col_mach(0)
    } else {
        p.col_mach(mach.drag.len())
    };
    let mut w = vec![0.0; n];
    let (at, anchor) = mach.basis(u);
    for (b, sign) in [(at, 1.0), (anchor, -1.0)] {
        for i in 0..4 {
            let k = b.first + i as isize;
            if k >= 0 && (k as usize) < n {
                w[k as usize] += sign * b.value[i];
            }
        }
    }
    let cols = (0..n).map(|k| first_col + k).collect();
    (cols, w)
}

/// The fitted factors at Mach number `mach` (None without the correction).
pub fn factor_at(res: &FitResult, mach: f64) -> Option<MachFactor> {
    let prior = res.mach_prior.as_ref()?;
    let p = &res.params;
    if p.mach.is_empty() {
        return None;
    }
    let u = mach.ln();
    let f = p.mach.at(u);
    let (cd_cols, cd_w) = weights(p, u, true);
    let (ld_cols, ld_w) = weights(p, u, false);
    let x = u - p.mach.anchor_ln_mach;
    let l2 = 2.0 * prior.correlation_ln_mach * prior.correlation_ln_mach;
    Some(MachFactor {
        mach,
        cd_factor: f.ln_cd.exp(),
        sigma_ln_cd: res.sigma_of_function(&cd_cols, &cd_w),
        lift_to_drag_factor: f.ln_ld.exp(),
        sigma_ln_lift_to_drag: res.sigma_of_function(&ld_cols, &ld_w),
        prior_sigma_ln: prior.sigma_ln * (2.0 * (1.0 - (-x * x / l2).exp())).max(0.0).sqrt(),
    })
}

/// The L/D segment `j` flew: the mean over its span of L/D_j e^(l(u(t))), with
/// its 1-sigma (the segment's L/D alone without the correction). With the
/// correction the segment's own L/D is its L/D at the anchor's Mach number,
/// which a segment flown far from it knows only through l; the flown L/D is what
/// its data pin down.
pub fn flown_lift_to_drag(res: &FitResult, j: usize) -> (f64, f64) {
    let p = &res.params;
    let ld = p.aero(j).lift_to_drag();
    let (lift_cols, lift_grad) = res.lift_to_drag_gradient(j);
    if p.mach.is_empty() {
        return (ld, res.sigma_of_function(&lift_cols, &lift_grad));
    }
    let (t0, t1) = p.segment_span_s(j, res.run.t_end());
    let samples = flown_ln_mach(res, t0, t1, ((t1 - t0) / 50.0).max(1e-3));
    let n = samples.len() as f64;
    let (mut mean, mut d_ld) = (0.0, 0.0);
    let (cols, _) = weights(p, 0.0, false);
    let mut grad = vec![0.0; cols.len()];
    for &(_, u) in &samples {
        let e = p.mach.at(u).ln_ld.exp();
        mean += ld * e / n;
        d_ld += e / n;
        let (_, w) = weights(p, u, false);
        for (g, wk) in grad.iter_mut().zip(w) {
            *g += ld * e * wk / n;
        }
    }
    let mut all_cols = lift_cols;
    all_cols.extend(cols);
    let mut all_grad: Vec<f64> = lift_grad.iter().map(|g| g * d_ld).collect();
    all_grad.extend(grad);
    (mean, res.sigma_of_function(&all_cols, &all_grad))
}

impl AerodynamicsReport {
    /// The block of a fit.
    pub fn of(res: &FitResult) -> Self {
        let flown = flown_ln_mach(res, res.params.t0_s, res.run.t_end(), 5.0);
        let (lo, hi) = flown
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &(_, u)| {
                (a.min(u), b.max(u))
            });
        let profile = if lo <= hi {
            let n = ((hi - lo) / GRID_STEP_LN_MACH).floor() as usize;
            (0..=n)
                .filter_map(|i| factor_at(res, (lo + i as f64 * GRID_STEP_LN_MACH).exp()))
                .collect()
        } else {
            Vec::new()
        };
        let on = !res.params.mach.is_empty();
        AerodynamicsReport {
            mach_correction: on,
            anchor_mach: on.then(|| res.params.mach.anchor_ln_mach.exp()),
            prior: res.mach_prior.as_ref().map(|q| MachPriorReport {
                sigma_ln: q.sigma_ln,
                correlation_ln_mach: q.correlation_ln_mach,
                knot_spacing_ln_mach: res.params.mach.lift_to_drag.dx,
                source: mach_prior_source(&res.options.mach_correction),
            }),
            flown_mach: if lo <= hi {
                [lo.exp(), hi.exp()]
            } else {
                [f64::NAN, f64::NAN]
            },
            profile,
            choice: res.mach_choice.clone(),
        }
    }

    /// The summary's line (None without the correction, unless it was left to
    /// the data).
    pub fn summary_line(&self) -> Option<String> {
        let auto = self.choice.as_ref().map(|c| {
            format!(
                "Mach correction auto: kept the fit {} it ({})",
                if c.mach_correction { "with" } else { "without" },
                c.reason
            )
        });
        let Some(q) = self.prior else {
            return auto.map(|a| format!("aerodynamics: {a}"));
        };
        let fitted = self.fitted_line(q);
        Some(match auto {
            Some(a) => format!("aerodynamics: {a}; {fitted}"),
            None => format!("aerodynamics: {fitted}"),
        })
    }

    /// What the fitted factors were, for the summary.
    fn fitted_line(&self, q: MachPriorReport) -> String {
        let range = |f: &dyn Fn(&MachFactor) -> f64| {
            self.profile
                .iter()
                .map(f)
                .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), x| {
                    (a.min(x), b.max(x))
                })
        };
        let (c0, c1) = range(&|m| m.cd_factor);
        let (l0, l1) = range(&|m| m.lift_to_drag_factor);
        format!(
            "Mach correction fitted over Mach {:.1} to {:.1} (factors 1 at Mach {:.1}): CD x {:.3} to {:.3}, L/D x {:.3} to {:.3} (prior sd {:.0} % in ln, correlation {} in ln Mach)",
            self.flown_mach[0],
            self.flown_mach[1],
            self.anchor_mach.unwrap_or(f64::NAN),
            c0,
            c1,
            l0,
            l1,
            100.0 * q.sigma_ln,
            q.correlation_ln_mach
        )
    }
}
