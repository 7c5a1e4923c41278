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
pub mod watch;

use std::path::PathBuf;

use clap::{Parser, Subcommand, ValueEnum};
use reentry_fit::error::Error;
use reentry_fit::model::HeadingRate;

/// Reconstruct re-entry trajectories from tracking data and find the maneuvers.
#[derive(Debug, Parser)]
#[command(
    name = "reentry-fit",
    version,
    about,
    long_about = None,
    after_help = "`reentry-fit TRACK [OPTIONS]` is short for `reentry-fit fit TRACK [OPTIONS]`.\n\nExamples:\n  reentry-fit fixtures/thesis-marv-1hz.csv                 fit a track, print the summary\n  reentry-fit check my-track.csv                           what a fit would assume, in milliseconds\n  reentry-fit fit my-track.csv --predict-impact --out-dir out\n  reentry-fit batch tracks/ --out-dir batch-out --jobs 2"
)]
pub struct Cli {
    /// Show the run's trace on standard error (a fit's: each least-squares run,
    /// each candidate tried and why it was kept or withdrawn) (-v); more (-vv).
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
    /// The model's atmosphere: `exponential` (the thesis's, 1.752 kg/m³
    /// with H = 6.7 km), `us76` (the U.S. Standard Atmosphere 1976), `table:FILE` (a
    /// CSV of alt_km, density_kg_m3[, temperature_k]; docs/formats.md), `nrlmsise00`
    /// (the NRLMSISE-00 climatology where and when the track flies each altitude,
    /// from its time_utc; `nrlmsise00:UTC` gives the time of the track's first
    /// point, `nrlmsise00:UTC,LAT,LON` one time and place for all altitudes; prior
    /// sd 0.2 in ln rho) or `auto` (the default: `nrlmsise00` for a track that
    /// gives its date, else `exponential`). The fit corrects it with altitude
    /// unless --density-correction off.
    #[arg(long, value_name = "MODEL", default_value = "auto")]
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
    /// Follow a track as it arrives (a growing file, standard input, or a finished
    /// file replayed): a look every few seconds of data, an alert when a maneuver
    /// is declared, withdrawn or changed, and the final report; JSON lines.
    Watch(watch::WatchArgs),
    /// Fit many tracks in parallel: one report per track and a summary table.
    Batch(batch::BatchArgs),
    /// Read a track and say what a fit of it would assume (datum, heading-rate
    /// sign, sigmas), and what it holds (span, sampling, gaps, sites), in
    /// milliseconds.
    Check(fit::CheckArgs),
    /// Replay an MCAP run log into a Rerun recording: runs `reentry-fit-replay`
    /// (beside this binary; built apart, with the Rerun SDK: `cargo build
    /// --release -p reentry-fit-replay`). `reentry-fit replay --help` gives its
    /// options.
    #[command(disable_help_flag = true)]
    Replay {
        /// The replay's arguments: FILE.mcap [--save FILE.rrd] [--connect URL]
        /// [--spawn].
        #[arg(
            trailing_var_arg = true,
            allow_hyphen_values = true,
            value_name = "ARGS"
        )]
        args: Vec<std::ffi::OsString>,
    },
    /// Print a shell's completion script for reentry-fit (e.g. `reentry-fit
    /// completions bash > /etc/bash_completion.d/reentry-fit`).
    Completions {
        /// The shell.
        shell: clap_complete::Shell,
    },
    /// Write the manual pages (roff) of reentry-fit and each command into DIR
    /// (`man -l DIR/reentry-fit.1`).
    Man {
        /// Where the pages go (created if needed).
        #[arg(long, value_name = "DIR")]
        out_dir: PathBuf,
    },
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
        Command::Watch(a) => watch::run(&a),
        Command::Check(a) => fit::run_check(&a),
        Command::Replay { args } => forward_replay(&args),
        Command::Completions { shell } => {
            let mut cmd = <Cli as clap::CommandFactory>::command();
            clap_complete::generate(shell, &mut cmd, "reentry-fit", &mut std::io::stdout());
            Ok(reentry_fit::error::EXIT_OK)
        }
        Command::Man { out_dir } => write_man_pages(&out_dir),
    }
}

