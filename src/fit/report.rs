//! The fit report (docs/formats.md, "Fit report JSON"): what the vehicle is, the
//! maneuvers with their uncertainties, the schedule, the initial state and how the
//! fit went. The field names documented there are stable; new fields may be added.
//!
//! The report is a view of a [`FitResult`]: where the result has a type for a
//! thing (a detection, an edited point, a scan, the work), the report serializes it.

use std::fmt::Write;

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use super::editing::EditedPoint;
use super::options::{FitOptions, SigmaSource};
use super::profile::{ChangeInterval, IntervalEnd, SwitchProfile};
use super::result::{Detection, FitResult, SegmentSigmas, Work};
use super::scan::ScanResult;
use crate::model::state::idx;
use crate::views::{SegmentView, StateView, TimedState};

/// One segment of the fitted schedule (CL and CD at the fixed m/S; L/D and the
/// ballistic coefficient independent of it), with its 1-sigma.
#[derive(Clone, Debug, Serialize)]
pub struct SegmentReport {
    /// The segment.
    #[serde(flatten)]
    pub segment: SegmentView,
    /// 1-sigma.
    pub sigma: SegmentSigmas,
    /// The L/D the segment flew: the mean over its span of its L/D times the
    /// Mach correction's factor (its `lift_to_drag` without the correction, which
    /// with it is the L/D at the anchor's Mach number; `fit::aero`).
    pub flown_lift_to_drag: f64,
    /// Its 1-sigma.
    pub sigma_flown_lift_to_drag: f64,
}

/// 1-sigma of a maneuver's quantities (null where unbounded).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct ManeuverSigma {
    /// Switch time (s).
    #[serde(deserialize_with = "crate::messages::number_or_null")]
    #[schemars(with = "crate::messages::Nullable<f64>")]
    pub t_s: f64,
    /// L/D before.
    #[serde(deserialize_with = "crate::messages::number_or_null")]
    #[schemars(with = "crate::messages::Nullable<f64>")]
    pub lift_to_drag_before: f64,
    /// L/D after.
    #[serde(deserialize_with = "crate::messages::number_or_null")]
    #[schemars(with = "crate::messages::Nullable<f64>")]
    pub lift_to_drag_after: f64,
    /// Change of L/D (absolute, after − before).
    #[serde(deserialize_with = "crate::messages::number_or_null")]
    #[schemars(with = "crate::messages::Nullable<f64>")]
    pub lift_to_drag_change: f64,
    /// Ballistic coefficient before (kg/m²).
    #[serde(deserialize_with = "crate::messages::number_or_null")]
    #[schemars(with = "crate::messages::Nullable<f64>")]
    pub ballistic_coefficient_before_kg_m2: f64,
    /// Ballistic coefficient after (kg/m²).
    #[serde(deserialize_with = "crate::messages::number_or_null")]
    #[schemars(with = "crate::messages::Nullable<f64>")]
    pub ballistic_coefficient_after_kg_m2: f64,
    /// Change of bank (deg; 0 when the bank is not fitted; absent in logs before
    /// the bank was fitted).
    #[serde(default, deserialize_with = "crate::messages::number_or_null")]
    #[schemars(with = "crate::messages::Nullable<f64>")]
    pub bank_change_deg: f64,
}

/// What a maneuver changed, by the rule of docs/model.md ("Maneuver kinds"): a
/// significant change of bank (more than three sigmas and 1°) is a roll reversal
/// when the lift's lateral component changes sign, the bank at least 5° from the
/// vertical plane (0° or 180°) on either side, and a bank change otherwise; else a
/// significant change of |L/D| (more than three sigmas) is a lift change; else the
/// drag changed.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum ManeuverKind {
    /// The bank changed sign: the lift rolled through the vertical.
    RollReversal,
    /// The bank changed.
    BankChange,
    /// |L/D| changed, the bank did not.
    LiftChange,
    /// Neither the bank nor |L/D| changed significantly: the drag did.
    DragChange,
}

impl ManeuverKind {
    /// The rule of the type's doc. Angles in degrees; the sigmas are those of the
    /// changes (0 for the bank when it is not fitted).
    pub fn of(
        bank_before_deg: f64,
        bank_after_deg: f64,
        sigma_bank_change_deg: f64,
        lift_to_drag_change: f64,
        sigma_lift_to_drag_change: f64,
    ) -> Self {
        let bank_change = wrap_deg(bank_after_deg - bank_before_deg);
        if bank_change.abs() >= 1.0 && bank_change.abs() > 3.0 * sigma_bank_change_deg {
            // From the vertical plane (0° or 180°): a reversal must leave it on
            // both sides by 5°, so a roll through ±180° by a degree or two is not.
            let off_vertical = |b: f64| {
                let w = wrap_deg(b).abs();
                w.min(180.0 - w)
            };
            if bank_before_deg.to_radians().sin() * bank_after_deg.to_radians().sin() < 0.0
                && off_vertical(bank_before_deg).min(off_vertical(bank_after_deg)) >= 5.0
            {
                ManeuverKind::RollReversal
            } else {
                ManeuverKind::BankChange
            }
        } else if lift_to_drag_change.abs() > 3.0 * sigma_lift_to_drag_change {
            ManeuverKind::LiftChange
        } else {
            ManeuverKind::DragChange
        }
    }

    /// The words of the summary.
    pub fn words(self) -> &'static str {
        match self {
            ManeuverKind::RollReversal => "roll reversal",
            ManeuverKind::BankChange => "bank change",
            ManeuverKind::LiftChange => "lift change",
            ManeuverKind::DragChange => "drag change",
        }
    }
}

/// An angle difference wrapped to (−180, 180] (deg).
pub fn wrap_deg(d: f64) -> f64 {
    let w = d.rem_euclid(360.0);
    if w > 180.0 {
        w - 360.0
    } else {
        w
    }
}

