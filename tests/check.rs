//! `reentry-fit check` (issue 22): what a fit would assume of a track, read from
//! the track without fitting it: the reader, the span and sampling, the gaps, the
//! datum and the heading-rate sign with their reasons, the sigmas' source, the radar
//! sites; bad input refused as the fit refuses it, with no JSON left.

mod common;

use common::{json, root, run_in};

fn stdout(o: &std::process::Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

#[test]
fn check_says_what_a_fit_of_the_fixture_would_assume() {
    let o = run_in(&root(), &["check", "fixtures/thesis-marv-1hz.csv"]);
    assert_eq!(o.status.code(), Some(0));
    assert_eq!(
        stdout(&o),
        "reentry-fit check: fixtures/thesis-marv-1hz.csv: a CSV track of 1653 points, positions (latitude, longitude, altitude)\n\
         \x20 time: t = 0 to 1652 s (1652 s), every 1 s (median)\n\
         \x20 gaps: none longer than 3 times the median interval\n\
         \x20 datum: sphere (the track's `# datum: sphere` line)\n\
         \x20 heading-rate sign: correct (the track's `# heading_rate: correct` line)\n\
         \x20 air: exponential rho_s = 1.752 kg/m^3, H = 6.7 km (--atmosphere auto: the track has no date), density correction prior sd 0.5 in ln rho\n\
         \x20 sigmas: the file (each point's sigma)\n"
    );
}

/// The fixture without its comment lines and without t = 100..199 s and 500..503 s:
/// both gaps, only the first stepped over by the fit, WGS-84
/// because the track does not say, the default sign, the option's sigma; and the
/// fixture with the other sign given: a warning.
#[test]
fn check_names_a_gap_the_missing_lines_and_a_disagreeing_sign() {
    let text = std::fs::read_to_string(root().join("fixtures/thesis-marv-1hz.csv")).unwrap();
    let kept: Vec<&str> = text
        .lines()
        .filter(|l| !l.starts_with('#'))
        .filter(|l| {
            let t: f64 = l.split(',').next().unwrap().parse().unwrap_or(-1.0);
            !(100.0..200.0).contains(&t) && !(500.0..504.0).contains(&t)
        })
        .collect();
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("gap.csv"), kept.join("\n") + "\n").unwrap();
    let o = run_in(dir.path(), &["check", "gap.csv", "--sigma-km", "0.1"]);
    let out = stdout(&o);
    assert_eq!(o.status.code(), Some(0), "{out}");
    for line in [
        "a CSV track of 1549 points",
        "  gaps: 101 s after t = 99 s (the fit steps over it), 5 s after t = 499 s; the fit steps over those longer than 30 s\n",
        "  datum: wgs84 (the track has no `# datum:` line",
        "  heading-rate sign: correct (the default: the track does not say)\n",
        "  sigmas: --sigma-km 0.1\n",
    ] {
        assert!(out.contains(line), "no {line:?} in\n{out}");
    }
    let o = run_in(
        &root(),
        &[
            "check",
            "fixtures/thesis-marv-1hz.csv",
            "--heading-rate",
            "thesis",
        ],
    );
    assert!(
        stdout(&o).contains("heading-rate sign: thesis (given by --heading-rate; WARNING: the track's `# heading_rate: correct` line says the other sign)"),
        "{}",
        stdout(&o)
    );
}

#[test]
fn check_lists_a_radar_track_s_sites_and_writes_json() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = root().join("data/scenarios/thesis-marv.toml");
    let o = run_in(
        dir.path(),
        &[
            "synth",
            scenario.to_str().unwrap(),
            "--dt",
            "2",
            "--t-end",
            "300",
            "--radar",
            "28,-134,0",
            "--radar",
            "33,-127,0",
            "--out",
            "r.csv",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = run_in(dir.path(), &["check", "r.csv", "--json", "r.json"]);
    assert_eq!(o.status.code(), Some(0));
    assert!(stdout(&o).contains("  site: lat 28 deg, lon -134 deg, alt 0 km (WGS-84)\n  site: lat 33 deg, lon -127 deg, alt 0 km (WGS-84)\n"));
    let v: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("r.json")).unwrap()).unwrap();
    assert_eq!(v["rows"], 151);
    assert_eq!(v["median_interval_s"], 2.0);
    assert_eq!(v["span_s"], serde_json::json!([0.0, 300.0]));
    assert_eq!(v["sites"].as_array().unwrap().len(), 2);
    assert_eq!(v["sigma_source"], "the file (each measurement's sigma)");
    assert!(v["measurements"]
        .as_str()
        .unwrap()
        .starts_with("radar range"));
}

#[test]
fn check_refuses_bad_input_as_the_fit_does_and_writes_no_json() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("bad.csv"),
        "t_s,lat_deg,lon_deg,alt_km\n0,1,2,3\n1,1,2,x\n",
    )
    .unwrap();
    let o = run_in(dir.path(), &["check", "bad.csv", "--json", "bad.json"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(err.contains("bad.csv:3:4: column `alt_km`"), "{err}");
    assert!(!dir.path().join("bad.json").exists());
}

/// A dated track: check names the climatology the fit would fly (the default,
/// `--atmosphere auto`), the same air the fit's report gives; with `--atmosphere
/// exponential`, the thesis's.
#[test]
fn check_names_the_base_air_a_fit_would_fly() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = root().join("data/scenarios/thesis-constant.toml");
    let o = run_in(
        dir.path(),
        &[
            "synth",
            scenario.to_str().unwrap(),
            "--dt",
            "1",
            "--sigma-km",
            "0.05",
            "--t-end",
            "300",
            "--epoch",
            "2025-04-15T09:00:00Z",
            "--out",
            "d.csv",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let air = |args: &[&str]| {
        let mut a = vec!["check", "d.csv", "--json", "c.json"];
        a.extend_from_slice(args);
        assert_eq!(run_in(dir.path(), &a).status.code(), Some(0));
        json(&dir.path().join("c.json"))["air"]
            .as_str()
            .unwrap()
            .to_string()
    };
    let dated = air(&[]);
    assert_eq!(
        dated,
        "NRLMSISE-00 along the track from 2025-04-15T09:00:00Z (--atmosphere auto: the track is dated), density correction prior sd 0.2 in ln rho"
    );
    let o = run_in(dir.path(), &["fit", "d.csv", "--json", "f.json"]);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let f = json(&dir.path().join("f.json"));
    let base = f["atmosphere"]["base_model"].as_str().unwrap();
    assert!(
        dated.starts_with(base.trim_start_matches("table ")),
        "{base}"
    );
    assert!(air(&["--atmosphere", "exponential"]).starts_with("exponential rho_s = 1.752"));
    assert!(air(&["--density-correction", "off"]).ends_with("as it is (density correction off)"));
}
