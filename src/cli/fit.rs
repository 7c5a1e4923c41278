//! `reentry-fit [fit] TRACK.csv [--sigma-km X] [--mass-per-area M] [--max-maneuvers K]
//! [--false-alarm P] [--json FILE] [--out-dir DIR] [--fix NAME=VALUE] [--switch T]`.

use std::io::{IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::sync::Arc;

use clap::Args;
use reentry_fit::error::{Error, EXIT_NOT_CONVERGED, EXIT_OK};
use reentry_fit::fit::lm::IterationRecord;
use reentry_fit::fit::report::FitReport;
use reentry_fit::fit::{fit_track_observed, FitObserver, FitOptions, Fixed};
use reentry_fit::io::{residuals_csv, trajectory_csv, write_atomically};
use reentry_fit::model::state::idx;
use reentry_fit::track;

use super::HeadingArg;
use reentry_fit::fit::options::positive;

/// `reentry-fit fit`: the track, what to write, and the fit's options.
#[derive(Debug, Args)]
pub struct FitArgs {
    /// Track file: CSV with t_s or time_utc (ISO-8601) and either positions
    /// (lat_deg, lon_deg, alt_km [, sigma_km | sigma_h_km, sigma_v_km]) or radar
    /// measurements (range_km, az_deg, el_deg [, range_rate_km_s], their sigma_*
    /// columns or options, site_lat_deg, site_lon_deg, site_alt_km or --site); or an
    /// MCAP log (.mcap) with a /track/observed channel (and /track/radar for a radar track).
    pub track: PathBuf,
    /// Write the JSON report here.
    #[arg(long, value_name = "FILE")]
    pub json: Option<PathBuf>,
    /// Log the run as MCAP here (default with --out-dir: DIR/run.mcap).
    #[arg(long, value_name = "FILE.mcap")]
    pub log: Option<PathBuf>,
    /// Write fit.csv (fitted trajectory, 1-s grid), residuals.csv, report.json,
    /// run.mcap (the run log) and plots/ (diagnostic figures) here.
    #[arg(long, value_name = "DIR")]
    pub out_dir: Option<PathBuf>,
    #[command(flatten)]
    pub options: FitOptionArgs,
}

/// The options of a fit: everything of `fit` but the track and the files to write.
/// `batch` and the Python bindings flatten this same struct, so an option added
/// here works everywhere, parsed and checked the same way.
#[derive(Clone, Debug, Args)]
pub struct FitOptionArgs {
    /// Position sigma on every axis (km); overrides the file's. Without it and
    /// without sigma columns, a common sigma is estimated from the residuals (a
    /// radar track always needs its sigmas).
    #[arg(long, value_name = "X", allow_negative_numbers = true)]
    sigma_km: Option<f64>,
    /// Mass per reference area m/S that fixes the scale of CL and CD (kg/m²); L/D and
    /// the ballistic coefficient do not depend on it.
    #[arg(long, value_name = "M", default_value_t = reentry_fit::model::constants::THESIS_MASS_PER_AREA_KG_M2, allow_negative_numbers = true)]
    mass_per_area: f64,
    /// Most maneuvers to detect.
    #[arg(long, value_name = "K", default_value_t = 6)]
    max_maneuvers: usize,
    /// False-alarm probability of each detection (family-wise over a scan).
    #[arg(
        long,
        value_name = "P",
        default_value_t = 1e-3,
        allow_negative_numbers = true
    )]
    false_alarm: f64,
    /// Hold a driver at a value: v_km_s, gamma_deg, gamma_rad, psi_deg, psi_rad,
    /// alt_km, lat_deg, lat_rad, lon_deg, lon_rad (initial state), lift_to_drag, cd
    /// (every segment). Repeatable, each driver once.
    #[arg(long = "fix", value_name = "NAME=VALUE")]
    fix: Vec<String>,
    /// A known switch time (s), held fixed. Repeatable.
    #[arg(long = "switch", value_name = "T_S", allow_negative_numbers = true)]
    switch: Vec<f64>,
    /// Heading-rate sign of the model.
    #[arg(long, value_enum, default_value = "correct")]
    heading_rate: HeadingArg,
    /// Iteration limit of each least-squares run (a fit that reaches it has not
    /// converged: exit code 3).
    #[arg(long, value_name = "N", default_value_t = 60)]
    max_iterations: u64,
    /// How the Jacobian is computed: the variational equations (default) or central
    /// differences in parallel (7 times slower; for comparison).
    #[arg(long, value_enum, default_value = "variational")]
    jacobian: JacobianArg,
    #[command(flatten)]
    model: super::ModelArgs,
    /// Radar site of a track without site columns: LAT_DEG,LON_DEG,ALT_KM (WGS-84);
    /// for a TDM, a named station NAME=LAT,LON,ALT (repeatable).
    #[arg(long, value_name = "[NAME=]LAT,LON,ALT", allow_negative_numbers = true)]
    site: Vec<String>,
    #[command(flatten)]
    pub ccsds: super::ccsds::CcsdsFitArgs,
    /// The datum of the track's positions and of the model's air and ground,
    /// overriding the track's own `# datum:` line (an MCAP log's `frame_id`): the
    /// model sphere (the thesis's) or WGS-84 (a position track's lat_deg/alt_km are
    /// then geodetic, converted exactly to the sphere, and the air's altitude and
    /// the ground are measured above the ellipsoid). A CSV or MCAP track that does
    /// not say is read as WGS-84, what a sensor writes; a TDM or OEM flies on the
    /// sphere unless this says otherwise.
    #[arg(long, value_enum)]
    geodetic: Option<GeodeticArg>,
    /// The most model integrations the fit may do, all least-squares runs together;
    /// past it the fit stops with its last solution, not converged (exit code 3).
    #[arg(long, value_name = "N", default_value_t = reentry_fit::fit::budget::DEFAULT_MAX_INTEGRATIONS)]
    max_work: usize,
    /// The most wall time of the fit (s); past it the fit stops like --max-work.
    #[arg(long, value_name = "S", default_value_t = reentry_fit::fit::budget::DEFAULT_TIME_LIMIT_S, allow_negative_numbers = true)]
    time_limit: f64,
    /// Radar range 1-sigma (km); overrides the file's sigma_range_km.
    #[arg(long, value_name = "KM", allow_negative_numbers = true)]
    sigma_range_km: Option<f64>,
    /// Radar azimuth and elevation 1-sigma (deg); overrides sigma_az_deg/sigma_el_deg.
    #[arg(long, value_name = "DEG", allow_negative_numbers = true)]
    sigma_angle_deg: Option<f64>,
    /// Radar range-rate 1-sigma (km/s); overrides sigma_range_rate_km_s.
    #[arg(long, value_name = "KM_S", allow_negative_numbers = true)]
    sigma_range_rate_km_s: Option<f64>,
    /// Fit a smooth correction of the air's density with altitude together with the
    /// vehicle (on, the default: real air departs from any standard model by 10 to
    /// 40 %), or take the model's air as it is (off: the thesis's pure model).
    #[arg(long, value_enum, default_value = "on")]
    density_correction: OnOff,
    /// Fit a smooth correction of CL and CD with Mach number together with the
    /// vehicle (on: real aerodynamics drift with Mach by several per cent over a
    /// flight, which the fit would otherwise take for maneuvers), hold every
    /// segment's coefficients at every Mach number (off, the default: the
    /// thesis's model, and the lower detection limit for small L/D steps), or let
    /// the data choose (auto: without it, and when that finds maneuvers with it
    /// too, keeping the fit with the lower BIC).
    #[arg(long, value_enum, default_value = "off")]
    mach_correction: OnOffAuto,
    /// Prior sd of the Mach correction's ln factors of CD and of L/D.
    #[arg(long, value_name = "SIGMA", default_value_t = reentry_fit::fit::mach_prior::SIGMA_LN)]
    mach_sigma: f64,
    /// Correlation length of the Mach correction's prior, in ln(Mach).
    #[arg(long, value_name = "LN_MACH", default_value_t = reentry_fit::fit::mach_prior::CORRELATION_LN_MACH)]
    mach_correlation: f64,
    /// Knot spacing of the Mach correction, in ln(Mach).
    #[arg(long, value_name = "LN_MACH", default_value_t = reentry_fit::fit::mach_prior::KNOT_SPACING_LN_MACH)]
    mach_knot_spacing: f64,
    /// Prior sd of the density correction, in ln(rho) (default 0.5 for the
    /// exponential model, 0.3 for US76 or a table).
    #[arg(long, value_name = "SIGMA")]
    density_sigma: Option<f64>,
    /// Correlation length of the density correction's prior (km).
    #[arg(long, value_name = "KM", default_value_t = reentry_fit::fit::density_prior::CORRELATION_KM)]
    density_correlation_km: f64,
    /// Knot spacing of the density correction (km).
    #[arg(long, value_name = "KM", default_value_t = reentry_fit::fit::density_prior::KNOT_SPACING_KM)]
    density_knot_spacing_km: f64,
    /// Predict the impact point and time with their 1 sigma and 95 % ellipse
    /// (linearized from the covariance and by Monte-Carlo), assuming no further
    /// maneuver after the track.
    #[arg(long)]
    predict_impact: bool,
    /// Monte-Carlo draws of the impact prediction (0: linearized only).
    #[arg(long, value_name = "N", default_value_t = DEFAULT_SAMPLES)]
    samples: usize,
    /// Seed of the Monte-Carlo draws.
    #[arg(long, value_name = "S", default_value_t = 1)]
    seed: u64,
}

