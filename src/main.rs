//! The `reentry-fit` binary: parse the command line, run, map errors to exit codes
//! (0 ok, 1 failure, 2 bad input, 3 fit not converged).

use clap::Parser;
use reentry_fit::cli;

fn main() {
    // `reentry-fit [-v] TRACK.csv ...` is `reentry-fit [-v] fit TRACK.csv ...`.
    let mut argv: Vec<std::ffi::OsString> = std::env::args_os().collect();
    if let Some(i) = cli::shorthand_fit_at(&argv) {
        argv.insert(i, "fit".into());
    }
    let args = cli::Cli::parse_from(argv);
    // The library logs its diagnostics (target `reentry_fit`); -v shows them.
    let level = match args.verbose {
        0 => log::LevelFilter::Warn,
        // (A dependency compiles `log` with release_max_level_debug: debug is the
        // finest level a release build keeps.)
        1 => log::LevelFilter::Info,
        _ => log::LevelFilter::Debug,
    };
    env_logger::Builder::new()
        .filter_module("reentry_fit", level)
        .format_timestamp(None)
        .format_target(false)
        .format_level(false)
        .init();
    let code = match cli::run(args) {
        Ok(code) => code,
        Err(e) => {
            eprintln!("reentry-fit: error: {e}");
            e.exit_code()
        }
    };
    std::process::exit(code);
}
