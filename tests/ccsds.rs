//! CCSDS messages (issue 14): TDM in, OEM in and out, RDM out, through the real binary.

mod common;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use common::maneuver_times;

use reentry_fit::ccsds::sites::NamedSite;
use reentry_fit::ccsds::tdm::{self, TdmReadOptions, TdmWriteOptions};
use reentry_fit::ccsds::Encoding;
use reentry_fit::geodesy::Site;
use reentry_fit::scenario::Scenario;
use reentry_fit::synth::{synthesize_radar, RadarSynth, SynthOptions};
use reentry_fit::track::Track;
use serde_json::Value;

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn run_in(dir: &Path, args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_reentry-fit"))
        .current_dir(dir)
        .env("SOURCE_DATE_EPOCH", "1800000000")
        .args(args)
        .output()
        .expect("binary runs")
}

fn ok(o: &Output) {
    assert!(
        o.status.success(),
        "exit {:?}\nstdout {}\nstderr {}",
        o.status.code(),
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

/// The nine thesis-marv sites of docs/cli.md (lat, lon in deg).
const SITES: [(f64, f64); 9] = [
    (28.0, -134.0),
    (33.0, -127.0),
    (38.0, -120.0),
    (44.0, -112.0),
    (50.0, -104.0),
    (56.0, -97.0),
    (62.0, -91.0),
    (67.0, -86.0),
    (70.5, -84.0),
];

const RADAR_SIGMAS: [&str; 6] = [
    "--sigma-range-km",
    "0.03",
    "--sigma-angle-deg",
    "0.02",
    "--sigma-range-rate-km-s",
    "0.001",
];

/// A sites file naming the synth's stations as its TDM does (SITE_1, ... in order of
/// first appearance, which is the order of the sites along the ground track).
fn write_sites(dir: &Path, n: usize) -> PathBuf {
    let mut s = String::new();
    for (i, (lat, lon)) in SITES.iter().take(n).enumerate() {
        s += &format!(
            "[[site]]\nname = \"SITE_{}\"\nlat_deg = {lat}\nlon_deg = {lon}\nalt_km = 0\n\n",
            i + 1
        );
    }
    let p = dir.join("sites.toml");
    std::fs::write(&p, s).unwrap();
    p
}

/// synth thesis-marv radar (nine sites, range rate) to `out` (CSV) and the CCSDS
/// files of `extra`.
fn synth_marv(dir: &Path, out: &str, t_end: Option<&str>, extra: &[&str]) {
    synth_scenario(
        &root().join("data/scenarios/thesis-marv-as-published.toml"),
        dir,
        out,
        t_end,
        extra,
    );
}

/// synth of the scenario at `scen`, as [`synth_marv`].
fn synth_scenario(scen: &Path, dir: &Path, out: &str, t_end: Option<&str>, extra: &[&str]) {
    let mut args: Vec<String> = vec![
        "synth".into(),
        scen.display().to_string(),
        "--dt".into(),
        "1".into(),
        "--seed".into(),
        "3".into(),
        "--out".into(),
        out.into(),
        "--sigma-range-rate-km-s".into(),
        "0.001".into(),
        "--epoch".into(),
        "2026-12-13T11:15:38.250Z".into(),
    ];
    for (lat, lon) in SITES {
        args.push("--radar".into());
        args.push(format!("{lat},{lon},0"));
    }
    if let Some(t) = t_end {
        args.extend(["--t-end".into(), t.into()]);
    }
    args.extend(extra.iter().map(|s| s.to_string()));
    let a: Vec<&str> = args.iter().map(String::as_str).collect();
    ok(&run_in(dir, &a));
}

fn fit_json(dir: &Path, track: &str, json: &str, extra: &[&str]) -> Value {
    let mut args = vec![track, "--heading-rate", "thesis", "--json", json];
    args.extend_from_slice(extra);
    ok(&run_in(dir, &args));
    serde_json::from_str(&std::fs::read_to_string(dir.join(json)).unwrap()).unwrap()
}

fn chi2(r: &Value) -> f64 {
    r["fit"]["chi2"].as_f64().unwrap()
}

/// synth → TDM (two-way, reception tags with the true light time) → fit gives the
/// maneuvers and chi-square of synth → CSV → fit: the reader's bounce time
/// t_r − RANGE/c differs from the true one only by the range noise over c
/// (~1e-7 s). Control: the same TDM read without the light-time correction (tags
/// taken as the vehicle's emission times) moves the maneuvers and the chi-square by
/// far more, so the comparison can fail.
#[test]
fn tdm_and_csv_give_the_same_fit() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    synth_marv(d, "radar.csv", None, &["--tdm", "radar.tdm"]);
    let sites = write_sites(d, 9);
    let sites = sites.to_str().unwrap();
    let csv = fit_json(d, "radar.csv", "csv.json", &[]);
    let mut tdm_args = vec!["--sites", sites];
    tdm_args.extend_from_slice(&RADAR_SIGMAS);
    let tdm = fit_json(d, "radar.tdm", "tdm.json", &tdm_args);
    let (a, b) = (maneuver_times(&csv), maneuver_times(&tdm));
    assert_eq!(a.len(), 3, "{a:?}");
    assert_eq!(a.len(), b.len());
    let worst = a
        .iter()
        .zip(&b)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    let rel = (chi2(&csv) - chi2(&tdm)).abs() / chi2(&csv);
    eprintln!(
        "TDM vs CSV: maneuver times differ by at most {worst:e} s, chi2 {} vs {} (relative {rel:e})",
        chi2(&csv),
        chi2(&tdm)
    );
    // The solver's own tolerance moves the switch times by ~1e-6 s (their sigma is
    // ~0.02 s): the bound is 1e-5 s, and the control below moves them far more.
    assert!(worst < 1e-5, "maneuvers differ by {worst} s");
    assert!(rel < 1e-5, "chi2 differs by {rel} (relative)");
    assert_eq!(csv["fit"]["points"], tdm["fit"]["points"]);

    // Control: no light-time correction (one-way, TRANSMIT tags = emission times).
    let text = std::fs::read_to_string(d.join("radar.tdm")).unwrap();
    let uncorrected = text
        .replace("PATH                 = 1,2,1", "PATH                 = 2,1")
        .replace(
            "TIMETAG_REF          = RECEIVE",
            "TIMETAG_REF          = TRANSMIT",
        );
    assert_ne!(uncorrected, text);
    std::fs::write(d.join("nolt.tdm"), uncorrected).unwrap();
    let nolt = fit_json(d, "nolt.tdm", "nolt.json", &tdm_args);
    let c = maneuver_times(&nolt);
    let shift = a
        .iter()
        .zip(&c)
        .map(|(x, y)| (x - y).abs())
        .fold(0.0, f64::max);
    let rel_nolt = (chi2(&csv) - chi2(&nolt)).abs() / chi2(&csv);
    eprintln!("without the light time: maneuvers move by up to {shift:e} s, chi2 {} (relative {rel_nolt:e})", chi2(&nolt));
    assert!(
        c.len() != a.len() || shift > 100.0 * worst.max(1e-7) || rel_nolt > 100.0 * rel.max(1e-7),
        "ignoring the light time should change the fit"
    );
}

/// The KVN and XML forms of the same TDM (two synth runs, same seed) give identical
/// fits, to the last bit of every number in the report.
#[test]
fn kvn_and_xml_forms_of_a_tdm_give_identical_fits() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    synth_marv(d, "a.csv", Some("700"), &["--tdm", "a.tdm"]);
    synth_marv(d, "b.csv", Some("700"), &["--tdm", "b.xml"]);
    let xml = std::fs::read_to_string(d.join("b.xml")).unwrap();
    assert!(xml.starts_with("<?xml version=\"1.0\" encoding=\"UTF-8\"?>\n<tdm xmlns:xsi=\"http://www.w3.org/2001/XMLSchema-instance\""));
    let sites = write_sites(d, 9);
    let mut args = vec!["--sites", sites.to_str().unwrap()];
    args.extend_from_slice(&RADAR_SIGMAS);
    let mut k = fit_json(d, "a.tdm", "k.json", &args);
    let mut x = fit_json(d, "b.xml", "x.json", &args);
    assert!(!maneuver_times(&k).is_empty());
    k["track_file"] = Value::Null;
    x["track_file"] = Value::Null;
    assert_eq!(k, x);
}

