//! How to fit: the options of a fit and their validation.
//!
//! Every check the command line makes of a fit option is made here, so that a
//! library caller gets the same checks and the same messages (which name the
//! command-line option that sets each field).

use crate::error::Error;
use crate::fit::evaluate::JacobianMethod;
use crate::integrate::Settings;
use crate::model::state::idx;
use crate::model::{Earth, HeadingRate};
use crate::track::Track;

/// A driver held at a value instead of fitted.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Fixed {
    /// Initial-state component `idx::*` (v, gamma, psi, h, lat, lon), in the
    /// state's units: km/s, rad, km.
    State(usize, f64),
    /// L/D of every segment.
    LiftToDrag(f64),
    /// CD of every segment (its L/D free).
    Cd(f64),
}

impl Fixed {
    /// The driver's name as `--fix` spells it (`v_km_s`, `gamma_rad`, ..., `cl`, `cd`).
    pub fn name(&self) -> &'static str {
        match *self {
            Fixed::State(i, _) => crate::fit::params::STATE_NAMES
                .get(i)
                .copied()
                .unwrap_or("state"),
            Fixed::LiftToDrag(_) => "lift_to_drag",
            Fixed::Cd(_) => "cd",
        }
    }

    /// The same driver (whatever the value).
    fn same_driver(&self, other: &Fixed) -> bool {
        match (self, other) {
            (Fixed::State(a, _), Fixed::State(b, _)) => a == b,
            (Fixed::LiftToDrag(_), Fixed::LiftToDrag(_)) | (Fixed::Cd(_), Fixed::Cd(_)) => true,
            _ => false,
        }
    }

    /// Whether the value is one the model can fly (the bounds of
    /// `fit::params::bounds`, and a latitude off the poles).
    fn check(&self) -> Result<(), String> {
        use std::f64::consts::FRAC_PI_2;
        let (value, ok, range) = match *self {
            Fixed::State(idx::V, v) => (v, v > 0.0 && v <= 30.0, "in (0, 30] km/s"),
            Fixed::State(idx::GAMMA, v) => (v, v.abs() < FRAC_PI_2, "inside (-90, 90) deg"),
            Fixed::State(idx::H, v) => (v, (-5.0..=2000.0).contains(&v), "in [-5, 2000] km"),
            Fixed::State(idx::LAT, v) => (
                v,
                v.abs() < crate::propagate::POLE_LIMIT_RAD,
                "inside (-89.9, 89.9) deg (the equations are singular at the poles)",
            ),
            Fixed::State(idx::LON, v) => (
                v,
                v.abs() <= std::f64::consts::PI,
                "inside [-180, 180] deg (as in a track file)",
            ),
            Fixed::State(i, v) => (v, i < idx::S, "a state component"),
            Fixed::LiftToDrag(v) => (v, v.abs() <= 50.0, "in [-50, 50]"),
            Fixed::Cd(v) => (v, v > 0.0 && v <= 50.0, "in (0, 50]"),
        };
        if value.is_finite() && ok {
            Ok(())
        } else {
            Err(format!("--fix {}: {value} is not {range}", self.name()))
        }
    }
}

impl std::str::FromStr for Fixed {
    type Err = Error;

    /// Parses `NAME=VALUE` (`--fix`'s form) into a held driver, degrees turned
    /// into radians; the value's range is checked by [`FitOptions::validate`], like
    /// a value from any caller.
    fn from_str(s: &str) -> Result<Fixed, Error> {
        let bad = || {
            Error::Usage(format!("--fix {s}: expected NAME=VALUE with NAME one of v_km_s, gamma_deg, gamma_rad, psi_deg, psi_rad, alt_km, lat_deg, lat_rad, lon_deg, lon_rad, lift_to_drag, cd"))
        };
        let (name, value) = s.split_once('=').ok_or_else(bad)?;
        let v: f64 = value
            .trim()
            .parse()
            .ok()
            .filter(|v: &f64| v.is_finite())
            .ok_or_else(|| {
                Error::Usage(format!(
                    "--fix {s}: VALUE {:?} is not a finite number",
                    value.trim()
                ))
            })?;
        use idx::*;
        Ok(match name.trim() {
            "v_km_s" => Fixed::State(V, v),
            "gamma_deg" => Fixed::State(GAMMA, v.to_radians()),
            "gamma_rad" => Fixed::State(GAMMA, v),
            "psi_deg" => Fixed::State(PSI, v.to_radians()),
            "psi_rad" => Fixed::State(PSI, v),
            "alt_km" => Fixed::State(H, v),
            "lat_deg" => Fixed::State(LAT, v.to_radians()),
            "lat_rad" => Fixed::State(LAT, v),
            "lon_deg" => Fixed::State(LON, v.to_radians()),
            "lon_rad" => Fixed::State(LON, v),
            "lift_to_drag" => Fixed::LiftToDrag(v),
            "cl" => {
                return Err(Error::Usage(format!(
                    "--fix {s}: the fit's drivers of a segment are L/D and CD (CL = L/D x CD); hold lift_to_drag, cd, or both"
                )))
            }
            "cd" => Fixed::Cd(v),
            _ => return Err(bad()),
        })
    }
}

