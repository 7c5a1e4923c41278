//! `batch/20_tracks/jobs_1` and `batch/20_tracks/jobs_2`: the library's batch
//! (`reentry_fit::batch::fit_all`, what `reentry-fit batch` runs) over 20
//! synthetic tracks (thesis-marv, 0 to 600 s at 1 Hz, one maneuver at 400 s, seeds 1
//! to 20), with one and with two threads, into a fresh output directory each time
//! (nothing resumed). Throughput in tracks per second; target: two jobs at least 1.8
//! times one job on a 2-core machine (tracks are independent: each fit is one task
//! of the pool, and a fit's own parallel parts run on the same pool).

use std::path::Path;

use criterion::{criterion_group, criterion_main, BatchSize, Criterion, Throughput};
use reentry_fit::analysis::Analysis;
use reentry_fit::batch::{fit_all, Input};
use reentry_fit::io::write_atomically;
use reentry_fit::scenario::Scenario;
use reentry_fit::synth::{synthesize, SynthOptions};
use reentry_fit::track;

const TRACKS: usize = 20;

fn bench(c: &mut Criterion) {
    let scenario = Scenario::load(
        &Path::new(env!("CARGO_MANIFEST_DIR")).join("data/scenarios/thesis-marv.toml"),
    )
    .expect("bundled scenario loads");
    let traj = scenario.fly().expect("flies");
    let dir = tempfile::tempdir().expect("temporary folder");
    let inputs: Vec<Input> = (1..=TRACKS as u64)
        .map(|seed| {
            let o = SynthOptions {
                dt_s: 1.0,
                sigma_km: 0.05,
                seed,
                t_start_s: None,
                t_end_s: Some(600.0),
            };
            let t = synthesize(&traj, &o).expect("synthesizes");
            let path = dir.path().join(format!("marv-{seed:02}.csv"));
            write_atomically(&path, |w| track::write_csv(&t, &[], w)).expect("track written");
            Input {
                path,
                name: format!("marv-{seed:02}"),
            }
        })
        .collect();
    let options = Analysis {
        load: track::LoadOptions {
            geodetic: Some(track::Geodetic::Sphere),
            ..track::LoadOptions::default()
        },
        ..Analysis::default()
    };
    let mut group = c.benchmark_group("batch/20_tracks");
    group.sample_size(10);
    group.throughput(Throughput::Elements(TRACKS as u64));
    for jobs in [1, 2] {
        group.bench_function(format!("jobs_{jobs}"), |b| {
            b.iter_batched(
                || tempfile::tempdir().expect("output folder"),
                |out| {
                    let rows =
                        fit_all(&inputs, out.path(), &options, jobs, &|_| {}).expect("batch runs");
                    assert!(rows.iter().all(|r| r.converged), "{rows:?}");
                    out
                },
                BatchSize::PerIteration,
            )
        });
    }
    group.finish();
}

criterion_group!(benches, bench);
criterion_main!(benches);
