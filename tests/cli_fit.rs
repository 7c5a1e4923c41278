//! The fit and synth commands through the real binary (issue 3).

mod common;

use common::{json, root, run_in};

#[test]
fn fixtures_regenerate_bit_for_bit() {
    let dir = tempfile::tempdir().unwrap();
    for (name, kept_dir) in [
        ("thesis-marv", "fixtures"),
        ("thesis-constant", "fixtures"),
        ("shuttle-like", "fixtures/bank"),
        ("glide-reversals", "fixtures/bank"),
    ] {
        let out = dir.path().join(format!("{name}-1hz.csv"));
        let o = run_in(
            &root(),
            &[
                "synth",
                &format!("data/scenarios/{name}.toml"),
                "--dt",
                "1",
                "--sigma-km",
                "0.05",
                "--seed",
                "1",
                "--heading-rate",
                "correct",
                "--out",
                out.to_str().unwrap(),
            ],
        );
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        for ext in ["csv", "truth.json"] {
            let fresh = std::fs::read(out.with_extension(ext)).unwrap();
            let kept = std::fs::read(root().join(format!("{kept_dir}/{name}-1hz.{ext}"))).unwrap();
            assert!(
                fresh == kept,
                "{kept_dir}/{name}-1hz.{ext} differs from a fresh synth"
            );
        }
    }
}

#[test]
fn bundled_marv_fixture_through_the_binary() {
    let dir = tempfile::tempdir().unwrap();
    let report = dir.path().join("report.json");
    let out_dir = dir.path().join("out");
    let track = root().join("fixtures/thesis-marv-1hz.csv");
    let o = run_in(
        dir.path(),
        &[
            track.to_str().unwrap(),
            "--json",
            report.to_str().unwrap(),
            "--out-dir",
            out_dir.to_str().unwrap(),
        ],
    );
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(stdout.contains("maneuvers: 3"), "{stdout}");
    assert_eq!(
        stdout
            .matches("95 % interval (profile likelihood) [")
            .count(),
        3,
        "{stdout}"
    );
    let r = json(&report);
    let truth = json(&root().join("fixtures/thesis-marv-1hz.truth.json"));
    assert_eq!(r["converged"], true);
    let m = r["maneuvers"].as_array().unwrap();
    let segs = r["segments"].as_array().unwrap();
    assert_eq!(m.len(), 3);
    assert_eq!(segs.len(), m.len() + 1);
    for (k, man) in m.iter().enumerate() {
        let t = man["t_s"].as_f64().unwrap();
        let s = man["sigma_s"].as_f64().unwrap();
        let t0 = truth["switch_times_s"][k].as_f64().unwrap();
        assert!(
            (t - t0).abs() < 0.5 && s > 0.0 && s < 0.5,
            "maneuver {k}: {t} ± {s}"
        );
        assert!(man["statistic"]["p_false_alarm"].as_f64().unwrap() < 1e-3);
        // The profile's 95 % interval holds the truth, its ends confirmed by refits.
        let i95 = &man["interval_95_s"];
        let (lo, hi) = (i95[0].as_f64().unwrap(), i95[1].as_f64().unwrap());
        assert!(
            lo < t && t < hi && lo <= t0 && t0 <= hi,
            "maneuver {k}: [{lo}, {hi}] vs {t0}"
        );
        for rise in man["profile"]["rise_at_ends"].as_array().unwrap() {
            let rise = rise.as_f64().unwrap();
            assert!(
                (rise.sqrt() / 3.8415_f64.sqrt() - 1.0).abs() <= 0.05,
                "rise {rise}"
            );
        }
        for key in [
            "alt_km",
            "v_km_s",
            "lift_to_drag_before",
            "lift_to_drag_after",
        ] {
            assert!(man[key].is_number(), "maneuver lacks {key}");
        }
    }
    for (j, seg) in segs.iter().enumerate() {
        let ld = seg["lift_to_drag"].as_f64().unwrap();
        let ld0 = truth["segments"][j]["lift_to_drag"].as_f64().unwrap();
        assert!(
            (ld / ld0 - 1.0).abs() < 0.01,
            "segment {j}: L/D {ld} vs {ld0}"
        );
        for key in [
            "start_s",
            "end_s",
            "cl",
            "cd",
            "ballistic_coefficient_kg_m2",
        ] {
            assert!(seg[key].is_number(), "segment lacks {key}");
        }
        assert!(seg["sigma"]["lift_to_drag"].as_f64().unwrap() > 0.0);
    }
    assert_eq!(r["initial_state"]["t_s"], 0.0);
    assert!((r["initial_state"]["v_km_s"].as_f64().unwrap() - 7.6).abs() < 1e-3);
    let fit = &r["fit"];
    assert!((fit["rms_km"].as_f64().unwrap() - 0.05).abs() < 0.005);
    assert!((fit["chi2_reduced"].as_f64().unwrap() - 1.0).abs() < 0.1);
    assert!(fit["iterations"].as_u64().unwrap() > 0);
    assert!(fit["model_evaluations"].as_u64().unwrap() > 0);
    assert_eq!(r["sigma"]["source"], "file");
    // The out-dir files: the fitted trajectory on the 1-s grid, one residual a point.
    let fit_csv = std::fs::read_to_string(out_dir.join("fit.csv")).unwrap();
    assert!(fit_csv.starts_with("t_s,v_km_s,gamma_rad,psi_deg,alt_km"));
    assert_eq!(fit_csv.lines().count(), 1 + 1653);
    let res_csv = std::fs::read_to_string(out_dir.join("residuals.csv")).unwrap();
    assert!(res_csv.starts_with("t_s,north_km,east_km,up_km,north_norm,east_norm,up_norm"));
    assert_eq!(res_csv.lines().count(), 1 + 1653);
    assert_eq!(json(&out_dir.join("report.json")), r);
}