/// One detected maneuver (a switch of the schedule): the report's `maneuvers[]`,
/// and the run log's `reentry.Maneuver` on `/maneuvers` (`runlog::MANEUVERS`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct ManeuverReport {
    /// Switch time (s).
    pub t_s: f64,
    /// The switch time in UTC, when the track gave UTC times.
    #[serde(deserialize_with = "crate::messages::present")]
    #[schemars(with = "crate::messages::Nullable<String>")]
    pub time_utc: Option<String>,
    /// Its 1-sigma (s), from the curvature of χ² at the solution (the covariance).
    #[serde(deserialize_with = "crate::messages::number_or_null")]
    #[schemars(with = "crate::messages::Nullable<f64>")]
    pub sigma_s: f64,
    /// The profile-likelihood 95 % interval of the switch time (s): where χ² with
    /// the switch held there and every other driver refitted rises by 3.84
    /// (fit::profile). May be asymmetric; `profile.limited_by` says when a
    /// neighbouring switch or the track's end stops it. None for a switch given on
    /// the command line, or when the fit did not converge (and absent in logs
    /// before the intervals).
    #[serde(default)]
    pub interval_95_s: Option<[f64; 2]>,
    /// The 68 % interval (a rise of 1) (s).
    #[serde(default)]
    pub interval_68_s: Option<[f64; 2]>,
    /// How the intervals were found, and the L/D and ballistic-coefficient changes
    /// over the switch time's interval (absent in logs before the profiles).
    #[serde(default)]
    pub profile: Option<SwitchProfile>,
    /// Altitude there (km, above the model's altitude datum: the sphere or WGS-84).
    pub alt_km: f64,
    /// Speed there (km/s).
    pub v_km_s: f64,
    /// L/D before.
    pub lift_to_drag_before: f64,
    /// L/D after.
    pub lift_to_drag_after: f64,
    /// Relative L/D change (after/before − 1).
    #[serde(deserialize_with = "crate::messages::number_or_null")]
    #[schemars(with = "crate::messages::Nullable<f64>")]
    pub lift_to_drag_change_rel: f64,
    /// Ballistic coefficient before (kg/m²).
    pub ballistic_coefficient_before_kg_m2: f64,
    /// Ballistic coefficient after (kg/m²).
    pub ballistic_coefficient_after_kg_m2: f64,
    /// Bank before (deg; 0 when the bank is not fitted; absent in logs before the
    /// bank was fitted).
    #[serde(default)]
    pub bank_before_deg: f64,
    /// Bank after (deg).
    #[serde(default)]
    pub bank_after_deg: f64,
    /// Change of bank, after − before wrapped to (−180, 180] (deg).
    #[serde(default)]
    pub bank_change_deg: f64,
    /// What changed (`ManeuverKind`'s rule); absent in logs before the kinds.
    #[serde(default)]
    pub kind: Option<ManeuverKind>,
    /// 1-sigma.
    pub sigma: ManeuverSigma,
    /// The tests that accepted it; null for a switch given on the command line.
    #[serde(deserialize_with = "crate::messages::present")]
    #[schemars(with = "crate::messages::Nullable<Detection>")]
    pub statistic: Option<Detection>,
}

impl ManeuverReport {
    /// One line for a log and a replay: the time with its sigma and 95 %
    /// interval, the altitude, the L/D before and after, and, when a bank was
    /// fitted (either side non-zero), the bank before and after and the kind.
    pub fn log_line(&self) -> String {
        let sigma = if self.sigma_s.is_finite() {
            format!("{:.3}", self.sigma_s)
        } else {
            "unbounded".into()
        };
        let interval = self.interval_95_s.map_or(String::new(), |[lo, hi]| {
            format!(" (95 % [{lo:.3}, {hi:.3}])")
        });
        let bank = if self.bank_before_deg != 0.0 || self.bank_after_deg != 0.0 {
            format!(
                ", bank {:.2} -> {:.2} deg{}",
                self.bank_before_deg,
                self.bank_after_deg,
                self.kind
                    .map_or(String::new(), |k| format!(", {}", k.words()))
            )
        } else {
            String::new()
        };
        format!(
            "maneuver at t = {:.3} ± {sigma} s{interval}, h = {:.2} km: L/D {:.4} -> {:.4}{bank}",
            self.t_s, self.alt_km, self.lift_to_drag_before, self.lift_to_drag_after
        )
    }
}

/// The fitted state at the first track time (altitude above the model's datum),
/// with its 1-sigma.
#[derive(Clone, Debug, Serialize)]
pub struct StateReport {
    /// Time and state.
    #[serde(flatten)]
    pub at: TimedState,
    /// 1-sigma.
    pub sigma: StateView,
}

/// How the fit went.
#[derive(Clone, Debug, Serialize)]
pub struct FitStats {
    /// RMS of the position residuals over all axes and the kept points (km).
    pub rms_km: f64,
    /// χ² with the sigmas used.
    pub chi2: f64,
    /// χ² / degrees of freedom.
    pub chi2_reduced: f64,
    /// Degrees of freedom.
    pub dof: usize,
    /// Observed points.
    pub points: usize,
    /// Free parameters.
    pub free_parameters: usize,
    /// Rank of the Jacobian at the solution.
    pub jacobian_rank: usize,
    /// The work done.
    #[serde(flatten)]
    pub work: Work,
    /// argmin's termination reason of the last run.
    pub termination: String,
    /// Drivers a bound stopped in the last run.
    pub at_bound: Vec<String>,
}

/// The sigmas the fit used.
#[derive(Clone, Debug, Serialize)]
pub struct SigmaReport {
    /// "file", "command line", "command line (radar options) and file" or
    /// "estimated".
    pub source: String,
    /// The estimated common sigma when none was given (km).
    pub estimated_km: Option<f64>,
}

/// The detection test and its settings.
#[derive(Clone, Debug, Serialize)]
pub struct DetectionReport {
    /// What the test is.
    pub test: String,
    /// Requested false-alarm probability per scan.
    pub false_alarm: f64,
    /// Most maneuvers allowed.
    pub max_maneuvers: usize,
    /// The last scan's best candidate, the one that stopped the detection (absent
    /// if the maximum was reached or no candidate could be tested).
    pub final_scan: Option<ScanResult>,
}

/// A parameter driver at the solution.
#[derive(Clone, Debug, Serialize)]
pub struct DriverReport {
    /// Name (`v_km_s`, `lift_to_drag[1]`, `ln_cd[2]`, `switch[0]_s`, `density[4]`, ...).
    pub name: String,
    /// Value (units in the name; CL and CD dimensionless).
    pub value: f64,
    /// 1-sigma (0 when fixed).
    pub sigma: f64,
    /// Fitted (true) or held (false).
    pub free: bool,
}