/// Fewest Monte-Carlo draws of an impact prediction (a covariance of 3 quantities
/// from fewer is noise).
const MIN_SAMPLES: usize = 10;
/// Most Monte-Carlo draws (each holds a normal vector per driver until it is flown).
const MAX_SAMPLES: usize = 1_000_000;
/// Default draws.
const DEFAULT_SAMPLES: usize = 500;

/// Datum of geodetic positions.
#[derive(Clone, Copy, Debug, PartialEq, Eq, clap::ValueEnum)]
pub enum GeodeticArg {
    /// Latitude and altitude on the model sphere.
    Sphere,
    /// WGS-84 geodetic latitude and ellipsoidal height.
    Wgs84,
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

/// Parses `NAME=VALUE` into a held driver (degrees turned into radians); the
/// value's range is checked by `FitOptions::validate`, like a value from any caller.
fn parse_fix(s: &str) -> Result<Fixed, Error> {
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

    /// The files these options name and read (a table atmosphere, a TDM's sites).
    pub fn named_files(&self) -> Vec<PathBuf> {
        let table = self
            .model
            .atmosphere
            .strip_prefix("table:")
            .map(PathBuf::from);
        table.into_iter().chain(self.ccsds.sites.clone()).collect()
    }

    /// The fit options these arguments give (checked by the fit itself).
    pub fn options(&self) -> Result<FitOptions, Error> {
        let earth = self.model.earth()?;
        Ok(FitOptions {
            mass_per_area_kg_m2: self.mass_per_area,
            sigma_km: self.sigma_km,
            max_maneuvers: self.max_maneuvers,
            false_alarm: self.false_alarm,
            heading: self.heading_rate.into(),
            earth,
            fixed: self
                .fix
                .iter()
                .map(|s| parse_fix(s))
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
            },
            ..FitOptions::default()
        })
    }

