//! One least-squares run: the fit of the drivers to the first observations of a
//! track (a *window*), by Levenberg–Marquardt under argmin's `Executor`, in the
//! drivers' normalized units (docs/model.md, "Levenberg–Marquardt").

use std::cell::RefCell;
use std::sync::Arc;

use argmin::core::observers::ObserverMode;
use argmin::core::{Executor, State, TerminationReason};
use nalgebra::{DMatrix, DVector};

use super::evaluate::{FitModel, ModelRun, Sigma};
use super::lm::{IterationRecord, LeastSquares, LevenbergMarquardt, NormalEquations};
use super::observer::{ArgminObserver, FitObserver, SolverLogEntry};
use super::options::{FitOptions, Fixed};
use super::params::{bounds, scale, Column, ModelParams};
use crate::error::Error;
use crate::track::Observation;

/// What every least-squares run of one fit shares: the model, the options, the
/// switch spacing and the observer.
pub(crate) struct Solver<'a> {
    /// The model with its work counters.
    pub model: FitModel,
    /// The options.
    pub opts: &'a FitOptions,
    /// Least spacing of switch times from each other and the window's ends (s).
    pub min_gap_s: f64,
    /// Who watches.
    pub observer: Option<Arc<dyn FitObserver>>,
}

/// What a least-squares run holds beyond the fixed drivers, and when it may stop
/// early.
#[derive(Clone, Copy, Debug, Default)]
pub(crate) struct RunOptions<'h> {
    /// Switch times held where they are.
    pub hold_switches_s: &'h [f64],
    /// Hold the density and Mach corrections where they are.
    pub hold_corrections: bool,
    /// Whether the run fits a window short of the whole track.
    pub window: bool,
    /// χ² per weighted row above which, after a few iterations, the run stops: a
    /// misfit that refining the drivers will not cure.
    pub misfit_chi2_per_row: Option<f64>,
    /// Converged as soon as the Gauss–Newton step would lower ½χ² by less than this
    /// (beside the relative tolerance): a window that more data will refit needs
    /// no more.
    pub decrease_tol: f64,
}

/// One least-squares run on a window.
#[derive(Clone)]
pub(crate) struct WindowFit {
    /// The drivers at the solution.
    pub params: ModelParams,
    /// Free columns.
    pub free: Vec<usize>,
    /// Their scales (one normalized unit).
    pub scales: Vec<f64>,
    /// Whether the run converged.
    pub converged: bool,
    /// argmin's termination reason.
    pub termination: String,
    /// Iterations.
    pub iterations: u64,
    /// Model runs: the trial points (residuals alone) and the points accepted
    /// (with their sensitivities), the start among them.
    pub evaluations: u64,
    /// The run's iterations.
    pub history: Vec<IterationRecord>,
    /// The run's iterations for the log (its `run` index set by the caller).
    pub log: Vec<SolverLogEntry>,
    /// Drivers a bound stopped.
    pub at_bound: Vec<String>,
    /// The model at the solution, with sensitivities to every column.
    pub run: ModelRun,
    /// Whitened residuals at the solution.
    pub r: DVector<f64>,
    /// Whitened Jacobian of the free columns (normalized units).
    pub jac: DMatrix<f64>,
    /// Residual rows that carry weight (`weighted_rows`): the rows the degrees of
    /// freedom and χ² per row count, without edited points' zero rows.
    pub rows: usize,
    /// The last rows of `r` and `jac` that are the prior's pseudo-observations.
    pub prior_rows: usize,
}

impl<'h> RunOptions<'h> {
    /// Everything free but the switches at `hold`.
    pub fn holding(hold: &'h [f64]) -> Self {
        RunOptions {
            hold_switches_s: hold,
            ..RunOptions::default()
        }
    }
}

impl WindowFit {
    /// Whether the run stopped early on a gross misfit (`RunOptions::misfit_chi2_per_row`).
    pub fn stopped_on_misfit(&self) -> bool {
        self.termination.starts_with("misfit")
    }