/// Fit a TDM, write the fitted trajectory as an OEM (KVN and XML), read the OEM back
/// as a position track and fit it: the refit recovers the fitted trajectory (its
/// maneuvers, and its states on the grid) — the positions convert exactly both ways.
#[test]
fn oem_out_then_oem_in_recovers_the_fitted_trajectory() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    synth_marv(d, "radar.csv", Some("1000"), &["--tdm", "radar.tdm"]);
    let sites = write_sites(d, 9);
    // One base air for every fit here, the thesis's (the noise-free ephemeris's
    // refit re-estimates the density correction from scratch; over the
    // climatology, the default for this dated track, it did not converge in 877
    // iterations, chi2/dof 0.012).
    let air = ["--atmosphere", "exponential"];
    let mut args = vec!["--sites", sites.to_str().unwrap(), "--oem", "fit.oem"];
    args.extend_from_slice(&RADAR_SIGMAS);
    args.extend_from_slice(&air);
    let first = fit_json(d, "radar.tdm", "first.json", &args);
    let mut args_xml = vec!["--sites", sites.to_str().unwrap(), "--oem", "fit.oem.xml"];
    args_xml.extend_from_slice(&RADAR_SIGMAS);
    args_xml.extend_from_slice(&air);
    fit_json(d, "radar.tdm", "first_xml.json", &args_xml);
    let kvn = std::fs::read_to_string(d.join("fit.oem")).unwrap();
    let widest = kvn.lines().map(|l| l.chars().count()).max().unwrap();
    assert!(widest <= 254, "fit.oem: a line of {widest} characters");
    // The same fit written in each inertial frame reads back as the ITRF one: the
    // same points to 1e-8 km, the same sigmas from the rotated covariance.
    let itrf = reentry_fit::track::load(&d.join("fit.oem"), &Default::default()).unwrap();
    for frame in ["eme2000", "gcrf", "icrf", "teme"] {
        let name = format!("fit.{frame}.oem");
        let mut a = vec![
            "--sites",
            sites.to_str().unwrap(),
            "--oem",
            &name,
            "--oem-frame",
            frame,
        ];
        a.extend_from_slice(&RADAR_SIGMAS);
        a.extend_from_slice(&air);
        fit_json(d, "radar.tdm", &format!("{frame}.json"), &a);
        let text = std::fs::read_to_string(d.join(&name)).unwrap();
        let upper = frame.to_ascii_uppercase();
        assert!(
            text.contains(&format!("REF_FRAME            = {upper}")),
            "{frame}"
        );
        assert!(
            text.contains(&format!("COV_REF_FRAME        = {upper}")),
            "{frame}"
        );
        let back = reentry_fit::track::load(&d.join(&name), &Default::default()).unwrap();
        assert_eq!(back.track.points.len(), itrf.track.points.len());
        assert_eq!(back.track.epoch_utc, itrf.track.epoch_utc);
        for (p, q) in back.track.points.iter().zip(&itrf.track.points) {
            let r = 6378.0;
            assert!((p.lat_rad - q.lat_rad).abs() * r < 1e-8, "{frame}");
            assert!((p.lon_rad - q.lon_rad).abs() * r < 1e-8, "{frame}");
            assert!((p.alt_km - q.alt_km).abs() < 1e-8, "{frame}");
            for (x, y) in [(p.sigma_h_km, q.sigma_h_km), (p.sigma_v_km, q.sigma_v_km)] {
                let (x, y) = (x.unwrap(), y.unwrap());
                assert!((x - y).abs() < 1e-9 * y, "{frame}: sigma {x} vs {y}");
            }
        }
    }
    for key in [
        "CCSDS_OEM_VERS       = 3.0",
        "CENTER_NAME          = EARTH",
        "REF_FRAME            = ITRF",
        "TIME_SYSTEM          = UTC",
        "COVARIANCE_START",
        "COV_REF_FRAME        = ITRF",
        "COVARIANCE_STOP",
    ] {
        assert!(kvn.contains(key), "{key} missing");
    }
    // The refit of the ephemeris, with a small common sigma (its own covariance
    // belongs to the first epoch only).
    let second = fit_json(
        d,
        "fit.oem",
        "second.json",
        &["--sigma-km", "0.001", "--oem", "refit.oem", air[0], air[1]],
    );
    let second_xml = fit_json(
        d,
        "fit.oem.xml",
        "second_xml.json",
        &["--sigma-km", "0.001", air[0], air[1]],
    );
    // Every fitted maneuver is recovered; on this noise-free ephemeris the scan may
    // add switches that absorb integration-level differences (the flight written by
    // the nine-state propagator, refitted by the six-state variational one): their
    // L/D and beta change by less than 1e-6.
    let a = maneuver_times(&first);
    let b = maneuver_times(&second);
    let mut worst = 0.0f64;
    for t in &a {
        let d = b
            .iter()
            .map(|u| (u - t).abs())
            .fold(f64::INFINITY, f64::min);
        worst = worst.max(d);
    }
    for m in second["maneuvers"].as_array().unwrap() {
        let t = m["t_s"].as_f64().unwrap();
        if a.iter().all(|u| (u - t).abs() > 0.05) {
            let rel = |before: &str, after: &str| {
                let (x, y) = (m[before].as_f64().unwrap(), m[after].as_f64().unwrap());
                ((x - y) / x).abs()
            };
            assert!(
                rel("lift_to_drag_before", "lift_to_drag_after") < 1e-6
                    && rel(
                        "ballistic_coefficient_before_kg_m2",
                        "ballistic_coefficient_after_kg_m2"
                    ) < 1e-6,
                "a real extra maneuver at {t} s: {m}"
            );
        }
    }
    assert_eq!(maneuver_times(&second_xml), b);
    // States of the two ephemerides at the same epochs.
    let states = |text: &str| -> Vec<[f64; 6]> {
        text.lines()
            .filter(|l| l.starts_with("20") && l.split_whitespace().count() == 7)
            .map(|l| {
                let v: Vec<f64> = l
                    .split_whitespace()
                    .skip(1)
                    .map(|x| x.parse().unwrap())
                    .collect();
                [v[0], v[1], v[2], v[3], v[4], v[5]]
            })
            .collect()
    };
    let s1 = states(&kvn);
    let s2 = states(&std::fs::read_to_string(d.join("refit.oem")).unwrap());
    assert_eq!(s1.len(), s2.len());
    let (mut dp, mut dv) = (0.0f64, 0.0f64);
    for (p, q) in s1.iter().zip(&s2) {
        dp = dp.max(((p[0] - q[0]).powi(2) + (p[1] - q[1]).powi(2) + (p[2] - q[2]).powi(2)).sqrt());
        dv = dv.max(((p[3] - q[3]).powi(2) + (p[4] - q[4]).powi(2) + (p[5] - q[5]).powi(2)).sqrt());
    }
    eprintln!("OEM round trip: maneuvers within {worst:e} s, positions within {dp:e} km, velocities within {dv:e} km/s, rms {}", second["fit"]["rms_km"]);
    assert!(worst < 0.05, "maneuvers differ by {worst} s");
    assert!(dp < 0.005, "positions differ by {dp} km");
    assert!(dv < 1e-4, "velocities differ by {dv} km/s");
}

