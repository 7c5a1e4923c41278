//! `--mach-correction auto` (docs/model.md, "Mach correction", "Choosing it"):
//! whether a track's maneuvers are steps or a smooth drift of the aerodynamics
//! with Mach, decided by the data.
//!
//! The fit without the Mach correction finds the smallest steps (its detection
//! limit is ten times lower), but takes a drift for a staircase of steps; the fit
//! with it takes up part of a small step into the drift. So the track is fitted
//! without the correction first; when that finds maneuvers it is fitted with it
//! too, with the same weights, and the fit with the lower Bayesian information
//! criterion BIC = χ² + k ln(n) is kept (χ² at the common weights, the prior's
//! pseudo-observations included; k the free drivers, every coefficient of the
//! drift counted although its prior holds it; n the weighted rows). A staircase
//! of m false steps costs 3 m drivers (time, L/D, CD each) and still misfits the
//! drift between them; a real step that the drift would take up costs the
//! drift's 14 to 16 coefficients, ln(n) ≈ 8.5 each on a 1-Hz track, and a worse
//! χ². (With Akaike's 2 per driver instead, a 0.056 % CL step was lost to the
//! drift in 3 of 100 seeds, `tests/switch_intervals.rs`; a drift whose fit
//! without the correction makes only one or two false steps keeps them either
//! way.)

use std::sync::Arc;
use std::time::Instant;

use serde::Serialize;

use super::budget::WorkLimit;
use super::detector::fit_track_observed;
use super::observer::FitObserver;
use super::options::{FitOptions, MachCorrectionOptions};
use super::FitResult;
use crate::error::Error;

/// One of the two fits as the choice saw it.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct ChoiceFit {
    /// Maneuvers it found.
    pub maneuvers: usize,
    /// Free drivers k.
    pub free_parameters: usize,
    /// χ² at the common weights.
    pub chi2: f64,
    /// χ² + k ln(n), n the weighted rows.
    pub bic: f64,
}

/// What `--mach-correction auto` compared and chose.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct MachChoice {
    /// Whether the kept fit has the Mach correction.
    pub mach_correction: bool,
    /// The fit without it.
    pub without: ChoiceFit,
    /// The fit with it (null when it was not run).
    pub with: Option<ChoiceFit>,
    /// Why, in words.
    pub reason: String,
}

impl ChoiceFit {
    fn of(r: &FitResult) -> Self {
        let k = r.free.len();
        let chi2 = r.goodness.chi2_at_weights;
        let rows = (r.goodness.dof + k).max(2) as f64;
        ChoiceFit {
            maneuvers: r.detections.iter().flatten().count(),
            free_parameters: k,
            chi2,
            bic: chi2 + k as f64 * rows.ln(),
        }
    }
}

/// [`fit_track_observed`] with the Mach correction chosen by the data: see the
/// module's doc. The work limit holds for both fits together; the work of both is
/// the kept fit's.
pub fn fit_choosing(
    track: &crate::track::Track,
    opts: &FitOptions,
    observer: Option<Arc<dyn FitObserver>>,
) -> Result<FitResult, Error> {
    let started = Instant::now();
    let with_mach = |enabled: bool, work_limit: WorkLimit| FitOptions {
        mach_correction: MachCorrectionOptions {
            enabled,
            auto: false,
            ..opts.mach_correction
        },
        work_limit,
        ..opts.clone()
    };
    let off = fit_track_observed(track, &with_mach(false, opts.work_limit), observer.clone())?;
    let without = ChoiceFit::of(&off);
    let keep_off = |mut off: FitResult, reason: &str| {
        off.mach_choice = Some(MachChoice {
            mach_correction: false,
            without,
            with: None,
            reason: reason.into(),
        });
        off
    };
    if without.maneuvers == 0 {
        return Ok(keep_off(
            off,
            "no maneuver without it: nothing a drift could explain",
        ));
    }
    if !off.converged() {
        return Ok(keep_off(off, "the fit without it did not converge"));
    }
    let limit = opts.work_limit;
    let remaining = limit.max_integrations.saturating_sub(off.work.integrations);
    let time_left_s = limit.time_limit_s - started.elapsed().as_secs_f64();
    if remaining == 0 || time_left_s <= 0.0 {
        return Ok(keep_off(off, "no work left for the fit with it"));
    }
    let share = WorkLimit {
        max_integrations: remaining,
        time_limit_s: time_left_s,
    };
    let on = match fit_track_observed(track, &with_mach(true, share), observer) {
        Ok(on) => on,
        Err(e) => return Ok(keep_off(off, &format!("the fit with it failed: {e}"))),
    };
    let with = ChoiceFit::of(&on);
    let take_on = on.converged() && with.bic < without.bic;
    let reason = format!(
        "BIC {:.1} with it ({} maneuvers, {} drivers) against {:.1} without ({} maneuvers, {} drivers){}",
        with.bic,
        with.maneuvers,
        with.free_parameters,
        without.bic,
        without.maneuvers,
        without.free_parameters,
        if on.converged() {
            ""
        } else {
            "; the fit with it did not converge"
        }
    );
    let (mut kept, other) = if take_on { (on, off) } else { (off, on) };
    let (a, b) = (&mut kept.work, other.work);
    a.iterations += b.iterations;
    a.model_evaluations += b.model_evaluations;
    a.integrations += b.integrations;
    a.rhs_evaluations += b.rhs_evaluations;
    kept.mach_choice = Some(MachChoice {
        mach_correction: take_on,
        without,
        with: Some(with),
        reason,
    });
    Ok(kept)
}