/// The whole report.
#[derive(Clone, Debug, Serialize)]
pub struct FitReport {
    /// Tool and version.
    pub tool: String,
    /// The track file.
    pub track_file: String,
    /// What the track measured.
    pub measurements: String,
    /// UTC of t = 0 (the first observation) when the track gave UTC times.
    pub epoch_utc: Option<String>,
    /// Whether the final least squares converged.
    pub converged: bool,
    /// Maneuvers, by time.
    pub maneuvers: Vec<ManeuverReport>,
    /// Segments, one more than maneuvers.
    pub segments: Vec<SegmentReport>,
    /// The fitted state at the first track time.
    pub initial_state: StateReport,
    /// Fit statistics.
    pub fit: FitStats,
    /// Sigmas.
    pub sigma: SigmaReport,
    /// The detection test.
    pub detection: DetectionReport,
    /// m/S that fixes the scale of CL and CD (kg/m²).
    pub mass_per_area_kg_m2: f64,
    /// "correct" or "thesis".
    pub heading_rate: String,
    /// Whether each segment's bank was fitted ("free") or held at zero ("zero").
    pub bank: super::options::BankFit,
    /// With `--bank auto` (the default): the fits compared and which was kept, why.
    pub bank_choice: Option<super::bank_choice::BankChoice>,
    /// The roll rate the bank changes were flown at, when they were flown as
    /// rolls (`--roll-rate`); none: they stepped.
    pub roll_rate: Option<RollRateReport>,
    /// The models the track was fitted with.
    pub model: ModelReport,
    /// The air: base model, the density correction and what the fit made of it.
    pub atmosphere: super::air::AtmosphereReport,
    /// The Mach correction of the aerodynamics: its factors against Mach.
    pub aerodynamics: super::aero::AerodynamicsReport,
    /// The predicted impact (with `--predict-impact`), assuming no further maneuver.
    pub impact: Option<crate::fit::impact::ImpactPrediction>,
    /// Why no impact was predicted, when one was asked for and none could be.
    pub impact_error: Option<String>,
    /// Observations edited out as outliers (robust editing, see `fit::editing`):
    /// time, line in the track file (0 if not from a file) and score
    /// (|residual − neighbours' median| in robust standard deviations).
    pub edited_points: Vec<EditedPoint>,
    /// Every driver.
    pub drivers: Vec<DriverReport>,
    /// Things the analyst should know.
    pub notes: Vec<String>,
}

/// The roll rate of a fit that flies its bank changes as rolls (docs/model.md,
/// "Rolls flown by the fit").
#[derive(Clone, Debug, Serialize)]
pub struct RollRateReport {
    /// The rate (deg/s).
    pub deg_s: f64,
    /// Its 1-sigma (deg/s; 0 when known), from the roll time's by the delta
    /// method: σ(ω) = σ(τ)/τ².
    pub sigma_deg_s: f64,
    /// The driver: the roll time per radian (s/rad).
    pub s_per_rad: f64,
    /// Its 1-sigma (s/rad).
    pub sigma_s_per_rad: f64,
    /// Estimated (true) or known (false).
    pub free: bool,
    /// Whether the track cannot tell the rolls from steps: the roll time within
    /// 2 sigma of the shortest the fit flies (`params::ROLL_MIN_S_PER_RAD`, a
    /// step). The rate is then a lower limit at most, not a measurement.
    pub like_a_step: bool,
}

impl RollRateReport {
    /// The roll rate of `res`, if it flew rolls.
    fn of(res: &FitResult) -> Option<Self> {
        let p = &res.params;
        let (c, tau) = (p.col_roll()?, p.roll_s_per_rad?);
        let sigma = res.sigma_of(c);
        Some(RollRateReport {
            deg_s: (1.0 / tau).to_degrees(),
            sigma_deg_s: (sigma / (tau * tau)).to_degrees(),
            s_per_rad: tau,
            sigma_s_per_rad: sigma,
            free: res.free.contains(&c),
            like_a_step: res.free.contains(&c)
                && tau - super::params::ROLL_MIN_S_PER_RAD <= 2.0 * sigma,
        })
    }
}

/// The planet of the fit's model.
#[derive(Clone, Debug, Serialize)]
pub struct ModelReport {
    /// Sphere radius (km).
    pub earth_radius_km: f64,
    /// "constant g = …" or "inverse-square mu = …".
    pub gravity: String,
    /// Atmosphere model.
    pub atmosphere: String,
    /// Earth rotation rate (rad/s), 0 for the non-rotating Earth.
    pub rotation_rad_s: f64,
    /// "sphere" or "wgs84": what the air's altitude and the ground refer to.
    pub altitude_datum: String,
}

impl ModelReport {
    /// Describes `earth`.
    pub fn of(earth: &crate::model::Earth) -> Self {
        use crate::model::Gravity;
        ModelReport {
            earth_radius_km: earth.radius_km,
            gravity: match earth.gravity {
                Gravity::Constant { g_km_s2 } => format!("constant g = {g_km_s2} km/s^2"),
                Gravity::InverseSquare { mu_km3_s2 } => {
                    format!("inverse-square mu = {mu_km3_s2} km^3/s^2")
                }
            },
            atmosphere: earth.atmosphere.describe(),
            rotation_rad_s: earth.rotation_rad_s,
            altitude_datum: match earth.altitude_datum {
                crate::model::AltitudeDatum::Sphere => "sphere".into(),
                crate::model::AltitudeDatum::Wgs84 => "wgs84".into(),
            },
        }
    }
}

/// The fitted schedule's segments with their sigmas.
fn segments(res: &FitResult) -> Vec<SegmentReport> {
    let p = &res.params;
    let ms = res.propagator.vehicle.mass_per_area_kg_m2;
    (0..p.n_segments())
        .map(|j| {
            let (start, end) = p.segment_span_s(j, res.run.t_end());
            let (flown, sigma_flown) = super::aero::flown_lift_to_drag(res, j);
            SegmentReport {
                segment: SegmentView::new(start, end, p.aero(j), ms),
                sigma: res.segment_sigmas(j),
                flown_lift_to_drag: flown,
                sigma_flown_lift_to_drag: sigma_flown,
            }
        })
        .collect()
}

/// Each switch as a maneuver: where the flight was, the change of L/D and beta
/// across it, their sigmas and the tests that accepted it.
fn maneuvers(res: &FitResult, segments: &[SegmentReport]) -> Vec<ManeuverReport> {
    let p = &res.params;
    let earth = &res.propagator.earth;
    let mut buf = vec![0.0; res.run.dim()];
    p.switches_s()
        .iter()
        .enumerate()
        .map(|(k, &t)| {
            let mut hint = 0;
            res.run.eval(t, &mut hint, &mut buf);
            let (before, after) = (&segments[k], &segments[k + 1]);
            let (e0, e1) = (p.aero(k).lift_to_drag(), p.aero(k + 1).lift_to_drag());
            let (sl, cl) = buf[idx::LAT].sin_cos();
            let profile = res.switch_profiles.get(k).copied().flatten();
            ManeuverReport {
                t_s: t,
                time_utc: res
                    .epoch_utc
                    .as_deref()
                    .and_then(|e| crate::track::utc_at(e, t)),
                sigma_s: res.sigma_of(p.col_switch(k)),
                interval_95_s: profile.map(|q| q.interval_95_s),
                interval_68_s: profile.map(|q| q.interval_68_s),
                profile,
                alt_km: earth.air_altitude_km(buf[idx::H], sl, cl).0,
                v_km_s: buf[idx::V],
                lift_to_drag_before: before.segment.lift_to_drag,
                lift_to_drag_after: after.segment.lift_to_drag,
                lift_to_drag_change_rel: e1 / e0 - 1.0,
                ballistic_coefficient_before_kg_m2: before.segment.ballistic_coefficient_kg_m2,
                ballistic_coefficient_after_kg_m2: after.segment.ballistic_coefficient_kg_m2,
                bank_before_deg: before.segment.bank_deg,
                bank_after_deg: after.segment.bank_deg,
                bank_change_deg: wrap_deg(after.segment.bank_deg - before.segment.bank_deg),
                kind: Some(ManeuverKind::of(
                    before.segment.bank_deg,
                    after.segment.bank_deg,
                    res.sigma_bank_change_deg(k),
                    after.segment.lift_to_drag - before.segment.lift_to_drag,
                    res.sigma_lift_to_drag_change(k),
                )),
                sigma: ManeuverSigma {
                    t_s: res.sigma_of(p.col_switch(k)),
                    lift_to_drag_before: before.sigma.lift_to_drag,
                    lift_to_drag_after: after.sigma.lift_to_drag,
                    lift_to_drag_change: res.sigma_lift_to_drag_change(k),
                    ballistic_coefficient_before_kg_m2: before.sigma.ballistic_coefficient_kg_m2,
                    ballistic_coefficient_after_kg_m2: after.sigma.ballistic_coefficient_kg_m2,
                    bank_change_deg: res.sigma_bank_change_deg(k),
                },
                statistic: res.detections[k],
            }
        })
        .collect()
}

