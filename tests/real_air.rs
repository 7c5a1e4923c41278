//! Real air (issue 12, item 7): tracks flown through the bundled NRLMSIS 2.0 tables
//! (data/atmospheres/), fitted with the default model (exponential air plus its
//! fitted density correction) knowing nothing of the table. The truth is another
//! atmosphere than the fit's: the density error is the real one of a standard
//! model, 10 to 60 % and structured in altitude.

mod common;

use std::path::PathBuf;

use common::{recovery_misses, root, sampling};
use reentry_fit::fit::air::AtmosphereReport;
use reentry_fit::fit::{fit, DensityCorrectionOptions, FitOptions, FitResult};
use reentry_fit::scenario::Scenario;
use reentry_fit::synth::synthesize;
use reentry_fit::trajectory::Trajectory;

/// The bundled profiles (file stems in data/atmospheres/).
const PROFILES: [&str; 6] = [
    "msis2-2025-04-15-lat+30-lon-150-f130-ap12",
    "msis2-2025-10-05-lat-45-lon-70-f160-ap20",
    "msis2-2025-12-01-lat+60-lon+30-f90-ap6",
    "msis2-2026-07-30-lat+5-lon-60-f110-ap9",
    "msis2-2024-05-11-lat-20-lon+100-f250-ap150",
    "msis2-2026-02-14-lat+75-lon+160-f75-ap5",
];

fn table(profile: &str) -> PathBuf {
    root().join(format!("data/atmospheres/{profile}.csv"))
}

/// The scenario text `text` flown through `profile`'s air.
fn through(text: &str, profile: &str) -> Scenario {
    let path = root().join("data/scenarios/real-air.toml");
    // The scenario's own [atmosphere] table, if any, gives way to the profile's.
    let mut kept = String::new();
    let mut skipping = false;
    for line in text.lines() {
        if line.trim_start().starts_with('[') {
            skipping = line.trim() == "[atmosphere]";
        }
        if !skipping {
            kept += line;
            kept.push('\n');
        }
    }
    let text = format!(
        "{kept}\n[atmosphere]\nmodel = \"table\"\nfile = \"{}\"\n",
        table(profile).display()
    );
    Scenario::parse(&path, &text).unwrap()
}

fn bundled(name: &str) -> String {
    std::fs::read_to_string(root().join(format!("data/scenarios/{name}.toml"))).unwrap()
}

/// A three-maneuver vehicle off the bundled grid: other switch times, other L/D.
const OFF_GRID: &str = r#"
name = "off-grid"
heading_rate = "correct"
[initial]
t_s = 0.0
alt_km = 121.0
v_km_s = 7.5
gamma_rad = -0.012
psi_deg = 40.0
lat_deg = -30.0
lon_deg = -80.0
[vehicle]
mass_per_area_kg_m2 = 300.0
[[segments]]
cl = 0.5
cd = 1.0
[[segments]]
start_s = 333.0
cl = 0.45
cd = 0.5
[[segments]]
start_s = 777.0
cl = 0.3
cd = 0.75
[[segments]]
start_s = 1111.0
cl = 0.6
cd = 0.8
"#;

fn fit_seed(traj: &Trajectory, seed: u64) -> FitResult {
    fit(
        &synthesize(traj, &sampling(1.0, 0.05, seed)).expect("synthesizes"),
        &FitOptions::default(),
    )
    .unwrap()
}

/// The quiet thesis vehicle through four profiles, five seeds each: no false
/// maneuver in at least 19 of 20.
#[test]
fn a_quiet_vehicle_in_real_air_makes_no_false_maneuver() {
    let mut false_fits = Vec::new();
    for profile in &PROFILES[..4] {
        let traj = through(&bundled("thesis-constant"), profile).fly().unwrap();
        for seed in 1..=5 {
            let r = fit_seed(&traj, seed);
            assert!(r.converged(), "{profile} seed {seed}");
            let sw = r.params.switches_s().to_vec();
            eprintln!(
                "{profile} seed {seed}: switches {sw:?}, chi2/dof {:.3}",
                r.chi2_reduced()
            );
            if !sw.is_empty() {
                false_fits.push((profile, seed, sw));
            }
        }
    }
    assert!(false_fits.len() <= 1, "false maneuvers: {false_fits:?}");
}

