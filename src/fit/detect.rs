//! The fit and the maneuver detection, end to end.
//!
//! 1. Start from the track alone (`guess`): the state from the first points, the
//!    aerodynamics from a coarse scan over the first window; one segment.
//! 2. Fit over a growing window of the track (the first 150 s or 20 points, then
//!    ×1.35 each time, then all of it), warm-started from the previous window: the
//!    model is never linearized far from data it has already been fitted to.
//! 3. After each fit, scan for a new switch (`scan`); if the family-wise false-alarm
//!    bound is below `false_alarm`, split the segment there, refit every free driver
//!    jointly, and scan again; otherwise grow the window.
//! 4. On the whole track: covariance from the Jacobian at the solution, scaled by
//!    the reduced chi-square.

use std::cell::RefCell;
use std::sync::Arc;

use argmin::core::observers::{Observe, ObserverMode};
use argmin::core::{Executor, State, TerminationReason, KV};
use nalgebra::{DMatrix, DVector};

use super::editing::{self, EditedPoint};
use super::evaluate::{
    measurement_rows, position_sigma, residual_km, weighted_rows, FitModel, JacobianMethod,
    ModelRun, Sigma, MAX_ROWS,
};
use super::guess;
use super::lm::{IterationRecord, LeastSquares, LevenbergMarquardt, LmState};
use super::params::{bounds, scale, Column, ModelParams};
use super::scan::{f2_tail, scan, ScanResult};
use crate::error::{Error, InputError};
use crate::integrate::Settings;
use crate::model::{Earth, HeadingRate, Vehicle};
use crate::track::{Observation, Track};

/// Watches a fit as it runs (progress bars, logs). Every method has a no-op default.
pub trait FitObserver: Send + Sync {
    /// A least-squares run starts on the first `points` of `total` observations.
    fn window(&self, _end_s: f64, _points: usize, _total: usize) {}
    /// One least-squares iteration ended.
    fn iteration(&self, _record: &IterationRecord) {}
    /// A maneuver was proposed at `t_s` (it still has to pass its refit).
    fn candidate(&self, _t_s: f64) {}
}

/// Forwards argmin's per-iteration calls to a [`FitObserver`].
struct ArgminObserver(Arc<dyn FitObserver>);

impl Observe<LmState> for ArgminObserver {
    fn observe_iter(&mut self, state: &LmState, _kv: &KV) -> Result<(), argmin::core::Error> {
        self.0.iteration(&IterationRecord {
            iter: state.get_iter(),
            cost: state.get_cost(),
            lambda: f64::NAN,
            step_inf: f64::NAN,
            trials: 0,
            x: Vec::new(),
        });
        Ok(())
    }
}

/// One least-squares iteration of a fit, for logs.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct SolverLogEntry {
    /// Which least-squares run (0, 1, ...).
    pub run: usize,
    /// End of the track window it fitted (s).
    pub window_end_s: f64,
    /// Iteration within the run.
    pub iteration: u64,
    /// Cost ½ χ².
    pub cost: f64,
    /// Damping.
    pub lambda: f64,
    /// Largest step component (normalized units).
    pub step_inf: f64,
    /// Free driver values after the iteration.
    pub drivers: Vec<(String, f64)>,
}

/// A driver held at a value instead of fitted.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Fixed {
    /// Initial-state component (index into v, gamma, psi, h, lat, lon; SI-ish units
    /// of the state: km/s, rad, km).
    State(usize, f64),
    /// CL of every segment.
    Cl(f64),
    /// CD of every segment.
    Cd(f64),
}

/// Where the measurement sigmas came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum SigmaSource {
    /// Per-point columns of the track file.
    File,
    /// `--sigma-km`.
    CommandLine,
    /// Neither: a common sigma estimated from the residuals.
    Estimated,
}

/// How to fit.
#[derive(Clone, Debug)]
pub struct FitOptions {
    /// Mass per area m/S that fixes the scale of CL and CD (kg/m²).
    pub mass_per_area_kg_m2: f64,
    /// Common sigma on every axis, overriding the file (km).
    pub sigma_km: Option<f64>,
    /// Most maneuvers to detect.
    pub max_maneuvers: usize,
    /// Family-wise false-alarm probability of each detection scan.
    pub false_alarm: f64,
    /// Heading-rate convention of the model.
    pub heading: HeadingRate,
    /// The planet the model flies over (radius, gravity, atmosphere, rotation).
    pub earth: Earth,
    /// Drivers held fixed.
    pub fixed: Vec<Fixed>,
    /// Known switch times (s), held fixed.
    pub known_switches_s: Vec<f64>,
    /// Integrator settings.
    pub settings: Settings,
    /// Iteration limit of each least-squares run.
    pub max_iterations: u64,
    /// How the Jacobian is computed.
    pub jacobian: JacobianMethod,
    /// Observations required between a candidate switch and its neighbours.
    pub min_side_points: usize,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            mass_per_area_kg_m2: crate::model::constants::THESIS_MASS_PER_AREA_KG_M2,
            sigma_km: None,
            max_maneuvers: 6,
            false_alarm: 1e-3,
            heading: HeadingRate::Correct,
            earth: Earth::default(),
            fixed: Vec::new(),
            known_switches_s: Vec::new(),
            settings: Settings::default(),
            max_iterations: 60,
            jacobian: JacobianMethod::Variational,
            min_side_points: 5,
        }
    }
}

