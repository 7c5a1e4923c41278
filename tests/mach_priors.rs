//! Issue 24: the default fit (`--mach-correction auto` with the effective drivers'
//! BIC, the drift started from the fit without it) on vehicles whose CL and CD
//! drift with Mach as the piecewise-linear tables of an aerodynamic database,
//! flown by the inertial Cartesian truth (`common/cartesian.rs`: its own
//! equations, its own US76 temperature or the NRLMSIS table's for the Mach
//! number, tables linear in Mach where the fit's drift is B-splines in ln Mach).
//! 1 Hz, 0.05 km. Asserted as docs/measurements.md ("Aerodynamics that drift
//! with Mach") states; the whole family in the three modes is an ignored test
//! (`cargo test --release --test mach_priors -- --ignored --nocapture`, 9 min),
//! and `MACH_CASE=...` measures one case (`measure_one_case`).

mod common;

use common::cartesian::{noisy_track, CartesianVehicle};
use common::root;
use rayon::prelude::*;
use reentry_fit::fit::{fit, FitOptions, FitResult, MachCorrectionOptions};

/// A factor against Mach: `(mach, factor)` rows, linear between, held outside.
type Table = Vec<(f64, f64)>;

/// The drift family (docs/measurements.md).
fn shape(name: &str) -> Table {
    match name {
        "none" => vec![],
        // ±5 %, a dip at Mach 7 and a rise above 19 (issue 24's drift A).
        "pwl" => vec![
            (0.5, 1.0),
            (3.0, 1.02),
            (7.0, 0.95),
            (12.0, 0.98),
            (19.0, 1.0),
            (28.0, 1.05),
        ],
        // +7 % through the transonic range, then -3 % at Mach 2.5.
        "transonic" => vec![
            (0.6, 1.0),
            (0.85, 1.0),
            (1.05, 1.07),
            (1.4, 1.0),
            (2.5, 0.97),
            (5.0, 1.0),
        ],
        // Issue 12's drift, linear in Mach here: +5 % at Mach 1, -5 % at 26.
        "smooth" => vec![(1.0, 1.05), (8.0, 1.0), (16.0, 0.97), (26.0, 0.95)],
        // A hypersonic slope: 10 % down from Mach 8 to 28, or up from 0.95.
        "hslope" => vec![(8.0, 1.0), (28.0, 0.9)],
        "hslope_up" => vec![(8.0, 0.95), (28.0, 1.05)],
        _ => panic!("no drift shape {name}"),
    }
}

/// The NRLMSIS profile these tests fly through.
const MSIS: &str = "msis2-2025-04-15-lat+30-lon-150-f130-ap12";

/// A flight of the thesis-constant vehicle with CD and CL factors `cd`, `cl`,
/// through `air` (None: the exponential air), with CL steps `(t_s, relative)`.
fn flight(cd: &str, cl: &str, air: Option<&str>, steps: &[(f64, f64)]) -> Vec<[f64; 4]> {
    let mut v = CartesianVehicle::thesis_constant();
    v.cd_mach = shape(cd);
    v.cl_mach = shape(cl);
    for &(t, rel) in steps {
        v.cl_steps.push((t, v.cl * (1.0 + rel)));
    }
    if let Some(p) = air {
        v = v.in_air_table(&root().join(format!("data/atmospheres/{p}.csv")));
    }
    v.fly(122.0, 7.6, -0.01, 57.0, 25.0, -140.0, 0.05, 1.0, 1e9)
}

/// The thesis-marv schedule (CL, CD: 0.8, 1.3; 0.336, 0.244 from 400 s; 0.655,
/// 0.892 from 800 s; 0.8, 1.3 from 1200 s) with the drifts `cd`, `cl`, through
/// `air`.
fn marv(cd: &str, cl: &str, air: Option<&str>) -> Vec<[f64; 4]> {
    let mut v = CartesianVehicle::thesis_constant();
    v.cd_mach = shape(cd);
    v.cl_mach = shape(cl);
    v.cl_steps = vec![(400.0, 0.336), (800.0, 0.655), (1200.0, 0.8)];
    v.cd_steps = vec![(400.0, 0.244), (800.0, 0.892), (1200.0, 1.3)];
    if let Some(p) = air {
        v = v.in_air_table(&root().join(format!("data/atmospheres/{p}.csv")));
    }
    v.fly(122.0, 7.6, -0.01, 57.0, 25.0, -140.0, 0.05, 1.0, 1e9)
}

