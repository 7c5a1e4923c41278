//! The maneuver test: a generalized likelihood-ratio scan over candidate switch
//! times, done with linear algebra on the sensitivities of the current fit.
//!
//! A new switch at τ inside segment j, with coefficient changes δ = (δ L/D, δ ln CD)
//! from τ to the end of segment j, moves the state at a later time t by
//! `[G_j(t) − Φ(t) Φ(τ)⁻¹ G_j(τ)] δ`, where G_j = ∂x/∂(L/D_j, ln CD_j) and Φ = ∂x/∂x₀ come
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

use nalgebra::{Const, DMatrix, DVector, DimMin, SMatrix, SVector};

use super::evaluate::{measurement_rows, FitModel, ModelRun, Sigma, MAX_ROWS, OBSERVATION_BLOCK};
use super::params::ModelParams;
use super::significance::f_tail;
use crate::model::state::CORE_DIM;
use crate::track::Observation;

type M6 = SMatrix<f64, 6, 6>;
/// Whitened observation partials, padded to the largest row count with zero rows
/// (which add nothing to the sums).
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
    /// The F ratio of the test: of the L/D change, F(1, d), when the density
    /// correction is fitted; of the whole step, F(2, d), when not.
    pub f_ratio: f64,
    /// Single-candidate tail probability P(F > f).
    #[serde(skip)]
    pub p_single: f64,
    /// Bonferroni bound on the family-wise false-alarm probability.
    #[serde(rename = "p_false_alarm")]
    pub p_family: f64,
    /// Candidates scanned.
    pub candidates: usize,
    /// Linearized (δ(L/D), δln(CD), δ lateral L/D) of the new segment (the last
    /// zero when the bank is not fitted; L/D is the vertical component when it is).
    #[serde(skip)]
    pub delta_aero: [f64; 3],
}

/// The whitened observation partials of a run, per observation i: V = W H Φ
/// (rows × 6) and, per segment j, U_j = W H G_j (rows × K), with Φ = ∂x/∂x₀ and
/// G_j = ∂x/∂(L/D_j, ln CD_j[, lateral L/D_j]) themselves (K the step's columns,
/// `ModelParams::per_segment`). Rows beyond the model's count are zero.
struct Partials<const K: usize> {
    v: Vec<M36>,
    u: Vec<Vec<SMatrix<f64, MAX_ROWS, K>>>,
    phi: Vec<M6>,
    g: Vec<Vec<SMatrix<f64, 6, K>>>,
}

impl<const K: usize> Partials<K> {
    fn of(
        model: &FitModel,
        run: &ModelRun,
        p: &ModelParams,
        obs: &[Observation],
        sigma: &[Sigma],
    ) -> Partials<K> {
        assert_eq!(
            K,
            p.per_segment(),
            "the scan's step has one column per coefficient"
        );
        use rayon::prelude::*;
        let nseg = p.n_segments();
        let m_rows = model.rows();
        let col = |buf: &[f64], c: usize| -> SVector<f64, 6> {
            SVector::<f64, 6>::from_column_slice(&buf[CORE_DIM * (1 + c)..CORE_DIM * (2 + c)])
        };
        // Each observation's partials alone; in blocks on all cores, in order.
        type Row<const K: usize> = (
            M36,
            M6,
            Vec<SMatrix<f64, MAX_ROWS, K>>,
            Vec<SMatrix<f64, 6, K>>,
        );
        let rows: Vec<Row<K>> = obs
            .par_chunks(OBSERVATION_BLOCK)
            .zip(sigma.par_chunks(OBSERVATION_BLOCK))
            .flat_map_iter(|(obs, sigma)| {
                let mut buf = vec![0.0; run.dim()];
                let mut hint = 0;
                obs.iter().zip(sigma).map(move |(o, s)| {
                    run.eval(o.t_s, &mut hint, &mut buf);
                    let meas = measurement_rows(o, &buf, model.propagator.earth.radius_km);
                    let mut hw = M36::zeros();
                    for a in 0..m_rows {
                        let w = 1.0 / s[a];
                        for k in 0..CORE_DIM {
                            hw[(a, k)] = meas.h[a][k] * w;
                        }
                    }
                    let mut phi = M6::zeros();
                    for c in 0..CORE_DIM {
                        phi.set_column(c, &col(&buf, c));
                    }
                    let (mut u, mut g) = (Vec::with_capacity(nseg), Vec::with_capacity(nseg));
                    for j in 0..nseg {
                        let mut gj = SMatrix::<f64, 6, K>::zeros();
                        for (a, c) in p.step_columns(j).into_iter().enumerate() {
                            gj.set_column(a, &col(&buf, c));
                        }
                        u.push(hw * gj);
                        g.push(gj);
                    }
                    (hw * phi, phi, u, g)
                })
            })
            .collect();
        let n = obs.len();
        let mut out = Partials {
            v: Vec::with_capacity(n),
            u: vec![Vec::with_capacity(n); nseg],
            phi: Vec::with_capacity(n),
            g: vec![Vec::with_capacity(n); nseg],
        };
        for (v, phi, u, g) in rows {
            out.v.push(v);
            out.phi.push(phi);
            for (j, (uj, gj)) in u.into_iter().zip(g).enumerate() {
                out.u[j].push(uj);
                out.g[j].push(gj);
            }
        }
        out
    }
}

