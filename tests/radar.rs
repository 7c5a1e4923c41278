//! Real sensors (issue 6): radar tracks from WGS-84 sites fitted on the measurements
//! themselves, UTC epochs, WGS-84 geodetic positions, and their input errors.

mod common;

use common::{marv_sites, root, run_in};
use reentry_fit::model::Aero;
use std::path::Path;

use reentry_fit::fit::{fit, FitOptions};
use reentry_fit::geodesy;
use reentry_fit::scenario::Scenario;
use reentry_fit::synth::{synthesize, synthesize_radar, RadarSynth, SynthOptions};
use reentry_fit::track::{self, Geodetic, LoadOptions};

fn marv() -> Scenario {
    common::scenario("thesis-marv-as-published")
}

fn synth(seed: u64) -> SynthOptions {
    common::sampling(1.0, 0.0, seed)
}

/// synth radar → fit on range, azimuth, elevation (with and without range rate)
/// recovers the three maneuvers of thesis-marv and their L/D.
#[test]
fn radar_round_trip_recovers_the_maneuvers() {
    let s = marv();
    let traj = s.fly().unwrap();
    let truth = &traj.schedule.switch_times_s;
    for (seed, range_rate) in [(1, false), (2, false), (3, true), (4, true)] {
        let radar = RadarSynth {
            sites: marv_sites(),
            sigma: [0.03, 0.02_f64.to_radians(), 0.02_f64.to_radians(), 1e-3],
            range_rate,
            min_elevation_rad: 1.0_f64.to_radians(),
        };
        let track = synthesize_radar(&traj, &synth(seed), &radar).expect("synthesizes");
        assert!(
            track.points.len() > 1500,
            "{} points seen",
            track.points.len()
        );
        assert_eq!(track.has_range_rate(), range_rate);
        let r = fit(
            &track,
            &FitOptions {
                heading: s.propagator.heading_rate,
                ..FitOptions::default()
            },
        )
        .unwrap();
        assert!(r.converged(), "seed {seed}: {}", r.convergence.termination);
        let p = &r.params;
        assert_eq!(p.switches_s().len(), 3, "seed {seed}: {:?}", p.switches_s());
        for (k, (&t, &t0)) in p.switches_s().iter().zip(truth).enumerate() {
            let sig = r.sigma_of(p.col_switch(k));
            assert!(
                (t - t0).abs() <= 3.0 * sig + 0.5,
                "seed {seed}: switch {t} ± {sig} vs {t0}"
            );
        }
        for (j, (&Aero { cl, cd, .. }, a)) in p
            .schedule
            .segments
            .iter()
            .zip(&traj.schedule.segments)
            .enumerate()
        {
            let rel = (cl / cd) / a.lift_to_drag() - 1.0;
            assert!(
                rel.abs() < 0.01,
                "seed {seed}: segment {j} L/D off by {rel}"
            );
        }
        // The sigmas are right: chi2 per degree of freedom near 1 (4 or 3 rows per
        // point, the unmeasured range rate not counted, and one pseudo-observation
        // per coefficient of the density correction).
        let rows = if range_rate { 4 } else { 3 };
        let prior_rows = r.density_prior.as_ref().map_or(0, |p| p.rows());
        assert!(prior_rows > 0, "the correction is on by default");
        assert_eq!(
            r.goodness.dof,
            rows * track.points.len() + prior_rows - r.free.len()
        );
        assert!(
            (r.chi2_reduced() - 1.0).abs() < 0.1,
            "seed {seed}: {}",
            r.chi2_reduced()
        );
        assert!(r.measurements.contains("9 site"), "{}", r.measurements);
    }
}

