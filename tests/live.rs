//! `reentry-fit watch` (issue 27): a track followed as it arrives. The marv
//! fixture's three maneuvers each alerted after it happened, the final report the
//! batch fit's to the last digit; quiet tracks flown by independent code through
//! NRLMSIS air without a false alert; a file that grows while it is watched, cut in
//! the middle of a line; standard input; a bad line refused at once.

mod common;

use std::io::Write;
use std::process::Stdio;
use std::time::Duration;

use common::cartesian::{noisy_track, CartesianVehicle};
use common::{bin, json, root};
use rayon::prelude::*;
use reentry_fit::analysis::Analysis;
use reentry_fit::live::feed::Feed;
use reentry_fit::live::{follow, AlertEvent, LiveOptions, Message, Watch};

/// The NRLMSIS profile the independent flights fly through.
const MSIS: &str = "msis2-2025-04-15-lat+30-lon-150-f130-ap12";

/// The JSON lines of a `watch` run's standard output.
fn lines(stdout: &[u8]) -> Vec<serde_json::Value> {
    String::from_utf8_lossy(stdout)
        .lines()
        .map(|l| serde_json::from_str(l).unwrap_or_else(|e| panic!("{e}: {l}")))
        .collect()
}

fn of_kind<'a>(v: &'a [serde_json::Value], kind: &str) -> Vec<&'a serde_json::Value> {
    v.iter().filter(|m| m["kind"] == kind).collect()
}

#[test]
fn the_marv_fixture_alerts_each_maneuver_after_it_and_ends_with_the_batch_report() {
    let dir = tempfile::tempdir().unwrap();
    let track = root().join("fixtures/thesis-marv-1hz.csv");
    let watched = bin()
        .args(["watch", track.to_str().unwrap(), "--update-every", "10"])
        .output()
        .unwrap();
    assert_eq!(
        watched.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&watched.stderr)
    );
    let out = lines(&watched.stdout);
    let batch = dir.path().join("batch.json");
    let fitted = bin()
        .args([
            "fit",
            track.to_str().unwrap(),
            "--json",
            batch.to_str().unwrap(),
        ])
        .output()
        .unwrap();
    assert_eq!(fitted.status.code(), Some(0));
    let finals = of_kind(&out, "final");
    assert_eq!(finals.len(), 1);
    assert_eq!(out.last().unwrap()["kind"], "final");
    assert_eq!(
        finals[0]["report"],
        json(&batch),
        "the final report is the batch fit's"
    );

    let alerts = of_kind(&out, "alert");
    let declared: Vec<_> = alerts.iter().filter(|a| a["event"] == "declared").collect();
    assert!(
        alerts.iter().all(|a| a["event"] != "withdrawn"),
        "{alerts:#?}"
    );
    assert_eq!(declared.len(), 3, "{alerts:#?}");
    for (a, truth) in declared.iter().zip([400.0, 800.0, 1200.0]) {
        let t = a["maneuver"]["t_s"].as_f64().unwrap();
        let seen = a["data_time_s"].as_f64().unwrap();
        assert!((t - truth).abs() < 3.0, "{a}");
        assert!(seen > truth, "an alert before the maneuver: {a}");
        // docs/live.md's table: 400 s is seen late (its L/D change is not yet told
        // from the air below, and its drag step passes the drag-step test 39 s
        // after it), the others within 30 s of data.
        let most = if truth == 400.0 { 45.0 } else { 30.0 };
        assert!(
            seen - truth <= most,
            "{truth}: alerted {} s after",
            seen - truth
        );
    }
    // Each update: the look's false alarm below the total, the state at its last point.
    let updates = of_kind(&out, "update");
    assert!(updates.len() > 150, "{}", updates.len());
    let spent: f64 = updates
        .iter()
        .map(|u| u["look_false_alarm"].as_f64().unwrap())
        .sum();
    assert!(spent < 1e-3 && spent > 0.5e-3, "{spent}");
    for u in &updates {
        assert_eq!(u["state"]["t_s"], u["data_time_s"], "{u}");
        assert!(u["state"]["sigma"]["alt_km"].as_f64().unwrap() > 0.0, "{u}");
    }
}

