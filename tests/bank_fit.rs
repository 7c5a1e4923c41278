//! Issue 23, the fit: banks fitted (`--bank free`) on tracks of a truth the fit did
//! not make (the inertial Cartesian point mass of `common::cartesian`, its lift
//! direction built from the geometry; 1 Hz, 0.05 km). A constant bank is recovered
//! to a hundredth of a degree with |L/D| to 1e-4, and no maneuver is declared on
//! quiet tracks at zero or at constant bank; a bank step is found at its time
//! (within 1 s and 4 sigma) as a bank change, a finite roll reversal at its
//! roll's midpoint as a roll reversal; the default (`--bank auto`) fits the bank
//! when the track needs it, and fits a track that does not exactly as `--bank
//! zero` does (tests/cli_fit.rs and the fixtures hold it).
mod common;

use common::cartesian::{noisy_track, CartesianVehicle};
use rayon::prelude::*;
use reentry_fit::fit::report::ManeuverKind;
use reentry_fit::fit::{fit, BankFit, FitOptions};
use reentry_fit::FitReport;

const SIGMA_KM: f64 = 0.05;
/// The thesis-constant vehicle's L/D (CL 0.8, CD 1.3).
const LIFT_TO_DRAG: f64 = 0.8 / 1.3;

/// The thesis-constant vehicle flown by the Cartesian truth at `bank_deg`, then
/// `(t_s, bank_deg)` from each step on (rolls at `roll_rate_deg_s`, centred on
/// the steps' times, or instantaneous), sampled at 1 Hz to the ground.
fn truth(bank_deg: f64, steps: &[(f64, f64)], roll_rate_deg_s: Option<f64>) -> Vec<[f64; 4]> {
    let mut v = CartesianVehicle::thesis_constant();
    v.bank_deg = bank_deg;
    v.bank_steps = steps.to_vec();
    v.roll_rate_deg_s = roll_rate_deg_s;
    v.fly(122.0, 7.6, -0.01, 57.0, 25.0, -140.0, 0.05, 1.0, 1e9)
}

fn bank_free() -> FitOptions {
    FitOptions {
        bank: BankFit::Free,
        ..FitOptions::default()
    }
}

/// What a test looks at of one fit: its convergence and its report (a whole
/// `FitResult` holds the dense output with every sensitivity, tens of megabytes:
/// a hundred of them would be gigabytes).
struct Fitted {
    converged: bool,
    termination: String,
    report: FitReport,
}

/// Fits `truth` with seeded noise, for each seed, in parallel.
fn fits(truth: &[[f64; 4]], seeds: std::ops::Range<u64>, opts: &FitOptions) -> Vec<Fitted> {
    seeds
        .into_par_iter()
        .map(|seed| {
            let r = fit(&noisy_track(truth, SIGMA_KM, seed, 6378.0), opts).unwrap();
            Fitted {
                converged: r.converged(),
                termination: r.convergence.termination.clone(),
                report: FitReport::from(&r),
            }
        })
        .collect()
}

/// Quiet tracks, banked or not: the fit converges with χ²/dof near 1, declares no
/// maneuver, and recovers the bank within 4 sigma and 1° and |L/D| within 1 %
/// (it does far better: the bank to about 0.01°, |L/D| to 1e-5). At 15° over 100
/// seeds the sigmas are calibrated: the rms of (fitted − true)/sigma of the bank
/// and of |L/D| within 0.8–1.25, their ±1.96-sigma intervals holding the truth in
/// 90 to 99 of 100.
#[test]
fn quiet_tracks_at_zero_and_constant_bank_have_no_maneuver_and_their_bank() {
    let mut worst_bank_deg = 0.0_f64;
    for (bank_deg, seeds) in [(0.0, 20), (15.0, 100)] {
        let t = truth(bank_deg, &[], None);
        let mut z_bank = Vec::new();
        let mut z_ld = Vec::new();
        for (seed, r) in fits(&t, 0..seeds, &bank_free()).iter().enumerate() {
            let what = format!("bank {bank_deg}, seed {seed}");
            assert!(r.converged, "{what}: {}", r.termination);
            let report = &r.report;
            assert!(
                (report.fit.chi2_reduced - 1.0).abs() < 0.1,
                "{what}: chi2/dof {}",
                report.fit.chi2_reduced
            );
            assert!(
                report.maneuvers.is_empty(),
                "{what}: false maneuvers: {} of them",
                report.maneuvers.len()
            );
            let s = &report.segments[0];
            let err = s.segment.bank_deg - bank_deg;
            worst_bank_deg = worst_bank_deg.max(err.abs());
            assert!(
                err.abs() < 1.0 && err.abs() < 4.0 * s.sigma.bank_deg,
                "{what}: bank {} ± {}",
                s.segment.bank_deg,
                s.sigma.bank_deg
            );
            let ld = s.segment.lift_to_drag;
            assert!(
                (ld / LIFT_TO_DRAG - 1.0).abs() < 0.01,
                "{what}: |L/D| {ld} against {LIFT_TO_DRAG}"
            );
            z_bank.push(err / s.sigma.bank_deg);
            z_ld.push((ld - LIFT_TO_DRAG) / s.sigma.lift_to_drag);
        }
        if seeds >= 100 {
            for (name, z) in [("bank", &z_bank), ("|L/D|", &z_ld)] {
                let rms = (z.iter().map(|z| z * z).sum::<f64>() / z.len() as f64).sqrt();
                let held = z.iter().filter(|z| z.abs() < 1.96).count();
                eprintln!(
                    "bank {bank_deg}: {name}: rms z {rms:.3}, 95 % held {held} of {}",
                    z.len()
                );
                assert_calibrated(name, rms, held);
            }
        }
    }
    assert!(
        worst_bank_deg < 0.05,
        "worst bank error {worst_bank_deg} deg"
    );
}