/// The fit's options of a mode: `default` (auto), `off`, `on`.
fn mode(m: &str) -> FitOptions {
    let mut o = FitOptions::default();
    if m != "default" {
        o.mach_correction = MachCorrectionOptions {
            enabled: m == "on",
            auto: false,
            ..MachCorrectionOptions::default()
        };
    }
    o
}

/// The fits of `truth` with `seeds` in `m`.
fn fits(truth: &[[f64; 4]], m: &str, seeds: std::ops::RangeInclusive<u64>) -> Vec<FitResult> {
    fits_with(truth, &mode(m), seeds)
}

/// The fits of `truth` with `seeds` and `opts`.
fn fits_with(
    truth: &[[f64; 4]],
    opts: &FitOptions,
    seeds: std::ops::RangeInclusive<u64>,
) -> Vec<FitResult> {
    seeds
        .into_par_iter()
        .map(|seed| fit(&noisy_track(truth, 0.05, seed, 6378.0), opts).unwrap())
        .collect()
}

/// The default fits of `truth` with `seeds`, each track dated at the NRLMSIS
/// profile's time: fitted over the climatology along the track
/// (`--atmosphere auto`, the default for a dated track).
fn dated_fits(truth: &[[f64; 4]], seeds: std::ops::RangeInclusive<u64>) -> Vec<FitResult> {
    seeds
        .into_par_iter()
        .map(|seed| {
            let track = reentry_fit::track::Track {
                epoch_utc: Some(MSIS_UTC.into()),
                ..noisy_track(truth, 0.05, seed, 6378.0)
            };
            fit(&track, &FitOptions::default()).unwrap()
        })
        .collect()
}

/// The NRLMSIS profile's time.
const MSIS_UTC: &str = "2025-04-15T09:00:00Z";

fn switches(r: &FitResult) -> Vec<f64> {
    r.params.switches_s().to_vec()
}

fn choice(r: &FitResult) -> String {
    r.mach_choice.as_ref().map_or(String::new(), |c| {
        format!("{}: {}", c.mach_correction, c.reason)
    })
}

/// Quiet vehicles drifting as a database does: no false maneuver with the default
/// options, the drift kept (CD alone, CL alone, both, and through NRLMSIS air).
#[test]
fn drifting_quiet_vehicles_make_no_false_maneuver_by_default() {
    let cases = [
        ("pwl", "none", None),
        ("smooth", "none", None),
        ("hslope", "none", None),
        ("none", "pwl", None),
        ("smooth", "pwl", None),
        ("hslope", "transonic", None),
        ("none", "hslope", None),
        ("none", "hslope_up", Some(MSIS)),
        ("pwl", "none", Some(MSIS)),
        ("none", "smooth", Some(MSIS)),
    ];
    for (cd, cl, air) in cases {
        let truth = flight(cd, cl, air, &[]);
        for (seed, r) in (1..).zip(fits(&truth, "default", 1..=2)) {
            let what = format!("CD {cd}, CL {cl}, air {air:?}, seed {seed}");
            assert!(
                switches(&r).is_empty(),
                "{what}: {:?} ({})",
                switches(&r),
                choice(&r)
            );
            assert!(r.converged(), "{what}");
            assert!(
                r.mach_choice.as_ref().unwrap().mach_correction,
                "{what}: {}",
                choice(&r)
            );
        }
    }
}