/// The thesis-constant vehicle flown by the Cartesian code through NRLMSIS air,
/// with CL steps `(t_s, relative)`.
fn flight(steps: &[(f64, f64)]) -> Vec<[f64; 4]> {
    let mut v = CartesianVehicle::thesis_constant();
    for &(t, rel) in steps {
        v.cl_steps.push((t, v.cl * (1.0 + rel)));
    }
    v = v.in_air_table(&root().join(format!("data/atmospheres/{MSIS}.csv")));
    v.fly(122.0, 7.6, -0.01, 57.0, 25.0, -140.0, 0.05, 1.0, 1e9)
}

/// The messages of a watch of `truth` with noise `seed`, replayed as fast as the
/// looks go, a look every `every_s`.
fn watch(truth: &[[f64; 4]], seed: u64, every_s: f64) -> Vec<Message> {
    watch_with(Analysis::default(), truth, seed, every_s)
}

/// [`watch`] with the analysis `analysis`.
fn watch_with(analysis: Analysis, truth: &[[f64; 4]], seed: u64, every_s: f64) -> Vec<Message> {
    watch_track(analysis, noisy_track(truth, 0.05, seed, 6378.0), every_s)
}

/// The NRLMSIS profile's time: a track dated by it is fitted over the
/// climatology by default (`--atmosphere auto`).
const MSIS_UTC: &str = "2025-04-15T09:00:00Z";

/// `truth`'s track with `seed`, dated at the profile's time.
fn dated(truth: &[[f64; 4]], seed: u64) -> reentry_fit::track::Track {
    reentry_fit::track::Track {
        epoch_utc: Some(MSIS_UTC.into()),
        ..noisy_track(truth, 0.05, seed, 6378.0)
    }
}

/// The messages of watching `track` with `analysis`, a look every `every_s`.
fn watch_track(analysis: Analysis, track: reentry_fit::track::Track, every_s: f64) -> Vec<Message> {
    let options = LiveOptions {
        update_every_s: every_s,
        ..LiveOptions::default()
    };
    let mut w = Watch::new(analysis, options).unwrap();
    let mut feed = Feed::replay(track, 0.0).unwrap();
    let mut out = Vec::new();
    follow(&mut w, &mut feed, None, |m| {
        out.push(m.clone());
        Ok(())
    })
    .unwrap();
    out
}

fn alerts(m: &[Message]) -> Vec<&reentry_fit::live::Alert> {
    m.iter()
        .filter_map(|m| match m {
            Message::Alert(a) => Some(a.as_ref()),
            _ => None,
        })
        .collect()
}

/// The seeds among `seeds` whose quiet track (the Cartesian vehicle through
/// NRLMSIS air, a look every 30 s; `dated`: at the profile's time, so fitted
/// over the climatology by default) raised an alert, with their alerts' count.
fn false_alerts(seeds: std::ops::RangeInclusive<u64>, dated_tracks: bool) -> Vec<(u64, usize)> {
    let truth = flight(&[]);
    seeds
        .into_par_iter()
        .map(|seed| {
            let track = if dated_tracks {
                dated(&truth, seed)
            } else {
                noisy_track(&truth, 0.05, seed, 6378.0)
            };
            (
                seed,
                alerts(&watch_track(Analysis::default(), track, 30.0)).len(),
            )
        })
        .filter(|&(_, n)| n > 0)
        .collect()
}

#[test]
fn quiet_vehicles_through_real_air_raise_no_alert() {
    // Twelve seeds here, six undated and six dated (docs/live.md: the 100 of
    // `quiet_tracks_at_scale` and `dated_quiet_tracks_at_scale`).
    let found = false_alerts(1..=6, false);
    assert!(found.is_empty(), "undated: {found:?}");
    let found = false_alerts(7..=12, true);
    assert!(found.is_empty(), "dated: {found:?}");
}

/// The false-alarm claim over the climatology, the default for a dated track:
/// at most one false alert in 100 dated quiet tracks at P = 1e-3.
#[test]
#[ignore = "a measurement (100 watches): cargo test --release --test live -- --ignored"]
fn dated_quiet_tracks_at_scale() {
    let found = false_alerts(1..=100, true);
    eprintln!("dated quiet tracks with a false alert: {found:?}");
    assert!(found.len() <= 1, "{found:?}");
}

/// The false-alarm claim of docs/live.md: at most one false alert in 100 quiet
/// tracks at P = 1e-3 (a look every 30 s). About 3 minutes on two cores.
#[test]
#[ignore = "a measurement (100 watches): cargo test --release --test live -- --ignored"]
fn quiet_tracks_at_scale() {
    let found = false_alerts(1..=100, false);
    eprintln!("quiet tracks with a false alert: {found:?}");
    assert!(found.len() <= 1, "{found:?}");
}

