//! [`fit`]: the one entry point of a fit, where the fits it is made of are
//! composed (docs/model.md, "The estimator").
//!
//! A fit of a track is one [`Detector`] run, or more when a run needs another's
//! result first:
//!
//! - **The sigma's estimate.** A position track without sigmas (none in the file,
//!   none given) has its common sigma estimated from the residuals. With the
//!   density correction fitted, the prior's weight against the data depends on
//!   that sigma, so it is estimated first, by a fit without the correction; the
//!   fit proper then uses it, and the reported estimate is it times sqrt(chi2/dof)
//!   of the fit proper.
//! - **The Mach choice** (`--mach-correction auto`, `fit::mach_choice`): the fit
//!   without the Mach correction and, when it finds maneuvers, the fit with it, the
//!   one with the lower BIC kept.
//! - **The bank choice** (`--bank auto`, the default, `fit::bank_choice`): the fit
//!   at zero bank and, when it misfits or does not converge, the fit with the
//!   bank, the one with the lower BIC kept (each of them a Mach choice when that
//!   is asked for too).
//!
//! Both share one work limit (the second fit gets what the first left) and add
//! their work to the kept result's. Nothing here is called back by what it
//! calls: the detector fits one model, the Mach choice compares two results.

use std::sync::Arc;
use std::time::Instant;

use super::bank_choice::{why_try_the_bank, BankChoice};
use super::budget::WorkLimit;
use super::detector::{Detector, PendingProfiles};
use super::mach_choice::{drift_tops, switch_mach, ChoiceFit, MachChoice};
use super::observer::FitObserver;
use super::options::{
    BankFit, DensityCorrectionOptions, FitOptions, Fixed, MachCorrectionOptions, RollRate,
    SigmaSource,
};
use super::result::{FitResult, Work};
use crate::error::Error;
use crate::model::{AltitudeDatum, HeadingRate};
use crate::track::{Geodetic, Track};

/// Fits `track` with `options`: the vehicle, its L/D schedule and its switch
/// times, detecting the maneuvers. The options are checked first, alone and
/// against the track (every check the command line makes); the air and ground
/// are on the datum the track's positions were given in ([`Track::datum`], as
/// [`crate::track::load`] sets it; a track without one flies on
/// `options.earth`'s). Errors are bad options or input (too few points) or a fit
/// that cannot start; a fit that does not converge is a result, flagged.
///
/// ```
/// use reentry_fit::fit::{fit, FitOptions};
/// use reentry_fit::track::{load, LoadOptions};
/// let track = load("fixtures/thesis-constant-1hz.csv", &LoadOptions::default())
///     .unwrap()
///     .track;
/// let options = FitOptions {
///     max_maneuvers: 0,
///     ..FitOptions::default()
/// };
/// let result = fit(&track, &options).unwrap();
/// assert!(result.converged());
/// ```
pub fn fit(track: &Track, options: &FitOptions) -> Result<FitResult, Error> {
    fit_observed(track, options, None)
}

/// [`fit`], reporting progress to `observer`.
pub fn fit_observed(
    track: &Track,
    options: &FitOptions,
    observer: Option<Arc<dyn FitObserver>>,
) -> Result<FitResult, Error> {
    options.validate_for(track)?;
    let mut opts = options.clone();
    let mut air_note = None;
    if let Some(c) = opts
        .climatology
        .take()
        .filter(|c| c.replaces(&opts.earth.atmosphere))
    {
        if let Some(table) = c.table_for(track)? {
            opts.earth.atmosphere = crate::model::Atmosphere::Table(table);
            air_note = Some(c.note());
        }
    }
    let mut heading_note = None;
    if let Some(h) = track.heading_rate.filter(|_| opts.heading_from_track) {
        if h != opts.heading {
            heading_note = Some(format!(
                "Heading rate: {} (the track's `# heading_rate: {}` line: it was made with that sign; --heading-rate correct fits the correct equations).",
                heading_name(h),
                heading_name(h)
            ));
        }
        opts.heading = h;
    }
    if let Some(d) = track.datum {
        opts.earth.altitude_datum = match d {
            Geodetic::Sphere => AltitudeDatum::Sphere,
            Geodetic::Wgs84 => AltitudeDatum::Wgs84,
        };
    }
    let mut result = if opts.bank == BankFit::Auto {
        choosing_bank(track, &opts, observer)?
    } else {
        one_model(track, &opts, observer)?
    };
    result.notes = notes(track, &opts);
    result.notes.extend(air_note);
    result.notes.extend(heading_note);
    result
        .notes
        .extend(gap_notes(track, result.params.switches_s()));
    // The options as given (`auto` stays auto: the model kept is
    // `params.lateral`, and `bank_choice` says why).
    result.options = opts;
    Ok(result)
}

