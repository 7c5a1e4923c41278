//! The outcome of a fit: the drivers and their covariance, the detections, how the
//! least squares went, the residuals and the work done. The report serializes these
//! types (or thin views of them); it does not copy them.

use nalgebra::DMatrix;
use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// NaN: the value of a number an earlier log did not write.
fn nan() -> f64 {
    f64::NAN
}

use super::editing::EditedPoint;
use super::evaluate::{ModelRun, MAX_ROWS};
use super::lm::IterationRecord;
use super::observer::SolverLogEntry;
use super::options::SigmaSource;
use super::params::ModelParams;
use super::scan::ScanResult;
use crate::integrate::IntegrateError;
use crate::propagate::Propagator;
use crate::trajectory::Trajectory;

/// A detected switch: the scan that proposed it, the refit that accepted it and the
/// final test it passed on the whole track (the report's `maneuvers[].statistic`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Detection {
    /// F ratio of the refit with the switch against the fit without it.
    #[serde(deserialize_with = "crate::messages::number_or_null")]
    #[schemars(with = "crate::messages::Nullable<f64>")]
    pub f_ratio: f64,
    /// χ² decrease of that refit.
    #[serde(deserialize_with = "crate::messages::number_or_null")]
    #[schemars(with = "crate::messages::Nullable<f64>")]
    pub delta_chi2: f64,
    /// Bonferroni bound on the probability of a false alarm this large.
    #[serde(deserialize_with = "crate::messages::number_or_null")]
    #[schemars(with = "crate::messages::Nullable<f64>")]
    pub p_false_alarm: f64,
    /// Candidate times scanned.
    pub candidates: usize,
    /// F ratio of the L/D change across the switch in that refit (Wald, F(1, d)),
    /// the test that tells a maneuver from the air when the density correction is
    /// fitted (NaN when it is not).
    #[serde(default = "nan", deserialize_with = "crate::messages::number_or_null")]
    #[schemars(with = "Option<f64>")]
    pub lift_to_drag_f_ratio: f64,
    /// Its Bonferroni bound on the false-alarm probability.
    #[serde(default = "nan", deserialize_with = "crate::messages::number_or_null")]
    #[schemars(with = "Option<f64>")]
    pub lift_to_drag_p_false_alarm: f64,
    /// F ratio of the change of L/D and drag together across the switch beyond
    /// what the air can do at a step (`fit::significance::wald_beyond_air_test`,
    /// W/m, m = 2, or 3 with the bank fitted): the other
    /// test that tells a maneuver from the air (NaN when the density correction is
    /// not fitted). The name is the drag step's, the test's first form.
    #[serde(default = "nan", deserialize_with = "crate::messages::number_or_null")]
    #[schemars(with = "Option<f64>")]
    pub drag_step_f_ratio: f64,
    /// Its Bonferroni bound on the false-alarm probability.
    #[serde(default = "nan", deserialize_with = "crate::messages::number_or_null")]
    #[schemars(with = "Option<f64>")]
    pub drag_step_p_false_alarm: f64,
    /// The linearized scan's F ratio at its best candidate.
    #[serde(deserialize_with = "crate::messages::number_or_null")]
    #[schemars(with = "crate::messages::Nullable<f64>")]
    pub scan_f_ratio: f64,
    /// The scan's best candidate time (s).
    pub scan_t_s: f64,
    /// End of the track window in which it was found (s).
    pub window_end_s: f64,
    /// F ratio of the switch in the final fit of the whole track: with the density
    /// correction, Wald's test of its L/D change; without, Wald's test of the
    /// change of L/D and CD, or the likelihood ratio of a refit without it where
    /// Wald's test doubts.
    #[serde(deserialize_with = "crate::messages::number_or_null")]
    #[schemars(with = "crate::messages::Nullable<f64>")]
    pub final_f_ratio: f64,
    /// Its Bonferroni bound on the false-alarm probability.
    #[serde(deserialize_with = "crate::messages::number_or_null")]
    #[schemars(with = "crate::messages::Nullable<f64>")]
    pub final_p_false_alarm: f64,
}

