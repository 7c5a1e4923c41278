//! Command-line interface: argument definitions and one module per command. The
//! rest of the library knows nothing of this layer; it is part of the library so
//! that the binary, `batch` and the Python bindings (python/) share one definition
//! of every option (`fit::FitOptionArgs`).

pub mod batch;
pub mod ccsds;
pub mod fit;
pub mod plot;
#[cfg(feature = "replay")]
pub mod replay;
pub mod simulate;
pub mod synth;

use std::path::PathBuf;

use clap::{Parser, Subcommand, ValueEnum};
use reentry_fit::error::Error;
use reentry_fit::model::HeadingRate;

/// Reconstruct re-entry trajectories from tracking data and find the maneuvers.
///
/// `reentry-fit TRACK.csv [OPTIONS]` is short for `reentry-fit fit TRACK.csv`.
#[derive(Debug, Parser)]
#[command(name = "reentry-fit", version, about, long_about = None)]
pub struct Cli {
    /// Show the fit's trace on standard error: each least-squares run, each
    /// candidate tried and why it was kept or withdrawn (-v); more detail (-vv).
    #[arg(short, long, action = clap::ArgAction::Count, global = true)]
    pub verbose: u8,
    #[command(subcommand)]
    command: Command,
}

/// The heading-rate sign of the model.
#[derive(Clone, Copy, Debug, ValueEnum)]
pub enum HeadingArg {
    /// The correct great-circle term.
    Correct,
    /// The thesis's sign (to reproduce its published trajectories).
    Thesis,
}

impl From<HeadingArg> for HeadingRate {
    fn from(h: HeadingArg) -> Self {
        match h {
            HeadingArg::Correct => HeadingRate::Correct,
            HeadingArg::Thesis => HeadingRate::Thesis,
        }
    }
}

/// Parses `LAT_DEG,LON_DEG,ALT_KM` into a WGS-84 site (`limits::parse_site`);
/// the message names `option`.
pub fn parse_site(option: &str, s: &str) -> Result<reentry_fit::geodesy::Site, Error> {
    reentry_fit::limits::parse_site(s).map_err(|why| Error::Usage(format!("{option} {s}: {why}")))
}

/// Model options of a fit (the planet the track is fitted over).
#[derive(Clone, Debug, clap::Args)]
pub struct ModelArgs {
    /// Gravity model: the thesis's constant g, or mu/r² (mu = 398600.4418 km³/s²).
    #[arg(long, value_enum, default_value = "constant")]
    pub gravity: GravityArg,
    /// Fly over a rotating Earth (omega = 7.2921159e-5 rad/s; Vinh's full equations
    /// with the Coriolis and transport terms; the state stays Earth-relative).
    #[arg(long)]
    pub rotating: bool,
    /// The model's atmosphere: `exponential` (the thesis's, 1.752 kg/m³ with
    /// H = 6.7 km), `us76` (the U.S. Standard Atmosphere 1976) or `table:FILE` (a CSV
    /// of alt_km, density_kg_m3[, temperature_k]; docs/formats.md). The fit corrects
    /// it with altitude unless --density-correction off.
    #[arg(long, value_name = "MODEL", default_value = "exponential")]
    pub atmosphere: String,
}

/// Gravity model.
#[derive(Clone, Copy, Debug, clap::ValueEnum)]
pub enum GravityArg {
    /// g = 9.81e-3 km/s² everywhere (the thesis).
    Constant,
    /// g = mu / r².
    InverseSquare,
}

impl ModelArgs {
    /// The radius of the model sphere (km): the Earth's of [`Self::earth`].
    pub fn radius_km(&self) -> f64 {
        reentry_fit::model::Earth::default().radius_km
    }

    /// The Earth these options describe (reading a table atmosphere's file).
    pub fn earth(&self) -> Result<reentry_fit::model::Earth, Error> {
        use reentry_fit::model::{constants, Earth, Gravity};
        let atmosphere = reentry_fit::io::atmosphere_csv::atmosphere(&self.atmosphere)?;
        Ok(Earth {
            gravity: match self.gravity {
                GravityArg::Constant => Gravity::default(),
                GravityArg::InverseSquare => Gravity::InverseSquare {
                    mu_km3_s2: constants::MU_EARTH_KM3_S2,
                },
            },
            atmosphere,
            rotation_rad_s: if self.rotating {
                constants::EARTH_ROTATION_RAD_S
            } else {
                0.0
            },
            ..Earth::default()
        })
    }
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Fly a scenario and write its trajectory CSV (docs/formats.md, "Trajectory CSV").
    Simulate {
        /// Scenario file (TOML).
        scenario: PathBuf,
        /// Write the trajectory here instead of standard output.
        #[arg(long, value_name = "FILE.csv")]
        out: Option<PathBuf>,
        /// Output step in seconds (default: the scenario's `output.step_s`, else 1).
        #[arg(long, value_name = "S", allow_negative_numbers = true)]
        step: Option<f64>,
        /// Also log the run as MCAP.
        #[arg(long, value_name = "FILE.mcap")]
        log: Option<PathBuf>,
    },
    /// Sample a simulated flight and add Gaussian noise: a synthetic track, and
    /// TRACK.truth.json beside it.
    Synth(synth::SynthArgs),
    /// Fit a track: initial state, CL/CD per segment, switch times; detect maneuvers.
    Fit(fit::FitArgs),
    /// Draw the thesis's twelve trajectory plots from a trajectory CSV.
    Plot(plot::PlotArgs),
    /// Tabulate and draw the first-order (Vinh) shallow-glide relations.
    Vinh(plot::VinhArgs),
    /// Fit many tracks in parallel: one report per track and a summary table.
    Batch(batch::BatchArgs),
    /// Replay an MCAP run log into a Rerun recording.
    #[cfg(feature = "replay")]
    Replay(replay::ReplayArgs),
}

/// Runs the parsed command; returns the exit code.
pub fn run(cli: Cli) -> Result<i32, Error> {
    match cli.command {
        Command::Simulate {
            scenario,
            out,
            step,
            log,
        } => simulate::run(&scenario, out.as_deref(), step, log.as_deref()),
        Command::Synth(a) => synth::run(&a),
        Command::Fit(a) => fit::run(&a),
        Command::Plot(a) => plot::run_plot(&a),
        Command::Vinh(a) => plot::run_vinh(&a),
        Command::Batch(a) => batch::run(&a),
        #[cfg(feature = "replay")]
        Command::Replay(a) => replay::run(&a),
    }
}

/// The names of the subcommands, for `reentry-fit TRACK.csv` (an implicit `fit`).
pub const SUBCOMMANDS: [&str; 8] = [
    "simulate", "synth", "fit", "batch", "plot", "vinh", "replay", "help",
];

pub use reentry_fit::fit::options::positive;
