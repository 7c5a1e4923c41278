//! Smooth aerodynamics (issue 12, item 5): vehicles whose CD drifts by ±5 % with
//! Mach number over the flight (`cd_mach` tables, flown by the simulator with the
//! exact US76 speed of sound), fitted with and without the Mach correction. The
//! truth's drift is a natural cubic spline in Mach through four points; the fit's
//! is cubic B-splines in ln(Mach) on its own grid: another function family.

mod common;

use common::{recovery_misses, root, sampling};
use reentry_fit::fit::aero::{factor_at, flown_lift_to_drag};
use reentry_fit::fit::{fit, FitOptions, FitResult, MachCorrectionOptions};
use reentry_fit::model::state::idx;
use reentry_fit::scenario::Scenario;
use reentry_fit::synth::synthesize;
use reentry_fit::trajectory::Trajectory;

/// The drift of issue 12: CD 5 % up at Mach 1, 5 % down at Mach 26.
const CD_MACH: &str = "cd_mach = [[1.0, 1.05], [8.0, 1.0], [16.0, 0.97], [26.0, 0.95]]";

/// A bundled scenario whose every segment carries [`CD_MACH`].
fn drifting(name: &str) -> Scenario {
    drifting_through(name, None)
}

/// [`drifting`], flown through the bundled table atmosphere `profile` if given
/// (its temperature gives the truth's speed of sound; the fit's is US76's).
fn drifting_through(name: &str, profile: Option<&str>) -> Scenario {
    let path = root().join(format!("data/scenarios/{name}.toml"));
    let text = std::fs::read_to_string(&path).unwrap();
    let mut out = String::new();
    let mut skipping = false;
    for line in text.lines() {
        if line.trim_start().starts_with('[') {
            skipping = profile.is_some() && line.trim() == "[atmosphere]";
        }
        if skipping {
            continue;
        }
        out += line;
        out.push('\n');
        if line.trim_start().starts_with("cd =") {
            out += CD_MACH;
            out.push('\n');
        }
    }
    if let Some(p) = profile {
        let file = root().join(format!("data/atmospheres/{p}.csv"));
        out += &format!(
            "[atmosphere]\nmodel = \"table\"\nfile = \"{}\"\n",
            file.display()
        );
    }
    Scenario::parse(&path, &out).unwrap()
}

/// How a test fits the Mach correction.
#[derive(Clone, Copy, Debug)]
enum Mach {
    Off,
    On,
    /// `--mach-correction auto`.
    Auto,
}

/// A fit of `traj` sampled at 1 Hz with 0.05 km noise (`seed`).
fn fit_seed(traj: &Trajectory, seed: u64, mach: Mach) -> FitResult {
    let track = synthesize(traj, &sampling(1.0, 0.05, seed)).expect("synthesizes");
    let opts = FitOptions {
        mach_correction: MachCorrectionOptions {
            enabled: matches!(mach, Mach::On),
            auto: matches!(mach, Mach::Auto),
            ..MachCorrectionOptions::default()
        },
        ..FitOptions::default()
    };
    fit(&track, &opts).unwrap()
}

/// The truth's Mach number at `t_s` (the simulator's: US76 speed of sound).
fn true_mach(traj: &Trajectory, t_s: f64) -> f64 {
    let x = traj.state_at(t_s);
    x[idx::V] * 1e3 / traj.earth.atmosphere.speed_of_sound_m_s(x[idx::H])
}

/// The truth's CD factor at Mach `mach`.
fn true_cd_factor(traj: &Trajectory, mach: f64) -> f64 {
    traj.schedule.segments[0].mach.as_ref().unwrap().at(mach).1
}

/// The mean over segment `j`'s span of the L/D the truth flew.
fn true_flown_lift_to_drag(traj: &Trajectory, t0_s: f64, t1_s: f64) -> f64 {
    let n = 200;
    (0..n)
        .map(|i| {
            let t = t0_s + (i as f64 + 0.5) * (t1_s - t0_s) / n as f64;
            traj.aero_at(t).lift_to_drag() / true_cd_factor(traj, true_mach(traj, t))
        })
        .sum::<f64>()
        / n as f64
}