    /// χ² at the solution.
    pub fn chi2(&self) -> f64 {
        self.r.norm_squared()
    }

    /// χ² per weighted row.
    pub fn chi2_per_row(&self) -> f64 {
        self.chi2() / self.rows as f64
    }

    /// Degrees of freedom of the window: weighted rows less free drivers (at least 1).
    pub fn dof(&self) -> f64 {
        (self.rows as f64 - self.free.len() as f64).max(1.0)
    }
}

/// The columns of `p` that the fit moves: all but the drivers `opts` fixes and the
/// known switches.
pub(crate) fn free_columns(p: &ModelParams, opts: &FitOptions) -> Vec<usize> {
    let fixed = |pred: &dyn Fn(&Fixed) -> bool| opts.fixed.iter().any(pred);
    (0..p.n_columns())
        .filter(|&c| match p.column(c) {
            Column::State(i) => !fixed(&|f| matches!(f, Fixed::State(k, _) if *k == i)),
            Column::LiftToDrag(_) | Column::LateralLiftToDrag(_) => {
                !fixed(&|f| matches!(f, Fixed::LiftToDrag(_)))
            }
            Column::LnCd(_) => !fixed(&|f| matches!(f, Fixed::Cd(_))),
            Column::Switch(k) => !opts.known_switches_s.contains(&p.switches_s()[k]),
            Column::Density(_) | Column::MachCd(_) | Column::MachLd(_) => true,
            Column::RollTime => opts.roll_rate == super::options::RollRate::Free,
        })
        .collect()
}

/// Sets the drivers `opts` fixes to their values.
pub(crate) fn apply_fixed(p: &mut ModelParams, opts: &FitOptions) {
    for f in &opts.fixed {
        match *f {
            Fixed::State(i, v) => p.x0[i] = v,
            // The lift in the vertical plane (a held L/D is the zero-bank fit's:
            // `FitOptions::validate` refuses it with the bank fitted).
            Fixed::LiftToDrag(v) => p.schedule.segments.iter_mut().for_each(|a| {
                a.cl = v * a.cd;
                a.bank_rad = 0.0;
            }),
            Fixed::Cd(v) => p.schedule.segments.iter_mut().for_each(|a| {
                a.cl *= v / a.cd;
                a.cd = v;
            }),
        }
    }
}

/// A point the solver accepted: x, its run, its whitened residuals and Jᵀ.
type Accepted = (DVector<f64>, ModelRun, DVector<f64>, DMatrix<f64>);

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
    /// The last point accepted, its run with sensitivities, residuals and Jᵀ: the
    /// solution's, which the scan and the covariance need, then made only once.
    last: RefCell<Option<Accepted>>,
}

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
    fn residuals(&self, x: &DVector<f64>) -> Result<DVector<f64>, argmin::core::Error> {
        let p = self.params(x);
        let run = self.model.integrate(&p, self.t_end_s, false)?;
        let (r, _) = self
            .model
            .residuals_with_prior(&run, &p, self.obs, self.sigma, &[], &[]);
        Ok(r)
    }

    fn normal_equations(&self, x: &DVector<f64>) -> Result<NormalEquations, argmin::core::Error> {
        let p = self.params(x);
        let run = self.model.integrate(&p, self.t_end_s, true)?;
        let (normal, jt) =
            self.model
                .normal_equations(&run, &p, self.obs, self.sigma, &self.free, &self.scales);
        *self.last.borrow_mut() = Some((x.clone(), run, normal.r.clone(), jt));
        Ok(normal)
    }

    fn bounds(&self) -> (DVector<f64>, DVector<f64>) {
        (self.lo.clone(), self.hi.clone())
    }
}

