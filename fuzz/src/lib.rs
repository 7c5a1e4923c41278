//! What every fuzz target checks of a reader's answer: `Ok`, or an `InputError`
//! that says where (a line, the whole file, a byte offset, a message of a log).
//! A panic anywhere is libFuzzer's finding.

use reentry_fit::error::InputError;

/// Panics (a finding) when `r` is an error that does not say where it is.
pub fn check_located<T>(r: Result<T, InputError>) -> Option<T> {
    match r {
        Ok(t) => Some(t),
        Err(e) => {
            assert!(e.is_located(), "an InputError without a location: {e}");
            assert!(!e.message.is_empty(), "an empty message: {e}");
            None
        }
    }
}

/// The temporary file a reader that wants a path reads `data` from (one per
/// process: libFuzzer runs one input at a time).
pub fn temp_file(ext: &str, data: &[u8]) -> std::path::PathBuf {
    let p = std::env::temp_dir().join(format!("reentry-fit-fuzz-{}.{ext}", std::process::id()));
    std::fs::write(&p, data).expect("temporary file");
    p
}
