//! `reentry-fit [fit] TRACK.csv [--sigma-km X] [--mass-per-area M] [--max-maneuvers K]
//! [--false-alarm P] [--json FILE] [--out-dir DIR] [--fix NAME=VALUE] [--switch T]`.

use std::io::IsTerminal;
use std::path::PathBuf;
use std::sync::Arc;

use clap::Args;
use reentry_fit::analysis::Analysis;
use reentry_fit::ccsds::fit_outputs::CcsdsOutputs;
use reentry_fit::error::Error;
use reentry_fit::fit::impact::ImpactOptions;
use reentry_fit::fit::lm::IterationRecord;
use reentry_fit::fit::{FitObserver, FitOptions, Fixed};
use reentry_fit::model::HeadingRate;
use reentry_fit::outputs::Outputs;
use reentry_fit::track::{Geodetic, LoadOptions};

use super::HeadingArg;

/// `reentry-fit fit`: the track, what to write, and the fit's options.
#[derive(Debug, Args)]
#[command(
    after_help = "Examples:\n  reentry-fit fit fixtures/thesis-marv-1hz.csv --json report.json\n  reentry-fit fit my-radar.csv --site 28,-134,0 --sigma-range-km 0.03 --sigma-angle-deg 0.02 --predict-impact --out-dir out"
)]
pub struct FitArgs {
    /// Track file, read by its content whatever its name: a track CSV (t_s or
    /// time_utc, and positions lat_deg, lon_deg, alt_km [, sigma_km | sigma_h_km,
    /// sigma_v_km] or radar measurements range_km, az_deg, el_deg [,
    /// range_rate_km_s] with their sigma_* columns or options and site_* columns or
    /// --site); an MCAP log with a /track/observed channel (and /track/radar); a
    /// CCSDS TDM (radar, with --sites or --site NAME=...) or OEM (positions).
    pub track: PathBuf,
    #[command(flatten)]
    pub options: FitOptionArgs,
    /// Write the JSON report here.
    #[arg(long, value_name = "FILE", help_heading = "Outputs")]
    pub json: Option<PathBuf>,
    /// Log the run as MCAP here (default with --out-dir: DIR/run.mcap).
    #[arg(long, value_name = "FILE.mcap", help_heading = "Outputs")]
    pub log: Option<PathBuf>,
    /// Write fit.csv (fitted trajectory, 1-s grid), residuals.csv, report.json,
    /// run.mcap (the run log) and plots/ (diagnostic figures) here.
    #[arg(long, value_name = "DIR", help_heading = "Outputs")]
    pub out_dir: Option<PathBuf>,
    #[command(flatten, next_help_heading = "CCSDS")]
    pub ccsds: super::ccsds::CcsdsFitArgs,
}

/// `reentry-fit check`: the track, and the options of the fit it would be given.
#[derive(Debug, Args)]
#[command(
    after_help = "Examples:\n  reentry-fit check my-track.csv\n  reentry-fit check radar.tdm --sites fixtures/ccsds/sites-marv.toml --json check.json"
)]
pub struct CheckArgs {
    /// Track file (read by its content, as `fit` reads it).
    pub track: PathBuf,
    /// Also write the check as JSON here.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
    #[command(flatten)]
    pub options: FitOptionArgs,
}

/// `reentry-fit check`: reads the track as `fit` would (every check), prints what
/// the fit would assume; exit code 0, or 2 for bad input.
pub fn run_check(a: &CheckArgs) -> Result<i32, Error> {
    let analysis = a.options.analysis()?;
    analysis.validate()?;
    let loaded = reentry_fit::track::load(&a.track, &analysis.load)?;
    let check = reentry_fit::check::TrackCheck::new(&loaded, &analysis.fit);
    if let Some(path) = &a.json {
        reentry_fit::io::write_atomically(path, |w| {
            serde_json::to_writer_pretty(&mut *w, &check).map_err(std::io::Error::other)?;
            writeln!(w)
        })?;
    }
    print!("{}", check.summary());
    Ok(reentry_fit::error::EXIT_OK)
}