/// A transonic bump (+7 % between Mach 0.85 and 1.4, −3 % at 2.5) of CL, or of CD
/// through NRLMSIS air: the fit without the correction makes three steps below
/// Mach 5, and the default asks the drift below Mach 5 only
/// (`mach_choice::drift_tops`), which explains them for fewer effective drivers
/// than a drift over the whole flight (that one lost by a BIC of 28 to 41).
/// Beside it, a 2 % CL step at 650 s (Mach 16) is kept alone, within 1 s and 4
/// sigma, the drift over the whole flight asked too; and a 2 % step at 1000 s
/// (Mach 3) on a vehicle without drift is kept, not taken up by the drift
/// below Mach 5.
#[test]
fn a_transonic_bump_is_a_drift_below_mach_5_and_steps_beside_it_are_kept() {
    for (cd, cl, air) in [
        ("none", "transonic", None),
        ("transonic", "none", Some(MSIS)),
    ] {
        let truth = flight(cd, cl, air, &[]);
        for (seed, r) in (1..).zip(fits(&truth, "default", 1..=2)) {
            let what = format!("CD {cd}, CL {cl}, air {air:?}, seed {seed}");
            let c = r.mach_choice.as_ref().unwrap();
            assert!(
                switches(&r).is_empty(),
                "{what}: {:?} ({})",
                switches(&r),
                c.reason
            );
            assert!(c.mach_correction && r.converged(), "{what}: {}", c.reason);
            assert_eq!(c.drift_below_mach, Some(5.0), "{what}");
        }
    }
    // (drift, step time, within s, whether the drift below Mach 5 is kept; the
    // drift over the whole flight asked too on the bump, which has a step above)
    for (cd, t_s, within_s, drift_kept) in [
        ("transonic", 650.0, 1.0, true),
        ("none", 1000.0, f64::INFINITY, false),
    ] {
        let truth = flight(cd, "none", None, &[(t_s, 0.02)]);
        for (seed, r) in (1..).zip(fits(&truth, "default", 1..=2)) {
            let c = r.mach_choice.as_ref().unwrap();
            let sw = switches(&r);
            assert_eq!(sw.len(), 1, "{cd} seed {seed}: {sw:?} ({})", c.reason);
            let sigma = r.sigma_of(r.params.col_switch(0));
            let miss = (sw[0] - t_s).abs();
            assert!(
                miss < within_s && miss < 4.0 * sigma,
                "{cd} seed {seed}: {} ± {sigma}",
                sw[0]
            );
            assert_eq!(
                c.mach_correction, drift_kept,
                "{cd} seed {seed}: {}",
                c.reason
            );
            assert_eq!(c.drift_below_mach, Some(5.0), "{cd} seed {seed}");
            let both = c.reason.contains("the drift over the whole flight: BIC");
            assert_eq!(both, drift_kept, "{cd} seed {seed}: {}", c.reason);
        }
    }
}

/// The same drifts without the correction: the staircases the default no longer
/// makes (at least 3 false maneuvers in each).
#[test]
fn without_the_correction_the_drifts_are_staircases() {
    for (cd, cl) in [("pwl", "none"), ("none", "pwl"), ("hslope", "none")] {
        let truth = flight(cd, cl, None, &[]);
        for r in fits(&truth, "off", 1..=1) {
            assert!(
                switches(&r).len() >= 3,
                "CD {cd}, CL {cl}: {:?}",
                switches(&r)
            );
        }
    }
}

/// Small steps on a vehicle that does not drift keep the fit without the
/// correction: the default finds what the fit without it finds (the same-model
/// detection limit is the density-corrected fit's, docs/measurements.md).
#[test]
fn small_steps_without_a_drift_keep_the_fit_without_it() {
    for rel in [0.0005, 0.002] {
        let truth = flight("none", "none", None, &[(650.0, rel)]);
        let off = fits(&truth, "off", 1..=3);
        let default = fits(&truth, "default", 1..=3);
        for (seed, (a, b)) in (1..).zip(off.iter().zip(&default)) {
            assert_eq!(switches(a).len(), 1, "{rel} seed {seed}: {:?}", switches(a));
            assert_eq!(switches(a), switches(b), "{rel} seed {seed}: {}", choice(b));
            assert!(!b.mach_choice.as_ref().unwrap().mach_correction);
        }
    }
}

/// A step on a drifting vehicle: a 2 % CL step at 650 s (Mach 16) on the
/// piecewise-linear CD drift is found alone, within 4 sigma and 2 s (seed 1
/// within 1 s; seed 2 1.6 s early with sigma 2.6 s: the drift kept takes up part
/// of the step, and issue 24's 1 s is not met there).
#[test]
fn a_step_on_a_drifting_vehicle_is_found() {
    let truth = flight("pwl", "none", None, &[(650.0, 0.02)]);
    for (seed, r) in (1..).zip(fits(&truth, "default", 1..=2)) {
        let sw = switches(&r);
        assert_eq!(sw.len(), 1, "seed {seed}: {sw:?} ({})", choice(&r));
        let sigma = r.sigma_of(r.params.col_switch(0));
        let miss = (sw[0] - 650.0).abs();
        assert!(
            miss < 2.0 && miss < 4.0 * sigma,
            "seed {seed}: {} ± {sigma}",
            sw[0]
        );
    }
}

