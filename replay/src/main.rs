//! `reentry-fit-replay FILE.mcap [--save FILE.rrd] [--connect URL] [--spawn]`: a run
//! log into a Rerun recording. `reentry-fit replay ...` runs this binary (it is
//! built apart because the Rerun SDK is most of a cold build: `cargo build
//! --release -p reentry-fit-replay`). Exit codes as `reentry-fit`'s.

use clap::Parser;

/// Replay an MCAP run log of reentry-fit into a Rerun recording.
#[derive(Debug, Parser)]
#[command(name = "reentry-fit replay", version, about)]
struct Cli {
    #[command(flatten)]
    args: reentry_fit::cli::replay::ReplayArgs,
}

fn main() {
    let cli = Cli::parse();
    let code = match reentry_fit::cli::replay::run(&cli.args) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("reentry-fit: error: {e}");
            e.exit_code()
        }
    };
    std::process::exit(code);
}
