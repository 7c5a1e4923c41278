//! Issue 26: the fit's cost against the points, and against the cores.
//!
//! `fit/thesis_marv_10hz`: thesis-marv sampled every 0.1 s (16 523 points, sigma
//! 0.05 km, seed 1), the default fit. Target: median <= 1.5 s.
//! `fit_points/threads_T/N`: the same scenario sampled every 4, 1, 0.25 and 0.1 s
//! (414, 1653, 6610 and 16 523 points), the default fit on T threads (a rayon pool
//! of its own, `ThreadPool::install`): the cost grows with the points (target: no
//! faster), and two threads against one (target: at least 1.6 times as fast).
//!
//! After the benches, the medians are read back from criterion's
//! `target/criterion/fit_points/*/*/new/estimates.json` and written as a Markdown
//! table and a figure beside them (`target/criterion/fit_points/`); with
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

/// The median (s) criterion measured for `fit_points/threads_T/N`, if it did.
fn median_s(criterion_dir: &Path, threads: usize, points: usize) -> Option<f64> {
    let path = criterion_dir
        .join(format!("fit_points/threads_{threads}/{points}/new/estimates.json"));
    let text = std::fs::read_to_string(path).ok()?;
    let v: serde_json::Value = serde_json::from_str(&text).ok()?;
    Some(v["median"]["point_estimate"].as_f64()? * 1e-9)
}

/// The series' table (Markdown) and figure from criterion's medians.
fn write_series(points: &[usize]) {
    let root = Path::new(env!("CARGO_MANIFEST_DIR"));
    let criterion_dir = std::env::var_os("CARGO_TARGET_DIR")
        .map(PathBuf::from)
        .unwrap_or_else(|| root.join("target"))
        .join("criterion");
    let rows: Vec<(usize, Option<f64>, Option<f64>)> = points
        .iter()
        .map(|&n| (n, median_s(&criterion_dir, 1, n), median_s(&criterion_dir, 2, n)))
        .collect();
    if rows.iter().all(|(_, a, b)| a.is_none() && b.is_none()) {
        return;
    }
    let ms = |s: Option<f64>| s.map_or("–".into(), |s| format!("{:.0} ms", s * 1e3));
    let per = |s: Option<f64>, n: usize| {
        s.map_or("–".into(), |s| format!("{:.0} µs", s * 1e6 / n as f64))
    };
    let mut table = String::from(
        "| points (sample spacing) | 1 thread | 2 threads | 2 threads: per point | 1 thread / 2 threads |\n|---|---|---|---|---|\n",
    );
    for ((n, one, two), dt) in rows.iter().zip(SPACINGS_S) {
        let ratio = match (one, two) {
            (Some(a), Some(b)) => format!("{:.2}", a / b),
            _ => "–".into(),
        };
        table += &format!(
            "| {n} ({dt} s) | {} | {} | {} | {ratio} |\n",
            ms(*one),
            ms(*two),
            per(*two, *n)
        );
    }
    let series = |threads: usize, color: usize, per_point: bool| {
        let pts: Vec<(f64, f64)> = rows
            .iter()
            .filter_map(|(n, one, two)| {
                let s = if threads == 1 { *one } else { *two }?;
                Some((*n as f64, if per_point { s * 1e6 / *n as f64 } else { s }))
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
        title: "The default fit of thesis-marv against its points (criterion medians)".into(),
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
        let (begin, end) = ("<!-- table: benches/scale.rs -->\n", "<!-- end of table -->");
        let (a, b) = (
            text.find(begin).expect("the README has the table's mark"),
            text.find(end).expect("the README has the table's end"),
        );
        let text = format!("{}{begin}{table}{}", &text[..a], &text[b..]);
        std::fs::write(&doc, text).expect("README.md is writable");
    }
}

fn main() {
    let points: Vec<usize> = SPACINGS_S
        .iter()
        .map(|&dt| marv_track(dt).points.len())
        .collect();
    let mut c = Criterion::default().configure_from_args();
    bench(&mut c);
    c.final_summary();
    write_series(&points);
}
