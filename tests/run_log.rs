//! Run logs (issues 4 and 11): the fit's MCAP read back with the mcap crate, every
//! message of real logs validated against the schema it carries (jsonschema), MCAP
//! tracks as input, damaged logs and bad messages (the replay into Rerun:
//! replay/tests/replay.rs). No network.

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use sha2::{Digest, Sha256};

#[path = "common/raw_log.rs"]
mod raw_log;
use raw_log::{previous_version_log, radar_log_messages, write_raw_log};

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
    // A fitted fix carries the velocity (east, north, up) in Foxglove's own field,
    // consistent with the state logged beside it.
    let at = |topic: &str| {
        mcap::MessageStream::new(&buf)
            .unwrap()
            .map(|m| m.unwrap())
            .find(|m| m.channel.topic == topic && m.log_time == 100_000_000_000)
            .unwrap()
    };
    use reentry_fit::messages::{decode, state, trajectory};
    let fix = decode(&trajectory("/fit"), 0, 0, &at("/fit/trajectory").data).unwrap();
    let s = decode(&state("/fit"), 0, 0, &at("/fit/state").data).unwrap();
    let vel = fix.velocity.expect("a velocity");
    let speed_m_s = (vel.x * vel.x + vel.y * vel.y + vel.z * vel.z).sqrt();
    assert!((speed_m_s - s.v_km_s * 1e3).abs() < 1e-6 * speed_m_s);
    assert!((vel.z / speed_m_s - s.gamma_rad.sin()).abs() < 1e-9);
    assert!((fix.heading.unwrap().to_degrees() - s.psi_deg).abs() < 1e-9);
    assert!((fix.altitude - s.alt_km * 1e3).abs() < 1e-6);
    assert!(v.get("velocity").is_none(), "observed fixes have none");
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
    // Garbage in the middle of the data section: inside the first chunk from a third
    // of the file on, so that its CRC fails (a message index, between chunks, has
    // none: the data section's CRC at its end would be the first to fail).
    let mut bad = buf.clone();
    let mid = chunk_body_after(&buf, buf.len() / 3);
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

/// An offset 64 bytes into the records of the first Chunk record (opcode 0x06)
/// that starts at or after `from`, walking the top-level records of an MCAP file
/// (8 magic bytes, then opcode u8, length u64 LE, body).
fn chunk_body_after(buf: &[u8], from: usize) -> usize {
    let mut pos = 8;
    while pos + 9 <= buf.len() {
        let len = u64::from_le_bytes(buf[pos + 1..pos + 9].try_into().unwrap()) as usize;
        // A chunk's body: start and end times, uncompressed size, CRC, then the
        // compression string and the records (well past 64 bytes in).
        if buf[pos] == 0x06 && pos >= from && len > 256 {
            return pos + 9 + 64;
        }
        pos += 9 + len;
    }
    panic!("no chunk after byte {from}");
}

/// Runs `exe ARGS`, again while the file is busy (ETXTBSY: another test thread's
/// fork can hold a just-written executable open for a moment).
fn run_fresh_executable(exe: &Path, args: &[&str]) -> Output {
    for _ in 0..50 {
        match Command::new(exe).args(args).output() {
            Err(e) if e.raw_os_error() == Some(26) => {
                std::thread::sleep(std::time::Duration::from_millis(20))
            }
            r => return r.unwrap(),
        }
    }
    panic!("{} stayed busy", exe.display());
}

/// A copy of the binary in `dir/bin/`, where no replay binary is beside it.
fn lone_binary(dir: &Path) -> PathBuf {
    let bin_dir = dir.join("bin");
    std::fs::create_dir(&bin_dir).unwrap();
    let exe = bin_dir.join("reentry-fit");
    std::fs::copy(env!("CARGO_BIN_EXE_reentry-fit"), &exe).unwrap();
    exe
}