/// The RDM of a WGS-84 fit: every mandatory keyword of 508.1-B-1, in the order of its
/// tables, NOMINAL_IMPACT_ALT in m (on the ellipsoid: 0 m), latitudes geodetic.
#[test]
fn rdm_has_every_mandatory_keyword_in_the_standard_order() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    // The air of the flight is over the WGS-84 ellipsoid, as the fit's
    // `--geodetic wgs84` model (an impact on the ellipsoid for NOMINAL_IMPACT_ALT).
    let scen = d.join("marv-wgs84.toml");
    std::fs::write(
        &scen,
        std::fs::read_to_string(root().join("data/scenarios/thesis-marv-as-published.toml"))
            .unwrap()
            + "\n[earth]\naltitude_datum = \"wgs84\"\n",
    )
    .unwrap();
    synth_scenario(&scen, d, "radar.csv", Some("900"), &["--tdm", "radar.tdm"]);
    let sites = write_sites(d, 9);
    let mut args = vec![
        "--sites",
        sites.to_str().unwrap(),
        "--geodetic",
        "wgs84",
        "--predict-impact",
        "--samples",
        "50",
        "--rdm",
        "fit.rdm",
    ];
    args.extend_from_slice(&RADAR_SIGMAS);
    let r = fit_json(d, "radar.tdm", "r.json", &args);
    let text = std::fs::read_to_string(d.join("fit.rdm")).unwrap();
    // Every line of the messages written within the standards' 254 characters
    // (synth's TDM header comment and the RDM's ellipse comment were 536 and 343).
    for name in ["fit.rdm", "radar.tdm"] {
        let t = std::fs::read_to_string(d.join(name)).unwrap();
        let widest = t.lines().map(|l| l.chars().count()).max().unwrap();
        assert!(widest <= 254, "{name}: a line of {widest} characters");
    }
    let keys: Vec<&str> = text
        .lines()
        .filter_map(|l| l.split_once('=').map(|(k, _)| k.trim()))
        .collect();
    let order = [
        "CCSDS_RDM_VERS",
        "CREATION_DATE",
        "ORIGINATOR",
        "MESSAGE_ID",
        "OBJECT_NAME",
        "INTERNATIONAL_DESIGNATOR",
        "CONTROLLED_REENTRY",
        "CENTER_NAME",
        "TIME_SYSTEM",
        "EPOCH_TZERO",
        "ORBIT_LIFETIME",
        "REENTRY_ALTITUDE",
        "NOMINAL_IMPACT_EPOCH",
        "IMPACT_REF_FRAME",
        "NOMINAL_IMPACT_LON",
        "NOMINAL_IMPACT_LAT",
        "NOMINAL_IMPACT_ALT",
        "IMPACT_1_CONFIDENCE",
        "IMPACT_1_START_LON",
        "IMPACT_1_START_LAT",
        "IMPACT_1_STOP_LON",
        "IMPACT_1_STOP_LAT",
        "IMPACT_1_CROSS_TRACK",
        "EPOCH",
        "X",
        "Z_DOT",
        "CX_X",
        "CZ_DOT_Z_DOT",
        "BALLISTIC_COEFF",
    ];
    let mut at = 0;
    for k in order {
        let pos = keys[at..]
            .iter()
            .position(|x| *x == k)
            .unwrap_or_else(|| panic!("{k} missing or out of order:\n{text}"));
        at += pos + 1;
    }
    let value = |k: &str| -> f64 {
        let l = text
            .lines()
            .find(|l| l.split_once('=').is_some_and(|(a, _)| a.trim() == k))
            .unwrap();
        l.split_once('=')
            .unwrap()
            .1
            .split('[')
            .next()
            .unwrap()
            .trim()
            .parse()
            .unwrap()
    };
    assert!(
        text.contains("NOMINAL_IMPACT_ALT   = ")
            && text
                .lines()
                .any(|l| l.starts_with("NOMINAL_IMPACT_ALT") && l.ends_with("[m]"))
    );
    assert!(
        value("NOMINAL_IMPACT_ALT").abs() < 1.0,
        "impact {} m off the ellipsoid",
        value("NOMINAL_IMPACT_ALT")
    );
    let imp = &r["impact"];
    let lat_gd = imp["lat_geodetic_deg"].as_f64().unwrap();
    assert!(
        (value("NOMINAL_IMPACT_LAT") - lat_gd).abs() < 1e-9,
        "{} vs {lat_gd}",
        value("NOMINAL_IMPACT_LAT")
    );
    // ORBIT_LIFETIME (days) is the time from the last track point to the impact.
    let life_s = imp["t_s"].as_f64().unwrap() - 900.0;
    assert!((value("ORBIT_LIFETIME") * 86_400.0 - life_s).abs() < 1e-6);
    let beta = r["segments"].as_array().unwrap().last().unwrap()["ballistic_coefficient_kg_m2"]
        .as_f64()
        .unwrap();
    assert_eq!(value("BALLISTIC_COEFF"), beta);
    assert!(text.contains("COMMENT assumption: no further maneuver"));
}