/// The fit at zero bank cannot fit a banked vehicle (what the bank is for); the
/// default (`--bank auto`) sees it and keeps the fit with the bank: on the
/// constant 15° track and on the 0 → 30° step, the bank fitted, and the report's
/// `bank_choice` saying why. On quiet unbanked tracks it keeps the zero-bank fit
/// without running the other (`bank_choice.free` null), over 10 seeds.
#[test]
fn the_default_fits_the_bank_when_the_track_needs_it() {
    use reentry_fit::fit::BankFit;
    let zero = FitOptions {
        bank: BankFit::Zero,
        ..FitOptions::default()
    };
    let t = truth(15.0, &[], None);
    let r = &fits(&t, 0..1, &zero)[0];
    assert!(
        !r.converged || r.report.fit.rms_km > 1.0,
        "rms {} km at zero bank",
        r.report.fit.rms_km
    );
    let step = truth(0.0, &[(600.0, 30.0)], None);
    for (what, t, n) in [("15°", &t, 0), ("the step", &step, 1)] {
        let auto = &fits(t, 0..1, &FitOptions::default())[0];
        let c = auto.report.bank_choice.as_ref().expect("auto chose");
        assert!(
            auto.converged && c.bank_fitted && c.free.is_some(),
            "{what}: {c:?}"
        );
        assert_eq!(auto.report.bank, BankFit::Free, "{what}");
        assert!(
            auto.report.fit.rms_km < 0.06,
            "{what}: {}",
            auto.report.fit.rms_km
        );
        assert_eq!(auto.report.maneuvers.len(), n, "{what}");
    }
    let quiet = truth(0.0, &[], None);
    for (seed, r) in fits(&quiet, 0..10, &FitOptions::default())
        .iter()
        .enumerate()
    {
        let c = r.report.bank_choice.as_ref().expect("auto chose");
        assert!(
            r.converged && !c.bank_fitted && c.free.is_none(),
            "seed {seed}: {c:?}"
        );
        assert_eq!(r.report.bank, BankFit::Zero);
        assert!(r.report.maneuvers.is_empty(), "seed {seed}");
    }
}

/// A bank step of 30° at 600 s, |L/D| constant, over 100 seeds: one maneuver,
/// within 1 s and 4 sigma of the truth, a bank change of 30° ± 1° (and within 4
/// sigma), |L/D| unchanged within 1 %, a bank change by the kinds' rule; the switch
/// time's profile 95 % interval holds the truth in 90 to 99 of 100, and the bank
/// change's error over its sigma has an rms within 0.8–1.25.
#[test]
fn a_bank_step_is_found_at_its_time_as_a_bank_change() {
    let t = truth(0.0, &[(600.0, 30.0)], None);
    let (mut held, mut z) = (0, Vec::new());
    const SEEDS: u64 = 100;
    for (seed, r) in fits(&t, 0..SEEDS, &bank_free()).iter().enumerate() {
        assert!(r.converged, "seed {seed}: {}", r.termination);
        let report = &r.report;
        assert_eq!(report.maneuvers.len(), 1, "seed {seed}");
        let m = &report.maneuvers[0];
        let err = m.t_s - 600.0;
        assert!(
            err.abs() < 1.0 && err.abs() < 4.0 * m.sigma_s,
            "seed {seed}: t {} ± {}",
            m.t_s,
            m.sigma_s
        );
        let db = m.bank_change_deg - 30.0;
        assert!(
            db.abs() < 1.0 && db.abs() < 4.0 * m.sigma.bank_change_deg,
            "seed {seed}: {db}"
        );
        z.push(db / m.sigma.bank_change_deg);
        assert!(m.lift_to_drag_change_rel.abs() < 0.01);
        assert_eq!(m.kind, Some(ManeuverKind::BankChange), "seed {seed}");
        let [lo, hi] = m.interval_95_s.expect("a detected switch has an interval");
        held += usize::from(lo <= 600.0 && 600.0 <= hi);
    }
    let rms = (z.iter().map(|z| z * z).sum::<f64>() / z.len() as f64).sqrt();
    eprintln!("bank step: 95 % intervals held {held} of {SEEDS}; bank change rms z {rms:.3}");
    assert_calibrated(
        "the switch time's interval, the bank change's rms z",
        rms,
        held,
    );
}