/// The options of a fit: everything of `fit` but the track and the files to write.
/// `batch` flattens this same struct, so an option added here works in both; the
/// Python bindings read the same options as keywords (python/src/lib.rs, and
/// `python/tests/test_fit.py` checks they are these).
#[derive(Clone, Debug, Args)]
pub struct FitOptionArgs {
    /// Position sigma on every axis (km); overrides the file's. Without it and
    /// without sigma columns, a common sigma is estimated from the residuals (a
    /// radar track always needs its sigmas).
    #[arg(
        long,
        value_name = "X",
        allow_negative_numbers = true,
        help_heading = "Input"
    )]
    sigma_km: Option<f64>,
    /// Mass per reference area m/S that fixes the scale of CL and CD (kg/m²); L/D and
    /// the ballistic coefficient do not depend on it [default: 242.18, the thesis
    /// vehicle's].
    #[arg(long, value_name = "M", default_value_t = reentry_fit::model::constants::THESIS_MASS_PER_AREA_KG_M2, hide_default_value = true, allow_negative_numbers = true, help_heading = "Model")]
    mass_per_area: f64,
    /// Most maneuvers to detect.
    #[arg(
        long,
        value_name = "K",
        default_value_t = 6,
        help_heading = "Detection"
    )]
    max_maneuvers: usize,
    /// False-alarm probability of each detection (family-wise over a scan).
    #[arg(
        long,
        value_name = "P",
        default_value_t = 1e-3,
        allow_negative_numbers = true,
        help_heading = "Detection"
    )]
    false_alarm: f64,
    /// Hold a driver at a value: v_km_s, gamma_deg, gamma_rad, psi_deg, psi_rad,
    /// alt_km, lat_deg, lat_rad, lon_deg, lon_rad (initial state), lift_to_drag, cd
    /// (every segment). Repeatable, each driver once.
    #[arg(long = "fix", value_name = "NAME=VALUE", help_heading = "Detection")]
    fix: Vec<String>,
    /// A known switch time (s), held fixed. Repeatable.
    #[arg(
        long = "switch",
        value_name = "T_S",
        allow_negative_numbers = true,
        help_heading = "Detection"
    )]
    switch: Vec<f64>,
    /// Heading-rate sign of the model [default: the track's `# heading_rate:`
    /// line, else correct].
    #[arg(long, value_enum, help_heading = "Model")]
    heading_rate: Option<HeadingArg>,
    /// Iteration limit of each least-squares run (a fit that reaches it has not
    /// converged: exit code 3).
    #[arg(long, value_name = "N", default_value_t = 60, help_heading = "Limits")]
    max_iterations: u64,
    /// How the Jacobian is computed: the variational equations (default) or central
    /// differences in parallel (some 26 times slower on the fixture, and past the
    /// default --max-work in its profile refits; for comparison).
    #[arg(
        long,
        value_enum,
        default_value = "variational",
        help_heading = "Limits"
    )]
    jacobian: JacobianArg,
    #[command(flatten, next_help_heading = "Model")]
    model: super::ModelArgs,
    /// Radar site of a track without site columns: LAT_DEG,LON_DEG,ALT_KM (WGS-84);
    /// for a TDM, a named station NAME=LAT,LON,ALT (repeatable).
    #[arg(
        long,
        value_name = "[NAME=]LAT,LON,ALT",
        allow_negative_numbers = true,
        help_heading = "Input"
    )]
    site: Vec<String>,
    /// Stations of a TDM track: `[[site]]` tables with name, lat_deg, lon_deg,
    /// alt_km (WGS-84) and optional sigma_range_km, sigma_angle_deg,
    /// sigma_range_rate_km_s.
    #[arg(long, value_name = "FILE.toml", help_heading = "Input")]
    pub sites: Option<PathBuf>,
    /// What a TDM's two-way RANGE counts: half the round trip (the station-vehicle
    /// distance, the default) or the whole round trip 2 rho (as beyond writes it).
    #[arg(long, value_enum, default_value = "half", help_heading = "Input")]
    two_way_range: TwoWayArg,
    /// Fit only the points at or after this time (s, the track's t_s).
    #[arg(
        long,
        value_name = "T",
        allow_negative_numbers = true,
        help_heading = "Input"
    )]
    t_start: Option<f64>,
    /// Fit only the points at or before this time (s): with --predict-impact, the
    /// impact as predicted from what was seen up to then.
    #[arg(
        long,
        value_name = "T",
        allow_negative_numbers = true,
        help_heading = "Input"
    )]
    t_end: Option<f64>,
    /// The datum of the track's positions and of the model's air and ground,
    /// overriding the track's own `# datum:` line (an MCAP log's `frame_id`): the
    /// model sphere (the thesis's) or WGS-84 (a position track's lat_deg/alt_km are
    /// then geodetic, converted exactly to the sphere, and the air's altitude and
    /// the ground are measured above the ellipsoid). A CSV or MCAP track that does
    /// not say is read as WGS-84, what a sensor writes; a TDM or OEM flies on the
    /// sphere unless this says otherwise.
    #[arg(long, value_enum, help_heading = "Input")]
    geodetic: Option<GeodeticArg>,
    /// The most model integrations the fit may do, all least-squares runs together;
    /// past it the fit stops with its last solution, not converged (exit code 3).
    #[arg(long, value_name = "N", default_value_t = reentry_fit::fit::budget::DEFAULT_MAX_INTEGRATIONS, help_heading = "Limits")]
    max_work: usize,
    /// The most wall time of the fit (s); past it the fit stops like --max-work.
    #[arg(long, value_name = "S", default_value_t = reentry_fit::fit::budget::DEFAULT_TIME_LIMIT_S, allow_negative_numbers = true, help_heading = "Limits")]
    time_limit: f64,
    /// Radar range 1-sigma (km); overrides the file's sigma_range_km.
    #[arg(
        long,
        value_name = "KM",
        allow_negative_numbers = true,
        help_heading = "Input"
    )]
    sigma_range_km: Option<f64>,
    /// Radar azimuth and elevation 1-sigma (deg); overrides sigma_az_deg/sigma_el_deg.
    #[arg(
        long,
        value_name = "DEG",
        allow_negative_numbers = true,
        help_heading = "Input"
    )]
    sigma_angle_deg: Option<f64>,
    /// Radar range-rate 1-sigma (km/s); overrides sigma_range_rate_km_s.
    #[arg(
        long,
        value_name = "KM_S",
        allow_negative_numbers = true,
        help_heading = "Input"
    )]
    sigma_range_rate_km_s: Option<f64>,
    /// Fit a smooth correction of the air's density with altitude together with the
    /// vehicle (on, the default: real air departs from any standard model by 10 to
    /// 40 %), or take the model's air as it is (off: the thesis's pure model).
    #[arg(long, value_enum, default_value = "on", help_heading = "Model")]
    density_correction: OnOff,
    /// Fit a smooth correction of CL and CD with Mach number together with the
    /// vehicle (on: real aerodynamics drift with Mach by several per cent over a
    /// flight, which the fit would otherwise take for maneuvers), hold every
    /// segment's coefficients at every Mach number (off: the thesis's model), or
    /// let the data choose (auto, the default: without it, and when that finds
    /// maneuvers with it too, started from that fit, keeping the one with the
    /// lower BIC over the drivers the data determine; not run where a linear
    /// prediction at the fit without it puts its BIC out of reach).
    #[arg(long, value_enum, default_value = "auto", help_heading = "Model")]
    mach_correction: OnOffAuto,
    /// Fit each segment's bank with its L/D (free: a vehicle that steers by rolling
    /// its lift, a maneuver may change the bank), fly every segment at zero bank
    /// (zero: the thesis's model), or let the data decide (auto, the default: zero,
    /// unless that fit misfits (chi2/dof above 1 + max(0.1, 5 sqrt(2/dof)) with
    /// the sigmas given), does not converge, or the sigma is estimated; then free
    /// too, the one that converged or the lower BIC kept).
    #[arg(long, value_enum, default_value = "auto", help_heading = "Model")]
    bank: BankArg,
    /// How a fit with the bank flies its bank changes: as rolls centred on the
    /// switch times at one rate estimated with the rest (free, the default; a
    /// step is a roll of no duration), at a known rate in deg/s (e.g. 10), or as
    /// steps (step: a roll that takes time is then found near its midpoint, its
    /// intervals too narrow).
    #[arg(long, value_name = "free|step|DEG_S", default_value = "free", value_parser = reentry_fit::fit::RollRate::parse, help_heading = "Model")]
    roll_rate: reentry_fit::fit::RollRate,
    /// Prior sd of the Mach correction's ln factors of CD and of L/D.
    #[arg(long, value_name = "SIGMA", default_value_t = reentry_fit::fit::mach_prior::SIGMA_LN, help_heading = "Model")]
    mach_sigma: f64,
    /// Correlation length of the Mach correction's prior, in ln(Mach).
    #[arg(long, value_name = "LN_MACH", default_value_t = reentry_fit::fit::mach_prior::CORRELATION_LN_MACH, help_heading = "Model")]
    mach_correlation: f64,
    /// Knot spacing of the Mach correction, in ln(Mach).
    #[arg(long, value_name = "LN_MACH", default_value_t = reentry_fit::fit::mach_prior::KNOT_SPACING_LN_MACH, help_heading = "Model")]
    mach_knot_spacing: f64,
    /// Prior sd of the density correction, in ln(rho) (default 0.5 for the
    /// exponential model, 0.2 for the NRLMSISE-00 climatology, 0.3 for US76 or a
    /// table).
    #[arg(long, value_name = "SIGMA", help_heading = "Model")]
    density_sigma: Option<f64>,
    /// Correlation length of the density correction's prior (km).
    #[arg(long, value_name = "KM", default_value_t = reentry_fit::fit::density_prior::CORRELATION_KM, help_heading = "Model")]
    density_correlation_km: f64,
    /// Knot spacing of the density correction (km).
    #[arg(long, value_name = "KM", default_value_t = reentry_fit::fit::density_prior::KNOT_SPACING_KM, help_heading = "Model")]
    density_knot_spacing_km: f64,
    /// Predict the impact point and time with their 1 sigma and 95 % ellipse
    /// (linearized from the covariance and by Monte-Carlo), assuming no further
    /// maneuver after the track.
    #[arg(long, help_heading = "Outputs")]
    predict_impact: bool,
    /// Monte-Carlo draws of the impact prediction (0: linearized only).
    #[arg(long, value_name = "N", default_value_t = DEFAULT_SAMPLES, help_heading = "Outputs")]
    samples: usize,
    /// Seed of the Monte-Carlo draws.
    #[arg(long, value_name = "S", default_value_t = 1, help_heading = "Outputs")]
    seed: u64,
}