/// The density correction a fit estimates with the vehicle (docs/model.md,
/// "Density correction"): delta(h) = ln(rho/rho_model) as cubic B-splines over the
/// altitudes from the ground to the track's top, with a Gaussian prior.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DensityCorrectionOptions {
    /// Whether the correction is fitted (`--density-correction on`, the default) or
    /// the base model's air is taken as it is (`off`: the thesis's pure model).
    pub enabled: bool,
    /// Prior sd of delta; None: the base model's (0.5 for the exponential, 0.3 for
    /// US76 or a table).
    pub sigma_ln: Option<f64>,
    /// Correlation length of the prior in altitude (km).
    pub correlation_km: f64,
    /// Knot spacing (km).
    pub knot_spacing_km: f64,
}

impl Default for DensityCorrectionOptions {
    fn default() -> Self {
        DensityCorrectionOptions {
            enabled: true,
            sigma_ln: None,
            correlation_km: super::density_prior::CORRELATION_KM,
            knot_spacing_km: super::density_prior::KNOT_SPACING_KM,
        }
    }
}

/// The Mach correction a fit estimates with the vehicle (docs/model.md, "Mach
/// correction"): the ln factors d (of CD, and of CL alike) and l (of L/D) as cubic
/// B-splines in ln(Mach) over the Mach numbers the track flies, one at the first
/// tracked Mach number, with a Gaussian prior.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MachCorrectionOptions {
    /// Whether the correction is fitted (`--mach-correction on`) or every
    /// segment's coefficients hold at every Mach number (`off`: the thesis's
    /// model), when `auto` is false. A free smooth L/D drift also takes up part of
    /// a small L/D step: docs/model.md, "Mach correction", gives the detection
    /// limits with and without it, and how `auto` chooses.
    pub enabled: bool,
    /// Prior sd of d and of l.
    pub sigma_ln: f64,
    /// Correlation length of the prior in ln(Mach).
    pub correlation_ln_mach: f64,
    /// Knot spacing in ln(Mach).
    pub knot_spacing_ln_mach: f64,
    /// `--mach-correction auto` (the default, issue 24): fit without the
    /// correction and, when that finds maneuvers, with it too, and keep the fit
    /// with the lower BIC over the effective drivers (`fit::mach_choice`);
    /// `enabled` is then ignored.
    pub auto: bool,
    /// The drift's top: when set below the track's highest Mach number, d and l
    /// are fitted only below it and anchored there (a segment's coefficients are
    /// its coefficients above it). Set by `--mach-correction auto` when every
    /// maneuver of the fit without the correction is below
    /// `mach_prior::HYPERSONIC_MACH` (`fit::mach_choice`); None: the whole flight.
    pub top_mach: Option<f64>,
}

impl Default for MachCorrectionOptions {
    fn default() -> Self {
        use super::mach_prior as m;
        MachCorrectionOptions {
            enabled: false,
            sigma_ln: m::SIGMA_LN,
            correlation_ln_mach: m::CORRELATION_LN_MACH,
            knot_spacing_ln_mach: m::KNOT_SPACING_LN_MACH,
            auto: true,
            top_mach: None,
        }
    }
}

impl MachCorrectionOptions {
    /// Off: the segments' coefficients at every Mach number.
    pub fn off() -> Self {
        MachCorrectionOptions {
            enabled: false,
            auto: false,
            ..Self::default()
        }
    }
}

