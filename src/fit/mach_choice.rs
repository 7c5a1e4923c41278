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
//!
//! The two fits are run by `fit::run`; this module only compares them.

use serde::Serialize;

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
    /// A fit that found `maneuvers` with `free_parameters` drivers, χ² `chi2` at
    /// the common weights over `rows` weighted rows (at least 2 counted).
    pub fn new(maneuvers: usize, free_parameters: usize, chi2: f64, rows: usize) -> Self {
        ChoiceFit {
            maneuvers,
            free_parameters,
            chi2,
            bic: chi2 + free_parameters as f64 * (rows.max(2) as f64).ln(),
        }
    }
}

impl MachChoice {
    /// The fit without the correction kept, for `reason` (the one with it not run).
    pub fn without_only(without: ChoiceFit, reason: &str) -> Self {
        MachChoice {
            mach_correction: false,
            without,
            with: None,
            reason: reason.into(),
        }
    }

    /// The choice between the fit `without` the correction and the one `with` it
    /// (`with_converged`: whether that one converged): the lower BIC, a fit with it
    /// that did not converge never kept.
    pub fn decide(without: ChoiceFit, with: ChoiceFit, with_converged: bool) -> Self {
        let take_on = with_converged && with.bic < without.bic;
        let reason = format!(
            "BIC {:.1} with it ({} maneuvers, {} drivers) against {:.1} without ({} maneuvers, {} drivers){}",
            with.bic,
            with.maneuvers,
            with.free_parameters,
            without.bic,
            without.maneuvers,
            without.free_parameters,
            if with_converged {
                ""
            } else {
                "; the fit with it did not converge"
            }
        );
        MachChoice {
            mach_correction: take_on,
            without,
            with: Some(with),
            reason,
        }
    }
}
