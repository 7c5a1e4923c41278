//! `simulate/*`: a whole flight to the ground with 1-s output, as `reentry-fit
//! simulate` does it (scenario parsed once outside the timing; integration, ground
//! event and the sampled 1-s grid inside). Target: median <= 100 us for thesis_marv.

use std::path::Path;

use criterion::{criterion_group, criterion_main, Criterion};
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
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
