//! The `reentry-fit` binary: parse the command line, run, map errors to exit codes
//! (0 ok, 1 failure, 2 bad input, 3 fit not converged).

mod cli;

use clap::Parser;

fn main() {
    let args = cli::Cli::parse();
    let code = match cli::run(args) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("reentry-fit: error: {e}");
            e.exit_code()
        }
    };
    std::process::exit(code);
}