/// A detected switch: the scan that found it, and the test its refit passed.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Detection {
    /// The scan's best candidate (linearized).
    pub scan: ScanResult,
    /// End of the window it was found in (s).
    pub window_end_s: f64,
    /// χ² decrease of the joint refit with the new switch.
    pub delta_chi2: f64,
    /// F ratio of the refit, (Δχ²/2) / (χ²/d).
    pub f_ratio: f64,
    /// Bonferroni bound on the false-alarm probability, from the refit.
    pub p_family: f64,
    /// Wald F ratio of the (CL, CD) change across the switch in the final fit.
    pub final_f_ratio: f64,
    /// Its Bonferroni bound on the false-alarm probability.
    pub final_p_family: f64,
}

/// The outcome of a fit.
#[derive(Clone, Debug)]
pub struct FitResult {
    /// Fitted parameters.
    pub params: ModelParams,
    /// Free columns.
    pub free: Vec<usize>,
    /// Per switch, the detection that added it (None for a known switch).
    pub detections: Vec<Option<Detection>>,
    /// The last scan on the whole track (the one that said "no more"), if any.
    pub final_scan: Option<ScanResult>,
    /// Whether the last least-squares run converged.
    pub converged: bool,
    /// argmin's termination reason of the last run.
    pub termination: String,
    /// Covariance of the free columns (physical units), scaled by the reduced χ².
    pub covariance: DMatrix<f64>,
    /// Rank of the Jacobian (less than the free count: some drivers unobservable).
    pub jacobian_rank: usize,
    /// Free columns the data do not determine (a share of the Jacobian's null
    /// space): their sigma, and that of anything depending on them, is infinite.
    pub unobservable: Vec<usize>,
    /// χ² with the sigmas used.
    pub chi2: f64,
    /// Degrees of freedom.
    pub dof: usize,
    /// Where the sigmas came from.
    pub sigma_source: SigmaSource,
    /// The common sigma estimated from the residuals when none was given (km).
    pub sigma_estimate_km: Option<f64>,
    /// Residuals observed − model, north/east/up (km), one per observation.
    pub residuals_km: Vec<[f64; 3]>,
    /// Residuals (observed − model) divided by their sigmas: north, east, up, 0 for
    /// a position; range, azimuth, elevation, range rate (0 if not measured) for
    /// radar.
    pub normalized: Vec<[f64; MAX_ROWS]>,
    /// Least-squares iterations, all runs together.
    pub iterations: u64,
    /// Model evaluations (trial points) of the least-squares runs.
    pub model_evaluations: u64,
    /// Integrations, including the guess and the scans' evaluations.
    pub integrations: usize,
    /// Right-hand-side evaluations of all integrations.
    pub rhs_evaluations: usize,
    /// Iterations of the last run.
    pub history: Vec<IterationRecord>,
    /// Every iteration of every least-squares run, with driver values.
    pub solver_log: Vec<SolverLogEntry>,
    /// Drivers a bound stopped.
    pub at_bound: Vec<String>,
    /// The fitted model on the whole track, with sensitivities.
    pub run: ModelRun,
    /// The models.
    pub earth: Earth,
    /// The vehicle.
    pub vehicle: Vehicle,
    /// Heading convention.
    pub heading: HeadingRate,
    /// UTC of t = 0 when the track gave UTC times.
    pub epoch_utc: Option<String>,
    /// Observations edited out of the fit as outliers.
    pub edited: Vec<EditedPoint>,
    /// What was measured, in words.
    pub measurements: String,
}

impl FitResult {
    /// The fitted flight as a nine-state trajectory (s, n, e from zero at the first
    /// track time) over the span of the track, for output and plots.
    pub fn trajectory(
        &self,
        settings: &Settings,
    ) -> Result<crate::trajectory::Trajectory, crate::integrate::IntegrateError> {
        self.fly(&self.params, settings, self.run.t_end(), false)
    }

    /// Flies the drivers `p` (these fitted ones, or a perturbation of them) with the
    /// fit's models as a nine-state trajectory from `p.t0_s` to `end_t_s` or, if
    /// `stop_at_ground`, the ground.
    pub fn fly(
        &self,
        p: &ModelParams,
        settings: &Settings,
        end_t_s: f64,
        stop_at_ground: bool,
    ) -> Result<crate::trajectory::Trajectory, crate::integrate::IntegrateError> {
        let y0 = crate::model::state::from_core(&p.x0);
        let schedule = crate::model::Schedule {
            segments: p
                .aero
                .iter()
                .map(|&[cl, cd]| crate::model::Aero {
                    cl,
                    cd,
                    bank_rad: 0.0,
                })
                .collect(),
            switch_times_s: p.switches_s.clone(),
        };
        crate::propagate::Propagator {
            earth: self.earth,
            vehicle: self.vehicle,
            heading_rate: self.heading,
            settings: *settings,
        }
        .fly(p.t0_s, &y0, &schedule, end_t_s, stop_at_ground)
    }