/// Where a new switch may go: each observation's segment, and the first and last
/// observation of each segment.
struct Candidates {
    seg_of: Vec<usize>,
    first: Vec<usize>,
    last: Vec<usize>,
    min_side: usize,
}

impl Candidates {
    fn of(p: &ModelParams, obs: &[Observation], min_side: usize) -> Candidates {
        let nseg = p.n_segments();
        let seg_of: Vec<usize> = obs
            .iter()
            .map(|o| p.schedule.segment_index(o.t_s))
            .collect();
        let mut first = vec![usize::MAX; nseg];
        let mut last = vec![0usize; nseg];
        for (i, &s) in seg_of.iter().enumerate() {
            first[s] = first[s].min(i);
            last[s] = last[s].max(i);
        }
        Candidates {
            seg_of,
            first,
            last,
            min_side,
        }
    }

    /// Whether observation `m` is at least `min_side` observations from the ends of
    /// its segment.
    fn contains(&self, m: usize) -> bool {
        let s = self.seg_of[m];
        m >= self.first[s] + self.min_side && m + self.min_side <= self.last[s]
    }

    fn count(&self) -> usize {
        (0..self.seg_of.len()).filter(|&m| self.contains(m)).count()
    }

    /// The candidates of a scan, or None when none can be tested: no candidate, or
    /// fewer than one degree of freedom left for the test (weighted rows less the
    /// free drivers and the step's two; an edited point or an unmeasured range rate
    /// carries no weight).
    fn testable(
        model: &FitModel,
        p: &ModelParams,
        obs: &[Observation],
        sigma: &[Sigma],
        jac: &DMatrix<f64>,
        min_side: usize,
    ) -> Option<Candidates> {
        if test_dof(model, p, sigma, jac) < 1.0 {
            return None;
        }
        Some(Candidates::of(p, obs, min_side)).filter(|c| c.count() > 0)
    }
}

/// Degrees of freedom of the scan's test: weighted rows less the free drivers and
/// the new step's coefficients.
fn test_dof(model: &FitModel, p: &ModelParams, sigma: &[Sigma], jac: &DMatrix<f64>) -> f64 {
    model.weighted_rows(sigma) as f64 - jac.ncols() as f64 - p.per_segment() as f64
}

/// A candidate with the linearized joint refit it predicts.
#[derive(Clone, Debug, PartialEq)]
pub struct Candidate {
    /// The candidate and its test.
    pub scan: ScanResult,
    /// The change of the old free drivers (normalized units, in the order of the
    /// Jacobian's columns) that the joint linearized refit with the new switch
    /// makes: Δθ = −R⁻¹ (Qᵀr + QᵀC δ), with J = QR. A refit started from it starts
    /// near its solution.
    pub joint_step: DVector<f64>,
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
) -> Vec<Candidate> {
    let Some(cands) = Candidates::testable(model, p, obs, sigma, jac, min_side) else {
        return Vec::new();
    };
    let (q, r_tri) = super::tall_qr::qr(jac);
    let segments = || (0..p.n_segments()).filter(|&j| cands.first[j] != usize::MAX);
    let all: Vec<(ScanResult, DVector<f64>)> = if p.lateral {
        let partials = Partials::<3>::of(model, run, p, obs, sigma);
        let sweep = Sweep::new(model, p, q, r, jac, sigma, obs, &partials, &cands);
        sweep.segments(segments())
    } else {
        let partials = Partials::<2>::of(model, run, p, obs, sigma);
        let sweep = Sweep::new(model, p, q, r, jac, sigma, obs, &partials, &cands);
        sweep.segments(segments())
    };
    local_maxima(all, min_side)
        .into_iter()
        .map(|(scan, w)| Candidate {
            scan,
            joint_step: -r_tri
                .solve_upper_triangular(&w)
                .unwrap_or_else(|| DVector::zeros(w.len())),
        })
        .collect()
}

