//! Run logs (issue 4): the fit's MCAP read back with the mcap crate, MCAP tracks as
//! input, damaged logs, and the replay into Rerun read back with its dataframe query
//! engine. No network.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use sha2::{Digest, Sha256};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn bin(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_reentry-fit"))
        .current_dir(dir)
        .args(args)
        .output()
        .unwrap()
}

/// Fits the marv fixture with an out-dir; returns the run log's path.
fn fitted_log(dir: &Path) -> PathBuf {
    let track = root().join("fixtures/thesis-marv-1hz.csv");
    let o = bin(dir, &[track.to_str().unwrap(), "--out-dir", "out"]);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    dir.join("out/run.mcap")
}

#[test]
fn fit_log_has_the_channels_schemas_counts_metadata_and_attachments() {
    let dir = tempfile::tempdir().unwrap();
    let path = fitted_log(dir.path());
    let buf = std::fs::read(&path).unwrap();
    let summary = mcap::Summary::read(&buf)
        .unwrap()
        .expect("a summary section");
    let stats = summary.stats.as_ref().expect("statistics");
    assert!(!summary.chunk_indexes.is_empty(), "chunk indexes");
    let count = |topic: &str, schema: &str| -> u64 {
        let (id, ch) = summary
            .channels
            .iter()
            .find(|(_, c)| c.topic == topic)
            .unwrap_or_else(|| panic!("no channel {topic}"));
        assert_eq!(ch.schema.as_ref().unwrap().name, schema, "{topic}");
        assert_eq!(ch.schema.as_ref().unwrap().encoding, "jsonschema");
        assert_eq!(ch.message_encoding, "json");
        stats.channel_message_counts.get(id).copied().unwrap_or(0)
    };
    let points = 1653; // the fixture's track: 0 .. 1652 s every second
    assert_eq!(count("/track/observed", "foxglove.LocationFix"), points);
    let grid = std::fs::read_to_string(dir.path().join("out/fit.csv"))
        .unwrap()
        .lines()
        .count() as u64
        - 1;
    assert_eq!(count("/fit/trajectory", "foxglove.LocationFix"), grid);
    assert_eq!(count("/fit/state", "reentry.State"), grid);
    assert_eq!(count("/fit/residuals", "reentry.Residual"), points);
    assert_eq!(count("/maneuvers", "reentry.Maneuver"), 3);
    assert!(count("/log", "foxglove.Log") > 5);
    // A LocationFix carries the observation time and degrees/metres.
    let first = mcap::MessageStream::new(&buf)
        .unwrap()
        .map(|m| m.unwrap())
        .find(|m| m.channel.topic == "/track/observed")
        .unwrap();
    let v: serde_json::Value = serde_json::from_slice(&first.data).unwrap();
    assert_eq!(first.log_time, 0);
    assert!((v["altitude"].as_f64().unwrap() - 122_000.0).abs() < 500.0);
    // Metadata: version, command line, input and its hash, solver settings.
    let md = summary
        .metadata_indexes
        .iter()
        .map(|i| mcap::read::metadata(&buf, i).unwrap())
        .find(|m| m.name == "reentry.run")
        .expect("reentry.run metadata");
    let sha: String =
        Sha256::digest(std::fs::read(root().join("fixtures/thesis-marv-1hz.csv")).unwrap())
            .iter()
            .map(|b| format!("{b:02x}"))
            .collect();
    assert_eq!(md.metadata["input_sha256"], sha);
    assert_eq!(md.metadata["version"], env!("CARGO_PKG_VERSION"));
    assert!(md.metadata["command_line"].contains("--out-dir"));
    assert!(md.metadata.contains_key("solver") && md.metadata.contains_key("rel_tol"));
    // Attachments: the report and the solver iterations.
    let att = |name: &str| -> serde_json::Value {
        let i = summary
            .attachment_indexes
            .iter()
            .find(|a| a.name == name)
            .unwrap_or_else(|| panic!("no {name}"));
        serde_json::from_slice(&mcap::read::attachment(&buf, i).unwrap().data).unwrap()
    };
    assert_eq!(att("report.json")["converged"], true);
    let iters = att("solver_iterations.json");
    let iters = iters.as_array().unwrap();
    assert!(iters.len() > 10 && iters[0]["cost"].is_number() && iters[0]["drivers"].is_array());
}

