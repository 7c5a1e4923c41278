//! `simulate/*`: a whole flight to the ground with 1-s output, as `reentry-fit
//! simulate` does it (scenario parsed once outside the timing; integration, ground
//! event and the sampled 1-s grid inside). Target: median <= 100 us for thesis_marv.
//!
//! Also its two halves (`thesis_marv_integration_only`, `thesis_marv_sampling_only`)
//! and its floor, `thesis_marv_rhs_chain`: as many right-hand-side evaluations as the
//! flight takes, each fed by the one before (y += dt·f(y), as the Runge–Kutta stages
//! are), with no stepper at all. The integrator cannot beat that chain: every stage
//! waits for the previous derivative.

use std::path::Path;

use criterion::{criterion_group, criterion_main, Criterion};
use reentry_fit::integrate::OdeSystem;
use reentry_fit::model::EntryDynamics;
use reentry_fit::scenario::Scenario;

fn bench(c: &mut Criterion) {
    let mut group = c.benchmark_group("simulate");
    for name in ["thesis_marv", "thesis_constant"] {
        let path = format!(
            "{}/data/scenarios/{}.toml",
            env!("CARGO_MANIFEST_DIR"),
            name.replace('_', "-")
        );
        let scenario = Scenario::load(Path::new(&path)).expect("bundled scenario loads");
        let traj = scenario.fly().expect("bundled scenario flies");
        eprintln!(
            "simulate/{name}: {} RHS evaluations, {} steps ({} rejected), {} output rows",
            traj.stats.rhs_evaluations,
            traj.stats.accepted_steps,
            traj.stats.rejected_steps,
            traj.sample(scenario.output_step_s).len()
        );
        group.bench_function(name, |b| {
            b.iter(|| {
                let traj = scenario.fly().expect("flies");
                std::hint::black_box(traj.sample(scenario.output_step_s))
            })
        });
    }
    // The two halves of `simulate/thesis_marv`, to see where its time goes.
    let path = format!(
        "{}/data/scenarios/thesis-marv.toml",
        env!("CARGO_MANIFEST_DIR")
    );
    let scenario = Scenario::load(Path::new(&path)).expect("bundled scenario loads");
    group.bench_function("thesis_marv_integration_only", |b| {
        b.iter(|| std::hint::black_box(scenario.fly().expect("flies")))
    });
    let traj = scenario.fly().expect("flies");
    group.bench_function("thesis_marv_sampling_only", |b| {
        b.iter(|| std::hint::black_box(traj.sample(scenario.output_step_s)))
    });
    let p = &scenario.propagator;
    let sys = EntryDynamics::new(
        &p.earth,
        &p.vehicle,
        &scenario.schedule.segments[0],
        p.heading_rate,
    );
    let evaluations = traj.stats.rhs_evaluations;
    group.bench_function("thesis_marv_rhs_chain", |b| {
        b.iter(|| {
            let mut y = scenario.initial;
            let mut d = [0.0; 9];
            for _ in 0..evaluations {
                sys.rhs(0.0, &y, &mut d);
                for (yj, dj) in y.iter_mut().zip(&d) {
                    *yj += 0.01 * dj;
                }
            }
            std::hint::black_box(y)
        })
    });
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