/// The fit of one bank model: with the Mach correction chosen, or with the
/// sigma's estimate when the track needs one.
fn one_model(
    track: &Track,
    opts: &FitOptions,
    observer: Option<Arc<dyn FitObserver>>,
) -> Result<FitResult, Error> {
    if opts.mach_correction.auto {
        choosing_mach(track, opts, observer)
    } else {
        with_sigma(track, opts, observer)
    }
}

/// `--bank auto`: the fit at zero bank and, when it misfits, does not converge
/// or cannot tell (an estimated sigma), the fit with the bank, with one work
/// limit; the one `BankChoice::decide` keeps, with the work of both.
fn choosing_bank(
    track: &Track,
    opts: &FitOptions,
    observer: Option<Arc<dyn FitObserver>>,
) -> Result<FitResult, Error> {
    let started = Instant::now();
    // The zero-bank fit has no bank changes to roll.
    let with_bank = |bank: BankFit, work_limit: WorkLimit| FitOptions {
        bank,
        work_limit,
        roll_rate: if bank == BankFit::Zero {
            RollRate::Step
        } else {
            opts.roll_rate
        },
        ..opts.clone()
    };
    let held = opts.fixed.iter().any(|f| matches!(f, Fixed::LiftToDrag(_)));
    let mut zero = match one_model(
        track,
        &with_bank(BankFit::Zero, opts.work_limit),
        observer.clone(),
    ) {
        Ok(z) => z,
        // A zero-bank fit that fails inside (a start that cannot be flown, a
        // sigma that cannot be estimated) leaves the fit with the bank.
        Err(Error::Fit(why)) if !held => {
            let mut free = one_model(track, &with_bank(BankFit::Free, opts.work_limit), observer)?;
            free.bank_choice = Some(BankChoice::free_only(&format!(
                "the zero-bank fit failed: {why}"
            )));
            return Ok(free);
        }
        Err(e) => return Err(e),
    };
    let estimated = zero.goodness.sigma_source == SigmaSource::Estimated;
    let at_zero = bank_choice_fit(&zero, None, estimated);
    let Some(why) = why_try_the_bank(
        zero.converged(),
        zero.chi2_reduced(),
        super::report::chi2_tolerance(zero.goodness.dof),
        estimated,
    ) else {
        zero.bank_choice = Some(BankChoice::zero_only(
            at_zero,
            false,
            "the zero-bank fit fits the track",
        ));
        return Ok(zero);
    };
    let skip = if held {
        Some(format!(
            "{why}, but --fix lift_to_drag holds the lift in the vertical plane"
        ))
    } else {
        None
    };
    let share = remaining(opts.work_limit, zero.work.integrations, started);
    let skip = skip.or_else(|| {
        share
            .is_none()
            .then(|| format!("{why}, but no work is left for the fit with the bank (--max-work)"))
    });
    if let Some(reason) = skip {
        zero.bank_choice = Some(BankChoice::zero_only(at_zero, true, &reason));
        return Ok(zero);
    }
    let share = share.expect("checked above");
    let mut free = match one_model(track, &with_bank(BankFit::Free, share), observer) {
        Ok(f) => f,
        Err(e) => {
            zero.bank_choice = Some(BankChoice::zero_only(
                at_zero,
                true,
                &format!("{why}, but the fit with the bank failed: {e}"),
            ));
            return Ok(zero);
        }
    };
    name_the_users_limit(
        &mut free,
        share,
        opts.work_limit,
        "both bank models together",
    );
    let choice = BankChoice::decide(
        &why,
        at_zero,
        zero.converged(),
        bank_choice_fit(&free, Some(&zero), estimated),
        free.converged(),
    );
    let mut kept = kept_of_two(zero, free, choice.bank_fitted);
    kept.bank_choice = Some(choice);
    Ok(kept)
}

