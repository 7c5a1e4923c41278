//! The fit on small tracks: a track CSV the reader accepts (at most 60 points) is
//! fitted under a work limit of 150 integrations and 10 s, which must hold (a few
//! integrations after the stop make the result; libFuzzer's -timeout catches a fit
//! that overruns the time), and the fit must end: `Ok` (converged or flagged), or
//! an error that is not a panic.
#![no_main]
use libfuzzer_sys::fuzz_target;
use reentry_fit::fit::budget::WorkLimit;
use reentry_fit::fit::{fit, FitOptions};
use reentry_fit::track::{parse_csv_with, LoadOptions};

/// Integrations the fit may do past the limit: the stopped solution over the
/// window and over the whole track, and one per thread for the parallel parts
/// (the starting point's scan), whose threads may pass the check together.
fn after_stop() -> usize {
    2 + std::thread::available_parallelism().map_or(1, |n| n.get())
}
const LIMIT: usize = 150;

fuzz_target!(|data: &[u8]| {
    let path = std::path::Path::new("fuzz.csv");
    let Ok(track) = parse_csv_with(path, data, &LoadOptions::default()) else {
        return;
    };
    if track.points.len() > 60 || track.is_radar() {
        return;
    }
    let opts = FitOptions {
        work_limit: WorkLimit {
            max_integrations: LIMIT,
            time_limit_s: 10.0,
        },
        max_maneuvers: 2,
        ..FitOptions::default()
    };
    if let Ok(r) = fit(&track, &opts) {
        assert!(
            r.work.integrations <= LIMIT + after_stop(),
            "{} integrations past the limit of {LIMIT}",
            r.work.integrations
        );
    }
});