/// Thesis-marv's three maneuvers (L/D +124 %, −47 %, −16 %) on a vehicle
/// drifting piecewise linear in CD, through NRLMSIS air: the default keeps the
/// drift and finds the three within 4 sigma and 1.2 s (the third, at Mach 4.6
/// near the drift's dip, 0.6 to 1.07 s early; the others within 0.2 s), where the
/// fit without the correction finds six.
#[test]
fn a_drifting_marv_in_real_air_keeps_its_three_maneuvers() {
    let truth = marv("pwl", "none", Some(MSIS));
    for (seed, r) in (1..).zip(fits(&truth, "default", 1..=3)) {
        let sw = switches(&r);
        assert_eq!(sw.len(), 3, "seed {seed}: {sw:?} ({})", choice(&r));
        assert!(
            r.mach_choice.as_ref().unwrap().mach_correction,
            "seed {seed}"
        );
        for (k, truth_s) in [400.0, 800.0, 1200.0].into_iter().enumerate() {
            let sigma = r.sigma_of(r.params.col_switch(k));
            let miss = (sw[k] - truth_s).abs();
            let slack = if k == 2 { 1.2 } else { 0.2 };
            assert!(
                miss < slack && miss < 4.0 * sigma,
                "seed {seed}: {} ± {sigma}",
                sw[k]
            );
        }
    }
}

/// The drift family's cases: each shape of CD alone, then of CL alone, through
/// the exponential air and then NRLMSIS air.
fn family() -> Vec<(&'static str, &'static str, Option<&'static str>)> {
    let shapes = ["pwl", "transonic", "smooth", "hslope", "hslope_up"];
    [None, Some(MSIS)]
        .into_iter()
        .flat_map(|air| {
            let cd = shapes.iter().map(move |s| (*s, "none", air));
            cd.chain(shapes.iter().map(move |s| ("none", *s, air)))
        })
        .collect()
}

/// A fit with the drift whose start from the staircase does not converge is made
/// again from the first window (`fit::run::afresh_if_stalled`): the CL slope of
/// -10 % through NRLMSIS air, seed 2, whose fit without the correction makes 4
/// steps and whose drift started from them kept 2 and did not converge, is clean,
/// converged, with the drift, and the reason says how it was made.
#[test]
fn a_drift_stalled_on_the_staircase_is_made_again_from_the_first_window() {
    let truth = flight("none", "hslope", Some(MSIS), &[]);
    let r = &fits(&truth, "default", 2..=2)[0];
    let why = choice(r);
    assert!(r.converged(), "{why}");
    assert_eq!(switches(r), Vec::<f64>::new(), "{why}");
    assert!(
        why.starts_with("true") && why.contains("from the first window"),
        "{why}"
    );
    let without = r.mach_choice.as_ref().unwrap().without.maneuvers;
    assert!(
        without >= 2,
        "{without} steps without the correction: {why}"
    );
}

/// The family with the three modes, printed (docs/measurements.md's table; 9
/// minutes, hence ignored), and checked where the table is the same in every
/// case: `off` makes at least 2 false maneuvers in every fit, `on` none, and the
/// default at least 39 clean fits of 40.
#[test]
#[ignore]
fn the_drift_family_in_every_mode() {
    let mut clean_by_default = 0;
    for (cd, cl, air) in family() {
        let truth = flight(cd, cl, air, &[]);
        for m in ["off", "on", "default"] {
            let n: Vec<usize> = fits(&truth, m, 1..=2)
                .iter()
                .map(|r| switches(r).len())
                .collect();
            println!(
                "CD {cd:9} CL {cl:9} air {:5} {m:8} false maneuvers {n:?}",
                air.map_or("exp", |_| "msis")
            );
            match m {
                "off" => assert!(n.iter().all(|&k| k >= 2), "{cd} {cl} {air:?} off: {n:?}"),
                "on" => assert!(n.iter().all(|&k| k == 0), "{cd} {cl} {air:?} on: {n:?}"),
                _ => clean_by_default += n.iter().filter(|&&k| k == 0).count(),
            }
        }
    }
    assert!(
        clean_by_default >= 39,
        "{clean_by_default} of 40 clean by default"
    );
}

/// The family by default on dated tracks, fitted over the climatology along the
/// track (the exponential flights and the NRLMSIS ones alike; docs/measurements.md):
/// 40 clean fits of 40 (39 undated).
#[test]
#[ignore]
fn the_drift_family_dated_over_the_climatology() {
    let mut clean = 0;
    for (cd, cl, air) in family() {
        let fits = dated_fits(&flight(cd, cl, air, &[]), 1..=2);
        let n: Vec<usize> = fits.iter().map(|r| switches(r).len()).collect();
        println!(
            "CD {cd:9} CL {cl:9} air {:5} dated default false maneuvers {n:?} ({})",
            air.map_or("exp", |_| "msis"),
            choice(&fits[0])
        );
        assert!(fits
            .iter()
            .all(|r| r.options.earth.atmosphere.describe().contains("NRLMSISE")));
        clean += n.iter().filter(|&&k| k == 0).count();
    }
    assert!(clean >= 40, "{clean} of 40 clean by default, dated");
}

