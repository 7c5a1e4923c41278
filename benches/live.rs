//! Issue 27: the cost of one look of `reentry-fit watch`.
//!
//! `live/look_1hz/N`: a look at the first N points of the bundled 1-Hz marv fixture
//! (N = 250, 500, 1000, 1500), the default fit at the look's false-alarm
//! probability, as `Watch::look` makes it after a look 5 s of data earlier (a look
//! is a fit from scratch: no state is carried from look to look yet). Target: the
//! median at 1000 points at most 100 ms.

use std::path::Path;

use criterion::{criterion_group, criterion_main, BenchmarkId, Criterion};
use reentry_fit::analysis::Analysis;
use reentry_fit::live::{LiveOptions, Watch};
use reentry_fit::track;

fn bench(c: &mut Criterion) {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("fixtures/thesis-marv-1hz.csv");
    let track = track::read_csv(&path).expect("fixture reads");
    let mut group = c.benchmark_group("live");
    group.sample_size(10);
    for n in [250usize, 500, 1000, 1500] {
        group.bench_with_input(BenchmarkId::new("look_1hz", n), &n, |b, &n| {
            b.iter_batched(
                || {
                    let options = LiveOptions {
                        update_every_s: 5.0,
                        ..LiveOptions::default()
                    };
                    let mut w = Watch::new(Analysis::default(), options).expect("valid");
                    // The look before, 5 s of data earlier, is not timed.
                    w.look(&track, n - 5);
                    w
                },
                |mut w| w.look(&track, n),
                criterion::BatchSize::PerIteration,
            )
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
