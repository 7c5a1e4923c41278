//! The fit and the maneuver detection, end to end (docs/model.md, "The estimator").
//!
//! 1. Start from the track alone ([`super::guess`]): the state from the first
//!    points, the aerodynamics from a coarse scan over the first window; one segment
//!    (plus the known switches).
//! 2. Fit over a growing window of the track (the first 150 s or 20 points, then
//!    ×1.35 each time, then all of it), warm-started from the previous window: the
//!    model is never linearized far from data it has already been fitted to.
//! 3. In each window, two phases: the first holds the switches found so far (a
//!    maneuver in the new data cannot drag an old switch to itself), the second
//!    frees them. After each fit, edit outliers until stable, then scan for a new
//!    switch ([`super::scan`]); a candidate whose family-wise false-alarm bound is
//!    below `false_alarm` splits its segment, and a joint refit must confirm it.
//! 4. On the whole track: test every switch again and merge away those that fail,
//!    then the covariance from the Jacobian at the solution, scaled by the reduced
//!    χ², and the profile-likelihood interval of every detected switch time
//!    ([`super::profile`]): refits of the whole track with the switch held.
//!
//! [`Detector`] holds the fit's state; each method is one of these steps.

use std::sync::atomic::Ordering;
use std::sync::Arc;

use nalgebra::{DMatrix, DVector};

use super::density_prior::{default_sigma_ln, DensityPrior};
use super::drift_screen::{Linearized, Prediction, Schedule, SegmentDriver};
use super::editing::{self, EditedPoint};
use super::evaluate::{
    measurement_rows, position_sigma, residual_km, weighted_rows, FitModel, Sigma,
};
use super::guess;
use super::mach_prior::{track_ln_mach, MachPrior};
use super::observer::{FitObserver, SolverLogEntry};
use super::options::{BankFit, FitOptions, RollRate, SigmaSource};
use super::params::{Column, ModelParams, MIN_ROLL_RAD};
use super::profile::{search_side, ChangeInterval, IntervalEnd, Shape, ShapeSource, SwitchProfile};
use super::result::{Convergence, Covariance, Detection, FitResult, Goodness, Residuals, Work};
use super::roll_merge;
use super::scan::{scan, segment_curve, Candidate, ScanResult};
use super::significance::{
    nested_f_test, wald_beyond_air_test, wald_lift_to_drag_test, wald_switch_test,
};
use super::window::{apply_fixed, free_columns, RunOptions, Solver, WindowFit};
use crate::error::{Error, InputError};
use crate::model::{Aero, DensityCorrection, MachCorrection, Vehicle};
use crate::propagate::Propagator;
use crate::track::{Observation, Track};

/// Candidates of one scan tried by a refit, at most.
const CANDIDATES_TRIED: usize = 2;

/// Rounds of editing and refitting of one window, at most.
const EDIT_ROUNDS: usize = 4;

/// The windows before the last are converged when the Gauss–Newton step would
/// lower ½χ² by less than this: within about 0.14 standard deviations of their
/// minimum, as close as the next, longer window needs to start from.
const WINDOW_DECREASE_TOL: f64 = 0.01;

/// A run whose χ² per row stays over this many times the last window's (after a
/// few iterations) stops: the model lacks a maneuver, which the scan will find.
/// (With the density correction free, a run with a maneuver it does not have yet
/// spends tens of iterations bending the air toward it, chi2/rows 8 at the end: a
/// third of the marv fit's iterations. If the scan then finds nothing, the window
/// is refitted to convergence, `detect_in_window`.)
const MISFIT_RATIO: f64 = 3.0;

/// A refit held at a trial end of a switch time's interval has converged when the
/// Gauss–Newton step would lower ½χ² by less than this: its χ² within 0.04 of the
/// minimum, a hundredth of the 95 % level.
const PROFILE_DECREASE_TOL: f64 = 0.02;

/// A switch whose curvature interval (± 1.96 sigma) is wider than this many
/// sampling intervals takes its profile's shape from the linearized scan of the
/// fit without it; a narrower one from the curvature (fit::profile).
const SCAN_SHAPE_SAMPLES: f64 = 3.0;

/// A new window's χ² per row over this many times the last window's means the new
/// data do not follow the old switches: phase 1 then scans too.
const PHASE1_SCAN_RATIO: f64 = 1.5;

/// The outcome of the candidate trials after one scan.
enum Trial {
    /// A candidate passed its refit: the new switch `k`, its detection and the
    /// refit with it.
    Accepted(usize, Detection, Box<WindowFit>),
    /// None did; the best candidate seen (scanned or refitted), for the report.
    Rejected(Option<ScanResult>),
}

/// The fit of one track in progress: its inputs, the weights in force, the
/// detections so far and the work done.
pub(crate) struct Detector<'a> {
    track: &'a Track,
    /// The last window's solution: the drivers (air included) the data agreed on
    /// before the newest window's.
    settled: Option<ModelParams>,
    /// The grid of the density correction, its coefficients zero (none when the
    /// correction is off).
    density_grid: DensityCorrection,
    /// The grid and anchor of the Mach correction, its coefficients zero (none
    /// when the correction is off).
    mach_grid: MachCorrection,
    /// The model, options and observer every least-squares run shares.
    solver: Solver<'a>,
    /// The sigmas of the observations as given (or assumed).
    base_sigma: Vec<Sigma>,
    sigma_source: SigmaSource,
    /// The weights in force: the base sigmas with edited outliers removed.
    sigma: Vec<Sigma>,
    /// `edited[i]`: observation i is edited out.
    edited: Vec<bool>,
    /// The score each point's edit was last decided on.
    decided_score: Vec<f64>,
    /// Per switch of the current drivers, the detection that added it (None for
    /// a known switch).
    detections: Vec<Option<Detection>>,
    /// The last scan's best rejected candidate.
    final_scan: Option<ScanResult>,
    /// Iterations and evaluations of the least-squares runs.
    work: Work,
    /// Every iteration of every least-squares run.
    solver_log: Vec<SolverLogEntry>,
    /// χ² per row of the last window's solution.
    last_chi2_per_row: Option<f64>,
    /// What the analyst should know of the fit's choices (the report's notes).
    notes: Vec<String>,
}

