//! The trajectory CSV reader of `plot` (`trajectory_csv::read`): never a panic,
//! errors located, an accepted table's plotted columns finite.
#![no_main]
use libfuzzer_sys::fuzz_target;
use reentry_fit::io::trajectory_csv;
use reentry_fit_fuzz::{check_located, temp_file};

fuzz_target!(|data: &[u8]| {
    let path = temp_file("csv", data);
    if let Some(t) = check_located(trajectory_csv::read(&path)) {
        for name in trajectory_csv::PLOT_COLUMNS {
            let col = t.column(name).expect("a needed column");
            assert!(col.iter().all(|v| v.is_finite()), "{name}");
        }
    }
});
