//! `fit/thesis_marv_1hz`: the full detection on the bundled 1-Hz marv fixture (guess,
//! growing windows, scans, refits, covariance). Target: median <= 0.25 s.
//! `fit/thesis_marv_1hz_central_differences`: the same with the Jacobian by central
//! differences (rayon) instead of the variational equations, for comparison.
//! `fit/thesis_marv_mach_1hz`: the same fixture with the Mach correction on
//! (`--mach-correction on`), for its cost; `fit/thesis_marv_mach_auto_1hz` with it
//! left to the data (`auto`: two fits, since the track has maneuvers).
//! `fit/thesis_marv_real_air_1hz`: thesis-marv flown through a bundled NRLMSIS 2.0
//! profile (data/atmospheres/), 1 Hz, sigma 0.05 km, fitted with the default model
//! (exponential air and its density correction). Target: median <= 0.4 s.
//! `fit/radar_marv_1hz`: thesis-marv seen by nine radar sites (range, azimuth,
//! elevation, range rate), fitted on the measurements.
//! `fit/thesis_marv_bank_free_1hz`: the fixture with `--bank free` (target: at most
//! 1.3 times `fit/thesis_marv_1hz`); `fit/shuttle_like_1hz` and
//! `fit/glide_reversals_1hz`: the bundled banked fixtures (fixtures/bank/).
//! `impact/thesis_marv_900s`: the impact prediction (linearized and 500 Monte-Carlo
//! draws) from a fit of the first 900 s of the fixture.

use std::path::Path;

use criterion::{criterion_group, criterion_main, Criterion};
use reentry_fit::fit::{
    fit, BankFit, DensityCorrectionOptions, FitOptions, JacobianMethod, MachCorrectionOptions,
};
use reentry_fit::geodesy::Site;
use reentry_fit::scenario::Scenario;
use reentry_fit::synth::{synthesize_radar, RadarSynth, SynthOptions};
use reentry_fit::track;

/// `scenario` flown and sampled at 1 Hz with 0.05 km of noise (seed 1).
fn track_1hz(scenario: &Scenario) -> reentry_fit::track::Track {
    reentry_fit::synth::synthesize(
        &scenario.fly().expect("flies"),
        &SynthOptions {
            dt_s: 1.0,
            sigma_km: 0.05,
            seed: 1,
            t_start_s: None,
            t_end_s: None,
        },
    )
    .expect("synthesizes")
}