    /// `edited[i]`: whether observation i was edited out as an outlier.
    pub fn edited_mask(&self, n: usize) -> Vec<bool> {
        let mut m = vec![false; n];
        for e in &self.edited {
            if e.index < n {
                m[e.index] = true;
            }
        }
        m
    }

    /// Reduced χ².
    pub fn chi2_reduced(&self) -> f64 {
        self.chi2 / self.dof.max(1) as f64
    }

    /// 1-sigma of column `c` (0 if fixed, infinite if not observable).
    pub fn sigma_of(&self, c: usize) -> f64 {
        if self.unobservable.contains(&c) {
            return f64::INFINITY;
        }
        self.free
            .iter()
            .position(|&f| f == c)
            .map_or(0.0, |k| self.covariance[(k, k)].max(0.0).sqrt())
    }

    /// Covariance between columns `a` and `b` (0 if either is fixed).
    pub fn cov(&self, a: usize, b: usize) -> f64 {
        match (
            self.free.iter().position(|&f| f == a),
            self.free.iter().position(|&f| f == b),
        ) {
            (Some(i), Some(j)) => self.covariance[(i, j)],
            _ => 0.0,
        }
    }

    /// 1-sigma of a function of the columns `cols`, given its gradient `grad`.
    pub fn sigma_of_function(&self, cols: &[usize], grad: &[f64]) -> f64 {
        if cols
            .iter()
            .zip(grad)
            .any(|(c, &g)| g != 0.0 && self.unobservable.contains(c))
        {
            return f64::INFINITY;
        }
        let mut v = 0.0;
        for (i, &a) in cols.iter().enumerate() {
            for (j, &b) in cols.iter().enumerate() {
                v += grad[i] * grad[j] * self.cov(a, b);
            }
        }
        v.max(0.0).sqrt()
    }
}

/// "positions" or "radar range, azimuth, elevation [and range rate] from N sites".
fn describe_measurements(track: &Track) -> String {
    if !track.is_radar() {
        return "positions (latitude, longitude, altitude)".into();
    }
    let mut sites: Vec<[f64; 3]> = Vec::new();
    for p in &track.points {
        if let Some(r) = &p.radar {
            let s = [r.site.lat_rad, r.site.lon_rad, r.site.alt_km];
            if !sites.contains(&s) {
                sites.push(s);
            }
        }
    }
    format!(
        "radar range, azimuth, elevation{} from {} site(s)",
        if track.has_range_rate() {
            " and range rate"
        } else {
            ""
        },
        sites.len()
    )
}

/// With REENTRY_DEBUG set, which points are edited out of a window.
fn debug_edits(n_w: usize, edited: &[bool]) {
    if std::env::var_os("REENTRY_DEBUG").is_some() {
        let idx: Vec<usize> = (0..edited.len()).filter(|&i| edited[i]).collect();
        eprintln!("  window {n_w}: {} edited {:?}", idx.len(), idx);
    }
}

fn free_columns(p: &ModelParams, opts: &FitOptions) -> Vec<usize> {
    let known: Vec<f64> = opts.known_switches_s.clone();
    (0..p.n_columns())
        .filter(|&c| match p.column(c) {
            Column::State(i) => !opts
                .fixed
                .iter()
                .any(|f| matches!(f, Fixed::State(k, _) if *k == i)),
            Column::Cl(_) => !opts.fixed.iter().any(|f| matches!(f, Fixed::Cl(_))),
            Column::Cd(_) => !opts.fixed.iter().any(|f| matches!(f, Fixed::Cd(_))),
            Column::Switch(k) => !known.contains(&p.switches_s[k]),
        })
        .collect()
}

fn apply_fixed(p: &mut ModelParams, opts: &FitOptions) {
    for f in &opts.fixed {
        match *f {
            Fixed::State(i, v) => p.x0[i] = v,
            Fixed::Cl(v) => p.aero.iter_mut().for_each(|a| a[0] = v),
            Fixed::Cd(v) => p.aero.iter_mut().for_each(|a| a[1] = v),
        }
    }
}

/// The least-squares problem over one window, in normalized units around `base`.
struct WindowProblem<'a> {
    model: &'a FitModel,
    obs: &'a [Observation],
    sigma: &'a [Sigma],
    base: ModelParams,
    free: Vec<usize>,
    scales: Vec<f64>,
    lo: DVector<f64>,
    hi: DVector<f64>,
    t_end_s: f64,
    /// The last evaluation with sensitivities: the accepted point's run, which the
    /// scan and the covariance need, is then not integrated a second time.
    last: RefCell<Option<Evaluated>>,
}

/// A point, its run and its whitened residuals and Jacobian.
type Evaluated = (DVector<f64>, ModelRun, DVector<f64>, DMatrix<f64>);

impl WindowProblem<'_> {
    fn params(&self, x: &DVector<f64>) -> ModelParams {
        let mut p = self.base.clone();
        for (k, &c) in self.free.iter().enumerate() {
            p.set(c, self.base.get(c) + self.scales[k] * x[k]);
        }
        p
    }
}

