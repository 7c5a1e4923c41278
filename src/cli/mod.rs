//! Command-line interface: argument definitions and one module per command. The
//! library knows nothing of this layer.

mod simulate;

use std::path::PathBuf;

use clap::{Parser, Subcommand};
use reentry_fit::error::Error;

/// Reconstruct re-entry trajectories from tracking data and find the maneuvers.
#[derive(Debug, Parser)]
#[command(name = "reentry-fit", version, about, long_about = None)]
pub struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Debug, Subcommand)]
enum Command {
    /// Fly a scenario and write its trajectory CSV (SPEC §6).
    Simulate {
        /// Scenario file (TOML).
        scenario: PathBuf,
        /// Write the trajectory here instead of standard output.
        #[arg(long, value_name = "FILE.csv")]
        out: Option<PathBuf>,
        /// Output step in seconds (default: the scenario's `output.step_s`, else 1).
        #[arg(long, value_name = "S", allow_negative_numbers = true)]
        step: Option<f64>,
    },
}

/// Runs the parsed command; returns the exit code.
pub fn run(cli: Cli) -> Result<i32, Error> {
    match cli.command {
        Command::Simulate {
            scenario,
            out,
            step,
        } => simulate::run(&scenario, out.as_deref(), step),
    }
}