    /// How the track file is to be read.
    fn read_options(&self, radius_km: f64) -> Result<track::ReadOptions, Error> {
        let angle = self
            .sigma_angle_deg
            .map(|s| positive("--sigma-angle-deg", s).map(f64::to_radians))
            .transpose()?;
        Ok(track::ReadOptions {
            radius_km,
            geodetic: self.geodetic.map(|g| match g {
                GeodeticArg::Sphere => track::Geodetic::Sphere,
                GeodeticArg::Wgs84 => track::Geodetic::Wgs84,
            }),
            site: super::ccsds::split_sites(&self.site)?.0,
            radar_sigma: [
                self.sigma_range_km
                    .map(|s| positive("--sigma-range-km", s))
                    .transpose()?,
                angle,
                angle,
                self.sigma_range_rate_km_s
                    .map(|s| positive("--sigma-range-rate-km-s", s))
                    .transpose()?,
            ],
        })
    }

    /// `--samples` and `--seed` belong to `--predict-impact`; the draws are 0
    /// (linearized only) or enough for a covariance, and few enough to hold.
    pub fn check_impact_options(&self) -> Result<(), Error> {
        if self.predict_impact {
            if self.samples != 0 && !(MIN_SAMPLES..=MAX_SAMPLES).contains(&self.samples) {
                return Err(Error::Usage(format!(
                    "--samples {}: give 0 (linearized only) or {MIN_SAMPLES} to {MAX_SAMPLES} Monte-Carlo draws",
                    self.samples
                )));
            }
        } else if self.samples != DEFAULT_SAMPLES || self.seed != 1 {
            return Err(Error::Usage(
                "--samples and --seed set the Monte-Carlo draws of --predict-impact; give it too"
                    .into(),
            ));
        }
        Ok(())
    }