/// The fitted state at the first track time, its altitude above the datum.
fn initial_state(res: &FitResult) -> StateReport {
    let p = &res.params;
    let x = &p.x0;
    let (sl, cl) = x[idx::LAT].sin_cos();
    let alt_km = res.propagator.earth.air_altitude_km(x[idx::H], sl, cl).0;
    let sigma: [f64; 6] = std::array::from_fn(|i| res.sigma_of(i));
    StateReport {
        at: TimedState {
            t_s: p.t0_s,
            state: StateView::of(x, alt_km),
        },
        sigma: StateView::of(&sigma, sigma[idx::H]),
    }
}

impl StateReport {
    /// The fitted state at `t_s` inside the track (the altitude above the datum),
    /// with its 1-sigma from [`FitResult::state_covariance_at`] (infinite where a
    /// driver it depends on is not determined): what `watch` reports at the last
    /// point of each look. None for a fit without sensitivities.
    pub fn at(res: &FitResult, t_s: f64) -> Option<StateReport> {
        let (x, c) = res.state_covariance_at(t_s)?;
        let (sl, cl) = x[idx::LAT].sin_cos();
        let alt_km = res.propagator.earth.air_altitude_km(x[idx::H], sl, cl).0;
        let sigma: [f64; 6] = std::array::from_fn(|i| {
            let v = c[(i, i)];
            if v.is_nan() {
                f64::INFINITY
            } else {
                v.max(0.0).sqrt()
            }
        });
        Some(StateReport {
            at: TimedState {
                t_s,
                state: StateView::of(&x, alt_km),
            },
            sigma: StateView::of(&sigma, sigma[idx::H]),
        })
    }
}

/// RMS of the position residuals over all axes and the points the fit kept (not
/// the edited outliers) (km).
fn rms_km(res: &FitResult) -> f64 {
    let (sum, n) = position_sum_of_squares(res);
    (sum / n.max(1) as f64).sqrt()
}

/// The sum of the squared position residuals (km²) over all axes and the points
/// the fit kept, and how many values it sums.
pub(crate) fn position_sum_of_squares(res: &FitResult) -> (f64, usize) {
    let edited = res.residuals.edited_mask();
    let kept: Vec<&[f64; 3]> = res
        .residuals
        .km
        .iter()
        .zip(&edited)
        .filter(|(_, &e)| !e)
        .map(|(r, _)| r)
        .collect();
    (
        kept.iter().copied().flatten().map(|v| v * v).sum::<f64>(),
        3 * kept.len(),
    )
}

/// How far χ²/dof may be from 1 before the fit says so: 5 standard deviations of
/// χ²/dof for `dof` degrees of freedom (√(2/dof)), and at least 0.1 (a model that
/// is 5 % off in its sigmas is no news).
pub(crate) fn chi2_tolerance(dof: usize) -> f64 {
    (5.0 * (2.0 / dof.max(1) as f64).sqrt()).max(0.1)
}

/// Whether χ²/dof = `chi2r` is farther from 1 than [`chi2_tolerance`].
fn chi2_far_from_one(chi2r: f64, dof: usize) -> bool {
    !((chi2r - 1.0).abs() <= chi2_tolerance(dof))
}

/// The step model's limit on a bank change (docs/model.md, "Finite rolls"), when
/// the maneuvers have one, with the Mach correction kept (`mach_on`) or not:
/// measured by `tests/bank_fit.rs`
/// (`a_finite_roll_biases_the_step_model_as_documented`); or, when the bank
/// changes were flown as rolls, at what rate.
fn roll_note(
    maneuvers: &[ManeuverReport],
    rate: Option<&RollRateReport>,
    mach_on: bool,
) -> Option<String> {
    let banked = maneuvers.iter().any(|m| {
        matches!(
            m.kind,
            Some(ManeuverKind::RollReversal | ManeuverKind::BankChange)
        )
    });
    if let Some(r) = rate {
        return banked.then(|| {
            let rate = if !r.free {
                format!("the known {:.2} deg/s", r.deg_s)
            } else if r.like_a_step {
                format!(
                    "a rate the track cannot tell from a step ({} deg/s, its roll time within 2 sigma of none)",
                    pm(r.deg_s, r.sigma_deg_s)
                )
            } else {
                format!("{} deg/s, estimated with the rest", pm(r.deg_s, r.sigma_deg_s))
            };
            format!("Bank changes are flown as rolls centred on their switch times at {rate}: a bank change's time is its roll's midpoint (docs/model.md, \"Rolls flown by the fit\").")
        });
    }
    banked.then(|| {
        let limit = if mach_on {
            "the Mach correction kept by this fit takes up part of the pulse of vertical lift a roll that takes time flies and no step can (a 60 deg reversal at 10 deg/s is then found +0.07 s from its midpoint, its interval holding it in 39 of 40), so part of the fitted Mach drift may be the roll's"
        } else {
            "a roll that takes time is found 6 to 8 % of its duration after its midpoint, outside the switch time's sigma and 95 % interval (a 60 deg reversal at 10 deg/s: +0.41 s, its interval holding the midpoint in 3 of 40)"
        };
        format!("Bank changes are fitted as steps: {limit}; a slow roll may add a false lift or drag change after it (docs/model.md, \"Finite rolls\"; --roll-rate free flies the rolls).")
    })
}