impl<'a> Detector<'a> {
    /// Validates the options against the track, sets the sigmas and the model, and
    /// checks that the track can determine the free drivers.
    pub(crate) fn new(
        track: &'a Track,
        opts: &'a FitOptions,
        observer: Option<Arc<dyn FitObserver>>,
    ) -> Result<Self, Error> {
        opts.validate_for(track)?;
        let obs = &track.points;
        let (base_sigma, sigma_source) = base_sigmas(track, opts);
        let density_grid = density_grid(track, opts);
        let mach_grid = mach_grid(track, opts);
        let model = FitModel {
            propagator: Propagator {
                earth: opts.earth.clone(),
                vehicle: Vehicle {
                    mass_per_area_kg_m2: opts.mass_per_area_kg_m2,
                    ..Vehicle::default()
                },
                heading_rate: opts.heading,
                settings: opts.settings,
            },
            jacobian: opts.jacobian,
            with_range_rate: track.has_range_rate(),
            lift_to_drag_test: (!density_grid.is_empty() || !mach_grid.is_empty())
                && !opts
                    .fixed
                    .iter()
                    .any(|f| matches!(f, super::options::Fixed::LiftToDrag(_))),
            density_prior: (!density_grid.is_empty()).then(|| {
                let dc = &opts.density_correction;
                DensityPrior::new(
                    &density_grid,
                    dc.sigma_ln
                        .unwrap_or_else(|| default_sigma_ln(&opts.earth.atmosphere)),
                    dc.correlation_km,
                )
            }),
            mach_prior: (!mach_grid.is_empty()).then(|| {
                let mc = &opts.mach_correction;
                MachPrior::new(&mach_grid, mc.sigma_ln, mc.correlation_ln_mach)
            }),
            budget: super::budget::Budget::start(opts.work_limit),
            ..FitModel::default()
        };
        let one_segment = ModelParams {
            lateral: opts.bank == BankFit::Free,
            ..ModelParams::new(obs[0].t_s, [0.0; 6], Aero::unbanked(0.5, 1.0))
        };
        let n_free0 = free_columns(&one_segment, opts).len()
            + (1 + one_segment.per_segment()) * opts.known_switches_s.len();
        if obs.len() < n_free0 || weighted_rows(&base_sigma, model.rows()) <= n_free0 + 2 {
            return Err(InputError::whole_file(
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
        Ok(Detector {
            track,
            settled: None,
            notes: Vec::new(),
            density_grid,
            mach_grid,
            solver: Solver {
                model,
                opts,
                min_gap_s: 2.0 * crate::track::types::median_spacing_s(obs),
                observer,
            },
            sigma: base_sigma.clone(),
            base_sigma,
            sigma_source,
            edited: vec![false; obs.len()],
            decided_score: vec![0.0; obs.len()],
            detections: Vec::new(),
            final_scan: None,
            work: Work::default(),
            solver_log: Vec::new(),
            last_chi2_per_row: None,
        })
    }

    fn obs(&self) -> &'a [Observation] {
        &self.track.points
    }

    fn opts(&self) -> &'a FitOptions {
        self.solver.opts
    }

    /// Runs the fit: the growing windows, then the covariance and the result.
    pub(crate) fn run(self) -> Result<FitResult, Error> {
        let (mut res, pending) = self.run_before_profiles()?;
        pending.profiles(&res).apply(&mut res);
        Ok(res)
    }

    /// [`Detector::run`] up to the switch times' profile intervals, which the
    /// [`PendingProfiles`] returned make: a caller may run other work beside them
    /// (`fit::run`'s Mach choice runs the fit with the correction, which reads this
    /// result but not its intervals).
    pub(crate) fn run_before_profiles(mut self) -> Result<(FitResult, PendingProfiles<'a>), Error> {
        let n = self.obs().len();
        let times: Vec<f64> = self.obs().iter().map(|o| o.t_s).collect();
        let ends = window_ends(&times);
        let mut p = self.starting_point(ends[0]);
        let start = p.clone();
        let mut last: Option<WindowFit> = None;
        let mut stopped: Option<String> = None;
        for &n_w in &ends {
            // Known switches beyond the window wait for it to reach them.
            let t_end = self.obs()[n_w - 1].t_s;
            let mut wp = p.clone();
            while wp
                .switches_s()
                .last()
                .is_some_and(|&s| s >= t_end - self.solver.min_gap_s)
            {
                wp.schedule.switch_times_s.pop();
                wp.schedule.segments.pop();
            }
            let hidden = p.switches_s().len() - wp.switches_s().len();
            let prev_chi2_row = last.as_ref().map(WindowFit::chi2_per_row);
            let outcome = self
                .fit_window_phases(n_w, &wp, prev_chi2_row)
                .and_then(|f| {
                    if n_w < n {
                        return Ok(f);
                    }
                    let found = self.detections.iter().flatten().count();
                    if found < self.opts().max_maneuvers {
                        self.eliminate(n_w, f)
                    } else {
                        // At the cap the model lacks the maneuvers it was not allowed:
                        // the misfit inflates every sigma, and the elimination's test
                        // would drop the strongest switches along with any spurious
                        // one. The K strongest are kept as found.
                        log::info!("  maneuver cap {found} reached: no elimination");
                        Ok(f)
                    }
                });
            // A run that fails inside, or the work limit, stops the fit (fit::budget).
            let fit = match outcome {
                Ok(f) => f,
                Err(Error::Fit(why)) => {
                    stopped = Some(
                        self.solver
                            .model
                            .budget
                            .exceeded()
                            .map_or(why, String::from),
                    );
                    break;
                }
                Err(e) => return Err(e),
            };
            // Carry the window's solution, and the switches it did not reach yet.
            let tail = p.switches_s().len() - hidden;
            let mut next = fit.params.clone();
            next.schedule
                .switch_times_s
                .extend_from_slice(&p.switches_s()[tail..]);
            next.schedule
                .segments
                .extend_from_slice(&p.schedule.segments[tail + 1..]);
            p = next;
            self.settled = Some(fit.params.clone());
            self.last_chi2_per_row = Some(fit.chi2_per_row());
            last = Some(fit);
        }
        let whole = stopped.is_none();
        let fit = match stopped {
            None => {
                let fit = self.restart_if_stalled(last.expect("at least one window"))?;
                self.with_rolls(fit)?
            }
            Some(why) => self.stopped(last, &start, ends[0], why)?,
        };
        let chi2_min = fit.chi2();
        let mut res = self.finish(fit);
        // The work so far (the profiles' comes with them); the log whole with them.
        res.work = self.work_done();
        let wanted = whole && res.converged();
        Ok((
            res,
            PendingProfiles {
                detector: self,
                chi2_min,
                wanted,
            },
        ))
    }

    /// The work of this detector so far: its counters and the model's.
    pub(crate) fn work_done(&self) -> Work {
        Work {
            integrations: self.solver.model.integrations.load(Ordering::Relaxed),
            rhs_evaluations: self.solver.model.rhs_evaluations.load(Ordering::Relaxed),
            ..self.work
        }
    }

    /// The fit of this detector's model started from `start`, a result of the same
    /// track with the same weights and without the Mach correction: its drivers, its
    /// maneuvers and its edits, the Mach correction's coefficients at zero (their
    /// prior mean); one whole-track run, then the elimination (a switch the drift
    /// takes up goes), the rolls, the covariance, and the profile intervals when
    /// `keep` says this fit is kept. What
    /// `--mach-correction auto` compares with `start` (`fit::run`): the drift asked
    /// whether it explains the maneuvers found without it, at the cost of one run
    /// instead of a second detection from the first window (the fixture: 218
    /// integrations for the fit without, 446 for both fits from scratch).
    ///
    /// On an error the work done so far comes with it, for the caller to count.
    pub(crate) fn run_from(
        mut self,
        start: &FitResult,
        keep: impl FnOnce(&FitResult) -> bool,
    ) -> Result<FitResult, (Error, Work)> {
        let res = self.refit_from(start, keep);
        let work = self.work_done();
        match res {
            Ok(mut res) => {
                res.work = work;
                res.solver_log = std::mem::take(&mut self.solver_log);
                Ok(res)
            }
            Err(e) => Err((e, work)),
        }
    }

    /// The drift screen at `start` (`fit::drift_screen`): the least BIC the fit
    /// of this detector's model (the Mach correction on) could reach from the
    /// fit `start` without it, over `rows` weighted observation rows, predicted
    /// from one integration with sensitivities there, with the correction's
    /// coefficients at zero, `start`'s edits and the columns a whole-track run
    /// frees. None when the screen cannot say (rolls flown, a failed run, too
    /// many switches to enumerate); its work is this detector's.
    pub(crate) fn drift_screen(&mut self, start: &FitResult, rows: usize) -> Option<Prediction> {
        if self.mach_grid.is_empty()
            || start.params.roll_s_per_rad.is_some()
            || start.params.switches_s().len() != start.detections.len()
        {
            return None;
        }
        let p = self.start_from(start);
        let fit = self.solver.linearize(self.obs(), &self.sigma, &p).ok()?;
        let at = |c: usize| fit.free.iter().position(|&f| f == c);
        let driver = |c: usize| {
            at(c).map(|k| SegmentDriver {
                column: k,
                value: p.get(c),
                scale: fit.scales[k],
            })
        };
        let schedule = Schedule {
            segments: (0..p.n_segments())
                .map(|j| {
                    let mut kinds = vec![driver(p.col_ld(j)), driver(p.col_ln_cd(j))];
                    if let Some(c) = p.col_lateral(j) {
                        kinds.push(driver(c));
                    }
                    kinds
                })
                .collect(),
            switches: (0..p.switches_s().len())
                .map(|k| at(p.col_switch(k)))
                .collect(),
        };
        Linearized::of(&fit.r, &fit.jac, fit.prior_rows).least_bic(&schedule, rows)
    }

    /// The start of this detector's model (the Mach correction on) from
    /// `start`, a fit of the same track without it: its drivers with the
    /// correction's coefficients at zero, its edits and so its weights taken
    /// here (`run_from` and `drift_screen`).
    fn start_from(&mut self, start: &FitResult) -> ModelParams {
        let mut p = start.params.clone();
        p.mach = self.mach_grid;
        for e in &start.residuals.edited {
            self.edited[e.index] = true;
            self.decided_score[e.index] = e.score;
        }
        self.sigma = editing::effective_sigma(&self.base_sigma, &self.edited);
        p
    }

    /// [`Detector::run_from`]'s work.
    fn refit_from(
        &mut self,
        start: &FitResult,
        keep: impl FnOnce(&FitResult) -> bool,
    ) -> Result<FitResult, Error> {
        let n = self.obs().len();
        if self.mach_grid.is_empty() {
            return Err(Error::Fit("no Mach numbers to correct".into()));
        }
        // A start stopped inside a window lacks the switches beyond it.
        if start.params.switches_s().len() != start.detections.len() {
            return Err(Error::Fit("the fit without it stopped early".into()));
        }
        let mut p = self.start_from(start);
        // Steps first, then the elimination, then the rolls (`with_rolls`), as in
        // `run`: the rolls' start is their own.
        p.roll_s_per_rad = None;
        self.detections = start.detections.clone();
        // At the maneuver cap too: what the model lacked may be the drift.
        let fit = self.fit(n, &p, RunOptions::default())?;
        let fit = self.eliminate(n, fit)?;
        let fit = self.restart_if_stalled(fit)?;
        let fit = self.with_rolls(fit)?;
        let chi2_min = fit.chi2();
        let mut res = self.finish(fit);
        if res.converged() && keep(&res) {
            res.switch_profiles = self.profile_switches(&res, chi2_min);
        }
        Ok(res)
    }

    /// The whole track's solution `fit`, or, when it stalled (it did not converge,
    /// or a driver stopped at a bound), a refit from it with the density and Mach
    /// corrections at their prior means (zero) if that ends lower. A correction
    /// driver pushed to its bound while the schedule still lacked its maneuvers
    /// can hold the solver there after they are found (a glide whose reversals
    /// the air's top knots had stood in for: 489 iterations and a cost above the
    /// fit without the correction); a restart of those drivers alone costs one run
    /// and changes no fit that converged free of its bounds.
    fn restart_if_stalled(&mut self, fit: WindowFit) -> Result<WindowFit, Error> {
        if fit.converged && fit.at_bound.is_empty() {
            return Ok(fit);
        }
        let mut p = fit.params.clone();
        let corrections: Vec<usize> = (0..p.n_columns())
            .filter(|&c| {
                matches!(
                    p.column(c),
                    Column::Density(_) | Column::MachCd(_) | Column::MachLd(_)
                )
            })
            .collect();
        if corrections.iter().all(|&c| p.get(c) == 0.0) {
            return Ok(fit);
        }
        for c in corrections {
            p.set(c, 0.0);
        }
        log::info!(
            "  stalled ({}; at a bound: {:?}): the corrections restarted from zero",
            fit.termination,
            fit.at_bound
        );
        let n = self.obs().len();
        let held = RunOptions {
            hold_corrections: true,
            ..RunOptions::default()
        };
        let again = match self
            .fit(n, &p, held)
            .and_then(|f| self.fit(n, &f.params, RunOptions::default()))
        {
            Ok(f) => f,
            Err(Error::Fit(_)) => return Ok(fit),
            Err(e) => return Err(e),
        };
        log::info!(
            "  restart: cost {:.3} against {:.3}, converged {}",
            again.chi2(),
            fit.chi2(),
            again.converged
        );
        // A run that converged free of its bounds before one that did not, then
        // the lower cost.
        let rank = |f: &WindowFit| (f.converged, f.at_bound.is_empty());
        let better =
            rank(&again) > rank(&fit) || (rank(&again) == rank(&fit) && again.chi2() < fit.chi2());
        Ok(if better { again } else { fit })
    }

    /// The whole track's solution `fit` refitted with its bank changes flown as
    /// rolls (`--roll-rate`, docs/model.md, "Rolls flown by the fit"), when it
    /// fits the bank and a bank change would be flown as a roll
    /// (`ModelParams::rolls`: 1° or more, between lifting segments): from the
    /// known rate, or from 10°/s (shorter if the rolls would overlap) with the
    /// rate free; then the slow rolls found as two steps merged, and the
    /// elimination again, for a lift or drag change a slow roll's step model
    /// needed. Where the rolls cannot be flown (they overlap at a known rate, a
    /// refit fails inside), `fit` stays, with a note.
    fn with_rolls(&mut self, fit: WindowFit) -> Result<WindowFit, Error> {
        let Some(mut tau) = self.opts().roll_rate.start_s_per_rad() else {
            return Ok(fit);
        };
        let free = self.opts().roll_rate == RollRate::Free;
        let mut p = fit.params.clone();
        p.roll_s_per_rad = Some(tau);
        if !p.lateral || p.rolls().is_empty() {
            return Ok(fit);
        }
        loop {
            p.roll_s_per_rad = Some(tau);
            if crate::model::roll::first_conflict(&p.rolls(), f64::NEG_INFINITY).is_none() {
                break;
            }
            if !free || tau < 1e-2 {
                return Ok(self.steps_stay(
                    fit,
                    format!(
                        "rolls at {:.2} deg/s would overlap",
                        (1.0 / tau).to_degrees()
                    ),
                ));
            }
            tau *= 0.5;
        }
        let n = self.obs().len();
        let rolled = match self.fit(n, &p, RunOptions::default()) {
            Ok(f) => f,
            Err(Error::Fit(why)) => {
                return Ok(self.steps_stay(fit, format!("the fit with rolls failed ({why})")))
            }
            Err(e) => return Err(e),
        };
        log::info!(
            "  rolls at {:.2} deg/s: cost {:.3} against {:.3} with steps",
            (1.0 / rolled.params.roll_s_per_rad.unwrap_or(tau)).to_degrees(),
            rolled.chi2(),
            fit.chi2()
        );
        // A free rate comes as near the steps as its bound: a refit that ends
        // above them by more than one driver's 1-sigma worth of chi2 (chi2 per
        // row) stopped on the way, and the steps stay. (At the bound the rolls of
        // a millisecond still lift: the Shuttle-like fixture's stepped reversals
        // cost 0.08 more.) A known rate is the user's model, kept as given.
        if free && rolled.chi2() > fit.chi2() + fit.chi2_per_row() {
            log::info!("  the fit with rolls ends above the steps': the bank changes stay steps");
            return Ok(fit);
        }
        let rolled = self.merge_split_rolls(n, rolled)?;
        if self.detections.iter().flatten().count() >= self.opts().max_maneuvers {
            return Ok(rolled);
        }
        // The elimination changes the detections as it goes: on a failure inside,
        // the fit with rolls before it stays, with its detections.
        let (before, detections) = (rolled.clone(), self.detections.clone());
        match self.eliminate(n, rolled) {
            Ok(f) => Ok(f),
            Err(Error::Fit(why)) => {
                log::info!("  the elimination with rolls failed ({why}): its start stays");
                self.detections = detections;
                Ok(before)
            }
            Err(e) => Err(e),
        }
    }

    /// `fit` (with steps), the report noting why the rolls asked for were not
    /// flown.
    fn steps_stay(&mut self, fit: WindowFit, why: String) -> WindowFit {
        log::info!("  {why}: the bank changes stay steps");
        self.notes.push(format!(
            "The bank changes are fitted as steps, not as the rolls --roll-rate asks for: {why}."
        ));
        fit
    }

    /// The solution with rolls `fit`, with the slow rolls found as two steps
    /// (`fit::roll_merge`) made one roll each where the pairs' extra switches are
    /// not significant: all pairs together first (one roll time for the track
    /// couples them: a roll time that one merged pair needs makes another pair's
    /// two rolls overlap), then, if that is refused, each pair alone. A pair with
    /// a switch the user gave (`--switch`) is not tried.
    fn merge_split_rolls(&mut self, n: usize, fit: WindowFit) -> Result<WindowFit, Error> {
        let detected = |d: &[Option<Detection>], k: usize| d[k].is_some() && d[k + 1].is_some();
        let pairs: Vec<usize> = roll_merge::split_rolls(&fit.params, MIN_ROLL_RAD)
            .into_iter()
            .filter(|&k| detected(&self.detections, k))
            .collect();
        if pairs.is_empty() {
            return Ok(fit);
        }
        let mut fit = match self.try_merge(n, fit, &pairs)? {
            Ok(merged) => return Ok(merged),
            Err(fit) if pairs.len() == 1 => return Ok(fit),
            Err(fit) => fit,
        };
        let mut tried: Vec<f64> = Vec::new();
        loop {
            let sw = fit.params.switches_s().to_vec();
            let Some(k) = roll_merge::split_rolls(&fit.params, MIN_ROLL_RAD)
                .into_iter()
                .find(|&k| detected(&self.detections, k) && !tried.contains(&sw[k]))
            else {
                return Ok(fit);
            };
            tried.push(sw[k]);
            fit = match self.try_merge(n, fit, &[k])? {
                Ok(merged) => {
                    tried.push(merged.params.switches_s()[k]);
                    merged
                }
                Err(fit) => fit,
            };
        }
    }

    /// `fit` with the pairs `pairs` merged (`roll_merge::merged`) and refitted,
    /// if their extra switches are not significant together (the elimination's
    /// nested F test at `--false-alarm` over the drivers the merge removes, a
    /// step's and a switch time per pair less any the user fixed): Ok with the
    /// merged fit (its detections updated), or Err with `fit` (also when the
    /// refit fails inside).
    fn try_merge(
        &mut self,
        n: usize,
        fit: WindowFit,
        pairs: &[usize],
    ) -> Result<Result<WindowFit, WindowFit>, Error> {
        let free_rate = self.opts().roll_rate == RollRate::Free;
        let sw: Vec<f64> = pairs.iter().map(|&k| fit.params.switches_s()[k]).collect();
        let start = roll_merge::merged(&fit.params, pairs, free_rate);
        let merged = match self.fit(n, &start, RunOptions::default()) {
            Ok(f) => f,
            Err(Error::Fit(why)) => {
                log::info!("  merging the steps at {sw:.1?} s into rolls failed ({why})");
                return Ok(Err(fit));
            }
            Err(e) => return Err(e),
        };
        let candidates = pairs
            .iter()
            .filter_map(|&k| self.detections[k + 1].map(|d| d.candidates))
            .max()
            .unwrap_or(1);
        let (f, p) = nested_f_test(
            merged.chi2(),
            fit.chi2(),
            fit.free.len().saturating_sub(merged.free.len()).max(1),
            fit.dof(),
            candidates,
        );
        log::info!(
            "  slow rolls found as two steps at {sw:.1?} s: merged, cost {:.3} against {:.3} (F {f:.2}, p {p:.3e})",
            merged.chi2(),
            fit.chi2()
        );
        if p < self.opts().false_alarm {
            return Ok(Err(fit));
        }
        for &k in pairs.iter().rev() {
            self.detections.remove(k + 1);
        }
        Ok(Ok(merged))
    }

    /// The profile-likelihood interval of every detected switch time (fit::profile)
    /// of the converged whole-track solution `res` (its χ² `chi2_min`, unscaled).
    /// A switch whose refits fail (the work limit, a flight that cannot be flown)
    /// has none, said in the log.
    fn profile_switches(&mut self, res: &FitResult, chi2_min: f64) -> Vec<Option<SwitchProfile>> {
        let s2 = chi2_min / res.goodness.dof.max(1) as f64;
        let s2 = if s2.is_finite() && s2 > 0.0 { s2 } else { 1.0 };
        (0..res.params.switches_s().len())
            .map(|k| {
                res.detections[k]?;
                match self.profile_switch(res, k, chi2_min, s2) {
                    Ok(p) => Some(p),
                    Err(e) => {
                        log::info!("  switch {k}: no profile interval: {e}");
                        None
                    }
                }
            })
            .collect()
    }

    /// The profile of switch `k`: the shape, both sides searched by held refits, and
    /// the L/D and ballistic-coefficient changes over the interval.
    fn profile_switch(
        &mut self,
        res: &FitResult,
        k: usize,
        chi2_min: f64,
        s2: f64,
    ) -> Result<SwitchProfile, Error> {
        let p = &res.params;
        let obs = self.obs();
        let n = obs.len();
        let (sw, gap) = (p.switches_s(), self.solver.min_gap_s);
        let t_hat = sw[k];
        let sigma = res.sigma_of(p.col_switch(k));
        let (lo, lo_end) = match k.checked_sub(1) {
            Some(j) => (sw[j] + gap, IntervalEnd::PreviousSwitch),
            None => (obs[0].t_s + gap, IntervalEnd::TrackStart),
        };
        let (hi, hi_end) = match sw.get(k + 1) {
            Some(&t) => (t - gap, IntervalEnd::NextSwitch),
            None => (obs[n - 1].t_s - gap, IntervalEnd::TrackEnd),
        };
        // A switch closer to a bound than the spacing has no room on that side.
        let (lo, hi) = (lo.min(t_hat), hi.max(t_hat));
        let quadratic = Shape::Quadratic {
            t_hat,
            sigma: if sigma.is_finite() && sigma > 0.0 {
                sigma
            } else {
                gap
            },
        };
        // A weak switch (or one without a finite curvature sigma) takes the scan's.
        let weak = !sigma.is_finite() || 1.96 * sigma > SCAN_SHAPE_SAMPLES * 0.5 * gap;
        let (shape, source) = if weak {
            match self.scan_shape(res, k, s2)? {
                Some(s) => (s, ShapeSource::Scan),
                None => (quadratic, ShapeSource::Curvature),
            }
        } else {
            (quadratic, ShapeSource::Curvature)
        };
        // The linearized conditional solution with the switch at τ, where each held
        // refit starts: θ̂ + C[·, t] / C[t, t] (τ − t̂) (a refit from θ̂ itself spends
        // its first iterations finding it).
        let it = res.free.iter().position(|&c| c == p.col_switch(k));
        let shift: Vec<(usize, f64)> = it
            .map(|it| {
                let c = &res.covariance.matrix;
                res.free
                    .iter()
                    .enumerate()
                    .filter(|&(i, _)| i != it && c[(it, it)] > 0.0)
                    .map(|(i, &col)| (col, c[(i, it)] / c[(it, it)]))
                    .collect()
            })
            .unwrap_or_default();
        let mut refits: Vec<(f64, ModelParams)> = Vec::new();
        let (t_end, min_gap_s) = (obs[n - 1].t_s, gap);
        let mut real = |tau: f64| -> Result<f64, Error> {
            let mut q = p.clone();
            for &(col, g) in &shift {
                // Within the driver's bounds: the roll time's, for one, is positive.
                let (lo, hi) = super::params::bounds(p, col, t_end, min_gap_s);
                q.set(col, (p.get(col) + g * (tau - t_hat)).clamp(lo, hi));
            }
            q.schedule.switch_times_s[k] = tau;
            let hold = [tau];
            let run = RunOptions {
                hold_switches_s: &hold,
                decrease_tol: PROFILE_DECREASE_TOL,
                ..RunOptions::default()
            };
            let f = self.fit(n, &q, run)?;
            let rise = (f.chi2() - chi2_min) / s2;
            log::debug!(
                "  switch {k} held at {tau:.3} s: rise {rise:.3}, {} its, {} evaluations ({})",
                f.iterations,
                f.evaluations,
                f.termination
            );
            refits.push((tau, f.params));
            Ok(rise)
        };
        let below = search_side(&shape, t_hat, lo, &mut real)?;
        let above = search_side(&shape, t_hat, hi, &mut real)?;
        let nearest = |t: f64| {
            refits
                .iter()
                .min_by(|a, b| (a.0 - t).abs().total_cmp(&(b.0 - t).abs()))
                .map(|r| &r.1)
        };
        let at_ends: Vec<&ModelParams> = [below.end_95_s, above.end_95_s]
            .iter()
            .filter_map(|&t| nearest(t))
            .collect();
        let half = 1.96 * sigma;
        let profile = SwitchProfile {
            t_s: t_hat,
            interval_95_s: [below.end_95_s, above.end_95_s],
            interval_68_s: [below.end_68_s, above.end_68_s],
            limited_by: [
                if below.at_bound {
                    lo_end
                } else {
                    IntervalEnd::Profile
                },
                if above.at_bound {
                    hi_end
                } else {
                    IntervalEnd::Profile
                },
            ],
            rise_at_ends: [below.rise, above.rise],
            curvature_sigma_s: sigma,
            width_over_curvature: [
                (t_hat - below.end_95_s) / half,
                (above.end_95_s - t_hat) / half,
            ],
            shape: source,
            refits: below.refits + above.refits,
            lift_to_drag_change: change_interval(res, k, &at_ends, Change::LiftToDrag),
            ballistic_coefficient_change_kg_m2: change_interval(
                res,
                k,
                &at_ends,
                Change::BallisticCoefficient,
            ),
        };
        log::info!(
            "  switch {k} at {t_hat:.3} s: 95 % [{:.3}, {:.3}] ({:?}), curvature ±{:.3}, {} refits",
            profile.interval_95_s[0],
            profile.interval_95_s[1],
            profile.limited_by,
            half,
            profile.refits
        );
        Ok(profile)
    }

    /// The shape of switch `k`'s profile from the linearized scan of the whole
    /// track refitted without it (None when the scan has too few candidates).
    fn scan_shape(&mut self, res: &FitResult, k: usize, s2: f64) -> Result<Option<Shape>, Error> {
        let n = self.obs().len();
        let mut trial = res.params.clone();
        trial.merge(k, self.obs()[n - 1].t_s);
        let run = RunOptions {
            decrease_tol: PROFILE_DECREASE_TOL,
            ..RunOptions::default()
        };
        let without = self.fit(n, &trial, run)?;
        let curve = segment_curve(
            &self.solver.model,
            &without.run,
            &without.params,
            self.obs(),
            &self.sigma,
            &without.r,
            &without.jac,
            k,
            self.opts().min_side_points,
        );
        Ok(Shape::from_scan(&curve, res.params.switches_s()[k], s2))
    }

    /// The solution of a fit stopped early (`why`): the last complete window's (or
    /// the starting point, if none), evaluated over the whole track when the model
    /// reaches its end, flagged not converged with the reason.
    fn stopped(
        &mut self,
        last: Option<WindowFit>,
        start: &ModelParams,
        first_window: usize,
        why: String,
    ) -> Result<WindowFit, Error> {
        self.solver.model.budget.release();
        let obs = self.obs();
        let mut fit = match last {
            Some(f) => f,
            None => {
                self.solver
                    .evaluate(&obs[..first_window], &self.sigma[..first_window], start)?
            }
        };
        let covered = fit.run.t_end();
        if let Ok(whole) = self.solver.evaluate(obs, &self.sigma, &fit.params) {
            fit = WindowFit {
                iterations: fit.iterations,
                at_bound: fit.at_bound,
                history: fit.history,
                ..whole
            };
        }
        log::debug!("fit stopped: {why}");
        fit.converged = false;
        fit.termination =
            format!("stopped: {why}; the solution is that of the data to t = {covered} s");
        Ok(fit)
    }

    /// The starting point from the track alone: the state from the first points,
    /// the aerodynamics from a coarse scan over the first `first_window`
    /// observations, the fixed drivers at their values, and the known switches.
    fn starting_point(&mut self, first_window: usize) -> ModelParams {
        let obs = self.obs();
        let opts = self.opts();
        let model = &self.solver.model;
        let t0 = obs[0].t_s;
        let x0 = guess::initial_state(obs, model.propagator.earth.radius_km);
        let mut p = ModelParams::new(t0, x0, Aero::unbanked(0.5, 1.0));
        p.lateral = opts.bank == BankFit::Free;
        p.density = self.density_grid;
        p.mach = self.mach_grid;
        apply_fixed(&mut p, opts);
        p.schedule.segments[0] = guess::aero_by_scan(
            model,
            t0,
            p.x0,
            &obs[..first_window],
            &self.sigma[..first_window],
        );
        apply_fixed(&mut p, opts);
        let t_last = obs[obs.len() - 1].t_s;
        for ts in opts.known_switches_sorted() {
            if ts > t0 && ts < t_last {
                let after = p.schedule.at(ts).clone();
                let k = p.split(ts, after);
                self.detections.insert(k, None);
            }
        }
        p
    }

    /// One least-squares run on the first `n_w` observations from `p0`, holding what
    /// `run` holds; its work is counted here, and only here.
    fn fit(
        &mut self,
        n_w: usize,
        p0: &ModelParams,
        mut run: RunOptions<'_>,
    ) -> Result<WindowFit, Error> {
        let model = &self.solver.model;
        model
            .budget
            .check(model.integrations.load(Ordering::Relaxed))
            .map_err(Error::Fit)?;
        if n_w < self.obs().len() {
            run.decrease_tol = WINDOW_DECREASE_TOL;
            run.window = true;
        }
        let mut f = self
            .solver
            .solve(&self.obs()[..n_w], &self.sigma[..n_w], p0, run)?;
        self.work.iterations += f.iterations;
        self.work.model_evaluations += f.evaluations;
        let run = self.solver_log.last().map_or(0, |e| e.run + 1);
        self.solver_log
            .extend(f.log.drain(..).map(|e| SolverLogEntry { run, ..e }));
        Ok(f)
    }

    /// The options of a run that may stop early on a gross misfit (χ² per row ten
    /// times the last window's: a maneuver in the new data, which the scan, not the
    /// refinement, will find), holding the switches at `hold`.
    fn misfit_run<'h>(&self, hold: &'h [f64]) -> RunOptions<'h> {
        RunOptions {
            hold_switches_s: hold,
            hold_corrections: false,
            misfit_chi2_per_row: self.last_chi2_per_row.map(|c| MISFIT_RATIO * c.max(1.0)),
            ..RunOptions::default()
        }
    }

    /// Robust editing of the window before anything looks at its residuals:
    /// outliers out (and points a better fit explains back in), then a refit, until
    /// the edits are stable (at most [`EDIT_ROUNDS`] refits).
    fn edit_until_stable(
        &mut self,
        n_w: usize,
        mut current: WindowFit,
        hold: &[f64],
    ) -> Result<WindowFit, Error> {
        for _ in 0..EDIT_ROUNDS {
            let sc = editing::scores(
                &self.solver.model,
                &current.run,
                &self.obs()[..n_w],
                &self.base_sigma[..n_w],
            );
            self.decided_score[..n_w].copy_from_slice(&sc);
            if editing::update(&sc, &mut self.edited[..n_w]) == 0 {
                break;
            }
            self.sigma = editing::effective_sigma(&self.base_sigma, &self.edited);
            log::info!(
                "  window {n_w}: {} edited {:?}",
                self.edited[..n_w].iter().filter(|&&e| e).count(),
                (0..n_w).filter(|&i| self.edited[i]).collect::<Vec<_>>()
            );
            current = self.fit(n_w, &current.params, self.misfit_run(hold))?;
        }
        Ok(current)
    }

    /// The two phases of a window: with the old switches held (when there are any),
    /// then all free; in each, editing and then the detection loop.
    fn fit_window_phases(
        &mut self,
        n_w: usize,
        wp: &ModelParams,
        prev_chi2_row: Option<f64>,
    ) -> Result<WindowFit, Error> {
        let mut fit: Option<WindowFit> = None;
        // The free fit without a phase-1 candidate, when one was computed: phase 2
        // starts from it.
        let mut free_alt: Option<WindowFit> = None;
        for phase in [1, 2] {
            let hold: Vec<f64> = if phase == 1 {
                wp.switches_s().to_vec()
            } else {
                Vec::new()
            };
            if phase == 1 && hold.is_empty() {
                continue;
            }
            if let Some(o) = &self.solver.observer {
                o.window(self.obs()[n_w - 1].t_s, n_w, self.obs().len());
            }
            let current = match (phase, free_alt.take()) {
                (2, Some(f)) => f,
                _ => {
                    let start = fit.take().map_or_else(|| wp.clone(), |f| f.params);
                    self.fit(n_w, &start, self.misfit_run(&hold))?
                }
            };
            let current = self.edit_until_stable(n_w, current, &hold)?;
            // Phase 1 scans only where the new data do not follow the old switches
            // (a new maneuver that a free refit would bend the old switches to).
            // Otherwise phase 2 does.
            let scan_here = phase == 2
                || prev_chi2_row
                    .is_some_and(|prev| current.chi2_per_row() > PHASE1_SCAN_RATIO * prev);
            fit = Some(self.detect_in_window(n_w, current, &hold, scan_here, &mut free_alt)?);
        }
        Ok(fit.expect("phase 2 always runs"))
    }

    /// Scans the window's fit for a new switch and tries the candidates, until the
    /// scan finds none that passes (or the maximum is reached). Returns the fit with
    /// the switches found.
    fn detect_in_window(
        &mut self,
        n_w: usize,
        mut current: WindowFit,
        hold: &[f64],
        scan_here: bool,
        free_alt: &mut Option<WindowFit>,
    ) -> Result<WindowFit, Error> {
        loop {
            log::info!(
                "window {n_w} ({:.0} s): {} its, {}, chi2/rows {:.3}, switches {:?}, largest |delta| {:.3}",
                self.obs()[n_w - 1].t_s,
                current.iterations,
                current.termination,
                current.chi2_per_row(),
                current.params.switches_s(),
                current
                    .params
                    .density
                    .coefficients()
                    .iter()
                    .fold(0.0_f64, |m, c| m.max(c.abs()))
            );
            let detected = self.detections.iter().filter(|d| d.is_some()).count();
            let candidates = if detected < self.opts().max_maneuvers && scan_here {
                scan(
                    &self.solver.model,
                    &current.run,
                    &current.params,
                    &self.obs()[..n_w],
                    &self.sigma[..n_w],
                    &current.r,
                    &current.jac,
                    self.opts().min_side_points,
                )
            } else {
                Vec::new()
            };
            log::debug!(
                "  scan: {:?}",
                candidates
                    .iter()
                    .map(|c| (c.scan.t_s, c.scan.f_ratio))
                    .collect::<Vec<_>>()
            );
            match self.try_candidates(n_w, &current, &candidates, hold, free_alt)? {
                Trial::Accepted(k, detection, refit) => {
                    *free_alt = None;
                    self.detections.insert(k, Some(detection));
                    current = *refit;
                }
                Trial::Rejected(best) if current.stopped_on_misfit() => {
                    // No maneuver explains the misfit: the run that stopped for it
                    // is finished after all, and scanned again.
                    log::info!("  window {n_w}: no candidate; the stopped run refitted");
                    self.final_scan = best;
                    let run = RunOptions {
                        hold_switches_s: hold,
                        ..RunOptions::default()
                    };
                    current = self.fit(n_w, &current.params, run)?;
                }
                Trial::Rejected(best) => {
                    self.final_scan = best;
                    return Ok(current);
                }
            }
        }
    }

    /// Tries the best candidates of a scan in turn: split the segment there, refit
    /// with the new switch held (the smooth part of the problem), then with it free.
    /// The refit's own χ² decrease must pass the same test, or the candidate is
    /// withdrawn.
    fn try_candidates(
        &mut self,
        n_w: usize,
        current: &WindowFit,
        candidates: &[Candidate],
        hold: &[f64],
        free_alt: &mut Option<WindowFit>,
    ) -> Result<Trial, Error> {
        let false_alarm = self.opts().false_alarm;
        let mut chi2_old = current.chi2();
        let mut best_rejected: Option<ScanResult> = candidates.first().map(|c| c.scan);
        for cand in candidates
            .iter()
            .filter(|c| c.scan.p_family < false_alarm)
            .take(CANDIDATES_TRIED)
        {
            let s = &cand.scan;
            if let Some(o) = &self.solver.observer {
                o.candidate(s.t_s);
            }
            // With old switches held, a misfit may only be an old switch not yet at
            // its place: the candidate must also beat the fit in which they are free.
            if !hold.is_empty() && free_alt.is_none() {
                let f = self.fit(n_w, &current.params, self.misfit_run(&[]))?;
                chi2_old = chi2_old.min(f.chi2());
                log::info!(
                    "  free alternative: {} its, chi2/rows {:.3}",
                    f.iterations,
                    f.chi2_per_row()
                );
                *free_alt = Some(f);
            }
            // Skip, without refitting, a candidate whose predicted χ² does not beat
            // the free alternative by the test's margin.
            if let Some(alt) = free_alt.as_ref() {
                let predicted = current.chi2() - s.delta_chi2;
                let m = current.params.per_segment();
                let d = (alt.rows as f64 - alt.free.len() as f64 - m as f64).max(1.0);
                let (_, p) = nested_f_test(alt.chi2(), predicted, m, d, s.candidates);
                if p >= false_alarm {
                    continue;
                }
            }
            let Some((k, held, refit)) = self.refit_candidate(n_w, current, s, hold) else {
                continue;
            };
            log::info!(
                "  candidate {:.1} (F {:.1}): held {} its ({}), refit {} its ({}), chi2/rows {:.3} -> {:.3}",
                s.t_s,
                s.f_ratio,
                held.iterations,
                held.termination,
                refit.iterations,
                refit.termination,
                chi2_old / refit.rows as f64,
                refit.chi2_per_row()
            );
            let chi2_new = refit.chi2();
            let (f, p_family) = nested_f_test(
                chi2_old,
                chi2_new,
                refit.params.per_segment(),
                refit.dof(),
                s.candidates,
            );
            // With the air free, the switch must also change L/D (see
            // `fit::significance`).
            let ld_test = self.solver.model.lift_to_drag_test;
            let (f_ld, p_ld) = if ld_test {
                wald_lift_to_drag_test(&refit, k, s.candidates)
            } else {
                (f64::NAN, 0.0)
            };
            // Or its L/D and drag together must change by more than the air can
            // at a step.
            let (f_cd, p_cd) = if ld_test {
                wald_beyond_air_test(&refit, k, s.candidates)
            } else {
                (f64::NAN, 1.0)
            };
            let rp = &refit.params;
            log::info!(
                "    F {f:.1} (p {p_family:.2e}), L/D F {f_ld:.1} (p {p_ld:.2e}), beyond air F {f_cd:.1} (p {p_cd:.2e}), ln CD step {:.3} (scan {:.3})",
                rp.get(rp.col_ln_cd(k + 1)) - rp.get(rp.col_ln_cd(k)),
                s.delta_aero[1]
            );
            if p_family < false_alarm && p_ld.min(p_cd) < false_alarm {
                let detection = Detection {
                    f_ratio: f,
                    delta_chi2: chi2_old - chi2_new,
                    p_false_alarm: p_family,
                    candidates: s.candidates,
                    lift_to_drag_f_ratio: f_ld,
                    lift_to_drag_p_false_alarm: if ld_test { p_ld } else { f64::NAN },
                    drag_step_f_ratio: f_cd,
                    drag_step_p_false_alarm: if ld_test { p_cd } else { f64::NAN },
                    scan_f_ratio: s.f_ratio,
                    scan_t_s: s.t_s,
                    window_end_s: self.obs()[n_w - 1].t_s,
                    final_f_ratio: f64::NAN,
                    final_p_false_alarm: f64::NAN,
                };
                return Ok(Trial::Accepted(k, detection, Box::new(refit)));
            }
            let tried = if ld_test {
                ScanResult {
                    f_ratio: f_ld,
                    p_family: p_ld.min(p_cd).max(p_family),
                    ..*s
                }
            } else {
                ScanResult {
                    f_ratio: f,
                    p_family,
                    ..*s
                }
            };
            if best_rejected.is_none_or(|b| b.p_family < false_alarm || tried.f_ratio > b.f_ratio) {
                best_rejected = Some(tried);
            }
        }
        Ok(Trial::Rejected(best_rejected))
    }

    /// A candidate's held fit (the new switch held, and the air: the smooth part
    /// of the problem) and its refit with the switch free, from each starting
    /// point of `trial_starts` in turn until one can be flown: a candidate whose
    /// flight cannot be integrated from any (it skips out, or reaches a
    /// singularity) is withdrawn (None), not the fit's end. Returns the new
    /// switch's index, the held fit and the refit.
    fn refit_candidate(
        &mut self,
        n_w: usize,
        current: &WindowFit,
        s: &ScanResult,
        hold: &[f64],
    ) -> Option<(usize, WindowFit, WindowFit)> {
        // A trial's flight may take at most 20 times the steps of the fit's
        // flights so far (about 300 at 1 Hz): a start far outside the scan's
        // linearization can fly a vehicle that tumbles near the ground at tiny
        // steps, each integration up to `FIT_MAX_STEPS` (a 1-Hz banked track
        // spent 80 s on one such candidate before it was refused); past the limit
        // the trial fails and is withdrawn like any flight that cannot be flown.
        let settings = self.solver.model.propagator.settings;
        let steps_so_far = {
            let m = &self.solver.model;
            let integrations = m.integrations.load(std::sync::atomic::Ordering::Relaxed);
            let rhs = m.rhs_evaluations.load(std::sync::atomic::Ordering::Relaxed);
            rhs / 6 / integrations.max(1)
        };
        self.solver.model.propagator.settings.max_steps =
            settings.max_steps.min((20 * steps_so_far).max(2000));
        let found = self.refit_candidate_from_starts(n_w, current, s, hold);
        self.solver.model.propagator.settings = settings;
        found
    }

    /// `refit_candidate`'s work, under its step limit.
    fn refit_candidate_from_starts(
        &mut self,
        n_w: usize,
        current: &WindowFit,
        s: &ScanResult,
        hold: &[f64],
    ) -> Option<(usize, WindowFit, WindowFit)> {
        let mut hold_new = hold.to_vec();
        hold_new.push(s.t_s);
        for (mut trial, k) in self.trial_starts(current, s) {
            apply_fixed(&mut trial, self.opts());
            let held = self.fit(
                n_w,
                &trial,
                RunOptions {
                    hold_switches_s: &hold_new,
                    hold_corrections: true,
                    ..RunOptions::default()
                },
            );
            match held.and_then(|h| Ok((self.fit(n_w, &h.params, RunOptions::holding(hold))?, h))) {
                Ok((refit, held)) => return Some((k, held, refit)),
                Err(e) => log::info!(
                    "  candidate {:.1} (F {:.1}) from {} withdrawn: {e}",
                    s.t_s,
                    s.f_ratio,
                    if trial.lateral && k + 1 < trial.n_segments() {
                        format!("bank {:.1} deg", trial.aero(k + 1).bank_rad.to_degrees())
                    } else {
                        "the scan's step".to_string()
                    }
                ),
            }
        }
        None
    }

    /// Where a candidate's refit starts: from the last window's solution when it
    /// has the same switches (a misfit bends the air and the coefficients to
    /// absorb the maneuver not found yet), else from the current drivers with the
    /// last window's air; the new segment's scanned step on top (the drag change
    /// at most a factor 20). Returns the drivers and the new switch's index.
    fn trial_start(&self, current: &WindowFit, s: &ScanResult) -> (ModelParams, usize) {
        let mut trial = current.params.clone();
        if let Some(settled) = &self.settled {
            if settled.switches_s().len() == trial.switches_s().len()
                && settled.schedule.segment_index(s.t_s) == s.segment
            {
                trial = settled.clone();
            } else {
                trial.adopt_corrections(settled);
            }
        }
        let a = trial.aero(s.segment).clone();
        let cd = a.cd * s.delta_aero[1].max(0.05_f64.ln()).exp();
        let (vertical, lateral) = trial.lift_components(s.segment);
        let k = trial.split(s.t_s, Aero { cd, ..a });
        if trial.lateral {
            trial.set_lift_components(k + 1, vertical + s.delta_aero[0], lateral + s.delta_aero[2]);
        } else {
            let after = &mut trial.schedule.segments[k + 1];
            after.cl = (vertical + s.delta_aero[0]) * cd;
        }
        (trial, k)
    }

    /// The starting points of a candidate's refit, in the order tried: the
    /// scan's linearized step (`trial_start`), and with the bank fitted a roll
    /// reversal of the segment it splits (the lateral L/D mirrored, the rest
    /// held): a large reversal is far outside the scan's linearization, whose
    /// step can fly the vehicle into a singularity (a Shuttle-like ±70°
    /// reversal near the ground did).
    fn trial_starts(&self, current: &WindowFit, s: &ScanResult) -> Vec<(ModelParams, usize)> {
        let (trial, k) = self.trial_start(current, s);
        let mut starts = vec![(trial, k)];
        if current.params.lateral {
            let mut mirrored = starts[0].0.clone();
            let (vertical, lateral) = mirrored.lift_components(k);
            mirrored.schedule.segments[k + 1] = mirrored.schedule.segments[k].clone();
            mirrored.set_lift_components(k + 1, vertical, -lateral);
            starts.push((mirrored, k));
        }
        starts
    }

    /// Backward elimination on the whole track: every detected switch must still be
    /// significant in the final model, all drivers free. The test is Wald's on the
    /// change of (CL, CD) across the switch, with the same Bonferroni bound; where
    /// it doubts (a short segment between close switches: Wald's test linearizes),
    /// the likelihood ratio of a refit without the switch decides. A switch that
    /// fails both is merged away and the track refitted, and the tests start over.
    fn eliminate(&mut self, n_w: usize, mut fit: WindowFit) -> Result<WindowFit, Error> {
        let false_alarm = self.opts().false_alarm;
        let t_end = self.obs()[n_w - 1].t_s;
        'restart: loop {
            for k in 0..fit.params.switches_s().len() {
                let Some(det) = self.detections[k] else {
                    continue;
                };
                let (f, p) = if self.solver.model.lift_to_drag_test {
                    // With the air free, a switch stays if its L/D change does, or
                    // its L/D and drag change by more than the air can at a step.
                    let (f, p) = wald_lift_to_drag_test(&fit, k, det.candidates);
                    let (f_cd, p_cd) = wald_beyond_air_test(&fit, k, det.candidates);
                    if p >= false_alarm && p_cd >= false_alarm {
                        let mut trial = fit.params.clone();
                        trial.merge(k, t_end);
                        log::info!(
                            "  switch at {:.1} s removed (L/D F {f:.2})",
                            fit.params.switches_s()[k]
                        );
                        fit = self.fit(n_w, &trial, RunOptions::default())?;
                        self.detections.remove(k);
                        continue 'restart;
                    }
                    if p < false_alarm {
                        (f, p)
                    } else {
                        (f_cd, p_cd)
                    }
                } else {
                    let (mut f, mut p) = wald_switch_test(&fit, k, det.candidates);
                    if p >= false_alarm {
                        let mut trial = fit.params.clone();
                        trial.merge(k, t_end);
                        let without = self.fit(n_w, &trial, RunOptions::default())?;
                        (f, p) = nested_f_test(
                            without.chi2(),
                            fit.chi2(),
                            fit.params.per_segment(),
                            fit.dof(),
                            det.candidates,
                        );
                        if p >= false_alarm {
                            log::info!(
                                "  switch at {:.1} s removed (F {f:.2})",
                                fit.params.switches_s()[k]
                            );
                            self.detections.remove(k);
                            fit = without;
                            continue 'restart;
                        }
                    }
                    (f, p)
                };
                if let Some(dk) = self.detections[k].as_mut() {
                    dk.final_f_ratio = f;
                    dk.final_p_false_alarm = p;
                }
            }
            return Ok(fit);
        }
    }

    /// The result: the covariance of the free drivers at the solution `fit` of the
    /// whole track, the residuals and the work.
    fn finish(&mut self, fit: WindowFit) -> FitResult {
        let obs = self.obs();
        let model = &self.solver.model;
        let dof = model
            .weighted_rows(&self.sigma)
            .saturating_sub(fit.free.len());
        let chi2 = fit.chi2();
        let s2 = chi2 / dof.max(1) as f64;
        let covariance = covariance(&fit, s2, model.prior_rows());
        let scale_est = if self.sigma_source == SigmaSource::Estimated {
            s2.sqrt()
        } else {
            1.0
        };
        let residuals = Residuals {
            km: Vec::with_capacity(obs.len()),
            normalized: Vec::with_capacity(obs.len()),
            edited: (0..obs.len())
                .filter(|&i| self.edited[i])
                .map(|i| EditedPoint {
                    index: i,
                    t_s: obs[i].t_s,
                    line: obs[i].line,
                    score: self.decided_score[i],
                })
                .collect(),
        };
        let residuals = fill_residuals(residuals, &fit, model, obs, &self.base_sigma, scale_est);
        let estimated = self.sigma_source == SigmaSource::Estimated;
        FitResult {
            params: fit.params,
            free: fit.free,
            detections: std::mem::take(&mut self.detections),
            switch_profiles: Vec::new(),
            final_scan: self.final_scan,
            convergence: Convergence {
                converged: fit.converged,
                termination: fit.termination,
                at_bound: fit.at_bound,
                history: fit.history,
            },
            covariance,
            goodness: Goodness {
                // With the sigma estimated from these residuals, χ² is dof by
                // construction.
                chi2: if estimated { chi2 / s2 } else { chi2 },
                dof,
                sigma_source: self.sigma_source,
                sigma_estimate_km: estimated.then(|| s2.sqrt()),
                chi2_at_weights: chi2,
                prior_chi2: fit
                    .r
                    .rows(fit.r.len() - model.prior_rows(), model.prior_rows())
                    .norm_squared(),
            },
            residuals,
            // Filled by `run` once the profiles' refits are done.
            work: Work::default(),
            solver_log: Vec::new(),
            run: fit.run,
            propagator: model.propagator.clone(),
            density_prior: model.density_prior.clone(),
            mach_prior: model.mach_prior.clone(),
            mach_choice: None,
            bank_choice: None,
            epoch_utc: self.track.epoch_utc.clone(),
            measurements: describe_measurements(self.track),
            options: self.solver.opts.clone(),
            track_file: self.track.source.display().to_string(),
            notes: std::mem::take(&mut self.notes),
        }
    }
}

