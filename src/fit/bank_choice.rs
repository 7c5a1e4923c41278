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
//! the sigmas cannot explain), or the sigma is estimated from the residuals (a
//! misfit then cannot show), it is fitted with the bank free too, and a fit that
//! converged is kept before one that did not, else the one with the lower
//! Bayesian information criterion (`mach_choice::ChoiceFit`: the observations' χ²
//! plus k ln n, k the effective drivers, as the Mach choice's), the
//! χ² of both at one common scale: the zero-bank fit's misfit per degree of
//! freedom when it is above 1 (understated sigmas would otherwise shrink the
//! drivers' penalty), and with an estimated sigma the residuals' sum of squares
//! over the zero-bank fit's per degree of freedom. A track fitted well at zero bank
//! with its sigmas given is fitted exactly as `--bank zero` fits it.
//!
//! The fits are run by `fit::run`; this module only decides.

use serde::Serialize;

use super::mach_choice::ChoiceFit;

/// What `--bank auto` compared and chose.
#[derive(Clone, Debug, Serialize, PartialEq)]
pub struct BankChoice {
    /// Whether the kept fit has the bank fitted.
    pub bank_fitted: bool,
    /// Whether the fit at zero bank called for the one with the bank (whether or
    /// not that one could be run).
    pub tried: bool,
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
        return Some("the zero-bank fit did not converge".into());
    }
    if sigma_estimated {
        return Some("the sigma is estimated, so a misfit cannot show".into());
    }
    // NaN (no dof) is no misfit.
    if chi2_reduced > 1.0 + tolerance {
        return Some(format!(
            "the zero-bank fit misfits (chi2/dof {chi2_reduced:.3}, above 1 + {tolerance:.2})"
        ));
    }
    None
}

/// A BIC for the summary: 1 decimal, or 4 significant digits past a million.
fn bic_text(b: f64) -> String {
    if b.abs() < 1e6 {
        format!("{b:.1}")
    } else {
        format!("{b:.3e}")
    }
}

impl BankChoice {
    /// The fit at zero bank kept, for `reason` (the one with the bank not run),
    /// `tried` when it called for it.
    pub fn zero_only(zero: ChoiceFit, tried: bool, reason: &str) -> Self {
        BankChoice {
            bank_fitted: false,
            tried,
            zero,
            free: None,
            reason: reason.into(),
        }
    }

    /// The fit with the bank kept, the zero-bank fit having failed for `reason`.
    pub fn free_only(reason: &str) -> Self {
        BankChoice {
            bank_fitted: true,
            tried: true,
            zero: ChoiceFit::new(0, 0, f64::NAN, 2),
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
        let take_free = ChoiceFit::second_wins((&zero, zero_converged), (&free, free_converged));
        let side = |c: &ChoiceFit, converged: bool| {
            format!(
                "{} {}, {} drivers{}",
                c.maneuvers,
                if c.maneuvers == 1 {
                    "maneuver"
                } else {
                    "maneuvers"
                },
                c.free_parameters,
                if converged { "" } else { ", not converged" }
            )
        };
        let reason = format!(
            "{why}; BIC {} with the bank ({}) against {} at zero bank ({})",
            bic_text(free.bic),
            side(&free, free_converged),
            bic_text(zero.bic),
            side(&zero, zero_converged),
        );
        BankChoice {
            bank_fitted: take_free,
            tried: true,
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
        assert!(why_try_the_bank(true, 1.0, 0.1, true).is_some());
        assert!(why_try_the_bank(true, f64::NAN, 0.1, false).is_none());
    }
}