/// What the analyst should know about this fit.
fn notes(res: &FitResult, rms_km: f64, max_maneuvers: usize) -> Vec<String> {
    let p = &res.params;
    let ms = res.propagator.vehicle.mass_per_area_kg_m2;
    let g = &res.goodness;
    let mut notes = vec![format!(
        "Only CD S/m and CL S/m are observable: CL and CD are given at m/S = {ms} kg/m²; L/D and the ballistic coefficient do not depend on that choice."
    )];
    if g.sigma_source == SigmaSource::Estimated {
        notes.push(format!(
            "No measurement sigma was given (file or --sigma-km): a common sigma of {:.4} km was estimated from the residuals.",
            g.sigma_estimate_km.unwrap_or(f64::NAN)
        ));
    }
    let chi2r = g.chi2_reduced();
    if g.sigma_source != SigmaSource::Estimated && chi2_far_from_one(chi2r, g.dof) {
        // A track read in the default datum that fits badly was most often written
        // on the model sphere without its `# datum:` line.
        let silent_datum = res
            .notes
            .iter()
            .any(|n| n.starts_with("Datum: wgs84") && n.contains("read as WGS-84"));
        // A round-trip range read as one-way puts the vehicle twice as far.
        let two_way = res
            .notes
            .iter()
            .find(|n| n.starts_with(crate::ccsds::tdm::TWO_WAY_NOTE))
            .map(|n| {
                if n.contains("--two-way-range round-trip)") {
                    "; the TDM's two-way ranges were halved as round trips: if they are one-way distances, give --two-way-range half"
                } else {
                    "; the TDM's two-way ranges were read as one-way distances: if the file writes the round trip (2 rho, as beyond does), give --two-way-range round-trip"
                }
            });
        notes.push(format!(
            "WARNING: chi2/dof = {chi2r:.3} with {} dof is far from 1 (by more than {:.2}): the sigmas given do not describe the residuals (rms {rms_km:.4} km), or the model does not fit this track{}{}. The uncertainties are scaled by sqrt(chi2/dof), but a poor fit makes them unreliable.",
            g.dof,
            chi2_tolerance(g.dof),
            if silent_datum {
                "; the track says no datum and was read as WGS-84: if its positions are on the model sphere (what synth writes), give --geodetic sphere"
            } else {
                ""
            },
            if chi2r > 1.0 { two_way.unwrap_or("") } else { "" }
        ));
        // A lateral force the model lacks (the Earth's rotation, a wrong datum)
        // is taken up in part by a bank: --bank auto keeps the better misfit.
        if chi2r > 1.0 + chi2_tolerance(g.dof)
            && res.bank_choice.as_ref().is_some_and(|c| c.bank_fitted)
        {
            notes.push(format!(
                "WARNING: --bank auto fitted the bank, and the fit with it still misfits (chi2/dof {chi2r:.3}): a bank can stand in for a lateral force the model lacks (the Earth's rotation, a wrong datum), so the banks reported may be that and not the vehicle's."
            ));
        }
    }
    let cov = &res.covariance;
    if cov.jacobian_rank < res.free.len() {
        let names: Vec<String> = cov.unobservable.iter().map(|&c| p.name(c)).collect();
        notes.push(format!(
            "The Jacobian has rank {} for {} free drivers: the data do not determine {}; their sigmas (and those of L/D, beta or maneuvers that depend on them) are reported as unbounded (null in JSON, inf in this summary).",
            cov.jacobian_rank,
            res.free.len(),
            if names.is_empty() {
                "some combination of drivers".to_string()
            } else {
                names.join(", ")
            }
        ));
    }
    let conv = &res.convergence;
    if !conv.at_bound.is_empty() {
        notes.push(format!(
            "Drivers stopped at a bound: {}.",
            conv.at_bound.join(", ")
        ));
    }
    if !conv.converged {
        notes.push(format!("The fit did not converge: {}.", conv.termination));
    }
    if let Some(prior) = &res.density_prior {
        notes.push(format!(
            "The density correction is fitted (prior sd {:.2} in ln rho, correlation {:.0} km): a density error scales lift and drag alike, so the absolute ballistic coefficient is known only as well as the air is, and its sigma includes the prior's; L/D is not affected, and maneuvers are tested by their L/D change.",
            prior.sigma_ln, prior.correlation_km
        ));
    }
    if let Some(prior) = &res.mach_prior {
        notes.push(format!(
            "The Mach correction is fitted (prior sd {:.2} in ln CD and ln L/D, correlation {} in ln Mach): each segment's CL, CD and L/D are its coefficients at Mach {:.1}, where the factors are one; a segment flown far from that Mach number knows them only through the fitted drift, so its flown L/D (the mean of what it flew) is the one to read. A free smooth L/D drift also takes up part of a small L/D step: maneuvers are tested against every drift the prior allows.",
            prior.sigma_ln,
            prior.correlation_ln_mach,
            res.params.mach.anchor_ln_mach.exp()
        ));
    }
    notes.extend(profile_notes(res));
    let found = res.detections.iter().flatten().count();
    if found >= max_maneuvers {
        notes.push(format!(
            "The maneuver cap (--max-maneuvers {max_maneuvers}) was reached: the {found} strongest maneuvers are kept as found, without the final elimination; the track may hold more."
        ));
    }
    notes
}

/// A note per maneuver whose profile interval differs from the curvature's by more
/// than `profile::DISAGREEMENT`, or reaches a neighbouring switch or the track's
/// end, and per L/D or ballistic-coefficient change whose interval does.
fn profile_notes(res: &FitResult) -> Vec<String> {
    let mut notes = Vec::new();
    for (k, prof) in res.switch_profiles.iter().enumerate() {
        let Some(q) = prof else {
            if res.detections.get(k).is_some_and(Option::is_some) {
                notes.push(format!(
                    "Maneuver {}: no profile-likelihood interval (its refits failed: the work limit, or a flight that could not be flown); only sigma_s is given.",
                    k + 1
                ));
            }
            continue;
        };
        let [lo, hi] = q.interval_95_s;
        let mut why = Vec::new();
        if q.disagrees() {
            why.push(format!(
                "its profile-likelihood 95 % interval [{lo:.2}, {hi:.2}] s is {:.2} and {:.2} times the curvature's ±{:.2} s below and above: sigma_s understates (or overstates) how far the truth may be; use interval_95_s",
                q.width_over_curvature[0],
                q.width_over_curvature[1],
                1.96 * q.curvature_sigma_s
            ));
        }
        for (side, end) in ["below", "above"].iter().zip(q.limited_by) {
            if end != IntervalEnd::Profile {
                why.push(format!(
                    "the interval reaches {} {side} (the profile there is still below the 95 % level: the data do not bound the time on that side)",
                    end.as_str()
                ));
            }
        }
        let changes = [
            ("L/D change", q.lift_to_drag_change),
            (
                "ballistic-coefficient change",
                q.ballistic_coefficient_change_kg_m2,
            ),
        ];
        for (name, c) in changes {
            if let Some(c) = c.filter(ChangeInterval::disagrees) {
                why.push(format!(
                    "the {name}'s 95 % interval over the switch time's, [{:.4}, {:.4}], is {:.2} times as wide as its sigma says",
                    c.interval_95[0], c.interval_95[1], c.width_over_curvature
                ));
            }
        }
        if !why.is_empty() {
            notes.push(format!(
                "Maneuver {} (t = {:.2} s): {}.",
                k + 1,
                q.t_s,
                why.join("; ")
            ));
        }
    }
    notes
}

