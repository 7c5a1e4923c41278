//! The maneuver test: a generalized likelihood-ratio scan over candidate switch
//! times, done with linear algebra on the sensitivities of the current fit.
//!
//! A new switch at τ inside segment j, with coefficient changes δ = (δCL, δCD) from τ
//! to the end of segment j, moves the state at a later time t by
//! `[G_j(t) − Φ(t) Φ(τ)⁻¹ G_j(τ)] δ`, where G_j = ∂x/∂(CL_j, CD_j) and Φ = ∂x/∂x₀ come
//! from the one integration of the variational equations. With U = W H G_j and
//! V = W H Φ (whitened observation partials), the new Jacobian columns are
//! C(τ) = D_τ (U − V M(τ)), M(τ) = Φ(τ)⁻¹ G_j(τ), D_τ keeping the rows after τ. The
//! decrease of χ² when the two new parameters are fitted jointly with all the old
//! ones (linearized) is
//!
//! ```text
//! Δχ²(τ) = aᵀ B⁻¹ a,  a = Cᵀr − (QᵀC)ᵀ Qᵀr,  B = CᵀC − (QᵀC)ᵀ QᵀC,
//! ```
//!
//! Q an orthonormal basis of the current Jacobian. Every product is a suffix sum over
//! rows of small matrices (UᵀU, UᵀV, VᵀV, Uᵀr, Vᵀr, QᵀU, QᵀV), so the scan over every
//! observation time costs about one pass over the data per segment — no refit per
//! candidate.
//!
//! The statistic is the F ratio of the nested models,
//! F = (Δχ²/2) / ((χ² − Δχ²)/d), d = rows − parameters − 2, whose null distribution
//! F(2, d) has the closed-form tail P(F > f) = (1 + 2f/d)^(−d/2). It does not depend
//! on the assumed sigma. Scanning N candidates, the family-wise false-alarm
//! probability is bounded by N times the single-candidate one (Bonferroni); a switch
//! is declared when that bound is below the requested false-alarm probability.

use nalgebra::{DMatrix, DVector, SMatrix, SVector};

use super::evaluate::{measurement_rows, FitModel, ModelRun, Sigma, MAX_ROWS};
use super::params::ModelParams;
use super::significance::f2_tail;
use crate::model::state::CORE_DIM;
use crate::track::Observation;

type M2 = SMatrix<f64, 2, 2>;
type M26 = SMatrix<f64, 2, 6>;
type M6 = SMatrix<f64, 6, 6>;
type M62 = SMatrix<f64, 6, 2>;
/// Whitened observation partials, padded to the largest row count with zero rows
/// (which add nothing to the sums).
type M32 = SMatrix<f64, MAX_ROWS, 2>;
type M36 = SMatrix<f64, MAX_ROWS, 6>;

/// One candidate of a scan (the report's `detection.final_scan` is the last scan's
/// best).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct ScanResult {
    /// Candidate switch time (an observation time) (s).
    pub t_s: f64,
    /// Index of the observation there.
    #[serde(skip)]
    pub obs_index: usize,
    /// Segment it splits.
    #[serde(skip)]
    pub segment: usize,
    /// Linearized χ² decrease.
    #[serde(skip)]
    pub delta_chi2: f64,
    /// The F ratio of the nested models.
    pub f_ratio: f64,
    /// Single-candidate tail probability P(F(2, d) > f).
    #[serde(skip)]
    pub p_single: f64,
    /// Bonferroni bound on the family-wise false-alarm probability.
    #[serde(rename = "p_false_alarm")]
    pub p_family: f64,
    /// Candidates scanned.
    pub candidates: usize,
    /// Linearized (δCL, δCD) of the new segment.
    #[serde(skip)]
    pub delta_aero: [f64; 2],
}

