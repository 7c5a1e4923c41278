//! Hostile input (issue 13): each finding of the mutated-input campaign is a test
//! named after what it guards: no panic, no hang, no silent nonsense, the right exit
//! code, a located message, no file left behind or replaced.

mod common;

use std::path::Path;
use std::process::Output;
use std::time::{Duration, Instant};

use common::{json, root, run_in};

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn code(o: &Output) -> Option<i32> {
    o.status.code()
}

/// The entries of `dir`, sorted.
fn entries(dir: &Path) -> Vec<String> {
    let mut v: Vec<String> = std::fs::read_dir(dir)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    v.sort();
    v
}

/// thesis-constant's scenario text with `key = old` set to `new` (the first match).
fn constant_with(old: &str, new: &str) -> String {
    let text = std::fs::read_to_string(root().join("data/scenarios/thesis-constant.toml")).unwrap();
    assert!(text.contains(old), "{old}");
    text.replacen(old, new, 1)
}

/// A short position track (30 rows, sphere datum) with row `i`'s text from `row`.
fn track_text(row: impl Fn(usize) -> String) -> String {
    let mut s = String::from("# datum: sphere\nt_s,lat_deg,lon_deg,alt_km,sigma_km\n");
    for i in 0..30 {
        s += &row(i);
        s.push('\n');
    }
    s
}

fn good_row(i: usize) -> String {
    format!(
        "{i},{},{},{},0.05",
        25.0 + 0.036 * i as f64,
        -140.0 + 0.062 * i as f64,
        122.0 - 0.06 * i as f64
    )
}

/// The first `n` data rows of a fixture, with its comment lines and header.
fn fixture_head(name: &str, n: usize) -> String {
    common::fixture_text::fixture_head(&root().join("fixtures"), name, n)
}

#[test]
fn scenario_start_time_1e300_is_refused_at_input_not_a_panic() {
    for t in ["1e300", "-1e300"] {
        let dir = tempfile::tempdir().unwrap();
        let s = dir.path().join("s.toml");
        std::fs::write(&s, constant_with("t_s = 0.0", &format!("t_s = {t}"))).unwrap();
        let o = run_in(dir.path(), &["simulate", "s.toml", "--out", "x.csv"]);
        let err = stderr(&o);
        assert_eq!(code(&o), Some(2), "{t}: {err}");
        assert!(
            err.contains("s.toml:") && err.contains("initial.t_s"),
            "{err}"
        );
        assert!(!err.contains("panicked"), "{err}");
        assert_eq!(entries(dir.path()), ["s.toml"]);
    }
}

#[test]
fn integration_of_an_empty_span_is_an_error_not_a_panic() {
    use reentry_fit::integrate::{
        integrate, DenseOutput, IntegrateError, OdeSystem, Settings, Stats,
    };
    struct Decay;
    impl OdeSystem for Decay {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&self, _t: f64, y: &[f64], dy: &mut [f64]) {
            dy[0] = -y[0];
        }
    }
    let mut y = [1.0];
    let mut dense = DenseOutput::new(1);
    for (t0, t1) in [(1e300, 1e300 + 86400.0), (5.0, 5.0), (0.0, f64::NAN)] {
        let r = integrate(
            &Decay,
            t0,
            &mut y,
            t1,
            &Settings::default(),
            None,
            &mut dense,
            &mut Stats::default(),
        );
        assert!(
            matches!(r, Err(IntegrateError::BadSpan { .. })),
            "{t0} {t1}: {r:?}"
        );
    }
}

#[test]
fn simulate_with_a_tiny_step_is_refused_and_leaves_no_temporary_file() {
    let dir = tempfile::tempdir().unwrap();
    let scen = root().join("data/scenarios/thesis-constant.toml");
    let o = run_in(
        dir.path(),
        &[
            "simulate",
            scen.to_str().unwrap(),
            "--step",
            "1e-9",
            "--out",
            "x.csv",
        ],
    );
    assert_eq!(code(&o), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("rows"), "{}", stderr(&o));
    assert!(entries(dir.path()).is_empty(), "{:?}", entries(dir.path()));
    // The scenario's own output.step_s too.
    std::fs::write(
        dir.path().join("s.toml"),
        constant_with("[initial]", "[output]\nstep_s = 1e-9\n\n[initial]"),
    )
    .unwrap();
    let o = run_in(dir.path(), &["simulate", "s.toml", "--out", "x.csv"]);
    assert_eq!(code(&o), Some(2), "{}", stderr(&o));
    assert_eq!(entries(dir.path()), ["s.toml"]);
}

#[test]
fn simulate_from_beyond_the_pole_limit_is_refused_at_input() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("s.toml"),
        constant_with("lat_deg = 25.0", "lat_deg = 89.99"),
    )
    .unwrap();
    let o = run_in(dir.path(), &["simulate", "s.toml", "--out", "x.csv"]);
    let err = stderr(&o);
    assert_eq!(code(&o), Some(2), "{err}");
    assert!(
        err.contains("s.toml:") && err.contains("89.9") && err.contains("pole"),
        "{err}"
    );
    assert!(!err.contains("underflow"), "{err}");
}