/// The calibration bounds over 100 cases: an rms of error/sigma within
/// 0.8–1.25 and 95 % intervals holding the truth in 90 to 99.
fn assert_calibrated(name: &str, rms: f64, held: usize) {
    assert!(
        (0.8..=1.25).contains(&rms),
        "{name}: rms of error/sigma {rms}"
    );
    assert!(
        (90..=99).contains(&held),
        "{name}: 95 % intervals held {held}"
    );
}

/// 0 → +30° at 500 s and +30° → −30° at 900 s, each a roll at 10°/s (3 s and 6 s
/// long): two maneuvers, each within 1 s and 4 sigma of its roll's midpoint (the
/// time a rolled switch means, and the one a step model comes near:
/// tests/bank.rs), the second a roll reversal with a bank change of −60° ± 1°;
/// the two rolls' one rate within 4 sigma and 20 % of 10°/s.
#[test]
fn a_finite_roll_reversal_is_found_at_its_midpoint() {
    let t = truth(0.0, &[(500.0, 30.0), (900.0, -30.0)], Some(10.0));
    for (seed, r) in fits(&t, 0..3, &bank_free()).iter().enumerate() {
        assert!(r.converged, "seed {seed}: {}", r.termination);
        let report = &r.report;
        let times: Vec<f64> = report.maneuvers.iter().map(|m| m.t_s).collect();
        assert_eq!(times.len(), 2, "seed {seed}: {times:?}");
        for (m, t) in report.maneuvers.iter().zip([500.0, 900.0]) {
            let miss = (m.t_s - t).abs();
            assert!(
                miss < 1.0 && miss < 4.0 * m.sigma_s,
                "seed {seed}: {times:?}"
            );
        }
        let rate = report.roll_rate.as_ref().expect("rolls flown");
        assert!(
            (rate.deg_s - 10.0).abs() < (4.0 * rate.sigma_deg_s).min(2.0),
            "seed {seed}: {rate:?}"
        );
        let m = &report.maneuvers[1];
        assert_eq!(m.kind, Some(ManeuverKind::RollReversal), "seed {seed}");
        assert!(
            (m.bank_change_deg + 60.0).abs() < 1.0,
            "seed {seed}: {}",
            m.bank_change_deg
        );
        assert_eq!(report.maneuvers[0].kind, Some(ManeuverKind::BankChange));
    }
}

/// The kinds' rule at its edges: a bank change within three sigmas or under 1° is
/// no bank change; a sign change from under 5° is a bank change, not a reversal;
/// the wrap at ±180° is the short way round.
#[test]
fn the_maneuver_kinds_follow_their_rule() {
    use ManeuverKind::*;
    assert_eq!(ManeuverKind::of(30.0, -30.0, 0.1, 0.0, 0.01), RollReversal);
    assert_eq!(ManeuverKind::of(2.0, -30.0, 0.1, 0.0, 0.01), BankChange);
    assert_eq!(ManeuverKind::of(0.0, 0.8, 0.01, 0.0, 0.01), DragChange);
    assert_eq!(ManeuverKind::of(0.0, 2.0, 1.0, 0.0, 0.01), DragChange);
    assert_eq!(ManeuverKind::of(0.0, 2.0, 1.0, 0.5, 0.01), LiftChange);
    assert_eq!(ManeuverKind::of(179.0, -179.0, 0.1, 0.0, 0.01), BankChange);
    assert_eq!(ManeuverKind::of(179.5, -179.6, 0.1, 0.0, 0.01), DragChange);
    assert_eq!(ManeuverKind::of(0.0, 0.0, 0.0, 0.1, 0.01), LiftChange);
}