/// The grid of the density correction of a fit of `track`: knots
/// `knot_spacing_km` apart from the ground (or the track's lowest air altitude, if
/// lower) to the track's highest, so that the air below the track, which an impact
/// flight crosses, carries the prior's uncertainty. Empty when the correction is
/// off.
fn density_grid(track: &Track, opts: &FitOptions) -> DensityCorrection {
    let dc = &opts.density_correction;
    if !dc.enabled || matches!(opts.earth.atmosphere, crate::model::Atmosphere::Vacuum) {
        return DensityCorrection::none();
    }
    let (mut lo, mut hi) = (0.0_f64, f64::NEG_INFINITY);
    for o in &track.points {
        let (sl, cl) = o.lat_rad.sin_cos();
        let h = opts.earth.air_altitude_km(o.alt_km, sl, cl).0;
        if h.is_finite() {
            lo = lo.min(h);
            hi = hi.max(h);
        }
    }
    if !hi.is_finite() {
        return DensityCorrection::none();
    }
    DensityCorrection::grid_over(lo, hi.max(lo + dc.knot_spacing_km), dc.knot_spacing_km)
}

/// The grid of the Mach correction of a fit of `track`: knots
/// `knot_spacing_ln_mach` apart over the Mach numbers the track flies (from its
/// chord speeds, `mach_prior::track_ln_mach`), anchored at the first ones' (the
/// mean of the first five), or below `top_mach` only, anchored there. Empty when
/// the correction is off or there is no air.
fn mach_grid(track: &Track, opts: &FitOptions) -> MachCorrection {
    let mc = &opts.mach_correction;
    if !mc.enabled || matches!(opts.earth.atmosphere, crate::model::Atmosphere::Vacuum) {
        return MachCorrection::none();
    }
    let sound = MachCorrection::sound_only(&opts.earth.atmosphere);
    let u = track_ln_mach(&track.points, &opts.earth, &sound);
    let (lo, hi) = u
        .iter()
        .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
            (a.min(x), b.max(x))
        });
    if u.is_empty() || hi < lo {
        return MachCorrection::none();
    }
    let first = &u[..u.len().min(5)];
    let mut anchor = first.iter().sum::<f64>() / first.len() as f64;
    let mut hi = hi.max(lo + mc.knot_spacing_ln_mach);
    // A drift below `top_mach` only: the grid ends there, anchored at its end,
    // so that the factors are one above it.
    if let Some(top) = mc.top_mach.map(f64::ln).filter(|&t| t < hi) {
        hi = top.max(lo + mc.knot_spacing_ln_mach);
        anchor = hi;
    }
    MachCorrection::zeros_over(
        &opts.earth.atmosphere,
        lo,
        hi,
        mc.knot_spacing_ln_mach,
        anchor,
    )
}

