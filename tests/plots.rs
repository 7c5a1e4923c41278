//! Pictures (issue 5): every image decodes, has the stated size, is not blank, and
//! shows the input's data; the Vinh CSV matches the closed forms.

mod common;

use common::root;
use std::path::Path;

use reentry_fit::io::trajectory_csv;
use reentry_fit::plot::figure::SIZE_PX;
use reentry_fit::plot::{trajectory_plots, vinh_plots};

fn bin(dir: &Path, args: &[&str]) -> std::process::Output {
    common::run_in(dir, args)
}

fn png_stats(path: &Path) -> (u32, u32, f64) {
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    let bytes = &buf[..info.buffer_size()];
    let ch = info.color_type.samples();
    let lum: Vec<f64> = bytes
        .chunks(ch)
        .map(|p| p.iter().take(3).map(|&v| v as f64).sum::<f64>() / 3.0)
        .collect();
    let mean = lum.iter().sum::<f64>() / lum.len() as f64;
    let var = lum.iter().map(|v| (v - mean).powi(2)).sum::<f64>() / lum.len() as f64;
    (info.width, info.height, var)
}

fn assert_image(path: &Path) {
    let (w, h, var) = png_stats(path);
    assert_eq!((w, h), SIZE_PX, "{}", path.display());
    assert!(
        var > 100.0,
        "{} looks blank (variance {var})",
        path.display()
    );
}

#[test]
fn twelve_trajectory_plots_with_a_comparison_in_png_and_svg() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    for name in ["thesis-marv", "thesis-constant"] {
        let o = bin(
            &root(),
            &[
                "simulate",
                &format!("data/scenarios/{name}.toml"),
                "--out",
                d.join(format!("{name}.csv")).to_str().unwrap(),
            ],
        );
        assert!(o.status.success());
    }
    let o = bin(
        d,
        &[
            "plot",
            "thesis-marv.csv",
            "--compare",
            "thesis-constant.csv",
            "--out-dir",
            "plots",
            "--format",
            "both",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for name in trajectory_plots::NAMES {
        assert_image(&d.join(format!("plots/{name}.png")));
        let svg = std::fs::read_to_string(d.join(format!("plots/{name}.svg"))).unwrap();
        assert!(
            svg.contains("<svg") && svg.contains("thesis-constant"),
            "{name}.svg lacks the legend"
        );
    }
    assert_eq!(std::fs::read_dir(d.join("plots")).unwrap().count(), 24);
}

#[test]
fn axis_ranges_cover_the_data_of_the_file() {
    let dir = tempfile::tempdir().unwrap();
    let path = dir.path().join("marv.csv");
    let o = bin(
        &root(),
        &[
            "simulate",
            "data/scenarios/thesis-marv.toml",
            "--out",
            path.to_str().unwrap(),
        ],
    );
    assert!(o.status.success());
    let table = trajectory_csv::read(&path).unwrap();
    let figures = trajectory_plots::figures(std::slice::from_ref(&table));
    assert_eq!(figures.len(), 12);
    let span = |v: Vec<f64>| {
        v.iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), &x| {
                (a.min(x), b.max(x))
            })
    };
    let by_name = |n: &str| figures.iter().find(|f| f.name == n).unwrap();
    let covers = |range: (f64, f64), data: (f64, f64)| {
        range.0 <= data.0
            && range.1 >= data.1
            && (range.1 - range.0) < 1.2 * (data.1 - data.0) + 1e-9
    };
    let f = by_name("altitude-vs-time");
    assert!(covers(f.x_range(), span(table.column("t_s").unwrap())));
    assert!(covers(f.y_range(0), span(table.column("alt_km").unwrap())));
    let f = by_name("dynamic-pressure-vs-time");
    assert!(covers(f.y_range(0), span(table.column("q_pa").unwrap())));
    let f = by_name("latitude-vs-longitude");
    assert!(covers(f.x_range(), span(table.column("lon_deg").unwrap())));
    assert!(covers(f.y_range(0), span(table.column("lat_deg").unwrap())));
    let f = by_name("altitude-and-flight-path-angle-vs-time");
    let gamma_deg: Vec<f64> = table
        .column("gamma_rad")
        .unwrap()
        .iter()
        .map(|g| g.to_degrees())
        .collect();
    assert!(covers(f.y_range(1), span(gamma_deg)));
}