/// The linearized χ² decrease of a new switch at every candidate time of segment
/// `j`, (t_s, Δχ²) in time order: the whole step (both coefficients) fitted with
/// all the old drivers. With the fit without a switch as `run`, this is that
/// switch's profile likelihood, linearized: the profile at τ is above its value at
/// the best time t̂ by Δχ²(t̂) − Δχ²(τ) (`fit::profile::Shape::from_scan`).
/// Arguments as for [`scan`].
#[allow(clippy::too_many_arguments)]
pub(crate) fn segment_curve(
    model: &FitModel,
    run: &ModelRun,
    p: &ModelParams,
    obs: &[Observation],
    sigma: &[Sigma],
    r: &DVector<f64>,
    jac: &DMatrix<f64>,
    j: usize,
    min_side: usize,
) -> Vec<(f64, f64)> {
    let Some(cands) = Candidates::testable(model, p, obs, sigma, jac, min_side)
        .filter(|c| j < p.n_segments() && c.first[j] != usize::MAX)
    else {
        return Vec::new();
    };
    let (q, _) = super::tall_qr::qr(jac);
    let found = if p.lateral {
        let partials = Partials::<3>::of(model, run, p, obs, sigma);
        Sweep::new(model, p, q, r, jac, sigma, obs, &partials, &cands).segment(j)
    } else {
        let partials = Partials::<2>::of(model, run, p, obs, sigma);
        Sweep::new(model, p, q, r, jac, sigma, obs, &partials, &cands).segment(j)
    };
    let mut curve: Vec<(f64, f64)> = found
        .into_iter()
        .map(|(s, _)| (s.t_s, s.delta_chi2))
        .collect();
    curve.reverse();
    curve
}

/// One backward pass over the observations of the scan: what it needs. `K` is the
/// step's number of coefficients (2, or 3 with the bank fitted).
struct Sweep<'a, const K: usize> {
    /// Test the lift part of the step (the L/D, and the lateral L/D with the bank
    /// fitted: K − 1 dof) rather than the whole (K dof).
    lift_to_drag_test: bool,
    /// An orthonormal basis of the current Jacobian.
    q: DMatrix<f64>,
    r: &'a DVector<f64>,
    /// Degrees of freedom of the test.
    d: f64,
    rows_per_obs: usize,
    obs: &'a [Observation],
    partials: &'a Partials<K>,
    cands: &'a Candidates,
}