impl DensityCorrectionOptions {
    /// Off: the model's air as it is.
    pub fn off() -> Self {
        DensityCorrectionOptions {
            enabled: false,
            ..Self::default()
        }
    }
}
/// Most integrator steps of one of the fit's integrations (the simulator's default
/// is 1e6): a 1-Hz thesis-marv fit takes about 300 per integration, a day-long
/// flight some 20 000; with at most `work_limit.max_integrations` integrations this
/// bounds the work of a fit whatever its input (docs/model.md, "Work limit").
pub const FIT_MAX_STEPS: usize = 100_000;

/// Where the measurement sigmas came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum SigmaSource {
    /// Per-point columns of the track file.
    File,
    /// The track's, some given by the load options (a radar track's
    /// `--sigma-range-km`, ...) and the rest by the file.
    OptionsAndFile,
    /// `--sigma-km`.
    CommandLine,
    /// Neither: a common sigma estimated from the residuals.
    Estimated,
}

/// Whether a fit estimates each segment's bank (`--bank`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum BankFit {
    /// Every segment flies at zero bank, the lift in the vertical plane (the
    /// thesis's model).
    Zero,
    /// Each segment's bank is fitted with its L/D (the lift vector's vertical and
    /// lateral components, `fit::params`), and a maneuver may change it: a step
    /// has three coefficients.
    Free,
    /// Zero, unless that fit misfits or does not converge (or the sigma is
    /// estimated, so that a misfit cannot show): then Free too, the better kept
    /// (`fit::bank_choice`; the default). A result's options stay `Auto`; the
    /// model kept is its `params.lateral`.
    #[default]
    Auto,
}

/// How a fit with the bank flies its bank changes (`--roll-rate`).
#[derive(Clone, Copy, Debug, Default, PartialEq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum RollRate {
    /// Steps at the switch times: a roll that takes time is found near its
    /// midpoint, its intervals too narrow (docs/model.md, "Finite rolls").
    Step,
    /// Rolls centred on the switch times at one rate, estimated with the rest
    /// (its inverse, the roll time per radian, a driver), once the maneuvers are
    /// found; the elimination and the profile intervals run with it (the
    /// default; a step is a roll of no duration, its lower bound).
    #[default]
    Free,
    /// Rolls at this known rate (deg/s), held.
    Known(f64),
}

impl RollRate {
    /// `step`, `free`, or a rate in deg/s (positive), as `--roll-rate` takes it.
    pub fn parse(text: &str) -> Result<RollRate, String> {
        match text.trim() {
            "step" => Ok(RollRate::Step),
            "free" => Ok(RollRate::Free),
            t => match t.parse::<f64>() {
                Ok(r) if r.is_finite() && r > 0.0 => Ok(RollRate::Known(r)),
                _ => Err(format!(
                    "'{t}' is not a roll rate: give step, free, or a rate in deg/s above 0"
                )),
            },
        }
    }

    /// The roll time per radian a fit starts from (s/rad), if it flies rolls: the
    /// known rate's, or 10°/s (mid-range of real vehicles, 5–20 s for a reversal
    /// through ±50°).
    pub fn start_s_per_rad(self) -> Option<f64> {
        match self {
            RollRate::Step => None,
            RollRate::Free => Some(1.0 / 10f64.to_radians()),
            RollRate::Known(deg_s) => Some(1.0 / deg_s.to_radians()),
        }
    }
}