#[test]
fn absurd_sigmas_are_refused_at_input_not_fitted_for_ever() {
    let dir = tempfile::tempdir().unwrap();
    let t = dir.path().join("t.csv");
    std::fs::write(&t, track_text(good_row)).unwrap();
    let started = Instant::now();
    let o = run_in(dir.path(), &["t.csv", "--sigma-km", "1e-300"]);
    assert_eq!(code(&o), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--sigma-km"), "{}", stderr(&o));
    // In the file: refused at its line and column.
    std::fs::write(
        &t,
        track_text(|i| {
            if i == 4 {
                "4,25.144,-139.752,121.76,1e-300".into()
            } else {
                good_row(i)
            }
        }),
    )
    .unwrap();
    let o = run_in(dir.path(), &["t.csv", "--geodetic", "wgs84"]);
    let err = stderr(&o);
    assert_eq!(code(&o), Some(2), "{err}");
    assert!(
        err.contains("t.csv:7:5:") && err.contains("sigma_km"),
        "{err}"
    );
    assert!(started.elapsed() < Duration::from_secs(20));
}

#[test]
fn radar_range_rate_beyond_any_flight_is_refused_at_input() {
    let dir = tempfile::tempdir().unwrap();
    let mut s = String::from("t_s,range_km,az_deg,el_deg,range_rate_km_s,sigma_range_km,sigma_az_deg,sigma_el_deg,sigma_range_rate_km_s,site_lat_deg,site_lon_deg,site_alt_km\n");
    for i in 0..30 {
        let rr = if i == 7 { "1e9" } else { "-1.5" };
        s += &format!(
            "{i},{},40,10,{rr},0.03,0.02,0.02,0.001,28,-134,0\n",
            900.0 - i as f64
        );
    }
    std::fs::write(dir.path().join("r.csv"), s).unwrap();
    let o = run_in(dir.path(), &["r.csv", "--predict-impact"]);
    let err = stderr(&o);
    assert_eq!(code(&o), Some(2), "{err}");
    assert!(
        err.contains("r.csv:9:5:") && err.contains("range_rate_km_s"),
        "{err}"
    );
}

/// Synth's nine-site radar track of thesis-marv as published (docs/cli.md), written to
/// `dir/radar.csv`.
fn marv_radar(dir: &Path, extra: &[&str]) {
    let scen = root().join("data/scenarios/thesis-marv-as-published.toml");
    let mut args = vec![
        "synth",
        scen.to_str().unwrap(),
        "--dt",
        "1",
        "--seed",
        "3",
        "--out",
        "radar.csv",
    ];
    for s in [
        "28,-134,0",
        "33,-127,0",
        "38,-120,0",
        "44,-112,0",
        "50,-104,0",
        "56,-97,0",
        "62,-91,0",
        "67,-86,0",
        "70.5,-84,0",
    ] {
        args.extend(["--radar", s]);
    }
    args.extend(extra);
    let o = run_in(dir, &args);
    assert_eq!(code(&o), Some(0), "{}", stderr(&o));
}

/// `dir/radar.csv` with its rows from `t0` on moved by `by` seconds (or, with
/// `drop`, the rows in [t0, t0 + by) left out).
fn radar_with_gap(dir: &Path, t0: f64, by: f64, drop: bool) -> String {
    let text = std::fs::read_to_string(dir.join("radar.csv")).unwrap();
    let mut out = String::new();
    for l in text.lines() {
        match l
            .split_once(',')
            .and_then(|(t, rest)| Some((t.parse::<f64>().ok()?, rest)))
        {
            Some((t, _)) if drop && t >= t0 && t < t0 + by => continue,
            Some((t, rest)) if !drop && t >= t0 => out += &format!("{},{rest}\n", t + by),
            _ => {
                out += l;
                out.push('\n');
            }
        }
    }
    out
}

#[test]
fn fit_that_fails_inside_stops_with_its_report_flagged_and_exit_3() {
    // A radar track whose rows from 100 s on are 300 s late: no flight fits both
    // sides, the model flown across the pause reaches the pole, and a
    // least-squares run cannot go on. (A gap where rows are missing no longer
    // fails: `gaps_inside_a_flight_are_fitted_across_and_noted`.)
    let dir = tempfile::tempdir().unwrap();
    marv_radar(dir.path(), &[]);
    std::fs::write(
        dir.path().join("gap.csv"),
        radar_with_gap(dir.path(), 100.0, 300.0, false),
    )
    .unwrap();
    let started = Instant::now();
    let o = run_in(
        dir.path(),
        &[
            "gap.csv",
            "--heading-rate",
            "thesis",
            "--json",
            "r.json",
            "--out-dir",
            "out",
        ],
    );
    let err = stderr(&o);
    assert_eq!(code(&o), Some(3), "{err}");
    assert!(started.elapsed() < Duration::from_secs(60));
    let r = json(&dir.path().join("r.json"));
    assert_eq!(r["converged"], false);
    let termination = r["fit"]["termination"].as_str().unwrap();
    // Stopped inside (a run that cannot start) or by a run that cannot go on: either
    // way the reason is said.
    assert!(
        termination.starts_with("stopped: least squares failed")
            || termination.contains("no step lowers the cost"),
        "{termination}"
    );
    assert!(String::from_utf8_lossy(&o.stdout).contains("DID NOT CONVERGE"));
    assert!(dir.path().join("out/report.json").exists());
    // A gap of 1e5 s, longer than any flight: refused at its row (issue 25; it
    // used to run into the work limit).
    std::fs::write(
        dir.path().join("gap5.csv"),
        radar_with_gap(dir.path(), 200.0, 1e5, false),
    )
    .unwrap();
    let o = run_in(
        dir.path(),
        &["gap5.csv", "--heading-rate", "thesis", "--json", "r5.json"],
    );
    assert_eq!(code(&o), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("gap5.csv:206: a gap of 100001 s"),
        "{}",
        stderr(&o)
    );
    assert!(!dir.path().join("r5.json").exists());
}

/// Issue 25, item 8: the windows grow by data, not by time, so a gap early in the
/// flight (where 100 s at 120 km cannot fix the ballistic coefficient to fly it
/// across) is fitted across; a maneuver inside a gap is said to be there.
#[test]
fn gaps_inside_a_flight_are_fitted_across_and_noted() {
    let dir = tempfile::tempdir().unwrap();
    marv_radar(dir.path(), &[]);
    // (start, length) of the rows dropped, and the maneuvers the fit must find
    // (the truth's 400, 800 and 1200 s, or what the data after a gap can show).
    let cases: [(f64, f64, &[f64]); 2] = [
        (100.0, 300.0, &[400.0, 800.0, 1200.0]),
        (100.0, 1000.0, &[1200.0]),
    ];
    for (t0, by, truth) in cases {
        let name = format!("gap{by}.csv");
        std::fs::write(
            dir.path().join(&name),
            radar_with_gap(dir.path(), t0, by, true),
        )
        .unwrap();
        let out = format!("r{by}.json");
        let o = run_in(
            dir.path(),
            &[&name, "--heading-rate", "thesis", "--json", &out],
        );
        assert_eq!(code(&o), Some(0), "{}", stderr(&o));
        let r = json(&dir.path().join(&out));
        assert_eq!(r["converged"], true, "{name}");
        let found: Vec<(f64, f64)> = r["maneuvers"]
            .as_array()
            .unwrap()
            .iter()
            .map(|m| (m["t_s"].as_f64().unwrap(), m["sigma_s"].as_f64().unwrap()))
            .collect();
        // Each truth after the gap found within 1 s and 4 sigma.
        for &t in truth {
            assert!(
                found
                    .iter()
                    .any(|&(ts, s)| (ts - t).abs() < 1.0 && (ts - t).abs() < 4.0 * s.max(0.05)),
                "{name}: {t} s not in {found:?}"
            );
        }
        // Every maneuver inside the gap is named as such.
        let notes = r["notes"].to_string();
        let inside = found
            .iter()
            .filter(|&&(ts, _)| ts > t0 && ts < t0 + by)
            .count();
        assert_eq!(
            notes.matches("gap without data").count(),
            inside,
            "{name}: {notes}"
        );
        // The 1000-s gap holds two of the truth's maneuvers: what the data after it
        // show of them is a step inside it. (In the 300-s one the switch sits at
        // the gap's end, on either side of it.)
        assert!(by < 1000.0 || inside >= 1, "{name}: {found:?}");
    }
}

#[test]
fn work_limit_stops_the_fit_with_a_flagged_report_and_exit_3() {
    let dir = tempfile::tempdir().unwrap();
    let track = root().join("fixtures/thesis-marv-1hz.csv");
    // 60: inside the first window's first run (the starting point's scan takes 56);
    // 120: after some windows.
    for limit in [60u64, 120] {
        let o = run_in(
            dir.path(),
            &[
                track.to_str().unwrap(),
                "--max-work",
                &limit.to_string(),
                "--json",
                "r.json",
                "--out-dir",
                "out",
            ],
        );
        assert_eq!(code(&o), Some(3), "{}", stderr(&o));
        let r = json(&dir.path().join("r.json"));
        assert_eq!(r["converged"], false);
        let termination = r["fit"]["termination"].as_str().unwrap();
        assert!(
            termination.contains(&format!("work limit of {limit}")),
            "{termination}"
        );
        let n = r["fit"]["integrations"].as_u64().unwrap();
        assert!(n <= limit + 2, "{n} integrations past a limit of {limit}");
        assert!(String::from_utf8_lossy(&o.stdout).contains("work limit"));
        assert!(dir.path().join("out/fit.csv").exists());
    }
    for bad in [
        ["--max-work", "0"],
        ["--time-limit", "0"],
        ["--time-limit", "nan"],
    ] {
        let o = run_in(dir.path(), &[track.to_str().unwrap(), bad[0], bad[1]]);
        assert_eq!(code(&o), Some(2), "{bad:?}: {}", stderr(&o));
    }
}

#[cfg(target_os = "linux")]
#[test]
fn special_files_are_written_in_place_never_replaced() {
    use std::os::unix::fs::FileTypeExt;
    let dir = tempfile::tempdir().unwrap();
    let track = root().join("fixtures/thesis-constant-1hz.csv");
    let scen = root().join("data/scenarios/thesis-constant.toml");
    let is_char = |p: &str| std::fs::metadata(p).unwrap().file_type().is_char_device();
    let o = run_in(
        dir.path(),
        &["simulate", scen.to_str().unwrap(), "--out", "/dev/full"],
    );
    assert_eq!(code(&o), Some(1), "{}", stderr(&o));
    assert!(stderr(&o).contains("/dev/full"), "{}", stderr(&o));
    assert!(is_char("/dev/full"));
    let o = run_in(
        dir.path(),
        &["simulate", scen.to_str().unwrap(), "--out", "/dev/null"],
    );
    assert_eq!(code(&o), Some(0), "{}", stderr(&o));
    assert!(is_char("/dev/null"));
    let o = run_in(
        dir.path(),
        &[track.to_str().unwrap(), "--json", "/dev/full"],
    );
    assert_eq!(code(&o), Some(1), "{}", stderr(&o));
    assert!(is_char("/dev/full"));
    // A FIFO nobody reads: refused, and still a FIFO.
    let fifo = dir.path().join("pipe");
    assert!(std::process::Command::new("mkfifo")
        .arg(&fifo)
        .status()
        .unwrap()
        .success());
    let o = run_in(
        dir.path(),
        &[
            "simulate",
            scen.to_str().unwrap(),
            "--out",
            fifo.to_str().unwrap(),
        ],
    );
    assert_eq!(code(&o), Some(1), "{}", stderr(&o));
    assert!(std::fs::metadata(&fifo).unwrap().file_type().is_fifo());
    assert_eq!(entries(dir.path()), ["pipe"]);
}

#[test]
fn rows_with_more_fields_than_the_header_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    for (i, bad) in ["5,25.18,-139.69,121.7,0.05,9", "5,25,18,-139.69,121.7,0.05"]
        .iter()
        .enumerate()
    {
        let t = dir.path().join(format!("t{i}.csv"));
        std::fs::write(
            &t,
            track_text(|k| if k == 5 { bad.to_string() } else { good_row(k) }),
        )
        .unwrap();
        let o = run_in(dir.path(), &[t.to_str().unwrap()]);
        let err = stderr(&o);
        assert_eq!(code(&o), Some(2), "{bad}: {err}");
        assert!(
            err.contains(&format!("t{i}.csv:8:6:")) && err.contains("6 fields"),
            "{err}"
        );
    }
}