/// The report of the bundled fixture `fixtures/bank/NAME-1hz.csv` fitted through
/// the binary with `extra`, which must exit 0 (converged), and its truth file.
fn fixture_fit(name: &str, extra: &[&str]) -> (serde_json::Value, serde_json::Value) {
    let dir = tempfile::tempdir().unwrap();
    let out = dir.path().join("report.json");
    let track = format!("fixtures/bank/{name}-1hz.csv");
    let mut args = vec![track.as_str(), "--json", out.to_str().unwrap()];
    args.extend_from_slice(extra);
    let o = common::run_in(&common::root(), &args);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let truth = common::root().join(format!("fixtures/bank/{name}-1hz.truth.json"));
    (common::json(&out), common::json(&truth))
}

/// The report's maneuvers are roll reversals at `times`, each within 4 sigma, and
/// within `tol_s` unless its sigma is above half of it (a reversal high in thin
/// air, where the lift barely acts: 1 s is then 1.2 sigma, a coin toss).
fn assert_reversals(report: &serde_json::Value, times: &[f64], tol_s: f64) {
    let maneuvers = report["maneuvers"].as_array().unwrap();
    assert_eq!(maneuvers.len(), times.len(), "{maneuvers:?}");
    for (m, t) in maneuvers.iter().zip(times) {
        let (ts, sigma) = (m["t_s"].as_f64().unwrap(), m["sigma_s"].as_f64().unwrap());
        assert!(
            ((ts - t).abs() < tol_s || sigma > 0.5 * tol_s) && (ts - t).abs() < 4.0 * sigma,
            "{ts} ± {sigma} vs {t}"
        );
        assert_eq!(m["kind"], "roll_reversal");
    }
}

/// The bundled Shuttle-like fixture (L/D 1, bank ±70° with reversals at 250, 500
/// and 750 s) through the binary with the default options (the README's first
/// command on it, with an impact predicted; `--bank auto` fits the bank): three roll reversals, each
/// within 0.25 s (the README's number) and 4 sigma of its time; every segment's
/// bank within 0.11° of the truth's (the README's), and |L/D| within 1 % (the
/// first segment, 250 s in the thin air above 75 km where the lift barely acts,
/// within 4 sigma: its sigma is 2 %).
#[test]
fn the_shuttle_like_fixture_is_fitted_with_its_reversals() {
    // With an impact predicted: its draws of the roll time (near its bound here)
    // fly steps below zero, and a draw whose rolls overlap is rejected.
    let (report, truth) = fixture_fit("shuttle-like", &["--predict-impact", "--samples", "100"]);
    assert!(
        report["impact"].is_object() && report["impact_error"].is_null(),
        "{}",
        report["impact_error"]
    );
    assert_eq!(report["bank"], "free");
    assert_eq!(
        report["bank_choice"]["bank_fitted"], true,
        "{}",
        report["bank_choice"]
    );
    assert_reversals(&report, &[250.0, 500.0, 750.0], 0.25);
    // Its reversals are steps: the rolls come out as short as the track allows.
    assert_eq!(
        report["roll_rate"]["like_a_step"], true,
        "{}",
        report["roll_rate"]
    );
    let segments = report["segments"].as_array().unwrap();
    let true_segments = truth["segments"].as_array().unwrap();
    assert_eq!(segments.len(), true_segments.len());
    for (j, (s, t)) in segments.iter().zip(true_segments).enumerate() {
        let f = |v: &serde_json::Value, k: &str| v[k].as_f64().unwrap();
        assert!(
            (f(s, "bank_deg") - f(t, "bank_deg")).abs() < 0.11,
            "segment {j}: {s}"
        );
        let (ld, ld_true) = (f(s, "lift_to_drag"), f(t, "lift_to_drag"));
        let sigma = s["sigma"]["lift_to_drag"].as_f64().unwrap();
        if j == 0 {
            assert!(
                (ld - ld_true).abs() < 4.0 * sigma,
                "segment 0: {ld} ± {sigma}"
            );
        } else {
            assert!(
                (ld / ld_true - 1.0).abs() < 0.01,
                "segment {j}: {ld} vs {ld_true}"
            );
        }
    }
}