/// Default draws of the impact prediction (`ImpactOptions::default()`'s).
const DEFAULT_SAMPLES: usize = 500;

/// `--two-way-range`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum TwoWayArg {
    /// Half the round trip: the station-vehicle distance.
    Half,
    /// The whole round trip, 2 rho.
    RoundTrip,
}

/// Datum of geodetic positions.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum GeodeticArg {
    /// Latitude and altitude on the model sphere.
    Sphere,
    /// WGS-84 geodetic latitude and ellipsoidal height.
    Wgs84,
}

/// `--bank`.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum BankArg {
    /// Every segment at zero bank.
    Zero,
    /// Each segment's bank fitted.
    Free,
    /// Zero, or free when the data call for it.
    Auto,
}

/// A switch.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum OnOff {
    /// On.
    On,
    /// Off.
    Off,
}

/// A switch that may be left to the data.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum OnOffAuto {
    /// On.
    On,
    /// Off.
    Off,
    /// Chosen by the data.
    Auto,
}

/// Jacobian method.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum JacobianArg {
    /// Forward-sensitivity equations integrated with the state.
    Variational,
    /// Central differences, 2p integrations in parallel.
    CentralDifferences,
}

/// A spinner on standard error, when it is a terminal.
struct Progress(indicatif::ProgressBar);