/// Two stations whose segments interleave in time merge into one time-ordered track
/// with the same measurements; equal times (one-way TRANSMIT tags) keep the message's
/// order.
#[test]
fn interleaved_station_segments_merge_into_one_time_ordered_track() {
    let scen =
        Scenario::load(&root().join("data/scenarios/thesis-marv-as-published.toml")).unwrap();
    let traj = scen.fly().unwrap();
    let a = Site::wgs84(28f64.to_radians(), (-134f64).to_radians(), 0.0);
    let b = Site::wgs84(33f64.to_radians(), (-127f64).to_radians(), 0.1);
    let synth = |site: Site, seed: u64| {
        synthesize_radar(
            &traj,
            &SynthOptions {
                dt_s: 1.0,
                sigma_km: 0.0,
                seed,
                t_start_s: None,
                t_end_s: Some(200.0),
            },
            &RadarSynth {
                sites: vec![site],
                sigma: [0.03, 0.02f64.to_radians(), 0.02f64.to_radians(), 0.001],
                range_rate: true,
                min_elevation_rad: -1.0,
            },
        )
        .expect("synthesizes")
    };
    let (ta, tb) = (synth(a, 1), synth(b, 2));
    // Even seconds from A, odd from B.
    let points = ta
        .points
        .iter()
        .zip(&tb.points)
        .enumerate()
        .map(|(i, (p, q))| if i % 2 == 0 { *p } else { *q })
        .collect();
    let mut track = Track::new("mixed".into(), points);
    track.epoch_utc = Some("2026-12-13T11:15:38.250Z".into());
    let names = tdm::station_names(&track);
    assert_eq!(names.len(), 2);
    let mut text = Vec::new();
    tdm::write_tdm(
        &track,
        &names,
        None,
        &TdmWriteOptions {
            vehicle: "V".into(),
            originator: "TEST".into(),
            creation: reentry_fit::ccsds::parse_epoch(
                "2026-12-14T00:00:00",
                hifitime::TimeScale::UTC,
            )
            .unwrap(),
            comments: vec![],
            encoding: Encoding::Kvn,
        },
        &mut text,
    )
    .unwrap();
    let text = String::from_utf8(text).unwrap();
    assert_eq!(text.matches("META_START").count(), 2);
    let o = TdmReadOptions {
        sites: names
            .iter()
            .map(|(n, s)| NamedSite {
                name: n.clone(),
                site: *s,
                sigma: [
                    Some(0.03),
                    Some(0.02f64.to_radians()),
                    Some(0.02f64.to_radians()),
                    Some(0.001),
                ],
            })
            .collect(),
        radar_sigma: [None; 4],
        radius_km: traj.earth.radius_km,
        two_way_range: Default::default(),
    };
    let back = tdm::parse_tdm(Path::new("mixed.tdm"), &text, &o)
        .unwrap()
        .track;
    assert_eq!(back.points.len(), track.points.len());
    for (p, q) in track.points.iter().zip(&back.points) {
        let (r, s) = (p.radar.unwrap(), q.radar.unwrap());
        assert_eq!(r.site, s.site);
        assert_eq!(r.range_km, s.range_km);
        assert!((p.t_s - q.t_s).abs() < 2e-9, "{} vs {}", p.t_s, q.t_s);
        assert!((r.range_rate_km_s.unwrap() - s.range_rate_km_s.unwrap()).abs() < 1e-12);
    }
    // Lines point at the data: the first observation's RANGE line.
    assert!(text
        .lines()
        .nth(back.points[0].line - 1)
        .unwrap()
        .starts_with("RANGE"));

    // Equal times: one-way, the tags are the vehicle's emission times.
    let same = text
        .replace("PATH                 = 1,2,1", "PATH                 = 2,1")
        .replace(
            "TIMETAG_REF          = RECEIVE",
            "TIMETAG_REF          = TRANSMIT",
        );
    // Give station B the epochs of station A's observations.
    let epochs = |seg: &str| -> Vec<String> {
        seg.lines()
            .filter(|l| l.starts_with("RANGE "))
            .map(|l| l.split_whitespace().nth(2).unwrap().to_string())
            .collect()
    };
    let parts: Vec<&str> = same.split("META_START").collect();
    let (ea, eb) = (epochs(parts[1]), epochs(parts[2]));
    let mut b_part = parts[2].to_string();
    for k in 0..3 {
        b_part = b_part.replace(&eb[k], &ea[k + 10]);
    }
    let s2 = format!("{}META_START{}META_START{}", parts[0], parts[1], b_part);
    std::fs::write(std::env::temp_dir().join("same.tdm"), &s2).unwrap();
    let t = tdm::parse_tdm(Path::new("same.tdm"), &s2, &o)
        .unwrap()
        .track;
    assert_eq!(t.points.len(), track.points.len());
    assert!(t.points.windows(2).all(|w| w[0].t_s <= w[1].t_s));
    let ties = t.points.windows(2).filter(|w| w[0].t_s == w[1].t_s).count();
    assert!(ties >= 3, "{ties} ties");
    for w in t.points.windows(2).filter(|w| w[0].t_s == w[1].t_s) {
        assert!(w[0].line < w[1].line, "a tie keeps the message order");
    }
}

