//! Recovery of planted truths from noisy synthetic tracks (issue 3). Every track is
//! made here from a seed; nothing is tuned to a fixture.

use reentry_fit::model::Aero;
use std::path::Path;

use rayon::prelude::*;
use reentry_fit::fit::{fit_track, FitOptions, FitResult};
use reentry_fit::model::HeadingRate;
use reentry_fit::scenario::Scenario;
use reentry_fit::synth::{synthesize, SynthOptions};
use reentry_fit::trajectory::Trajectory;

fn flight(name: &str) -> Trajectory {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("data/scenarios/{name}.toml"));
    let mut s = Scenario::load(&path).unwrap();
    s.propagator.heading_rate = HeadingRate::Correct;
    s.fly().unwrap()
}

fn fit(
    traj: &Trajectory,
    dt_s: f64,
    sigma_km: f64,
    seed: u64,
    t_start_s: Option<f64>,
) -> FitResult {
    let track = synthesize(
        traj,
        &SynthOptions {
            dt_s,
            sigma_km,
            seed,
            t_start_s,
            t_end_s: None,
        },
    );
    fit_track(&track, &FitOptions::default()).unwrap()
}

const MARV_SWITCHES: [f64; 3] = [400.0, 800.0, 1200.0];

/// (L/D, beta) of each true segment of a flight.
fn true_segments(traj: &Trajectory) -> Vec<(f64, f64)> {
    traj.schedule
        .segments
        .iter()
        .map(|a| {
            (
                a.lift_to_drag(),
                a.ballistic_coefficient_kg_m2(traj.vehicle.mass_per_area_kg_m2),
            )
        })
        .collect()
}

#[test]
fn marv_1hz_ten_seeds_three_maneuvers_within_half_a_second_and_one_percent() {
    let traj = flight("thesis-marv");
    let truth = true_segments(&traj);
    let fails: Vec<String> = (1..=10u64)
        .into_par_iter()
        .filter_map(|seed| {
            let r = fit(&traj, 1.0, 0.05, seed, None);
            let p = &r.params;
            if !r.converged() || p.switches_s().len() != 3 {
                return Some(format!(
                    "seed {seed}: converged {}, switches {:?}",
                    r.converged(),
                    p.switches_s()
                ));
            }
            for (k, (&t, &t0)) in p.switches_s().iter().zip(&MARV_SWITCHES).enumerate() {
                if (t - t0).abs() > 0.5 {
                    return Some(format!("seed {seed}: switch {k} at {t}"));
                }
            }
            for (j, (&Aero { cl, cd, .. }, &(ld, beta))) in
                p.schedule.segments.iter().zip(&truth).enumerate()
            {
                let ld_fit = cl / cd;
                let beta_fit = r.propagator.vehicle.mass_per_area_kg_m2 / cd;
                if ((ld_fit - ld) / ld).abs() > 0.01 || ((beta_fit - beta) / beta).abs() > 0.01 {
                    return Some(format!(
                        "seed {seed}: segment {j} L/D {ld_fit} beta {beta_fit}"
                    ));
                }
            }
            None
        })
        .collect();
    assert!(fails.is_empty(), "{fails:#?}");
}

#[test]
fn constant_1hz_twenty_seeds_no_false_maneuver_in_nineteen() {
    let traj = flight("thesis-constant");
    let with_maneuver: Vec<u64> = (1..=20u64)
        .into_par_iter()
        .filter(|&seed| {
            let r = fit(&traj, 1.0, 0.05, seed, None);
            assert!(r.converged(), "seed {seed} did not converge");
            !r.params.switches_s().is_empty()
        })
        .collect();
    eprintln!("false maneuvers in seeds {with_maneuver:?}");
    assert!(
        with_maneuver.len() <= 1,
        "false maneuvers in seeds {with_maneuver:?}"
    );
}

#[test]
fn marv_sparse_5s_noisy_partial_track_finds_three_maneuvers_within_3s() {
    let traj = flight("thesis-marv");
    for seed in 1..=3u64 {
        let r = fit(&traj, 5.0, 0.2, seed, Some(100.0));
        let p = &r.params;
        assert!(r.converged(), "seed {seed}");
        assert_eq!(p.switches_s().len(), 3, "seed {seed}: {:?}", p.switches_s());
        for (&t, &t0) in p.switches_s().iter().zip(&MARV_SWITCHES) {
            assert!(
                (t - t0).abs() < 3.0,
                "seed {seed}: switch at {t}, true {t0}"
            );
        }
    }
}

#[test]
fn first_switch_sigma_is_calibrated_over_forty_seeds() {
    let traj = flight("thesis-marv");
    let z: Vec<f64> = (1..=40u64)
        .into_par_iter()
        .map(|seed| {
            let r = fit(&traj, 1.0, 0.05, seed, None);
            assert_eq!(r.params.switches_s().len(), 3, "seed {seed}");
            let k = r.params.col_switch(0);
            (r.params.switches_s()[0] - 400.0) / r.sigma_of(k)
        })
        .collect();
    let inside = z.iter().filter(|v| v.abs() <= 2.0).count();
    let rms = (z.iter().map(|v| v * v).sum::<f64>() / z.len() as f64).sqrt();
    eprintln!("first switch: {inside}/40 within 2 sigma, rms of error/sigma {rms:.3}");
    assert!(
        (34..=40).contains(&inside),
        "{inside}/40 within 2 sigma: {z:?}"
    );
}

#[test]
fn sigma_is_estimated_when_the_track_gives_none() {
    let traj = flight("thesis-constant");
    let mut track = synthesize(
        &traj,
        &SynthOptions {
            dt_s: 2.0,
            sigma_km: 0.08,
            seed: 7,
            t_start_s: None,
            t_end_s: None,
        },
    );
    for p in &mut track.points {
        p.sigma_h_km = None;
        p.sigma_v_km = None;
    }
    let r = fit_track(&track, &FitOptions::default()).unwrap();
    let est = r.goodness.sigma_estimate_km.expect("an estimate");
    assert!((est - 0.08).abs() < 0.004, "estimated sigma {est}");
    assert!(r.params.switches_s().is_empty());
    // The covariance is scaled by the estimate: L/D sigma as with the true sigma.
    let with_sigma = fit_track(
        &track,
        &FitOptions {
            sigma_km: Some(0.08),
            ..FitOptions::default()
        },
    )
    .unwrap();
    let (a, b) = (
        r.sigma_of(r.params.col_cd(0)),
        with_sigma.sigma_of(with_sigma.params.col_cd(0)),
    );
    assert!((a / b - 1.0).abs() < 0.05, "cd sigma {a} vs {b}");
}
