//! Impact prediction from a fit (`fit::impact`): coverage of the 95 % ellipses over
//! seeds on a partial track, linearized against Monte-Carlo, determinism, ellipse
//! geometry. Every track is made here from a seed.

mod common;

use std::path::Path;

use rayon::prelude::*;
use reentry_fit::fit::impact::{
    impact_jacobian, predict_impact, Ellipse, ImpactPrediction, CHI2_2DOF_95, DEFAULT_STEP_FRACTION,
};
use reentry_fit::fit::{fit, DensityCorrectionOptions, FitOptions, FitResult};
use reentry_fit::model::state::idx;
use reentry_fit::scenario::Scenario;
use reentry_fit::synth::{synthesize, SynthOptions};
use reentry_fit::trajectory::{EndReason, Trajectory};

const TRACK_END_S: f64 = 900.0;
const SAMPLES: usize = 200;

fn scenario_path() -> std::path::PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("data/scenarios/thesis-marv.toml")
}

/// thesis-marv as bundled (switches at 400, 800, 1200 s; thesis heading).
fn marv() -> Scenario {
    Scenario::load(&scenario_path()).unwrap()
}

/// thesis-marv without its last segment (the one starting at 1200 s): segment 3
/// flies to the ground, so "no further maneuver after the track" holds.
fn marv_no_late_switch() -> Scenario {
    let path = scenario_path();
    let text = std::fs::read_to_string(&path).unwrap();
    let start = text.rfind("[[segments]]").expect("a [[segments]] table");
    let rest = &text[start..];
    assert!(
        rest.contains("start_s = 1200.0"),
        "last segment is the 1200-s one"
    );
    // The table runs to the next blank line.
    let end = rest.find("\n\n").map_or(text.len(), |i| start + i);
    let edited = format!("{}{}", &text[..start], &text[end..]);
    let s = Scenario::parse(&path, &edited).unwrap();
    assert_eq!(s.schedule.switch_times_s, vec![400.0, 800.0]);
    s
}

/// The fit of the first 900 s of `truth` with the thesis's pure model (no density
/// correction): the flight's air is the model's, the claims of the same-model tests.
fn fit_partial(s: &Scenario, truth: &Trajectory, seed: u64) -> FitResult {
    fit_partial_with(s, truth, seed, DensityCorrectionOptions::off())
}

fn fit_partial_with(
    s: &Scenario,
    truth: &Trajectory,
    seed: u64,
    density_correction: DensityCorrectionOptions,
) -> FitResult {
    let track = synthesize(
        truth,
        &SynthOptions {
            t_end_s: Some(TRACK_END_S),
            ..common::sampling(1.0, 0.05, seed)
        },
    )
    .expect("synthesizes");
    let opts = FitOptions {
        heading: s.propagator.heading_rate,
        density_correction,
        ..FitOptions::default()
    };
    fit(&track, &opts).unwrap()
}

/// True impact (lat, lon) in degrees: the end of the truth trajectory.
fn true_impact_deg(truth: &Trajectory) -> (f64, f64) {
    assert_eq!(truth.end, EndReason::Ground);
    let y = truth.state_at(truth.t_end_s());
    (y[idx::LAT].to_degrees(), y[idx::LON].to_degrees())
}

/// One seed: the prediction, and the true impact's (north, east) offset from it.
struct Case {
    seed: u64,
    pred: ImpactPrediction,
    truth_ne_km: (f64, f64),
    dt_true_s: f64,
}

fn cases(s: &Scenario) -> Vec<Case> {
    cases_with(s, DensityCorrectionOptions::off())
}

fn cases_with(s: &Scenario, density: DensityCorrectionOptions) -> Vec<Case> {
    let truth = s.fly().unwrap();
    let (lat, lon) = true_impact_deg(&truth);
    (1..=20u64)
        .into_par_iter()
        .map(|seed| {
            let r = fit_partial_with(s, &truth, seed, density);
            let pred = predict_impact(
                &r,
                &reentry_fit::fit::ImpactOptions {
                    samples: SAMPLES,
                    seed,
                },
            )
            .unwrap();
            let truth_ne_km = pred.offset_km(lat, lon, r.propagator.earth.radius_km);
            Case {
                seed,
                dt_true_s: truth.t_end_s() - pred.t_s,
                pred,
                truth_ne_km,
            }
        })
        .collect()
}