/// The bank choice's view of `r`: its χ² at one common scale (the module doc of
/// `fit::bank_choice`), that of `zero` (None: `r` is the zero-bank fit itself).
/// With the sigmas given the scale is the zero-bank fit's χ²/dof when above 1;
/// with an estimated sigma, χ² is the residuals' sum of squares (km²) over the
/// zero-bank fit's per degree of freedom.
fn bank_choice_fit(r: &FitResult, zero: Option<&FitResult>, estimated: bool) -> ChoiceFit {
    let z = zero.unwrap_or(r);
    // The observations' χ² and the effective drivers, as the Mach choice counts
    // them: either bank model may have kept the Mach correction (issue 24).
    let rss = |f: &FitResult| {
        if estimated {
            super::report::position_sum_of_squares(f).0
        } else {
            f.goodness.chi2_at_weights - f.goodness.prior_chi2
        }
    };
    let per_dof = rss(z) / z.goodness.dof.max(1) as f64;
    let scale = if estimated { per_dof } else { per_dof.max(1.0) };
    let k = r.free.len();
    ChoiceFit::with_effective(
        r.detections.iter().flatten().count(),
        k,
        r.covariance.effective_parameters,
        rss(r) / scale,
        observation_rows(r),
    )
}

/// The weighted observation rows of `r` (its priors' pseudo-observations left
/// out): the n of a choice's BIC.
fn observation_rows(r: &FitResult) -> usize {
    let prior_rows = r.density_prior.as_ref().map_or(0, |p| p.rows())
        + r.mach_prior.as_ref().map_or(0, |p| p.rows());
    (r.goodness.dof + r.free.len()).saturating_sub(prior_rows)
}

/// What the fit's report says of the track beyond the fit itself: its datum and
/// why, its reader's notes, and a warning when the track says it was made with the
/// other heading-rate sign.
fn notes(track: &Track, opts: &FitOptions) -> Vec<String> {
    let mut notes: Vec<String> = track
        .datum
        .zip(track.datum_reason.as_deref())
        .map(|(d, why)| format!("Datum: {} ({why}).", d.name()))
        .into_iter()
        .collect();
    notes.extend(track.notes.iter().cloned());
    if let Some(made) = track.heading_rate.filter(|&h| h != opts.heading) {
        notes.push(format!(
            "WARNING: the track says it was made with the {} heading-rate sign (its `# heading_rate:` line) and the fit flies the {} one (given by --heading-rate): give --heading-rate {}, or leave it out.",
            heading_name(made),
            heading_name(opts.heading),
            heading_name(made)
        ));
    }
    notes
}

/// A note for each maneuver whose time falls in a gap of the track
/// ([`crate::track::gaps`]): the data after the gap fix what the vehicle changed
/// in it, not when, nor whether it changed once or several times.
fn gap_notes(track: &Track, switches_s: &[f64]) -> Vec<String> {
    let times: Vec<f64> = track.points.iter().map(|p| p.t_s).collect();
    let gaps = crate::track::gaps::gaps(&times);
    switches_s
        .iter()
        .filter_map(|&ts| {
            let &(before, after) = gaps.iter().find(|g| g.0 < ts && ts < g.1)?;
            Some(format!(
                "WARNING: the maneuver at {ts:.1} s falls in the track's {:.0}-s gap without data ({before} to {after} s): what the vehicle did in the gap is seen only through the data after it, so this one step stands for whatever it did there (one maneuver, several, or a slow change), and where it falls inside the gap its time and interval are the model's, not the data's.",
                after - before
            ))
        })
        .collect()
}

/// A heading-rate sign as the options name it.
fn heading_name(h: HeadingRate) -> &'static str {
    match h {
        HeadingRate::Correct => "correct",
        HeadingRate::Thesis => "thesis",
    }
}

/// What is left of `limit` after `used` integrations and the time since
/// `started`; None when nothing is.
fn remaining(limit: WorkLimit, used: usize, started: Instant) -> Option<WorkLimit> {
    let max_integrations = limit.max_integrations.saturating_sub(used);
    let time_limit_s = limit.time_limit_s - started.elapsed().as_secs_f64();
    (max_integrations > 0 && time_limit_s > 0.0).then_some(WorkLimit {
        max_integrations,
        time_limit_s,
    })
}

