//! Checks of the fit's pieces against independent computations (issue 11): the
//! variational sensitivities against central differences of the integrated model,
//! the GLR scan's predicted χ² decrease against an explicit refit, the options
//! doing what they say, and results that do not depend on the scale m/S.

mod common;

use common::{json, root, run_in, scenario_correct};
use reentry_fit::fit::evaluate::{position_sigma, FitModel, JacobianMethod};
use reentry_fit::fit::params::{scale, ModelParams};
use reentry_fit::fit::{fit, FitOptions};
use reentry_fit::integrate::{Settings, Tolerances};
use reentry_fit::model::state::{core_of, idx, CORE_DIM};
use reentry_fit::model::{
    constants, Aero, AltitudeDatum, Atmosphere, DensityCorrection, Earth, Gravity, MachCorrection,
    Vehicle,
};
use reentry_fit::propagate::Propagator;
use reentry_fit::scenario::Scenario;

/// The variational equations' sensitivities to every column (initial state, CL and
/// CD of three segments, two switch times, the density and Mach corrections'
/// coefficients) agree with central differences of the
/// integrated model, over US76 air, the WGS-84 datum, a rotating Earth and mu/r²
/// gravity (every term of the Jacobian A in play).
#[test]
fn variational_sensitivities_match_central_differences_of_the_model() {
    let model = tight_model();
    let s = scenario_correct("thesis-marv");
    let mut p = ModelParams::new(0.0, core_of(&s.initial), Aero::unbanked(0.8, 1.3));
    p.split(300.0, Aero::unbanked(0.5, 0.6));
    p.split(700.0, Aero::unbanked(0.7, 1.0));
    // A density correction and a Mach correction, both away from zero, so that
    // their columns and the A-matrix terms of their slopes are checked too. The
    // Mach grid (Mach 16 to 27) is narrower than the flight's Mach numbers, so the
    // held factors below it are flown as well, and every knot that acts has an
    // effect well above the differences' noise.
    p.density = DensityCorrection::grid_over(0.0, 125.0, 5.0);
    for (k, c) in p.density.coefficients_mut().iter_mut().enumerate() {
        *c = 0.2 * (0.7 * k as f64).sin();
    }
    p.mach = MachCorrection::zeros_over(&Atmosphere::Us76, 2.8, 3.3, 0.25, 3.0);
    for (k, c) in p.mach.drag.coefficients_mut().iter_mut().enumerate() {
        *c = 0.05 * (1.1 * k as f64).cos();
    }
    for (k, c) in p
        .mach
        .lift_to_drag
        .coefficients_mut()
        .iter_mut()
        .enumerate()
    {
        *c = -0.04 * (0.8 * k as f64).sin();
    }
    let times = [150.0, 299.0, 301.0, 500.0, 699.5, 700.5, 850.0, 1000.0];
    let worst = assert_sensitivities_match(&model, &p, 1000.0, &times);
    eprintln!("worst relative difference over the columns: {worst:e}");
}

/// With the bank fitted and the bank changes flown as rolls (docs/model.md,
/// "Rolls flown by the fit"), the sensitivities to every column, the roll time
/// per radian among them, agree with central differences: inside the rolls,
/// between them and after them, for a reversal, a roll with a lift change and a
/// roll with a CD change.
#[test]
fn roll_sensitivities_match_central_differences_of_the_model() {
    let model = tight_model();
    let s = scenario_correct("thesis-marv");
    let banked = |cl: f64, cd: f64, bank_deg: f64| Aero {
        bank_rad: bank_deg.to_radians(),
        ..Aero::unbanked(cl, cd)
    };
    let mut p = ModelParams::new(0.0, core_of(&s.initial), banked(0.8, 1.3, 20.0));
    p.split(300.0, banked(0.8, 1.3, -25.0));
    p.split(700.0, banked(0.6, 1.1, 15.0));
    p.lateral = true;
    // 4 s per radian (14°/s): the 45° reversal takes 3.1 s, the 40° roll 2.8 s.
    p.roll_s_per_rad = Some(4.0);
    let rolls = p.rolls();
    assert_eq!(rolls.len(), 2);
    assert!((rolls[0].1.end_s - rolls[0].1.start_s - 4.0 * 45f64.to_radians()).abs() < 1e-9);
    let times = [
        150.0, 298.8, 299.6, 300.4, 301.2, 500.0, 698.9, 700.6, 850.0, 1000.0,
    ];
    let worst = assert_sensitivities_match(&model, &p, 1000.0, &times);
    eprintln!("worst relative difference over the columns, with rolls: {worst:e}");
}