fn summarize(label: &str, cs: &[Case]) -> (usize, usize) {
    let lin = cs
        .iter()
        .filter(|c| {
            c.pred
                .linearized
                .contains_95(c.truth_ne_km.0, c.truth_ne_km.1)
        })
        .count();
    let mc = cs
        .iter()
        .filter(|c| {
            c.pred
                .monte_carlo
                .as_ref()
                .is_some_and(|m| m.contains_95(c.truth_ne_km.0, c.truth_ne_km.1))
        })
        .count();
    let mut miss: Vec<f64> = cs
        .iter()
        .map(|c| c.truth_ne_km.0.hypot(c.truth_ne_km.1))
        .collect();
    miss.sort_by(f64::total_cmp);
    let mut a: Vec<f64> = cs
        .iter()
        .map(|c| c.pred.linearized.ellipse_95.semi_major_km)
        .collect();
    a.sort_by(f64::total_cmp);
    let mut b: Vec<f64> = cs
        .iter()
        .map(|c| c.pred.linearized.ellipse_95.semi_minor_km)
        .collect();
    b.sort_by(f64::total_cmp);
    let failed: usize = cs.iter().map(|c| c.pred.failed_samples).sum();
    let c0 = &cs[0];
    eprintln!(
        "{label}: true impact inside the 95 % ellipse: linearized {lin}/20, Monte-Carlo {mc}/20; \
         miss distance median {:.3} km (max {:.3}); linearized ellipse semi-axes median \
         {:.3} x {:.3} km; seed {} nominal t {:.1} s (true - nominal {:.2} s), sigma_t {:.3} s, \
         azimuth {:.1} deg; failed MC draws {failed}",
        miss[miss.len() / 2],
        miss[miss.len() - 1],
        a[a.len() / 2],
        b[b.len() / 2],
        c0.seed,
        c0.pred.t_s,
        c0.dt_true_s,
        c0.pred.linearized.sigma_t_s,
        c0.pred.linearized.ellipse_95.major_axis_azimuth_deg,
    );
    (lin, mc)
}

#[test]
fn true_impact_inside_the_95_ellipses_over_twenty_seeds_of_a_900s_track() {
    // No maneuver after the track: the assumption holds, the ellipses must cover.
    let held = cases(&marv_no_late_switch());
    let (lin, mc) = summarize("marv without the 1200-s switch", &held);
    // The real marv switches at 1200 s, after the track: the prediction is biased.
    let marv = cases(&marv());
    for c in held.iter().chain(&marv) {
        let p = &c.pred;
        let m = p.monte_carlo.as_ref().expect("Monte-Carlo spread");
        assert!(
            [
                p.t_s,
                p.lat_deg,
                p.lon_deg,
                c.truth_ne_km.0,
                c.truth_ne_km.1
            ]
            .iter()
            .chain(&[
                p.linearized.sigma_north_km,
                p.linearized.sigma_east_km,
                p.linearized.sigma_t_s,
                m.sigma_north_km,
                m.sigma_east_km,
                m.sigma_t_s,
            ])
            .all(|v| v.is_finite()),
            "seed {}: {p:?}",
            c.seed
        );
        assert!(p.failed_samples < SAMPLES / 10, "seed {}", c.seed);
    }
    // The numbers of docs/measurements.md: 19 of 20 for both, and 0 of 20 when the assumption
    // fails.
    assert!(lin >= 19, "linearized ellipse covers the truth in {lin}/20");
    assert!(mc >= 19, "Monte-Carlo ellipse covers the truth in {mc}/20");
    let (lin_b, mc_b) = summarize("thesis-marv", &marv);
    assert_eq!(
        (lin_b, mc_b),
        (0, 0),
        "a maneuver after the track is not covered"
    );
}

/// thesis-marv without its late switch, flown through a bundled NRLMSIS 2.0
/// profile, tracked to 900 s and fitted with the default model (exponential air
/// plus its correction) knowing nothing of the table (issue 12, item 8).
#[test]
fn real_air_impact_is_inside_the_95_ellipses_and_the_ellipses_are_honest() {
    let table = Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("data/atmospheres/msis2-2025-04-15-lat+30-lon-150-f130-ap12.csv");
    let base = marv_no_late_switch();
    let path = scenario_path();
    let text = std::fs::read_to_string(&path).unwrap();
    let start = text.rfind("[[segments]]").unwrap();
    let rest = &text[start..];
    let end = rest.find("\n\n").map_or(text.len(), |i| start + i);
    let edited = format!(
        "{}{}\n[atmosphere]\nmodel = \"table\"\nfile = \"{}\"\n",
        &text[..start],
        &text[end..],
        table.display()
    );
    let s = Scenario::parse(&path, &edited).unwrap();
    assert_eq!(s.schedule.switch_times_s, base.schedule.switch_times_s);
    let cs = cases_with(&s, DensityCorrectionOptions::default());
    let (lin, mc) = summarize("real air (NRLMSIS table), correction on", &cs);
    let m2: Vec<(f64, f64)> = cs
        .iter()
        .map(|c| {
            let (n, e) = c.truth_ne_km;
            (
                c.pred.linearized.mahalanobis2(n, e),
                c.pred.monte_carlo.as_ref().unwrap().mahalanobis2(n, e),
            )
        })
        .collect();
    let mean_lin = m2.iter().map(|m| m.0).sum::<f64>() / m2.len() as f64;
    let mean_mc = m2.iter().map(|m| m.1).sum::<f64>() / m2.len() as f64;
    eprintln!("mean squared Mahalanobis distance: linearized {mean_lin:.3}, Monte-Carlo {mean_mc:.3} (2 is honest); {m2:.2?}");
    assert!(lin >= 18, "linearized ellipse covers the truth in {lin}/20");
    assert!(mc >= 18, "Monte-Carlo ellipse covers the truth in {mc}/20");
    for m in [mean_lin, mean_mc] {
        assert!(
            (1.0..=3.0).contains(&m),
            "mean squared Mahalanobis distance {m}"
        );
    }
}