/// `second` if `take_second`, else `first`, with the work of both.
fn kept_of_two(first: FitResult, second: FitResult, take_second: bool) -> FitResult {
    let (mut kept, other) = if take_second {
        (second, first)
    } else {
        (first, second)
    };
    add_work(&mut kept.work, other.work);
    kept
}

/// A stop of `res` by the work limit names the user's `limit`, not the `share`
/// the later of two fits had (`both`: what shared it).
fn name_the_users_limit(res: &mut FitResult, share: WorkLimit, limit: WorkLimit, both: &str) {
    res.convergence.termination = res.convergence.termination.replace(
        &format!(
            "the work limit of {} model integrations",
            share.max_integrations
        ),
        &format!(
            "the work limit of {} model integrations ({both})",
            limit.max_integrations
        ),
    );
}

/// Adds the work `other` to `to`.
fn add_work(to: &mut Work, other: Work) {
    to.iterations += other.iterations;
    to.model_evaluations += other.model_evaluations;
    to.integrations += other.integrations;
    to.rhs_evaluations += other.rhs_evaluations;
}

/// One fit of one model: the detector's, after the sigma's estimate when the
/// track needs one (see the module's doc).
/// Whether the fit of `track` with `opts` estimates the sigma first (a position
/// track without sigmas, fitted with a correction and its prior).
fn needs_sigma_estimate(track: &Track, opts: &FitOptions) -> bool {
    opts.sigma_km.is_none()
        && !track.has_sigmas()
        && !track.is_radar()
        && (opts.density_correction.enabled || opts.mach_correction.enabled)
}

fn with_sigma(
    track: &Track,
    opts: &FitOptions,
    observer: Option<Arc<dyn FitObserver>>,
) -> Result<FitResult, Error> {
    if !needs_sigma_estimate(track, opts) {
        return Detector::new(track, opts, observer)?.run();
    }
    let started = Instant::now();
    let without = FitOptions {
        density_correction: DensityCorrectionOptions::off(),
        mach_correction: MachCorrectionOptions::off(),
        ..opts.clone()
    };
    let first = Detector::new(track, &without, observer.clone())?.run()?;
    let sigma_km = first
        .goodness
        .sigma_estimate_km
        .filter(|s| s.is_finite() && *s > 0.0)
        .ok_or_else(|| Error::Fit("the sigma of the track cannot be estimated".into()))?;
    // One work limit for both fits: the second gets what the first left. When the
    // first used it all, its result (stopped, flagged, without the correction: the
    // report says so) is the fit's.
    let limit = opts.work_limit;
    let Some(share) = remaining(limit, first.work.integrations, started) else {
        return Ok(first);
    };
    let with_sigma = FitOptions {
        sigma_km: Some(sigma_km),
        work_limit: share,
        ..opts.clone()
    };
    let mut res = Detector::new(track, &with_sigma, observer)?.run()?;
    name_the_users_limit(
        &mut res,
        share,
        limit,
        "the sigma's estimate and the fit together",
    );
    let s2 = res.chi2_reduced();
    let g = &mut res.goodness;
    g.chi2_at_weights = g.chi2;
    g.sigma_source = SigmaSource::Estimated;
    g.sigma_estimate_km = Some(sigma_km * s2.sqrt());
    // With the sigma estimated from these residuals, χ² is dof by construction.
    g.chi2 = g.dof as f64;
    for z in res.residuals.normalized.iter_mut().flatten() {
        *z /= s2.sqrt();
    }
    add_work(&mut res.work, first.work);
    Ok(res)
}

/// The comparison's view of a fit: maneuvers, drivers, χ² at the common weights
/// and the weighted rows.
fn choice_fit(r: &FitResult) -> ChoiceFit {
    let k = r.free.len();
    ChoiceFit::with_effective(
        r.detections.iter().flatten().count(),
        k,
        r.covariance.effective_parameters,
        r.goodness.chi2_at_weights - r.goodness.prior_chi2,
        observation_rows(r),
    )
    .charging_switch_times(observation_rows(r))
}

/// Least work left (integrations) with which the fit without the Mach correction
/// makes its profile intervals beside the fit with it (`choosing_mach`).
const CONCURRENT_MIN_WORK: usize = 5_000;