/// A radar track written as CSV reads back to the same measurements, with its UTC
/// epoch, and the command-line fit of it finds the maneuvers and gives them in UTC.
#[test]
fn radar_csv_with_utc_round_trips_through_the_cli() {
    let dir = tempfile::tempdir().unwrap();
    let mut args = vec![
        "synth".to_string(),
        root()
            .join("data/scenarios/thesis-marv-as-published.toml")
            .display()
            .to_string(),
        "--dt".into(),
        "1".into(),
        "--seed".into(),
        "5".into(),
        "--epoch".into(),
        "2026-12-13T11:15:38.250Z".into(),
        "--sigma-range-rate-km-s".into(),
        "0.001".into(),
        "--out".into(),
        "radar.csv".into(),
    ];
    for s in marv_sites() {
        args.push("--radar".into());
        args.push(format!(
            "{},{},{}",
            s.lat_rad.to_degrees(),
            s.lon_rad.to_degrees(),
            s.alt_km
        ));
    }
    let args: Vec<&str> = args.iter().map(String::as_str).collect();
    let o = run_in(dir.path(), &args);
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    let text = std::fs::read_to_string(dir.path().join("radar.csv")).unwrap();
    assert!(
        text.contains("time_utc,range_km,az_deg,el_deg,range_rate_km_s"),
        "{text:.400}"
    );
    let t = track::read_csv(&dir.path().join("radar.csv")).unwrap();
    assert!(t.is_radar() && t.has_range_rate());
    assert_eq!(
        t.epoch_utc.as_deref(),
        Some("2026-12-13T11:15:38.250000000Z")
    );
    // t_s counts from the first row, in SI seconds.
    assert!(
        (t.points[10].t_s - 10.0).abs() < 1e-9,
        "{}",
        t.points[10].t_s
    );
    let o = run_in(
        dir.path(),
        &[
            "fit",
            "radar.csv",
            "--heading-rate",
            "thesis",
            "--json",
            "r.json",
            "--predict-impact",
            "--samples",
            "50",
            "--out-dir",
            "out",
        ],
    );
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let r: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("r.json")).unwrap()).unwrap();
    let m = r["maneuvers"].as_array().unwrap();
    assert_eq!(m.len(), 3);
    // The first maneuver, 400 s after 11:15:38.25: 11:22:18.25 within a second.
    let utc = m[0]["time_utc"].as_str().unwrap();
    assert!(utc.starts_with("2026-12-13T11:22:1"), "{utc}");
    assert_eq!(r["epoch_utc"], "2026-12-13T11:15:38.250000000Z");
    assert!(r["measurements"].as_str().unwrap().contains("range rate"));
    // The impact ~1652 s after the epoch: 11:43:10 UTC.
    let imp = r["impact"]["time_utc"].as_str().unwrap();
    assert!(imp.starts_with("2026-12-13T11:43:"), "{imp}");
    assert_eq!(r["sigma"]["source"], "file");
    // The out-dir's residuals carry the measurements' own normalized residuals,
    // range rate included, every row as long as the header.
    let res = std::fs::read_to_string(dir.path().join("out/residuals.csv")).unwrap();
    let mut lines = res.lines();
    let header = lines.next().unwrap();
    assert_eq!(
        header,
        "t_s,north_km,east_km,up_km,range_norm,az_norm,el_norm,range_rate_norm,edited"
    );
    let rows: Vec<&str> = lines.collect();
    assert_eq!(rows.len(), t.points.len());
    assert!(rows.iter().all(|l| l.split(',').count() == 9));
    let rr: Vec<f64> = rows
        .iter()
        .map(|l| l.split(',').nth(7).unwrap().parse().unwrap())
        .collect();
    let rms = (rr.iter().map(|x| x * x).sum::<f64>() / rr.len() as f64).sqrt();
    assert!(
        (0.8..1.2).contains(&rms),
        "range-rate residuals rms {rms} sigma"
    );
    for f in [
        "report.json",
        "fit.csv",
        "run.mcap",
        "plots/fit-residuals.png",
        "plots/fit-impact.png",
    ] {
        assert!(dir.path().join("out").join(f).exists(), "{f}");
    }

    // The run's own log refits to the same radar fit: its /track/radar carries the
    // measurements and their sigmas, not only the positions they imply.
    let logged = reentry_fit::io::mcap_track::read_track(&dir.path().join("out/run.mcap")).unwrap();
    assert_eq!(logged.points.len(), t.points.len());
    for (a, b) in logged.points.iter().zip(&t.points) {
        let (ra, rb) = (a.radar.unwrap(), b.radar.unwrap());
        assert!((ra.range_km - rb.range_km).abs() < 1e-12);
        assert!((ra.az_rad - rb.az_rad).abs() < 1e-14 && (ra.el_rad - rb.el_rad).abs() < 1e-14);
        assert_eq!(ra.range_rate_km_s, rb.range_rate_km_s);
        for k in 0..4 {
            assert!(
                (ra.sigma[k] - rb.sigma[k]).abs() <= 1e-12 * rb.sigma[k],
                "{k}"
            );
        }
        assert!((ra.site.ecef_km()[0] - rb.site.ecef_km()[0]).abs() < 1e-9);
    }
    let o = run_in(
        dir.path(),
        &[
            "fit",
            "out/run.mcap",
            "--heading-rate",
            "thesis",
            "--json",
            "r2.json",
        ],
    );
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let r2: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("r2.json")).unwrap())
            .unwrap();
    assert!(r2["measurements"].as_str().unwrap().contains("range rate"));
    // The log keeps the track's epoch (`reentry.track_epoch`): its refit is dated.
    assert_eq!(r2["epoch_utc"], r["epoch_utc"]);
    // The same to 1e-5 s: the track is dated, so both fly the climatology along
    // the track (the default), whose path is taken from the positions the
    // radar measurements imply, and those come back from the log within 1e-12
    // km; the fits then differ by 1.4e-6 s (over the exponential air, by nothing).
    let m2 = r2["maneuvers"].as_array().unwrap();
    assert_eq!(m2.len(), 3);
    for (a, b) in m.iter().zip(m2) {
        let (ta, tb) = (a["t_s"].as_f64().unwrap(), b["t_s"].as_f64().unwrap());
        assert!((ta - tb).abs() < 1e-5, "{ta} vs {tb}");
    }
    let chi = |r: &serde_json::Value| r["fit"]["chi2_reduced"].as_f64().unwrap();
    assert!(
        (chi(&r) - chi(&r2)).abs() < 1e-6 * chi(&r),
        "{} vs {}",
        chi(&r),
        chi(&r2)
    );
}

