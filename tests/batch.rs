//! `reentry-fit batch`: a bad track is recorded and the others are fitted; the exit
//! code says so; a second run resumes; a changed option refits; each report is the
//! one `reentry-fit fit --json` writes.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use serde_json::Value;

fn manifest() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn run(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_reentry-fit"))
        .args(args)
        .output()
        .expect("reentry-fit runs")
}

/// A folder with the two bundled tracks and a bad one.
fn tracks(dir: &Path) -> PathBuf {
    let t = dir.join("tracks");
    std::fs::create_dir_all(&t).unwrap();
    for f in ["thesis-marv-1hz.csv", "thesis-constant-1hz.csv"] {
        std::fs::copy(manifest().join("fixtures").join(f), t.join(f)).unwrap();
    }
    std::fs::write(
        t.join("bad.csv"),
        "t_s,lat_deg,lon_deg,alt_km\n0,1,2,80\n1,1,2,oops\n",
    )
    .unwrap();
    // Not a track: left out of a directory's inputs.
    std::fs::write(t.join("notes.txt"), "not a track\n").unwrap();
    t
}

fn summary(out: &Path) -> Vec<Value> {
    std::fs::read_to_string(out.join("summary.jsonl"))
        .unwrap()
        .lines()
        .map(|l| serde_json::from_str(l).unwrap())
        .collect()
}

fn row<'a>(rows: &'a [Value], name: &str) -> &'a Value {
    rows.iter()
        .find(|r| r["name"] == name)
        .unwrap_or_else(|| panic!("no row {name} in {rows:?}"))
}