/// How the last least-squares run ended.
#[derive(Clone, Debug, PartialEq)]
pub struct Convergence {
    /// Whether it converged.
    pub converged: bool,
    /// argmin's termination reason.
    pub termination: String,
    /// Drivers a bound stopped.
    pub at_bound: Vec<String>,
    /// Its iterations.
    pub history: Vec<IterationRecord>,
}

/// The covariance of the free drivers.
#[derive(Clone, Debug, PartialEq)]
pub struct Covariance {
    /// Covariance of the free columns (physical units, in the order of
    /// `FitResult::free`), scaled by the reduced χ².
    pub matrix: DMatrix<f64>,
    /// Rank of the Jacobian (less than the free count: some drivers unobservable).
    pub jacobian_rank: usize,
    /// Free columns the data do not determine (a share of the Jacobian's null
    /// space): their sigma, and that of anything depending on them, is infinite.
    pub unobservable: Vec<usize>,
    /// The effective number of drivers the data determine: the Jacobian's rank
    /// less the leverage of the priors' pseudo-observations (the trace of the hat
    /// matrix over the observations' rows). A coefficient its prior holds counts
    /// nearly 0, one the data pin nearly 1 (`fit::mach_choice`).
    pub effective_parameters: f64,
}

/// How well the model fits: χ² and where the sigmas came from.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Goodness {
    /// χ² with the sigmas used.
    pub chi2: f64,
    /// Degrees of freedom: weighted residual rows less free drivers.
    pub dof: usize,
    /// Where the sigmas came from.
    pub sigma_source: SigmaSource,
    /// The common sigma estimated from the residuals when none was given (km).
    pub sigma_estimate_km: Option<f64>,
    /// χ² with the weights the fit used (`chi2` itself is dof when the sigma was
    /// estimated from these residuals): what two fits of one track with the same
    /// weights compare (`fit::mach_choice`).
    pub chi2_at_weights: f64,
    /// The priors' pseudo-observations' part of `chi2_at_weights` (0 without a
    /// correction): the Mach choice compares the observations' χ² alone, the
    /// priors' hold counted by the effective drivers instead
    /// (`Covariance::effective_parameters`).
    pub prior_chi2: f64,
}

impl Goodness {
    /// Reduced χ².
    pub fn chi2_reduced(&self) -> f64 {
        self.chi2 / self.dof.max(1) as f64
    }
}

/// The residuals of the fitted model, one entry per observation.
#[derive(Clone, Debug, PartialEq)]
pub struct Residuals {
    /// Observed − model, north/east/up (km); for a radar point, of the position its
    /// measurement implies.
    pub km: Vec<[f64; 3]>,
    /// Observed − model divided by the sigmas: north, east, up, 0 for a position;
    /// range, azimuth, elevation, range rate (0 if not measured) for radar.
    pub normalized: Vec<[f64; MAX_ROWS]>,
    /// Observations edited out of the fit as outliers.
    pub edited: Vec<EditedPoint>,
}

impl Residuals {
    /// `mask[i]`: whether observation i was edited out as an outlier.
    pub fn edited_mask(&self) -> Vec<bool> {
        let mut m = vec![false; self.km.len()];
        for e in &self.edited {
            if e.index < m.len() {
                m[e.index] = true;
            }
        }
        m
    }
}

/// The work a fit did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
pub struct Work {
    /// Least-squares iterations, all runs together.
    pub iterations: u64,
    /// Model runs of the least-squares runs: trial points (residuals alone) and
    /// accepted points (with sensitivities).
    pub model_evaluations: u64,
    /// Integrations, including the guess, the scans' evaluations and the trial
    /// points' integrations of the state alone.
    pub integrations: usize,
    /// Right-hand-side evaluations of all integrations.
    pub rhs_evaluations: usize,
}