/// A vehicle that never maneuvers but whose CD drifts ±5 % with Mach: without the
/// Mach correction the fit reports a staircase of L/D steps; with it, none (issue
/// 12, item 5). `auto` fits both and keeps the one with the correction in 4 of the
/// 5 seeds (in seed 4 the staircase's chi2 is lower).
#[test]
fn a_drifting_quiet_vehicle_makes_no_false_maneuver_with_the_mach_correction() {
    let traj = drifting("thesis-constant").fly().unwrap();
    let mut auto_clean = 0;
    for seed in 1..=5 {
        let on = fit_seed(&traj, seed, Mach::On);
        assert!(on.converged(), "seed {seed}");
        assert!(
            on.params.switches_s().is_empty(),
            "seed {seed}: false maneuvers at {:?} with the Mach correction",
            on.params.switches_s()
        );
        assert!(
            on.chi2_reduced() < 1.1,
            "seed {seed}: {}",
            on.chi2_reduced()
        );
        let auto = fit_seed(&traj, seed, Mach::Auto);
        let choice = auto.mach_choice.clone().expect("auto records its choice");
        eprintln!(
            "seed {seed}: with the correction chi2/dof {:.3}, 0 switches; auto: {} switches ({})",
            on.chi2_reduced(),
            auto.params.switches_s().len(),
            choice.reason
        );
        // What the correction is for: without it, a staircase of 5 (docs/measurements.md).
        assert!(
            choice.without.maneuvers >= 5,
            "seed {seed}: {}",
            choice.reason
        );
        auto_clean += usize::from(auto.params.switches_s().is_empty());
    }
    assert!(auto_clean >= 4, "auto clean in {auto_clean} of 5");
}

/// The drift in real air: the drifting quiet vehicle flown through an NRLMSIS
/// profile, fitted with exponential air and its density correction, and the Mach
/// correction on or left to the data (`auto`), on a speed of sound that is not the
/// truth's: no false maneuver in 3 of 3 seeds either way (without the Mach
/// correction, 5 each).
#[test]
fn a_drifting_vehicle_in_real_air_makes_no_false_maneuver() {
    let s = drifting_through(
        "thesis-constant",
        Some("msis2-2025-10-05-lat-45-lon-70-f160-ap20"),
    );
    let traj = s.fly().unwrap();
    for seed in 1..=3 {
        for mach in [Mach::On, Mach::Auto] {
            let r = fit_seed(&traj, seed, mach);
            assert!(r.converged(), "seed {seed} {mach:?}");
            assert!(
                r.params.switches_s().is_empty(),
                "seed {seed} {mach:?}: false maneuvers at {:?}",
                r.params.switches_s()
            );
        }
    }
}

/// The fitted L/D factor against Mach is the truth's, relative to the anchor,
/// within 3 sigma and 0.2 % wherever the data constrain it: the 0.2 % is the
/// fit's B-splines (knots a factor of four apart in Mach) against the truth's
/// natural spline in Mach, which the data resolve where they pin the factor to
/// 0.02 %. (The CD factor alone is not observable: its common part with the
/// density correction is a trade.)
#[test]
fn the_fitted_lift_to_drag_drift_is_the_vehicles() {
    let traj = drifting("thesis-constant").fly().unwrap();
    let r = fit_seed(&traj, 7, Mach::On);
    let anchor = r.params.mach.anchor_ln_mach.exp();
    let (lo, hi) = (6.0_f64, 26.0_f64);
    let mut checked = 0;
    let mut within_3_sigma = 0;
    let mut worst: f64 = 0.0;
    for i in 0..=40 {
        let mach = lo * (hi / lo).powf(i as f64 / 40.0);
        let f = factor_at(&r, mach).unwrap();
        if f.sigma_ln_lift_to_drag > 0.5 * f.prior_sigma_ln {
            continue;
        }
        let truth = (true_cd_factor(&traj, anchor) / true_cd_factor(&traj, mach)).ln();
        let miss = (f.lift_to_drag_factor.ln() - truth).abs();
        worst = worst.max(miss);
        checked += 1;
        within_3_sigma += usize::from(miss < 3.0 * f.sigma_ln_lift_to_drag);
        assert!(
            miss < 3.0 * f.sigma_ln_lift_to_drag + 0.002,
            "Mach {mach:.2}: fitted ln factor {:.4} ± {:.4}, true {truth:.4}",
            f.lift_to_drag_factor.ln(),
            f.sigma_ln_lift_to_drag
        );
    }
    eprintln!(
        "{checked} Mach numbers checked, {within_3_sigma} within 3 sigma, worst miss {worst:.5} in ln"
    );
    assert!(checked >= 20, "{checked} constrained Mach numbers");
}

