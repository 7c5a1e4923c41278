//! The `reentry-fit` binary: parse the command line, run, map errors to exit codes
//! (0 ok, 1 failure, 2 bad input, 3 fit not converged).

mod cli;

use clap::Parser;

fn main() {
    // `reentry-fit TRACK.csv ...` is `reentry-fit fit TRACK.csv ...`.
    let mut argv: Vec<std::ffi::OsString> = std::env::args_os().collect();
    if let Some(first) = argv.get(1).and_then(|a| a.to_str()) {
        if !first.starts_with('-') && !cli::SUBCOMMANDS.contains(&first) {
            argv.insert(1, "fit".into());
        }
    }
    let args = cli::Cli::parse_from(argv);
    let code = match cli::run(args) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("reentry-fit: error: {e}");
            e.exit_code()
        }
    };
    std::process::exit(code);
}