/// The bundled glide fixture (L/D 2.5, bank ±40° with reversals at 600, 1200 and
/// 1800 s) with `--bank free` and the default density correction: its fit
/// stalls with the air's top knots at their bound, and the corrections' restart
/// (docs/model.md, "Least squares") converges it (exit 0) with three roll
/// reversals, each within 4 sigma of its time and the last two within 1 s (the
/// first, at 92 km where the lift barely acts, has a sigma of 0.8 s: 601.03 s
/// flown as rolls, 600.85 s as steps), every segment's |L/D| within 1 %
/// and its bank within 1° of the truth's.
#[test]
fn the_glide_fixture_converges_with_the_density_correction() {
    let (report, truth) = fixture_fit("glide-reversals", &["--bank", "free"]);
    assert_reversals(&report, &[600.0, 1200.0, 1800.0], 1.0);
    let f = |v: &serde_json::Value, k: &str| v[k].as_f64().unwrap();
    for (s, t) in report["segments"]
        .as_array()
        .unwrap()
        .iter()
        .zip(truth["segments"].as_array().unwrap())
    {
        assert!((f(s, "bank_deg") - f(t, "bank_deg")).abs() < 1.0, "{s}");
        assert!(
            (f(s, "lift_to_drag") / f(t, "lift_to_drag") - 1.0).abs() < 0.01,
            "{s}"
        );
    }
}

/// Radar tracks fit banks the same way (nothing in the bank's drivers is
/// position-specific): the thesis-constant vehicle stepping from 0 to 30° of bank
/// at 600 s, flown by the simulator and seen by radar sites placed 1° south of its
/// ground track every 150 s (range, azimuth, elevation; 0.03 km, 0.02°), is
/// written as a CCSDS TDM and read back, is fitted with one bank change within 1 s
/// and 4 sigma of 600 s, of 30° ± 1°; and the impact predicted from it says that
/// it holds the last bank.
#[test]
fn a_radar_tdm_of_a_bank_step_is_fitted_and_its_impact_holds_the_last_bank() {
    use reentry_fit::model::aero::Aero;
    use reentry_fit::synth::{synthesize_radar, RadarSynth};
    let mut s = common::scenario_correct("thesis-constant");
    let base = s.schedule.segments[0].clone();
    s.schedule.segments = vec![
        base.clone(),
        Aero {
            bank_rad: 30f64.to_radians(),
            ..base
        },
    ];
    s.schedule.switch_times_s = vec![600.0];
    let traj = s.fly().unwrap();
    use reentry_fit::model::state::idx;
    let sites = (0..)
        .map(|k| 150.0 * k as f64)
        .take_while(|&t| t < traj.t_end_s())
        .map(|t| {
            let y = traj.state_at(t);
            reentry_fit::geodesy::Site::wgs84(y[idx::LAT] - 1f64.to_radians(), y[idx::LON], 0.0)
        })
        .collect();
    let radar = RadarSynth {
        sites,
        sigma: [0.03, 0.02_f64.to_radians(), 0.02_f64.to_radians(), 1e-3],
        range_rate: false,
        min_elevation_rad: 1.0_f64.to_radians(),
    };
    let mut track = synthesize_radar(&traj, &common::sampling(1.0, 0.0, 7), &radar).unwrap();
    assert!(
        track.points.len() > 1000,
        "{} points seen",
        track.points.len()
    );
    // Through a CCSDS TDM (two-way ranges and angles, reception tags), read back.
    use reentry_fit::ccsds::{sites::NamedSite, tdm};
    track.epoch_utc = Some("2026-12-13T11:15:38.250Z".into());
    let names = tdm::station_names(&track);
    let mut text = Vec::new();
    let write = tdm::TdmWriteOptions {
        vehicle: "BANKED".into(),
        originator: "TEST".into(),
        creation: reentry_fit::ccsds::parse_epoch("2026-12-14T00:00:00", hifitime::TimeScale::UTC)
            .unwrap(),
        comments: vec![],
        encoding: reentry_fit::ccsds::Encoding::Kvn,
    };
    tdm::write_tdm(&track, &names, None, &write, &mut text).unwrap();
    let read = tdm::TdmReadOptions {
        sites: names
            .iter()
            .map(|(n, s)| NamedSite {
                name: n.clone(),
                site: *s,
                sigma: radar.sigma.map(Some),
            })
            .collect(),
        radar_sigma: [None; 4],
        radius_km: traj.earth.radius_km,
        two_way_range: Default::default(),
    };
    let text = String::from_utf8(text).unwrap();
    let track = tdm::parse_tdm(std::path::Path::new("banked.tdm"), &text, &read)
        .unwrap()
        .track;
    let r = fit(&track, &bank_free()).unwrap();
    assert!(r.converged(), "{}", r.convergence.termination);
    let mut report = FitReport::from(&r);
    assert_eq!(report.maneuvers.len(), 1, "{:?}", r.params.switches_s());
    let m = &report.maneuvers[0];
    assert!(
        (m.t_s - 600.0).abs() < 1.0 && (m.t_s - 600.0).abs() < 4.0 * m.sigma_s,
        "t {} ± {}",
        m.t_s,
        m.sigma_s
    );
    assert!(
        (m.bank_change_deg - 30.0).abs() < 1.0,
        "{}",
        m.bank_change_deg
    );
    assert_eq!(m.kind, Some(ManeuverKind::BankChange));
    let impact = reentry_fit::predict_impact(
        &r,
        &reentry_fit::ImpactOptions {
            samples: 0,
            seed: 1,
        },
    );
    report.set_impact(&r, impact);
    assert!(
        report
            .notes
            .iter()
            .any(|n| n.contains("holding the last segment's bank")),
        "{:?}",
        report.notes
    );
}