#[test]
fn a_maneuver_late_in_the_flight_is_alerted_once_within_60_s_of_data() {
    // A 5 % CL step at 1000 s (h about 45 km), independent truth through NRLMSIS air.
    let truth = flight(&[(1000.0, 0.05)]);
    let m = watch(&truth, 3, 5.0);
    let a = alerts(&m);
    let declared: Vec<_> = a
        .iter()
        .filter(|a| a.event == AlertEvent::Declared)
        .collect();
    assert_eq!(declared.len(), 1, "{a:#?}");
    let d = declared[0];
    assert!((d.maneuver.t_s - 1000.0).abs() < 10.0, "{d:#?}");
    // docs/live.md: 54 s (the density correction again, issue 24).
    assert!(
        d.data_time_s > 1000.0 && d.data_time_s - 1000.0 <= 60.0,
        "{d:#?}"
    );
    let Some(Message::Final(f)) = m.last() else {
        panic!("no final")
    };
    assert_eq!(f.report.maneuvers.len(), 1);
}

/// The thesis-marv schedule (CL, CD: 0.8, 1.3; 0.336, 0.244 from 400 s; 0.655,
/// 0.892 from 800 s; 0.8, 1.3 from 1200 s) flown by the Cartesian code through
/// NRLMSIS air.
fn marv_in_real_air() -> Vec<[f64; 4]> {
    let mut v = CartesianVehicle::thesis_constant();
    v.cl_steps = vec![(400.0, 0.336), (800.0, 0.655), (1200.0, 0.8)];
    v.cd_steps = vec![(400.0, 0.244), (800.0, 0.892), (1200.0, 1.3)];
    v = v.in_air_table(&root().join(format!("data/atmospheres/{MSIS}.csv")));
    v.fly(122.0, 7.6, -0.01, 57.0, 25.0, -140.0, 0.05, 1.0, 1e9)
}

#[test]
fn the_marv_scenario_through_real_air_is_alerted_as_docs_live_states() {
    // Independent truth through NRLMSIS air, 1 Hz, 0.05 km, a look every 5 s:
    // docs/live.md's numbers (data time from the maneuver to its alert).
    assert_alerted_within(&watch(&marv_in_real_air(), 1, 5.0), [40.0, 30.0, 30.0]);
}

/// The same track dated at the profile's time, so fitted over the climatology
/// along the track by default (`--atmosphere auto`, docs/live.md): the 400-s
/// maneuver as soon as over the exponential air (sooner before the drag-step test
/// counted L/D and drag together).
#[test]
fn the_marv_scenario_over_the_climatology_is_alerted_as_docs_live_states() {
    let m = watch_track(Analysis::default(), dated(&marv_in_real_air(), 1), 5.0);
    assert_alerted_within(&m, [CLIMATOLOGY_400_S, 30.0, 30.0]);
}

/// The 400-s alert's data time over the climatology that docs/live.md states
/// (39 s, as over the exponential air since the drag-step test counts L/D and
/// drag together; 44 s over the exponential before).
const CLIMATOLOGY_400_S: f64 = 40.0;

/// Exactly three maneuvers declared, none withdrawn, each within 10 s of its
/// truth (400, 800, 1200 s) and alerted at most `most` s of data after it.
fn assert_alerted_within(m: &[Message], most: [f64; 3]) {
    let a = alerts(m);
    assert!(a.iter().all(|a| a.event != AlertEvent::Withdrawn), "{a:#?}");
    let declared: Vec<_> = a
        .iter()
        .filter(|a| a.event == AlertEvent::Declared)
        .collect();
    assert_eq!(declared.len(), 3, "{a:#?}");
    for (d, (truth, most)) in declared
        .iter()
        .zip([400.0, 800.0, 1200.0].into_iter().zip(most))
    {
        eprintln!(
            "maneuver at {truth} s: alerted at {} s ({:+.1} s of data), its time {:+.2} s",
            d.data_time_s,
            d.data_time_s - truth,
            d.maneuver.t_s - truth
        );
        assert!((d.maneuver.t_s - truth).abs() < 10.0, "{d:#?}");
        assert!(
            d.data_time_s > truth && d.data_time_s - truth <= most,
            "{d:#?}"
        );
    }
}

/// Writes `text` to `file` and flushes it.
fn append(file: &mut std::fs::File, text: &str) {
    file.write_all(text.as_bytes()).unwrap();
    file.flush().unwrap();
}

