//! `--mach-correction auto` (docs/model.md, "Mach correction", "Choosing it"):
//! whether a track's maneuvers are steps or a smooth drift of the aerodynamics
//! with Mach, decided by the data.
//!
//! The fit without the Mach correction finds the smallest steps, but takes a
//! drift for a staircase of steps; the fit with it takes up part of a small step
//! into the drift. So the track is fitted without the correction first (the
//! default, issue 24); when that finds maneuvers it is fitted with it too, started
//! from that fit, with the same weights; a fit that converged is kept before one
//! that did not, and of two that converged the one with the lower Bayesian
//! information criterion BIC = χ²_obs + (k_eff + m) ln(n) is kept (m the
//! maneuvers, their switch times charged twice: `ChoiceFit::charging_switch_times`): χ²_obs the
//! observations' χ² at the common weights (the priors' pseudo-observations left
//! out), k_eff the drivers the data determine (`Covariance::effective_parameters`,
//! the trace of the hat matrix over the observations: a coefficient its prior
//! holds counts nearly 0), n the weighted rows. Counting every coefficient of the
//! drift instead (issue 12's rule) let a piecewise-linear drift keep its staircase
//! of 5 to 6 false steps: the 30 free coefficients of the correction count 7 to 16
//! effective drivers on a 1-Hz track. A small step on a vehicle without a drift
//! still keeps the fit without the correction (`tests/mach_priors.rs`): the drift
//! takes it up only partly, and its χ² is worse.
//!
//! Where the maneuvers without the correction are below Mach 5, the drift asked
//! about is below Mach 5 only (`drift_tops`): a transonic bump's steps kept
//! against a drift over the whole flight, which is charged for its freedom at
//! hypersonic speeds these steps cannot use.
//!
//! The fits are run by `fit::run`; this module only compares them.

use serde::Serialize;

/// One of the two fits as the choice saw it.
#[derive(Clone, Copy, Debug, Serialize, PartialEq)]
pub struct ChoiceFit {
    /// Maneuvers it found.
    pub maneuvers: usize,
    /// Free drivers k.
    pub free_parameters: usize,
    /// The drivers the data determine (the priors' leverage taken off k:
    /// `Covariance::effective_parameters`): what the Mach choice's BIC counts.
    pub effective_parameters: f64,
    /// χ² at the common weights.
    pub chi2: f64,
    /// χ² + k ln(n), n the weighted rows (k the effective drivers in the Mach
    /// choice).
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
    /// The fit with it drifted below this Mach number only (every maneuver of
    /// the fit without it was below `mach_prior::HYPERSONIC_MACH`); null: over
    /// the whole flight.
    pub drift_below_mach: Option<f64>,
    /// Why, in words.
    pub reason: String,
}

impl ChoiceFit {
    /// A fit that found `maneuvers` with `free_parameters` drivers, χ² `chi2` at
    /// the common weights over `rows` weighted rows (at least 2 counted).
    pub fn new(maneuvers: usize, free_parameters: usize, chi2: f64, rows: usize) -> Self {
        Self::with_effective(
            maneuvers,
            free_parameters,
            free_parameters as f64,
            chi2,
            rows,
        )
    }

    /// This fit with each of its maneuvers' switch times charged once more
    /// ln(n): BIC = χ² + (k_eff + m) ln(n), m the maneuvers found (the Mach
    /// choice). A change point's time is not a regular parameter (the likelihood
    /// is not smooth in it, and the scan chose it as the best of every
    /// observation time: the largest of about n χ² values is near 2 ln n, where
    /// BIC charges a regular parameter ln n), so the changepoint literature charges
    /// its location about twice (the modified BIC of Zhang and Siegmund,
    /// Biometrics 63, 2007). Without it a staircase of 4 to 5 false steps kept the
    /// Mach choice from a CL slope of 10 % by a BIC of 4 to 7 (5 of 8 fits); the
    /// steps the choice must keep win by 80 and more (a small step on a vehicle
    /// without drift, the fixture's three).
    pub fn charging_switch_times(mut self, rows: usize) -> Self {
        self.bic += self.maneuvers as f64 * (rows.max(2) as f64).ln();
        self
    }

    /// Whether `second` is kept over `first` (each with whether it converged): a
    /// fit that converged before one that did not, else the lower BIC. The rule
    /// of both choices, the bank's and the Mach correction's.
    pub fn second_wins(first: (&ChoiceFit, bool), second: (&ChoiceFit, bool)) -> bool {
        if first.1 != second.1 {
            second.1
        } else {
            second.0.bic < first.0.bic
        }
    }

    /// [`ChoiceFit::new`] whose BIC counts `effective_parameters` drivers.
    pub fn with_effective(
        maneuvers: usize,
        free_parameters: usize,
        effective_parameters: f64,
        chi2: f64,
        rows: usize,
    ) -> Self {
        ChoiceFit {
            maneuvers,
            free_parameters,
            effective_parameters,
            chi2,
            bic: chi2 + effective_parameters * (rows.max(2) as f64).ln(),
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
            drift_below_mach: None,
            reason: reason.into(),
        }
    }