/// The fit's model over US76 air, the WGS-84 datum, a rotating Earth and mu/r²
/// gravity (every term of the Jacobian A in play), at tolerances tight enough for
/// central differences to resolve the sensitivities.
/// The columns integrated in two parts on two threads (`FitModel::integrate`'s
/// split) give exactly the numbers of one run of all of them on one thread, and
/// the state alone is the state of the run with sensitivities: the same steps,
/// the same arithmetic. The position components of a subset of the columns
/// (`eval_position_columns`, what the residuals read) are those of `eval`.
fn assert_parts_are_the_whole(model: &FitModel, p: &ModelParams, t_end: f64, times: &[f64]) {
    let pool = |threads| {
        rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap()
    };
    let whole = pool(1).install(|| model.integrate(p, t_end, true).unwrap());
    let parts = pool(2).install(|| model.integrate(p, t_end, true).unwrap());
    let bare = model.integrate(p, t_end, false).unwrap();
    assert!(p.n_columns() >= reentry_fit::fit::evaluate::SPLIT_COLUMNS);
    let cols: Vec<usize> = (0..p.n_columns()).step_by(3).collect();
    for &t in times {
        let (mut a, mut b) = (vec![0.0; whole.dim()], vec![0.0; parts.dim()]);
        let (mut ha, mut hb) = (0, 0);
        whole.eval(t, &mut ha, &mut a);
        parts.eval(t, &mut hb, &mut b);
        assert_eq!(a, b, "t = {t}: two parts differ from the whole");
        let mut x = [0.0; CORE_DIM];
        bare.eval_state(t, &mut 0, &mut x);
        assert_eq!(&a[..CORE_DIM], &x[..], "t = {t}: the bare state differs");
        let mut c = vec![f64::NAN; parts.dim()];
        parts.eval_position_columns(t, &mut 0, &mut c, &cols);
        for col in std::iter::once(0).chain(cols.iter().map(|&k| k + 1)) {
            for i in [idx::H, idx::LAT, idx::LON] {
                let k = CORE_DIM * col + i;
                assert_eq!(c[k], a[k], "t = {t}: component {k} of the position columns");
            }
        }
    }
}

fn tight_model() -> FitModel {
    let earth = Earth {
        gravity: Gravity::InverseSquare {
            mu_km3_s2: constants::MU_EARTH_KM3_S2,
        },
        atmosphere: Atmosphere::Us76,
        rotation_rad_s: constants::EARTH_ROTATION_RAD_S,
        altitude_datum: AltitudeDatum::Wgs84,
        ..Earth::default()
    };
    FitModel {
        propagator: Propagator {
            earth,
            vehicle: Vehicle::default(),
            heading_rate: Default::default(),
            // Tight tolerances, so that the differences resolve the sensitivities.
            settings: Settings {
                tol: Tolerances {
                    rel: 1e-12,
                    abs: 1e-14,
                },
                ..Settings::default()
            },
        },
        jacobian: JacobianMethod::Variational,
        ..FitModel::default()
    }
}

/// Asserts that the variational sensitivities of `p`'s every column at `times`
/// agree with central differences of the model flown to `t_end` (within 1e-4 of
/// the column's largest effect); returns the worst relative difference.
fn assert_sensitivities_match(model: &FitModel, p: &ModelParams, t_end: f64, times: &[f64]) -> f64 {
    let run = model.integrate(p, t_end, true).unwrap();
    assert_parts_are_the_whole(model, p, t_end, times);
    let mut worst = 0.0_f64;
    for c in 0..p.n_columns() {
        // A tenth of a unit is too coarse across a roll (its error 1.4e-4 of a
        // switch's effect, second order); a hundredth meets the noise.
        let h = 0.03 * scale(p, c);
        let flown = |sign: f64| {
            let mut q = p.clone();
            q.set(c, p.get(c) + sign * h);
            model.integrate(&q, t_end, false).unwrap()
        };
        let (plus, minus) = (flown(1.0), flown(-1.0));
        // Compare in units of the column's largest effect over the flight.
        let mut fd_all = Vec::new();
        let mut var_all = Vec::new();
        for &t in times {
            let (mut a, mut b) = ([0.0; CORE_DIM], [0.0; CORE_DIM]);
            let (mut ha, mut hb) = (0, 0);
            plus.eval_state(t, &mut ha, &mut a);
            minus.eval_state(t, &mut hb, &mut b);
            let mut buf = vec![0.0; run.dim()];
            let mut hint = 0;
            run.eval(t, &mut hint, &mut buf);
            for i in 0..CORE_DIM {
                // States in comparable units: km, and rad × 6378 km.
                let unit = match i {
                    idx::V | idx::H => 1.0,
                    _ => 6378.0,
                };
                fd_all.push(unit * (a[i] - b[i]) / (2.0 * h));
                var_all.push(unit * buf[CORE_DIM * (1 + c) + i]);
            }
        }
        let size = var_all.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
        let err = fd_all
            .iter()
            .zip(&var_all)
            .fold(0.0_f64, |m, (f, v)| m.max((f - v).abs()));
        let rel = err / size.max(1e-30);
        worst = worst.max(rel);
        assert!(
            rel < 1e-4,
            "column {} ({}): |fd - variational| {err:e} of {size:e}",
            c,
            p.name(c)
        );
    }
    worst
}