#[test]
fn an_mcap_track_is_an_input_like_the_csv() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let o = bin(
        &root(),
        &[
            "synth",
            "data/scenarios/thesis-marv.toml",
            "--dt",
            "2",
            "--sigma-km",
            "0.1",
            "--seed",
            "4",
            "--heading-rate",
            "correct",
            "--out",
            d.join("t.csv").to_str().unwrap(),
            "--log",
            d.join("t.mcap").to_str().unwrap(),
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let from_csv = bin(d, &["t.csv", "--json", "a.json"]);
    let from_mcap = bin(d, &["t.mcap", "--json", "b.json"]);
    assert!(
        from_csv.status.success() && from_mcap.status.success(),
        "{}",
        String::from_utf8_lossy(&from_mcap.stderr)
    );
    let read = |f: &str| -> serde_json::Value {
        serde_json::from_str(&std::fs::read_to_string(d.join(f)).unwrap()).unwrap()
    };
    let (a, b) = (read("a.json"), read("b.json"));
    assert_eq!(
        b["sigma"]["source"], "file",
        "sigmas come from the covariance"
    );
    let ta: Vec<f64> = a["maneuvers"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["t_s"].as_f64().unwrap())
        .collect();
    let tb: Vec<f64> = b["maneuvers"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["t_s"].as_f64().unwrap())
        .collect();
    assert_eq!(ta.len(), 3);
    assert_eq!(ta.len(), tb.len());
    for (x, y) in ta.iter().zip(&tb) {
        assert!((x - y).abs() < 1e-3, "{x} vs {y}");
    }
}

#[test]
fn damaged_logs_exit_2_naming_the_byte_offset() {
    let dir = tempfile::tempdir().unwrap();
    let path = fitted_log(dir.path());
    let buf = std::fs::read(&path).unwrap();
    let truncated = dir.path().join("truncated.mcap");
    std::fs::write(&truncated, &buf[..buf.len() * 6 / 10]).unwrap();
    let o = bin(dir.path(), &["truncated.mcap"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("truncated.mcap") && err.contains("byte ") && err.contains("truncated"),
        "{err}"
    );
    // Garbage in the middle of the data section: a chunk whose CRC fails.
    let mut bad = buf.clone();
    let mid = buf.len() / 3;
    for b in &mut bad[mid..mid + 64] {
        *b ^= 0x5A;
    }
    let garbled = dir.path().join("garbled.mcap");
    std::fs::write(&garbled, &bad).unwrap();
    let o = bin(dir.path(), &["garbled.mcap"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    let offset: u64 = err
        .split("byte ")
        .nth(1)
        .and_then(|s| s.split(':').next())
        .and_then(|s| s.trim().parse().ok())
        .unwrap_or_else(|| panic!("no byte offset in {err}"));
    assert!(
        offset <= mid as u64,
        "damage reported at {offset}, garbage starts at {mid}"
    );
    assert!(!err.contains("panicked"));
}

fn rrd_rows(path: &Path, entity: &str) -> (Vec<String>, u64) {
    use rerun::dataframe::{
        ChunkStoreConfig, EntityPath, EntityPathFilter, QueryEngine, QueryExpression,
    };
    let engines = QueryEngine::from_rrd_filepath(&ChunkStoreConfig::DEFAULT, path).unwrap();
    let (_, engine) = engines
        .iter()
        .find(|(id, _)| id.is_recording())
        .expect("a recording store");
    let paths: Vec<String> = engine
        .iter_entity_paths_sorted(&EntityPathFilter::all())
        .map(|p| p.to_string())
        .collect();
    let query = QueryExpression {
        filtered_index: Some("flight_time".into()),
        view_contents: Some([(EntityPath::from(entity), None)].into_iter().collect()),
        ..Default::default()
    };
    let handle = engine.query(query);
    (paths, handle.num_rows())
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

/// `--predict-impact` end to end: the report's `impact`, the fifth figure, the
/// `/impact` message in the run log with its ellipse outlines, and the replay's
/// impact entities on the map.
#[test]
fn predicted_impact_reaches_the_report_plots_log_and_replay() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = root().join("data/scenarios/thesis-marv.toml");
    let o = bin(
        dir.path(),
        &[
            "synth",
            scenario.to_str().unwrap(),
            "--dt",
            "1",
            "--sigma-km",
            "0.05",
            "--seed",
            "4",
            "--t-end",
            "900",
            "--out",
            "t900.csv",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let o = bin(
        dir.path(),
        &[
            "fit",
            "t900.csv",
            "--heading-rate",
            "thesis",
            "--predict-impact",
            "--samples",
            "100",
            "--out-dir",
            "out",
        ],
    );
    let stdout = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        stdout.contains("impact (assuming no further maneuver)"),
        "{stdout}"
    );
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("out/report.json")).unwrap())
            .unwrap();
    let imp = &report["impact"];
    assert!(imp["assumption"]
        .as_str()
        .unwrap()
        .contains("no further maneuver"));
    assert_eq!(imp["samples"], 100);
    let t = imp["t_s"].as_f64().unwrap();
    assert!((1500.0..1800.0).contains(&t), "impact at {t}");
    let major = imp["linearized"]["ellipse_95"]["semi_major_km"]
        .as_f64()
        .unwrap();
    assert!(major > 0.0 && major < 50.0, "{major}");
    assert!(imp["monte_carlo"]["sigma_north_km"].as_f64().unwrap() > 0.0);
    let png = dir.path().join("out/plots/fit-impact.png");
    assert!(std::fs::metadata(&png).unwrap().len() > 10_000);
    // The log's /impact message.
    let buf = std::fs::read(dir.path().join("out/run.mcap")).unwrap();
    let msgs: Vec<_> = mcap::MessageStream::new(&buf)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == "/impact")
        .collect();
    assert_eq!(msgs.len(), 1);
    let v: serde_json::Value = serde_json::from_slice(&msgs[0].data).unwrap();
    assert_eq!(
        v["ellipse_95_linearized_outline"].as_array().unwrap().len(),
        72
    );
    assert!(v["ellipse_95_monte_carlo_outline"].is_array());
    // And the replay draws it.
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

/// A radar log whose `/track/radar` does not match its positions, or misses a field,
/// is refused with exit code 2, naming the channel, the message and the field.
#[test]
fn bad_radar_channels_are_refused_naming_the_message() {
    use reentry_fit::io::mcap_log::McapLog;
    use reentry_fit::runlog::{self, RADAR, RADAR_FIELDS};
    use reentry_fit::track::{Observation, Track};
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let points: Vec<Observation> = (0..3)
        .map(|i| Observation {
            t_s: i as f64,
            lat_rad: 0.4,
            lon_rad: -2.4,
            alt_km: 100.0 - i as f64,
            sigma_h_km: None,
            sigma_v_km: None,
            line: i + 1,
            radar: None,
        })
        .collect();
    let track = Track::new(d.join("t.csv"), points);
    let good = |i: usize| -> serde_json::Value {
        let mut m = serde_json::Map::new();
        for (f, v) in RADAR_FIELDS.iter().zip([
            25.0, -150.0, 0.0, 900.0, 45.0, 5.0, 0.0, 0.03, 0.02, 0.02, 0.001,
        ]) {
            m.insert((*f).into(), serde_json::json!(v + i as f64 * 1e-3));
        }
        serde_json::Value::Object(m)
    };
    let cases: [(&str, usize, Option<&str>, &str); 2] = [
        ("short.mcap", 2, None, "has 2 messages for the 3"),
        (
            "field.mcap",
            3,
            Some("range_km"),
            "message 1 (log time 1 s): field `range_km` missing",
        ),
    ];
    for (name, n, drop, expect) in cases {
        let path = d.join(name);
        let mut l = McapLog::create(&path).unwrap();
        runlog::declare(&mut l, "/truth", true, false).unwrap();
        runlog::log_track(&mut l, &track).unwrap();
        l.channel(RADAR, "reentry.RadarMeasurement", "{}").unwrap();
        for i in 0..n {
            let mut m = good(i);
            if i == 1 {
                if let Some(f) = drop {
                    m.as_object_mut().unwrap().remove(f);
                }
            }
            l.message(RADAR, i as f64, &m).unwrap();
        }
        l.finish().unwrap();
        let o = bin(d, &[name]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{name}: {err}");
        assert!(
            err.contains(name) && err.contains("/track/radar"),
            "{name}: {err}"
        );
        assert!(err.contains(expect), "{name}: {err}");
    }
}