#[test]
fn fix_values_are_checked_like_file_values_and_given_once() {
    let track = root().join("fixtures/thesis-constant-1hz.csv");
    for (args, words) in [
        (vec!["--fix", "lat_deg=91"], "lat"),
        (vec!["--fix", "lat_deg=89.95"], "lat"),
        (vec!["--fix", "cd=1", "--fix", "cd=2"], "more than once"),
        (vec!["--fix", "v_km_s=1e9"], "v_km_s"),
        (vec!["--fix", "lon_deg=720"], "lon"),
        (
            vec!["--fix", "lift_to_drag=0.6", "--bank", "free"],
            "holds both lift components",
        ),
    ] {
        let mut all = vec![track.to_str().unwrap()];
        all.extend(args.iter());
        let o = run_in(&root(), &all);
        let err = stderr(&o);
        assert_eq!(code(&o), Some(2), "{args:?}: {err}");
        assert!(err.contains(words), "{args:?}: {err}");
    }
}

#[test]
fn longitudes_outside_one_turn_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    for lon in ["181", "720", "1e10", "-180.5"] {
        let t = dir.path().join("t.csv");
        std::fs::write(
            &t,
            track_text(|k| {
                if k == 2 {
                    format!("2,25.07,{lon},121.9,0.05")
                } else {
                    good_row(k)
                }
            }),
        )
        .unwrap();
        let o = run_in(dir.path(), &["t.csv"]);
        let err = stderr(&o);
        assert_eq!(code(&o), Some(2), "{lon}: {err}");
        assert!(
            err.contains("t.csv:5:3:") && err.contains("lon_deg"),
            "{lon}: {err}"
        );
    }
}