/// Every switch found within 1 s and within 4 of its sigmas; L/D of every segment
/// within 1 %.
fn assert_recovered(r: &FitResult, truth: &Trajectory, what: &str) {
    let misses = recovery_misses(r, truth, 1.0, 0.0, 0.01);
    assert!(misses.is_empty(), "{what}: {misses:?}");
    let misses = recovery_misses(r, truth, 0.0, 4.0, 0.01);
    assert!(misses.is_empty(), "{what}: {misses:?}");
}

/// The fitted factor against the table's (`common::assert_air_factor`).
fn assert_factor_matches(r: &FitResult, truth: &Scenario, what: &str) -> f64 {
    let real = &truth.propagator.earth;
    common::assert_air_factor(r, |h| real.density_kg_m3(h), what)
}

/// thesis-marv through three profiles: exactly its three maneuvers, each within 1 s
/// and 4 sigma, L/D within 1 %, and the fitted air matches the table.
#[test]
fn thesis_marv_in_real_air_finds_its_three_maneuvers_and_the_air() {
    for (i, profile) in PROFILES[..3].iter().enumerate() {
        let s = through(&bundled("thesis-marv"), profile);
        let traj = s.fly().unwrap();
        let r = fit_seed(&traj, 11 + i as u64);
        assert_recovered(&r, &traj, profile);
        let z = assert_factor_matches(&r, &s, profile);
        eprintln!(
            "{profile}: switches {:?} ± {:?}, worst |z| of the air {z:.2}",
            r.params.switches_s(),
            (0..3)
                .map(|k| r.sigma_of(r.params.col_switch(k)))
                .collect::<Vec<_>>()
        );
    }
}

/// Another vehicle (other switch times, other L/D, other m/S and entry) through
/// another profile: the same criteria.
#[test]
fn an_off_grid_vehicle_in_real_air_is_recovered() {
    let s = through(OFF_GRID, PROFILES[3]);
    let traj = s.fly().unwrap();
    let r = fit_seed(&traj, 5);
    assert_recovered(&r, &traj, "off-grid");
    assert_factor_matches(&r, &s, "off-grid");
}

/// The same flight through real air with the correction off reports maneuvers that
/// never happened: what the correction is for (docs/measurements.md's table).
#[test]
fn without_the_correction_real_air_makes_false_maneuvers() {
    let traj = through(&bundled("thesis-constant"), PROFILES[0])
        .fly()
        .unwrap();
    let track = synthesize(&traj, &sampling(1.0, 0.05, 1)).expect("synthesizes");
    let r = fit(
        &track,
        &FitOptions {
            density_correction: DensityCorrectionOptions::off(),
            ..FitOptions::default()
        },
    )
    .unwrap();
    assert!(
        !r.params.switches_s().is_empty(),
        "the pure model fitted real air without a false switch: chi2/dof {}",
        r.chi2_reduced()
    );
}