impl Solver<'_> {
    /// The model at `p` over `obs`, without iterating: one integration with
    /// sensitivities, its whitened residuals and the Jacobian of the drivers a run
    /// would free (a stopped fit's solution, `Detector::stopped`).
    pub fn evaluate(
        &self,
        obs: &[Observation],
        sigma: &[Sigma],
        p: &ModelParams,
    ) -> Result<WindowFit, Error> {
        self.evaluate_columns(obs, sigma, p, free_columns(p, self.opts))
    }

    /// [`Solver::evaluate`] with the columns a whole-track run would free from
    /// `p` (`window_free_columns`): the linear model a run would start from (the
    /// drift screen, `Detector::drift_screen`).
    pub fn linearize(
        &self,
        obs: &[Observation],
        sigma: &[Sigma],
        p: &ModelParams,
    ) -> Result<WindowFit, Error> {
        let free = self.window_free_columns(obs, p, &RunOptions::default());
        self.evaluate_columns(obs, sigma, p, free)
    }

    /// The model at `p` over `obs` with the Jacobian of the columns `free`.
    fn evaluate_columns(
        &self,
        obs: &[Observation],
        sigma: &[Sigma],
        p: &ModelParams,
        free: Vec<usize>,
    ) -> Result<WindowFit, Error> {
        let t_end_s = obs.last().expect("a window has points").t_s;
        let scales: Vec<f64> = free.iter().map(|&c| scale(p, c)).collect();
        let run = self
            .model
            .integrate(p, t_end_s, true)
            .map_err(|e| Error::Fit(format!("the model cannot be integrated: {e}")))?;
        let (r, jac) = self
            .model
            .residuals_with_prior(&run, p, obs, sigma, &free, &scales);
        Ok(WindowFit {
            params: p.clone(),
            free,
            scales,
            converged: false,
            termination: "not iterated".into(),
            iterations: 0,
            evaluations: 1,
            history: Vec::new(),
            log: Vec::new(),
            at_bound: Vec::new(),
            run,
            r,
            jac: jac.expect("run has sensitivities"),
            rows: self.model.weighted_rows(sigma).max(1),
            prior_rows: self.model.prior_rows(),
        })
    }

    /// The air altitudes (km) the observations span, if they have any.
    fn reached_altitudes_km(&self, obs: &[Observation]) -> Option<(f64, f64)> {
        let earth = &self.model.propagator.earth;
        let (lo, hi) = obs
            .iter()
            .map(|o| {
                let (sl, cl) = o.lat_rad.sin_cos();
                earth.air_altitude_km(o.alt_km, sl, cl).0
            })
            .filter(|h| h.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), h| {
                (a.min(h), b.max(h))
            });
        (lo <= hi).then_some((lo, hi))
    }

    /// The columns a run on the window `obs` moves: [`free_columns`] less what
    /// `run` holds and the correction coefficients the window's flight has not
    /// reached.
    fn window_free_columns(
        &self,
        obs: &[Observation],
        p0: &ModelParams,
        run: &RunOptions<'_>,
    ) -> Vec<usize> {
        let model = &self.model;
        let mut free = free_columns(p0, self.opts);
        let reached = self.reached_altitudes_km(obs);
        let grid = &p0.density;
        let reached_mach = (!p0.mach.is_empty())
            .then(|| {
                super::mach_prior::track_ln_mach(obs, &model.propagator.earth, &p0.mach)
                    .into_iter()
                    .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), u| {
                        (a.min(u), b.max(u))
                    })
            })
            .filter(|(a, b)| a <= b);
        let mach_grid = &p0.mach.lift_to_drag;
        free.retain(|&c| match p0.column(c) {
            Column::Switch(k) => !run.hold_switches_s.contains(&p0.switches_s()[k]),
            // A coefficient whose B-spline the window's flight has not reached (its
            // support, ±2 knot spacings, more than a spacing away from the
            // altitudes observed) has no sensitivity yet: held at its value, its
            // column would be zero in the Jacobian. A later window frees it.
            Column::Density(m) => {
                !run.hold_corrections
                    && reached.is_none_or(|(lo, hi)| {
                        let h = grid.knot(m);
                        h + 3.0 * grid.dx > lo && h - 3.0 * grid.dx < hi
                    })
            }
            // The Mach correction's likewise, in ln(Mach), and held with the
            // density; but a window (not the whole track) frees only the knots
            // within half a spacing of the Mach numbers it has flown: one just
            // beyond its newest data would bend the drift there as a step of the
            // newest L/D would, and hide a maneuver at the window's end from the
            // scan. The anchor's knot is the gauge, always held (at zero).
            Column::MachCd(m) | Column::MachLd(m) => {
                let reach = if run.window { 0.5 } else { 3.0 } * mach_grid.dx;
                !run.hold_corrections
                    && m != p0.mach.anchor_knot()
                    && reached_mach.is_none_or(|(lo, hi)| {
                        let u = mach_grid.knot(m);
                        u + reach > lo && u - reach < hi
                    })
            }
            _ => true,
        });
        free
    }

    /// Fits the drivers of `p0` to `obs` weighted by `sigma`, every driver free but
    /// the fixed ones, the known switches and what `run` holds.
    pub fn solve(
        &self,
        obs: &[Observation],
        sigma: &[Sigma],
        p0: &ModelParams,
        run: RunOptions<'_>,
    ) -> Result<WindowFit, Error> {
        let model = &self.model;
        let t_end_s = obs.last().expect("a window has points").t_s;
        let free = self.window_free_columns(obs, p0, &run);
        let scales: Vec<f64> = free.iter().map(|&c| scale(p0, c)).collect();
        let (mut lo, mut hi) = (DVector::zeros(free.len()), DVector::zeros(free.len()));
        for (k, &c) in free.iter().enumerate() {
            let (a, b) = bounds(p0, c, t_end_s, self.min_gap_s);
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
        let rows = model.weighted_rows(sigma).max(1) as f64;
        let mut solver = LevenbergMarquardt::default();
        solver.misfit_cost = run.misfit_chi2_per_row.map(|c| 0.5 * c * rows);
        solver.decrease_tol = run.decrease_tol;
        let mut exec = Executor::new(problem, solver)
            .configure(|s| {
                s.param(DVector::zeros(free.len()))
                    .max_iters(self.opts.max_iterations)
            })
            .timer(false);
        if let Some(o) = &self.observer {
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
        let evaluations = (res.solver.evaluations.0 + res.solver.evaluations.1) as u64;
        let problem = res.problem.problem.as_ref().expect("problem returned");
        let params = problem.params(&x);
        let at_bound = res
            .solver
            .at_bound
            .iter()
            .zip(&free)
            .filter(|(b, _)| **b)
            // The roll time at its lower bound is the step model, not a stall.
            .filter(|(_, &c)| params.column(c) != Column::RollTime)
            .map(|(_, &c)| params.name(c))
            .collect();
        let log = res
            .solver
            .history
            .iter()
            .map(|rec| {
                let p = problem.params(&DVector::from_column_slice(&rec.x));
                SolverLogEntry {
                    run: 0,
                    window_end_s: t_end_s,
                    iteration: rec.iter,
                    cost: rec.cost,
                    lambda: rec.lambda,
                    step_inf: rec.step_inf,
                    drivers: free.iter().map(|&c| (p.name(c), p.get(c))).collect(),
                }
            })
            .collect();
        // The solution's Jacobian itself (the solver needed only its normal
        // equations): the scan, the covariance and the rank read it.
        let (run, r, jac) = match problem.last.borrow_mut().take() {
            Some((xl, run, r, jt)) if xl == x => (run, r, Some(jt.transpose())),
            _ => {
                let run = model.integrate(&params, t_end_s, true).map_err(|e| {
                    Error::Fit(format!("the fitted model cannot be integrated: {e}"))
                })?;
                let (r, jac) =
                    model.residuals_with_prior(&run, &params, obs, sigma, &free, &scales);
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
            log,
            at_bound,
            run,
            r,
            jac: jac.expect("run has sensitivities"),
            rows: model.weighted_rows(sigma).max(1),
            prior_rows: model.prior_rows(),
        })
    }
}