/// How far (in BIC) the drift screen's least prediction for the fit with the
/// Mach correction must lose to the fit without it for that fit to be skipped
/// (`fit::drift_screen`). Measured on the drift family's 33 screened fits
/// (`tests/mach_priors.rs`): the prediction 8.3 to 11.1 above the fit's BIC (its
/// effective drivers about 1.1 more), never below; on the fixture 5407.2
/// predicted, 5401.8 fitted, against 5279.6 without. So a fit skipped at this
/// margin would have lost by 30 or more.
const SCREEN_MARGIN: f64 = 40.0;

/// Integrations kept from the fit with the Mach correction's share for the profile
/// intervals made beside it (the fixture's take 8).
const PROFILE_RESERVE: usize = 1_000;

/// The second drift `--mach-correction auto` asks about (`drift_tops`): the fit
/// with the correction drifting below `second.1` (None: over the whole flight),
/// started from `off` like the first, within what is left of the work limit
/// since `second.0`; of it and `first` (the fit with the first drift and its
/// top), the one `ChoiceFit::second_wins` keeps, with its top, the work of both,
/// and the other's BIC and top for the report. The first alone when no work is
/// left or the second fails.
fn second_drift(
    track: &Track,
    opts: &FitOptions,
    off: &FitResult,
    first: (FitResult, Option<f64>),
    second: (Instant, Option<f64>, Option<Arc<dyn FitObserver>>),
) -> (FitResult, Option<f64>, Option<(Option<f64>, f64)>) {
    let (low, low_top) = first;
    let (started, top, observer) = second;
    let used = off.work.integrations + low.work.integrations;
    let Some(share) = remaining(opts.work_limit, used, started) else {
        return (low, low_top, None);
    };
    let o = FitOptions {
        mach_correction: MachCorrectionOptions {
            enabled: true,
            auto: false,
            top_mach: top.or(opts.mach_correction.top_mach),
            ..opts.mach_correction
        },
        work_limit: share,
        ..opts.clone()
    };
    let (without, low_fit) = (choice_fit(off), (choice_fit(&low), low.converged()));
    let on = if off.goodness.sigma_source == SigmaSource::Estimated {
        with_sigma(track, &o, observer).map_err(|e| (e, None))
    } else {
        let keep = |r: &FitResult| {
            let it = (choice_fit(r), r.converged());
            MachChoice::decide(without, off.converged(), it.0, it.1).mach_correction
                && ChoiceFit::second_wins((&low_fit.0, low_fit.1), (&it.0, it.1))
        };
        Detector::new(track, &o, observer)
            .map_err(|e| (e, None))
            .and_then(|d| d.run_from(off, keep).map_err(|(e, w)| (e, Some(w))))
    };
    match on {
        Ok(on) => {
            let on_fit = (choice_fit(&on), on.converged());
            let take = ChoiceFit::second_wins((&low_fit.0, low_fit.1), (&on_fit.0, on_fit.1));
            let (kept_top, other) = if take {
                (top, (low_top, low_fit.0.bic))
            } else {
                (low_top, (top, on_fit.0.bic))
            };
            (kept_of_two(low, on, take), kept_top, Some(other))
        }
        Err((_, work)) => {
            let mut low = low;
            if let Some(w) = work {
                add_work(&mut low.work, w);
            }
            (low, low_top, None)
        }
    }
}

/// `on`, the fit with the Mach correction started from a fit without it that
/// converged, or, when it did not converge, the same model's detection from the first window
/// (`Detector::run`, what `--mach-correction on` does) if that one wins
/// (`ChoiceFit::second_wins`: converged first, then the BIC), with the work of
/// both, and whether it won, within what the user's work limit `used.2` left
/// since `used.0` after `used.1` integrations of the fit without it. A start from the staircase can hold the
/// solver among the steps the drift should take up (a CL slope of -10 % through
/// NRLMSIS air, seed 2: 2 of the 4 steps kept, not converged; from the first
/// window: none, converged).
fn afresh_if_stalled(
    track: &Track,
    on_opts: &FitOptions,
    on: FitResult,
    used: (Instant, usize, WorkLimit),
    observer: Option<Arc<dyn FitObserver>>,
) -> (FitResult, bool) {
    if on.converged() {
        return (on, false);
    }
    let (started, off_work, limit) = used;
    let Some(share) = remaining(limit, off_work + on.work.integrations, started) else {
        return (on, false);
    };
    let o = FitOptions {
        work_limit: share,
        ..on_opts.clone()
    };
    match Detector::new(track, &o, observer).and_then(Detector::run) {
        Ok(mut fresh) => {
            let both = "the fits without and with the Mach correction together";
            name_the_users_limit(&mut fresh, share, limit, both);
            let take = ChoiceFit::second_wins(
                (&choice_fit(&on), false),
                (&choice_fit(&fresh), fresh.converged()),
            );
            (kept_of_two(on, fresh, take), take)
        }
        Err(_) => (on, false),
    }
}