impl LeastSquares for WindowProblem<'_> {
    fn evaluate(
        &self,
        x: &DVector<f64>,
        jacobian: bool,
    ) -> Result<(DVector<f64>, Option<DMatrix<f64>>), argmin::core::Error> {
        let p = self.params(x);
        let run = self.model.integrate(&p, self.t_end_s, jacobian)?;
        let (r, j) = self
            .model
            .residuals(&run, self.obs, self.sigma, &self.free, &self.scales);
        if let Some(jm) = &j {
            *self.last.borrow_mut() = Some((x.clone(), run, r.clone(), jm.clone()));
        }
        Ok((r, j))
    }

    fn bounds(&self) -> (DVector<f64>, DVector<f64>) {
        (self.lo.clone(), self.hi.clone())
    }
}

/// One least-squares run on a window.
struct WindowFit {
    params: ModelParams,
    free: Vec<usize>,
    scales: Vec<f64>,
    converged: bool,
    termination: String,
    iterations: u64,
    evaluations: u64,
    history: Vec<IterationRecord>,
    at_bound: Vec<String>,
    run: ModelRun,
    r: DVector<f64>,
    jac: DMatrix<f64>,
    /// Residual rows that carry weight (`weighted_rows`): the rows the degrees of
    /// freedom and χ² per row count, without edited points' zero rows.
    rows: usize,
}

#[allow(clippy::too_many_arguments)]
fn fit_window(
    model: &FitModel,
    obs: &[Observation],
    sigma: &[Sigma],
    p0: &ModelParams,
    opts: &FitOptions,
    min_gap_s: f64,
    observer: Option<&Arc<dyn FitObserver>>,
    hold_switches_s: &[f64],
) -> Result<WindowFit, Error> {
    let t_end_s = obs.last().expect("a window has points").t_s;
    let mut free = free_columns(p0, opts);
    free.retain(|&c| !(matches!(p0.column(c), Column::Switch(k) if hold_switches_s.contains(&p0.switches_s[k]))));
    let scales: Vec<f64> = free.iter().map(|&c| scale(p0, c)).collect();
    let (mut lo, mut hi) = (DVector::zeros(free.len()), DVector::zeros(free.len()));
    for (k, &c) in free.iter().enumerate() {
        let (a, b) = bounds(p0, c, t_end_s, min_gap_s);
        lo[k] = (a - p0.get(c)) / scales[k];
        hi[k] = (b - p0.get(c)) / scales[k];
    }
    let problem = WindowProblem {
        model,
        obs,
        sigma,
        base: p0.clone(),
        free: free.clone(),
        scales: scales.clone(),
        lo,
        hi,
        t_end_s,
        last: RefCell::new(None),
    };
    let mut exec = Executor::new(problem, LevenbergMarquardt::default())
        .configure(|s| {
            s.param(DVector::zeros(free.len()))
                .max_iters(opts.max_iterations)
        })
        .timer(false);
    if let Some(o) = observer {
        exec = exec.add_observer(ArgminObserver(o.clone()), ObserverMode::Always);
    }
    let res = exec
        .run()
        .map_err(|e| Error::Fit(format!("least squares failed: {e}")))?;
    let reason = res.state.get_termination_reason().cloned();
    let converged = reason == Some(TerminationReason::SolverConverged);
    let termination = reason.map_or("unknown".into(), |r| r.text().to_string());
    let x = res
        .state
        .get_best_param()
        .or(res.state.get_param())
        .cloned()
        .unwrap_or_else(|| DVector::zeros(free.len()));
    let evaluations = res
        .problem
        .counts
        .get("evaluate_with_jacobian")
        .copied()
        .unwrap_or(0);
    let problem = res.problem.problem.as_ref().expect("problem returned");
    let params = problem.params(&x);
    let at_bound = res
        .solver
        .at_bound
        .iter()
        .zip(&free)
        .filter(|(b, _)| **b)
        .map(|(_, &c)| params.name(c))
        .collect();
    if let Ok(mut log) = model.solver_log.lock() {
        let run_index = log.last().map_or(0, |e: &SolverLogEntry| e.run + 1);
        for rec in &res.solver.history {
            let p = problem.params(&DVector::from_column_slice(&rec.x));
            log.push(SolverLogEntry {
                run: run_index,
                window_end_s: t_end_s,
                iteration: rec.iter,
                cost: rec.cost,
                lambda: rec.lambda,
                step_inf: rec.step_inf,
                drivers: free.iter().map(|&c| (p.name(c), p.get(c))).collect(),
            });
        }
    }
    let (run, r, jac) = match problem.last.borrow_mut().take() {
        Some((xl, run, r, jac)) if xl == x => (run, r, Some(jac)),
        _ => {
            let run = model
                .integrate(&params, t_end_s, true)
                .map_err(|e| Error::Fit(format!("the fitted model cannot be integrated: {e}")))?;
            let (r, jac) = model.residuals(&run, obs, sigma, &free, &scales);
            (run, r, jac)
        }
    };
    Ok(WindowFit {
        params,
        free,
        scales,
        converged,
        termination,
        iterations: res.state.get_iter(),
        evaluations,
        history: res.solver.history.clone(),
        at_bound,
        run,
        r,
        jac: jac.expect("run has sensitivities"),
        rows: weighted_rows(sigma, model.rows()).max(1),
    })
}