/// The replay is a binary of its own (issue 22: the Rerun SDK is most of a cold
/// build). Without it beside the binary, `reentry-fit replay` says how to build it.
#[test]
fn replay_without_its_binary_says_how_to_build_it() {
    let dir = tempfile::tempdir().unwrap();
    let exe = lone_binary(dir.path());
    let o = run_fresh_executable(&exe, &["replay", "run.mcap"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(1), "{err}");
    assert!(
        err.contains("cargo build --release -p reentry-fit-replay"),
        "{err}"
    );
}

/// With the replay binary beside it, `reentry-fit replay ARGS` runs it with ARGS
/// as given (options too) and exits with its code.
#[test]
fn replay_runs_the_binary_beside_it_with_the_arguments_and_its_exit_code() {
    use std::os::unix::fs::PermissionsExt;
    let dir = tempfile::tempdir().unwrap();
    let exe = lone_binary(dir.path());
    let fake = dir.path().join("bin/reentry-fit-replay");
    std::fs::write(&fake, "#!/bin/sh\necho \"replay got: $*\"\nexit 7\n").unwrap();
    std::fs::set_permissions(&fake, std::fs::Permissions::from_mode(0o755)).unwrap();
    let o = run_fresh_executable(&exe, &["replay", "a b.mcap", "--save", "x.rrd", "--help"]);
    assert_eq!(o.status.code(), Some(7));
    assert_eq!(
        String::from_utf8_lossy(&o.stdout),
        "replay got: a b.mcap --save x.rrd --help\n"
    );
}

/// `--predict-impact` end to end: the report's `impact`, the fifth figure, the
/// `/impact` message in the run log with its ellipse outlines (the replay's impact
/// entities: replay/tests/replay.rs).
#[test]
fn predicted_impact_reaches_the_report_plots_and_log() {
    let dir = tempfile::tempdir().unwrap();
    let scenario = root().join("data/scenarios/thesis-marv-as-published.toml");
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
    // One type per output: the logged impact is the report's, field for field (and
    // the outlines besides); each logged maneuver is the report's maneuver.
    let mut logged = v.as_object().unwrap().clone();
    logged.remove("ellipse_95_linearized_outline");
    logged.remove("ellipse_95_monte_carlo_outline");
    assert_eq!(&serde_json::Value::Object(logged), imp);
    let maneuvers: Vec<serde_json::Value> = mcap::MessageStream::new(&buf)
        .unwrap()
        .map(|m| m.unwrap())
        .filter(|m| m.channel.topic == "/maneuvers")
        .map(|m| serde_json::from_slice(&m.data).unwrap())
        .collect();
    assert!(!maneuvers.is_empty());
    assert_eq!(&serde_json::Value::Array(maneuvers), &report["maneuvers"]);
}

/// A radar log whose `/track/radar` does not match its positions, misses a field or
/// has a null where a number is required is refused with exit code 2, naming the
/// channel, the message, its log time and the field.
#[test]
fn bad_radar_channels_are_refused_naming_the_message_and_field() {
    use reentry_fit::messages::{foxglove::LocationFix, schema, RadarMeasurement};
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let channels = [
        (
            "/track/observed",
            "foxglove.LocationFix",
            schema::<LocationFix>().to_string(),
        ),
        (
            "/track/radar",
            "reentry.RadarMeasurement",
            schema::<RadarMeasurement>().to_string(),
        ),
    ];
    type Edit = fn(&mut Vec<(usize, f64, serde_json::Value)>);
    let cases: [(&str, Edit, &str); 5] = [
        ("good.mcap", |_| {}, ""),
        (
            "short.mcap",
            |m| {
                m.pop();
            },
            "has 2 messages for the 3",
        ),
        (
            "missing.mcap",
            |m| {
                m[3].2.as_object_mut().unwrap().remove("range_km");
            },
            "/track/radar message 1 (log time 1 s): missing field `range_km`",
        ),
        (
            "null.mcap",
            |m| {
                m[3].2["el_deg"] = serde_json::Value::Null;
            },
            "/track/radar message 1 (log time 1 s): field `el_deg`: invalid type: null",
        ),
        (
            "nullable-left-out.mcap",
            |m| {
                m[5].2
                    .as_object_mut()
                    .unwrap()
                    .remove("sigma_range_rate_km_s");
            },
            "/track/radar message 2 (log time 2 s): missing field `sigma_range_rate_km_s`",
        ),
    ];
    for (name, edit, expect) in cases {
        let mut msgs = radar_log_messages();
        edit(&mut msgs);
        write_raw_log(&d.join(name), &channels, &msgs);
        if expect.is_empty() {
            // The good log reads.
            let t = reentry_fit::io::mcap_track::read_track(&d.join(name)).unwrap();
            assert_eq!(t.points.len(), 3);
            let r = t.points[1].radar.unwrap();
            assert_eq!(r.range_km, 901.0);
            assert_eq!(r.range_rate_km_s, Some(0.1));
            assert!(r.sigma[3].is_infinite(), "a null sigma is unbounded");
            continue;
        }
        let o = bin(d, &[name]);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{name}: {err}");
        assert!(
            err.contains(name) && err.contains("/track/radar"),
            "{name}: {err}"
        );
        assert!(err.contains(expect), "{name}: {err}");
        assert!(!err.contains("panicked"), "{name}: {err}");
    }
}

/// The derived schema of every message type, by schema name.
fn derived_schemas() -> Vec<(&'static str, serde_json::Value)> {
    use reentry_fit::messages::{self as m, foxglove, schema, Message};
    fn one<M: Message>() -> (&'static str, serde_json::Value) {
        (M::SCHEMA_NAME, schema::<M>())
    }
    vec![
        one::<foxglove::LocationFix>(),
        one::<foxglove::Log>(),
        one::<m::State>(),
        one::<m::RadarMeasurement>(),
        one::<m::Residual>(),
        one::<reentry_fit::fit::report::ManeuverReport>(),
        one::<reentry_fit::runlog::ImpactMessage>(),
        one::<m::AirFactor>(),
        one::<m::AeroFactor>(),
        one::<m::Bank>(),
    ]
}

/// Validates every message of the MCAP log at `path` against the JSON schema its
/// channel carries; checks that schema is the one derived from the message type.
/// Returns the message count by topic.
fn validate_log(path: &Path) -> std::collections::BTreeMap<String, usize> {
    let buf = std::fs::read(path).unwrap();
    let summary = mcap::Summary::read(&buf).unwrap().expect("a summary");
    let derived = derived_schemas();
    let mut validators = std::collections::BTreeMap::new();
    for ch in summary.channels.values() {
        let s = ch.schema.as_ref().expect("every channel has a schema");
        assert_eq!(s.encoding, "jsonschema", "{}", ch.topic);
        assert_eq!(ch.message_encoding, "json", "{}", ch.topic);
        let carried: serde_json::Value = serde_json::from_slice(&s.data).unwrap();
        let (_, ours) = derived
            .iter()
            .find(|(name, _)| *name == s.name)
            .unwrap_or_else(|| panic!("{}: schema {} is no message type", ch.topic, s.name));
        assert_eq!(
            &carried, ours,
            "{}: the log carries the derived schema",
            ch.topic
        );
        assert_eq!(carried["title"], s.name.as_str());
        jsonschema::meta::validate(&carried)
            .unwrap_or_else(|e| panic!("{}: not a valid JSON Schema: {e}", s.name));
        validators.insert(
            ch.topic.clone(),
            jsonschema::validator_for(&carried).unwrap(),
        );
    }
    let mut counts = std::collections::BTreeMap::new();
    for (i, m) in mcap::MessageStream::new(&buf).unwrap().enumerate() {
        let m = m.unwrap();
        let v: serde_json::Value = serde_json::from_slice(&m.data).unwrap();
        if let Err(e) = validators[&m.channel.topic].validate(&v) {
            panic!(
                "{}: {} message {i} does not match its schema: {e} at {}: {v}",
                path.display(),
                m.channel.topic,
                e.instance_path()
            );
        }
        *counts.entry(m.channel.topic.clone()).or_insert(0) += 1;
    }
    counts
}

/// Every message of real logs (a fit with a predicted impact; a synthesized radar
/// track; the fit of that radar track; a simulation) matches the JSON schema its
/// channel carries, and every schema is the one derived from the message type.
#[test]
fn every_message_of_real_logs_matches_the_schema_it_carries() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let fixture = root().join("fixtures/thesis-marv-1hz.csv");
    let scenario = root().join("data/scenarios/thesis-marv.toml");
    let run = |args: &[&str]| {
        let o = bin(d, args);
        assert!(
            o.status.success(),
            "{args:?}: {}",
            String::from_utf8_lossy(&o.stderr)
        );
    };
    run(&[
        fixture.to_str().unwrap(),
        "--predict-impact",
        "--samples",
        "20",
        "--mach-correction",
        "on",
        "--log",
        "fit.mcap",
    ]);
    let mut args = vec![
        "synth",
        scenario.to_str().unwrap(),
        "--dt",
        "2",
        "--seed",
        "3",
        "--t-end",
        "700",
        "--sigma-range-rate-km-s",
        "0.001",
        "--out",
        "radar.csv",
        "--log",
        "radar.mcap",
    ];
    let sites = ["28,-134,0", "33,-127,0", "38,-120,0", "44,-112,0"];
    for s in &sites {
        args.extend(["--radar", s]);
    }
    run(&args);
    run(&["radar.mcap", "--log", "radar-fit.mcap"]);
    run(&[
        "simulate",
        scenario.to_str().unwrap(),
        "--out",
        "sim.csv",
        "--log",
        "sim.mcap",
    ]);
    let fit = validate_log(&d.join("fit.mcap"));
    for topic in [
        "/track/observed",
        "/fit/trajectory",
        "/fit/state",
        "/fit/residuals",
        "/maneuvers",
        "/impact",
        "/fit/atmosphere",
        "/fit/aerodynamics",
        "/log",
    ] {
        assert!(fit.get(topic).copied().unwrap_or(0) > 0, "{topic}: {fit:?}");
    }
    let radar = validate_log(&d.join("radar.mcap"));
    assert_eq!(radar["/track/radar"], radar["/track/observed"]);
    assert!(radar["/truth/state"] > 0);
    let radar_fit = validate_log(&d.join("radar-fit.mcap"));
    assert_eq!(radar_fit["/fit/residuals"], radar["/track/radar"]);
    // The radar fit's residuals are the measurements' own, range rate included.
    let buf = std::fs::read(d.join("radar-fit.mcap")).unwrap();
    let first = mcap::MessageStream::new(&buf)
        .unwrap()
        .map(|m| m.unwrap())
        .find(|m| m.channel.topic == "/fit/residuals")
        .unwrap();
    let r: reentry_fit::messages::Residual = serde_json::from_slice(&first.data).unwrap();
    assert!(r.range_norm.is_some() && r.range_rate_norm.is_some() && r.north_norm.is_none());
    let sim = validate_log(&d.join("sim.mcap"));
    assert!(sim["/sim/state"] > 0 && sim["/sim/trajectory"] == sim["/sim/state"]);
}