    /// The track: a CSV read with `read`, the observed track of an MCAP log, or a
    /// CCSDS message; and the datum in force with why (`--geodetic`, else what the
    /// file says, else WGS-84 for a CSV or MCAP track and the sphere for a CCSDS
    /// one, whose positions are not geodetic).
    fn read_track(
        &self,
        path: &Path,
        read: &track::ReadOptions,
    ) -> Result<(track::Track, track::Geodetic, String), Error> {
        let is_mcap = path
            .extension()
            .is_some_and(|e| e.eq_ignore_ascii_case("mcap"));
        let (track, silent_default, kind) = if is_mcap {
            let t = reentry_fit::io::mcap_track::read_track_with(path, read)?;
            (t, track::Geodetic::Wgs84, "MCAP")
        } else if let Some(t) = super::ccsds::read_track(path, &self.ccsds, &self.site, read)? {
            (t, track::Geodetic::Sphere, "CCSDS")
        } else {
            let t = track::read_csv_with(path, read)?;
            (t, track::Geodetic::Wgs84, "CSV")
        };
        read.check_against(&track)?;
        let (datum, why) = match (read.geodetic, track.datum) {
            (Some(g), _) => (g, "given by --geodetic".to_string()),
            (None, Some(g)) => (
                g,
                match kind {
                    "MCAP" => format!("the log's frame_id \"{}\"", g.name()),
                    _ => format!("the track's `# datum: {}` line", g.name()),
                },
            ),
            (None, None) => (
                silent_default,
                match kind {
                    "CCSDS" => "a CCSDS message's positions are not geodetic: the air and ground on the model sphere (--geodetic wgs84 for the ellipsoid)".to_string(),
                    "MCAP" => "the log's frame_id does not name a datum: read as WGS-84, what a sensor writes (--geodetic sphere for positions on the model sphere)".to_string(),
                    _ => "the track has no `# datum:` line: read as WGS-84, what a sensor writes (--geodetic sphere for positions on the model sphere)".to_string(),
                },
            ),
        };
        Ok((track, datum, why))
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

/// A finished fit: the track read, the options it was fitted with, the result and
/// its report (impact prediction and notes included), nothing written yet.
pub struct FitOutcome {
    /// The track as read.
    pub track: track::Track,
    /// The options of the fit (the datum of the track in force).
    pub options: FitOptions,
    /// The fit.
    pub result: reentry_fit::fit::FitResult,
    /// Its report, as `--json` writes it.
    pub report: FitReport,
}

impl FitOutcome {
    /// The exit code of the fit: 0 converged, 3 not.
    pub fn exit_code(&self) -> i32 {
        if self.report.converged {
            EXIT_OK
        } else {
            EXIT_NOT_CONVERGED
        }
    }
}

impl FitOptionArgs {
    /// Reads the track at `path` and fits it with these options: what `fit` does
    /// before it writes anything (every check of the options and of the file
    /// included). `observer` sees the fit's progress.
    pub fn fit(
        &self,
        path: &Path,
        observer: Option<Arc<dyn FitObserver>>,
    ) -> Result<FitOutcome, Error> {
        let mut opts = self.options()?;
        let read = self.read_options(opts.earth.radius_km)?;
        self.check_impact_options()?;
        let (track, datum, datum_why) = self.read_track(path, &read)?;
        opts.earth.altitude_datum = match datum {
            track::Geodetic::Sphere => reentry_fit::model::AltitudeDatum::Sphere,
            track::Geodetic::Wgs84 => reentry_fit::model::AltitudeDatum::Wgs84,
        };
        super::ccsds::check_fit_args(&self.ccsds, &track, self.predict_impact)?;
        let res = fit_track_observed(&track, &opts, observer)?;
        let mut report = FitReport::new(&res, &opts, &path.display().to_string());
        if read.radar_sigma.iter().any(Option::is_some) {
            report.sigma.source = "command line (radar options) and file".into();
        }
        report
            .notes
            .push(format!("Datum: {} ({datum_why}).", datum.name()));
        if let Some(made) = track.heading_rate.filter(|&h| h != opts.heading) {
            let name = |h| match h {
                reentry_fit::model::HeadingRate::Correct => "correct",
                reentry_fit::model::HeadingRate::Thesis => "thesis",
            };
            report.notes.push(format!(
                "WARNING: the track says it was made with the {} heading-rate sign (its `# heading_rate:` line) and the fit flies the {} one: give --heading-rate {}.",
                name(made),
                name(opts.heading),
                name(made)
            ));
        }
        if self.predict_impact {
            match reentry_fit::fit::impact::predict_impact(&res, self.samples, self.seed) {
                Ok(mut p) => {
                    p.time_utc = res
                        .epoch_utc
                        .as_deref()
                        .and_then(|e| track::utc_at(e, p.t_s));
                    report.impact = Some(p);
                }
                Err(e) => report.impact_error = Some(e.to_string()),
            }
        }
        Ok(FitOutcome {
            track,
            options: opts,
            result: res,
            report,
        })
    }
}

/// Writes `report` as `--json` does (pretty JSON and a final newline).
pub fn write_report_json(report: &FitReport, w: &mut dyn Write) -> std::io::Result<()> {
    serde_json::to_writer_pretty(&mut *w, report).map_err(std::io::Error::other)?;
    writeln!(w)
}

/// `reentry-fit fit`: fits, writes what the arguments ask for, prints the summary;
/// returns the exit code (0 converged, 3 not).
pub fn run(a: &FitArgs) -> Result<i32, Error> {
    run_with(a, progress())
}

/// What [`run`] does without the progress spinner and the summary on standard
/// output (the Python bindings): fits, writes what the arguments ask for.
pub fn run_silent(a: &FitArgs) -> Result<FitOutcome, Error> {
    let outcome = a.options.fit(&a.track, None)?;
    write_outputs(a, &outcome)?;
    Ok(outcome)
}

fn run_with(a: &FitArgs, observer: Option<Arc<dyn FitObserver>>) -> Result<i32, Error> {
    let outcome = a.options.fit(&a.track, observer)?;
    write_outputs(a, &outcome)?;
    print!("{}", outcome.report.summary());
    Ok(outcome.exit_code())
}

/// Writes what the arguments ask for: the JSON report, the `--out-dir` files and
/// figures, the MCAP log.
fn write_outputs(a: &FitArgs, outcome: &FitOutcome) -> Result<(), Error> {
    let FitOutcome {
        track,
        options: opts,
        result: res,
        report,
    } = outcome;
    let json = |w: &mut dyn Write| write_report_json(report, w);
    if let Some(path) = &a.json {
        write_atomically(path, json)?;
    }
    super::ccsds::write_fit_outputs(&a.options.ccsds, track, res, report)?;
    let log_path = a
        .log
        .clone()
        .or_else(|| a.out_dir.as_ref().map(|d| d.join("run.mcap")));
    if a.out_dir.is_none() && log_path.is_none() {
        return Ok(());
    }
    // The nine-state fitted flight, integrated only for the outputs that show it.
    let traj = res.trajectory()?;
    if let Some(dir) = &a.out_dir {
        std::fs::create_dir_all(dir).map_err(|source| Error::Output {
            path: dir.clone(),
            source,
        })?;
        write_atomically(&dir.join("fit.csv"), |w| {
            trajectory_csv::write(&traj, 1.0, w)
        })?;
        write_atomically(&dir.join("residuals.csv"), |w| {
            residuals_csv::write(track, res, w)
        })?;
        write_atomically(&dir.join("report.json"), json)?;
        let figures =
            reentry_fit::plot::fit_plots::figures(track, res, &traj, report.impact.as_ref());
        super::plot::write_all(&figures, &dir.join("plots"), reentry_fit::plot::Format::Png)?;
    }
    if let Some(path) = &log_path {
        let settings = [
            (
                "solver",
                "Levenberg-Marquardt (argmin Executor)".to_string(),
            ),
            (
                "jacobian",
                match opts.jacobian {
                    reentry_fit::fit::JacobianMethod::Variational => "variational equations",
                    reentry_fit::fit::JacobianMethod::CentralDifference => "central differences",
                }
                .to_string(),
            ),
            ("rel_tol", opts.settings.tol.rel.to_string()),
            ("abs_tol", opts.settings.tol.abs.to_string()),
            ("false_alarm", opts.false_alarm.to_string()),
            ("max_maneuvers", opts.max_maneuvers.to_string()),
            ("mass_per_area_kg_m2", opts.mass_per_area_kg_m2.to_string()),
            ("atmosphere", opts.earth.atmosphere.describe()),
            (
                "density_correction",
                if opts.density_correction.enabled {
                    let dc = &opts.density_correction;
                    format!(
                        "on: prior sd {} in ln rho, correlation {} km, knots every {} km",
                        dc.sigma_ln.map_or_else(
                            || reentry_fit::fit::density_prior::default_sigma_ln(
                                &opts.earth.atmosphere
                            )
                            .to_string(),
                            |x| x.to_string()
                        ),
                        dc.correlation_km,
                        dc.knot_spacing_km
                    )
                } else {
                    "off".to_string()
                },
            ),
            (
                "mach_correction",
                if opts.mach_correction.enabled || opts.mach_correction.auto {
                    let mc = &opts.mach_correction;
                    format!(
                        "{}: prior sd {} in ln CD and ln L/D, correlation {} in ln Mach, knots every {}",
                        if mc.auto { "auto" } else { "on" },
                        mc.sigma_ln,
                        mc.correlation_ln_mach,
                        mc.knot_spacing_ln_mach
                    )
                } else {
                    "off".to_string()
                },
            ),
        ];
        reentry_fit::runlog::write_fit_log(
            path,
            track,
            res,
            &traj,
            report,
            &std::env::args().collect::<Vec<_>>(),
            &settings,
        )?;
    }
    Ok(())
}