#[test]
fn linearized_and_monte_carlo_agree_and_the_map_is_linear() {
    let s = marv_no_late_switch();
    let truth = s.fly().unwrap();
    let r = fit_partial(&s, &truth, 3);
    let p = predict_impact(
        &r,
        &reentry_fit::fit::ImpactOptions {
            samples: 4000,
            seed: 7,
        },
    )
    .unwrap();
    let (l, m) = (&p.linearized, p.monte_carlo.as_ref().unwrap());
    eprintln!(
        "seed 3, 4000 draws: sigma north {:.4} / {:.4} km, east {:.4} / {:.4} km, t {:.4} / {:.4} s, \
         corr {:.3} / {:.3} (linearized / Monte-Carlo); MC mean offset ({:.4}, {:.4}) km",
        l.sigma_north_km,
        m.sigma_north_km,
        l.sigma_east_km,
        m.sigma_east_km,
        l.sigma_t_s,
        m.sigma_t_s,
        l.corr_north_east,
        m.corr_north_east,
        m.mean_north_km,
        m.mean_east_km,
    );
    for (a, b, what) in [
        (l.sigma_north_km, m.sigma_north_km, "north"),
        (l.sigma_east_km, m.sigma_east_km, "east"),
        (l.sigma_t_s, m.sigma_t_s, "time"),
    ] {
        assert!((b / a - 1.0).abs() < 0.03, "{what}: linearized {a}, MC {b}");
    }
    // Central differences with the default step and twice it agree: the map is
    // linear at the scale of the step.
    let j1 = impact_jacobian(&r, DEFAULT_STEP_FRACTION).unwrap();
    let j2 = impact_jacobian(&r, 2.0 * DEFAULT_STEP_FRACTION).unwrap();
    let sig: Vec<f64> = r.free.iter().map(|&c| r.sigma_of(c)).collect();
    for i in 0..3 {
        // Compare in 1-sigma effects, relative to the largest of the row.
        let row_max = (0..sig.len())
            .map(|k| (j1[(i, k)] * sig[k]).abs())
            .fold(0.0, f64::max);
        for (k, s) in sig.iter().enumerate() {
            let d = ((j1[(i, k)] - j2[(i, k)]) * s).abs();
            assert!(
                d <= 1e-3 * row_max,
                "row {i} column {}: {} vs {}",
                r.params.name(r.free[k]),
                j1[(i, k)],
                j2[(i, k)]
            );
        }
    }
}

#[test]
fn same_seed_same_prediction_bit_for_bit() {
    let s = marv();
    let truth = s.fly().unwrap();
    let r = fit_partial(&s, &truth, 5);
    let a = serde_json::to_string(
        &predict_impact(
            &r,
            &reentry_fit::fit::ImpactOptions {
                samples: 64,
                seed: 11,
            },
        )
        .unwrap(),
    )
    .unwrap();
    let b = serde_json::to_string(
        &predict_impact(
            &r,
            &reentry_fit::fit::ImpactOptions {
                samples: 64,
                seed: 11,
            },
        )
        .unwrap(),
    )
    .unwrap();
    assert_eq!(a, b);
    // Another thread count gives the same bits.
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(1)
        .build()
        .unwrap();
    let c = pool.install(|| {
        serde_json::to_string(
            &predict_impact(
                &r,
                &reentry_fit::fit::ImpactOptions {
                    samples: 64,
                    seed: 11,
                },
            )
            .unwrap(),
        )
    });
    assert_eq!(a, c.unwrap());
    let d = serde_json::to_string(
        &predict_impact(
            &r,
            &reentry_fit::fit::ImpactOptions {
                samples: 64,
                seed: 12,
            },
        )
        .unwrap(),
    )
    .unwrap();
    assert_ne!(a, d, "another seed, other draws");
    // No draws: no Monte-Carlo spread.
    let none = predict_impact(
        &r,
        &reentry_fit::fit::ImpactOptions {
            samples: 0,
            seed: 11,
        },
    )
    .unwrap();
    assert!(none.monte_carlo.is_none());
    assert_eq!(none.failed_samples, 0);
}