#[test]
fn a_growing_file_is_followed_and_a_line_cut_at_the_end_is_dropped_with_a_note() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(root().join("fixtures/thesis-marv-1hz.csv")).unwrap();
    let all: Vec<&str> = text.lines().collect();
    let header = all
        .iter()
        .take_while(|l| l.starts_with('#') || l.starts_with('t'))
        .count();
    let path = dir.path().join("growing.csv");
    let mut file = std::fs::File::create(&path).unwrap();
    append(&mut file, &(all[..header + 200].join("\n") + "\n"));
    let child = bin()
        .args([
            "watch",
            path.to_str().unwrap(),
            "--follow",
            "--idle-timeout",
            "2",
            "--update-every",
            "60",
        ])
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    // Three more batches of 100 rows, then half a row, and the writer stops.
    for k in 0..3 {
        std::thread::sleep(Duration::from_millis(500));
        let rows = &all[header + 200 + 100 * k..header + 300 + 100 * k];
        append(&mut file, &(rows.join("\n") + "\n"));
    }
    let cut = all[header + 500];
    append(&mut file, &cut[..cut.len() / 2]);
    let out = child.wait_with_output().unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let m = lines(&out.stdout);
    let updates = of_kind(&m, "update");
    assert!(updates.len() >= 4, "{updates:#?}");
    let points: Vec<u64> = updates
        .iter()
        .map(|u| u["points"].as_u64().unwrap())
        .collect();
    assert!(points.windows(2).all(|w| w[0] < w[1]), "{points:?}");
    let last = of_kind(&m, "final")[0];
    assert_eq!(last["points"], 500);
    let report = &last["report"];
    assert_eq!(report["fit"]["points"], 500);
    let notes = report["notes"].to_string();
    assert!(
        notes.contains(&format!("ended in the middle of line {}", header + 501)),
        "{notes}"
    );
}

#[test]
fn standard_input_is_followed_to_its_end() {
    let track = root().join("fixtures/thesis-constant-1hz.csv");
    let mut child = bin()
        .args(["watch", "-", "--update-every", "200"])
        .stdin(Stdio::piped())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let text = std::fs::read(&track).unwrap();
    child.stdin.take().unwrap().write_all(&text).unwrap();
    let out = child.wait_with_output().unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    let m = lines(&out.stdout);
    assert!(of_kind(&m, "alert").is_empty(), "{m:#?}");
    let last = of_kind(&m, "final")[0];
    assert_eq!(last["report"]["maneuvers"].as_array().unwrap().len(), 0);
    assert_eq!(last["report"]["track_file"], "<stdin>");
}

#[test]
fn a_bad_line_in_a_followed_file_is_refused_at_once_with_its_place() {
    let dir = tempfile::tempdir().unwrap();
    let text = std::fs::read_to_string(root().join("fixtures/thesis-constant-1hz.csv")).unwrap();
    let mut all: Vec<String> = text.lines().map(String::from).collect();
    all[40] = "40,25.1,not-a-number,110.0".into();
    let path = dir.path().join("bad.csv");
    std::fs::write(&path, all[..100].join("\n") + "\n").unwrap();
    let start = std::time::Instant::now();
    let out = bin()
        .args([
            "watch",
            path.to_str().unwrap(),
            "--follow",
            "--idle-timeout",
            "60",
        ])
        .output()
        .unwrap();
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("bad.csv:41"), "{err}");
    // Refused without waiting for the idle timeout (a line before the last can not heal).
    assert!(
        start.elapsed() < Duration::from_secs(30),
        "{:?}",
        start.elapsed()
    );
}

#[test]
fn a_replay_paces_the_points_at_its_rate() {
    let track = root().join("fixtures/thesis-constant-1hz.csv");
    let start = std::time::Instant::now();
    let out = bin()
        .args([
            "watch",
            track.to_str().unwrap(),
            "--replay-rate",
            "200",
            "--t-end",
            "400",
            "--update-every",
            "100",
        ])
        .output()
        .unwrap();
    assert_eq!(
        out.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&out.stderr)
    );
    // 400 s of data at 200 times real time arrive over 2 s, not at once.
    assert!(
        start.elapsed() >= Duration::from_secs(2),
        "{:?}",
        start.elapsed()
    );
    let m = lines(&out.stdout);
    assert_eq!(of_kind(&m, "final")[0]["points"], 401);
}