/// The sigmas of the observations and where they came from: `--sigma-km` for every
/// position, else the file's columns, else 1 km on every axis (to be scaled by the
/// estimate). A radar measurement always carries its own sigmas (the reader
/// requires them).
fn base_sigmas(track: &Track, opts: &FitOptions) -> (Vec<Sigma>, SigmaSource) {
    let obs = &track.points;
    match (opts.sigma_km, track.has_sigmas()) {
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
            if track.sigmas_from_options {
                SigmaSource::OptionsAndFile
            } else {
                SigmaSource::File
            },
        ),
        (None, false) => (
            vec![position_sigma(1.0, 1.0); obs.len()],
            SigmaSource::Estimated,
        ),
    }
}

/// Covariance (JᵀJ)⁻¹ of the free drivers in normalized units (a pseudo-inverse if
/// rank-deficient), scaled back to physical units, with the observations' rows of
/// J divided by sqrt(`s2`), the reduced χ², and the last `prior_rows` (the prior's
/// pseudo-observations) as they are: the common scale of the measurement sigmas is
/// what χ² estimates, while the prior's sd is absolute (without a prior this is
/// s2 · (JᵀJ)⁻¹). Scaling the prior too would shrink what only the prior holds (the
/// absolute ballistic coefficient, the air below the track) whenever χ²/dof < 1. The
/// drivers with a share in the null space of JᵀJ are named unobservable (the
/// pseudo-inverse's small variance for them would be a false precision).
fn covariance(fit: &WindowFit, s2: f64, prior_rows: usize) -> Covariance {
    // The singular values of J are those of R in J = QR: the SVD of the small
    // triangle, not of JᵀJ, whose squared condition would lose the directions a
    // prior alone holds (the density correction's).
    let n = fit.jac.ncols();
    let mut jac = fit.jac.clone();
    let obs_rows = jac.nrows().saturating_sub(prior_rows);
    let s2 = if s2.is_finite() && s2 > 0.0 { s2 } else { 1.0 };
    // At the fit's own weights (before the rows are scaled by the reduced χ²): two
    // fits compared at common weights count their drivers alike.
    let effective_parameters = effective_parameters(&fit.jac, prior_rows);
    jac.rows_mut(0, obs_rows).scale_mut(1.0 / s2.sqrt());
    let r = super::tall_qr::r(&jac);
    let svd = r.svd(false, true);
    let tol = 1e-10 * svd.singular_values.max();
    let rank = svd.singular_values.iter().filter(|&&s| s > tol).count();
    let vt = svd.v_t.as_ref().expect("V requested");
    let unobservable: Vec<usize> = (0..n)
        .filter(|&k| {
            let share: f64 = (0..vt.nrows())
                .filter(|&j| svd.singular_values[j] <= tol)
                .map(|j| vt[(j, k)].powi(2))
                .sum();
            share > 1e-3
        })
        .map(|k| fit.free[k])
        .collect();
    // (JᵀJ)⁺ = V Σ⁻² Vᵀ over the singular values above the tolerance.
    let inv_s2 = DVector::from_iterator(
        vt.nrows(),
        svd.singular_values
            .iter()
            .map(|&s| if s > tol { 1.0 / (s * s) } else { 0.0 }),
    );
    let inv = vt.transpose() * DMatrix::from_diagonal(&inv_s2) * vt;
    let sc = DMatrix::from_diagonal(&DVector::from_vec(fit.scales.clone()));
    Covariance {
        matrix: &sc * inv * &sc,
        jacobian_rank: rank,
        unobservable,
        effective_parameters: effective_parameters.unwrap_or(rank as f64),
    }
}