/// Scans every observation time with at least `min_side` observations between it and
/// the neighbouring switches or ends. `run` must carry sensitivities to every column
/// of `p`; `jac` is the whitened Jacobian of the free columns, `r` the whitened
/// residuals. Returns the local maxima of F, best first, at least `2 min_side`
/// observations apart (empty when no candidate can be tested).
#[allow(clippy::too_many_arguments)]
pub fn scan(
    model: &FitModel,
    run: &ModelRun,
    p: &ModelParams,
    obs: &[Observation],
    sigma: &[Sigma],
    r: &DVector<f64>,
    jac: &DMatrix<f64>,
    min_side: usize,
) -> Vec<ScanResult> {
    let n = obs.len();
    let n_free = jac.ncols();
    let m_rows = model.rows();
    // Rows that carry weight (an edited point or an unmeasured range rate does not).
    let rows = super::evaluate::weighted_rows(sigma, m_rows);
    let d = rows as f64 - n_free as f64 - 2.0;
    if d < 1.0 {
        return Vec::new();
    }
    let q = jac.clone().qr().q();
    let qr_vec = q.tr_mul(r);
    let chi2 = r.norm_squared();

    // Observation partials, whitened: per obs, U_j (3×2 per segment) and V (3×6).
    let dim = run.dim();
    let mut buf = vec![0.0; dim];
    let mut hint = 0;
    let nseg = p.n_segments();
    let mut v_rows: Vec<M36> = Vec::with_capacity(n);
    let mut u_rows: Vec<Vec<M32>> = vec![Vec::with_capacity(n); nseg];
    let mut phi_at: Vec<M6> = Vec::with_capacity(n);
    let mut g_at: Vec<Vec<M62>> = vec![Vec::with_capacity(n); nseg];
    let col = |buf: &[f64], c: usize| -> SVector<f64, 6> {
        SVector::<f64, 6>::from_column_slice(&buf[CORE_DIM * (1 + c)..CORE_DIM * (2 + c)])
    };
    for (i, o) in obs.iter().enumerate() {
        run.eval(o.t_s, &mut hint, &mut buf);
        let meas = measurement_rows(o, &buf, model.propagator.earth.radius_km);
        let mut hw = M36::zeros();
        for a in 0..m_rows {
            let w = 1.0 / sigma[i][a];
            for k in 0..CORE_DIM {
                hw[(a, k)] = meas.h[a][k] * w;
            }
        }
        let mut phi = M6::zeros();
        for c in 0..CORE_DIM {
            phi.set_column(c, &col(&buf, c));
        }
        let v: M36 = hw * phi;
        v_rows.push(v);
        phi_at.push(phi);
        for j in 0..nseg {
            let mut g = M62::zeros();
            g.set_column(0, &col(&buf, p.col_cl(j)));
            g.set_column(1, &col(&buf, p.col_cd(j)));
            let u: M32 = hw * g;
            u_rows[j].push(u);
            g_at[j].push(g);
        }
    }

    // Candidates: far enough (in observations) from switches and ends.
    let seg_of: Vec<usize> = obs
        .iter()
        .map(|o| p.schedule.segment_index(o.t_s))
        .collect();
    let mut seg_first = vec![usize::MAX; nseg];
    let mut seg_last = vec![0usize; nseg];
    for (i, &s) in seg_of.iter().enumerate() {
        seg_first[s] = seg_first[s].min(i);
        seg_last[s] = seg_last[s].max(i);
    }
    let is_candidate = |m: usize| {
        let s = seg_of[m];
        m >= seg_first[s] + min_side && m + min_side <= seg_last[s]
    };
    let candidates = (0..n).filter(|&m| is_candidate(m)).count();
    if candidates == 0 {
        return Vec::new();
    }

    let mut all: Vec<ScanResult> = Vec::new();
    for j in 0..nseg {
        if seg_first[j] == usize::MAX {
            continue;
        }
        let (mut suu, mut suv, mut svv) = (M2::zeros(), M26::zeros(), M6::zeros());
        let (mut sur, mut svr) = (SVector::<f64, 2>::zeros(), SVector::<f64, 6>::zeros());
        let mut squ = DMatrix::<f64>::zeros(n_free, 2);
        let mut sqv = DMatrix::<f64>::zeros(n_free, 6);
        for i in (seg_first[j]..n).rev() {
            if seg_of[i] == j && is_candidate(i) {
                if let Some(lu) = phi_at[i].lu().solve(&g_at[j][i]) {
                    let m = lu;
                    let ctc = suu - suv * m - (suv * m).transpose() + m.transpose() * svv * m;
                    let ctr = sur - m.transpose() * svr;
                    let qtc =
                        &squ - &sqv * nalgebra::DMatrix::from_column_slice(6, 2, m.as_slice());
                    let qtc_t_qr = qtc.tr_mul(&qr_vec);
                    let a = ctr - SVector::<f64, 2>::new(qtc_t_qr[0], qtc_t_qr[1]);
                    let qq = qtc.tr_mul(&qtc);
                    let b = ctc - M2::new(qq[(0, 0)], qq[(0, 1)], qq[(1, 0)], qq[(1, 1)]);
                    // The new columns must stand clear of the old ones: B is a
                    // difference of near-equal numbers where they almost lie in the
                    // span of J (a switch in air too thin to tell the segments
                    // apart), and its rounding noise would read as a huge Δχ².
                    let clear = b[(0, 0)] > 1e-6 * ctc[(0, 0)]
                        && b[(1, 1)] > 1e-6 * ctc[(1, 1)]
                        && b.determinant() > 1e-6 * b[(0, 0)] * b[(1, 1)];
                    if clear {
                        if let Some(binv) = b.try_inverse() {
                            let dchi2 = (a.transpose() * binv * a)[0].clamp(0.0, chi2);
                            let f = 0.5 * dchi2 / ((chi2 - dchi2).max(f64::MIN_POSITIVE) / d);
                            {
                                let delta = -(binv * a);
                                let p1 = f2_tail(f, d);
                                all.push(ScanResult {
                                    t_s: obs[i].t_s,
                                    obs_index: i,
                                    segment: j,
                                    delta_chi2: dchi2,
                                    f_ratio: f,
                                    p_single: p1,
                                    p_family: (p1 * candidates as f64).min(1.0),
                                    candidates,
                                    delta_aero: [delta[0], delta[1]],
                                });
                            }
                        }
                    }
                }
            }
            // Add row i to the suffix sums.
            let u = &u_rows[j][i];
            let v = &v_rows[i];
            let mut ri = SVector::<f64, MAX_ROWS>::zeros();
            for a in 0..m_rows {
                ri[a] = r[m_rows * i + a];
            }
            suu += u.transpose() * u;
            suv += u.transpose() * v;
            svv += v.transpose() * v;
            sur += u.transpose() * ri;
            svr += v.transpose() * ri;
            let qi = q.rows(m_rows * i, m_rows);
            let ud = DMatrix::from_fn(m_rows, 2, |a, b| u[(a, b)]);
            let vd = DMatrix::from_fn(m_rows, 6, |a, b| v[(a, b)]);
            squ += qi.tr_mul(&ud);
            sqv += qi.tr_mul(&vd);
        }
    }
    all.sort_by(|a, b| b.f_ratio.total_cmp(&a.f_ratio));
    let mut picked: Vec<ScanResult> = Vec::new();
    for c in all {
        if picked
            .iter()
            .all(|p| p.obs_index.abs_diff(c.obs_index) >= 2 * min_side)
        {
            picked.push(c);
            if picked.len() == 5 {
                break;
            }
        }
    }
    picked
}