/// Whether the fit tested switches by their L/D change (the density correction
/// fitted and L/D free; `fit::significance`).
fn lift_to_drag_test(res: &FitResult, opts: &FitOptions) -> bool {
    res.density_prior.is_some()
        && !opts
            .fixed
            .iter()
            .any(|f| matches!(f, super::options::Fixed::LiftToDrag(_)))
}

/// The detection test with the density correction free, in words.
const DETECTION_TEST_LIFT_TO_DRAG: &str = "generalized likelihood-ratio scan over every observation time for a step in L/D (the density correction free: a small step of the ballistic coefficient alone is what the air does), linearized on the variational equations; F(1, d) tail with a Bonferroni bound over the candidates; confirmed by a joint refit of every driver, the density correction included, and Wald's F(1, d) test of the L/D change, or Wald's test of the L/D and ln CD changes together against what the air can make at a step (L/D unchanged, ln CD within 0.25; the F(m, d) and F(m - 1, d) tails mixed at the least favourable point of that set, m = 2, 3 with the bank fitted); d = weighted rows (observations and the prior's pseudo-observations) minus free drivers";

/// What the detection test is, in words.
const DETECTION_TEST: &str = "generalized likelihood-ratio scan over every observation time for a step in (CL, CD), linearized on the variational equations; F(2, d) tail with a Bonferroni bound over the candidates; confirmed by a joint refit of every driver";

impl SigmaSource {
    /// How the report names it.
    pub fn as_str(self) -> &'static str {
        match self {
            SigmaSource::File => "file",
            SigmaSource::OptionsAndFile => "command line (radar options) and file",
            SigmaSource::CommandLine => "command line",
            SigmaSource::Estimated => "estimated",
        }
    }
}

impl From<&FitResult> for FitReport {
    /// The report of `res` (without an impact prediction: [`FitReport::set_impact`]).
    fn from(res: &FitResult) -> Self {
        let opts = &res.options;
        let p = &res.params;
        let segments = segments(res);
        let rms_km = rms_km(res);
        let g = &res.goodness;
        let maneuvers = maneuvers(res, &segments);
        let roll_rate = RollRateReport::of(res);
        let rolls = roll_note(&maneuvers, roll_rate.as_ref(), !p.mach.is_empty());
        FitReport {
            tool: format!("reentry-fit {}", env!("CARGO_PKG_VERSION")),
            track_file: res.track_file.clone(),
            measurements: res.measurements.clone(),
            epoch_utc: res.epoch_utc.clone(),
            converged: res.converged(),
            maneuvers,
            segments,
            initial_state: initial_state(res),
            fit: FitStats {
                rms_km,
                chi2: g.chi2,
                chi2_reduced: g.chi2_reduced(),
                dof: g.dof,
                points: res.residuals.km.len(),
                free_parameters: res.free.len(),
                jacobian_rank: res.covariance.jacobian_rank,
                work: res.work,
                termination: res.convergence.termination.clone(),
                at_bound: res.convergence.at_bound.clone(),
            },
            sigma: SigmaReport {
                source: g.sigma_source.as_str().into(),
                estimated_km: g.sigma_estimate_km,
            },
            detection: DetectionReport {
                test: if lift_to_drag_test(res, opts) {
                    DETECTION_TEST_LIFT_TO_DRAG
                } else {
                    DETECTION_TEST
                }
                .into(),
                false_alarm: opts.false_alarm,
                max_maneuvers: opts.max_maneuvers,
                final_scan: res.final_scan,
            },
            mass_per_area_kg_m2: res.propagator.vehicle.mass_per_area_kg_m2,
            heading_rate: match res.propagator.heading_rate {
                crate::model::HeadingRate::Correct => "correct".into(),
                crate::model::HeadingRate::Thesis => "thesis".into(),
            },
            bank: if res.params.lateral {
                super::options::BankFit::Free
            } else {
                super::options::BankFit::Zero
            },
            bank_choice: res.bank_choice.clone(),
            roll_rate,
            model: ModelReport::of(&res.propagator.earth),
            atmosphere: super::air::AtmosphereReport::of(res),
            aerodynamics: super::aero::AerodynamicsReport::of(res),
            impact: None,
            impact_error: None,
            edited_points: res.residuals.edited.clone(),
            drivers: (0..p.n_columns())
                .map(|c| DriverReport {
                    name: p.name(c),
                    value: p.get(c),
                    sigma: res.sigma_of(c),
                    free: res.free.contains(&c),
                })
                .collect(),
            notes: notes(res, rms_km, opts.max_maneuvers)
                .into_iter()
                .chain(rolls)
                .chain(res.notes.iter().cloned())
                .collect(),
        }
    }
}

impl FitReport {
    /// Puts the impact prediction `p` of the fit `res` in the report (`impact`,
    /// with what an analyst should know of it among the notes), or why there is
    /// none (`impact_error`).
    pub fn set_impact(
        &mut self,
        res: &FitResult,
        p: Result<crate::fit::impact::ImpactPrediction, crate::fit::impact::ImpactError>,
    ) {
        match p {
            Ok(p) => {
                self.notes
                    .extend(crate::fit::impact::impact_notes(res.run.t_end(), &p));
                if let Some(last) = self.segments.last().filter(|_| res.params.lateral) {
                    // The prediction flies the last segment to the ground: its bank too.
                    self.notes.push(format!(
                        "The impact is predicted holding the last segment's bank ({} deg) and L/D to the ground, as it assumes no further maneuver: a vehicle that reverses its roll again lands elsewhere.",
                        pm(last.segment.bank_deg, last.sigma.bank_deg)
                    ));
                }
                self.impact = Some(p);
                self.impact_error = None;
            }
            Err(e) => {
                self.impact = None;
                self.impact_error = Some(e.to_string());
            }
        }
    }

    /// A readable summary for the terminal: the answer on the first line (how many
    /// maneuvers, when, and the impact when predicted), the warnings next, then the
    /// fit, the maneuvers, the impact, the schedule and the notes.
    pub fn summary(&self) -> String {
        let mut s = String::new();
        self.write_answer(&mut s);
        self.write_fit(&mut s);
        self.write_maneuvers(&mut s);
        self.write_impact(&mut s);
        self.write_schedule(&mut s);
        s
    }

