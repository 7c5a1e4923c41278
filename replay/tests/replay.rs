//! The replay of run logs into Rerun recordings (issues 4, 11, 22), read back with
//! Rerun's chunk store (the SDK's own .rrd decoder: no feature beyond the binary's).
//! The logs are made by the library's command line, in process (the `reentry-fit`
//! binary is the root package's, which this package's tests do not build), or
//! written by hand as another recorder would (tests/common/raw_log.rs). No network.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use clap::Parser;

#[path = "../../tests/common/fixture_text.rs"]
mod fixture_text;
#[path = "../../tests/common/raw_log.rs"]
mod raw_log;
use raw_log::{previous_version_log, radar_log_messages, write_raw_log};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR")).join("..")
}

fn path_str(p: &Path) -> &str {
    p.to_str().unwrap()
}

/// `reentry-fit ARGS` in process (paths in ARGS absolute); its exit code.
fn reentry_fit(args: &[&str]) -> i32 {
    let argv = std::iter::once("reentry-fit").chain(args.iter().copied());
    let cli = reentry_fit::cli::Cli::try_parse_from(argv).unwrap();
    reentry_fit::cli::run(cli).unwrap_or_else(|e| e.exit_code())
}

/// `reentry-fit-replay ARGS` in `dir`.
fn bin(dir: &Path, args: &[&str]) -> Output {
    assert_eq!(args[0], "replay");
    Command::new(env!("CARGO_BIN_EXE_reentry-fit-replay"))
        .current_dir(dir)
        .args(&args[1..])
        .output()
        .unwrap()
}

/// Fits the marv fixture with an out-dir `dir/out`; returns the run log's path.
fn fitted_log(dir: &Path) -> PathBuf {
    let track = root().join("fixtures/thesis-marv-1hz.csv");
    let out = dir.join("out");
    assert_eq!(
        reentry_fit(&["fit", path_str(&track), "--out-dir", path_str(&out)]),
        0
    );
    out.join("run.mcap")
}

/// The first `n` rows of a fixture, with its header and comment lines.
fn fixture_head(name: &str, n: usize) -> String {
    fixture_text::fixture_head(&root().join("fixtures"), name, n)
}

/// A fit log of the first 40 points of thesis-constant at `dir/run.mcap`.
fn short_log(dir: &Path) -> PathBuf {
    let track = dir.join("short.csv");
    std::fs::write(&track, fixture_head("thesis-constant-1hz.csv", 40)).unwrap();
    let log = dir.join("run.mcap");
    let code = reentry_fit(&["fit", path_str(&track), "--log", path_str(&log)]);
    assert!(code == 0 || code == 3, "exit {code}");
    log
}

fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// The entity paths of the recording in an .rrd file, and the rows `entity` has on
/// the `flight_time` timeline.
fn rrd_rows(path: &Path, entity: &str) -> (Vec<String>, u64) {
    let mut file = std::fs::File::open(path).unwrap();
    let stores =
        rerun::ChunkStore::from_rrd_reader(&rerun::ChunkStoreConfig::DEFAULT, &mut file).unwrap();
    let (_, store) = stores
        .iter()
        .find(|(id, _)| id.is_recording())
        .expect("a recording store");
    let paths: std::collections::BTreeSet<String> = store
        .physical_chunks()
        .map(|c| c.entity_path().to_string())
        .collect();
    let rows = store
        .physical_chunks()
        .filter(|c| c.entity_path().to_string() == entity)
        .filter(|c| c.timelines().keys().any(|k| k.as_str() == "flight_time"))
        .map(|c| c.num_rows() as u64)
        .sum();
    (paths.into_iter().collect(), rows)
}