/// The pending profile intervals of `off`, made and put in it.
fn finish_profiles(off: &mut FitResult, pending: Option<PendingProfiles<'_>>) {
    if let Some(p) = pending {
        p.profiles(off).apply(off);
    }
}

/// The drift screen before the fit with the Mach correction (`on_opts`) from
/// `off`, the fit without it (`without` its view in the choice): Err(the
/// choice) with the screen's work added to `off` where even the least BIC the
/// fit with it could reach, linearized at `off` (`Detector::drift_screen`),
/// loses by more than `SCREEN_MARGIN`; else the detector to run it with
/// (Err(None) where none could be made). Only for one drift asked (`drifts`
/// of them), the sigmas given and `off` converged.
fn screen_drift<'a>(
    track: &'a Track,
    on_opts: &'a FitOptions,
    off: &mut FitResult,
    (without, drifts): (ChoiceFit, usize),
    observer: Option<Arc<dyn FitObserver>>,
) -> Result<Detector<'a>, Option<MachChoice>> {
    if drifts != 1 || !off.converged() || off.goodness.sigma_source == SigmaSource::Estimated {
        return Err(None);
    }
    let mut d = Detector::new(track, on_opts, observer).map_err(|_| None)?;
    let prediction = d.drift_screen(off, observation_rows(off));
    let Some(p) = prediction.filter(|p| p.bic > without.bic + SCREEN_MARGIN) else {
        return Ok(d);
    };
    add_work(&mut off.work, d.work_done());
    let predicted = ChoiceFit {
        maneuvers: p.kept.count_ones() as usize,
        free_parameters: 0,
        effective_parameters: p.effective_parameters,
        chi2: p.chi2_obs,
        bic: p.bic,
    };
    Err(Some(MachChoice::screened_out(without, predicted)))
}