/// The drivers the data determine in the whitened Jacobian `jac` whose last
/// `prior_rows` rows are the priors' pseudo-observations: its rank less those
/// rows' leverage, tr(J_p (JᵀJ)⁺ J_pᵀ) = Σ_j |J_p v_j|² / s_j² over the singular
/// values above the covariance's tolerance (the SVD of R in J = QR). None without
/// a prior (then the rank).
fn effective_parameters(jac: &DMatrix<f64>, prior_rows: usize) -> Option<f64> {
    if prior_rows == 0 || prior_rows > jac.nrows() {
        return None;
    }
    let prior_jac = jac.rows(jac.nrows() - prior_rows, prior_rows).into_owned();
    let svd = super::tall_qr::r(jac).svd(false, true);
    let tol = 1e-10 * svd.singular_values.max();
    let vt = svd.v_t.as_ref()?;
    let m = prior_jac * vt.transpose();
    let (mut rank, mut leverage) = (0.0, 0.0);
    for (j, &s) in svd.singular_values.iter().enumerate() {
        if s > tol {
            rank += 1.0;
            leverage += m.column(j).norm_squared() / (s * s);
        }
    }
    Some(rank - leverage)
}

/// A change across a switch whose profile is checked against the curvature.
#[derive(Clone, Copy)]
enum Change {
    LiftToDrag,
    BallisticCoefficient,
}