#[test]
fn bad_inputs_are_errors_not_panics() {
    let s = marv();
    let truth = s.fly().unwrap();
    let r = fit_partial(&s, &truth, 2);
    let mut bad = r.clone();
    bad.covariance.matrix = nalgebra::DMatrix::zeros(2, 2);
    assert!(predict_impact(
        &bad,
        &reentry_fit::fit::ImpactOptions {
            samples: 10,
            seed: 1
        }
    )
    .is_err());
    let mut bad = r.clone();
    bad.params.schedule.segments[0].cd = -1.0;
    assert!(predict_impact(
        &bad,
        &reentry_fit::fit::ImpactOptions {
            samples: 10,
            seed: 1
        }
    )
    .is_err());
    let mut bad = r.clone();
    bad.params.x0[0] = f64::NAN;
    assert!(predict_impact(
        &bad,
        &reentry_fit::fit::ImpactOptions {
            samples: 10,
            seed: 1
        }
    )
    .is_err());
    let mut bad = r.clone();
    bad.covariance.matrix[(0, 0)] = f64::INFINITY;
    assert!(predict_impact(
        &bad,
        &reentry_fit::fit::ImpactOptions {
            samples: 10,
            seed: 1
        }
    )
    .is_err());
    assert!(impact_jacobian(&r, 0.0).is_err());
    // A covariance that is not positive definite still samples (eigen-decomposition
    // with negative eigenvalues clipped).
    let mut indef = r.clone();
    indef.covariance.matrix[(0, 0)] = -indef.covariance.matrix[(0, 0)];
    let p = predict_impact(
        &indef,
        &reentry_fit::fit::ImpactOptions {
            samples: 20,
            seed: 1,
        },
    )
    .unwrap();
    assert!(p.monte_carlo.is_some());
}

#[test]
fn ellipse_from_a_diagonal_covariance_has_axes_sqrt_k2_c() {
    let k2 = CHI2_2DOF_95;
    assert!((k2 - 5.991).abs() < 1e-3);
    let e = Ellipse::from_cov(4.0, 0.0, 1.0, k2);
    assert!((e.semi_major_km - (k2 * 4.0).sqrt()).abs() < 1e-12);
    assert!((e.semi_minor_km - k2.sqrt()).abs() < 1e-12);
    assert!(e.major_axis_azimuth_deg.abs() < 1e-12, "{e:?}");
    let e = Ellipse::from_cov(1.0, 0.0, 9.0, k2);
    assert!((e.semi_major_km - (k2 * 9.0).sqrt()).abs() < 1e-12);
    assert!((e.semi_minor_km - k2.sqrt()).abs() < 1e-12);
    assert!((e.major_axis_azimuth_deg - 90.0).abs() < 1e-9, "{e:?}");
    // Correlated: major axis at 45 deg for equal variances and positive covariance.
    let e = Ellipse::from_cov(2.0, 1.0, 2.0, 1.0);
    assert!((e.major_axis_azimuth_deg - 45.0).abs() < 1e-9);
    assert!((e.semi_major_km - 3f64.sqrt()).abs() < 1e-12);
    assert!((e.semi_minor_km - 1.0).abs() < 1e-12);
    // Containment along the axes.
    let e = Ellipse::from_cov(4.0, 0.0, 1.0, 1.0); // a = 2 north, b = 1 east
    assert!(e.contains(0.0, 0.0, 1.99, 0.0));
    assert!(!e.contains(0.0, 0.0, 2.01, 0.0));
    assert!(e.contains(0.0, 0.0, 0.0, 0.99));
    assert!(!e.contains(0.0, 0.0, 0.0, 1.01));
    assert!(e.contains(10.0, 5.0, 11.0, 5.5));
    // The outline: n points, each on the ellipse.
    let r = 6378.0;
    let pts = e.outline(25.0, -140.0, r, 36);
    assert_eq!(pts.len(), 36);
    for &(lat, lon) in &pts {
        let (n, ee) = reentry_fit::fit::impact::local_north_east_km(25.0, -140.0, lat, lon, r);
        let q = (n / 2.0).powi(2) + ee.powi(2);
        assert!((q - 1.0).abs() < 1e-9, "{q}");
    }
    assert!(e.outline(25.0, -140.0, r, 0).is_empty());
    // Not-finite input: NaN, no panic.
    let e = Ellipse::from_cov(f64::NAN, 0.0, 1.0, k2);
    assert!(e.semi_major_km.is_nan());
}