/// docs/live.md's table of latency against step size: CL steps at 600 s (h about
/// 66 km) of 0.5 to 20 %, independent truth through NRLMSIS air, two seeds, a look
/// every 5 s; printed as Markdown.
#[test]
#[ignore = "a measurement (12 watches): cargo test --release --test live latency -- --ignored --nocapture"]
fn latency_against_step_size() {
    let sizes = [0.005, 0.01, 0.02, 0.05, 0.1, 0.2];
    let cases: Vec<(f64, u64)> = sizes.iter().flat_map(|&s| [(s, 1u64), (s, 2)]).collect();
    let rows: Vec<String> = cases
        .par_iter()
        .map(|&(size, seed)| {
            let m = watch(&flight(&[(600.0, size)]), seed, 5.0);
            let first = alerts(&m)
                .into_iter()
                .find(|a| a.event == AlertEvent::Declared && (a.maneuver.t_s - 600.0).abs() < 30.0)
                .map(|a| (a.data_time_s - 600.0, a.maneuver.t_s - 600.0));
            let looks: Vec<f64> = m
                .iter()
                .filter_map(|m| match m {
                    Message::Update(u) => Some(u.compute_s),
                    _ => None,
                })
                .collect();
            let Some(Message::Final(f)) = m.last() else {
                panic!("no final")
            };
            let found = f
                .report
                .maneuvers
                .iter()
                .any(|x| (x.t_s - 600.0).abs() < 5.0);
            format!(
                "| {:.1} % | {seed} | {} | {} | {} | {:.0} ms |",
                100.0 * size,
                first.map_or("not alerted".into(), |(l, _)| format!("{l:.0} s")),
                first.map_or("".into(), |(_, e)| format!("{e:+.1} s")),
                if found { "found" } else { "not found" },
                1e3 * looks.iter().sum::<f64>() / looks.len() as f64,
            )
        })
        .collect();
    println!("| CL step at 600 s | seed | alerted after | time error | final fit | mean look |");
    println!("|---|---|---|---|---|---|");
    for r in rows {
        println!("{r}");
    }
}

#[test]
fn the_log_grows_with_the_run_and_ends_as_the_fit_log() {
    let dir = tempfile::tempdir().unwrap();
    let log = dir.path().join("live.mcap");
    let track = root().join("fixtures/thesis-marv-1hz.csv");
    // 500 s of data at 250 times real time: 2 s of replay, a look every 50 s.
    let child = bin()
        .args([
            "watch",
            track.to_str().unwrap(),
            "--replay-rate",
            "250",
            "--t-end",
            "500",
            "--update-every",
            "50",
            "--log",
            log.to_str().unwrap(),
        ])
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    // Read while it runs: the chunks flushed so far read without the summary.
    std::thread::sleep(Duration::from_millis(1200));
    let during = std::fs::read(&log).unwrap();
    let out = child.wait_with_output().unwrap();
    assert_eq!(out.status.code(), Some(0));
    let (topics, _) = reentry_fit::io::mcap_track::read_all(&during);
    let updates = topics.get("/live/update").map_or(0, Vec::len);
    let observed = topics.get("/track/observed").map_or(0, Vec::len);
    assert!(
        updates >= 1 && observed >= 100,
        "{updates} updates, {observed} points"
    );
    assert!(
        !topics.contains_key("/fit/state"),
        "the final fit before the end"
    );
    assert!(
        observed < 501,
        "the log was read after the run: {observed} points"
    );
    // At the end: every point once, every look, and the final fit's log, which a
    // fit of the log reads as the track.
    let done = std::fs::read(&log).unwrap();
    assert!(
        mcap::Summary::read(&done).unwrap().is_some(),
        "a summary at the end"
    );
    let (topics, damage) = reentry_fit::io::mcap_track::read_all(&done);
    assert!(damage.is_none(), "{damage:?}");
    assert_eq!(topics["/track/observed"].len(), 501);
    let m = lines(&out.stdout);
    assert_eq!(topics["/live/update"].len(), of_kind(&m, "update").len());
    assert_eq!(topics["/live/alert"].len(), of_kind(&m, "alert").len());
    assert!(!topics["/fit/state"].is_empty());
    let refit = bin().args(["fit", log.to_str().unwrap()]).output().unwrap();
    assert_eq!(refit.status.code(), Some(0));
    let first = String::from_utf8_lossy(&refit.stdout);
    let maneuvers = of_kind(&m, "final")[0]["report"]["maneuvers"]
        .as_array()
        .unwrap()
        .len();
    assert!(first.contains(&format!("{maneuvers} maneuver")), "{first}");
}
