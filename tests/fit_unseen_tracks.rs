//! Tracks unlike the fixtures (from a review as a new user would make them): other
//! entry points and headings, switch times off any grid, many maneuvers, a 0.5 %
//! L/D change. Each is written here, flown, sampled with a seed and fitted.

mod common;

use reentry_fit::model::Aero;
use std::path::Path;

use reentry_fit::fit::{fit, FitOptions};
use reentry_fit::scenario::Scenario;
use reentry_fit::synth::{synthesize, SynthOptions};

/// A scenario over the thesis vehicle from `initial` (TOML lines) with segments
/// `(start_s, cl, cd)` (the first start ignored).
fn scenario(initial: &str, segments: &[(f64, f64, f64)]) -> Scenario {
    let mut text = format!("[initial]\n{initial}\n[vehicle]\nmass_kg = 4536.0\narea_m2 = 18.73\n");
    for (i, &(t, cl, cd)) in segments.iter().enumerate() {
        text += "[[segments]]\n";
        if i > 0 {
            text += &format!("start_s = {t}\n");
        }
        text += &format!("cl = {cl}\ncd = {cd}\n");
    }
    Scenario::parse(Path::new("test.toml"), &text).unwrap()
}

const THESIS_ENTRY: &str = "alt_km = 122.0\nv_km_s = 7.6\ngamma_rad = -0.01\npsi_deg = 57.0\nlat_deg = 25.0\nlon_deg = -140.0";

/// Fits and checks: the switch count, each switch within `3 sigma + slack_s` of the
/// truth, and each segment's L/D within 3 sigma or `rel` relative.
fn check(s: &Scenario, dt_s: f64, sigma_km: f64, seed: u64, slack_s: f64, rel: f64) {
    let traj = s.fly().unwrap();
    let track = synthesize(
        &traj,
        &SynthOptions {
            dt_s,
            sigma_km,
            seed,
            t_start_s: None,
            t_end_s: None,
        },
    )
    .expect("synthesizes");
    let r = fit(&track, &FitOptions::default()).unwrap();
    let p = &r.params;
    let truth = &traj.schedule;
    assert!(r.converged(), "seed {seed}: {}", r.convergence.termination);
    assert_eq!(
        p.switches_s().len(),
        truth.switch_times_s.len(),
        "seed {seed}: {:?}",
        p.switches_s()
    );
    for (k, (&t, &t0)) in p.switches_s().iter().zip(&truth.switch_times_s).enumerate() {
        let sig = r.sigma_of(p.col_switch(k));
        assert!(
            (t - t0).abs() <= 3.0 * sig + slack_s,
            "seed {seed}: switch {k} at {t} ± {sig}, true {t0}"
        );
    }
    for (j, (&Aero { cl, cd, .. }, a)) in
        p.schedule.segments.iter().zip(&truth.segments).enumerate()
    {
        let (ld, ld0) = (cl / cd, a.lift_to_drag());
        let sig = r.segment_sigmas(j).lift_to_drag;
        assert!(
            (ld - ld0).abs() <= 3.0 * sig || (ld / ld0 - 1.0).abs() <= rel,
            "seed {seed}: segment {j} L/D {ld} ± {sig}, true {ld0}"
        );
    }
}

#[test]
fn five_maneuvers_150_s_apart_off_grid() {
    let s = scenario(
        THESIS_ENTRY,
        &[
            (0.0, 0.8, 1.3),
            (450.7, 0.655, 0.892),
            (600.1, 0.9, 1.1),
            (750.9, 0.4, 0.6),
            (900.2, 1.0, 0.8),
            (1050.6, 0.8, 1.3),
        ],
    );
    for seed in [1, 2] {
        check(&s, 1.0, 0.2, seed, 0.5, 0.01);
    }
}

#[test]
fn southern_entry_heading_200_deg_with_three_maneuvers() {
    let s = scenario(
        "alt_km = 122.0\nv_km_s = 7.6\ngamma_rad = -0.01\npsi_deg = 200.0\nlat_deg = -40.0\nlon_deg = 20.0",
        &[(0.0, 0.8, 1.3), (437.3, 0.336, 0.244), (911.77, 0.655, 0.892), (1200.0, 0.8, 1.3)],
    );
    check(&s, 1.0, 0.1, 3, 0.5, 0.01);
}

#[test]
fn half_percent_lift_to_drag_change_is_found() {
    let s = scenario(THESIS_ENTRY, &[(0.0, 0.8, 1.3), (500.0, 0.804, 1.3)]);
    for seed in [1, 2, 3] {
        check(&s, 1.0, 0.05, seed, 5.0, 0.002);
    }
}

#[test]
fn steep_fast_entry_without_maneuver() {
    let s = scenario(
        "alt_km = 120.0\nv_km_s = 6.5\ngamma_deg = -2.0\npsi_deg = 10.0\nlat_deg = 60.0\nlon_deg = 179.0",
        &[(0.0, 0.3, 1.0)],
    );
    for seed in [1, 2, 3] {
        check(&s, 1.0, 0.1, seed, 0.0, 0.01);
    }
}