/// The mix through real air: the thesis-constant vehicle at 20° of bank, its CL
/// stepping from 0.8 to 0.7 at 600 s (|L/D| −12.5 %) and its bank reversing to
/// −20° at 900 s, flown by the Cartesian truth through two NRLMSIS 2.0 profiles
/// (data/atmospheres/) and fitted with `--bank free` and the default density
/// correction, which knows nothing of the table: two maneuvers, each within 1 s
/// and 4 sigma of its time, the first a lift change and the second a roll
/// reversal; every segment's |L/D| within 1 % and its bank within 1°.
#[test]
fn a_lift_step_and_a_reversal_through_nrlmsis_air_are_found() {
    let truth_segments = [(0.8 / 1.3, 20.0), (0.7 / 1.3, 20.0), (0.7 / 1.3, -20.0)];
    for profile in [
        "msis2-2025-04-15-lat+30-lon-150-f130-ap12",
        "msis2-2024-05-11-lat-20-lon+100-f250-ap150",
    ] {
        let mut v = CartesianVehicle::thesis_constant()
            .in_air_table(&common::root().join(format!("data/atmospheres/{profile}.csv")));
        v.bank_deg = 20.0;
        v.cl_steps = vec![(600.0, 0.7)];
        v.bank_steps = vec![(900.0, -20.0)];
        let t = v.fly(122.0, 7.6, -0.01, 57.0, 25.0, -140.0, 0.05, 1.0, 1e9);
        eprintln!("{profile}: the flight ends at {} s", t.last().unwrap()[0]);
        for (seed, r) in fits(&t, 0..3, &bank_free()).iter().enumerate() {
            let what = format!("{profile}, seed {seed}");
            let report = &r.report;
            let times: Vec<(f64, f64)> = report
                .maneuvers
                .iter()
                .map(|m| (m.t_s, m.sigma_s))
                .collect();
            let segs: Vec<(f64, f64)> = report
                .segments
                .iter()
                .map(|s| (s.segment.lift_to_drag, s.segment.bank_deg))
                .collect();
            eprintln!(
                "{what}: {} chi2/dof {:.3}, maneuvers {times:?}, segments {segs:?}, kinds {:?}",
                r.converged,
                report.fit.chi2_reduced,
                report.maneuvers.iter().map(|m| m.kind).collect::<Vec<_>>()
            );
            assert!(r.converged, "{what}: {}", r.termination);
            assert_eq!(times.len(), 2, "{what}: {times:?}");
            for ((ts, sigma), truth_s) in times.iter().zip([600.0, 900.0]) {
                let miss = (ts - truth_s).abs();
                assert!(miss < 1.0 && miss < 4.0 * sigma, "{what}: {ts} ± {sigma}");
            }
            assert_eq!(
                report.maneuvers[0].kind,
                Some(ManeuverKind::LiftChange),
                "{what}"
            );
            assert_eq!(
                report.maneuvers[1].kind,
                Some(ManeuverKind::RollReversal),
                "{what}"
            );
            for (j, ((ld, bank), (ld_true, bank_true))) in
                segs.iter().zip(truth_segments).enumerate()
            {
                assert!(
                    (ld / ld_true - 1.0).abs() < 0.01,
                    "{what}, segment {j}: {ld}"
                );
                assert!(
                    (bank - bank_true).abs() < 1.0,
                    "{what}, segment {j}: {bank}"
                );
            }
        }
    }
}

