//! Levenberg–Marquardt (a trust-region Gauss–Newton) as an argmin [`Solver`].
//!
//! argmin drives the loop, counts evaluations, records the termination reason and
//! calls observers; this file is only the step. argmin's own `GaussNewtonLS` inverts
//! JᵀJ outright (it fails where a parameter is barely observable, as CL and CD are in
//! the thin air of a track's first minutes) and its `TrustRegion` never terminates on
//! its own; the damped step below handles both, and never clamps silently: a bound
//! that stops a step is recorded in [`LevenbergMarquardt::at_bound`].

use argmin::core::{
    Error, IterState, Problem, Solver, State, TerminationReason, TerminationStatus, KV,
};
use nalgebra::{DMatrix, DVector};

/// What the solver needs of a problem: residuals r(x) alone (a trial point), the
/// normal equations at a point it accepts, and bounds on x.
///
/// The solver never holds the Jacobian itself: of J it needs only JᵀJ and Jᵀr,
/// which a problem may assemble block by block without ever storing J (the fit's
/// tracks have tens of thousands of rows, `FitModel::normal_equations`), and a trial
/// that the cost rejects needs no partials at all.
pub trait LeastSquares {
    /// r(x). An `Err` (e.g. an integration that failed) rejects the trial point.
    fn residuals(&self, x: &DVector<f64>) -> Result<DVector<f64>, Error>;
    /// r(x) with JᵀJ and Jᵀr at x, J = ∂r/∂x.
    fn normal_equations(&self, x: &DVector<f64>) -> Result<NormalEquations, Error>;
    /// Lower and upper bounds of each component.
    fn bounds(&self) -> (DVector<f64>, DVector<f64>);
}

/// The residuals at a point and the normal equations of their Jacobian J there.
#[derive(Clone, Debug)]
pub struct NormalEquations {
    /// r(x).
    pub r: DVector<f64>,
    /// JᵀJ.
    pub jtj: DMatrix<f64>,
    /// Jᵀr (the gradient of ½ rᵀr).
    pub g: DVector<f64>,
}

impl NormalEquations {
    /// Those of an explicit Jacobian `j` at residuals `r`.
    pub fn of(r: DVector<f64>, j: &DMatrix<f64>) -> Self {
        NormalEquations {
            jtj: gram(j),
            g: j.tr_mul(&r),
            r,
        }
    }
}

/// The iteration state the solver runs on (its Jacobian slot unused: the solver
/// keeps the normal equations instead).
pub type LmState = IterState<DVector<f64>, DVector<f64>, DMatrix<f64>, (), DVector<f64>, f64>;

/// One iteration, for logs.
#[derive(Clone, Debug, PartialEq)]
pub struct IterationRecord {
    /// Iteration number (0 for the start).
    pub iter: u64,
    /// Cost ½ rᵀr after the iteration.
    pub cost: f64,
    /// Damping in force.
    pub lambda: f64,
    /// Largest component of the accepted step (normalized units).
    pub step_inf: f64,
    /// Trial evaluations this iteration took.
    pub trials: usize,
    /// The parameters after the iteration (normalized units).
    pub x: Vec<f64>,
}

/// Levenberg–Marquardt with Nielsen's damping update and Marquardt's diagonal
/// scaling (floored, so that unobservable directions are damped too).
#[derive(Clone, Debug)]
pub struct LevenbergMarquardt {
    lambda: f64,
    nu: f64,
    /// Converged when the full Gauss–Newton step would lower the cost by less than
    /// this fraction of it: the linear model has nothing left to give.
    pub cost_tol: f64,
    /// Converged also when that decrease is below this, absolutely (½χ² units: a
    /// solution within sqrt(2 · this) standard deviations of the minimum): for runs
    /// that need no more (0 for none).
    pub decrease_tol: f64,
    converged: bool,
    stuck: bool,
    /// Stop after [`MISFIT_ITERATIONS`] iterations while the cost is above this:
    /// the model plainly lacks something (a maneuver not found yet) that no
    /// refinement of its drivers will give, and the caller looks for it instead.
    pub misfit_cost: Option<f64>,
    misfit: bool,
    /// JᵀJ and Jᵀr at the current point, computed when it was accepted.
    normal: Option<(DMatrix<f64>, DVector<f64>)>,
    /// Trial points evaluated (residuals alone) and points accepted (the normal
    /// equations), the start included.
    pub evaluations: (usize, usize),
    /// Components that a bound stopped during the run.
    pub at_bound: Vec<bool>,
    /// History.
    pub history: Vec<IterationRecord>,
}