#[test]
fn plot_refuses_impossible_speeds_and_altitudes() {
    let dir = tempfile::tempdir().unwrap();
    let scen = root().join("data/scenarios/thesis-constant.toml");
    let o = run_in(
        dir.path(),
        &[
            "simulate",
            scen.to_str().unwrap(),
            "--step",
            "100",
            "--out",
            "traj.csv",
        ],
    );
    assert_eq!(code(&o), Some(0), "{}", stderr(&o));
    let text = std::fs::read_to_string(dir.path().join("traj.csv")).unwrap();
    let lines: Vec<&str> = text.lines().collect();
    for (col, value) in [(1, "-1"), (4, "-6378"), (1, "NaN")] {
        let mut bad = lines.clone();
        let mut f: Vec<String> = bad[3].split(',').map(String::from).collect();
        f[col] = value.into();
        let row = f.join(",");
        bad[3] = &row;
        std::fs::write(dir.path().join("bad.csv"), bad.join("\n")).unwrap();
        let o = run_in(dir.path(), &["plot", "bad.csv", "--out-dir", "plots"]);
        let err = stderr(&o);
        assert_eq!(code(&o), Some(2), "{value}: {err}");
        assert!(
            err.contains(&format!("bad.csv:4:{}:", col + 1)),
            "{value}: {err}"
        );
        assert!(!dir.path().join("plots").exists());
    }
}

