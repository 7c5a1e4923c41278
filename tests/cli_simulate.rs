//! The `simulate` command through the real binary (issue 2).

mod common;

use std::path::{Path, PathBuf};
use std::process::Output;

use common::bin;

fn scenario(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("data/scenarios/{name}.toml"))
}

fn run(args: &[&std::ffi::OsStr]) -> Output {
    bin().args(args).output().expect("binary runs")
}

fn rows(csv_text: &str) -> (Vec<String>, Vec<Vec<f64>>) {
    let mut lines = csv_text.lines();
    let header = lines.next().unwrap().split(',').map(String::from).collect();
    let data = lines
        .map(|l| l.split(',').map(|v| v.parse::<f64>().unwrap()).collect())
        .collect();
    (header, data)
}

#[test]
fn simulate_writes_the_spec_columns_on_a_one_second_grid() {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("marv.csv");
    let o = run(&[
        "simulate".as_ref(),
        scenario("thesis-marv").as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
    ]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let stderr = String::from_utf8_lossy(&o.stderr);
    for word in [
        "flight time",
        "range",
        "dynamic pressure",
        "load factor",
        "heating rate",
    ] {
        assert!(stderr.contains(word), "summary lacks {word}: {stderr}");
    }
    let text = std::fs::read_to_string(&out).unwrap();
    let (header, data) = rows(&text);
    let spec =
        "t_s,v_km_s,gamma_rad,psi_deg,alt_km,s_km,n_km,e_km,lat_deg,lon_deg,q_pa,load_g,cl,cd";
    assert!(header.join(",").starts_with(spec), "{header:?}");
    let t_end = data.last().unwrap()[0];
    assert_eq!(
        data.len(),
        t_end.floor() as usize + 2,
        "one row a second plus the end"
    );
    for (i, row) in data.iter().take(data.len() - 1).enumerate() {
        assert_eq!(row[0], i as f64);
    }
    assert!(
        data.last().unwrap()[4].abs() < 1e-9,
        "last row at the ground"
    );
    // Segment coefficients switch at 400 s (the row at 400 carries the new segment).
    assert_eq!((data[399][12], data[399][13]), (0.8, 1.3));
    assert_eq!((data[400][12], data[400][13]), (0.336, 0.244));
    // stdout output is the same file.
    let o2 = run(&["simulate".as_ref(), scenario("thesis-marv").as_os_str()]);
    assert!(o2.status.success());
    assert_eq!(String::from_utf8(o2.stdout).unwrap(), text);
    // --step changes the grid.
    let o3 = run(&[
        "simulate".as_ref(),
        scenario("thesis-constant").as_os_str(),
        "--step".as_ref(),
        "10".as_ref(),
    ]);
    let (_, d3) = rows(&String::from_utf8(o3.stdout).unwrap());
    assert_eq!(d3[1][0], 10.0);
    assert_eq!(d3.len(), 143); // 0..1410 by 10, then 1412.26
}

#[test]
fn values_round_trip_in_full_precision() {
    let o = run(&["simulate".as_ref(), scenario("thesis-constant").as_os_str()]);
    let text = String::from_utf8(o.stdout).unwrap();
    for field in text.lines().nth(500).unwrap().split(',') {
        let x: f64 = field.parse().unwrap();
        // Shortest round-trip: printing the parsed value gives the same text back.
        assert_eq!(ryu::Buffer::new().format(x), field);
    }
}

/// Each bad scenario: an edit of thesis-marv, and what the message must name.
const BAD: &[(&str, &str, &str)] = &[
    ("[vehicle]", "[vehicle]\ncolour = \"red\"", "colour"),
    ("mass_kg = 4536.0", "mass_kg = -4536.0", "vehicle.mass_kg"),
    ("mass_kg = 4536.0", "mass_kg = 0", "vehicle.mass_kg"),
    ("area_m2 = 18.73", "area_m2 = nan", "vehicle.area_m2"),
    ("v_km_s = 7.6", "v_km_s = 0.0", "initial.v_km_s"),
    ("v_km_s = 7.6", "v_km_s = -7.6", "initial.v_km_s"),
    (
        "[vehicle]",
        "[integrator]\nrel_tol = 0.0\n[vehicle]",
        "integrator.rel_tol",
    ),
    (
        "[vehicle]",
        "[integrator]\nabs_tol = -1e-10\n[vehicle]",
        "integrator.abs_tol",
    ),
    ("start_s = 800.0", "start_s = 300.0", "segments[2].start_s"),
    ("start_s = 1200.0", "start_s = 800.0", "segments[3].start_s"),
    (
        "start_s = 1200.0",
        "start_s = 5000.0",
        "segments[3].start_s",
    ),
    (
        "[initial]",
        "end_t_s = 1000.0\n[initial]",
        "segments[3].start_s",
    ),
    (
        "heading_rate = \"correct\"",
        "heading_rate = \"backwards\"",
        "heading_rate",
    ),
    ("cd = 0.244", "cd = -0.244", "segments[1].cd"),
    ("cl = 0.336\n", "", "cl"),
    ("psi_deg = 57.0", "psi_deg = 57.0\npsi_rad = 1.0", "psi"),
    ("lat_deg = 25.0", "lat_deg = 95.0", "initial.lat"),
    (
        "[vehicle]",
        "[output]\nstep_s = 0\n[vehicle]",
        "output.step_s",
    ),
    ("v_km_s = 7.6", "v_km_s = \"fast\"", "v_km_s"),
];

#[test]
fn bad_scenarios_exit_2_naming_file_and_key_and_leave_no_output() {
    let base = std::fs::read_to_string(scenario("thesis-marv")).unwrap();
    for (i, (from, to, key)) in BAD.iter().enumerate() {
        assert!(
            base.contains(from),
            "case {i}: {from:?} not in the base scenario"
        );
        let dir = tempfile::tempdir().unwrap();
        let path = dir.path().join(format!("bad-{i}.toml"));
        std::fs::write(&path, base.replacen(from, to, 1)).unwrap();
        let out = dir.path().join("out.csv");
        let o = run(&[
            "simulate".as_ref(),
            path.as_os_str(),
            "--out".as_ref(),
            out.as_os_str(),
        ]);
        let stderr = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "case {i} ({key}): {stderr}");
        assert!(
            stderr.contains(&format!("bad-{i}.toml:")),
            "case {i}: no file in {stderr}"
        );
        assert!(stderr.contains(key), "case {i}: no key {key} in {stderr}");
        assert!(!stderr.contains("panicked"), "case {i}: {stderr}");
        let left: Vec<_> = std::fs::read_dir(dir.path())
            .unwrap()
            .map(|e| e.unwrap().file_name())
            .filter(|n| n != path.file_name().unwrap())
            .collect();
        assert!(left.is_empty(), "case {i}: left behind {left:?}");
    }
}

#[test]
fn missing_scenario_file_and_bad_step_exit_2() {
    let o = run(&["simulate".as_ref(), "no-such-file.toml".as_ref()]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("no-such-file.toml"));
    let o = run(&[
        "simulate".as_ref(),
        scenario("thesis-marv").as_os_str(),
        "--step".as_ref(),
        "-1".as_ref(),
    ]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--step"));
}

#[test]
fn a_flight_over_a_pole_is_refused_with_a_clear_message() {
    let base = std::fs::read_to_string(scenario("thesis-constant")).unwrap();
    let text = base
        .replacen("psi_deg = 57.0", "psi_deg = 0.0", 1)
        .replacen("lat_deg = 25.0", "lat_deg = 80.0", 1)
        .replacen("heading_rate = \"thesis\"", "", 1);
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("polar.toml");
    std::fs::write(&path, text).unwrap();
    let out = dir.path().join("out.csv");
    let o = run(&[
        "simulate".as_ref(),
        path.as_os_str(),
        "--out".as_ref(),
        out.as_os_str(),
    ]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(err.contains("pole"), "{err}");
    assert!(!out.exists());
}
