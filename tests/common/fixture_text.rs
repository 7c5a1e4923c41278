//! Fixture text: shared by the integration tests (through `common`) and the replay's
//! (replay/tests/replay.rs, which includes this file by path).
#![allow(dead_code)]

use std::path::Path;

/// The first `n` data rows of the fixture `name` in `fixtures_dir`, with its comment
/// lines and header.
pub fn fixture_head(fixtures_dir: &Path, name: &str, n: usize) -> String {
    let text = std::fs::read_to_string(fixtures_dir.join(name)).unwrap();
    let mut out = String::new();
    let mut rows = 0;
    for l in text.lines() {
        let is_row = !l.starts_with('#') && !l.starts_with("t_s");
        if is_row {
            if rows == n {
                break;
            }
            rows += 1;
        }
        out += l;
        out.push('\n');
    }
    out
}