#[test]
fn fit_writes_its_diagnostic_plots() {
    let dir = tempfile::tempdir().unwrap();
    let track = root().join("fixtures/thesis-marv-1hz.csv");
    let o = bin(dir.path(), &[track.to_str().unwrap(), "--out-dir", "out"]);
    assert!(o.status.success());
    let names = reentry_fit::plot::fit_plots::NAMES;
    for name in names
        .iter()
        .filter(|n| **n != "fit-impact" && **n != "fit-aerodynamics")
    {
        assert_image(&dir.path().join(format!("out/plots/{name}.png")));
    }
    // The aerodynamics' figure only with the Mach correction.
    assert!(!dir.path().join("out/plots/fit-aerodynamics.png").exists());
    let o = bin(
        dir.path(),
        &[
            track.to_str().unwrap(),
            "--mach-correction",
            "on",
            "--out-dir",
            "mach",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_image(&dir.path().join("mach/plots/fit-aerodynamics.png"));
    // The impact figure only with a prediction.
    assert!(!dir.path().join("out/plots/fit-impact.png").exists());
    // The air's figure only with the density correction.
    let o = bin(
        dir.path(),
        &[
            track.to_str().unwrap(),
            "--density-correction",
            "off",
            "--out-dir",
            "pure",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert_image(&dir.path().join("pure/plots/fit-schedule.png"));
    assert!(!dir.path().join("pure/plots/fit-atmosphere.png").exists());
    let o = bin(
        dir.path(),
        &[
            track.to_str().unwrap(),
            "--predict-impact",
            "--samples",
            "50",
            "--out-dir",
            "imp",
        ],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for name in names.iter().filter(|n| **n != "fit-aerodynamics") {
        assert_image(&dir.path().join(format!("imp/plots/{name}.png")));
    }
}

#[test]
fn vinh_csv_matches_the_closed_forms_and_five_figures_are_drawn() {
    let dir = tempfile::tempdir().unwrap();
    let o = bin(
        dir.path(),
        &["vinh", "--lift-to-drag", "0.1,1.725,6.6", "--out-dir", "v"],
    );
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    for name in vinh_plots::NAMES {
        assert_image(&dir.path().join(format!("v/{name}.png")));
    }
    let text = std::fs::read_to_string(dir.path().join("v/vinh.csv")).unwrap();
    let mut lines = text.lines();
    let header: Vec<&str> = lines.next().unwrap().split(',').collect();
    let col = |n: &str| header.iter().position(|h| *h == n).unwrap();
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|v| v.parse().unwrap()).collect())
        .collect();
    assert_eq!(rows.len(), 3 * 199);
    // The closed forms of docs/model.md ("Vinh shallow-glide relations"), written out here independently.
    let (beta, re, h0, mu) = (0.14_f64, 6378.0_f64, 122.0_f64, 398600.4418_f64);
    let r0 = re + h0;
    let g0 = mu / (r0 * r0);
    let k0 = 1.217 * 10.0 * 1.0 / (2.0 * 8500.0 * beta * 1e-3);
    for (e, u) in [(0.1, 0.25), (1.725, 0.5), (6.6, 0.9)] {
        let row = rows
            .iter()
            .find(|r| r[col("lift_to_drag")] == e && (r[col("u")] - u).abs() < 1e-12)
            .unwrap_or_else(|| panic!("no row for E = {e}, u = {u}"));
        let close = |name: &str, want: f64| {
            let got = row[col(name)];
            assert!(
                (got - want).abs() <= 1e-9 * want.abs().max(1.0),
                "{name} at E={e}, u={u}: {got} vs {want}"
            );
        };
        close("v_km_s", (u * g0 * r0).sqrt());
        close("gamma_deg", (-2.0 / (e * beta * r0 * u)).to_degrees());
        let eta = (1.0 / u - 1.0) / (e * beta * r0);
        close("alt_km", (k0 / eta).ln() / beta);
        close("range_km", r0 * e / 2.0 * (1.0 / (1.0 - u)).ln());
        close(
            "time_s",
            e / 2.0 * ((1.0 + u.sqrt()) / (1.0 - u.sqrt())).ln() / (g0 / r0).sqrt(),
        );
        close("decel_g", (1.0 - u) / e);
    }
}

/// The fit's figures as an analyst reads them at a glance (issue 22): every title
/// inside the canvas at its drawn size, the maneuvers' lines in the legend, maps
/// at their true scale, the ground track with its start, end and maneuvers, the
/// impact's place with its hemispheres.
#[test]
fn the_fit_figures_read_at_a_glance() {
    use reentry_fit::analysis::Analysis;
    use reentry_fit::plot::fit_plots::{figures, MANEUVER_LABEL};
    use reentry_fit::plot::Style;
    let a = Analysis {
        impact: Some(reentry_fit::fit::ImpactOptions {
            samples: 20,
            seed: 1,
        }),
        ..Analysis::default()
    };
    let out = a
        .run(&root().join("fixtures/thesis-marv-1hz.csv"), None)
        .unwrap();
    let traj = out.result.trajectory().unwrap();
    let figs = figures(&out.track, &out.result, &traj, out.report.impact.as_ref());
    for f in &figs {
        let (px, width) = f.title_size();
        assert!(
            width + 20 <= SIZE_PX.0 && px >= 12,
            "{}: title {px} px, {width} px wide",
            f.name
        );
        for p in &f.panels {
            if !p.vlines.is_empty() {
                assert_eq!(p.vlines_label, MANEUVER_LABEL, "{}", f.name);
            }
        }
    }
    let by_name = |n: &str| figs.iter().find(|f| f.name == n).unwrap();
    let ground = &by_name("fit-ground-track").panels[0];
    let pts = &out.track.points;
    let mean_lat = pts.iter().map(|p| p.lat_rad).sum::<f64>() / pts.len() as f64;
    assert_eq!(
        ground.aspect,
        Some(mean_lat.cos()),
        "a degree of longitude at its length"
    );
    let labels: Vec<&str> = ground.series.iter().map(|s| s.label.as_str()).collect();
    for want in [
        "start",
        "end of the track",
        "maneuvers, numbered in time",
        "predicted impact",
    ] {
        assert!(labels.contains(&want), "{labels:?}");
    }
    let maneuvers = ground
        .series
        .iter()
        .find(|s| s.label.starts_with("maneuvers"))
        .unwrap();
    assert_eq!(
        maneuvers.style,
        Style::Marks(vec!["1".into(), "2".into(), "3".into()])
    );
    let impact = by_name("fit-impact");
    assert_eq!(impact.panels[0].aspect, Some(1.0));
    assert!(
        impact.title.contains(" N, ") && impact.title.contains(" W "),
        "{}",
        impact.title
    );
}