impl FitObserver for Progress {
    fn window(&self, end_s: f64, points: usize, total: usize) {
        self.0.set_message(format!(
            "fitting the first {points} of {total} points (to t = {end_s:.0} s)"
        ));
        self.0.tick();
    }
    fn iteration(&self, r: &IterationRecord) {
        self.0
            .set_prefix(format!("iteration {:>3}, cost {:.4e}", r.iter, r.cost));
        self.0.tick();
    }
    fn candidate(&self, t_s: f64) {
        self.0
            .println(format!("  maneuver candidate at t = {t_s:.1} s"));
    }
}

impl FitOptionArgs {
    /// The options that command-line arguments (`--max-maneuvers 4`, ...) give, parsed
    /// like `fit`'s (for a library caller, e.g. the `batch` bench).
    pub fn parse<I, T>(args: I) -> Result<Self, clap::Error>
    where
        I: IntoIterator<Item = T>,
        T: Into<std::ffi::OsString> + Clone,
    {
        #[derive(clap::Parser)]
        #[command(name = "reentry-fit fit", no_binary_name = true)]
        struct Options {
            #[command(flatten)]
            options: FitOptionArgs,
        }
        <Options as clap::Parser>::try_parse_from(args).map(|o| o.options)
    }

    /// The analysis these arguments ask for: the one conversion of the command
    /// line into the library's options (the files they name read: a table
    /// atmosphere, a sites file). The library checks the values
    /// ([`Analysis::validate`]); this only parses, and refuses `--samples` and
    /// `--seed` without `--predict-impact`.
    pub fn analysis(&self) -> Result<Analysis, Error> {
        Ok(Analysis {
            load: self.load_options()?,
            fit: self.fit_options()?,
            impact: self.impact_options()?,
        })
    }