/// The step model's limit on rolls that take time, measured (ignored: about 2
/// minutes; `cargo test --release --test bank_fit -- --ignored`): a +30 → −30°
/// reversal at 900 s at 5, 10 and 15°/s, 40 seeds each, the default fit with
/// `--roll-rate step`. The default's Mach choice keeps the drift in most of these
/// fits (issue 24), and the drift takes up part of the roll's vertical-lift pulse:
/// the switch lands after the roll's midpoint by a median of 0.08, 0.07 and 0.22 s
/// (0.70, 0.41, 0.30 s without the Mach correction, measured when it was off by
/// default), the 95 % interval holding the midpoint in 29/30, 39/40 and 21/35 of
/// the fits with one maneuver, and a slow roll adds a false lift or drag change in
/// 10 (5°/s), 0 and 5 (15°/s) of 40 (2026-12-25, e6251d1). docs/model.md ("Finite rolls") and the
/// report's note state these numbers; this test fails when they change.
#[test]
#[ignore]
fn a_finite_roll_biases_the_step_model_as_documented() {
    // (rate, median miss s, fewest and most intervals holding the midpoint, most
    // seeds with more than one maneuver)
    let mut measured = Vec::new();
    for (rate, median_s, covered_range, extra_max) in [
        (5.0, 0.08, (25, 30), 14),
        (10.0, 0.07, (35, 40), 3),
        (15.0, 0.22, (16, 26), 9),
    ] {
        let t = truth(30.0, &[(900.0, -30.0)], Some(rate));
        let steps = FitOptions {
            roll_rate: reentry_fit::fit::RollRate::Step,
            ..FitOptions::default()
        };
        let fitted = fits(&t, 0..40, &steps);
        let mut misses = Vec::new();
        let (mut covered, mut extra) = (0, 0);
        for r in &fitted {
            assert!(r.converged, "{rate}: {}", r.termination);
            let m = &r.report.maneuvers;
            if m.len() != 1 {
                extra += 1;
                continue;
            }
            misses.push(m[0].t_s - 900.0);
            if holds_95(&m[0], 900.0) {
                covered += 1;
            }
        }
        misses.sort_by(f64::total_cmp);
        let median = misses[misses.len() / 2];
        eprintln!(
            "{rate} deg/s: median miss {median:+.3} s, 95 % holds the midpoint {covered}/{}, more maneuvers in {extra}/40",
            misses.len()
        );
        measured.push((
            rate,
            median,
            median_s,
            covered,
            covered_range,
            extra,
            extra_max,
        ));
    }
    // Every rate measured before any is judged, so that one run gives the table.
    for (rate, median, median_s, covered, (lo, hi), extra, extra_max) in measured {
        assert!((median - median_s).abs() < 0.1, "{rate}: median {median}");
        assert!(
            (lo..=hi).contains(&covered) && extra <= extra_max,
            "{rate}: {covered}, {extra}"
        );
    }
}

/// Whether maneuver `m`'s 95 % profile interval holds `t_s`.
fn holds_95(m: &reentry_fit::fit::report::ManeuverReport, t_s: f64) -> bool {
    m.interval_95_s
        .is_some_and(|[lo, hi]| lo <= t_s && t_s <= hi)
}

/// The same reversal at 5, 10 and 15°/s flown as rolls by the fit (the default,
/// `--roll-rate free`), 40 seeds each: docs/model.md's table ("Rolls flown by the
/// fit"). The rate's median within 5 % of the truth, the midpoint inside its 95 %
/// interval in at least 36 of 40 (90 %), (t − t_mid)/sigma with an rms in
/// 0.8–1.25, at most one seed with an extra maneuver. Ignored in the suite (2
/// minutes); `rolls_flown_by_the_fit_find_a_slow_reversal` runs 12 of its seeds.
#[test]
#[ignore]
fn rolls_flown_by_the_fit_are_calibrated() {
    for rate in [5.0, 10.0, 15.0] {
        assert_rolls_calibrated(rate, 0..40);
    }
}

/// A slow reversal (+30 → −30° at 5°/s: 12 s), where the step model's interval
/// held the midpoint in 0 of 29 seeds and 11 of 40 had a false extra maneuver:
/// flown as rolls, 12 seeds hold it 90 % of the time or more, with the rate's
/// median within 5 % and no extra maneuver.
#[test]
fn rolls_flown_by_the_fit_find_a_slow_reversal() {
    assert_rolls_calibrated(5.0, 0..12);
}