#[test]
fn fit_subcommand_and_implicit_fit_agree() {
    let dir = tempfile::tempdir().unwrap();
    let track = root().join("fixtures/thesis-constant-1hz.csv");
    let a = dir.path().join("a.json");
    let b = dir.path().join("b.json");
    let oa = run_in(
        dir.path(),
        &[
            "fit",
            track.to_str().unwrap(),
            "--json",
            a.to_str().unwrap(),
        ],
    );
    let ob = run_in(
        dir.path(),
        &[track.to_str().unwrap(), "--json", b.to_str().unwrap()],
    );
    assert!(oa.status.success() && ob.status.success());
    assert_eq!(
        std::fs::read(&a).unwrap(),
        std::fs::read(&b).unwrap(),
        "same input, same output"
    );
    let r = json(&a);
    assert_eq!(r["maneuvers"].as_array().unwrap().len(), 0);
    assert!(
        r["detection"]["final_scan"]["p_false_alarm"]
            .as_f64()
            .unwrap()
            >= 1e-3
    );
}

#[test]
fn fit_that_does_not_converge_still_writes_its_report_and_exits_3() {
    let dir = tempfile::tempdir().unwrap();
    let report = dir.path().join("r.json");
    let out = dir.path().join("out");
    let track = root().join("fixtures/thesis-marv-1hz.csv");
    let o = run_in(
        dir.path(),
        &[
            track.to_str().unwrap(),
            "--max-iterations",
            "1",
            "--json",
            report.to_str().unwrap(),
            "--out-dir",
            out.to_str().unwrap(),
        ],
    );
    assert_eq!(
        o.status.code(),
        Some(3),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert_eq!(json(&report)["converged"], false);
    assert!(String::from_utf8_lossy(&o.stdout).contains("DID NOT CONVERGE"));
    // Every output is written, flagged: the out-dir's files, figures and log.
    assert_eq!(json(&out.join("report.json"))["converged"], false);
    for f in [
        "fit.csv",
        "residuals.csv",
        "run.mcap",
        "plots/fit-residuals.png",
    ] {
        let len = std::fs::metadata(out.join(f)).map(|m| m.len()).unwrap_or(0);
        assert!(len > 0, "{f} missing or empty");
    }
}

const GOOD_HEAD: &str = "t_s,lat_deg,lon_deg,alt_km\n";

/// (file text, line the message must name, words it must contain)
fn bad_tracks() -> Vec<(String, Option<usize>, &'static str)> {
    let rows: String = (0..30)
        .map(|i| {
            format!(
                "{i},25.0,{},{}\n",
                -140.0 + 0.06 * i as f64,
                122.0 - 0.07 * i as f64
            )
        })
        .collect();
    let mut lines: Vec<String> = rows.lines().map(String::from).collect();
    let repeated = lines[9].clone();
    let with = |n: usize, text: &str| {
        let mut l = lines.clone();
        l[n] = text.to_string();
        format!("{GOOD_HEAD}{}\n", l.join("\n"))
    };
    let out = vec![
        (
            with(10, "8,25.0,-139.4,121.3"),
            Some(12),
            "must not decrease",
        ),
        (with(10, &repeated), Some(12), "a repeated row"),
        (with(5, "5,25.0,abc,121.6"), Some(7), "lon_deg"),
        (with(7, "7,25.0,-139.58,NaN"), Some(9), "not finite"),
        (with(3, "3,25.0,-139.82"), Some(5), "alt_km"),
        (
            "t_s,lat_deg,alt_km\n0,25,122\n".to_string(),
            Some(1),
            "lon_deg",
        ),
        (
            format!("{GOOD_HEAD}0,25,-140,122\n1,25,-139.9,121.9\n2,25,-139.8,121.8\n"),
            None,
            "free parameters",
        ),
        (String::new(), None, "empty"),
    ];
    lines.truncate(30);
    out
}

#[test]
fn bad_tracks_exit_2_with_file_and_line_and_write_nothing() {
    for (i, (text, line, words)) in bad_tracks().into_iter().enumerate() {
        let dir = tempfile::tempdir().unwrap();
        let track = dir.path().join(format!("bad-{i}.csv"));
        std::fs::write(&track, text).unwrap();
        let report = dir.path().join("r.json");
        let o = run_in(
            dir.path(),
            &[
                track.to_str().unwrap(),
                "--json",
                report.to_str().unwrap(),
                "--out-dir",
                "out",
            ],
        );
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "case {i}: {err}");
        let loc = match line {
            Some(l) => format!("bad-{i}.csv:{l}:"),
            None => format!("bad-{i}.csv:"),
        };
        assert!(err.contains(&loc), "case {i}: no {loc} in {err}");
        assert!(err.contains(words), "case {i}: no '{words}' in {err}");
        assert!(!err.contains("panicked"), "case {i}: {err}");
        assert!(
            !report.exists() && !dir.path().join("out").exists(),
            "case {i} wrote output"
        );
    }
}

#[test]
fn bad_options_exit_2() {
    let track = root().join("fixtures/thesis-constant-1hz.csv");
    for args in [
        vec!["--sigma-km", "0"],
        vec!["--false-alarm", "1.5"],
        vec!["--mass-per-area", "-3"],
        vec!["--fix", "colour=3"],
        vec!["--fix", "cd=-1"],
        vec!["--fix", "v_km_s=abc"],
        vec!["--switch", "400", "--switch", "400"],
        vec!["--switch", "5000"],
        vec!["--switch", "-5"],
    ] {
        let mut all = vec![track.to_str().unwrap()];
        all.extend(args.iter());
        let o = run_in(&root(), &all);
        assert_eq!(
            o.status.code(),
            Some(2),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    }
}