/// thesis-marv with the drift: its three maneuvers within 1 s and 4 sigma, and
/// every segment's flown L/D within 1 % of the truth's.
#[test]
fn a_drifting_marv_is_recovered_with_its_flown_lift_to_drag() {
    let traj = drifting("thesis-marv").fly().unwrap();
    for seed in 1..=3 {
        let r = fit_seed(&traj, seed, Mach::On);
        // The switches (the truth's constant-L/D segments do not apply here).
        let misses: Vec<String> = recovery_misses(&r, &traj, 1.0, 0.0, f64::INFINITY)
            .into_iter()
            .chain(recovery_misses(&r, &traj, 0.0, 4.0, f64::INFINITY))
            .collect();
        assert!(misses.is_empty(), "seed {seed}: {misses:?}");
        for j in 0..r.params.n_segments() {
            let (t0, t1) = r.params.segment_span_s(j, r.run.t_end());
            let truth = true_flown_lift_to_drag(&traj, t0, t1);
            let (ld, sd) = flown_lift_to_drag(&r, j);
            assert!(
                (ld / truth - 1.0).abs() < 0.01,
                "seed {seed} segment {j}: flown L/D {ld} ± {sd}, true {truth}"
            );
        }
        eprintln!("seed {seed}: switches {:?}", r.params.switches_s());
    }
}

/// The price of the correction (docs/measurements.md, docs/model.md "Mach correction"): a free
/// smooth L/D drift takes up a small step. A 0.2 % CL step at 650 s is found
/// without the correction and not with it, and `auto` keeps the fit without it; a 2 % step is found both ways, the truth inside its 95 % profile
/// interval.
#[test]
fn the_mach_correction_raises_the_detection_limit() {
    let step = |rel: f64| {
        let text = format!(
            "[initial]\nalt_km = 122.0\nv_km_s = 7.6\ngamma_rad = -0.01\npsi_deg = 57.0\nlat_deg = 25.0\nlon_deg = -140.0\n[vehicle]\nmass_kg = 4536.0\narea_m2 = 18.73\n[[segments]]\ncl = 0.8\ncd = 1.3\n[[segments]]\nstart_s = 650.0\ncl = {}\ncd = 1.3\n",
            0.8 * (1.0 + rel)
        );
        Scenario::parse(std::path::Path::new("step.toml"), &text)
            .unwrap()
            .fly()
            .unwrap()
    };
    let small = step(0.002);
    assert_eq!(fit_seed(&small, 1, Mach::Off).params.switches_s().len(), 1);
    assert!(fit_seed(&small, 1, Mach::On).params.switches_s().is_empty());
    // `auto` keeps the fit without the correction: the step, not a drift.
    let auto = fit_seed(&small, 1, Mach::Auto);
    assert_eq!(auto.params.switches_s().len(), 1);
    assert!(!auto.mach_choice.unwrap().mach_correction);
    let large = step(0.02);
    for mach in [Mach::Off, Mach::On] {
        let r = fit_seed(&large, 1, mach);
        let sw = r.params.switches_s();
        assert_eq!(sw.len(), 1, "Mach correction {mach:?}: {sw:?}");
        let [lo, hi] = r.switch_profiles[0].unwrap().interval_95_s;
        assert!(lo < 650.0 && 650.0 < hi, "{} in [{lo}, {hi}]", sw[0]);
    }
}