/// The 1-sigma uncertainties of a segment's aerodynamics (the report's
/// `segments[].sigma`).
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SegmentSigmas {
    /// CL.
    pub cl: f64,
    /// CD.
    pub cd: f64,
    /// L/D (|L/D| with the bank fitted).
    pub lift_to_drag: f64,
    /// Ballistic coefficient (kg/m²).
    pub ballistic_coefficient_kg_m2: f64,
    /// Bank (deg): 0 when the bank is not fitted (held at zero).
    pub bank_deg: f64,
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
    /// Per switch, the profile-likelihood intervals of its time (fit::profile):
    /// None for a known switch, or when its refits failed; empty when the fit did
    /// not converge on the whole track.
    pub switch_profiles: Vec<Option<super::profile::SwitchProfile>>,
    /// The last scan on the whole track (the one that said "no more"), if any.
    pub final_scan: Option<ScanResult>,
    /// How the last least-squares run ended.
    pub convergence: Convergence,
    /// Covariance of the free drivers.
    pub covariance: Covariance,
    /// χ², degrees of freedom and sigmas.
    pub goodness: Goodness,
    /// The residuals and the edited points.
    pub residuals: Residuals,
    /// The work done.
    pub work: Work,
    /// Every iteration of every least-squares run, with driver values.
    pub solver_log: Vec<SolverLogEntry>,
    /// The fitted model on the whole track, with sensitivities.
    pub run: ModelRun,
    /// The models the track was fitted with, and the integrator settings (the base
    /// air: the fitted density correction is `params.density`).
    pub propagator: Propagator,
    /// The prior of the density correction, when it was fitted.
    pub density_prior: Option<super::density_prior::DensityPrior>,
    /// The prior of the Mach correction, if it was fitted.
    pub mach_prior: Option<super::mach_prior::MachPrior>,
    /// With `--mach-correction auto`: the two fits' comparison that chose this one.
    pub mach_choice: Option<super::mach_choice::MachChoice>,
    /// What `--bank auto` compared and chose (None with the bank given).
    pub bank_choice: Option<super::bank_choice::BankChoice>,
    /// UTC of t = 0 when the track gave UTC times.
    pub epoch_utc: Option<String>,
    /// What was measured, in words.
    pub measurements: String,
    /// The options of the fit, as given (the datum in force in `earth`).
    pub options: super::options::FitOptions,
    /// The track's source, as the report names it.
    pub track_file: String,
    /// What the analyst should know of the track beyond the fit (its datum and
    /// why, its reader's notes, a heading-rate warning): the report's notes after
    /// its own.
    pub notes: Vec<String>,
}

impl FitResult {
    /// Whether the last least-squares run converged.
    pub fn converged(&self) -> bool {
        self.convergence.converged
    }

    /// Reduced χ².
    pub fn chi2_reduced(&self) -> f64 {
        self.goodness.chi2_reduced()
    }

    /// The fitted flight as a nine-state trajectory (s, n, e from zero at the first
    /// track time) over the span of the track, for output and plots.
    pub fn trajectory(&self) -> Result<Trajectory, IntegrateError> {
        self.fly(&self.params, self.run.t_end(), false)
    }

    /// Flies the drivers `p` (these fitted ones, or a perturbation of them) with the
    /// fit's models as a nine-state trajectory from `p.t0_s` to `end_t_s` or, if
    /// `stop_at_ground`, the ground.
    pub fn fly(
        &self,
        p: &ModelParams,
        end_t_s: f64,
        stop_at_ground: bool,
    ) -> Result<Trajectory, IntegrateError> {
        let mut propagator = self.propagator.clone();
        propagator.earth.density_correction = p.density;
        propagator.vehicle.mach_correction = p.mach;
        let rolls: Vec<_> = p.rolls().into_iter().map(|(_, r)| r).collect();
        propagator.fly_with_rolls(
            p.t0_s,
            &p.initial_state(),
            &p.schedule,
            &rolls,
            end_t_s,
            stop_at_ground,
        )
    }

