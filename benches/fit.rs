//! `fit/thesis_marv_1hz`: the full detection on the bundled 1-Hz marv fixture (guess,
//! growing windows, scans, refits, covariance). Target: median <= 0.2 s.
//! `fit/thesis_marv_1hz_central_differences`: the same with the Jacobian by central
//! differences (rayon) instead of the variational equations, for comparison.

use std::path::Path;

use criterion::{criterion_group, criterion_main, Criterion};
use reentry_fit::fit::{fit_track, FitOptions, JacobianMethod};
use reentry_fit::track;

fn bench(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/thesis-marv-1hz.csv");
    let track = track::read_csv(&path).expect("fixture reads");
    let mut group = c.benchmark_group("fit");
    group.sample_size(10);
    for (id, jacobian) in [
        ("thesis_marv_1hz", JacobianMethod::Variational),
        (
            "thesis_marv_1hz_central_differences",
            JacobianMethod::CentralDifference,
        ),
    ] {
        let opts = FitOptions {
            jacobian,
            ..FitOptions::default()
        };
        let r = fit_track(&track, &opts).expect("fit runs");
        eprintln!(
            "fit/{id}: converged {}, {} maneuvers at {:?}, {} iterations, {} model evaluations, {} integrations, {} RHS evaluations",
            r.converged,
            r.params.switches_s.len(),
            r.params.switches_s,
            r.iterations,
            r.model_evaluations,
            r.integrations,
            r.rhs_evaluations
        );
        group.bench_function(id, |b| {
            b.iter(|| std::hint::black_box(fit_track(&track, &opts).expect("fit runs")))
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