/// How to fit. Each field is set by the command-line option named in its doc.
#[derive(Clone, Debug)]
pub struct FitOptions {
    /// Mass per area m/S that fixes the scale of CL and CD (kg/m²)
    /// (`--mass-per-area`).
    pub mass_per_area_kg_m2: f64,
    /// Common sigma on every axis of a position track, overriding the file (km)
    /// (`--sigma-km`).
    pub sigma_km: Option<f64>,
    /// Most maneuvers to detect (`--max-maneuvers`).
    pub max_maneuvers: usize,
    /// Family-wise false-alarm probability of each detection scan (`--false-alarm`).
    pub false_alarm: f64,
    /// Heading-rate convention of the model (`--heading-rate`).
    pub heading: HeadingRate,
    /// Whether a track that says which sign made it (its `# heading_rate:` line)
    /// is fitted with that sign instead of `heading`, the report saying so (the
    /// default: a track `synth` made from a thesis-as-published scenario fits as
    /// it was flown). False when the sign is given (`--heading-rate`): `heading` is
    /// flown, with a warning when the track says otherwise.
    pub heading_from_track: bool,
    /// The planet the model flies over (radius, gravity, atmosphere, rotation,
    /// datum) (`--gravity`, `--rotating`, `--atmosphere`, `--geodetic`).
    pub earth: Earth,
    /// A climatology as the base air instead of `earth`'s atmosphere
    /// (`--atmosphere nrlmsise00[:UTC[,LAT,LON]]`, or `auto`, the default:
    /// NRLMSISE-00 for a dated track in place of the exponential air): made for
    /// the track when the fit starts (`crate::climatology`), the result's options
    /// holding the table. None: `earth`'s atmosphere as it is.
    pub climatology: Option<crate::climatology::Climatology>,
    /// Drivers held fixed (`--fix`), each at most once.
    pub fixed: Vec<Fixed>,
    /// Known switch times (s), held fixed (`--switch`): inside the track, each once.
    pub known_switches_s: Vec<f64>,
    /// Integrator settings.
    pub settings: Settings,
    /// Iteration limit of each least-squares run (`--max-iterations`), at least 1.
    pub max_iterations: u64,
    /// How the Jacobian is computed (`--jacobian`).
    pub jacobian: JacobianMethod,
    /// Observations required between a candidate switch and its neighbours.
    pub min_side_points: usize,
    /// The density correction (`--density-correction`).
    pub density_correction: DensityCorrectionOptions,
    /// The Mach correction of the aerodynamics (auto by default).
    pub mach_correction: MachCorrectionOptions,
    /// Whether each segment's bank is fitted (`--bank`).
    pub bank: BankFit,
    /// How the bank changes are flown when the bank is fitted (`--roll-rate`).
    pub roll_rate: RollRate,
    /// The most work the fit may do (`--max-work`, `--time-limit`): past it the fit
    /// stops with its last complete solution, not converged.
    pub work_limit: crate::fit::budget::WorkLimit,
}

impl Default for FitOptions {
    fn default() -> Self {
        FitOptions {
            mass_per_area_kg_m2: crate::model::constants::THESIS_MASS_PER_AREA_KG_M2,
            sigma_km: None,
            max_maneuvers: 6,
            false_alarm: 1e-3,
            heading: HeadingRate::Correct,
            heading_from_track: true,
            earth: Earth::default(),
            climatology: Some(crate::climatology::Climatology::auto()),
            fixed: Vec::new(),
            known_switches_s: Vec::new(),
            settings: Settings {
                max_steps: FIT_MAX_STEPS,
                ..Settings::default()
            },
            max_iterations: 60,
            jacobian: JacobianMethod::Variational,
            min_side_points: 5,
            density_correction: DensityCorrectionOptions::default(),
            mach_correction: MachCorrectionOptions::default(),
            bank: BankFit::Auto,
            roll_rate: RollRate::Free,
            work_limit: crate::fit::budget::WorkLimit::default(),
        }
    }
}

/// A positive finite value, or a usage error naming the option.
pub fn positive(option: &str, x: f64) -> Result<f64, Error> {
    if x.is_finite() && x > 0.0 {
        Ok(x)
    } else {
        Err(Error::Usage(format!(
            "{option} must be a positive number (got {x})"
        )))
    }
}

impl FitOptions {
    /// These options, checked ([`FitOptions::validate`]): the validating
    /// constructor, as in `FitOptions { max_maneuvers: 3, ..Default::default()
    /// }.validated()?`.
    pub fn validated(self) -> Result<Self, Error> {
        self.validate()?;
        Ok(self)
    }