#[test]
fn a_bad_track_is_recorded_and_the_batch_goes_on_then_resumes() {
    let tmp = tempfile::tempdir().unwrap();
    let t = tracks(tmp.path());
    let out = tmp.path().join("out");
    let o = run(&[
        "batch",
        t.to_str().unwrap(),
        "--out-dir",
        out.to_str().unwrap(),
        "--jobs",
        "2",
    ]);
    assert_eq!(
        o.status.code(),
        Some(2),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let stderr = String::from_utf8_lossy(&o.stderr);
    assert!(stderr.contains("bad.csv:3"), "{stderr}");

    let rows = summary(&out);
    assert_eq!(rows.len(), 3, "{rows:?}");
    let bad = row(&rows, "bad");
    assert_eq!(bad["status"], "bad_input");
    assert_eq!(bad["exit_code"], 2);
    let msg = bad["error"].as_str().unwrap();
    assert!(msg.contains("bad.csv:3") && msg.contains("alt_km"), "{msg}");
    assert!(!out.join("bad/report.json").exists());

    let marv = row(&rows, "thesis-marv-1hz");
    assert_eq!(marv["status"], "converged");
    assert_eq!(marv["maneuvers"], 3);
    let times: Vec<f64> = marv["maneuver_t_s"]
        .as_array()
        .unwrap()
        .iter()
        .map(|v| v.as_f64().unwrap())
        .collect();
    for (t, truth) in times.iter().zip([400.0, 800.0, 1200.0]) {
        assert!((t - truth).abs() < 2.0, "{times:?}");
    }
    assert_eq!(marv["lift_to_drag"].as_array().unwrap().len(), 4);
    assert_eq!(marv["maneuver_sigma_s"].as_array().unwrap().len(), 3);
    // Each maneuver's 95 % interval holds its time.
    for (k, t) in times.iter().enumerate() {
        let lo = marv["maneuver_lo95_s"][k].as_f64().unwrap();
        let hi = marv["maneuver_hi95_s"][k].as_f64().unwrap();
        assert!(lo < *t && *t < hi, "maneuver {k}: {t} outside [{lo}, {hi}]");
    }
    assert_eq!(marv["sha256"].as_str().unwrap().len(), 64);
    assert!(marv["error"].is_null());
    assert!(out.join("thesis-marv-1hz/report.json").is_file());
    assert!(out.join("thesis-constant-1hz/report.json").is_file());

    // summary.csv: a header and the same three rows, in the same order.
    let csv = std::fs::read_to_string(out.join("summary.csv")).unwrap();
    let lines: Vec<&str> = csv.lines().collect();
    assert!(lines[0].starts_with("file,name,sha256,status,"), "{csv}");
    assert_eq!(lines.len(), 4, "{csv}");
    for (line, r) in lines[1..].iter().zip(&rows) {
        assert!(line.contains(r["sha256"].as_str().unwrap()), "{line}");
    }

    // Again: the fitted tracks are resumed, the bad one tried again.
    let report_before = std::fs::read(out.join("thesis-marv-1hz/report.json")).unwrap();
    let o = run(&[
        "batch",
        t.to_str().unwrap(),
        "--out-dir",
        out.to_str().unwrap(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    let again = summary(&out);
    assert_eq!(row(&again, "thesis-marv-1hz")["resumed"], true);
    assert_eq!(row(&again, "thesis-constant-1hz")["resumed"], true);
    assert_eq!(row(&again, "bad")["resumed"], false);
    assert_eq!(
        row(&again, "thesis-marv-1hz")["maneuver_t_s"],
        marv["maneuver_t_s"]
    );
    assert_eq!(
        std::fs::read(out.join("thesis-marv-1hz/report.json")).unwrap(),
        report_before
    );

    // Another option (a value that changes nothing here): every track is fitted again.
    let o = run(&[
        "batch",
        t.join("thesis-marv-1hz.csv").to_str().unwrap(),
        t.join("thesis-constant-1hz.csv").to_str().unwrap(),
        "--out-dir",
        out.to_str().unwrap(),
        "--max-maneuvers",
        "5",
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let refit = summary(&out);
    assert_eq!(refit.len(), 2);
    assert!(refit.iter().all(|r| r["resumed"] == false), "{refit:?}");
    assert_eq!(row(&refit, "thesis-marv-1hz")["maneuvers"], 3);
}

#[test]
fn each_report_is_the_single_fits_json() {
    let tmp = tempfile::tempdir().unwrap();
    let t = tracks(tmp.path());
    let out = tmp.path().join("out");
    let pattern = format!("{}/thesis-*.csv", t.display());
    let o = run(&[
        "batch",
        &pattern,
        "--out-dir",
        out.to_str().unwrap(),
        "--predict-impact",
        "--samples",
        "50",
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert_eq!(summary(&out).len(), 2, "the glob names the two good tracks");
    for name in ["thesis-marv-1hz", "thesis-constant-1hz"] {
        let track = t.join(format!("{name}.csv"));
        let json = tmp.path().join(format!("{name}.json"));
        let o = run(&[
            track.to_str().unwrap(),
            "--json",
            json.to_str().unwrap(),
            "--predict-impact",
            "--samples",
            "50",
        ]);
        assert_eq!(o.status.code(), Some(0));
        assert_eq!(
            std::fs::read_to_string(out.join(name).join("report.json")).unwrap(),
            std::fs::read_to_string(&json).unwrap(),
            "{name}: batch and fit reports differ"
        );
    }
}

#[test]
fn inputs_sharing_a_stem_get_distinct_folders() {
    let tmp = tempfile::tempdir().unwrap();
    let src = manifest().join("fixtures/thesis-constant-1hz.csv");
    for d in ["a", "b"] {
        std::fs::create_dir_all(tmp.path().join(d)).unwrap();
        std::fs::copy(&src, tmp.path().join(d).join("track.csv")).unwrap();
    }
    let out = tmp.path().join("out");
    let o = run(&[
        "batch",
        tmp.path().join("a").to_str().unwrap(),
        tmp.path().join("b").to_str().unwrap(),
        "--out-dir",
        out.to_str().unwrap(),
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let rows = summary(&out);
    assert_eq!(rows.len(), 2);
    assert_ne!(rows[0]["name"], rows[1]["name"]);
    assert_eq!(rows[0]["sha256"], rows[1]["sha256"]);
    for r in &rows {
        assert!(out
            .join(r["name"].as_str().unwrap())
            .join("report.json")
            .is_file());
    }
}

#[test]
fn a_bad_option_or_no_track_is_refused_before_any_fit() {
    let tmp = tempfile::tempdir().unwrap();
    let out = tmp.path().join("out");
    let track = manifest().join("fixtures/thesis-marv-1hz.csv");
    let o = run(&[
        "batch",
        track.to_str().unwrap(),
        "--out-dir",
        out.to_str().unwrap(),
        "--atmosphere",
        "martian",
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--atmosphere martian"));
    assert!(!out.join("summary.csv").exists());
    let o = run(&["batch", "no/such/*.csv", "--out-dir", out.to_str().unwrap()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no track file matches"));
}

#[test]
fn the_exit_code_is_the_worst_tracks() {
    use reentry_fit::batch::exit_code;
    assert_eq!(exit_code([0, 0]), 0);
    assert_eq!(exit_code([0, 3]), 3);
    assert_eq!(exit_code([3, 2, 0]), 2);
    assert_eq!(exit_code([2, 1, 3]), 1);
}

#[test]
fn csv_mcap_and_oem_tracks_are_fitted_as_fit_does() {
    let tmp = tempfile::tempdir().unwrap();
    let t = tmp.path().join("tracks");
    std::fs::create_dir_all(&t).unwrap();
    let scenario = manifest().join("data/scenarios/thesis-constant.toml");
    let o = run(&[
        "synth",
        scenario.to_str().unwrap(),
        "--dt",
        "1",
        "--sigma-km",
        "0.05",
        "--seed",
        "2",
        "--t-end",
        "300",
        "--epoch",
        "2026-12-13T11:15:38.250Z",
        "--out",
        t.join("c.csv").to_str().unwrap(),
        "--log",
        t.join("c.mcap").to_str().unwrap(),
        "--oem",
        t.join("truth.oem").to_str().unwrap(),
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    std::fs::remove_file(t.join("c.truth.json")).unwrap();
    let out = tmp.path().join("out");
    let o = run(&[
        "batch",
        t.to_str().unwrap(),
        "--out-dir",
        out.to_str().unwrap(),
        "--sigma-km",
        "0.05",
    ]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let rows = summary(&out);
    let files: Vec<&str> = rows.iter().map(|r| r["file"].as_str().unwrap()).collect();
    assert_eq!(files.len(), 3, "{files:?}");
    for r in &rows {
        let file = r["file"].as_str().unwrap();
        let json = tmp.path().join("single.json");
        let o = run(&[file, "--json", json.to_str().unwrap(), "--sigma-km", "0.05"]);
        assert_eq!(o.status.code(), Some(0), "{file}");
        assert_eq!(
            std::fs::read_to_string(out.join(r["name"].as_str().unwrap()).join("report.json"))
                .unwrap(),
            std::fs::read_to_string(&json).unwrap(),
            "{file}"
        );
    }
    // c.csv and c.mcap share a stem: two folders.
    assert_ne!(rows[0]["name"], rows[1]["name"]);
}