/// The schemas published as `foxglove.*` are Foxglove's (foxglove-sdk
/// `schemas/jsonschema/LocationFix.json`, `Log.json`): the same properties, types,
/// required fields and enum constants, nested types inline and titled as Foxglove
/// titles them, and nothing of ours.
#[test]
fn foxglove_schemas_are_exactly_foxglove_s() {
    use reentry_fit::messages::{foxglove, schema};
    use serde_json::{json, Value};
    fn keys(v: &Value) -> Vec<&str> {
        let mut k: Vec<&str> = v.as_object().unwrap().keys().map(String::as_str).collect();
        k.sort();
        k
    }
    fn sorted(v: &Value) -> Vec<&str> {
        let mut k: Vec<&str> = v
            .as_array()
            .unwrap()
            .iter()
            .map(|x| x.as_str().unwrap())
            .collect();
        k.sort();
        k
    }
    fn walk(v: &Value, f: &mut dyn FnMut(&serde_json::Map<String, Value>)) {
        match v {
            Value::Object(m) => {
                f(m);
                m.values().for_each(|x| walk(x, f));
            }
            Value::Array(a) => a.iter().for_each(|x| walk(x, f)),
            _ => {}
        }
    }
    let time = json!({"type": "object", "title": "time", "properties": {
        "sec": {"type": "integer", "minimum": 0},
        "nsec": {"type": "integer", "minimum": 0, "maximum": 999_999_999}}});
    let number = json!({"type": "number"});
    let without_descriptions = |v: &Value| -> Value {
        let mut v = v.clone();
        fn strip(v: &mut Value) {
            match v {
                Value::Object(m) => {
                    m.remove("description");
                    m.values_mut().for_each(strip);
                }
                Value::Array(a) => a.iter_mut().for_each(strip),
                _ => {}
            }
        }
        strip(&mut v);
        v
    };

    let fix = schema::<foxglove::LocationFix>();
    assert_eq!(fix["title"], "foxglove.LocationFix");
    assert_eq!(fix["type"], "object");
    assert_eq!(
        fix["description"],
        "A navigation satellite fix for any Global Navigation Satellite System"
    );
    let p = &fix["properties"];
    assert_eq!(
        keys(p),
        [
            "altitude",
            "color",
            "frame_id",
            "heading",
            "latitude",
            "longitude",
            "metadata",
            "position_covariance",
            "position_covariance_type",
            "timestamp",
            "velocity"
        ]
    );
    assert_eq!(
        sorted(&fix["required"]),
        [
            "altitude",
            "frame_id",
            "latitude",
            "longitude",
            "position_covariance",
            "position_covariance_type",
            "timestamp"
        ]
    );
    assert_eq!(without_descriptions(&p["timestamp"]), time);
    for f in ["latitude", "longitude", "altitude", "heading"] {
        assert_eq!(without_descriptions(&p[f]), number, "{f}");
    }
    assert_eq!(p["altitude"]["description"], "Altitude in meters");
    assert_eq!(
        without_descriptions(&p["frame_id"]),
        json!({"type": "string"})
    );
    assert_eq!(
        without_descriptions(&p["position_covariance"]),
        json!({"type": "array", "items": {"type": "number"}, "minItems": 9, "maxItems": 9})
    );
    assert_eq!(
        without_descriptions(&p["position_covariance_type"]),
        json!({"title": "foxglove.PositionCovarianceType", "oneOf": [
            {"title": "UNKNOWN", "const": 0}, {"title": "APPROXIMATED", "const": 1},
            {"title": "DIAGONAL_KNOWN", "const": 2}, {"title": "KNOWN", "const": 3}]})
    );
    let xyz = json!({"type": "number"});
    assert_eq!(
        without_descriptions(&p["velocity"]),
        json!({"title": "foxglove.Vector3", "type": "object",
               "properties": {"x": xyz, "y": xyz, "z": xyz}, "required": ["x", "y", "z"]})
    );
    assert_eq!(
        p["velocity"]["description"],
        "Velocity in local East-North-Up (ENU) frame in m/s"
    );
    assert_eq!(
        without_descriptions(&p["color"]),
        json!({"title": "foxglove.Color", "type": "object",
               "properties": {"r": xyz, "g": xyz, "b": xyz, "a": xyz},
               "required": ["r", "g", "b", "a"]})
    );
    let text = json!({"type": "string"});
    assert_eq!(
        without_descriptions(&p["metadata"]),
        json!({"type": "array", "items": {"title": "foxglove.KeyValuePair", "type": "object",
               "properties": {"key": text, "value": text}, "required": ["key", "value"]}})
    );

    let log = schema::<foxglove::Log>();
    assert_eq!(log["title"], "foxglove.Log");
    assert_eq!(log["description"], "A log message");
    let p = &log["properties"];
    assert_eq!(
        keys(p),
        ["file", "level", "line", "message", "name", "timestamp"]
    );
    assert_eq!(
        sorted(&log["required"]),
        ["file", "level", "line", "message", "name", "timestamp"]
    );
    assert_eq!(without_descriptions(&p["timestamp"]), time);
    assert_eq!(p["timestamp"]["description"], "Timestamp of log message");
    let consts: Vec<(String, u64)> = p["level"]["oneOf"]
        .as_array()
        .unwrap()
        .iter()
        .map(|c| {
            (
                c["title"].as_str().unwrap().to_string(),
                c["const"].as_u64().unwrap(),
            )
        })
        .collect();
    let names = ["UNKNOWN", "DEBUG", "INFO", "WARNING", "ERROR", "FATAL"];
    assert_eq!(consts.len(), 6);
    for (i, (name, c)) in consts.iter().enumerate() {
        assert_eq!((name.as_str(), *c), (names[i], i as u64));
    }
    assert_eq!(p["level"]["title"], "foxglove.LogLevel");
    assert_eq!(
        without_descriptions(&p["line"]),
        json!({"type": "integer", "minimum": 0})
    );
    for f in ["message", "name", "file"] {
        assert_eq!(without_descriptions(&p[f]), text, "{f}");
    }

    // Nothing of ours in either: no references, meta-schema, formats, defaults or
    // closed objects.
    for s in [&fix, &log] {
        walk(s, &mut |m| {
            for k in [
                "$ref",
                "$defs",
                "$schema",
                "format",
                "default",
                "additionalProperties",
            ] {
                assert!(!m.contains_key(k), "{k} in {}", s["title"]);
            }
        });
    }
}

