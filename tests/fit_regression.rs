//! Recovery of planted truths from noisy synthetic tracks (issue 3). Every track is
//! made here from a seed; nothing is tuned to a fixture.

mod common;

use common::{flight, recovery_misses, sampling};
use rayon::prelude::*;
use reentry_fit::fit::{fit, DensityCorrectionOptions, FitOptions, FitResult};
use reentry_fit::synth::{synthesize, SynthOptions};
use reentry_fit::trajectory::Trajectory;

fn fit_sampled(
    traj: &Trajectory,
    dt_s: f64,
    sigma_km: f64,
    seed: u64,
    t_start_s: Option<f64>,
) -> FitResult {
    let track = synthesize(
        traj,
        &SynthOptions {
            t_start_s,
            ..sampling(dt_s, sigma_km, seed)
        },
    )
    .expect("synthesizes");
    fit(&track, &FitOptions::default()).unwrap()
}

/// With the density correction on (the default), L/D and the switch times are
/// what the data say, and beta is known only as well as the air's prior allows
/// (issue 12, item 4): within 3 of its reported sigma. With the correction off
/// (the thesis's pure model, whose air the flight is), beta within 1 %.
#[test]
fn marv_1hz_ten_seeds_three_maneuvers_within_half_a_second_and_one_percent() {
    let traj = flight("thesis-marv");
    let ms = traj.vehicle.mass_per_area_kg_m2;
    let fails: Vec<String> = (1..=10u64)
        .into_par_iter()
        .flat_map_iter(|seed| {
            let mut misses = Vec::new();
            for correction in [true, false] {
                let opts = FitOptions {
                    density_correction: if correction {
                        DensityCorrectionOptions::default()
                    } else {
                        DensityCorrectionOptions::off()
                    },
                    ..FitOptions::default()
                };
                let r = fit_with(&traj, seed, &opts);
                let tag = if correction { "on" } else { "off" };
                misses.extend(
                    recovery_misses(&r, &traj, 0.5, 0.0, 0.01)
                        .into_iter()
                        .map(|m| format!("correction {tag}: {m}")),
                );
                for (j, a) in traj
                    .schedule
                    .segments
                    .iter()
                    .enumerate()
                    .take(r.params.n_segments())
                {
                    let beta = a.ballistic_coefficient_kg_m2(ms);
                    let fitted = r
                        .params
                        .aero(j)
                        .ballistic_coefficient_kg_m2(r.propagator.vehicle.mass_per_area_kg_m2);
                    let sigma = r.segment_sigmas(j).ballistic_coefficient_kg_m2;
                    let bad = if correction {
                        (fitted - beta).abs() > 3.0 * sigma
                    } else {
                        (fitted / beta - 1.0).abs() > 0.01
                    };
                    if bad {
                        misses.push(format!(
                            "correction {tag}: segment {j}: beta {fitted} +- {sigma}, true {beta}"
                        ));
                    }
                }
            }
            misses.into_iter().map(move |m| format!("seed {seed}: {m}"))
        })
        .collect();
    assert!(fails.is_empty(), "{fails:#?}");
}

fn fit_with(traj: &Trajectory, seed: u64, opts: &FitOptions) -> FitResult {
    fit(
        &synthesize(traj, &sampling(1.0, 0.05, seed)).expect("synthesizes"),
        opts,
    )
    .unwrap()
}

/// docs/measurements.md's claim: no false maneuver in 20 seeds of the quiet vehicle.
#[test]
fn constant_1hz_twenty_seeds_no_false_maneuver() {
    let traj = flight("thesis-constant");
    let with_maneuver: Vec<u64> = (1..=20u64)
        .into_par_iter()
        .filter(|&seed| {
            let r = fit_sampled(&traj, 1.0, 0.05, seed, None);
            assert!(r.converged(), "seed {seed} did not converge");
            !r.params.switches_s().is_empty()
        })
        .collect();
    assert!(
        with_maneuver.is_empty(),
        "false maneuvers in seeds {with_maneuver:?}"
    );
}

#[test]
fn marv_sparse_5s_noisy_partial_track_finds_three_maneuvers_within_3s() {
    let traj = flight("thesis-marv");
    for seed in 1..=3u64 {
        let r = fit_sampled(&traj, 5.0, 0.2, seed, Some(100.0));
        let misses = recovery_misses(&r, &traj, 3.0, 0.0, 0.05);
        assert!(misses.is_empty(), "seed {seed}: {misses:?}");
    }
}

/// The switch times' sigmas are honest, from both sides: over 100 seeds and the
/// three switches, the rms of error/sigma lies in [0.8, 1.25] and the 2-sigma
/// interval covers the truth in 90 to 99 % of the cases (a sigma too large fails as
/// surely as one too small).
#[test]
fn switch_sigmas_are_calibrated_over_a_hundred_seeds() {
    let traj = flight("thesis-marv");
    let truth = traj.schedule.switch_times_s.clone();
    let z: Vec<f64> = (1..=100u64)
        .into_par_iter()
        .flat_map_iter(|seed| {
            let r = fit_sampled(&traj, 1.0, 0.05, seed, None);
            assert_eq!(r.params.switches_s().len(), 3, "seed {seed}");
            let p = r.params.clone();
            let truth = truth.clone();
            (0..3).map(move |k| (p.switches_s()[k] - truth[k]) / r.sigma_of(p.col_switch(k)))
        })
        .collect();
    let inside = z.iter().filter(|v| v.abs() <= 2.0).count() as f64 / z.len() as f64;
    let rms = (z.iter().map(|v| v * v).sum::<f64>() / z.len() as f64).sqrt();
    eprintln!(
        "switch times: {:.1} % within 2 sigma, rms of error/sigma {rms:.3} ({} cases)",
        100.0 * inside,
        z.len()
    );
    assert!((0.8..=1.25).contains(&rms), "rms of error/sigma {rms}");
    assert!(
        (0.90..=0.99).contains(&inside),
        "coverage of 2 sigma {inside}"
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
    )
    .expect("synthesizes");
    for p in &mut track.points {
        p.sigma_h_km = None;
        p.sigma_v_km = None;
    }
    let r = fit(&track, &FitOptions::default()).unwrap();
    let est = r.goodness.sigma_estimate_km.expect("an estimate");
    assert!((est - 0.08).abs() < 0.004, "estimated sigma {est}");
    assert!(r.params.switches_s().is_empty());
    // The covariance is scaled by the estimate: L/D sigma as with the true sigma.
    let with_sigma = fit(
        &track,
        &FitOptions {
            sigma_km: Some(0.08),
            ..FitOptions::default()
        },
    )
    .unwrap();
    let (a, b) = (
        r.sigma_of(r.params.col_ln_cd(0)),
        with_sigma.sigma_of(with_sigma.params.col_ln_cd(0)),
    );
    assert!((a / b - 1.0).abs() < 0.05, "cd sigma {a} vs {b}");
}
