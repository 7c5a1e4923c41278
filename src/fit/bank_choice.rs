//! `--bank auto` (docs/model.md, "Bank", "Choosing it"): whether a track's
//! vehicle banks, decided by the data.
//!
//! A vehicle that banks cannot be fitted at zero bank at all: even 1° of bank on
//! the thesis vehicle leaves 2 km of cross-track residual (χ²/dof 1700 at 0.05
//! km), 5° keeps the fit from converging. A vehicle that does not bank is fitted
//! best at zero bank: one driver fewer per segment, and a maneuver's test with 2
//! degrees of freedom instead of 3. So the track is fitted at zero bank first;
//! when that fit did not converge, or its χ²/dof is above 1 by more than the
//! report's tolerance (5 standard deviations of χ²/dof, at least 0.1: a misfit
//! the sigmas cannot explain; this test is void when the sigma is estimated from
//! the residuals), it is fitted with the bank free too, and the fit with the lower
//! Bayesian information criterion is kept (`mach_choice::ChoiceFit`: χ² at the
//! common weights plus k ln n), a fit that converged before one that did not. A
//! track fitted well at zero bank is fitted exactly as `--bank zero` fits it.
//!
//! The fits are run by `fit::run`; this module only decides.

use serde::Serialize;

use super::mach_choice::ChoiceFit;

/// What `--bank auto` compared and chose.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct BankChoice {
    /// Whether the kept fit has the bank fitted.
    pub bank_fitted: bool,
    /// The fit at zero bank.
    pub zero: ChoiceFit,
    /// The fit with the bank fitted (null when it was not run).
    pub free: Option<ChoiceFit>,
    /// Why, in words.
    pub reason: String,
}

/// Why the fit at zero bank calls for a fit with the bank: it did not converge,
/// or its χ²/dof `chi2_reduced` (over `dof`) is above 1 by more than
/// `tolerance` while the sigmas are given (`sigma_estimated` false). None: the
/// zero-bank fit stands.
pub fn why_try_the_bank(
    converged: bool,
    chi2_reduced: f64,
    tolerance: f64,
    sigma_estimated: bool,
) -> Option<String> {
    if !converged {
        return Some("the fit at zero bank did not converge".into());
    }
    // NaN (no dof) is no misfit.
    if !sigma_estimated && chi2_reduced > 1.0 + tolerance {
        return Some(format!(
            "the fit at zero bank misfits: chi2/dof {chi2_reduced:.3}, above 1 by more than {tolerance:.3}"
        ));
    }
    None
}

impl BankChoice {
    /// The fit at zero bank kept, for `reason` (the one with the bank not run).
    pub fn zero_only(zero: ChoiceFit, reason: &str) -> Self {
        BankChoice {
            bank_fitted: false,
            zero,
            free: None,
            reason: reason.into(),
        }
    }

    /// The choice between the fit at `zero` bank and the one with the bank `free`,
    /// tried because of `why`: one that converged before one that did not, then
    /// the lower BIC.
    pub fn decide(
        why: &str,
        zero: ChoiceFit,
        zero_converged: bool,
        free: ChoiceFit,
        free_converged: bool,
    ) -> Self {
        let take_free = if zero_converged != free_converged {
            free_converged
        } else {
            free.bic < zero.bic
        };
        let converged = |c: bool| if c { "" } else { ", did not converge" };
        let reason = format!(
            "{why}: BIC {:.1} with the bank fitted ({} maneuvers, {} drivers{}) against {:.1} at zero bank ({} maneuvers, {} drivers{})",
            free.bic,
            free.maneuvers,
            free.free_parameters,
            converged(free_converged),
            zero.bic,
            zero.maneuvers,
            zero.free_parameters,
            converged(zero_converged),
        );
        BankChoice {
            bank_fitted: take_free,
            zero,
            free: Some(free),
            reason,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_converged_fit_beats_one_that_did_not_and_else_the_lower_bic() {
        let a = ChoiceFit::new(0, 10, 5000.0, 4000);
        let b = ChoiceFit::new(0, 11, 4000.0, 4000);
        assert!(BankChoice::decide("x", a, false, b, true).bank_fitted);
        assert!(!BankChoice::decide("x", b, true, a, false).bank_fitted);
        assert!(BankChoice::decide("x", a, true, b, true).bank_fitted);
        assert!(!BankChoice::decide("x", b, true, a, true).bank_fitted);
        assert!(BankChoice::decide("x", a, false, b, false).bank_fitted);
    }

    #[test]
    fn only_a_misfit_or_no_convergence_calls_for_the_bank() {
        assert!(why_try_the_bank(false, 1.0, 0.1, false).is_some());
        assert!(why_try_the_bank(true, 1.2, 0.1, false).is_some());
        assert!(why_try_the_bank(true, 1.09, 0.1, false).is_none());
        // Overstated sigmas are no misfit; an estimated sigma tests nothing.
        assert!(why_try_the_bank(true, 0.2, 0.1, false).is_none());
        assert!(why_try_the_bank(true, 50.0, 0.1, true).is_none());
        assert!(why_try_the_bank(true, f64::NAN, 0.1, false).is_none());
    }
}