    /// The first lines: the track, the maneuvers and the impact; then every
    /// warning (a fit that did not converge, a poor fit, a heading-rate mismatch).
    fn write_answer(&self, s: &mut String) {
        let n = self.maneuvers.len();
        let times: Vec<String> = self
            .maneuvers
            .iter()
            .map(|m| pm(m.t_s, m.sigma_s))
            .collect();
        let maneuvers = match n {
            0 => "no maneuver".to_string(),
            1 => format!("1 maneuver, at t = {} s", times[0]),
            _ => format!("{n} maneuvers, at t = {} s", times.join(", ")),
        };
        let impact = self.impact.as_ref().map_or(String::new(), |imp| {
            format!(
                "; impact at t = {:.1} s, lat {:.4}, lon {:.4} deg (no further maneuver assumed)",
                imp.t_s, imp.lat_deg, imp.lon_deg
            )
        });
        let _ = writeln!(
            *s,
            "reentry-fit: {}: {maneuvers}{impact}{}",
            self.track_file,
            if self.converged {
                ""
            } else {
                " (the fit DID NOT CONVERGE)"
            }
        );
        for n in self.notes.iter().filter(|n| is_warning(n)) {
            let _ = writeln!(*s, "  {n}");
        }
    }

    /// The fit's outcome, the data and the initial state.
    fn write_fit(&self, s: &mut String) {
        let _ = writeln!(
            *s,
            "  fit {}: {} points, rms {:.4} km, chi2/dof {:.3} ({} dof), {} iterations, {} integrations",
            if self.converged { "converged" } else { "DID NOT CONVERGE" },
            self.fit.points,
            self.fit.rms_km,
            self.fit.chi2_reduced,
            self.fit.dof,
            self.fit.work.iterations,
            self.fit.work.integrations
        );
        if let Some(e) = self.sigma.estimated_km {
            let _ = writeln!(
                *s,
                "  sigma estimated from the residuals: {e:.4} km (none given)"
            );
        }
        let _ = writeln!(*s, "  measurements: {}", self.measurements);
        if let Some(c) = self.bank_choice.as_ref().filter(|c| c.tried) {
            let _ = writeln!(
                *s,
                "  bank auto: {}: {}",
                if c.bank_fitted {
                    "bank fitted"
                } else {
                    "zero bank kept"
                },
                c.reason
            );
        }
        if let Some(r) = &self.roll_rate {
            let _ = writeln!(
                *s,
                "  rolls: bank changes flown as rolls at {} deg/s ({})",
                if r.free {
                    pm(r.deg_s, r.sigma_deg_s)
                } else {
                    format!("{:.2}", r.deg_s)
                },
                if !r.free {
                    "known"
                } else if r.like_a_step {
                    "estimated; the track cannot tell them from steps"
                } else {
                    "estimated"
                }
            );
        }
        let _ = writeln!(*s, "  {}", self.atmosphere.summary_line());
        if let Some(line) = self.aerodynamics.summary_line() {
            let _ = writeln!(*s, "  {line}");
        }
        if !self.edited_points.is_empty() {
            let lines: Vec<String> = self
                .edited_points
                .iter()
                .take(12)
                .map(|e| {
                    if e.line > 0 {
                        format!("line {}", e.line)
                    } else {
                        format!("t = {} s", e.t_s)
                    }
                })
                .collect();
            let _ = writeln!(
                *s,
                "  edited out as outliers: {} point(s): {}{}",
                self.edited_points.len(),
                lines.join(", "),
                if self.edited_points.len() > 12 {
                    ", ..."
                } else {
                    ""
                }
            );
        }
        if let Some(e) = &self.epoch_utc {
            let _ = writeln!(*s, "  t = 0 s is {e}");
        }
        let (x, t_s) = (&self.initial_state.at.state, self.initial_state.at.t_s);
        let xs = &self.initial_state.sigma;
        let _ = writeln!(
            *s,
            "  state at t = {:.3} s: v {} km/s, gamma {} deg, psi {} deg, h {} km, lat {} deg, lon {} deg",
            t_s,
            pm(x.v_km_s, xs.v_km_s),
            pm(x.gamma_rad.to_degrees(), xs.gamma_rad.to_degrees()),
            pm(x.psi_deg, xs.psi_deg),
            pm(x.alt_km, xs.alt_km),
            pm(x.lat_deg, xs.lat_deg),
            pm(x.lon_deg, xs.lon_deg)
        );
    }

    /// The maneuvers with their sigmas and tests.
    fn write_maneuvers(&self, s: &mut String) {
        let _ = writeln!(*s, "  maneuvers: {}", self.maneuvers.len());
        for (k, m) in self.maneuvers.iter().enumerate() {
            let stat = m
                .statistic
                .as_ref()
                .map_or("given on the command line".to_string(), |st| {
                    format!(
                        "F = {}, p(false alarm) {}",
                        ratio(st.f_ratio),
                        pfa(st.p_false_alarm)
                    )
                });
            let bank = if self.bank == super::options::BankFit::Free {
                format!(
                    ", bank {:.2} -> {:.2} deg (by {} deg), {}",
                    m.bank_before_deg,
                    m.bank_after_deg,
                    pm(m.bank_change_deg, m.sigma.bank_change_deg),
                    m.kind.map_or("?", ManeuverKind::words)
                )
            } else {
                String::new()
            };
            let _ = writeln!(
                *s,
                "   {}. t = {} s at h = {:.2} km, v = {:.3} km/s: L/D {} -> {} ({} %), beta {:.1} -> {:.1} kg/m2{bank}; {stat}",
                k + 1,
                pm(m.t_s, m.sigma_s),
                m.alt_km,
                m.v_km_s,
                pm(m.lift_to_drag_before, m.sigma.lift_to_drag_before),
                pm(m.lift_to_drag_after, m.sigma.lift_to_drag_after),
                signed_3(100.0 * m.lift_to_drag_change_rel),
                m.ballistic_coefficient_before_kg_m2,
                m.ballistic_coefficient_after_kg_m2
            );
            if let Some([lo, hi]) = m.interval_95_s {
                let dec = if m.sigma_s > 0.0 && m.sigma_s.is_finite() {
                    (1.0 - m.sigma_s.log10().floor()).clamp(0.0, 12.0) as usize
                } else {
                    3
                };
                let _ = writeln!(
                    *s,
                    "      95 % interval (profile likelihood) [{lo:.dec$}, {hi:.dec$}] s: {:+.dec$} / {:+.dec$} s",
                    lo - m.t_s,
                    hi - m.t_s
                );
            }
            if let Some(u) = &m.time_utc {
                let _ = writeln!(*s, "      at {u}");
            }
        }
    }