/// Wald's test of switch `k` of a fit: is the change of the free ones of
/// (CL, CD) across it significant? Returns the F ratio and its Bonferroni bound over
/// `candidates`.
fn wald_switch_test(fit: &WindowFit, k: usize, candidates: usize) -> (f64, f64) {
    let p = &fit.params;
    let pairs = [
        (p.col_cl(k), p.col_cl(k + 1)),
        (p.col_cd(k), p.col_cd(k + 1)),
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
    let d = (fit.rows as f64 - fit.free.len() as f64).max(1.0);
    let s2 = fit.r.norm_squared() / d;
    let jtj = fit.jac.tr_mul(&fit.jac);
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
    // F(m, d) tail: closed form for m = 2; for m = 1 the F(2, d) form is an upper
    // bound (conservative).
    (f, (f2_tail(f, d) * candidates as f64).min(1.0))
}

fn debug_window(n_w: usize, wobs: &[Observation], fit: &WindowFit) {
    if std::env::var_os("REENTRY_DEBUG").is_some() {
        eprintln!(
            "window {n_w} ({:.0} s): {} its, {}, chi2/rows {:.3}, switches {:?}",
            wobs[n_w - 1].t_s,
            fit.iterations,
            fit.termination,
            fit.r.norm_squared() / fit.rows as f64,
            fit.params.switches_s
        );
    }
}

/// Observation counts at which the growing windows end.
fn window_ends(obs: &[Observation]) -> Vec<usize> {
    let t0 = obs[0].t_s;
    let t_last = obs[obs.len() - 1].t_s;
    let first = 150.0_f64.max(obs.get(19).map_or(0.0, |o| o.t_s - t0));
    let mut ends = Vec::new();
    let mut w = first;
    while t0 + w < t_last {
        let n = obs.partition_point(|o| o.t_s <= t0 + w);
        if ends.last() != Some(&n) && n > 0 {
            ends.push(n);
        }
        w *= 1.35;
    }
    if ends.last() != Some(&obs.len()) {
        ends.push(obs.len());
    }
    ends
}

fn median_spacing_s(obs: &[Observation]) -> f64 {
    let mut d: Vec<f64> = obs.windows(2).map(|w| w[1].t_s - w[0].t_s).collect();
    if d.is_empty() {
        return 1.0;
    }
    d.sort_by(f64::total_cmp);
    d[d.len() / 2]
}

/// Fits `track`: the vehicle, its L/D schedule and its switch times, detecting the
/// maneuvers. Errors are bad input (too few points) or a fit that cannot start.
pub fn fit_track(track: &Track, opts: &FitOptions) -> Result<FitResult, Error> {
    fit_track_observed(track, opts, None)
}

/// [`fit_track`], reporting progress to `observer`.
pub fn fit_track_observed(
    track: &Track,
    opts: &FitOptions,
    observer: Option<Arc<dyn FitObserver>>,
) -> Result<FitResult, Error> {
    let obs = &track.points;
    let (base_sigma, sigma_source): (Vec<Sigma>, SigmaSource) =
        match (opts.sigma_km, track.has_sigmas()) {
            // A radar measurement always carries its own sigmas (the reader requires them).
            (Some(s), _) => (
                obs.iter()
                    .map(|o| o.radar.map_or(position_sigma(s, s), |m| m.sigma))
                    .collect(),
                SigmaSource::CommandLine,
            ),
            (None, true) => (
                obs.iter()
                    .map(|o| match o.radar {
                        Some(m) => m.sigma,
                        None => {
                            position_sigma(o.sigma_h_km.unwrap_or(1.0), o.sigma_v_km.unwrap_or(1.0))
                        }
                    })
                    .collect(),
                SigmaSource::File,
            ),
            (None, false) => (
                vec![position_sigma(1.0, 1.0); obs.len()],
                SigmaSource::Estimated,
            ),
        };
    let model = FitModel {
        earth: opts.earth,
        vehicle: Vehicle {
            mass_per_area_kg_m2: opts.mass_per_area_kg_m2,
            ..Vehicle::default()
        },
        heading: opts.heading,
        settings: opts.settings,
        jacobian: opts.jacobian,
        with_range_rate: track.has_range_rate(),
        ..FitModel::default()
    };
    // The weights in force: the base sigmas with edited outliers removed.
    let mut edited = vec![false; obs.len()];
    // The score each point's edit was last decided on.
    let mut decided_score = vec![0.0; obs.len()];
    let mut sigma = base_sigma.clone();
    let t0 = obs[0].t_s;
    let mut p = ModelParams {
        t0_s: t0,
        x0: guess::initial_state(obs, model.earth.radius_km),
        aero: vec![[0.5, 1.0]],
        switches_s: Vec::new(),
    };
    let n_free0 = free_columns(&p, opts).len() + 3 * opts.known_switches_s.len();
    if obs.len() < n_free0 || weighted_rows(&sigma, model.rows()) <= n_free0 + 2 {
        return Err(InputError::file(
            &track.source,
            format!(
                "{} points are fewer than the {} free parameters of the fit (at least {} needed)",
                obs.len(),
                n_free0,
                n_free0.max(n_free0 / 3 + 2)
            ),
        )
        .into());
    }
    let ends = window_ends(obs);
    apply_fixed(&mut p, opts);
    p.aero[0] = guess::aero_by_scan(&model, t0, p.x0, &obs[..ends[0]], &sigma[..ends[0]]);
    apply_fixed(&mut p, opts);
    let mut detections: Vec<Option<Detection>> = Vec::new();
    for &ts in &opts.known_switches_s {
        if ts > t0 && ts < obs[obs.len() - 1].t_s {
            let after = p.aero[p.segment_at(ts)];
            let k = p.split(ts, after);
            detections.insert(k, None);
        }
    }
    let min_gap_s = 2.0 * median_spacing_s(obs);
    let mut iterations = 0;
    let mut evaluations = 0;
    let mut last: Option<WindowFit> = None;
    let mut final_scan = None;
    for &n_w in &ends {
        let wobs = &obs[..n_w];
        let mut wsig_owned = sigma[..n_w].to_vec();
        // Known switches beyond the window wait for it to reach them.
        let mut wp = p.clone();
        while wp
            .switches_s
            .last()
            .is_some_and(|&s| s >= wobs[n_w - 1].t_s - min_gap_s)
        {
            wp.switches_s.pop();
            wp.aero.pop();
        }
        let hidden = p.switches_s.len() - wp.switches_s.len();
        // Phase 1 holds the switches found so far, so that a maneuver in the new
        // data cannot drag an old switch to itself; phase 2 frees them all.
        let mut fit: Option<WindowFit> = None;
        // The free fit without a phase-1 candidate, when one was computed: phase 2
        // starts from it.
        let mut free_alt: Option<WindowFit> = None;
        let prev_chi2_row = last.as_ref().map(|f| f.r.norm_squared() / f.rows as f64);
        for phase in [1, 2] {
            let hold: Vec<f64> = if phase == 1 {
                wp.switches_s.clone()
            } else {
                Vec::new()
            };
            if phase == 1 && hold.is_empty() {
                continue;
            }
            if let Some(o) = &observer {
                o.window(wobs[n_w - 1].t_s, n_w, obs.len());
            }
            let mut current = match (phase, free_alt.take()) {
                (2, Some(f)) => f,
                _ => {
                    let start = fit.take().map_or(wp.clone(), |f| f.params);
                    let f = fit_window(
                        &model,
                        wobs,
                        &wsig_owned,
                        &start,
                        opts,
                        min_gap_s,
                        observer.as_ref(),
                        &hold,
                    )?;
                    iterations += f.iterations;
                    evaluations += f.evaluations;
                    f
                }
            };
            // Robust editing, before anything looks at the residuals: outliers out
            // (and points a better fit explains back in), then refit, until stable.
            for _ in 0..4 {
                let sc = editing::scores(&model, &current.run, wobs, &base_sigma[..n_w]);
                decided_score[..n_w].copy_from_slice(&sc);
                if editing::update(&sc, &mut edited[..n_w]) == 0 {
                    break;
                }
                sigma = editing::effective_sigma(&base_sigma, &edited);
                wsig_owned = sigma[..n_w].to_vec();
                debug_edits(n_w, &edited[..n_w]);
                current = fit_window(
                    &model,
                    wobs,
                    &wsig_owned,
                    &current.params,
                    opts,
                    min_gap_s,
                    observer.as_ref(),
                    &hold,
                )?;
                iterations += current.iterations;
                evaluations += current.evaluations;
            }
            let wsig = &wsig_owned[..];
            // Phase 1 scans only where the new data do not follow the old switches:
            // a χ² per row over 1.5 times the last window's (a new maneuver that a
            // free refit would bend the old switches to). Otherwise phase 2 does.
            let scan_here = phase == 2
                || prev_chi2_row.is_some_and(|prev| {
                    current.r.norm_squared() / current.rows as f64 > 1.5 * prev
                });
            loop {
                debug_window(n_w, wobs, &current);
                let detected = detections.iter().filter(|d| d.is_some()).count();
                let candidates = if detected < opts.max_maneuvers && scan_here {
                    scan(
                        &model,
                        &current.run,
                        &current.params,
                        wobs,
                        wsig,
                        &current.r,
                        &current.jac,
                        opts.min_side_points,
                    )
                } else {
                    Vec::new()
                };
                // Try the best candidates in turn: split the segment there, refit
                // with the new switch held (the smooth part of the problem), then
                // with it free. The refit's own χ² decrease must pass the same test,
                // or the candidate is withdrawn.
                let mut chi2_old = current.r.norm_squared();
                let mut accepted = None;
                let mut best_rejected: Option<ScanResult> = candidates.first().copied();
                for s in candidates
                    .iter()
                    .filter(|s| s.p_family < opts.false_alarm)
                    .take(2)
                {
                    if let Some(o) = &observer {
                        o.candidate(s.t_s);
                    }
                    // With old switches held, a misfit may only be an old switch
                    // not yet at its place: the candidate must also beat the fit
                    // in which they are free.
                    if !hold.is_empty() && free_alt.is_none() {
                        let f = fit_window(
                            &model,
                            wobs,
                            wsig,
                            &current.params,
                            opts,
                            min_gap_s,
                            observer.as_ref(),
                            &[],
                        )?;
                        iterations += f.iterations;
                        evaluations += f.evaluations;
                        chi2_old = chi2_old.min(f.r.norm_squared());
                        if std::env::var_os("REENTRY_DEBUG").is_some() {
                            eprintln!(
                                "  free alternative: {} its, chi2/rows {:.3}",
                                f.iterations,
                                f.r.norm_squared() / f.rows as f64
                            );
                        }
                        free_alt = Some(f);
                    }
                    // Skip, without refitting, a candidate whose predicted χ² does not
                    // beat the free alternative by the test's margin.
                    if let Some(alt) = &free_alt {
                        let predicted = current.r.norm_squared() - s.delta_chi2;
                        let d = (alt.rows as f64 - alt.free.len() as f64 - 2.0).max(1.0);
                        let f = 0.5 * (alt.r.norm_squared() - predicted)
                            / (predicted.max(f64::MIN_POSITIVE) / d);
                        if (f2_tail(f.max(0.0), d) * s.candidates as f64).min(1.0)
                            >= opts.false_alarm
                        {
                            continue;
                        }
                    }
                    let mut trial = current.params.clone();
                    let [cl, cd] = trial.aero[s.segment];
                    let after = [cl + s.delta_aero[0], (cd + s.delta_aero[1]).max(0.05 * cd)];
                    let k = trial.split(s.t_s, after);
                    apply_fixed(&mut trial, opts);
                    let mut hold_new = hold.clone();
                    hold_new.push(s.t_s);
                    let held = fit_window(
                        &model,
                        wobs,
                        wsig,
                        &trial,
                        opts,
                        min_gap_s,
                        observer.as_ref(),
                        &hold_new,
                    )?;
                    let refit = fit_window(
                        &model,
                        wobs,
                        wsig,
                        &held.params,
                        opts,
                        min_gap_s,
                        observer.as_ref(),
                        &hold,
                    )?;
                    iterations += held.iterations + refit.iterations;
                    if std::env::var_os("REENTRY_DEBUG").is_some() {
                        eprintln!("  candidate {:.1} (F {:.1}): held {} its ({}), refit {} its ({}), chi2/rows {:.3} -> {:.3}", s.t_s, s.f_ratio, held.iterations, held.termination, refit.iterations, refit.termination, chi2_old / refit.rows as f64, refit.r.norm_squared() / refit.rows as f64);
                    }
                    evaluations += held.evaluations + refit.evaluations;
                    let chi2_new = refit.r.norm_squared();
                    let d = (refit.rows as f64 - refit.free.len() as f64).max(1.0);
                    let f = 0.5 * (chi2_old - chi2_new) / (chi2_new.max(f64::MIN_POSITIVE) / d);
                    let p_family = (f2_tail(f.max(0.0), d) * s.candidates as f64).min(1.0);
                    if p_family < opts.false_alarm {
                        accepted = Some((k, *s, refit, chi2_old - chi2_new, f, p_family));
                        break;
                    }
                    let tried = ScanResult {
                        f_ratio: f,
                        p_family,
                        ..*s
                    };
                    if best_rejected
                        .is_none_or(|b| b.p_family < opts.false_alarm || tried.f_ratio > b.f_ratio)
                    {
                        best_rejected = Some(tried);
                    }
                }
                match accepted {
                    Some((k, s, refit, delta_chi2, f_ratio, p_family)) => {
                        free_alt = None;
                        detections.insert(
                            k,
                            Some(Detection {
                                scan: s,
                                window_end_s: wobs[n_w - 1].t_s,
                                delta_chi2,
                                f_ratio,
                                p_family,
                                final_f_ratio: f64::NAN,
                                final_p_family: f64::NAN,
                            }),
                        );
                        current = refit;
                    }
                    None => {
                        final_scan = best_rejected;
                        break;
                    }
                }
            }
            fit = Some(current);
        }
        let mut fit = fit.expect("phase 2 always runs");
        let wsig = &wsig_owned[..];
        // Backward elimination on the whole track: every detected switch must still
        // be significant in the final model, all drivers free. The test is Wald's on
        // the change of (CL, CD) across the switch, F = ΔᵀCov⁻¹Δ / 2 against F(2, d)
        // with the same Bonferroni bound; a switch that fails is merged away and the
        // track refitted.
        let last_window = n_w == obs.len();
        if last_window {
            loop {
                let mut removed = false;
                for k in 0..fit.params.switches_s.len() {
                    let Some(det) = detections[k] else { continue };
                    let (f, p_family) = wald_switch_test(&fit, k, det.scan.candidates);
                    if let Some(dk) = detections[k].as_mut() {
                        dk.final_f_ratio = f;
                        dk.final_p_family = p_family;
                    }
                    if p_family >= opts.false_alarm {
                        // Wald's test linearizes; where it doubts (a short segment between
                        // close switches), the likelihood ratio of the refit without the
                        // switch decides.
                        let mut trial = fit.params.clone();
                        trial.merge(k, wobs[n_w - 1].t_s);
                        let without = fit_window(
                            &model,
                            wobs,
                            wsig,
                            &trial,
                            opts,
                            min_gap_s,
                            observer.as_ref(),
                            &[],
                        )?;
                        iterations += without.iterations;
                        evaluations += without.evaluations;
                        let chi2_with = fit.r.norm_squared();
                        let d = (fit.rows as f64 - fit.free.len() as f64).max(1.0);
                        let f_lr = 0.5 * (without.r.norm_squared() - chi2_with)
                            / (chi2_with.max(f64::MIN_POSITIVE) / d);
                        let p_lr =
                            (f2_tail(f_lr.max(0.0), d) * det.scan.candidates as f64).min(1.0);
                        if p_lr < opts.false_alarm {
                            if let Some(dk) = detections[k].as_mut() {
                                dk.final_f_ratio = f_lr;
                                dk.final_p_family = p_lr;
                            }
                            continue;
                        }
                        detections.remove(k);
                        fit = without;
                        removed = true;
                        break;
                    }
                }
                if !removed {
                    break;
                }
            }
        }
        wp = fit.params.clone();
        last = Some(fit);
        // Carry the window's solution, and the switches it did not reach yet.
        let tail = p.switches_s.len() - hidden;
        let mut next = wp;
        next.switches_s.extend_from_slice(&p.switches_s[tail..]);
        next.aero.extend_from_slice(&p.aero[tail + 1..]);
        p = next;
    }
    let fit = last.expect("at least one window");
    let n = obs.len();
    let dof = weighted_rows(&sigma, model.rows()).saturating_sub(fit.free.len());
    let chi2 = fit.r.norm_squared();
    let s2 = chi2 / dof.max(1) as f64;
    // Covariance: (JᵀJ)⁻¹ in normalized units (pseudo-inverse if rank-deficient),
    // scaled back to physical units and by the reduced χ².
    let jtj = fit.jac.tr_mul(&fit.jac);
    let svd = jtj.clone().svd(true, true);
    let tol = 1e-12 * svd.singular_values.max();
    let rank = svd.singular_values.iter().filter(|&&s| s > tol).count();
    // Drivers with a share in the null space of JᵀJ: the data do not determine them,
    // and the pseudo-inverse's small variance for them would be a false precision.
    let unobservable: Vec<usize> = match &svd.v_t {
        Some(vt) => (0..fit.free.len())
            .filter(|&k| {
                let share: f64 = (0..vt.nrows())
                    .filter(|&j| svd.singular_values[j] <= tol)
                    .map(|j| vt[(j, k)].powi(2))
                    .sum();
                share > 1e-3
            })
            .map(|k| fit.free[k])
            .collect(),
        None => Vec::new(),
    };
    let inv = svd
        .pseudo_inverse(tol)
        .unwrap_or_else(|_| DMatrix::zeros(jtj.nrows(), jtj.ncols()));
    let sc = DMatrix::from_diagonal(&DVector::from_vec(fit.scales.clone()));
    let covariance = &sc * inv * &sc * s2;
    let mut residuals_km = Vec::with_capacity(n);
    let mut normalized = Vec::with_capacity(n);
    let scale_est = if sigma_source == SigmaSource::Estimated {
        s2.sqrt()
    } else {
        1.0
    };
    // Position residuals observed − model (north, east, up; for a radar point, of
    // the position its measurement implies), and the normalized residuals
    // (observed − model)/sigma of the first three measured rows: north, east, up or
    // range, azimuth, elevation; an edited point's with its own sigma.
    let mut buf = vec![0.0; fit.run.dim()];
    let mut hint = 0;
    for (i, o) in obs.iter().enumerate() {
        fit.run.eval(o.t_s, &mut hint, &mut buf);
        let (res, _) = residual_km(o, &buf, model.earth.radius_km);
        residuals_km.push([-res[0], -res[1], -res[2]]);
        let rows = measurement_rows(o, &buf, model.earth.radius_km);
        normalized.push(std::array::from_fn(|a| {
            let s = base_sigma[i][a];
            if s.is_finite() {
                -rows.res[a] / (s * scale_est)
            } else {
                0.0
            }
        }));
    }
    Ok(FitResult {
        params: fit.params,
        free: fit.free,
        detections,
        final_scan,
        converged: fit.converged,
        termination: fit.termination,
        covariance,
        jacobian_rank: rank,
        unobservable,
        // With the sigma estimated from these residuals, χ² is dof by construction.
        chi2: if sigma_source == SigmaSource::Estimated {
            chi2 / s2
        } else {
            chi2
        },
        dof,
        sigma_source,
        sigma_estimate_km: (sigma_source == SigmaSource::Estimated).then(|| s2.sqrt()),
        residuals_km,
        normalized,
        iterations,
        model_evaluations: evaluations,
        integrations: model
            .integrations
            .load(std::sync::atomic::Ordering::Relaxed),
        rhs_evaluations: model
            .rhs_evaluations
            .load(std::sync::atomic::Ordering::Relaxed),
        history: fit.history,
        solver_log: model
            .solver_log
            .lock()
            .map(|l| l.clone())
            .unwrap_or_default(),
        at_bound: fit.at_bound,
        run: fit.run,
        earth: model.earth,
        vehicle: model.vehicle,
        heading: model.heading,
        epoch_utc: track.epoch_utc.clone(),
        edited: decided_score
            .iter()
            .enumerate()
            .filter(|&(i, _)| edited[i])
            .map(|(i, &score)| EditedPoint {
                index: i,
                t_s: obs[i].t_s,
                line: obs[i].line,
                score,
            })
            .collect(),
        measurements: describe_measurements(track),
    })
}