fn bench(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/thesis-marv-1hz.csv");
    let track = track::read_csv(&path).expect("fixture reads");
    let mut group = c.benchmark_group("fit");
    group.sample_size(10);
    let mach = |enabled: bool| MachCorrectionOptions {
        enabled,
        auto: false,
        ..MachCorrectionOptions::default()
    };
    // The default (`--mach-correction auto` since issue 24: the fixture has
    // maneuvers, so the fit with the correction runs too, started from the one
    // without), the model without the correction (the default before), central
    // differences of that model, and the correction on.
    for (id, jacobian, mach_correction) in [
        (
            "thesis_marv_1hz",
            JacobianMethod::Variational,
            MachCorrectionOptions::default(),
        ),
        (
            "thesis_marv_mach_off_1hz",
            JacobianMethod::Variational,
            mach(false),
        ),
        (
            "thesis_marv_1hz_central_differences",
            JacobianMethod::CentralDifference,
            mach(false),
        ),
        (
            "thesis_marv_mach_1hz",
            JacobianMethod::Variational,
            mach(true),
        ),
    ] {
        let opts = FitOptions {
            jacobian,
            mach_correction,
            ..FitOptions::default()
        };
        let r = fit(&track, &opts).expect("fit runs");
        eprintln!(
            "fit/{id}: converged {}, {} maneuvers at {:?}, {} iterations, {} model evaluations, {} integrations, {} RHS evaluations",
            r.converged(),
            r.params.switches_s().len(),
            r.params.switches_s(),
            r.work.iterations,
            r.work.model_evaluations,
            r.work.integrations,
            r.work.rhs_evaluations
        );
        group.bench_function(id, |b| {
            b.iter(|| std::hint::black_box(fit(&track, &opts).expect("fit runs")))
        });
    }
    // Banks (issue 23): the zero-bank fixture with the bank fitted, for what the
    // third column per segment costs (the target: at most 1.3 times
    // `fit/thesis_marv_1hz`), and the bundled banked fixtures: the Shuttle-like
    // entry (bank ±70°, three reversals) and the glide (L/D 2.5, bank ±40°, three
    // reversals; without the density correction, with which its fit stalls and
    // converges only after the corrections' restart, docs/model.md "Least squares":
    // this bench times the model, not the restart).
    let bank_free = FitOptions {
        bank: BankFit::Free,
        ..FitOptions::default()
    };
    for (id, file, opts) in [
        (
            "thesis_marv_bank_free_1hz",
            "fixtures/thesis-marv-1hz.csv",
            bank_free.clone(),
        ),
        (
            "shuttle_like_1hz",
            "fixtures/bank/shuttle-like-1hz.csv",
            bank_free.clone(),
        ),
        (
            "glide_reversals_1hz",
            "fixtures/bank/glide-reversals-1hz.csv",
            FitOptions {
                density_correction: DensityCorrectionOptions::off(),
                ..bank_free.clone()
            },
        ),
    ] {
        let t = track::read_csv(&Path::new(env!("CARGO_MANIFEST_DIR")).join(file))
            .expect("fixture reads");
        let r = fit(&t, &opts).expect("fit runs");
        eprintln!(
            "fit/{id}: converged {}, {} maneuvers at {:?}, {} iterations, {} integrations",
            r.converged(),
            r.params.switches_s().len(),
            r.params.switches_s(),
            r.work.iterations,
            r.work.integrations,
        );
        group.bench_function(id, |b| {
            b.iter(|| std::hint::black_box(fit(&t, &opts).expect("fit runs")))
        });
    }
    // Rolls flown by the fit (issue 23): the Shuttle-like entry with its 140°
    // reversals flown as rolls at 10°/s (14 s each), fitted with the default
    // options (the rate estimated).
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let shuttle = root.join("data/scenarios/shuttle-like.toml");
    let text = std::fs::read_to_string(&shuttle)
        .expect("bundled scenario reads")
        .replace("[vehicle]\n", "[vehicle]\nroll_rate_deg_s = 10.0\n");
    let rolling = Scenario::parse(&shuttle, &text).expect("the rolling scenario parses");
    assert!(!rolling.rolls.is_empty(), "the scenario flies rolls");
    let rolling_track = track_1hz(&rolling);
    let r = fit(&rolling_track, &FitOptions::default()).expect("fit runs");
    eprintln!(
        "fit/shuttle_like_rolls_1hz: {} maneuvers at {:?}, roll rate {:?} s/rad, {} integrations",
        r.params.switches_s().len(),
        r.params.switches_s(),
        r.params.roll_s_per_rad,
        r.work.integrations
    );
    group.bench_function("shuttle_like_rolls_1hz", |b| {
        b.iter(|| {
            std::hint::black_box(fit(&rolling_track, &FitOptions::default()).expect("fit runs"))
        })
    });
    // Real air: thesis-marv through an NRLMSIS profile.
    let text = std::fs::read_to_string(root.join("data/scenarios/thesis-marv.toml"))
        .expect("bundled scenario reads");
    let text = format!(
        "{text}\n[atmosphere]\nmodel = \"table\"\nfile = \"{}\"\n",
        root.join("data/atmospheres/msis2-2025-04-15-lat+30-lon-150-f130-ap12.csv")
            .display()
    );
    let real = Scenario::parse(&root.join("data/scenarios/thesis-marv.toml"), &text)
        .expect("scenario with a table parses");
    let real_track = track_1hz(&real);
    let opts = FitOptions::default();
    let r = fit(&real_track, &opts).expect("fit runs");
    eprintln!(
        "fit/thesis_marv_real_air_1hz: {} maneuvers at {:?}, {} integrations",
        r.params.switches_s().len(),
        r.params.switches_s(),
        r.work.integrations
    );
    group.bench_function("thesis_marv_real_air_1hz", |b| {
        b.iter(|| std::hint::black_box(fit(&real_track, &opts).expect("fit runs")))
    });
    // Radar: nine sites under the thesis's ground track as published (its heading
    // sign; as in the README).
    let scenario = Scenario::load(&root.join("data/scenarios/thesis-marv-as-published.toml"))
        .expect("bundled scenario loads");
    let truth = scenario.fly().expect("flies");
    let sites: Vec<Site> = [
        (28.0_f64, -134.0_f64),
        (33.0, -127.0),
        (38.0, -120.0),
        (44.0, -112.0),
        (50.0, -104.0),
        (56.0, -97.0),
        (62.0, -91.0),
        (67.0, -86.0),
        (70.5, -84.0),
    ]
    .iter()
    .map(|&(lat, lon)| Site::wgs84(lat.to_radians(), lon.to_radians(), 0.0))
    .collect();
    let radar = synthesize_radar(
        &truth,
        &SynthOptions {
            dt_s: 1.0,
            sigma_km: 0.0,
            seed: 3,
            t_start_s: None,
            t_end_s: None,
        },
        &RadarSynth {
            sites,
            sigma: [0.03, 0.02_f64.to_radians(), 0.02_f64.to_radians(), 1e-3],
            range_rate: true,
            min_elevation_rad: 1.0_f64.to_radians(),
        },
    )
    .expect("synthesizes");
    let opts = FitOptions {
        heading: scenario.propagator.heading_rate,
        ..FitOptions::default()
    };
    let r = fit(&radar, &opts).expect("fit runs");
    eprintln!(
        "fit/radar_marv_1hz: {} points, {} maneuvers, {} integrations",
        radar.points.len(),
        r.params.switches_s().len(),
        r.work.integrations
    );
    group.bench_function("radar_marv_1hz", |b| {
        b.iter(|| std::hint::black_box(fit(&radar, &opts).expect("fit runs")))
    });
    group.finish();

    // Impact from the first 900 s of the fixture.
    let mut first = track.clone();
    first.points.retain(|p| p.t_s <= 900.0);
    let opts = FitOptions::default();
    let res = fit(&first, &opts).expect("fit runs");
    let mut group = c.benchmark_group("impact");
    group.sample_size(10);
    group.bench_function("thesis_marv_900s", |b| {
        b.iter(|| {
            std::hint::black_box(
                reentry_fit::fit::impact::predict_impact(
                    &res,
                    &reentry_fit::fit::ImpactOptions {
                        samples: 500,
                        seed: 1,
                    },
                )
                .expect("predicts"),
            )
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