/// The 95 % interval of a change across switch `k` over the switch time's 95 %
/// interval (`fit::profile::ChangeInterval`): its values at the solution and at
/// the refits held at the interval's ends (`at_ends`), widened by its sigma with the
/// switch time held. None when a sigma is not finite and positive.
fn change_interval(
    res: &FitResult,
    k: usize,
    at_ends: &[&ModelParams],
    what: Change,
) -> Option<ChangeInterval> {
    let p = &res.params;
    let ms = res.propagator.vehicle.mass_per_area_kg_m2;
    let value = |q: &ModelParams| match what {
        Change::LiftToDrag => q.aero(k + 1).lift_to_drag() - q.aero(k).lift_to_drag(),
        Change::BallisticCoefficient => {
            q.aero(k + 1).ballistic_coefficient_kg_m2(ms)
                - q.aero(k).ballistic_coefficient_kg_m2(ms)
        }
    };
    // The change's gradient in the drivers (L/D, its length with the bank
    // fitted, or ln CD with dβ/dln CD = −β).
    let (cols, grad): (Vec<usize>, Vec<f64>) = match what {
        Change::LiftToDrag => res.change_gradient(k, FitResult::lift_to_drag_gradient),
        Change::BallisticCoefficient => (
            vec![p.col_ln_cd(k), p.col_ln_cd(k + 1)],
            vec![
                p.aero(k).ballistic_coefficient_kg_m2(ms),
                -p.aero(k + 1).ballistic_coefficient_kg_m2(ms),
            ],
        ),
    };
    let sigma = res.sigma_of_function(&cols, &grad);
    let ts = p.col_switch(k);
    let sigma_t = res.sigma_of(ts);
    if !(sigma.is_finite() && sigma > 0.0 && sigma_t.is_finite() && sigma_t > 0.0) {
        return None;
    }
    let cov_t: f64 = cols
        .iter()
        .zip(&grad)
        .map(|(&c, g)| g * res.cov(c, ts))
        .sum();
    let rho = (cov_t / (sigma * sigma_t)).clamp(-1.0, 1.0);
    let at_ends: Vec<f64> = at_ends.iter().map(|q| value(q)).collect();
    Some(ChangeInterval::new(value(p), &at_ends, sigma, rho))
}