    /// The predicted impact, or why there is none.
    fn write_impact(&self, s: &mut String) {
        if let Some(imp) = &self.impact {
            let l = &imp.linearized;
            let _ = writeln!(
                *s,
                "  impact (assuming no further maneuver): t = {:.2} ± {:.2} s at lat {:.5} deg, lon {:.5} deg; 1 sigma {:.3} km north, {:.3} km east; 95 % ellipse of semi-axes {:.3} and {:.3} km, the major at azimuth {:.1} deg",
                imp.t_s,
                l.sigma_t_s,
                imp.lat_deg,
                imp.lon_deg,
                l.sigma_north_km,
                l.sigma_east_km,
                l.ellipse_95.semi_major_km,
                l.ellipse_95.semi_minor_km,
                l.ellipse_95.major_axis_azimuth_deg
            );
            if let Some(u) = &imp.time_utc {
                let _ = writeln!(*s, "    impact at {u}");
            }
            if let Some(mc) = &imp.monte_carlo {
                let _ = writeln!(
                    *s,
                    "    Monte-Carlo ({} draws, {} failed): mean offset {:+.3} km north {:+.3} km east, 1 sigma {:.3} km north, {:.3} km east, {:.2} s; 95 % ellipse of semi-axes {:.3} and {:.3} km",
                    imp.samples,
                    imp.failed_samples,
                    mc.mean_north_km,
                    mc.mean_east_km,
                    mc.sigma_north_km,
                    mc.sigma_east_km,
                    mc.sigma_t_s,
                    mc.ellipse_95.semi_major_km,
                    mc.ellipse_95.semi_minor_km
                );
            }
        }
        if let Some(e) = &self.impact_error {
            let _ = writeln!(*s, "  impact: {e}");
        }
    }

    /// Why no further maneuver, the segments and the notes.
    fn write_schedule(&self, s: &mut String) {
        if let Some(f) = &self.detection.final_scan {
            let _ = writeln!(
                *s,
                "  no further maneuver: best candidate t = {:.1} s, F = {}, p(false alarm) {} (threshold {})",
                f.t_s, ratio(f.f_ratio), pfa(f.p_family), self.detection.false_alarm
            );
        }
        let _ = writeln!(*s, "  segments:");
        for g in &self.segments {
            let flown = if self.aerodynamics.mach_correction {
                format!(
                    ", flown L/D {}",
                    pm(g.flown_lift_to_drag, g.sigma_flown_lift_to_drag)
                )
            } else {
                String::new()
            };
            let bank = if self.bank == super::options::BankFit::Free {
                format!(", bank {} deg", pm(g.segment.bank_deg, g.sigma.bank_deg))
            } else {
                String::new()
            };
            let _ = writeln!(
                *s,
                "   {:8.2} .. {:8.2} s: L/D {}{bank}, beta {} kg/m2 (CL {:.5}, CD {:.5}){flown}",
                g.segment.start_s,
                g.segment.end_s,
                pm(g.segment.lift_to_drag, g.sigma.lift_to_drag),
                pm(
                    g.segment.ballistic_coefficient_kg_m2,
                    g.sigma.ballistic_coefficient_kg_m2
                ),
                g.segment.cl,
                g.segment.cd
            );
        }
        let standing = self.notes.iter().filter(|n| is_standing(n)).count();
        for n in self
            .notes
            .iter()
            .filter(|n| !is_warning(n) && !is_standing(n))
        {
            let _ = writeln!(*s, "  note: {n}");
        }
        if standing > 0 {
            let _ = writeln!(
                *s,
                "  ({standing} standing note(s) of every such fit in the report: what m/S fixes, what the density correction costs)"
            );
        }
    }
}

/// `value ± sigma` with the sigma to two significant digits ("(fixed)" for a
/// sigma of 0).
fn pm(v: f64, s: f64) -> String {
    if s == 0.0 {
        return format!("{v} (fixed)");
    }
    let dec = if s > 0.0 && s.is_finite() {
        (1.0 - s.log10().floor()).clamp(0.0, 12.0) as usize
    } else {
        4
    };
    format!("{v:.dec$} ± {s:.dec$}")
}

/// A false-alarm bound as the summary shows it: "<= 1" for a bound that says
/// nothing, "<= 0.012", "<= 3.4e-9", and "< 1e-300" where the JSON has 0 (it
/// underflowed).
fn pfa(p: f64) -> String {
    if !(p > 1e-300) {
        "< 1e-300 (0 in the report)".to_string()
    } else if p >= 1.0 {
        "<= 1".to_string()
    } else if p >= 1e-3 {
        format!("<= {p:.3}")
    } else {
        format!("<= {p:.1e}")
    }
}

/// An F ratio to three or four significant digits ("7.97", "6171", "2.19e6").
fn ratio(f: f64) -> String {
    if !f.is_finite() {
        return format!("{f}");
    }
    if f.abs() >= 1e4 {
        format!("{f:.2e}")
    } else if f.abs() >= 100.0 {
        format!("{f:.0}")
    } else {
        format!("{f:.2}")
    }
}

/// A signed number to three significant digits ("+124", "-46.7", "+0.0312").
fn signed_3(x: f64) -> String {
    if !x.is_finite() {
        return format!("{x}");
    }
    if x == 0.0 {
        return "0".into();
    }
    let digits = (2 - x.abs().log10().floor() as i32).clamp(0, 12) as usize;
    format!("{x:+.digits$}")
}

/// Whether a note is a warning: the summary shows those first.
fn is_warning(note: &str) -> bool {
    note.starts_with("WARNING")
}

/// Whether a note is one every fit of its kind carries (what m/S fixes, what the
/// density correction costs): the summary counts those, the report gives them.
fn is_standing(note: &str) -> bool {
    note.starts_with("Only CD S/m and CL S/m are observable")
        || note.starts_with("The density correction is fitted (prior sd")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn numbers_read_as_an_analyst_writes_them() {
        assert_eq!(pfa(1.0), "<= 1");
        assert_eq!(pfa(0.0), "< 1e-300 (0 in the report)");
        assert_eq!(pfa(1.39e-114), "<= 1.4e-114");
        assert_eq!(pfa(0.0123), "<= 0.012");
        assert_eq!(ratio(2193643.0), "2.19e6");
        assert_eq!(ratio(6170.9), "6171");
        assert_eq!(ratio(7.97), "7.97");
        assert_eq!(signed_3(123.776), "+124");
        assert_eq!(signed_3(-46.682), "-46.7");
        assert_eq!(signed_3(0.03124), "+0.0312");
        assert!(chi2_far_from_one(1.378, 4942) && !chi2_far_from_one(1.003, 4942));
        assert!(!chi2_far_from_one(1.3, 100) && chi2_far_from_one(f64::NAN, 100));
    }
}