impl Default for LevenbergMarquardt {
    fn default() -> Self {
        LevenbergMarquardt {
            lambda: 0.0,
            nu: 2.0,
            cost_tol: 1e-7,
            decrease_tol: 0.0,
            converged: false,
            stuck: false,
            misfit_cost: None,
            misfit: false,
            normal: None,
            evaluations: (0, 0),
            at_bound: Vec::new(),
            history: Vec::new(),
        }
    }
}

const MAX_TRIALS: usize = 25;

/// Iterations a run whose cost stays above `misfit_cost` is given.
pub const MISFIT_ITERATIONS: u64 = 8;

/// JᵀJ of a tall Jacobian through a transposed copy and the blocked matrix product
/// (matrixmultiply's kernels), several times faster than `tr_mul`'s dot products
/// on the thousands of rows of a track. (The fit's own normal equations are
/// `FitModel::normal_equations`, the same product without the copy.)
pub fn gram(j: &DMatrix<f64>) -> DMatrix<f64> {
    let jt = j.transpose();
    &jt * j
}

/// Components held by a bound: at it, with the descent direction −g pointing out.
fn active_set(
    x: &DVector<f64>,
    g: &DVector<f64>,
    lo: &DVector<f64>,
    hi: &DVector<f64>,
) -> Vec<bool> {
    (0..x.len())
        .map(|i| {
            let tol = 1e-12 * (1.0 + x[i].abs());
            (x[i] <= lo[i] + tol && g[i] > 0.0) || (x[i] >= hi[i] - tol && g[i] < 0.0)
        })
        .collect()
}

/// Restricts a square matrix and a vector to the components not in `active`.
fn reduce(
    a: &DMatrix<f64>,
    b: &DVector<f64>,
    active: &[bool],
) -> (DMatrix<f64>, DVector<f64>, Vec<usize>) {
    let keep: Vec<usize> = (0..b.len()).filter(|&i| !active[i]).collect();
    let ar = DMatrix::from_fn(keep.len(), keep.len(), |i, j| a[(keep[i], keep[j])]);
    let br = DVector::from_fn(keep.len(), |i, _| b[keep[i]]);
    (ar, br, keep)
}

/// The decrease of ½ rᵀr that the undamped Gauss–Newton step over the components no
/// bound holds promises, ½ gᵀ (JᵀJ)⁻¹ g with g = Jᵀr (regularized where JᵀJ is
/// singular).
fn gauss_newton_decrease(jtj: &DMatrix<f64>, g: &DVector<f64>, active: &[bool]) -> f64 {
    let (mut jtj, g, _) = reduce(jtj, g, active);
    if g.is_empty() {
        return 0.0;
    }
    let floor = 1e-12 * jtj.diagonal().max().max(f64::MIN_POSITIVE);
    for i in 0..jtj.nrows() {
        jtj[(i, i)] += floor;
    }
    match jtj.cholesky() {
        Some(c) => 0.5 * g.dot(&c.solve(&g)),
        None => f64::INFINITY,
    }
}

impl<O: LeastSquares> Solver<O, LmState> for LevenbergMarquardt {
    fn name(&self) -> &str {
        "Levenberg-Marquardt"
    }