/// Position residuals observed − model (north, east, up; for a radar point, of the
/// position its measurement implies), and the normalized residuals
/// (observed − model)/sigma of the first three measured rows (north, east, up or
/// range, azimuth, elevation; an edited point's with its own sigma), divided by
/// `scale_est` (the estimated common sigma, or 1).
fn fill_residuals(
    mut out: Residuals,
    fit: &WindowFit,
    model: &FitModel,
    obs: &[Observation],
    base_sigma: &[Sigma],
    scale_est: f64,
) -> Residuals {
    let radius = model.propagator.earth.radius_km;
    let mut buf = vec![0.0; fit.run.dim()];
    let mut hint = 0;
    for (i, o) in obs.iter().enumerate() {
        fit.run.eval(o.t_s, &mut hint, &mut buf);
        if crate::track::angles::is_angles_only(o) {
            // No measured position: the miss from the line of sight.
            let p = crate::geodesy::spherical_to_ecef_km(
                buf[crate::model::state::idx::LAT],
                buf[crate::model::state::idx::LON],
                buf[crate::model::state::idx::H],
                radius,
            );
            out.km.push(crate::track::angles::miss_from_line_of_sight(
                o,
                p,
                buf[crate::model::state::idx::LAT],
                buf[crate::model::state::idx::LON],
            ));
        } else {
            let (res, _) = residual_km(o, &buf, radius);
            out.km.push([-res[0], -res[1], -res[2]]);
        }
        let rows = measurement_rows(o, &buf, radius);
        out.normalized.push(std::array::from_fn(|a| {
            let s = base_sigma[i][a];
            if s.is_finite() {
                -rows.res[a] / (s * scale_est)
            } else {
                0.0
            }
        }));
    }
    out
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
    if track
        .points
        .iter()
        .all(crate::track::angles::is_angles_only)
    {
        return format!(
            "azimuth and elevation (angles only) from {} site(s)",
            sites.len()
        );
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

/// The profile intervals of a [`Detector::run_before_profiles`] result, still to
/// be made by its detector (its refits are the detector's work and log).
pub(crate) struct PendingProfiles<'a> {
    detector: Detector<'a>,
    chi2_min: f64,
    /// Whether the result has intervals to make (the whole track, converged).
    wanted: bool,
}

/// Profile intervals made, with the work and the log they add to their result.
pub(crate) struct Profiles {
    intervals: Option<Vec<Option<SwitchProfile>>>,
    work: Work,
    log: Vec<SolverLogEntry>,
}

impl PendingProfiles<'_> {
    /// The intervals of `res` (the result this came with).
    pub(crate) fn profiles(mut self, res: &FitResult) -> Profiles {
        let d = &mut self.detector;
        let intervals = self.wanted.then(|| d.profile_switches(res, self.chi2_min));
        Profiles {
            intervals,
            work: d.work_done(),
            log: std::mem::take(&mut d.solver_log),
        }
    }
}