    /// The fit options.
    fn fit_options(&self) -> Result<FitOptions, Error> {
        let earth = self.model.earth()?;
        Ok(FitOptions {
            mass_per_area_kg_m2: self.mass_per_area,
            sigma_km: self.sigma_km,
            max_maneuvers: self.max_maneuvers,
            false_alarm: self.false_alarm,
            heading: self.heading_rate.map_or(HeadingRate::Correct, Into::into),
            heading_from_track: self.heading_rate.is_none(),
            earth,
            climatology: reentry_fit::climatology::Climatology::parse(&self.model.atmosphere)?,
            fixed: self
                .fix
                .iter()
                .map(|s| s.parse::<Fixed>())
                .collect::<Result<_, _>>()?,
            known_switches_s: self.switch.clone(),
            max_iterations: self.max_iterations,
            work_limit: reentry_fit::fit::budget::WorkLimit {
                max_integrations: self.max_work,
                time_limit_s: self.time_limit,
            },
            jacobian: match self.jacobian {
                JacobianArg::Variational => reentry_fit::fit::JacobianMethod::Variational,
                JacobianArg::CentralDifferences => {
                    reentry_fit::fit::JacobianMethod::CentralDifference
                }
            },
            density_correction: reentry_fit::fit::DensityCorrectionOptions {
                enabled: self.density_correction == OnOff::On,
                sigma_ln: self.density_sigma,
                correlation_km: self.density_correlation_km,
                knot_spacing_km: self.density_knot_spacing_km,
            },
            mach_correction: reentry_fit::fit::MachCorrectionOptions {
                enabled: self.mach_correction == OnOffAuto::On,
                auto: self.mach_correction == OnOffAuto::Auto,
                sigma_ln: self.mach_sigma,
                correlation_ln_mach: self.mach_correlation,
                knot_spacing_ln_mach: self.mach_knot_spacing,
                top_mach: None,
            },
            bank: match self.bank {
                BankArg::Zero => reentry_fit::fit::BankFit::Zero,
                BankArg::Free => reentry_fit::fit::BankFit::Free,
                BankArg::Auto => reentry_fit::fit::BankFit::Auto,
            },
            roll_rate: self.roll_rate,
            ..FitOptions::default()
        })
    }