    fn init(
        &mut self,
        problem: &mut Problem<O>,
        state: LmState,
    ) -> Result<(LmState, Option<KV>), Error> {
        let x = state
            .get_param()
            .cloned()
            .ok_or_else(|| Error::msg("Levenberg-Marquardt needs an initial parameter vector"))?;
        let NormalEquations { r, jtj, g } =
            problem.problem("normal_equations", |p| p.normal_equations(&x))?;
        self.evaluations = (0, 1);
        self.lambda = 1e-3;
        self.at_bound = vec![false; x.len()];
        let cost = 0.5 * r.norm_squared();
        // A cost that is not finite at the start (residuals that overflow: absurd
        // sigmas or measurements) cannot be lowered by any step: every trial would
        // be rejected, 25 integrations per iteration, for nothing.
        if !(cost.is_finite() && jtj.iter().chain(g.iter()).all(|v| v.is_finite())) {
            return Err(Error::msg(format!(
                "the cost at the starting point is not finite ({cost}): residuals or partials overflow (sigmas far too small, or measurements no flight can make)"
            )));
        }
        let (lo, hi) = problem.problem("bounds", |p| Ok(p.bounds()))?;
        let active = active_set(&x, &g, &lo, &hi);
        self.converged = gauss_newton_decrease(&jtj, &g, &active)
            <= (self.cost_tol * cost).max(self.decrease_tol);
        self.normal = Some((jtj, g));
        self.history.push(IterationRecord {
            iter: 0,
            cost,
            lambda: self.lambda,
            step_inf: 0.0,
            trials: 1,
            x: x.as_slice().to_vec(),
        });
        Ok((state.param(x).cost(cost).residuals(r), None))
    }

    fn next_iter(
        &mut self,
        problem: &mut Problem<O>,
        mut state: LmState,
    ) -> Result<(LmState, Option<KV>), Error> {
        let x = state
            .take_param()
            .ok_or_else(|| Error::msg("no parameter in state"))?;
        let r = state
            .take_residuals()
            .ok_or_else(|| Error::msg("no residuals in state"))?;
        let cost = state.get_cost();
        // JᵀJ and Jᵀr at x: computed when x was accepted.
        let (jtj, g) = self
            .normal
            .take()
            .ok_or_else(|| Error::msg("no normal equations at the current point"))?;
        let (lo, hi) = problem.problem("bounds", |p| Ok(p.bounds()))?;
        // Projected step: components a bound holds do not move; the others solve the
        // damped normal equations among themselves.
        let active = active_set(&x, &g, &lo, &hi);
        let (jtj_r, g_r, keep) = reduce(&jtj, &g, &active);
        let floor = 1e-9 * jtj_r.diagonal().max().max(1e-300);
        for trial in 1..=MAX_TRIALS {
            let mut a = jtj_r.clone();
            for i in 0..a.nrows() {
                a[(i, i)] += self.lambda * jtj_r[(i, i)].max(floor);
            }
            let Some(chol) = a.cholesky() else {
                self.lambda *= self.nu;
                self.nu *= 2.0;
                continue;
            };
            let step_r = -chol.solve(&g_r);
            let mut xn = x.clone();
            for (k, &i) in keep.iter().enumerate() {
                xn[i] += step_r[k];
            }
            for i in 0..xn.len() {
                if xn[i] < lo[i] || xn[i] > hi[i] {
                    xn[i] = xn[i].clamp(lo[i], hi[i]);
                    self.at_bound[i] = true;
                }
            }
            let step = &xn - &x;
            let predicted = -(step.dot(&g) + 0.5 * step.dot(&(&jtj * &step)));
            // The trial's residuals alone: its partials are wanted only if the
            // cost accepts it (a rejected trial costs the state's integration,
            // not the sensitivities').
            self.evaluations.0 += 1;
            let trial_r = problem.problem("residuals", |p| p.residuals(&xn));
            let cost_n = match trial_r {
                Ok(rn) if rn.iter().all(|v| v.is_finite()) => 0.5 * rn.norm_squared(),
                _ => f64::INFINITY,
            };
            let rho = (cost - cost_n) / predicted.max(f64::MIN_POSITIVE);
            let accepted = cost_n < cost && rho > 1e-4;
            let normal = accepted
                .then(|| {
                    self.evaluations.1 += 1;
                    problem.problem("normal_equations", |p| p.normal_equations(&xn))
                })
                .and_then(Result::ok)
                .filter(|n| n.jtj.iter().chain(n.g.iter()).all(|v| v.is_finite()));
            if let Some(NormalEquations {
                r: rn,
                jtj: jtj_n,
                g: g_n,
            }) = normal
            {
                self.lambda *= (1.0 - (2.0 * rho - 1.0).powi(3)).max(1.0 / 3.0);
                self.nu = 2.0;
                let step_inf = step.amax();
                let active_n = active_set(&xn, &g_n, &lo, &hi);
                self.converged = gauss_newton_decrease(&jtj_n, &g_n, &active_n)
                    <= (self.cost_tol * cost_n).max(self.decrease_tol);
                self.normal = Some((jtj_n, g_n));
                log::debug!("    lm {}: cost {cost_n:.6e} (rho {rho:.3}, lambda {:.2e}, trials {trial}, step {:.3e})", state.get_iter() + 1, self.lambda, step.amax());
                self.history.push(IterationRecord {
                    iter: state.get_iter() + 1,
                    cost: cost_n,
                    lambda: self.lambda,
                    step_inf,
                    trials: trial,
                    x: xn.as_slice().to_vec(),
                });
                return Ok((state.param(xn).cost(cost_n).residuals(rn), None));
            }
            self.lambda *= self.nu;
            self.nu *= 2.0;
        }
        // No step lowers the cost: converged if the linear model promises nothing
        // worth having either (the minimum, to the integrator's resolution).
        if gauss_newton_decrease(&jtj, &g, &active) <= 1e3 * self.cost_tol * cost.max(1.0) {
            self.converged = true;
        } else {
            self.stuck = true;
        }
        self.history.push(IterationRecord {
            iter: state.get_iter() + 1,
            cost,
            lambda: self.lambda,
            step_inf: 0.0,
            trials: MAX_TRIALS,
            x: x.as_slice().to_vec(),
        });
        self.normal = Some((jtj, g));
        Ok((state.param(x).cost(cost).residuals(r), None))
    }