/// Bad messages and options: exit code 2, the file and line, the keyword; no output.
#[test]
fn bad_messages_exit_2_with_the_line() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    synth_marv(
        d,
        "radar.csv",
        Some("30"),
        &["--tdm", "good.tdm", "--oem", "truth.oem"],
    );
    let sites = write_sites(d, 9);
    let good = std::fs::read_to_string(d.join("good.tdm")).unwrap();
    let line_of =
        |text: &str, key: &str| text.lines().position(|l| l.starts_with(key)).unwrap() + 1;
    let cases: Vec<(&str, String, String, &str)> = vec![
        (
            "units.tdm",
            good.replacen("RANGE_UNITS          = km", "RANGE_UNITS          = s", 1),
            "RANGE_UNITS".into(),
            "RANGE_UNITS = s",
        ),
        (
            "angle.tdm",
            good.replacen(
                "ANGLE_TYPE           = AZEL",
                "ANGLE_TYPE           = XEYN",
                1,
            ),
            "ANGLE_TYPE".into(),
            "ANGLE_TYPE = XEYN",
        ),
        (
            "who.tdm",
            good.replacen(
                "PARTICIPANT_1        = SITE_1",
                "PARTICIPANT_1        = NOWHERE",
                1,
            ),
            "PARTICIPANT_1".into(),
            "NOWHERE",
        ),
        (
            "path.tdm",
            good.replacen(
                "PATH                 = 1,2,1",
                "PATH                 = 1,3,1",
                1,
            ),
            "PATH".into(),
            "PARTICIPANT_3",
        ),
        (
            "number.tdm",
            good.replacen(" 7.", " 7.x", 1),
            String::new(),
            "",
        ),
        (
            "keyword.tdm",
            good.replacen("DOPPLER_INSTANTANEOUS = ", "TRANSMIT_FREQ_1 = ", 1),
            "TRANSMIT_FREQ_1".into(),
            "TRANSMIT_FREQ_1",
        ),
    ];
    for (name, text, key, what) in &cases {
        std::fs::write(d.join(name), text).unwrap();
        let mut args = vec![
            *name,
            "--sites",
            sites.to_str().unwrap(),
            "--json",
            "out.json",
        ];
        args.extend_from_slice(&RADAR_SIGMAS);
        let o = run_in(d, &args);
        let err = String::from_utf8_lossy(&o.stderr).to_string();
        assert_eq!(o.status.code(), Some(2), "{name}: {err}");
        assert!(err.contains(&format!("{name}:")), "{name}: {err}");
        assert!(err.contains(what), "{name}: {err}");
        assert!(!d.join("out.json").exists(), "{name}: output written");
        // The line named is the keyword's.
        if !key.is_empty() {
            assert!(
                err.contains(&format!("{name}:{}:", line_of(text, key)))
                    || err.contains(&format!("{name}:{}", line_of(text, key))),
                "{name}: want line {} in {err}",
                line_of(text, key)
            );
        } else {
            let after = err.split(&format!("{name}:")).nth(1).unwrap_or("");
            assert!(
                after
                    .split(':')
                    .next()
                    .is_some_and(|l| l.parse::<usize>().is_ok()),
                "{name}: no line in {err}"
            );
        }
    }
    // An inertial frame this tool does not convert (TOD; EME2000, GCRF, ICRF and TEME
    // are: tests/peer_messages.rs).
    let oem = std::fs::read_to_string(d.join("truth.oem")).unwrap();
    std::fs::write(
        d.join("tod.oem"),
        oem.replacen(
            "REF_FRAME            = ITRF",
            "REF_FRAME            = TOD",
            1,
        ),
    )
    .unwrap();
    let o = run_in(d, &["tod.oem", "--sigma-km", "0.05"]);
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains(&format!("tod.oem:{}", line_of(&oem, "REF_FRAME"))) && err.contains("TOD"),
        "{err}"
    );
    // An unknown key in the sites file.
    std::fs::write(
        d.join("bad_sites.toml"),
        "[[site]]\nname = \"SITE_1\"\nlat_deg = 28\nlon_deg = -134\nheight_km = 0\n",
    )
    .unwrap();
    let o = run_in(
        d,
        &[
            "good.tdm",
            "--sites",
            "bad_sites.toml",
            "--sigma-range-km",
            "0.03",
            "--sigma-angle-deg",
            "0.02",
            "--sigma-range-rate-km-s",
            "0.001",
        ],
    );
    let err = String::from_utf8_lossy(&o.stderr);
    assert_eq!(o.status.code(), Some(2), "{err}");
    assert!(
        err.contains("bad_sites.toml:5") && err.contains("height_km"),
        "{err}"
    );
    // --oem for a track in t_s only, without --epoch.
    let fixture = root().join("fixtures/thesis-constant-1hz.csv");
    let o = run_in(d, &[fixture.to_str().unwrap(), "--oem", "x.oem"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains("--epoch"));
    assert!(!d.join("x.oem").exists());
}