    /// The fitted six states every `step_s` from `t0_s` to `t1_s` (the last
    /// sample at `t1_s`), from the run's dense output.
    pub fn sample_states(
        &self,
        t0_s: f64,
        t1_s: f64,
        step_s: f64,
    ) -> Vec<(f64, [f64; crate::model::state::CORE_DIM])> {
        let n = (((t1_s - t0_s) / step_s).ceil() as usize).max(1);
        let mut hint = 0;
        (0..=n)
            .map(|i| {
                let t = (t0_s + i as f64 * step_s).min(t1_s);
                let mut x = [0.0; crate::model::state::CORE_DIM];
                self.run.eval_state(t, &mut hint, &mut x);
                (t, x)
            })
            .collect()
    }

    /// The fitted six states at `t_s` (inside the track) and their covariance,
    /// propagated from the free drivers' by the run's sensitivities:
    /// C(t) = S(t) C S(t)ᵀ with S(t) = ∂x(t)/∂(free drivers) (at the first track
    /// time S = [I 0]: the CL/CD and switch columns do not enter the first state).
    /// None without sensitivities (a run of the state alone); a covariance of NaN
    /// when a driver the state depends on is not determined by the data.
    pub fn state_covariance_at(
        &self,
        t_s: f64,
    ) -> Option<(crate::model::state::CoreState, nalgebra::Matrix6<f64>)> {
        use crate::model::state::CORE_DIM;
        if self.run.n_cols == 0 {
            return None;
        }
        let mut buf = vec![0.0; self.run.dim()];
        let mut hint = 0;
        self.run.eval(t_s, &mut hint, &mut buf);
        let mut x = [0.0; CORE_DIM];
        x.copy_from_slice(&buf[..CORE_DIM]);
        let n = self.free.len();
        let s = DMatrix::from_fn(CORE_DIM, n, |i, k| buf[CORE_DIM * (1 + self.free[k]) + i]);
        let unbounded = (0..n)
            .filter(|&k| s.column(k).norm() > 0.0)
            .any(|k| self.covariance.unobservable.contains(&self.free[k]));
        if unbounded {
            return Some((x, nalgebra::Matrix6::from_element(f64::NAN)));
        }
        let c = &s * &self.covariance.matrix * s.transpose();
        Some((x, nalgebra::Matrix6::from_fn(|i, k| c[(i, k)])))
    }

    /// 1-sigma of column `c` (0 if fixed, infinite if not observable).
    pub fn sigma_of(&self, c: usize) -> f64 {
        if self.covariance.unobservable.contains(&c) {
            return f64::INFINITY;
        }
        self.free
            .iter()
            .position(|&f| f == c)
            .map_or(0.0, |k| self.covariance.matrix[(k, k)].max(0.0).sqrt())
    }

    /// Covariance between columns `a` and `b` (0 if either is fixed).
    pub fn cov(&self, a: usize, b: usize) -> f64 {
        match (
            self.free.iter().position(|&f| f == a),
            self.free.iter().position(|&f| f == b),
        ) {
            (Some(i), Some(j)) => self.covariance.matrix[(i, j)],
            _ => 0.0,
        }
    }

    /// The columns of segment `j`'s lift and the gradient of its L/D over them:
    /// L/D alone, or with the bank fitted the vertical and lateral L/D, with the
    /// gradient (cos σ, sin σ) of their length (`fit::params`; also of a negative
    /// CL/CD at bank σ, whose components are (CL/CD)(cos σ, sin σ)).
    pub fn lift_to_drag_gradient(&self, j: usize) -> (Vec<usize>, Vec<f64>) {
        let p = &self.params;
        match p.col_lateral(j) {
            Some(lat) => {
                let (s, c) = p.aero(j).bank_rad.sin_cos();
                (vec![p.col_ld(j), lat], vec![c, s])
            }
            None => (vec![p.col_ld(j)], vec![1.0]),
        }
    }