    fn terminate(&mut self, state: &LmState) -> TerminationStatus {
        if !self.converged
            && state.get_iter() >= MISFIT_ITERATIONS
            && self.misfit_cost.is_some_and(|m| state.get_cost() > m)
        {
            self.misfit = true;
        }
        if self.converged {
            TerminationStatus::Terminated(TerminationReason::SolverConverged)
        } else if self.stuck {
            TerminationStatus::Terminated(TerminationReason::SolverExit(
                "no step lowers the cost (damping exhausted)".into(),
            ))
        } else if self.misfit {
            TerminationStatus::Terminated(TerminationReason::SolverExit(
                "misfit: the model lacks something its drivers cannot give".into(),
            ))
        } else {
            TerminationStatus::NotTerminated
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use argmin::core::Executor;

    /// Rosenbrock as least squares: r = (10 (y - x²), 1 - x).
    struct Rosen;
    impl LeastSquares for Rosen {
        fn residuals(&self, x: &DVector<f64>) -> Result<DVector<f64>, Error> {
            Ok(DVector::from_vec(vec![
                10.0 * (x[1] - x[0] * x[0]),
                1.0 - x[0],
            ]))
        }
        fn normal_equations(&self, x: &DVector<f64>) -> Result<NormalEquations, Error> {
            let j = DMatrix::from_row_slice(2, 2, &[-20.0 * x[0], 10.0, -1.0, 0.0]);
            Ok(NormalEquations::of(self.residuals(x)?, &j))
        }
        fn bounds(&self) -> (DVector<f64>, DVector<f64>) {
            (
                DVector::from_element(2, -10.0),
                DVector::from_element(2, 10.0),
            )
        }
    }

    #[test]
    fn gram_is_the_transpose_product() {
        let j = DMatrix::from_fn(37, 9, |i, k| {
            ((i * 7 + k * 3) % 11) as f64 - 5.0 + 0.1 * k as f64
        });
        let d = gram(&j) - j.transpose() * &j;
        assert!(d.amax() < 1e-12, "{d}");
    }

    #[test]
    fn solves_rosenbrock_from_afar() {
        let res = Executor::new(Rosen, LevenbergMarquardt::default())
            .configure(|s| s.param(DVector::from_vec(vec![-1.2, 1.0])).max_iters(200))
            .run()
            .unwrap();
        let x = res.state.get_best_param().unwrap();
        assert!(
            (x[0] - 1.0).abs() < 1e-6 && (x[1] - 1.0).abs() < 1e-6,
            "{x}"
        );
        assert_eq!(
            res.state.get_termination_reason(),
            Some(&TerminationReason::SolverConverged)
        );
    }
}
