//! Issue 26: the fit's cost against the points, and against the cores.
//!
//! `fit/thesis_marv_10hz`: thesis-marv sampled every 0.1 s (16 523 points, sigma
//! 0.05 km, seed 1), the default fit. Target: median <= 1.5 s.
//! `fit_points/threads_T/N`: the same scenario sampled every 4, 1, 0.25 and 0.1 s
//! (414, 1653, 6610 and 16 523 points), the default fit on T threads (a rayon pool
//! of its own, `ThreadPool::install`): the cost grows with the points (target: no
//! faster), and two threads against one (target: at least 1.6 times as fast).
//!
//! After the benches, each track is fitted on one thread and on two in turn (7
//! rounds, 3 above 5000 points), and the medians are written as a Markdown table
//! and a figure (`target/criterion/fit_points/`): the machine's speed drifts over
//! minutes, which criterion's groups, run one after the other, would read as the
//! threads' effect. With
//! `REENTRY_FIT_WRITE_DOCS=1`, into the README too (its table between the marks
//! `<!-- table: benches/scale.rs -->` and `<!-- end of table -->`) and
//! `docs/fit-cost-vs-points.png`, which it shows.

use std::path::{Path, PathBuf};

use criterion::{BenchmarkId, Criterion};
use reentry_fit::fit::{fit, FitOptions};
use reentry_fit::plot::{Figure, Format, Panel, Series};
use reentry_fit::scenario::Scenario;
use reentry_fit::synth::{synthesize, SynthOptions};
use reentry_fit::track::Track;

/// Sample spacings of the series (s).
const SPACINGS_S: [f64; 4] = [4.0, 1.0, 0.25, 0.1];

/// Thread counts compared.
const THREADS: [usize; 2] = [1, 2];

/// thesis-marv sampled every `dt_s` with 0.05 km of noise (seed 1): at 1 s, the
/// bundled fixture's track.
fn marv_track(dt_s: f64) -> Track {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let scenario =
        Scenario::load(&root.join("data/scenarios/thesis-marv.toml")).expect("bundled scenario");
    synthesize(
        &scenario.fly().expect("flies"),
        &SynthOptions {
            dt_s,
            sigma_km: 0.05,
            seed: 1,
            t_start_s: None,
            t_end_s: None,
        },
    )
    .expect("synthesizes")
}

fn pool(threads: usize) -> rayon::ThreadPool {
    rayon::ThreadPoolBuilder::new()
        .num_threads(threads)
        .build()
        .expect("a thread pool")
}

fn bench(c: &mut Criterion) {
    let tracks: Vec<Track> = SPACINGS_S.iter().map(|&dt| marv_track(dt)).collect();
    let opts = FitOptions::default();
    let mut group = c.benchmark_group("fit");
    group.sample_size(10);
    let ten_hz = tracks.last().expect("the 10-Hz track");
    let r = fit(ten_hz, &opts).expect("fit runs");
    eprintln!(
        "fit/thesis_marv_10hz: {} points, converged {}, maneuvers at {:?}, {} iterations, {} integrations",
        ten_hz.points.len(),
        r.converged(),
        r.params.switches_s(),
        r.work.iterations,
        r.work.integrations
    );
    group.bench_function("thesis_marv_10hz", |b| {
        b.iter(|| std::hint::black_box(fit(ten_hz, &opts).expect("fit runs")))
    });
    group.finish();

    let mut group = c.benchmark_group("fit_points");
    group.sample_size(10);
    // Each track on one thread then two, next to each other in time (the
    // machine's speed drifts over minutes: the ratio is what to read).
    let pools: Vec<(usize, rayon::ThreadPool)> = THREADS.iter().map(|&t| (t, pool(t))).collect();
    for track in &tracks {
        for (threads, pool) in &pools {
            let n = track.points.len();
            group.bench_with_input(
                BenchmarkId::new(format!("threads_{threads}"), n),
                track,
                |b, t| {
                    b.iter(|| {
                        pool.install(|| std::hint::black_box(fit(t, &opts).expect("fit runs")))
                    })
                },
            );
        }
    }
    group.finish();
}