/// A thesis-constant vehicle whose CL steps by `step_rel` at 650 s.
fn quiet_with_step(step_rel: f64) -> Scenario {
    let s = scenario_correct("thesis-constant");
    let text = format!(
        "[initial]\nalt_km = 122.0\nv_km_s = 7.6\ngamma_rad = -0.01\npsi_deg = 57.0\nlat_deg = 25.0\nlon_deg = -140.0\n[vehicle]\nmass_kg = 4536.0\narea_m2 = 18.73\n[[segments]]\ncl = 0.8\ncd = 1.3\n[[segments]]\nstart_s = 650.0\ncl = {}\ncd = 1.3\n",
        0.8 * (1.0 + step_rel)
    );
    let out = Scenario::parse(std::path::Path::new("step.toml"), &text).unwrap();
    assert_eq!(out.propagator.heading_rate, s.propagator.heading_rate);
    out
}

/// The scan's linearized χ² decrease of a switch at its best candidate agrees with
/// the χ² decrease of an explicit refit with that switch (all drivers free, the
/// switch held there): the suffix-sum algebra is the refit's first Gauss–Newton
/// step.
#[test]
fn scan_predicts_the_chi2_decrease_of_an_explicit_refit() {
    let traj = quiet_with_step(0.002).fly().unwrap();
    let track = common::track(&traj, 1.0, 0.05, 4);
    let no_switch = FitOptions {
        max_maneuvers: 0,
        ..FitOptions::default()
    };
    let r0 = fit(&track, &no_switch).unwrap();
    assert!(r0.params.switches_s().is_empty());
    let model = FitModel {
        propagator: r0.propagator.clone(),
        density_prior: r0.density_prior.clone(),
        mach_prior: r0.mach_prior.clone(),
        ..FitModel::default()
    };
    let sigma = vec![position_sigma(0.05, 0.05); track.points.len()];
    let scales: Vec<f64> = r0.free.iter().map(|&c| scale(&r0.params, c)).collect();
    let (r, jac) = model.residuals_with_prior(
        &r0.run,
        &r0.params,
        &track.points,
        &sigma,
        &r0.free,
        &scales,
    );
    let found = reentry_fit::fit::scan::scan(
        &model,
        &r0.run,
        &r0.params,
        &track.points,
        &sigma,
        &r,
        &jac.unwrap(),
        5,
    );
    let best = found[0].scan;
    assert!(
        (best.t_s - 650.0).abs() < 30.0,
        "best candidate at {} s",
        best.t_s
    );
    let with = fit(
        &track,
        &FitOptions {
            known_switches_s: vec![best.t_s],
            ..no_switch
        },
    )
    .unwrap();
    let refit = r0.goodness.chi2 - with.goodness.chi2;
    eprintln!(
        "switch at {} s: scan predicts a chi2 decrease of {:.2}, the refit gives {refit:.2}",
        best.t_s, best.delta_chi2
    );
    assert!(refit > 100.0, "a real step: {refit}");
    assert!(
        (best.delta_chi2 / refit - 1.0).abs() < 1e-3,
        "predicted {} vs refit {refit}",
        best.delta_chi2
    );
}

/// The report of a fit through the binary with `args` on the marv fixture.
fn fit_marv(args: &[&str]) -> (Option<i32>, serde_json::Value) {
    let dir = tempfile::tempdir().unwrap();
    let report = dir.path().join("r.json");
    let track = root().join("fixtures/thesis-marv-1hz.csv");
    let mut all = vec![track.to_str().unwrap(), "--json", report.to_str().unwrap()];
    all.extend(args);
    let o = run_in(dir.path(), &all);
    (o.status.code(), json(&report))
}