impl Profiles {
    /// Into the result they were made for: the intervals, the work and the log
    /// (the detector's whole, the refits' last).
    pub(crate) fn apply(self, res: &mut FitResult) {
        if let Some(intervals) = self.intervals {
            res.switch_profiles = intervals;
        }
        res.work = self.work;
        res.solver_log = self.log;
    }
}

/// Each observation's time (s) on a clock that skips the gaps: its time less the
/// excess of every earlier interval between observations over the track's gap
/// threshold ([`crate::track::gaps::gap_threshold_s`]). On a track without gaps it
/// is the observation's time, to the bit.
fn data_clock_s(times_s: &[f64]) -> Vec<f64> {
    let cap = crate::track::gaps::gap_threshold_s(times_s);
    let mut skipped = 0.0;
    let mut clock = Vec::with_capacity(times_s.len());
    clock.push(times_s[0]);
    for w in times_s.windows(2) {
        skipped += (w[1] - w[0] - cap).max(0.0);
        clock.push(w[1] - skipped);
    }
    clock
}

/// Observation counts at which the growing windows end: the first at 150 s of
/// data (or the 20th observation), each next 1.35 times as long, on the clock of
/// [`data_clock_s`]. Windows grow by data, not by time: a window that would end in
/// a gap reaches across it to the data after, so the first window's scan
/// ([`guess::aero_by_scan`]) and fit see both sides of a gap early in the flight,
/// instead of a few seconds at 120 km flown blind across it.
fn window_ends(times_s: &[f64]) -> Vec<usize> {
    let clock = data_clock_s(times_s);
    let t0 = clock[0];
    let c_last = clock[clock.len() - 1];
    let first = 150.0_f64.max(clock.get(19).map_or(0.0, |c| c - t0));
    let mut ends = Vec::new();
    let mut w = first;
    while t0 + w < c_last {
        let n = clock.partition_point(|&c| c <= t0 + w);
        if ends.last() != Some(&n) && n > 0 {
            ends.push(n);
        }
        w *= 1.35;
    }
    if ends.last() != Some(&times_s.len()) {
        ends.push(times_s.len());
    }
    ends
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::state::core_of;
    use crate::model::HeadingRate;

    /// Windows end where they did before they grew by data when a track has no
    /// gap; across a gap, the window that would end in it reaches the data after.
    #[test]
    fn windows_grow_by_data_across_a_gap_and_by_time_without_one() {
        let times: Vec<f64> = (0..1400).map(|k| 0.3 + 0.7 * f64::from(k)).collect();
        assert_eq!(data_clock_s(&times), times);
        let ends = window_ends(&times);
        assert_eq!(ends[0], times.partition_point(|&t| t <= 0.3 + 150.0));
        // Drop 100 s to 400 s: the first window is 150 s of data, 50 s of it after.
        let gapped: Vec<f64> = times
            .iter()
            .copied()
            .filter(|&t| !(100.0..400.0).contains(&t))
            .collect();
        let ends = window_ends(&gapped);
        let last = gapped[ends[0] - 1];
        assert!(last > 400.0 && last < 460.0, "{last}");
    }

    /// The final elimination merges away a switch planted where the vehicle did
    /// not maneuver, and keeps a real one.
    #[test]
    fn elimination_removes_a_planted_spurious_switch() {
        let path = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
            .join("data/scenarios/thesis-marv.toml");
        let mut s = crate::scenario::Scenario::load(&path).unwrap();
        s.propagator.heading_rate = HeadingRate::Correct;
        let traj = s.fly().unwrap();
        let mut track = crate::synth::synthesize(
            &traj,
            &crate::synth::SynthOptions {
                dt_s: 1.0,
                sigma_km: 0.05,
                seed: 3,
                t_start_s: None,
                t_end_s: Some(700.0),
            },
        )
        .expect("synthesizes");
        track.source = "planted.csv".into();
        let opts = FitOptions::default();
        let mut d = Detector::new(&track, &opts, None).unwrap();
        let n = track.points.len();
        // The truth's first switch (400 s), and a spurious one at 550 s with the
        // same coefficients on both sides.
        let mut p = ModelParams::new(0.0, core_of(&s.initial), s.schedule.segments[0].clone());
        p.split(400.0, s.schedule.segments[1].clone());
        p.split(550.0, s.schedule.segments[1].clone());
        p.density = d.density_grid;
        p.mach = d.mach_grid;
        let planted = Detection {
            f_ratio: f64::NAN,
            delta_chi2: f64::NAN,
            p_false_alarm: 0.0,
            candidates: n,
            scan_f_ratio: f64::NAN,
            scan_t_s: 550.0,
            window_end_s: 700.0,
            final_f_ratio: f64::NAN,
            final_p_false_alarm: f64::NAN,
            lift_to_drag_f_ratio: f64::NAN,
            lift_to_drag_p_false_alarm: f64::NAN,
            drag_step_f_ratio: f64::NAN,
            drag_step_p_false_alarm: f64::NAN,
        };
        d.detections = vec![
            Some(Detection {
                scan_t_s: 400.0,
                ..planted
            }),
            Some(planted),
        ];
        let fit = d.fit(n, &p, RunOptions::default()).unwrap();
        assert_eq!(fit.params.switches_s().len(), 2);
        let kept = d.eliminate(n, fit).unwrap();
        assert_eq!(
            kept.params.switches_s().len(),
            1,
            "{:?}",
            kept.params.switches_s()
        );
        assert!((kept.params.switches_s()[0] - 400.0).abs() < 1.0);
        assert_eq!(d.detections.len(), 1);
        let det = d.detections[0].unwrap();
        assert!(det.final_p_false_alarm < opts.false_alarm, "{det:?}");
    }
}
