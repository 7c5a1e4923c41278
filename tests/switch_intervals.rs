//! Issue 16: the switch times' profile-likelihood intervals are calibrated at every
//! size of maneuver, on tracks of a truth the fit did not make (an inertial
//! Cartesian flight with fixed-step RK4, `common::cartesian`), and the probability
//! of detection against the size (docs/measurements.md's figure and table).
mod common;

use common::cartesian::{noisy_track, CartesianVehicle};
use rayon::prelude::*;
use reentry_fit::fit::{fit, FitOptions};
use reentry_fit::model::state::idx;
use reentry_fit::plot::detection_plots::{detection_probability, DetectionRate};
use reentry_fit::plot::Format;

/// The maneuver: a step of CL at this time (s), CD unchanged.
const T_SWITCH_S: f64 = 650.0;
const SIGMA_KM: f64 = 0.05;

/// The thesis-constant vehicle with CL stepped by `step_rel` at 650 s, sampled at
/// 1 Hz to the ground (RK4 steps of 0.05 s).
fn truth(step_rel: f64) -> Vec<[f64; 4]> {
    let mut v = CartesianVehicle::thesis_constant();
    if step_rel != 0.0 {
        v.cl_steps.push((T_SWITCH_S, v.cl * (1.0 + step_rel)));
    }
    v.fly(122.0, 7.6, -0.01, 57.0, 25.0, -140.0, 0.05, 1.0, 1e9)
}

/// What one fit found: the switches, and of the one nearest the truth its time,
/// curvature sigma and profile intervals.
#[derive(Clone, Copy, Debug)]
struct Found {
    switches: usize,
    t_s: f64,
    sigma_s: f64,
    i95: [f64; 2],
    i68: [f64; 2],
}

fn fit_seeds(step_rel: f64, seeds: std::ops::RangeInclusive<u64>) -> Vec<Found> {
    let t = truth(step_rel);
    seeds
        .into_par_iter()
        .map(|seed| {
            let r = fit(
                &noisy_track(&t, SIGMA_KM, seed, 6378.0),
                &FitOptions::default(),
            )
            .unwrap();
            assert!(
                r.converged(),
                "step {step_rel} seed {seed}: {}",
                r.convergence.termination
            );
            let p = &r.params;
            let sw = p.switches_s();
            let Some(k) = (0..sw.len()).min_by(|&a, &b| {
                (sw[a] - T_SWITCH_S)
                    .abs()
                    .total_cmp(&(sw[b] - T_SWITCH_S).abs())
            }) else {
                return Found {
                    switches: 0,
                    t_s: f64::NAN,
                    sigma_s: f64::NAN,
                    i95: [0.0; 2],
                    i68: [0.0; 2],
                };
            };
            let q = r.switch_profiles[k].expect("a detected switch has a profile");
            assert!(q.interval_95_s[0] <= q.interval_68_s[0] && q.interval_68_s[0] <= sw[k]);
            assert!(sw[k] <= q.interval_68_s[1] && q.interval_68_s[1] <= q.interval_95_s[1]);
            Found {
                switches: sw.len(),
                t_s: sw[k],
                sigma_s: r.sigma_of(p.col_switch(k)),
                i95: q.interval_95_s,
                i68: q.interval_68_s,
            }
        })
        .collect()
}

#[test]
fn the_cartesian_truth_agrees_with_the_simulator() {
    // Two formulations of one flight (the nine states with DOPRI5 at 1e-7, inertial
    // Cartesian with RK4 at 0.05 s) agree to metres: the calibration's truth is the
    // model's physics, not its code.
    let t = truth(0.0);
    let traj = common::flight("thesis-constant");
    let mut worst_km = 0.0_f64;
    for &[ts, lat, lon, alt] in t.iter().filter(|p| p[0] <= traj.t_end_s()) {
        let y = traj.state_at(ts);
        let r = 6378.0 + alt;
        let d = ((y[idx::LAT] - lat) * r)
            .hypot((y[idx::LON] - lon) * r * lat.cos())
            .hypot(y[idx::H] - alt);
        worst_km = worst_km.max(d);
    }
    assert!(t.len() > 1400, "{} samples", t.len());
    assert!(worst_km < 0.005, "the formulations differ by {worst_km} km");
}

/// Sizes of the CL step (relative): near the detection limit (found in about
/// two-thirds of tracks at 1 Hz and 0.05 km), twice and eight times it.
const CALIBRATION_SIZES: [f64; 3] = [2.8e-4, 5.6e-4, 2.24e-3];
/// Seeds per size: with 100, a calibrated 95 % interval covers 90 to 99 of them
/// with probability 0.97 (binomial), 20 would give 18 or 19 only 57 % of the time.
const CALIBRATION_SEEDS: u64 = 100;