/// Median wall times (s) of the default fit of `track` on one thread and on two,
/// timed in turn (one, two, one, two, ...) `rounds` times: the machine's speed
/// drifts over minutes, and criterion's groups, one after the other, would read
/// the drift as the threads' effect.
fn alternating_s(track: &Track, opts: &FitOptions, rounds: usize) -> (f64, f64) {
    let pools = [pool(1), pool(2)];
    let mut times = [Vec::new(), Vec::new()];
    for _ in 0..rounds {
        for (k, pool) in pools.iter().enumerate() {
            let start = std::time::Instant::now();
            pool.install(|| std::hint::black_box(fit(track, opts).expect("fit runs")));
            times[k].push(start.elapsed().as_secs_f64());
        }
    }
    let median = |v: &mut Vec<f64>| {
        v.sort_by(f64::total_cmp);
        v[v.len() / 2]
    };
    (median(&mut times[0]), median(&mut times[1]))
}

/// The series' table (Markdown) and figure from alternating timings of each track.
fn write_series(tracks: &[Track]) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let criterion_dir = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("target"))
        .join("criterion");
    let opts = FitOptions::default();
    let rows: Vec<(usize, f64, f64)> = tracks
        .iter()
        .map(|t| {
            let n = t.points.len();
            let rounds = if n > 5000 { 3 } else { 7 };
            let (one, two) = alternating_s(t, &opts, rounds);
            (n, one, two)
        })
        .collect();
    let mut table = String::from(
        "| points (sample spacing) | 1 thread | 2 threads | 2 threads: per point | 1 thread / 2 threads |\n|---|---|---|---|---|\n",
    );
    for ((n, one, two), dt) in rows.iter().zip(SPACINGS_S) {
        table += &format!(
            "| {n} ({dt} s) | {:.0} ms | {:.0} ms | {:.0} µs | {:.2} |\n",
            one * 1e3,
            two * 1e3,
            two * 1e6 / *n as f64,
            one / two
        );
    }
    let series = |threads: usize, color: usize, per_point: bool| {
        let pts: Vec<(f64, f64)> = rows
            .iter()
            .map(|&(n, one, two)| {
                let s = if threads == 1 { one } else { two };
                (n as f64, if per_point { s * 1e6 / n as f64 } else { s })
            })
            .collect();
        let label = format!("{threads} thread{}", if threads == 1 { "" } else { "s" });
        [
            Series::line(&label, pts.clone(), color),
            Series::markers("", pts, color),
        ]
    };
    let figure = Figure {
        name: "fit-cost-vs-points".into(),
        title:
            "The default fit of thesis-marv against its points (medians, 1 and 2 threads in turn)"
                .into(),
        x_label: "points in the track".into(),
        panels: vec![
            Panel {
                y_label: "fit time (s)".into(),
                series: [series(1, 0, false), series(2, 1, false)].concat(),
                ..Panel::default()
            },
            Panel {
                y_label: "time per point (µs)".into(),
                series: [series(1, 0, true), series(2, 1, true)].concat(),
                ..Panel::default()
            },
        ],
    };
    let out = criterion_dir.join("fit_points");
    let _ = std::fs::create_dir_all(&out);
    let _ = std::fs::write(out.join("table.md"), &table);
    let _ = figure.write(&out, Format::Png);
    eprintln!("{table}");
    if std::env::var_os("REENTRY_FIT_WRITE_DOCS").is_some() {
        figure
            .write(&root.join("docs"), Format::Png)
            .expect("docs/ is writable");
        let doc = root.join("README.md");
        let text = std::fs::read_to_string(&doc).expect("README.md reads");
        let (begin, end) = (
            "<!-- table: benches/scale.rs -->\n",
            "<!-- end of table -->",
        );
        let (a, b) = (
            text.find(begin).expect("the README has the table's mark"),
            text.find(end).expect("the README has the table's end"),
        );
        let text = format!("{}{begin}{table}{}", &text[..a], &text[b..]);
        std::fs::write(&doc, text).expect("README.md is writable");
    }
}

fn main() {
    let mut c = Criterion::default().configure_from_args();
    bench(&mut c);
    c.final_summary();
    // Not with `cargo bench -- --list` or `--test` (CI's smoke run of the benches).
    let args: Vec<String> = std::env::args().collect();
    if !args.iter().any(|a| a == "--list" || a == "--test") {
        let tracks: Vec<Track> = SPACINGS_S.iter().map(|&dt| marv_track(dt)).collect();
        write_series(&tracks);
    }
}