/// A track without sigmas (the sigma estimated from the residuals) has the same
/// uncertainties as the same track with that sigma given: the prior's share of the
/// covariance (the absolute beta, the air) is not scaled by the observations'
/// chi-square (it was: an estimate inflated by the first, uncorrected fit shrank
/// beta's sigma from 33 to 9 kg/m²).
#[test]
fn an_estimated_sigma_does_not_shrink_what_the_prior_holds() {
    let traj = through(&bundled("thesis-constant"), PROFILES[0])
        .fly()
        .unwrap();
    let given = synthesize(&traj, &sampling(1.0, 0.05, 3)).expect("synthesizes");
    let mut bare = given.clone();
    for p in &mut bare.points {
        p.sigma_h_km = None;
        p.sigma_v_km = None;
    }
    let a = fit(&bare, &FitOptions::default()).unwrap();
    let est = a.goodness.sigma_estimate_km.unwrap();
    assert!((est / 0.05 - 1.0).abs() < 0.05, "sigma estimate {est}");
    let b = fit(
        &given,
        &FitOptions {
            sigma_km: Some(est),
            ..FitOptions::default()
        },
    )
    .unwrap();
    let beta = |r: &FitResult| r.segment_sigmas(0).ballistic_coefficient_kg_m2;
    let air = |r: &FitResult| {
        AtmosphereReport::of(r)
            .profile
            .iter()
            .find(|f| (f.alt_km - 74.0).abs() < 1.1)
            .unwrap()
            .sigma_ln
    };
    for (what, x, y) in [
        ("beta", beta(&a), beta(&b)),
        ("air at 74 km", air(&a), air(&b)),
    ] {
        assert!(
            (x / y - 1.0).abs() < 0.05,
            "{what}: sigma {x} estimated vs {y} given"
        );
    }
}

/// A jettison: CL and CD down by the same factor at 600 s, the ballistic
/// coefficient up at constant L/D (a stage, a heat shield or a ballast shed),
/// flown by independent code (`common::cartesian`) through two NRLMSIS profiles.
/// Its L/D does not change, so the L/D test cannot find it; its drag changes within
/// a second by more than the air can (`fit::significance::wald_beyond_air_test`):
/// one maneuver within 1 s and 4 sigma, found by the drag's test (its L/D's does
/// not pass), and nothing else. (Without that test both tracks broke the fit:
/// switches at 238 to 342 s, not converged. A jettison of less than the air's 0.25
/// in ln is taken for the air.)
#[test]
fn a_jettison_at_constant_lift_to_drag_is_found_by_its_drag() {
    use common::cartesian::{noisy_track, CartesianVehicle};
    for (profile, factor) in [(PROFILES[0], 0.6), (PROFILES[2], 0.5)] {
        let mut v = CartesianVehicle::thesis_constant();
        v.cl_steps.push((600.0, v.cl * factor));
        v.cd_steps.push((600.0, v.cd * factor));
        let v = v.in_air_table(&table(profile));
        let truth = v.fly(122.0, 7.6, -0.01, 57.0, 25.0, -140.0, 0.05, 1.0, 1e9);
        for seed in 1..=2 {
            let r = fit(
                &noisy_track(&truth, 0.05, seed, 6378.0),
                &FitOptions::default(),
            )
            .unwrap();
            let what = format!("{profile}, factor {factor}, seed {seed}");
            assert!(r.converged(), "{what}");
            let sw = r.params.switches_s();
            assert_eq!(sw.len(), 1, "{what}: {sw:?}");
            let sigma = r.sigma_of(r.params.col_switch(0));
            let err = (sw[0] - 600.0).abs();
            assert!(
                err < 1.0 && err < 4.0 * sigma,
                "{what}: {} ± {sigma}",
                sw[0]
            );
            let d = r.detections[0].unwrap();
            assert!(
                d.drag_step_p_false_alarm < 1e-3 && d.lift_to_drag_p_false_alarm >= 1e-3,
                "{what}: drag test p {}, L/D test p {}",
                d.drag_step_p_false_alarm,
                d.lift_to_drag_p_false_alarm
            );
            // The fitted L/D hardly changes (the truth's does not): the segments' L/D,
            // and the change of ln CD within 0.05 of the truth's.
            let p = &r.params;
            let ld = p.get(p.col_ld(1)) / p.get(p.col_ld(0)) - 1.0;
            assert!(ld.abs() < 0.01, "{what}: L/D changed by {ld}");
            let dcd = p.get(p.col_ln_cd(1)) - p.get(p.col_ln_cd(0));
            assert!(
                (dcd - factor.ln()).abs() < 0.05,
                "{what}: ln CD changed by {dcd}, truth {}",
                factor.ln()
            );
        }
    }
}