/// Fits the +30 → −30° reversal at 900 s rolled at `rate_deg_s` over `seeds`
/// with the default options and asserts the calibration of
/// `rolls_flown_by_the_fit_are_calibrated`, scaled to the number of seeds.
fn assert_rolls_calibrated(rate_deg_s: f64, seeds: std::ops::Range<u64>) {
    let n = seeds.clone().count();
    let t = truth(30.0, &[(900.0, -30.0)], Some(rate_deg_s));
    let fitted = fits(&t, seeds, &FitOptions::default());
    let (mut covered, mut extra) = (0, 0);
    let (mut z, mut rates, mut misses) = (Vec::new(), Vec::new(), Vec::new());
    for r in &fitted {
        assert!(r.converged, "{rate_deg_s}: {}", r.termination);
        let m = &r.report.maneuvers;
        if m.len() != 1 {
            extra += 1;
            continue;
        }
        misses.push(m[0].t_s - 900.0);
        z.push((m[0].t_s - 900.0) / m[0].sigma_s);
        if holds_95(&m[0], 900.0) {
            covered += 1;
        }
        let rr = r
            .report
            .roll_rate
            .as_ref()
            .expect("the bank changes flown as rolls");
        assert!(rr.free && !rr.like_a_step, "{rr:?}");
        rates.push(rr.deg_s);
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    let rms = (z.iter().map(|x| x * x).sum::<f64>() / z.len() as f64).sqrt();
    let (rate, miss) = (median(&mut rates), median(&mut misses));
    eprintln!(
        "{rate_deg_s} deg/s: rate {rate:.2} deg/s (median), miss {miss:+.3} s (median), rms (t - t_mid)/sigma {rms:.2}, 95 % holds {covered}/{}, extra maneuvers in {extra}/{n}",
        z.len()
    );
    assert!(
        (rate / rate_deg_s - 1.0).abs() < 0.05,
        "{rate_deg_s}: rate {rate}"
    );
    assert!(extra <= n / 40, "{rate_deg_s}: {extra} extra");
    assert!(
        10 * covered >= 9 * z.len(),
        "{rate_deg_s}: {covered} of {}",
        z.len()
    );
    assert!((0.8..=1.25).contains(&rms), "{rate_deg_s}: rms {rms}");
}

/// A Shuttle-like entry whose 140° reversals take 14 s (10°/s), flown by the
/// Cartesian truth (L/D 1, m/S 360 kg/m², ±70° with reversals at 250, 500 and 750
/// s): the step scan finds each slow reversal as two steps (six maneuvers at the
/// cap, not converged, before the fit flew rolls); flown as rolls and merged
/// (`fit::roll_merge`), three roll reversals, each within 1 s and 4 sigma of its
/// midpoint, the rate within 5 % and 4 sigma of 10°/s, every bank within 1° and
/// |L/D| within 1 % (the first segment's, high in thin air, within 4 sigma; 2
/// seeds).
#[test]
fn a_shuttle_like_entry_with_slow_reversals_is_three_rolls() {
    let mut v = CartesianVehicle::thesis_constant();
    v.mass_per_area_kg_m2 = 360.0;
    (v.cl, v.cd) = (0.84, 0.84);
    v.bank_deg = 70.0;
    v.bank_steps = vec![(250.0, -70.0), (500.0, 70.0), (750.0, -70.0)];
    v.roll_rate_deg_s = Some(10.0);
    let t = v.fly(122.0, 7.6, -0.01, 57.0, 25.0, -140.0, 0.05, 1.0, 1e9);
    for (seed, r) in fits(&t, 0..2, &FitOptions::default()).iter().enumerate() {
        assert!(r.converged, "seed {seed}: {}", r.termination);
        let rep = &r.report;
        let times: Vec<f64> = rep.maneuvers.iter().map(|m| m.t_s).collect();
        assert_eq!(times.len(), 3, "seed {seed}: {times:?}");
        for (m, t) in rep.maneuvers.iter().zip([250.0, 500.0, 750.0]) {
            let miss = (m.t_s - t).abs();
            assert!(
                miss < 1.0 && miss < 4.0 * m.sigma_s,
                "seed {seed}: {times:?}"
            );
            assert_eq!(m.kind, Some(ManeuverKind::RollReversal), "seed {seed}");
        }
        let rate = rep.roll_rate.as_ref().expect("rolls flown");
        eprintln!(
            "seed {seed}: reversals at {times:.3?}, rate {:.3} ± {:.3} deg/s",
            rate.deg_s, rate.sigma_deg_s
        );
        let off = (rate.deg_s - 10.0).abs();
        assert!(
            off < 0.5 && off < 4.0 * rate.sigma_deg_s,
            "seed {seed}: {rate:?}"
        );
        for (j, (s, bank)) in rep
            .segments
            .iter()
            .zip([70.0, -70.0, 70.0, -70.0])
            .enumerate()
        {
            assert!(
                (s.segment.bank_deg - bank).abs() < 1.0,
                "seed {seed}: {s:?}"
            );
            // The first segment flies 250 s above 75 km, where the lift barely
            // acts: its |L/D| within 4 sigma (its sigma near 2 %).
            let off = (s.segment.lift_to_drag - 1.0).abs();
            let tol = if j == 0 {
                4.0 * s.sigma.lift_to_drag
            } else {
                0.01
            };
            assert!(off < tol, "seed {seed}: {s:?}");
        }
    }
}