/// Two radar networks see the vehicle at the same instants (issue 25, item 6): the
/// rows of one time from different sites are one epoch of measurements. The merged
/// track fits the same three maneuvers as either network alone, each within a few
/// of its own sigmas, with smaller sigmas than one network gives; a second row of
/// one site at one time is refused at its line.
#[test]
fn simultaneous_rows_from_several_sites_are_one_epoch() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    let scen = root().join("data/scenarios/thesis-marv-as-published.toml");
    let scen = scen.to_str().unwrap();
    let net = |name: &str, seed: &str, sites: &[(f64, f64)]| {
        let mut args: Vec<String> = ["synth", scen, "--dt", "1", "--seed", seed, "--out", name]
            .iter()
            .map(|s| s.to_string())
            .collect();
        for (lat, lon) in sites {
            args.push("--radar".into());
            args.push(format!("{lat},{lon},0"));
        }
        let a: Vec<&str> = args.iter().map(String::as_str).collect();
        ok(&run_in(d, &a));
        std::fs::read_to_string(d.join(name)).unwrap()
    };
    let odd: Vec<(f64, f64)> = SITES.iter().step_by(2).copied().collect();
    let even: Vec<(f64, f64)> = SITES.iter().skip(1).step_by(2).copied().collect();
    let a = net("a.csv", "5", &odd);
    let b = net("b.csv", "6", &even);
    // Merge by time: each row of b after a's row of the same time.
    let (head, rows_a): (Vec<&str>, Vec<&str>) = a
        .lines()
        .partition(|l| l.starts_with('#') || l.starts_with("t_s"));
    let rows_b: Vec<&str> = b
        .lines()
        .filter(|l| !l.starts_with('#') && !l.starts_with("t_s"))
        .collect();
    let time = |l: &str| l.split(',').next().unwrap().parse::<f64>().unwrap();
    let mut merged: Vec<&str> = head.clone();
    let (mut i, mut j, mut shared) = (0, 0, 0);
    while i < rows_a.len() || j < rows_b.len() {
        let take_a = j >= rows_b.len() || (i < rows_a.len() && time(rows_a[i]) <= time(rows_b[j]));
        if take_a {
            merged.push(rows_a[i]);
            i += 1;
        } else {
            if merged.last().is_some_and(|l| {
                !l.starts_with('#') && !l.starts_with("t_s") && time(l) == time(rows_b[j])
            }) {
                shared += 1;
            }
            merged.push(rows_b[j]);
            j += 1;
        }
    }
    assert!(shared > 1000, "{shared} shared times");
    std::fs::write(d.join("both.csv"), merged.join("\n") + "\n").unwrap();
    let one = fit_json(d, "a.csv", "a.json", &[]);
    let both = fit_json(d, "both.csv", "both.json", &[]);
    assert_eq!(
        both["fit"]["points"].as_u64().unwrap() as usize,
        rows_a.len() + rows_b.len()
    );
    let (ta, tb) = (maneuver_times(&one), maneuver_times(&both));
    assert_eq!(ta.len(), 3, "{ta:?}");
    assert_eq!(tb.len(), 3, "{tb:?}");
    let chi2r = both["fit"]["chi2_reduced"].as_f64().unwrap();
    assert!((chi2r - 1.0).abs() < 0.1, "chi2/dof {chi2r}");
    for (k, (x, y)) in ta.iter().zip(&tb).enumerate() {
        let sa = one["maneuvers"][k]["sigma_s"].as_f64().unwrap();
        let sb = both["maneuvers"][k]["sigma_s"].as_f64().unwrap();
        eprintln!("maneuver {k}: one network {x:.3} ± {sa:.3} s, both {y:.3} ± {sb:.3} s");
        assert!(
            (x - y).abs() < 4.0 * sa,
            "maneuver {k}: {x} vs {y} (sigma {sa})"
        );
        assert!(
            sb < sa,
            "maneuver {k}: sigma {sb} with both networks, {sa} with one"
        );
    }
    // The same site twice at one time: refused at the second row.
    let twice = format!("{}\n{}\n{}\n", head.join("\n"), rows_a[0], rows_a[0]);
    std::fs::write(d.join("twice.csv"), twice).unwrap();
    let o = run_in(d, &["twice.csv"]);
    assert_eq!(o.status.code(), Some(2));
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(err.contains("already measured at this time"), "{err}");
}