    /// The columns of segment `j`'s lift and the gradient of its bank (rad) over
    /// them: (−sin σ, cos σ)/|L/D| over the vertical and lateral L/D; none when the
    /// bank is not fitted.
    pub fn bank_gradient(&self, j: usize) -> (Vec<usize>, Vec<f64>) {
        let p = &self.params;
        match p.col_lateral(j) {
            Some(lat) => {
                let (s, c) = p.aero(j).bank_rad.sin_cos();
                let e = p.aero(j).lift_to_drag();
                (vec![p.col_ld(j), lat], vec![-s / e, c / e])
            }
            None => (Vec::new(), Vec::new()),
        }
    }

    /// The 1-sigma of segment `j`'s aerodynamics, from its drivers L/D and ln(CD)
    /// (and the lateral L/D with the bank fitted): CL = |L/D| · CD has the
    /// gradient CD ∇|L/D| and CL over ln(CD), CD (0, CD), beta = m/(CD S)
    /// (0, −beta), the bank `bank_gradient`.
    pub fn segment_sigmas(&self, j: usize) -> SegmentSigmas {
        let p = &self.params;
        let a = p.aero(j);
        let beta = a.ballistic_coefficient_kg_m2(self.propagator.vehicle.mass_per_area_kg_m2);
        let (mut cols, ld_grad) = self.lift_to_drag_gradient(j);
        let n = cols.len();
        cols.push(p.col_ln_cd(j));
        let with = |lift: &[f64], ln_cd: f64| -> Vec<f64> {
            lift.iter().copied().chain([ln_cd]).collect()
        };
        let zeros = vec![0.0; n];
        let (bank_cols, bank_grad) = self.bank_gradient(j);
        SegmentSigmas {
            cl: self.sigma_of_function(
                &cols,
                &with(&ld_grad.iter().map(|g| g * a.cd).collect::<Vec<_>>(), a.cl),
            ),
            cd: self.sigma_of_function(&cols, &with(&zeros, a.cd)),
            lift_to_drag: self.sigma_of_function(&cols[..n], &ld_grad),
            ballistic_coefficient_kg_m2: self.sigma_of_function(&cols, &with(&zeros, -beta)),
            bank_deg: self.sigma_of_function(&bank_cols, &bank_grad).to_degrees(),
        }
    }

    /// The 1-sigma of the change of L/D across switch `k`, L/D_{k+1} − L/D_k
    /// (|L/D| with the bank fitted).
    pub fn sigma_lift_to_drag_change(&self, k: usize) -> f64 {
        self.sigma_of_change(k, Self::lift_to_drag_gradient)
    }

    /// The 1-sigma of the change of bank across switch `k` (deg); 0 when the bank
    /// is not fitted.
    pub fn sigma_bank_change_deg(&self, k: usize) -> f64 {
        self.sigma_of_change(k, Self::bank_gradient).to_degrees()
    }

    /// The 1-sigma of a segment quantity's change across switch `k`, from its
    /// columns and gradient in each segment (`gradient`).
    fn sigma_of_change(
        &self,
        k: usize,
        gradient: fn(&Self, usize) -> (Vec<usize>, Vec<f64>),
    ) -> f64 {
        let (cols, grad) = self.change_gradient(k, gradient);
        self.sigma_of_function(&cols, &grad)
    }

    /// The columns and gradient of a segment quantity's change across switch `k`
    /// (after − before), from its columns and gradient in each segment.
    pub fn change_gradient(
        &self,
        k: usize,
        gradient: fn(&Self, usize) -> (Vec<usize>, Vec<f64>),
    ) -> (Vec<usize>, Vec<f64>) {
        let (mut cols, mut grad) = gradient(self, k);
        grad.iter_mut().for_each(|g| *g = -*g);
        let (c1, g1) = gradient(self, k + 1);
        cols.extend(c1);
        grad.extend(g1);
        (cols, grad)
    }

    /// 1-sigma of a function of the columns `cols`, given its gradient `grad`.
    pub fn sigma_of_function(&self, cols: &[usize], grad: &[f64]) -> f64 {
        if cols
            .iter()
            .zip(grad)
            .any(|(c, &g)| g != 0.0 && self.covariance.unobservable.contains(c))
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