/// A log of the previous version (hand-typed schemas; `velocity_enu_m_s` on the
/// trajectory's fixes; residuals with `edited` as 0/1 and only their track's axes;
/// an impact without the Monte-Carlo outline key) still reads as a track (its
/// replay: replay/tests/replay.rs).
#[test]
fn a_log_of_the_previous_version_still_reads() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("old.mcap");
    previous_version_log(&path);
    let t = reentry_fit::io::mcap_track::read_track(&path).unwrap();
    assert_eq!(t.points.len(), 3);
}

/// A message that would not read back (a NaN where a number is required: JSON has
/// no NaN and writes null) is refused when written, naming the channel and the
/// field, and no log file is left behind.
#[test]
fn a_message_that_would_not_read_back_is_refused_and_no_log_is_left() {
    use reentry_fit::io::mcap_log::McapLog;
    use reentry_fit::messages::{state, State};
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("nan.mcap");
    let mut log = McapLog::create(&path).unwrap();
    let s = State {
        t_s: 0.0,
        v_km_s: 7.0,
        gamma_rad: -0.1,
        psi_deg: 45.0,
        alt_km: 120.0,
        s_km: 0.0,
        n_km: 0.0,
        e_km: 0.0,
        lat_deg: 20.0,
        lon_deg: -150.0,
        q_pa: f64::NAN,
        load_g: 0.0,
        cl: 0.0,
        cd: 1.0,
        heat_w_m2: 0.0,
        mach: 20.0,
        bank_deg: 0.0,
    };
    let e = log.write(&state("/sim"), 0.0, &s).unwrap_err().to_string();
    assert!(e.contains("/sim/state") && e.contains("`q_pa`"), "{e}");
    drop(log);
    assert!(!path.exists());
    assert_eq!(
        std::fs::read_dir(dir.path()).unwrap().count(),
        0,
        "no temporary file left"
    );
}