/// UTC times are SI seconds apart across a leap second (2016-12-31T23:59:60).
#[test]
fn utc_times_count_the_leap_second() {
    let t = track::parse_csv_with(
        Path::new("leap.csv"),
        b"time_utc,lat_deg,lon_deg,alt_km\n2016-12-31T23:59:59Z,1,2,3\n2017-01-01T00:00:00Z,1,2,3\n",
        &LoadOptions::default(),
    )
    .unwrap();
    assert_eq!(t.points[1].t_s, 2.0);
}

/// Bad UTC times, missing sites and missing sigmas: exit 2, file, line and column.
#[test]
fn bad_radar_and_utc_input_is_refused_with_its_place() {
    let dir = tempfile::tempdir().unwrap();
    let radar_row = "t_s,range_km,az_deg,el_deg,sigma_range_km,sigma_az_deg,sigma_el_deg,site_lat_deg,site_lon_deg,site_alt_km\n0,500,10,5,0.1,0.1,0.1,30,-130,0\n";
    let cases: [(&str, &str, &[&str], &str); 10] = [
        (
            "dup.csv",
            "t_s,range_km,az_deg,el_deg,range_km\n0,500,10,5,500\n",
            &[],
            "dup.csv:1:2: column `range_km` is given twice",
        ),
        (
            "srr.csv",
            "t_s,range_km,az_deg,el_deg,sigma_range_rate_km_s\n0,500,10,5,0.001\n",
            &["--site", "30,-130,0"],
            "without `range_rate_km_s`",
        ),
        (
            "az.csv",
            "t_s,range_km,az_deg,el_deg,sigma_range_km,sigma_az_deg,sigma_el_deg\n0,500,10,5,0.1,0.1,0.1\n1,500,400,5,0.1,0.1,0.1\n",
            &["--site", "30,-130,0"],
            "az.csv:3:3:",
        ),
        (
            "dateonly.csv",
            "time_utc,lat_deg,lon_deg,alt_km\n2026-12-13,25,-140,120\n",
            &[],
            "dateonly.csv:2:1: column `time_utc` (field 1): \"2026-12-13\" has no time of day",
        ),
        ("site.csv", radar_row, &["--site", "10,10,0"], "remove the option or the track's sites"),
        (
            "utc.csv",
            "# comment\ntime_utc,lat_deg,lon_deg,alt_km\n2026-12-13T11:15:38Z,25,-140,120\n2026-12-13T11:15:39Z,25,-140,119\n2026-13-13T11:15:40Z,25,-140,118\n",
            &[],
            "utc.csv:5:1: column `time_utc`",
        ),
        (
            "order.csv",
            "time_utc,lat_deg,lon_deg,alt_km\n2026-12-13T11:15:38Z,25,-140,120\n2026-12-13T11:15:37Z,25,-140,119\n",
            &[],
            "order.csv:3:1:",
        ),
        (
            "nosite.csv",
            "t_s,range_km,az_deg,el_deg,sigma_range_km,sigma_az_deg,sigma_el_deg\n0,500,10,5,0.1,0.1,0.1\n",
            &[],
            "needs its site",
        ),
        (
            "nosigma.csv",
            "t_s,range_km,az_deg,el_deg\n0,500,10,5\n",
            &["--site", "30,-130,0"],
            "sigma",
        ),
        (
            "badel.csv",
            "t_s,range_km,az_deg,el_deg\n0,500,10,5\n1,500,10,95\n",
            &["--site", "30,-130,0", "--sigma-range-km", "0.1", "--sigma-angle-deg", "0.1"],
            "badel.csv:3:4:",
        ),
    ];
    for (name, text, extra, want) in cases {
        std::fs::write(dir.path().join(name), text).unwrap();
        let mut args = vec!["fit", name, "--json", "out.json"];
        args.extend_from_slice(extra);
        let o = run_in(dir.path(), &args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{name}: {err}");
        assert!(err.contains(want), "{name}: {err}");
        assert!(
            !dir.path().join("out.json").exists(),
            "{name}: output written"
        );
    }
}

/// WGS-84 positions (`--geodetic wgs84`) are the same points as the sphere's, to
/// round-off; read as sphere coordinates they would be kilometres off.
#[test]
fn wgs84_positions_convert_exactly_to_the_model_sphere() {
    let s = marv();
    let traj = s.fly().unwrap();
    let sphere = synthesize(
        &traj,
        &SynthOptions {
            sigma_km: 0.05,
            ..synth(9)
        },
    )
    .expect("synthesizes");
    let mut text = String::from("t_s,lat_deg,lon_deg,alt_km,sigma_km\n");
    for p in &sphere.points {
        let e = geodesy::spherical_to_ecef_km(p.lat_rad, p.lon_rad, p.alt_km, 6378.0);
        let (lat, lon, alt) = geodesy::ecef_to_wgs84(e);
        text += &format!(
            "{},{},{},{},0.05\n",
            p.t_s,
            lat.to_degrees(),
            lon.to_degrees(),
            alt
        );
    }
    let read = |geodetic| {
        track::parse_csv_with(
            Path::new("w.csv"),
            text.as_bytes(),
            &LoadOptions {
                geodetic,
                ..LoadOptions::default()
            },
        )
        .unwrap()
    };
    let wgs = read(Some(Geodetic::Wgs84));
    let naive = read(Some(Geodetic::Sphere));
    let (mut worst, mut naive_worst) = (0.0_f64, 0.0_f64);
    for ((a, b), c) in sphere.points.iter().zip(&wgs.points).zip(&naive.points) {
        let d = |q: &reentry_fit::track::Observation| {
            let pa = geodesy::spherical_to_ecef_km(a.lat_rad, a.lon_rad, a.alt_km, 6378.0);
            let pq = geodesy::spherical_to_ecef_km(q.lat_rad, q.lon_rad, q.alt_km, 6378.0);
            ((pa[0] - pq[0]).powi(2) + (pa[1] - pq[1]).powi(2) + (pa[2] - pq[2]).powi(2)).sqrt()
        };
        worst = worst.max(d(b));
        naive_worst = naive_worst.max(d(c));
    }
    assert!(worst < 1e-8, "converted points {worst} km off");
    assert!(naive_worst > 5.0, "the datum matters: {naive_worst} km");
    // And the fit of the converted track is the fit of the sphere track, over the
    // air and ground the sphere's flight flew (the reader gives the track the
    // datum of its positions, WGS-84, which a fit would fly its air on).
    assert_eq!(wgs.datum, Some(Geodetic::Wgs84));
    let wgs = reentry_fit::track::Track {
        datum: Some(Geodetic::Sphere),
        ..wgs
    };
    let opts = FitOptions {
        heading: s.propagator.heading_rate,
        ..FitOptions::default()
    };
    let (a, b) = (fit(&sphere, &opts).unwrap(), fit(&wgs, &opts).unwrap());
    assert_eq!(a.params.switches_s().len(), b.params.switches_s().len());
    for (x, y) in a.params.switches_s().iter().zip(b.params.switches_s()) {
        assert!((x - y).abs() < 1e-3, "{x} vs {y}");
    }
}

/// Options that would not act are refused (exit 2), not ignored.
#[test]
fn options_that_would_not_act_are_refused() {
    let dir = tempfile::tempdir().unwrap();
    let track = root().join("fixtures/thesis-marv-1hz.csv");
    let track = track.to_str().unwrap();
    let scenario = root().join("data/scenarios/thesis-marv.toml");
    let scenario = scenario.to_str().unwrap();
    let cases: [(&[&str], &str); 6] = [
        (
            &["fit", track, "--site", "30,-130,0"],
            "apply to radar tracks",
        ),
        (
            &["fit", track, "--sigma-range-km", "0.1"],
            "apply to radar tracks",
        ),
        (&["fit", track, "--samples", "100"], "give it too"),
        (
            &["fit", track, "--predict-impact", "--samples", "3"],
            "--samples 3",
        ),
        (
            &["fit", track, "--predict-impact", "--samples", "100000000"],
            "--samples 100000000",
        ),
        (
            &[
                "synth",
                scenario,
                "--dt",
                "1",
                "--sigma-km",
                "0.05",
                "--seed",
                "1",
                "--sigma-range-km",
                "0.1",
                "--out",
                "x.csv",
            ],
            "give --radar",
        ),
    ];
    for (args, want) in cases {
        let o = run_in(dir.path(), args);
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(want), "{args:?}: {err}");
    }
    assert!(!dir.path().join("x.csv").exists());
}