/// `--fix` holds a driver at its value (in every segment for CL/CD), `--switch`
/// puts a switch exactly there without a detection statistic, `--max-maneuvers`
/// caps the detections.
#[test]
fn fix_switch_and_max_maneuvers_do_what_they_say() {
    let (code, r) = fit_marv(&["--fix", "cd=1.3", "--fix", "v_km_s=7.6"]);
    assert!(matches!(code, Some(0) | Some(3)), "{code:?}");
    for seg in r["segments"].as_array().unwrap() {
        assert_eq!(seg["cd"], 1.3);
        assert_eq!(seg["sigma"]["cd"], 0.0);
    }
    assert_eq!(r["initial_state"]["v_km_s"], 7.6);
    assert_eq!(r["initial_state"]["sigma"]["v_km_s"], 0.0);
    for d in r["drivers"].as_array().unwrap() {
        let name = d["name"].as_str().unwrap();
        if name.starts_with("ln_cd[") || name == "v_km_s" {
            assert_eq!(d["free"], false, "{name}");
        }
    }

    let (code, r) = fit_marv(&["--switch", "400", "--switch", "800"]);
    assert_eq!(code, Some(0));
    let m = r["maneuvers"].as_array().unwrap();
    assert_eq!(m.len(), 3, "{m:?}");
    assert_eq!(m[0]["t_s"], 400.0);
    assert_eq!(m[1]["t_s"], 800.0);
    assert!(m[0]["statistic"].is_null() && m[1]["statistic"].is_null());
    assert!(m[2]["statistic"].is_object());
    assert_eq!(m[0]["sigma_s"], 0.0);

    for k in [0usize, 1, 2] {
        let kk = k.to_string();
        let (code, r) = fit_marv(&["--max-maneuvers", &kk]);
        let n = r["maneuvers"].as_array().unwrap().len();
        assert_eq!(n, k, "--max-maneuvers {k}: {n} maneuvers (exit {code:?})");
        assert_eq!(r["detection"]["max_maneuvers"], k);
    }
}

/// Only CD S/m and CL S/m are observable: fitted with another m/S, the switch
/// times, L/D and beta are the same, and CL, CD scale with m/S.
#[test]
fn results_do_not_depend_on_the_mass_per_area() {
    let (_, a) = fit_marv(&[]);
    let (_, b) = fit_marv(&["--mass-per-area", "500"]);
    let close = |x: &serde_json::Value, y: &serde_json::Value, rel: f64, what: &str| {
        let (x, y) = (x.as_f64().unwrap(), y.as_f64().unwrap());
        assert!(
            (x - y).abs() <= rel * x.abs().max(1e-12),
            "{what}: {x} vs {y}"
        );
    };
    let (ma, mb) = (
        a["maneuvers"].as_array().unwrap(),
        b["maneuvers"].as_array().unwrap(),
    );
    assert_eq!(ma.len(), mb.len());
    for (x, y) in ma.iter().zip(mb) {
        close(&x["t_s"], &y["t_s"], 1e-8, "switch time");
        close(&x["sigma_s"], &y["sigma_s"], 1e-4, "switch sigma");
    }
    let ratio = 500.0 / a["mass_per_area_kg_m2"].as_f64().unwrap();
    for (x, y) in a["segments"]
        .as_array()
        .unwrap()
        .iter()
        .zip(b["segments"].as_array().unwrap())
    {
        close(&x["lift_to_drag"], &y["lift_to_drag"], 1e-7, "L/D");
        // beta is known only up to the air's prior (issue 12): the fits agree to
        // a thousandth of its sigma, the solver's tolerance along that direction.
        let sigma_beta = x["sigma"]["ballistic_coefficient_kg_m2"].as_f64().unwrap();
        let (ba, bb) = (
            x["ballistic_coefficient_kg_m2"].as_f64().unwrap(),
            y["ballistic_coefficient_kg_m2"].as_f64().unwrap(),
        );
        assert!(
            (ba - bb).abs() <= 1e-3 * sigma_beta,
            "beta: {ba} vs {bb} (sigma {sigma_beta})"
        );
        close(
            &x["sigma"]["lift_to_drag"],
            &y["sigma"]["lift_to_drag"],
            1e-4,
            "L/D sigma",
        );
        let cd_a = x["cd"].as_f64().unwrap() * ratio;
        let (cd_b, sigma_cd) = (
            y["cd"].as_f64().unwrap(),
            y["sigma"]["cd"].as_f64().unwrap(),
        );
        assert!(
            (cd_a - cd_b).abs() <= 1e-3 * sigma_cd,
            "CD scales with m/S: {cd_a} vs {cd_b} (sigma {sigma_cd})"
        );
    }
    close(&a["fit"]["chi2"], &b["fit"]["chi2"], 1e-7, "chi2");
}