#[test]
fn switch_time_intervals_are_calibrated_at_every_size_and_detection_probability() {
    let mut rows = Vec::new();
    let mut rates = Vec::new();
    let mut misses = Vec::new();
    for &step in &[0.0, 1.4e-4, 2.8e-4, 4.0e-4, 5.6e-4, 1.12e-3, 2.24e-3] {
        let calibrate = CALIBRATION_SIZES.contains(&step);
        let seeds = if calibrate { CALIBRATION_SEEDS } else { 40 };
        let found = fit_seeds(step, 1..=seeds);
        let det: Vec<&Found> = found.iter().filter(|f| f.switches > 0).collect();
        rates.push(DetectionRate {
            size: 100.0 * step,
            found: det.len(),
            tracks: found.len(),
        });
        if step == 0.0 {
            // The documented false-alarm rate: 1e-3 per track (family-wise).
            assert_eq!(det.len(), 0, "false maneuvers in 40 quiet tracks");
            continue;
        }
        if det.is_empty() {
            rows.push(format!(
                "| {:.3} % | 0/{} | | | | | |",
                100.0 * step,
                found.len()
            ));
            continue;
        }
        let extra = det.iter().filter(|f| f.switches > 1).count();
        let inside = |i: [f64; 2]| i[0] <= T_SWITCH_S && T_SWITCH_S <= i[1];
        let n = det.len() as f64;
        let c95 = det.iter().filter(|f| inside(f.i95)).count() as f64 / n;
        let c68 = det.iter().filter(|f| inside(f.i68)).count() as f64 / n;
        let curv = det
            .iter()
            .filter(|f| (f.t_s - T_SWITCH_S).abs() <= 1.96 * f.sigma_s)
            .count() as f64
            / n;
        let rms = (det
            .iter()
            .map(|f| (f.t_s - T_SWITCH_S).powi(2))
            .sum::<f64>()
            / n)
            .sqrt();
        let half95 = det.iter().map(|f| 0.5 * (f.i95[1] - f.i95[0])).sum::<f64>() / n;
        let row = format!(
            "| {:.3} % | {}/{} | {rms:.1} s | {:.0} % | {:.0} % | {:.0} % | {half95:.1} s |",
            100.0 * step,
            det.len(),
            found.len(),
            100.0 * curv,
            100.0 * c95,
            100.0 * c68
        );
        eprintln!("{row} (extra switches in {extra})");
        rows.push(row);
        assert!(extra <= 1, "step {step}: a second switch in {extra} tracks");
        if calibrate {
            assert!(det.len() >= 50, "step {step}: found in {} only", det.len());
            if !(0.90..=0.99).contains(&c95) {
                misses.push(format!("step {step}: 95 % interval covers {c95:.3}"));
            }
            if !(0.55..=0.80).contains(&c68) {
                misses.push(format!("step {step}: 68 % interval covers {c68:.3}"));
            }
        }
    }
    // Detection is monotone in size (within a track's worth of noise), certain at
    // eight times the limit.
    for w in rates.windows(2) {
        assert!(
            w[1].probability() + 2.0 * w[1].sigma() >= w[0].probability(),
            "{rates:?}"
        );
    }
    assert_eq!(rates.last().unwrap().probability(), 1.0, "{rates:?}");
    // docs/measurements.md's reading of the curve: 0.014 % never found, 0.028 % about two
    // times in three, 0.04 % and more every time.
    let pd = |size: f64| {
        rates
            .iter()
            .find(|r| (r.size - size).abs() < 1e-9)
            .map(DetectionRate::probability)
            .unwrap()
    };
    assert_eq!(pd(0.014), 0.0, "{rates:?}");
    assert!((0.5..=0.8).contains(&pd(0.028)), "{rates:?}");
    assert!(
        rates
            .iter()
            .filter(|r| r.size >= 0.04 - 1e-9)
            .all(|r| r.probability() == 1.0),
        "{rates:?}"
    );
    let fig = detection_probability(
        "detection-probability",
        "Thesis vehicle, 1 Hz positions, sigma 0.05 km: a CL step at 650 s (p(false alarm) 1e-3)",
        "CL step (%)",
        &rates,
        1e-3,
    );
    let out = common::root().join("target/issue16");
    std::fs::create_dir_all(&out).unwrap();
    let written = fig.write(&out, Format::Png).unwrap();
    assert!(std::fs::metadata(&written[0]).unwrap().len() > 10_000);
    std::fs::write(out.join("calibration.md"), rows.join("\n") + "\n").unwrap();
    if std::env::var_os("REENTRY_FIT_WRITE_DOCS").is_some() {
        fig.write(&common::root().join("docs"), Format::Png)
            .unwrap();
    }
    assert!(misses.is_empty(), "{misses:?}");
}