#[test]
fn invalid_utf8_empty_and_short_files_are_located() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // Invalid UTF-8 in a track and in a scenario: line and column.
    let mut bytes = track_text(good_row).into_bytes();
    let at = bytes
        .iter()
        .enumerate()
        .filter(|(_, &b)| b == b'\n')
        .nth(3)
        .unwrap()
        .0
        + 3;
    bytes[at] = 0xff;
    std::fs::write(d.join("u.csv"), &bytes).unwrap();
    let o = run_in(d, &["u.csv"]);
    assert_eq!(code(&o), Some(2));
    assert!(
        stderr(&o).contains("u.csv:5:3: not UTF-8"),
        "{}",
        stderr(&o)
    );
    let mut toml = constant_with("name = \"thesis-constant\"", "name = \"x\"").into_bytes();
    let at = toml.windows(3).position(|w| w == b"\"x\"").unwrap() + 1;
    toml[at] = 0xfe;
    std::fs::write(d.join("u.toml"), &toml).unwrap();
    let o = run_in(d, &["simulate", "u.toml"]);
    assert_eq!(code(&o), Some(2));
    assert!(
        stderr(&o).contains("u.toml:") && stderr(&o).contains("not UTF-8"),
        "{}",
        stderr(&o)
    );
    // Empty: the whole file; header only: the header's line.
    std::fs::write(d.join("e.csv"), "").unwrap();
    let o = run_in(d, &["e.csv"]);
    assert!(
        stderr(&o).contains("e.csv: the whole file:"),
        "{}",
        stderr(&o)
    );
    std::fs::write(
        d.join("h.csv"),
        "# datum: sphere\nt_s,lat_deg,lon_deg,alt_km\n",
    )
    .unwrap();
    let o = run_in(d, &["h.csv"]);
    assert!(
        stderr(&o).contains("h.csv:2:") && stderr(&o).contains("no data row"),
        "{}",
        stderr(&o)
    );
    // Too few points for the fit: the whole file.
    std::fs::write(
        d.join("few.csv"),
        track_text(good_row)
            .lines()
            .take(6)
            .collect::<Vec<_>>()
            .join("\n"),
    )
    .unwrap();
    let o = run_in(d, &["few.csv"]);
    assert_eq!(code(&o), Some(2));
    assert!(
        stderr(&o).contains("few.csv: the whole file:") && stderr(&o).contains("free parameters"),
        "{}",
        stderr(&o)
    );
    std::fs::write(
        d.join("traj.csv"),
        "t_s,v_km_s,gamma_rad,alt_km,s_km,n_km,e_km,lat_deg,lon_deg,q_pa\n",
    )
    .unwrap();
    let o = run_in(d, &["plot", "traj.csv", "--out-dir", "p"]);
    assert!(
        stderr(&o).contains("traj.csv:1:") && stderr(&o).contains("no rows"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn thesis_sign_tracks_say_so_and_a_fit_with_the_other_sign_warns() {
    let dir = tempfile::tempdir().unwrap();
    let scen = root().join("data/scenarios/thesis-constant-as-published.toml");
    let o = run_in(
        dir.path(),
        &[
            "synth",
            scen.to_str().unwrap(),
            "--dt",
            "5",
            "--sigma-km",
            "0.05",
            "--seed",
            "1",
            "--t-end",
            "400",
            "--out",
            "t.csv",
        ],
    );
    assert_eq!(code(&o), Some(0), "{}", stderr(&o));
    let text = std::fs::read_to_string(dir.path().join("t.csv")).unwrap();
    assert!(text.contains("\n# heading_rate: thesis\n"), "{text:.400}");
    assert_eq!(
        json(&dir.path().join("t.truth.json"))["heading_rate"],
        "thesis"
    );
    // Without --heading-rate the line is adopted, like the datum line, and the
    // report and the summary say so.
    let o = run_in(dir.path(), &["t.csv", "--json", "r.json"]);
    assert_eq!(code(&o), Some(0), "{}", stderr(&o));
    let r = json(&dir.path().join("r.json"));
    assert_eq!(r["heading_rate"], "thesis");
    let notes = r["notes"].to_string();
    assert!(
        notes.contains("Heading rate: thesis (the track's `# heading_rate: thesis` line")
            && !notes.contains("WARNING"),
        "{notes}"
    );
    assert!(String::from_utf8_lossy(&o.stdout).contains("Heading rate: thesis"));
    // Given the other sign, the fit flies it and warns.
    let o = run_in(
        dir.path(),
        &["t.csv", "--heading-rate", "correct", "--json", "r2.json"],
    );
    assert!(matches!(code(&o), Some(0) | Some(3)), "{}", stderr(&o));
    let r2 = json(&dir.path().join("r2.json"));
    assert_eq!(r2["heading_rate"], "correct");
    let notes = r2["notes"].to_string();
    assert!(
        notes.contains("WARNING") && notes.contains("--heading-rate thesis"),
        "{notes}"
    );
    // The bundled names fly the correct equations.
    for name in ["thesis-constant", "thesis-marv", "thesis-validation"] {
        let s = common::scenario(name);
        assert_eq!(
            s.propagator.heading_rate,
            reentry_fit::model::HeadingRate::Correct,
            "{name}"
        );
    }
}

#[test]
fn the_datum_line_is_written_honoured_and_overridden_and_the_report_says_why() {
    use reentry_fit::track::{parse_csv, Geodetic};
    let head = fixture_head("thesis-constant-1hz.csv", 3);
    assert!(head.contains("\n# datum: sphere\n"), "{head}");
    let with = parse_csv(Path::new("a.csv"), head.as_bytes()).unwrap();
    let without = parse_csv(
        Path::new("b.csv"),
        head.replace("# datum: sphere\n", "").as_bytes(),
    )
    .unwrap();
    assert_eq!(with.datum, Some(Geodetic::Sphere));
    // Without the line the track is read as WGS-84, and says why.
    assert_eq!(without.datum, Some(Geodetic::Wgs84));
    assert!(without.datum_reason.unwrap().contains("no `# datum:` line"));
    // Without the line the numbers are WGS-84 geodetic: a different place on the sphere.
    assert!((with.points[0].alt_km - without.points[0].alt_km).abs() > 1.0);
    let dir = tempfile::tempdir().unwrap();
    let track = root().join("fixtures/thesis-constant-1hz.csv");
    let o = run_in(dir.path(), &[track.to_str().unwrap(), "--json", "r.json"]);
    assert_eq!(code(&o), Some(0), "{}", stderr(&o));
    let r = json(&dir.path().join("r.json"));
    assert_eq!(r["model"]["altitude_datum"], "sphere");
    assert!(
        r["notes"].to_string().contains("`# datum: sphere` line"),
        "{}",
        r["notes"]
    );
    assert!(String::from_utf8_lossy(&o.stdout).contains("Datum: sphere"));
    std::fs::write(
        dir.path().join("nodatum.csv"),
        fixture_head("thesis-constant-1hz.csv", 200).replace("# datum: sphere\n", ""),
    )
    .unwrap();
    let o = run_in(dir.path(), &["nodatum.csv", "--json", "r2.json"]);
    let r = json(&dir.path().join("r2.json"));
    assert_eq!(r["model"]["altitude_datum"], "wgs84", "{}", stderr(&o));
    assert!(
        r["notes"].to_string().contains("no `# datum:` line"),
        "{}",
        r["notes"]
    );
    let o = run_in(
        dir.path(),
        &["nodatum.csv", "--geodetic", "sphere", "--json", "r3.json"],
    );
    let r = json(&dir.path().join("r3.json"));
    assert_eq!(r["model"]["altitude_datum"], "sphere", "{}", stderr(&o));
    assert!(
        r["notes"].to_string().contains("--geodetic"),
        "{}",
        r["notes"]
    );
}

/// Writes a fit log of the first 40 points of thesis-constant in `dir`.
fn short_log(dir: &Path, name: &str, extra: &[&str]) -> std::path::PathBuf {
    std::fs::write(
        dir.join("short.csv"),
        fixture_head("thesis-constant-1hz.csv", 40),
    )
    .unwrap();
    let mut args = vec!["short.csv", "--log", name];
    args.extend(extra);
    let o = run_in(dir, &args);
    assert!(matches!(code(&o), Some(0) | Some(3)), "{}", stderr(&o));
    dir.join(name)
}

#[test]
fn mcap_bit_flips_near_the_end_are_never_silent() {
    let dir = tempfile::tempdir().unwrap();
    let log = short_log(dir.path(), "run.mcap", &[]);
    let good = std::fs::read(&log).unwrap();
    let n = good.len();
    let mut silent = Vec::new();
    for k in 0..40 {
        let at = n - 1 - (k * 2000 / 40);
        let mut bytes = good.clone();
        bytes[at] ^= 1 << (k % 8);
        let p = dir.path().join("flip.mcap");
        std::fs::write(&p, &bytes).unwrap();
        let o = run_in(dir.path(), &["flip.mcap"]);
        let err = stderr(&o);
        assert!(!err.contains("panicked"), "byte {at}: {err}");
        // Refused, or read with a note of the damage (in the summary and report).
        let said = code(&o) == Some(2) || String::from_utf8_lossy(&o.stdout).contains("damaged");
        if !said {
            silent.push(at);
        }
    }
    assert!(
        silent.is_empty(),
        "flips at bytes {silent:?} of {n} went unsaid"
    );
}

#[test]
fn mcap_track_takes_the_radar_sigma_options_and_the_datum() {
    use reentry_fit::io::mcap_track::read_track_with;
    use reentry_fit::track::{Geodetic, LoadOptions};
    let dir = tempfile::tempdir().unwrap();
    let scen = root().join("data/scenarios/thesis-marv-as-published.toml");
    let o = run_in(
        dir.path(),
        &[
            "synth",
            scen.to_str().unwrap(),
            "--dt",
            "2",
            "--seed",
            "3",
            "--t-end",
            "200",
            "--out",
            "radar.csv",
            "--radar",
            "28,-134,0",
            "--radar",
            "33,-127,0",
            "--log",
            "radar.mcap",
        ],
    );
    assert_eq!(code(&o), Some(0), "{}", stderr(&o));
    let path = dir.path().join("radar.mcap");
    let logged = read_track_with(&path, &LoadOptions::default()).unwrap();
    let o = LoadOptions {
        radar_sigma: [Some(0.5), None, Some(0.001), None],
        ..LoadOptions::default()
    };
    let over = read_track_with(&path, &o).unwrap();
    let (a, b) = (
        logged.points[3].radar.unwrap(),
        over.points[3].radar.unwrap(),
    );
    assert_eq!(b.sigma[0], 0.5);
    assert_eq!(b.sigma[1], a.sigma[1]);
    assert_eq!(b.sigma[2], 0.001);
    // The datum: the log's frame_id says sphere; --geodetic wgs84 converts.
    assert_eq!(logged.datum, Some(Geodetic::Sphere));
    let wgs = read_track_with(
        &path,
        &LoadOptions {
            geodetic: Some(Geodetic::Wgs84),
            ..LoadOptions::default()
        },
    )
    .unwrap();
    // A radar point's position is the one its measurement implies (as in a CSV),
    // whatever the datum the fixes were logged in; the datum is the air's.
    assert_eq!(wgs.points[0].alt_km, logged.points[0].alt_km);
    let implied = reentry_fit::geodesy::ecef_to_spherical(
        reentry_fit::geodesy::radar_to_ecef_km(&a.site, a.range_km, a.az_rad, a.el_rad),
        6378.0,
    );
    assert_eq!(logged.points[3].alt_km, implied.2);
    // Through the CLI the option is taken (and reported) for an MCAP track.
    let o = run_in(
        dir.path(),
        &[
            "radar.mcap",
            "--heading-rate",
            "thesis",
            "--sigma-range-km",
            "0.03",
            "--json",
            "r.json",
        ],
    );
    assert!(matches!(code(&o), Some(0) | Some(3)), "{}", stderr(&o));
    assert_eq!(
        json(&dir.path().join("r.json"))["sigma"]["source"],
        "command line (radar options) and file"
    );
}

#[test]
fn negative_track_times_survive_the_mcap_log() {
    let dir = tempfile::tempdir().unwrap();
    let text = track_text(|i| {
        let r = good_row(i);
        let (t, rest) = r.split_once(',').unwrap();
        format!("{},{rest}", t.parse::<f64>().unwrap() - 10.5)
    });
    std::fs::write(dir.path().join("neg.csv"), text).unwrap();
    let o = run_in(dir.path(), &["neg.csv", "--log", "neg.mcap"]);
    assert!(matches!(code(&o), Some(0) | Some(3)), "{}", stderr(&o));
    let t = reentry_fit::io::mcap_track::read_track(&dir.path().join("neg.mcap")).unwrap();
    assert_eq!(t.points.len(), 30);
    assert!((t.points[0].t_s + 10.5).abs() < 1e-9, "{}", t.points[0].t_s);
    assert!(
        (t.points[29].t_s - 18.5).abs() < 1e-9,
        "{}",
        t.points[29].t_s
    );
}

/// Found by the fuzzer (targets `tdm` and `oem`): the CCSDS parser's errors that
/// carry no line (a malformed epoch, a number that is not one in XML) are located at
/// the first line holding the value they quote.
#[test]
fn ccsds_parser_errors_are_located_by_the_value_they_quote() {
    use reentry_fit::ccsds::{oem, sites, tdm};
    let dir = tempfile::tempdir().unwrap();
    marv_radar(
        dir.path(),
        &[
            "--t-end",
            "30",
            "--epoch",
            "2026-12-13T11:15:38.250Z",
            "--tdm",
            "r.tdm",
            "--oem",
            "t.xml",
        ],
    );
    let text = std::fs::read_to_string(dir.path().join("r.tdm")).unwrap();
    let first = text.lines().position(|l| l.starts_with("RANGE ")).unwrap();
    let mut lines: Vec<String> = text.lines().map(String::from).collect();
    lines[first] = "RANGE                = 2026-12-13T11:15:45T11:15:55.25 693.97".into();
    let sites = sites::parse_sites_toml(
        Path::new("s.toml"),
        &std::fs::read_to_string(root().join("fixtures/ccsds/sites-marv.toml")).unwrap(),
    )
    .unwrap();
    let o = tdm::TdmReadOptions {
        sites,
        radar_sigma: [Some(0.03), Some(3e-4), Some(3e-4), Some(1e-3)],
        radius_km: 6378.0,
        two_way_range: Default::default(),
    };
    let e = tdm::parse_tdm(Path::new("r.tdm"), &lines.join("\n"), &o).unwrap_err();
    assert!(e.is_located(), "{e}");
    let xml = std::fs::read_to_string(dir.path().join("t.xml")).unwrap();
    let at = xml.find("<X>").unwrap() + 3;
    let bad = format!("{}m{}", &xml[..at], &xml[at..]);
    let e = oem::parse_oem(Path::new("t.xml"), &bad, 6378.0).unwrap_err();
    assert!(e.is_located(), "{e}");
    let line = bad[..at].matches('\n').count() + 1;
    assert_eq!(e.line, Some(line), "{e}");
}

/// Found by the fuzzer (target `mcap_track`): a chunk without a CRC whose inner
/// record claims a length past the chunk made the mcap crate's reader overflow. The
/// damage walk now checks every record inside an uncompressed chunk.
#[test]
fn mcap_chunk_records_longer_than_their_chunk_are_damage() {
    use reentry_fit::io::mcap_track::{find_damage, read_all};
    let buf =
        std::fs::read(root().join("fuzz/regressions/mcap_track/chunk-record-length-overflow.mcap"))
            .unwrap();
    let d = find_damage(&buf).expect("damage found");
    assert!(
        d.what.contains("runs past") || d.what.contains("cut short"),
        "{d:?}"
    );
    let (_, damage) = read_all(&buf);
    assert!(damage.is_some());
}

/// Found by the fuzzer (target `tdm`): a KVN parse error the parser gives no words
/// for ("FILE:8:6: " and nothing) now says what was expected.
#[test]
fn ccsds_kvn_errors_always_say_something() {
    use reentry_fit::ccsds::{sites, tdm};
    let text =
        std::fs::read_to_string(root().join("fuzz/regressions/tdm/kvn-error-without-message.tdm"))
            .unwrap();
    let sites = sites::parse_sites_toml(
        Path::new("s.toml"),
        &std::fs::read_to_string(root().join("fixtures/ccsds/sites-marv.toml")).unwrap(),
    )
    .unwrap();
    let o = tdm::TdmReadOptions {
        sites,
        radar_sigma: [Some(0.03), Some(3e-4), Some(3e-4), Some(1e-3)],
        radius_km: 6378.0,
        two_way_range: Default::default(),
    };
    let e = tdm::parse_tdm(Path::new("r.tdm"), &text, &o).unwrap_err();
    assert!(e.is_located(), "{e}");
    assert!(!e.message.trim().is_empty(), "{e}");
}

/// Found by the fuzzer (target `oem`): the same KVN error without words, in an OEM.
#[test]
fn ccsds_oem_kvn_errors_always_say_something() {
    let text =
        std::fs::read_to_string(root().join("fuzz/regressions/oem/kvn-error-without-message.oem"))
            .unwrap();
    let e = reentry_fit::ccsds::oem::parse_oem(Path::new("t.oem"), &text, 6378.0).unwrap_err();
    assert!(e.is_located(), "{e}");
    assert!(!e.message.trim().is_empty(), "{e}");
}

/// Found by the fuzzer (target `fit_small`): one point 4000 km up among the first
/// made the starting guess fly at thousands of km/s, and each flight of the
/// aerodynamic scan crawled through a million steps (30 s for 14 points). The guess
/// is now kept inside the drivers' bounds, and a fit's integration has at most
/// `FIT_MAX_STEPS` steps.
#[test]
fn a_wild_first_point_does_not_make_the_fit_crawl() {
    use reentry_fit::fit::{fit, guess, FitOptions};
    let path = root().join("fuzz/regressions/fit_small/outlier-makes-a-slow-guess.csv");
    let track = reentry_fit::track::read_csv(&path).unwrap();
    let x0 = guess::initial_state(&track.points, 6378.0);
    assert!(x0[0] > 0.0 && x0[0] <= 30.0, "guessed speed {} km/s", x0[0]);
    assert!(x0[3] <= 2000.0, "guessed altitude {} km", x0[3]);
    let started = Instant::now();
    let r = fit(&track, &FitOptions::default());
    assert!(
        started.elapsed() < Duration::from_secs(5),
        "{:?}",
        started.elapsed()
    );
    if let Ok(r) = r {
        assert!(r.work.integrations < 1000);
    }
    assert!(FitOptions::default().settings.max_steps <= reentry_fit::fit::options::FIT_MAX_STEPS);
}

/// Found by the fuzzer (target `mcap_track`): an Attachment record too short for the
/// lengths its header gives made the mcap crate's reader panic (`replay` exited
/// 101). The damage walk checks every attachment's layout, at the top level and in
/// uncompressed chunks; the fit refuses the file, located (and the replay:
/// replay/tests/replay.rs).
#[test]
fn mcap_attachments_shorter_than_their_header_are_damage() {
    use reentry_fit::io::mcap_track::{find_damage, read_all};
    let path = root().join("fuzz/regressions/mcap_track/attachment-shorter-than-its-header.mcap");
    let buf = std::fs::read(&path).unwrap();
    let d = find_damage(&buf).expect("damage found");
    assert!(d.what.contains("attachment"), "{d:?}");
    let (_, damage) = read_all(&buf);
    assert!(damage.is_some());
    let dir = tempfile::tempdir().unwrap();
    let o = run_in(dir.path(), &[path.to_str().unwrap()]);
    assert_eq!(code(&o), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("byte "), "{}", stderr(&o));
    assert!(entries(dir.path()).is_empty(), "{:?}", entries(dir.path()));
}

/// Found by the fuzzer (target `fit_small`): a track without sigmas is fitted twice
/// (the sigma estimated by a fit without the density correction, then the fit
/// proper), and each fit had the whole work limit: 285 integrations under a limit of
/// 150. The two now share one limit.
#[test]
fn a_fit_that_estimates_its_sigma_keeps_one_work_limit() {
    use reentry_fit::fit::budget::WorkLimit;
    use reentry_fit::fit::{fit, FitOptions};
    for name in [
        "no-sigma-two-stage-fit-work-limit.csv",
        "no-sigma-two-stage-limit-overshoot.csv",
        "parallel-scan-passes-the-limit-together.csv",
    ] {
        let path = root().join("fuzz/regressions/fit_small").join(name);
        let track = reentry_fit::track::read_csv(&path).unwrap();
        assert!(!track.has_sigmas());
        let limit = 150;
        let r = fit(
            &track,
            &FitOptions {
                work_limit: WorkLimit {
                    max_integrations: limit,
                    time_limit_s: 10.0,
                },
                max_maneuvers: 2,
                ..FitOptions::default()
            },
        );
        // Past the limit: the stopped solution (2 integrations), and one per
        // thread of a parallel part whose threads passed the check together.
        let slack = 2 + std::thread::available_parallelism().map_or(1, |n| n.get());
        if let Ok(r) = r {
            assert!(
                r.work.integrations <= limit + slack,
                "{name}: {} integrations under a limit of {limit}",
                r.work.integrations
            );
            if !r.converged() {
                assert!(
                    !r.convergence.termination.contains("work limit")
                        || r.convergence.termination.contains("limit of 150 "),
                    "{name}: {}",
                    r.convergence.termination
                );
            }
        }
    }
}