    /// The fit without the correction kept because the drift screen
    /// (`fit::drift_screen`) put the least BIC the fit with it could reach,
    /// `predicted` (its maneuvers, effective drivers, χ² and BIC), out of
    /// reach: the fit with it not run.
    pub fn screened_out(without: ChoiceFit, predicted: ChoiceFit) -> Self {
        let reason = format!(
            "not fitted with it: its least BIC predicted at the fit without it (linearized, over the subsets of the switches it could take up) {}",
            versus(&predicted, &without)
        );
        Self::without_only(without, &reason)
    }

    /// The choice between the fit `without` the correction and the one `with` it
    /// (`*_converged`: whether each converged): a fit that converged before one
    /// that did not, else the lower BIC; of two that did not, the one without.
    pub fn decide(
        without: ChoiceFit,
        without_converged: bool,
        with: ChoiceFit,
        with_converged: bool,
    ) -> Self {
        // Of two that did not converge, the one without: the model asked for.
        let take_on = with_converged
            && ChoiceFit::second_wins((&without, without_converged), (&with, with_converged));
        let reason = format!(
            "BIC {}{}",
            versus(&with, &without),
            match (without_converged, with_converged) {
                (true, true) => "",
                (true, false) => "; the fit with it did not converge",
                (false, true) => "; the fit without it did not converge",
                (false, false) => "; neither converged",
            }
        );
        MachChoice {
            mach_correction: take_on,
            without,
            with: Some(with),
            drift_below_mach: None,
            reason,
        }
    }

    /// This choice, its fit with the correction drifting below `top_mach` only
    /// (None: over the whole flight), and the `other` drift asked about (its top
    /// and BIC), if one was.
    pub fn drifting_below(
        mut self,
        top_mach: Option<f64>,
        other: Option<(Option<f64>, f64)>,
    ) -> Self {
        let span = |top: Option<f64>| {
            top.map_or("over the whole flight".to_string(), |m| {
                format!("below Mach {m} only")
            })
        };
        self.drift_below_mach = top_mach;
        if top_mach.is_some() || other.is_some() {
            self.reason = format!("the drift {}; {}", span(top_mach), self.reason);
        }
        if let Some((top, bic)) = other {
            self.reason = format!("{}; the drift {}: BIC {bic:.1}", self.reason, span(top));
        }
        self
    }
}

/// "B ({m} maneuvers, {k} effective drivers) against B' without (...)": the
/// two fits' BICs as the reasons give them.
fn versus(with: &ChoiceFit, without: &ChoiceFit) -> String {
    format!(
        "{:.1} ({} maneuvers, {:.1} effective drivers) against {:.1} without ({} maneuvers, {:.1} effective drivers)",
        with.bic,
        with.maneuvers,
        with.effective_parameters,
        without.bic,
        without.maneuvers,
        without.effective_parameters
    )
}

/// The Mach number of the fit `r` at each of its switches (from its flown
/// speed and its air's speed of sound, the Mach correction's spline).
pub fn switch_mach(r: &super::FitResult) -> Vec<f64> {
    use crate::model::{state::idx, MachCorrection};
    let earth = &r.propagator.earth;
    let sound = MachCorrection::sound_only(&earth.atmosphere);
    r.params
        .switches_s()
        .iter()
        .filter_map(|&t| r.sample_states(t, t, 1.0).first().copied())
        .map(|(_, x)| {
            let (sl, cl) = x[idx::LAT].sin_cos();
            let h_air = earth.air_altitude_km(x[idx::H], sl, cl).0;
            sound.ln_mach(x[idx::V], h_air).0.exp()
        })
        .collect()
}

/// The drifts `--mach-correction auto` asks about, in turn, given the Mach
/// numbers of the maneuvers the fit without it found (each the drift's top:
/// None over the whole flight). Below `mach_prior::HYPERSONIC_MACH` only when
/// every one of them is below it: in the transonic and supersonic range a body's
/// coefficients do drift, and a drift over the whole flight would be charged for
/// freedom these maneuvers cannot use (a transonic bump's three false steps kept
/// against it by a BIC of 28 to 41). Both, the one below first, when two or more
/// are below it and others above (a staircase there beside hypersonic steps);
/// else over the whole flight.
pub fn drift_tops(maneuver_mach: &[f64]) -> Vec<Option<f64>> {
    use super::mach_prior::HYPERSONIC_MACH;
    let below = maneuver_mach
        .iter()
        .filter(|&&m| m < HYPERSONIC_MACH)
        .count();
    let above = maneuver_mach.len() - below;
    match (below, above) {
        (0, _) => vec![None],
        (_, 0) => vec![Some(HYPERSONIC_MACH)],
        (2.., _) => vec![Some(HYPERSONIC_MACH), None],
        _ => vec![None],
    }
}

#[cfg(test)]
mod tests {
    use super::drift_tops;

    /// Below Mach 5 alone when every maneuver is; both when two or more are below
    /// and one above; the whole flight otherwise.
    #[test]
    fn the_drifts_asked_about_follow_the_maneuvers_mach_numbers() {
        assert_eq!(drift_tops(&[4.0, 1.6, 1.0]), vec![Some(5.0)]);
        assert_eq!(drift_tops(&[16.0, 4.0, 1.6]), vec![Some(5.0), None]);
        assert_eq!(drift_tops(&[20.0, 12.0, 4.6]), vec![None]);
        assert_eq!(drift_tops(&[20.0, 12.0]), vec![None]);
        assert_eq!(drift_tops(&[]), vec![None]);
    }
}