/// `--mach-correction auto`: the fit without the Mach correction and, when it
/// finds maneuvers, the fit with it, with the same weights and one work limit;
/// the one `MachChoice::decide` keeps, with the work of both.
fn choosing_mach(
    track: &Track,
    opts: &FitOptions,
    observer: Option<Arc<dyn FitObserver>>,
) -> Result<FitResult, Error> {
    let started = Instant::now();
    let with_mach = |enabled: bool, top_mach: Option<f64>, work_limit: WorkLimit| FitOptions {
        mach_correction: MachCorrectionOptions {
            enabled,
            auto: false,
            top_mach: top_mach.or(opts.mach_correction.top_mach),
            ..opts.mach_correction
        },
        work_limit,
        ..opts.clone()
    };
    // With the sigmas given, the fit without the correction leaves its profile
    // intervals pending: they run beside the fit with the correction, which reads
    // the fit without but not its intervals (two cores for what were two phases).
    let off_opts = with_mach(false, None, opts.work_limit);
    let (mut off, pending) = if needs_sigma_estimate(track, &off_opts) {
        (with_sigma(track, &off_opts, observer.clone())?, None)
    } else {
        let (off, pending) =
            Detector::new(track, &off_opts, observer.clone())?.run_before_profiles()?;
        (off, Some(pending))
    };
    let without = choice_fit(&off);
    // A fit without it that did not converge (a drift's staircase at the maneuver
    // cap, often) still asks the drift: the fit with it starts from it.
    let off_converged = off.converged();
    let skip = if without.maneuvers == 0 {
        Some("no maneuver without it: nothing a drift could explain")
    } else if !off_converged && off.goodness.sigma_source == SigmaSource::Estimated {
        Some("the fit without it did not converge")
    } else {
        None
    };
    if let Some(reason) = skip {
        finish_profiles(&mut off, pending);
        off.mach_choice = Some(MachChoice::without_only(without, reason));
        return Ok(off);
    }
    // The profiles beside the other fit only with work to spare: their work is
    // not yet in `off.work` when the other fit's share is taken, so a share under
    // `CONCURRENT_MIN_WORK` waits for them (the limit holds as before), and a
    // larger one leaves them a reserve.
    let pending = match pending {
        Some(p)
            if remaining(opts.work_limit, off.work.integrations, started)
                .is_none_or(|s| s.max_integrations < CONCURRENT_MIN_WORK) =>
        {
            finish_profiles(&mut off, Some(p));
            None
        }
        other => other,
    };
    let reserve = pending.as_ref().map_or(0, |_| PROFILE_RESERVE);
    let Some(share) = remaining(opts.work_limit, off.work.integrations + reserve, started) else {
        finish_profiles(&mut off, pending);
        off.mach_choice = Some(MachChoice::without_only(
            without,
            "no work left for the fit with it",
        ));
        return Ok(off);
    };
    // With the sigmas given, the fit with the correction starts from the one
    // without (`Detector::run_from`); an estimated sigma's fits start afresh.
    let tops = drift_tops(&switch_mach(&off));
    let on_opts = with_mach(true, tops[0], share);
    let second_observer = observer.clone();
    let fresh_observer = observer.clone();
    // The drift screen: the fit with it is not run where it cannot win.
    let o = observer.clone();
    let screen = screen_drift(track, &on_opts, &mut off, (without, tops.len()), o);
    let screened = match screen {
        Ok(d) => Some(d),
        Err(Some(choice)) => {
            finish_profiles(&mut off, pending);
            off.mach_choice = Some(choice.drifting_below(tops[0], None));
            return Ok(off);
        }
        Err(None) => None,
    };
    let on = if off.goodness.sigma_source == SigmaSource::Estimated {
        finish_profiles(&mut off, pending);
        with_sigma(track, &on_opts, observer)
    } else {
        let keep = |on: &FitResult| {
            MachChoice::decide(without, off_converged, choice_fit(on), on.converged())
                .mach_correction
        };
        let (profiles, on) = rayon::join(
            || pending.map(|p| p.profiles(&off)),
            || match screened.map_or_else(|| Detector::new(track, &on_opts, observer), Ok) {
                Err(e) => Err((e, None)),
                Ok(d) => d.run_from(&off, keep).map_err(|(e, work)| (e, Some(work))),
            },
        );
        if let Some(p) = profiles {
            p.apply(&mut off);
        }
        on.map_err(|(e, work)| {
            if let Some(work) = work {
                add_work(&mut off.work, work);
            }
            e
        })
    };
    let on = match on {
        Ok(on) => on,
        Err(e) => {
            off.mach_choice = Some(MachChoice::without_only(
                without,
                &format!("the fit with it failed: {e}"),
            ));
            return Ok(off);
        }
    };
    // Only from a staircase that converged: where the fit without it did not
    // either (a track the model misfits), a detection afresh would only spend
    // what is left of the work limit (the Shuttle-like fixture with its rolls at
    // a known 10 deg/s: 29 s and 4996 integrations instead of 1.4 s and 2022,
    // the same maneuvers).
    let (on, afresh) = if off.goodness.sigma_source == SigmaSource::Estimated || !off_converged {
        (on, false)
    } else {
        let used = (started, off.work.integrations, opts.work_limit);
        afresh_if_stalled(track, &on_opts, on, used, fresh_observer)
    };
    let (on, top_mach, other) = match tops.get(1) {
        Some(&top) => {
            let first = (on, tops[0]);
            let second = (started, top, second_observer);
            second_drift(track, opts, &off, first, second)
        }
        None => (on, tops[0], None),
    };
    let mut choice = MachChoice::decide(without, off_converged, choice_fit(&on), on.converged())
        .drifting_below(top_mach, other);
    if afresh && top_mach == tops[0] {
        choice.reason += "; the fit with it from the first window (started from the fit \
                          without it, it did not converge)";
    }
    let mut kept = kept_of_two(off, on, choice.mach_correction);
    kept.mach_choice = Some(choice);
    Ok(kept)
}