    /// How the track is to be read: the datum, the radar site or the TDM's
    /// stations (`--sites` first, `--site NAME=...` adding or moving one), the
    /// radar sigmas (angles given in degrees).
    fn load_options(&self) -> Result<LoadOptions, Error> {
        let (site, named) = super::ccsds::split_sites(&self.site)?;
        let mut stations = match &self.sites {
            Some(f) => reentry_fit::ccsds::sites::read_sites_toml(f)?,
            None => Vec::new(),
        };
        for s in named {
            match stations
                .iter_mut()
                .find(|t| t.name.eq_ignore_ascii_case(&s.name))
            {
                // The command line moves a station of the file, keeping its sigmas.
                Some(t) => t.site = s.site,
                None => stations.push(s),
            }
        }
        let angle = self.sigma_angle_deg.map(f64::to_radians);
        Ok(LoadOptions {
            radius_km: self.model.radius_km(),
            geodetic: self.geodetic.map(|g| match g {
                GeodeticArg::Sphere => Geodetic::Sphere,
                GeodeticArg::Wgs84 => Geodetic::Wgs84,
            }),
            site,
            stations,
            radar_sigma: [
                self.sigma_range_km,
                angle,
                angle,
                self.sigma_range_rate_km_s,
            ],
            t_start_s: self.t_start,
            t_end_s: self.t_end,
            two_way_range: match self.two_way_range {
                TwoWayArg::Half => reentry_fit::ccsds::tdm::TwoWayRange::Half,
                TwoWayArg::RoundTrip => reentry_fit::ccsds::tdm::TwoWayRange::RoundTrip,
            },
        })
    }

    /// The impact prediction's draws with `--predict-impact`; `--samples` and
    /// `--seed` belong to it.
    fn impact_options(&self) -> Result<Option<ImpactOptions>, Error> {
        if self.predict_impact {
            return Ok(Some(ImpactOptions {
                samples: self.samples,
                seed: self.seed,
            }));
        }
        let default = ImpactOptions::default();
        if self.samples != default.samples || self.seed != default.seed {
            return Err(Error::Usage(
                "--samples and --seed set the Monte-Carlo draws of --predict-impact; give it too"
                    .into(),
            ));
        }
        Ok(None)
    }
}

impl FitArgs {
    /// The CCSDS messages to write (`--oem`, `--rdm` and what they say), dated
    /// `SOURCE_DATE_EPOCH` when it is set.
    pub fn ccsds_outputs(&self) -> CcsdsOutputs {
        let c = &self.ccsds;
        CcsdsOutputs {
            oem: c.oem.clone(),
            rdm: c.rdm.clone(),
            epoch: c.epoch.clone(),
            oem_frame: c.oem_frame.inertial(),
            object_name: c.object_name.clone(),
            object_id: c.object_id.clone(),
            originator: c.originator.clone(),
            creation: Some(super::ccsds::creation_date()),
        }
    }

    /// What to write: the files these arguments name, and the command line for
    /// the log.
    pub fn outputs(&self) -> Outputs {
        Outputs {
            json: self.json.clone(),
            out_dir: self.out_dir.clone(),
            log: self.log.clone(),
            ccsds: self.ccsds_outputs(),
            command_line: Some(std::env::args().collect::<Vec<_>>().join(" ")),
        }
    }
}

/// The progress spinner, when standard error is a terminal.
fn progress() -> Option<Arc<dyn FitObserver>> {
    if !std::io::stderr().is_terminal() {
        return None;
    }
    let pb = indicatif::ProgressBar::new_spinner();
    pb.set_style(
        indicatif::ProgressStyle::with_template("{spinner} {prefix} {msg} [{elapsed}]")
            .expect("valid template"),
    );
    Some(Arc::new(Progress(pb)))
}

/// `reentry-fit fit`: reads the track, refuses outputs that cannot be written,
/// fits, writes what the arguments ask for, prints the summary; returns the exit
/// code (0 converged, 3 not).
pub fn run(a: &FitArgs) -> Result<i32, Error> {
    let outcome = a
        .outputs()
        .run(&a.options.analysis()?, &a.track, progress())?;
    print!("{}", outcome.report.summary());
    Ok(outcome.exit_code())
}
