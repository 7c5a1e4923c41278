//! The README's two commands share one build (issue 11): `cargo run --release` and
//! `cargo test --release` must resolve the same features for every crate both
//! build, or the second recompiles that crate and everything above it. And the
//! first builds no Rerun (issue 22): the replay is a binary of its own. Cargo unifies the features the
//! dev-dependencies ask for only into test builds, so a dev-dependency that turns on
//! a feature of a shared crate splits the build; Cargo.toml turns those features on
//! for the normal build too. This test asks `cargo tree` (offline, from Cargo.lock)
//! for both resolutions and names every crate whose features differ.

use std::collections::{BTreeMap, BTreeSet};
use std::process::Command;

/// Package (name and version) → the feature sets it is built with (one per build
/// kind: a crate built for the target and as a build dependency may differ).
fn resolved(extra: &[&str]) -> BTreeMap<String, BTreeSet<String>> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = Command::new(cargo)
        .current_dir(env!("CARGO_MANIFEST_DIR"))
        .args([
            "tree",
            "--offline",
            "--locked",
            "--prefix",
            "none",
            "--format",
            "{p}|{f}",
        ])
        .args(extra)
        .output()
        .expect("cargo runs");
    assert!(
        out.status.success(),
        "cargo tree failed: {}",
        String::from_utf8_lossy(&out.stderr)
    );
    let mut map: BTreeMap<String, BTreeSet<String>> = BTreeMap::new();
    for line in String::from_utf8_lossy(&out.stdout).lines() {
        let line = line.trim_end_matches(" (*)");
        if let Some((pkg, features)) = line.split_once('|') {
            map.entry(pkg.to_string())
                .or_default()
                .insert(features.to_string());
        }
    }
    map
}

#[test]
fn run_and_test_resolve_the_same_features() {
    let run = resolved(&["--edges", "no-dev"]);
    let test = resolved(&[]);
    // The README's first command builds without the Rerun SDK (the replay binary
    // of `replay/` has it): minutes, not the half hour of Rerun's 470 crates.
    assert!(
        !run.keys()
            .any(|p| p.starts_with("rerun ") || p.starts_with("re_")),
        "the normal build has rerun: {:?}",
        run.keys()
            .filter(|p| p.starts_with("re"))
            .collect::<Vec<_>>()
    );
    assert!(run.keys().any(|p| p.starts_with("reentry-fit ")));
    let differing: Vec<String> = run
        .iter()
        .filter_map(|(pkg, features)| {
            let t = test.get(pkg)?;
            (t != features).then(|| format!("{pkg}: run {features:?}, test {t:?}"))
        })
        .collect();
    assert!(
        differing.is_empty(),
        "the tests would recompile these crates (and what builds on them); turn their test features on in Cargo.toml's [dependencies]:\n{}",
        differing.join("\n")
    );
}