/// A fit with the bank fitted logs it: `/fit/bank` one message a second with the
/// report's segment bank in force and its 95 % band (±1.96 sigma), every message
/// valid against its schema; `fit.csv` and `/fit/state` carry the bank flown; the
/// maneuvers' log lines name the bank and the kind.
#[test]
fn a_banked_fit_logs_its_bank() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let track = root().join("fixtures/bank/shuttle-like-1hz.csv");
    let o = bin(
        d,
        &[
            track.to_str().unwrap(),
            "--bank",
            "free",
            "--out-dir",
            "out",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let counts = validate_log(&d.join("out/run.mcap"));
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(d.join("out/report.json")).unwrap()).unwrap();
    let segments = report["segments"].as_array().unwrap();
    let bank_of = |t: f64| {
        let s = segments
            .iter()
            .rfind(|s| s["start_s"].as_f64().unwrap() <= t)
            .unwrap_or(&segments[0]);
        (
            s["bank_deg"].as_f64().unwrap(),
            s["sigma"]["bank_deg"].as_f64().unwrap(),
        )
    };
    let buf = std::fs::read(d.join("out/run.mcap")).unwrap();
    let mut banks = 0;
    let mut lines = Vec::new();
    for m in mcap::MessageStream::new(&buf).unwrap().map(|m| m.unwrap()) {
        match m.channel.topic.as_str() {
            "/fit/bank" => {
                let b: reentry_fit::messages::Bank = serde_json::from_slice(&m.data).unwrap();
                let (bank, sigma) = bank_of(b.t_s);
                assert_eq!(b.bank_deg, bank, "{b:?}");
                let lo = b.bank_lo_95_deg.unwrap();
                let hi = b.bank_hi_95_deg.unwrap();
                assert!(
                    (hi - lo - 2.0 * 1.96 * sigma).abs() < 1e-9
                        && (lo + hi - 2.0 * bank).abs() < 1e-9
                );
                banks += 1;
            }
            "/fit/state" => {
                let s: reentry_fit::messages::State = serde_json::from_slice(&m.data).unwrap();
                // A switch's own instant flies the new segment's bank.
                assert_eq!(s.bank_deg, bank_of(s.t_s).0, "{s:?}");
            }
            "/log" => {
                let l: reentry_fit::messages::foxglove::Log =
                    serde_json::from_slice(&m.data).unwrap();
                if l.message.starts_with("maneuver at") {
                    lines.push(l.message);
                }
            }
            _ => {}
        }
    }
    assert_eq!(banks, counts["/fit/bank"]);
    assert!(
        banks + 1 >= counts["/fit/state"] && banks <= counts["/fit/state"],
        "{counts:?}"
    );
    assert_eq!(lines.len(), 3, "{lines:?}");
    for l in &lines {
        assert!(l.contains("bank") && l.contains("roll reversal"), "{l}");
    }
    let csv = std::fs::read_to_string(d.join("out/fit.csv")).unwrap();
    assert!(csv.lines().next().unwrap().ends_with(",mach,bank_deg"));
}