    /// Checks every option alone: the same checks, with the same messages, as
    /// the command line (the messages name the command-line option that sets each
    /// field). [`FitOptions::validate_for`] adds the checks against a track; the
    /// fit makes both before anything else.
    pub fn validate(&self) -> Result<(), Error> {
        positive("--mass-per-area", self.mass_per_area_kg_m2)?;
        self.work_limit.validate().map_err(Error::Usage)?;
        if let Some(s) = self.sigma_km {
            positive("--sigma-km", s)?;
            crate::limits::sigma_km("--sigma-km", s).map_err(Error::Usage)?;
        }
        if !(self.false_alarm > 0.0 && self.false_alarm < 1.0) {
            return Err(Error::Usage(format!(
                "--false-alarm must lie in (0, 1) (got {})",
                self.false_alarm
            )));
        }
        if self.max_iterations == 0 {
            return Err(Error::Usage("--max-iterations must be at least 1".into()));
        }
        if self.min_side_points == 0 {
            return Err(Error::Usage("min_side_points must be at least 1".into()));
        }
        let tol = self.settings.tol;
        if !(tol.rel > 0.0 && tol.rel.is_finite() && tol.abs > 0.0 && tol.abs.is_finite()) {
            return Err(Error::Usage(format!(
                "integrator tolerances must be positive (got rel {}, abs {})",
                tol.rel, tol.abs
            )));
        }
        let dc = &self.density_correction;
        if let Some(s) = dc.sigma_ln {
            positive("the density prior's sigma", s)?;
        }
        positive("the density prior's correlation length", dc.correlation_km)?;
        positive("the density correction's knot spacing", dc.knot_spacing_km)?;
        let mc = &self.mach_correction;
        positive("the Mach prior's sigma", mc.sigma_ln)?;
        positive(
            "the Mach prior's correlation length",
            mc.correlation_ln_mach,
        )?;
        positive(
            "the Mach correction's knot spacing",
            mc.knot_spacing_ln_mach,
        )?;
        for (i, f) in self.fixed.iter().enumerate() {
            f.check().map_err(Error::Usage)?;
            if self.fixed[..i].iter().any(|g| g.same_driver(f)) {
                return Err(Error::Usage(format!(
                    "--fix {} is given more than once",
                    f.name()
                )));
            }
        }
        if self.bank == BankFit::Free
            && self.fixed.iter().any(|f| matches!(f, Fixed::LiftToDrag(_)))
        {
            return Err(Error::Usage(
                "--fix lift_to_drag holds both lift components, and the bank with them, \
                 while --bank free fits the bank: give one of the two (the fit cannot hold \
                 |L/D| and fit the bank)"
                    .into(),
            ));
        }
        // (The default, a free rate, has nothing to roll at zero bank: no error.)
        if matches!(self.roll_rate, RollRate::Known(_)) && self.bank == BankFit::Zero {
            return Err(Error::Usage(
                "--roll-rate flies the bank changes of a fit with the bank, and --bank zero \
                 holds the bank at zero: give --bank free or auto, or leave --roll-rate out"
                    .into(),
            ));
        }
        if let RollRate::Known(deg_s) = self.roll_rate {
            positive("--roll-rate", deg_s)?;
        }
        for &t in &self.known_switches_s {
            if !t.is_finite() {
                return Err(Error::Usage(format!("--switch {t}: not a finite time")));
            }
        }
        Ok(())
    }

    /// [`FitOptions::validate`], and the checks against `track`: a position sigma
    /// for a position track, the known switches inside it, each once.
    pub fn validate_for(&self, track: &Track) -> Result<(), Error> {
        self.validate()?;
        if self.sigma_km.is_some() && track.is_radar() {
            return Err(Error::Usage(
                "--sigma-km sets the sigma of positions; a radar track takes --sigma-range-km, --sigma-angle-deg, --sigma-range-rate-km-s".into(),
            ));
        }
        let (t0, t1) = track.span_s();
        let known = self.known_switches_sorted();
        for (i, &t) in known.iter().enumerate() {
            if !(t.is_finite() && t > t0 && t < t1) {
                return Err(Error::Usage(format!(
                    "--switch {t}: not inside the track ({t0} to {t1} s)"
                )));
            }
            if i > 0 && t - known[i - 1] < 1e-6 {
                return Err(Error::Usage(format!("--switch {t} is given twice")));
            }
        }
        Ok(())
    }

    /// The known switch times in increasing order.
    pub fn known_switches_sorted(&self) -> Vec<f64> {
        let mut known = self.known_switches_s.clone();
        known.sort_by(f64::total_cmp);
        known
    }
}