#[test]
fn replay_writes_an_rrd_with_the_expected_entities_and_rows() {
    let dir = tempfile::tempdir().unwrap();
    let path = fitted_log(dir.path());
    let o = bin(dir.path(), &["replay", path.to_str().unwrap()]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rrd = path.with_extension("rrd");
    let (paths, rows) = rrd_rows(&rrd, "/plots/flight/altitude_km");
    for e in [
        "/map/observed",
        "/map/fit",
        "/map/maneuvers",
        "/world/observed",
        "/world/fit",
        "/world/maneuvers",
        "/plots/flight/altitude_km",
        "/plots/flight/speed_km_s",
        "/plots/flight/flight_path_angle_deg",
        "/plots/flight/dynamic_pressure_kpa",
        "/plots/residuals/north",
        "/plots/residuals/east",
        "/plots/residuals/up",
        "/log/maneuvers",
        "/log/run",
    ] {
        assert!(paths.iter().any(|p| p == e), "no entity {e} in {paths:?}");
    }
    let grid = std::fs::read_to_string(dir.path().join("out/fit.csv"))
        .unwrap()
        .lines()
        .count() as u64
        - 1;
    assert_eq!(rows, grid, "one altitude row per fitted state");
    assert_eq!(
        rrd_rows(&rrd, "/map/observed").1,
        1653,
        "one row per observed point"
    );
    assert_eq!(rrd_rows(&rrd, "/log/maneuvers").1, 3);
    // With the Mach correction: its factors along the flight, one row a second.
    let track = root().join("fixtures/thesis-marv-1hz.csv");
    let mach = dir.path().join("mach.mcap");
    let code = reentry_fit(&[
        "fit",
        path_str(&track),
        "--mach-correction",
        "on",
        "--log",
        path_str(&mach),
    ]);
    assert_eq!(code, 0);
    let o = bin(dir.path(), &["replay", "mach.mcap"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rrd = dir.path().join("mach.rrd");
    for e in ["lift_to_drag_factor", "cd_factor", "mach"] {
        let (_, rows) = rrd_rows(&rrd, &format!("/plots/aerodynamics/{e}"));
        assert_eq!(rows, 1653, "{e}: one row a second of the fitted flight");
    }
}

#[test]
fn replay_of_a_truncated_log_converts_what_is_valid_and_says_where_it_stopped() {
    let dir = tempfile::tempdir().unwrap();
    let path = fitted_log(dir.path());
    let buf = std::fs::read(&path).unwrap();
    let cut = dir.path().join("cut.mcap");
    std::fs::write(&cut, &buf[..buf.len() / 2]).unwrap();
    let o = bin(dir.path(), &["replay", "cut.mcap", "--save", "cut.rrd"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(err.contains("damaged at byte"), "{err}");
    let (_, rows) = rrd_rows(&dir.path().join("cut.rrd"), "/map/observed");
    assert!(
        rows > 0 && rows < 1653,
        "{rows} observed points converted from half a log"
    );
}

/// `--predict-impact`: the replay draws the impact and its ellipses on the map.
#[test]
fn replay_draws_the_predicted_impact() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = root().join("data/scenarios/thesis-marv-as-published.toml");
    let track = dir.path().join("t900.csv");
    let code = reentry_fit(&[
        "synth",
        path_str(&scenario),
        "--dt",
        "1",
        "--sigma-km",
        "0.05",
        "--seed",
        "4",
        "--t-end",
        "900",
        "--out",
        path_str(&track),
    ]);
    assert_eq!(code, 0);
    let out = dir.path().join("out");
    let code = reentry_fit(&[
        "fit",
        path_str(&track),
        "--predict-impact",
        "--samples",
        "100",
        "--out-dir",
        path_str(&out),
    ]);
    assert_eq!(code, 0);
    let o = bin(dir.path(), &["replay", "out/run.mcap"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let (paths, _) = rrd_rows(&dir.path().join("out/run.rrd"), "/map/impact/nominal");
    for e in [
        "/map/impact/nominal",
        "/map/impact/ellipse_95_linearized",
        "/map/impact/ellipse_95_monte_carlo",
        "/log/impact",
    ] {
        assert!(paths.iter().any(|p| p == e), "no entity {e} in {paths:?}");
    }
}

/// A channel whose messages do not read is named in the replay's warning and not
/// converted; the rest of the log is.
#[test]
fn replay_names_a_channel_it_cannot_read_and_converts_the_others() {
    use reentry_fit::fit::report::ManeuverReport as Maneuver;
    use reentry_fit::messages::{foxglove::LocationFix, schema};
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let mut msgs: Vec<_> = radar_log_messages()
        .into_iter()
        .filter(|(c, _, _)| *c == 0)
        .collect();
    msgs.push((1, 1.0, serde_json::json!({"t_s": 1.0, "sigma_s": 0.1})));
    let channels = [
        (
            "/track/observed",
            "foxglove.LocationFix",
            schema::<LocationFix>().to_string(),
        ),
        (
            "/maneuvers",
            "reentry.Maneuver",
            schema::<Maneuver>().to_string(),
        ),
    ];
    write_raw_log(&d.join("bad.mcap"), &channels, &msgs);
    let o = bin(d, &["replay", "bad.mcap"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success(), "{err}");
    assert!(
        err.contains("/maneuvers message 0 (log time 1 s): missing field `time_utc`")
            && err.contains("/maneuvers not converted"),
        "{err}"
    );
    let (paths, rows) = rrd_rows(&d.join("bad.rrd"), "/map/observed");
    assert_eq!(rows, 3);
    assert!(
        !paths.iter().any(|p| p.starts_with("/log/maneuvers")),
        "{paths:?}"
    );
}

/// A fit with the bank fitted replays its bank: the fitted bank and its 95 %
/// band one row a second and each maneuver's log line with its bank; a
/// simulation's log, the bank it flew, one row per state (a fit's flown bank is
/// its fitted one, not drawn twice).
#[test]
fn replay_draws_the_fitted_bank() {
    let dir = tempfile::tempdir().unwrap();
    let track = root().join("fixtures/bank/shuttle-like-1hz.csv");
    let out = dir.path().join("out");
    assert_eq!(
        reentry_fit(&[
            "fit",
            path_str(&track),
            "--bank",
            "free",
            "--out-dir",
            path_str(&out)
        ]),
        0
    );
    let o = bin(dir.path(), &["replay", "out/run.mcap"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rrd = out.join("run.rrd");
    let states = std::fs::read_to_string(out.join("fit.csv"))
        .unwrap()
        .lines()
        .count() as u64
        - 1;
    let (paths, _) = rrd_rows(&rrd, "/plots/bank/fitted_deg");
    assert!(
        !paths.iter().any(|p| p == "/plots/bank/flown_deg"),
        "{paths:?}"
    );
    for e in ["fitted_deg", "fitted_lo_95_deg", "fitted_hi_95_deg"] {
        let (_, rows) = rrd_rows(&rrd, &format!("/plots/bank/{e}"));
        assert!(
            rows + 1 >= states && rows <= states,
            "{e}: {rows} rows, {states} states"
        );
    }
    assert_eq!(rrd_rows(&rrd, "/log/maneuvers").1, 3);
    let scenario = root().join("data/scenarios/shuttle-like.toml");
    let sim = dir.path().join("sim.mcap");
    let sim_csv = dir.path().join("sim.csv");
    assert_eq!(
        reentry_fit(&[
            "simulate",
            path_str(&scenario),
            "--out",
            path_str(&sim_csv),
            "--log",
            path_str(&sim)
        ]),
        0
    );
    let o = bin(dir.path(), &["replay", "sim.mcap"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let rows = std::fs::read_to_string(&sim_csv).unwrap().lines().count() as u64 - 1;
    let (_, flown) = rrd_rows(&dir.path().join("sim.rrd"), "/plots/bank/flown_deg");
    assert_eq!(flown, rows, "one flown bank per simulated state");
}

/// A log of the previous version (hand-typed schemas; `velocity_enu_m_s` on the
/// trajectory's fixes; residuals with `edited` as 0/1 and only their track's axes)
/// replays every channel without a warning.
#[test]
fn a_log_of_the_previous_version_replays() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    previous_version_log(&d.join("old.mcap"));
    let o = bin(d, &["replay", "old.mcap"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(o.status.success() && !err.contains("warning"), "{err}");
    assert_eq!(rrd_rows(&d.join("old.rrd"), "/plots/residuals/north").1, 3);
}

#[test]
fn replay_save_to_a_directory_is_refused_and_leaves_no_temporary_file() {
    let dir = tempfile::tempdir().unwrap();
    short_log(dir.path());
    std::fs::create_dir(dir.path().join("out")).unwrap();
    let o = bin(dir.path(), &["replay", "run.mcap", "--save", "out"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("directory"), "{err}");
    assert_eq!(entries(dir.path()), ["out", "run.mcap", "short.csv"]);
    assert!(entries(&dir.path().join("out")).is_empty());
}

/// A flipped bit near a log's end: the replay refuses the log or says it is damaged,
/// and never panics.
#[test]
fn replay_of_mcap_bit_flips_near_the_end_is_never_silent() {
    let dir = tempfile::tempdir().unwrap();
    let good = std::fs::read(short_log(dir.path())).unwrap();
    let n = good.len();
    let mut silent = Vec::new();
    for k in (0..40).step_by(8) {
        let at = n - 1 - (k * 2000 / 40);
        let mut bytes = good.clone();
        bytes[at] ^= 1 << (k % 8);
        std::fs::write(dir.path().join("flip.mcap"), &bytes).unwrap();
        let o = bin(dir.path(), &["replay", "flip.mcap", "--save", "flip.rrd"]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert!(!err.contains("panicked"), "replay, byte {at}: {err}");
        if !(o.status.code() == Some(2) || err.contains("damaged")) {
            silent.push(at);
        }
    }
    assert!(
        silent.is_empty(),
        "flips at bytes {silent:?} of {n} went unsaid"
    );
}

/// Found by the fuzzer (target `mcap_track`): an Attachment record too short for the
/// lengths its header gives made the mcap crate's reader panic (`replay` exited
/// 101); the replay refuses the file, located, and writes nothing.
#[test]
fn replay_refuses_an_attachment_shorter_than_its_header() {
    let path = root().join("fuzz/regressions/mcap_track/attachment-shorter-than-its-header.mcap");
    let dir = tempfile::tempdir().unwrap();
    let o = bin(dir.path(), &["replay", path_str(&path), "--save", "x.rrd"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("byte "), "{err}");
    assert!(entries(dir.path()).is_empty(), "{:?}", entries(dir.path()));
}

#[test]
fn replay_follows_a_growing_watch_log_to_its_end() {
    // `watch --log` in process (200 times real time, 600 s of data: 3 s), and the
    // replay following its log from before it exists to its end, saving the stream.
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("live.mcap");
    let rrd = dir.path().join("live.rrd");
    let follower = Command::new(env!("CARGO_BIN_EXE_reentry-fit-replay"))
        .current_dir(dir.path())
        .args([path_str(&log), "--follow", "--save", path_str(&rrd)])
        .args(["--idle-timeout", "60"])
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let track = root().join("fixtures/thesis-marv-1hz.csv");
    let watcher = std::thread::spawn({
        let (track, log) = (track.clone(), log.clone());
        move || {
            std::thread::sleep(std::time::Duration::from_millis(500));
            reentry_fit(&[
                "watch",
                path_str(&track),
                "--replay-rate",
                "200",
                "--t-end",
                "600",
                "--update-every",
                "60",
                "--log",
                path_str(&log),
            ])
        }
    });
    assert_eq!(watcher.join().unwrap(), 0);
    let o = follower.wait_with_output().unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("as the log grew"), "{err}");
    // Every point once, each look, and the final fit, as a replay of the whole
    // log has them.
    let (paths, observed) = rrd_rows(&rrd, "/map/observed");
    assert_eq!(observed, 601, "one row per point, sent as they came");
    let looks = rrd_rows(&rrd, "/plots/live/alt_km").1;
    assert!((9..=11).contains(&looks), "{looks} looks");
    for e in [
        "/map/fit",
        "/world/fit",
        "/plots/flight/altitude_km",
        "/log/run",
    ] {
        assert!(paths.iter().any(|p| p == e), "no entity {e} in {paths:?}");
    }
    let whole = bin(
        dir.path(),
        &["replay", path_str(&log), "--save", "whole.rrd"],
    );
    assert!(whole.status.success());
    let whole = dir.path().join("whole.rrd");
    for e in [
        "/map/observed",
        "/plots/flight/altitude_km",
        "/plots/live/alt_km",
    ] {
        assert_eq!(rrd_rows(&rrd, e).1, rrd_rows(&whole, e).1, "{e}");
    }
}