/// A measurement: `MACH_CASE=cd:cl:air:rel@t,...` (air `exp` or a profile's name),
/// `MACH_MODE`, `MACH_SEEDS=N`, and the prior's `MACH_SIGMA`, `MACH_CORRELATION`,
/// `MACH_KNOTS` if given: each fit's switches and choice, printed.
#[test]
#[ignore]
fn measure_one_case() {
    let Ok(case) = std::env::var("MACH_CASE") else {
        return;
    };
    let f: Vec<&str> = case.split(':').collect();
    let steps: Vec<(f64, f64)> = f
        .get(3)
        .filter(|s| **s != "marv")
        .map(|s| {
            s.split(',')
                .filter(|x| !x.is_empty())
                .map(|x| {
                    let (rel, t) = x.split_once('@').unwrap();
                    (t.parse().unwrap(), rel.parse().unwrap())
                })
                .collect()
        })
        .unwrap_or_default();
    let air = (f[2] != "exp").then_some(f[2]);
    let truth = if f[3..].first() == Some(&"marv") {
        marv(f[0], f[1], air)
    } else {
        flight(f[0], f[1], air, &steps)
    };
    let m = std::env::var("MACH_MODE").unwrap_or("default".into());
    let n: u64 = std::env::var("MACH_SEEDS").map_or(3, |s| s.parse().unwrap());
    let mut opts = mode(if m == "none" { "off" } else { &m });
    if m == "none" {
        opts.density_correction = reentry_fit::fit::DensityCorrectionOptions::off();
    }
    let env = |k: &str| std::env::var(k).ok().map(|v| v.parse::<f64>().unwrap());
    let mc = &mut opts.mach_correction;
    mc.sigma_ln = env("MACH_SIGMA").unwrap_or(mc.sigma_ln);
    mc.correlation_ln_mach = env("MACH_CORRELATION").unwrap_or(mc.correlation_ln_mach);
    mc.knot_spacing_ln_mach = env("MACH_KNOTS").unwrap_or(mc.knot_spacing_ln_mach);
    for (seed, r) in (1..).zip(fits_with(&truth, &opts, 1..=n)) {
        let sw: Vec<String> = (0..r.params.switches_s().len())
            .map(|k| {
                format!(
                    "{:.2}±{:.2}",
                    r.params.switches_s()[k],
                    r.sigma_of(r.params.col_switch(k))
                )
            })
            .collect();
        println!("{case} {m} seed {seed}: {sw:?} {}", choice(&r));
    }
}

/// The effective drivers the Mach choice counts: all of them without a prior
/// (the Jacobian's rank exactly), fewer with the priors' rows (each prior-held
/// coefficient counts less than one, none less than zero).
#[test]
fn effective_drivers_are_the_rank_less_what_the_priors_hold() {
    let truth = flight("none", "none", None, &[]);
    let track = noisy_track(&truth, 0.05, 1, 6378.0);
    let mut bare = mode("off");
    bare.density_correction = reentry_fit::fit::DensityCorrectionOptions::off();
    let r = fit(&track, &bare).unwrap();
    let c = &r.covariance;
    assert!((c.effective_parameters - c.jacobian_rank as f64).abs() < 1e-9);
    for m in ["off", "on"] {
        let r = fit(&track, &mode(m)).unwrap();
        let c = &r.covariance;
        let held = r.free.len() - 8; // the state, L/D and ln CD are not prior-held
        let k = c.effective_parameters;
        assert!(
            k < c.jacobian_rank as f64 - 0.5 && k > (c.jacobian_rank - held) as f64,
            "{m}: {k} of rank {} ({held} prior-held)",
            c.jacobian_rank
        );
    }
}

/// The choice: a fit that converged before one that did not, else the lower BIC.
#[test]
fn the_mach_choice_prefers_a_converged_fit_then_the_lower_bic() {
    use reentry_fit::fit::mach_choice::{ChoiceFit, MachChoice};
    let steps = ChoiceFit::with_effective(6, 50, 40.0, 4200.0, 4000);
    let drift = ChoiceFit::with_effective(0, 70, 42.0, 4150.0, 4000);
    assert!((drift.bic - (4150.0 + 42.0 * 4000f64.ln())).abs() < 1e-9);
    assert!(MachChoice::decide(steps, true, drift, true).mach_correction);
    assert!(!MachChoice::decide(steps, true, drift, false).mach_correction);
    assert!(MachChoice::decide(steps, false, drift, true).mach_correction);
    assert!(!MachChoice::decide(steps, false, drift, false).mach_correction);
    assert!(!MachChoice::decide(drift, true, steps, true).mach_correction);
}