/// The replay binary beside this one, if it is there.
fn replay_binary() -> Option<PathBuf> {
    let exe = std::env::current_exe().ok()?;
    let dir = exe.parent()?;
    let name = format!("reentry-fit-replay{}", std::env::consts::EXE_SUFFIX);
    // Beside this binary; for a test binary (target/release/deps), one folder up.
    [dir.join(&name), dir.parent()?.join(&name)]
        .into_iter()
        .find(|p| p.is_file())
}

/// `reentry-fit replay ARGS`: runs `reentry-fit-replay ARGS` and exits with its
/// code; without it, says how to build it.
fn forward_replay(args: &[std::ffi::OsString]) -> Result<i32, Error> {
    let Some(bin) = replay_binary() else {
        return Err(Error::Replay(
            "the replay needs the Rerun SDK, which this binary is built without (a cold build of it took 13 minutes more on a 2-core machine). Build it with `cargo build --release -p reentry-fit-replay`: then `reentry-fit replay` runs target/release/reentry-fit-replay, beside this binary".into(),
        ));
    };
    let status = std::process::Command::new(&bin)
        .args(args)
        .status()
        .map_err(|e| Error::Replay(format!("{}: {e}", bin.display())))?;
    Ok(status.code().unwrap_or(reentry_fit::error::EXIT_FAILURE))
}

/// The manual pages of the command and of each subcommand (`reentry-fit.1`,
/// `reentry-fit-fit.1`, ...), written atomically into `dir`.
fn write_man_pages(dir: &std::path::Path) -> Result<i32, Error> {
    std::fs::create_dir_all(dir).map_err(|source| Error::Output {
        path: dir.to_path_buf(),
        source,
    })?;
    let cmd = <Cli as clap::CommandFactory>::command();
    let mut pages = vec![("reentry-fit".to_string(), cmd.clone())];
    for sub in cmd.get_subcommands() {
        // A page named for the command line that runs it (`reentry-fit-fit`):
        // clap's names are 'static, so the page names are leaked, a few bytes once.
        let name: &'static str =
            Box::leak(format!("reentry-fit-{}", sub.get_name()).into_boxed_str());
        pages.push((name.to_string(), sub.clone().name(name)));
    }
    for (name, page) in &pages {
        let path = dir.join(format!("{name}.1"));
        reentry_fit::io::write_atomically(&path, |w| {
            clap_mangen::Man::new(page.clone()).render(w)
        })?;
    }
    eprintln!(
        "{} manual pages in {} (man -l {}/reentry-fit.1)",
        pages.len(),
        dir.display(),
        dir.display()
    );
    Ok(reentry_fit::error::EXIT_OK)
}

/// Where `reentry-fit TRACK.csv ...` (the shorthand of `reentry-fit fit TRACK.csv
/// ...`) needs its `fit`, if it is one: the first argument after `-v`s that is no
/// subcommand and looks like a path (it exists, or holds a `/` or a `.`, or is
/// `-`), or an option first with an existing file later (`reentry-fit --out-dir o
/// TRACK.csv`). A misspelt subcommand (`bacth`) is left to clap, which suggests
/// the right one.
pub fn shorthand_fit_at(argv: &[std::ffi::OsString]) -> Option<usize> {
    let is_verbose = |a: &str| {
        a == "--verbose" || (a.len() > 1 && a.starts_with('-') && a[1..].bytes().all(|b| b == b'v'))
    };
    let i = (1..argv.len()).find(|&i| !argv[i].to_str().is_some_and(is_verbose))?;
    let first = argv[i].to_string_lossy();
    if SUBCOMMANDS.contains(&first.as_ref()) {
        return None;
    }
    if first.starts_with('-') && first != "-" {
        if ["-h", "--help", "-V", "--version"].contains(&first.as_ref()) {
            return None;
        }
        let file_later = argv[i + 1..].iter().any(|a| {
            let p = std::path::Path::new(a);
            p.is_file() && !SUBCOMMANDS.contains(&a.to_string_lossy().as_ref())
        });
        return file_later.then_some(i);
    }
    let looks_like_a_path = first == "-"
        || std::path::Path::new(&*first).exists()
        || first.contains('/')
        || first.contains('.');
    looks_like_a_path.then_some(i)
}

/// The names of the subcommands, for `reentry-fit TRACK.csv` (an implicit `fit`).
pub const SUBCOMMANDS: [&str; 11] = [
    "simulate",
    "synth",
    "fit",
    "check",
    "batch",
    "plot",
    "vinh",
    "replay",
    "completions",
    "man",
    "help",
];

pub use reentry_fit::fit::options::positive;