impl<'a, const K: usize> Sweep<'a, K>
where
    Const<K>: DimMin<Const<K>, Output = Const<K>>,
{
    /// The sweep over the residuals `r` with `q` an orthonormal basis of `jac`.
    #[allow(clippy::too_many_arguments)]
    fn new(
        model: &FitModel,
        p: &ModelParams,
        q: DMatrix<f64>,
        r: &'a DVector<f64>,
        jac: &DMatrix<f64>,
        sigma: &[Sigma],
        obs: &'a [Observation],
        partials: &'a Partials<K>,
        cands: &'a Candidates,
    ) -> Self {
        Sweep {
            lift_to_drag_test: model.lift_to_drag_test,
            q,
            r,
            d: test_dof(model, p, sigma, jac),
            rows_per_obs: model.rows(),
            obs,
            partials,
            cands,
        }
    }

    /// The candidates of the segments `js`, each segment's sweep on its own core
    /// (they are independent), in the segments' order.
    fn segments(&self, js: impl Iterator<Item = usize>) -> Vec<(ScanResult, DVector<f64>)> {
        use rayon::prelude::*;
        let js: Vec<usize> = js.collect();
        let found: Vec<Vec<(ScanResult, DVector<f64>)>> =
            js.par_iter().map(|&j| self.segment(j)).collect();
        found.into_iter().flatten().collect()
    }

    /// The candidates of segment `j`: from the last observation back to the
    /// segment's first, the suffix sums of UᵀU, UᵀV, VᵀV, Uᵀr, Vᵀr, QᵀU, QᵀV, and at
    /// each candidate τ the linearized χ² decrease of a new switch there.
    ///
    /// Each candidate comes with Qᵀr + QᵀC δ, from which the joint refit's change of
    /// the old drivers follows.
    fn segment(&self, j: usize) -> Vec<(ScanResult, DVector<f64>)> {
        let (n, m_rows, n_free) = (self.obs.len(), self.rows_per_obs, self.q.ncols());
        let chi2 = self.r.norm_squared();
        let qr_vec = self.q.tr_mul(self.r);
        let candidates = self.cands.count();
        let pt = self.partials;
        let mut out = Vec::new();
        let mut suu = SMatrix::<f64, K, K>::zeros();
        let mut suv = SMatrix::<f64, K, 6>::zeros();
        let mut svv = M6::zeros();
        let (mut sur, mut svr) = (SVector::<f64, K>::zeros(), SVector::<f64, 6>::zeros());
        let mut squ = DMatrix::<f64>::zeros(n_free, K);
        let mut sqv = DMatrix::<f64>::zeros(n_free, 6);
        for i in (self.cands.first[j]..n).rev() {
            if self.cands.seg_of[i] == j && self.cands.contains(i) {
                if let Some(m) = pt.phi[i].lu().solve(&pt.g[j][i]) {
                    let ctc = suu - suv * m - (suv * m).transpose() + m.transpose() * svv * m;
                    let ctr = sur - m.transpose() * svr;
                    let qtc = &squ - &sqv * DMatrix::from_column_slice(6, K, m.as_slice());
                    let qtc_t_qr = qtc.tr_mul(&qr_vec);
                    let a = ctr - SVector::<f64, K>::from_fn(|r, _| qtc_t_qr[r]);
                    let qq = qtc.tr_mul(&qtc);
                    let b = ctc - SMatrix::<f64, K, K>::from_fn(|r, c| qq[(r, c)]);
                    // The new columns must stand clear of the old ones: B is a
                    // difference of near-equal numbers where they almost lie in the
                    // span of J (a switch in air too thin to tell the segments
                    // apart), and its rounding noise would read as a huge Δχ².
                    let diag: f64 = (0..K).map(|c| b[(c, c)]).product();
                    let clear = (0..K).all(|c| b[(c, c)] > 1e-6 * ctc[(c, c)])
                        && b.determinant() > 1e-6 * diag;
                    if let Some(binv) = b.try_inverse().filter(|_| clear) {
                        let dchi2 = (a.transpose() * binv * a)[0].clamp(0.0, chi2);
                        let s2 = (chi2 - dchi2).max(f64::MIN_POSITIVE) / self.d;
                        // The lift part: the decrease beyond a step of ln CD alone
                        // (a_u² / B_uu), K − 1 dof; or the whole step, K dof.
                        let (f, m) = if self.lift_to_drag_test {
                            let du = (a[1] * a[1] / b[(1, 1)]).clamp(0.0, dchi2);
                            let m = (K - 1) as f64;
                            ((dchi2 - du) / m / s2, m)
                        } else {
                            (dchi2 / K as f64 / s2, K as f64)
                        };
                        let delta = -(binv * a);
                        let p1 = f_tail(m, f, self.d);
                        let w = &qr_vec + &qtc * DVector::from_column_slice(delta.as_slice());
                        let mut delta_aero = [0.0; 3];
                        delta_aero[..K].copy_from_slice(delta.as_slice());
                        out.push((
                            ScanResult {
                                t_s: self.obs[i].t_s,
                                obs_index: i,
                                segment: j,
                                delta_chi2: dchi2,
                                f_ratio: f,
                                p_single: p1,
                                p_family: (p1 * candidates as f64).min(1.0),
                                candidates,
                                delta_aero,
                            },
                            w,
                        ));
                    }
                }
            }
            // Add row i to the suffix sums.
            let u = &pt.u[j][i];
            let v = &pt.v[i];
            let mut ri = SVector::<f64, MAX_ROWS>::zeros();
            for a in 0..m_rows {
                ri[a] = self.r[m_rows * i + a];
            }
            suu += u.transpose() * u;
            suv += u.transpose() * v;
            svv += v.transpose() * v;
            sur += u.transpose() * ri;
            svr += v.transpose() * ri;
            let qi = self.q.rows(m_rows * i, m_rows);
            let ud = DMatrix::from_fn(m_rows, K, |a, b| u[(a, b)]);
            let vd = DMatrix::from_fn(m_rows, 6, |a, b| v[(a, b)]);
            squ += qi.tr_mul(&ud);
            sqv += qi.tr_mul(&vd);
        }
        out
    }
}

/// The candidates best first, each at least `2 min_side` observations from every
/// better one, at most five.
fn local_maxima<T>(mut all: Vec<(ScanResult, T)>, min_side: usize) -> Vec<(ScanResult, T)> {
    all.sort_by(|a, b| b.0.f_ratio.total_cmp(&a.0.f_ratio));
    let mut picked: Vec<(ScanResult, T)> = Vec::new();
    for c in all {
        if picked
            .iter()
            .all(|p| p.0.obs_index.abs_diff(c.0.obs_index) >= 2 * min_side)
        {
            picked.push(c);
            if picked.len() == 5 {
                break;
            }
        }
    }
    picked
}
