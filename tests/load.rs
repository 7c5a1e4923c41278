//! The library's entry points (issue 21): `track::load` reads a track by its
//! content, never its name, from a path, bytes or columns in memory, with its
//! datum, the reason and the readers' notes (which reach the report); every reader
//! makes its observations with the one constructor of `limits`, so a value is
//! refused by one rule whatever the format; the library's `Analysis` gives the
//! CLI's report.

mod common;

use std::path::Path;

use common::{json, root, run_in};
use reentry_fit::analysis::Analysis;
use reentry_fit::fit::report::FitReport;
use reentry_fit::fit::{fit, FitOptions};
use reentry_fit::track::{load, Column, Format, Geodetic, LoadOptions, Source};

const MARV: &str = "fixtures/thesis-marv-1hz.csv";

/// Synth's radar track of docs/cli.md (seed 3, the first 300 s at 2 s) as CSV, TDM,
/// the truth as an OEM, and the log as MCAP, in `dir`.
fn radar_files(dir: &Path) {
    let scen = root().join("data/scenarios/thesis-marv-as-published.toml");
    let o = run_in(
        dir,
        &[
            "synth",
            scen.to_str().unwrap(),
            "--dt",
            "2",
            "--seed",
            "3",
            "--t-end",
            "300",
            "--out",
            "radar.csv",
            "--radar",
            "28,-134,0",
            "--radar",
            "33,-127,0",
            "--sigma-range-rate-km-s",
            "0.001",
            "--epoch",
            "2026-12-13T11:15:38.250Z",
            "--tdm",
            "radar.tdm",
            "--oem",
            "truth.oem",
            "--log",
            "radar.mcap",
        ],
    );
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

fn stations() -> LoadOptions {
    LoadOptions {
        stations: reentry_fit::ccsds::sites::read_sites_toml(
            &root().join("fixtures/ccsds/sites-marv.toml"),
        )
        .unwrap(),
        radar_sigma: [
            Some(0.03),
            Some(0.02f64.to_radians()),
            Some(0.02f64.to_radians()),
            Some(0.001),
        ],
        ..LoadOptions::default()
    }
}

#[test]
fn the_reader_is_chosen_by_the_content_not_the_name() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    radar_files(d);
    for (file, renamed, format) in [
        ("radar.tdm", "orekit-tracking.txt", Format::Tdm),
        ("truth.oem", "gmat-ephemeris.eph", Format::Oem),
        ("radar.mcap", "log.bin", Format::Mcap),
        ("radar.csv", "track.dat", Format::Csv),
    ] {
        std::fs::copy(d.join(file), d.join(renamed)).unwrap();
        let o = match format {
            Format::Tdm => stations(),
            _ => LoadOptions::default(),
        };
        let by_name = load(&d.join(file), &o).unwrap();
        let renamed = load(&d.join(renamed), &o).unwrap();
        assert_eq!(renamed.format, format, "{file}");
        assert_eq!(renamed.track.points, by_name.track.points, "{file}");
        // From bytes, the same track.
        let bytes = std::fs::read(d.join(file)).unwrap();
        let from_bytes = load(Source::bytes(Path::new("<stdin>"), &bytes), &o).unwrap();
        assert_eq!(from_bytes.track.points, by_name.track.points, "{file}");
    }
    // Through the CLI too: a TDM named .txt fits (it was "missing column `t_s`").
    let o = run_in(
        d,
        &[
            "orekit-tracking.txt",
            "--sites",
            root()
                .join("fixtures/ccsds/sites-marv.toml")
                .to_str()
                .unwrap(),
            "--sigma-range-km",
            "0.03",
            "--sigma-angle-deg",
            "0.02",
            "--sigma-range-rate-km-s",
            "0.001",
            "--heading-rate",
            "thesis",
            "--max-maneuvers",
            "1",
            "--json",
            "tdm.json",
        ],
    );
    assert!(
        matches!(o.status.code(), Some(0) | Some(3)),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    // The reader's notes are the report's (they were printed on standard error).
    let notes = json(&d.join("tdm.json"))["notes"].to_string();
    assert!(
        notes.contains("light time: each measurement refers"),
        "{notes}"
    );
    assert!(!String::from_utf8_lossy(&o.stderr).contains("light time"));
    // Another CCSDS message, or another XML document, is refused by its name.
    std::fs::write(d.join("opm.txt"), "CCSDS_OPM_VERS = 2.0\n").unwrap();
    let e = load(&d.join("opm.txt"), &LoadOptions::default())
        .unwrap_err()
        .to_string();
    assert!(e.contains("a CCSDS OPM message"), "{e}");
    // A directory says what to do with it.
    let e = load(d, &LoadOptions::default()).unwrap_err().to_string();
    assert!(e.contains("reentry-fit batch"), "{e}");
    // A message whose first line is damaged is not read as a CSV without columns.
    let tdm = std::fs::read_to_string(d.join("radar.tdm")).unwrap();
    std::fs::write(
        d.join("damaged.tdm"),
        tdm.replacen("CCSDS_TDM_VERS", "CCSDS_TDM_VRES", 1),
    )
    .unwrap();
    let e = load(&d.join("damaged.tdm"), &stations())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("named as a CCSDS TDM") && !e.contains("t_s"),
        "{e}"
    );
    // batch finds a TDM by its content in a directory, and takes a glob's files as
    // given; a README beside it is not a track.
    let tracks = d.join("tracks");
    std::fs::create_dir(&tracks).unwrap();
    std::fs::copy(d.join("radar.tdm"), tracks.join("orekit.txt")).unwrap();
    std::fs::write(tracks.join("README.md"), "# notes\n").unwrap();
    let found =
        reentry_fit::batch::expand_inputs(&[tracks.display().to_string()], &d.join("out")).unwrap();
    assert_eq!(found.len(), 1, "{found:?}");
    assert!(found[0].path.ends_with("orekit.txt"));
    let glob = format!("{}/*.txt", tracks.display());
    assert_eq!(
        reentry_fit::batch::expand_inputs(&[glob], &d.join("out"))
            .unwrap()
            .len(),
        1
    );
}

#[test]
fn columns_in_memory_read_as_the_csv_does() {
    let text = std::fs::read_to_string(root().join(MARV)).unwrap();
    let mut lines = text.lines().filter(|l| !l.starts_with('#'));
    let header: Vec<String> = lines.next().unwrap().split(',').map(String::from).collect();
    let rows: Vec<Vec<f64>> = lines
        .map(|l| l.split(',').map(|x| x.parse().unwrap()).collect())
        .collect();
    let columns: Vec<(String, Column)> = header
        .iter()
        .enumerate()
        .map(|(j, n)| {
            (
                n.clone(),
                Column::Numbers(rows.iter().map(|r| r[j]).collect()),
            )
        })
        .collect();
    let memory = load(
        Source::Columns {
            name: Path::new("<memory>"),
            columns: &columns,
            datum: Some(Geodetic::Sphere),
        },
        &LoadOptions::default(),
    )
    .unwrap();
    let file = load(MARV, &LoadOptions::default()).unwrap();
    assert_eq!(memory.format, Format::Columns);
    assert_eq!(memory.datum, Geodetic::Sphere);
    let strip = |t: &reentry_fit::track::Track| {
        t.points
            .iter()
            .map(|p| (p.t_s, p.lat_rad, p.lon_rad, p.alt_km, p.sigma_h_km))
            .collect::<Vec<_>>()
    };
    assert_eq!(strip(&memory.track), strip(&file.track));
    // A bad value names its row and column (rows from 1).
    let mut bad = columns.clone();
    if let Column::Numbers(v) = &mut bad[3].1 {
        v[4] = f64::NAN;
    }
    let e = load(
        Source::Columns {
            name: Path::new("<memory>"),
            columns: &bad,
            datum: None,
        },
        &LoadOptions::default(),
    )
    .unwrap_err()
    .to_string();
    assert_eq!(e, "<memory>: row 5: column `alt_km`: NaN is not finite");
}

#[test]
fn the_library_gives_the_clis_report() {
    let dir = tempfile::tempdir().unwrap();
    let o = run_in(
        dir.path(),
        &[root().join(MARV).to_str().unwrap(), "--json", "cli.json"],
    );
    assert_eq!(o.status.code(), Some(0));
    let cli = json(&dir.path().join("cli.json"));
    // load + fit + report, as a Rust program writes it.
    let loaded = load(&root().join(MARV), &LoadOptions::default()).unwrap();
    let result = fit(&loaded.track, &FitOptions::default()).unwrap();
    let report = serde_json::to_value(FitReport::from(&result)).unwrap();
    assert_eq!(report, cli);
    // The same through an Analysis.
    let outcome = Analysis::default().run(&root().join(MARV), None).unwrap();
    assert_eq!(serde_json::to_value(&outcome.report).unwrap(), cli);
    // The datum and why come from the load, and the report says them.
    assert_eq!(loaded.datum_reason, "the track's `# datum: sphere` line");
    assert!(loaded.notes().is_empty(), "{:?}", loaded.notes());
    assert!(report["notes"]
        .to_string()
        .contains("Datum: sphere (the track's `# datum: sphere` line)."));
}

/// Writes an MCAP log of one radar point's track (three points) with the radar
/// message's range and site latitude given.
fn radar_log(path: &Path, range_km: f64, site_lat_deg: f64) {
    use reentry_fit::io::mcap_log::McapLog;
    use reentry_fit::messages::{OBSERVED, RADAR};
    use reentry_fit::runlog::{observed_fix, radar_measurement};
    let site = reentry_fit::geodesy::Site::wgs84(0.5, -2.3, 0.0);
    let mut log = McapLog::create(path).unwrap();
    for i in 0..3 {
        let obs = reentry_fit::limits::radar(
            reentry_fit::limits::RadarFix {
                t_s: i as f64,
                site,
                range_km: 900.0,
                az_rad: 0.5,
                el_rad: 0.1,
                range_rate_km_s: None,
                sigma: [0.03, 3e-4, 3e-4, f64::INFINITY],
                line: 0,
            },
            6378.0,
        )
        .unwrap();
        let mut m = radar_measurement(&obs).unwrap();
        if i == 1 {
            m.range_km = Some(range_km);
            m.site_lat_deg = site_lat_deg;
        }
        log.write(&RADAR, i as f64, &m).unwrap();
        log.write(&OBSERVED, i as f64, &observed_fix(&obs)).unwrap();
    }
    log.finish().unwrap();
}

/// The readers' old disagreements, one rule each now: a range above the largest
/// (refused by the CSV reader, read by the TDM reader, called "not positive" by
/// the MCAP reader) and a site at the pole (refused in a CSV, read from MCAP).
#[test]
fn every_reader_refuses_by_the_same_rule() {
    let dir = tempfile::tempdir().unwrap();
    let d = dir.path();
    radar_files(d);
    let too_far = "a range must be > 0 km and at most 100000 km (got 200000)";
    let at_pole = "90 deg is not strictly between -90 and 90 deg";
    let err = |path: &Path, o: &LoadOptions| load(path, o).unwrap_err().to_string();
    // CSV.
    let csv = std::fs::read_to_string(d.join("radar.csv")).unwrap();
    let mut lines: Vec<String> = csv.lines().map(String::from).collect();
    let header: Vec<&str> = lines
        .iter()
        .find(|l| !l.starts_with('#'))
        .unwrap()
        .split(',')
        .collect();
    let col = |name: &str| header.iter().position(|h| *h == name).unwrap();
    let (range, site_lat) = (col("range_km"), col("site_lat_deg"));
    let row = lines.iter().position(|l| !l.starts_with('#')).unwrap() + 3;
    let set = |lines: &[String], c: usize, v: &str| -> String {
        let mut out = lines.to_vec();
        let mut f: Vec<String> = out[row].split(',').map(String::from).collect();
        f[c] = v.into();
        out[row] = f.join(",");
        out.join("\n") + "\n"
    };
    std::fs::write(d.join("far.csv"), set(&lines, range, "200000")).unwrap();
    let e = err(&d.join("far.csv"), &LoadOptions::default());
    assert!(
        e.contains(too_far) && e.contains("column `range_km`"),
        "{e}"
    );
    std::fs::write(d.join("pole.csv"), set(&lines, site_lat, "90")).unwrap();
    let e = err(&d.join("pole.csv"), &LoadOptions::default());
    assert!(
        e.contains(at_pole) && e.contains("column `site_lat_deg`"),
        "{e}"
    );
    lines.clear();
    // TDM: a RANGE of 200 000 km (it was read).
    let tdm = std::fs::read_to_string(d.join("radar.tdm")).unwrap();
    let first = tdm
        .lines()
        .find(|l| l.split('=').next().is_some_and(|k| k.trim() == "RANGE"))
        .unwrap();
    let far = tdm.replacen(
        first,
        &format!(
            "RANGE = {} 200000",
            first.split_whitespace().nth(2).unwrap()
        ),
        1,
    );
    std::fs::write(d.join("far.tdm"), far).unwrap();
    let e = err(&d.join("far.tdm"), &stations());
    assert!(e.contains(too_far) && e.contains("RANGE"), "{e}");
    // MCAP: the same range, and a site at the pole (it was read).
    radar_log(&d.join("far.mcap"), 200000.0, 28.0);
    let e = err(&d.join("far.mcap"), &LoadOptions::default());
    assert!(e.contains(too_far) && e.contains("field `range_km`"), "{e}");
    radar_log(&d.join("pole.mcap"), 900.0, 90.0);
    let e = err(&d.join("pole.mcap"), &LoadOptions::default());
    assert!(
        e.contains(at_pole) && e.contains("field `site_lat_deg`"),
        "{e}"
    );
    radar_log(&d.join("good.mcap"), 900.0, 28.0);
    assert!(load(&d.join("good.mcap"), &LoadOptions::default()).is_ok());
    // A station at the pole, in a sites file and on the command line.
    std::fs::write(
        d.join("pole.toml"),
        "[[site]]\nname = \"P\"\nlat_deg = 90\nlon_deg = 0\nalt_km = 0\n",
    )
    .unwrap();
    let e = reentry_fit::ccsds::sites::read_sites_toml(&d.join("pole.toml"))
        .unwrap_err()
        .to_string();
    assert!(e.contains(at_pole), "{e}");
    let o = run_in(d, &["radar.csv", "--site", "90,0,0"]);
    assert_eq!(o.status.code(), Some(2));
    assert!(String::from_utf8_lossy(&o.stderr).contains(at_pole));
    // synth writes nothing a reader refuses: its samples are made by the same
    // constructors (a flight whose samples fall outside is an error, not a file).
    let traj = common::flight("thesis-marv");
    let bad = reentry_fit::synth::synthesize(
        &traj,
        &reentry_fit::synth::SynthOptions {
            sigma_km: 2e4,
            ..common::sampling(100.0, 0.05, 1)
        },
    );
    assert!(bad
        .unwrap_err()
        .to_string()
        .contains("would be refused by a reader"));
}

/// The work of the fixture's fit, as docs/model.md ("Work limit"), the README's summary, docs/cli.md
/// (`--max-work`) and ARCHITECTURE.md (the corrections' invariant) state it: a
/// change of the estimator that changes it changes those numbers too.
#[test]
fn the_fixture_fit_does_the_work_the_docs_state() {
    let loaded = load(&root().join(MARV), &LoadOptions::default()).unwrap();
    let r = fit(&loaded.track, &FitOptions::default()).unwrap();
    assert_eq!(
        (
            r.work.iterations,
            r.work.integrations,
            r.work.rhs_evaluations
        ),
        (115, 333, 268_282)
    );
}

/// The fit's parallel parts (the observations' blocks, the two halves of the
/// sensitivities, issue 26) are fixed by the track, never by the threads: the
/// report on one core is the report on two, to the last digit.
#[test]
fn the_report_is_the_same_on_one_core_and_on_two() {
    let loaded = load(&root().join(MARV), &LoadOptions::default()).unwrap();
    let report = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(threads)
            .build()
            .unwrap();
        let r = pool.install(|| fit(&loaded.track, &FitOptions::default()).unwrap());
        serde_json::to_string(&FitReport::from(&r)).unwrap()
    };
    assert_eq!(report(1), report(2));
}

/// What only the command line used to check is the library's: the impact's draws
/// (a huge count tried to allocate every draw), the radar sigmas' signs, the
/// options of a fit (before any file is read).
#[test]
fn the_library_makes_the_checks_the_command_line_made() {
    use reentry_fit::fit::{predict_impact, ImpactOptions};
    let loaded = load(&root().join(MARV), &LoadOptions::default()).unwrap();
    let r = fit(
        &loaded.track,
        &FitOptions {
            max_maneuvers: 0,
            ..FitOptions::default()
        },
    )
    .unwrap();
    let e = predict_impact(
        &r,
        &ImpactOptions {
            samples: usize::MAX,
            seed: 1,
        },
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("--samples") && e.contains("1000000"), "{e}");
    let e = load(
        &root().join(MARV),
        &LoadOptions {
            radar_sigma: [Some(-1.0), None, None, None],
            ..LoadOptions::default()
        },
    )
    .unwrap_err()
    .to_string();
    assert_eq!(e, "--sigma-range-km must be a positive number (got -1)");
    let bad = FitOptions {
        false_alarm: 2.0,
        ..FitOptions::default()
    };
    assert!(bad.clone().validated().is_err());
    let a = Analysis {
        fit: bad,
        ..Analysis::default()
    };
    let e = a.run("no/such/file.csv", None).unwrap_err().to_string();
    assert!(
        e.contains("--false-alarm"),
        "refused before the file is read: {e}"
    );
}

/// A log's `reentry.track_epoch` dates the track read from it (docs/formats.md);
/// one that does not read as a UTC time is refused, naming the file and the record.
#[test]
fn a_logs_track_epoch_dates_its_track_or_is_refused() {
    use reentry_fit::io::mcap_log::{McapLog, TRACK_EPOCH};
    use reentry_fit::messages::OBSERVED;
    use reentry_fit::runlog::observed_fix;
    let dir = tempfile::tempdir().unwrap();
    let track = reentry_fit::track::read_csv(&root().join(MARV)).unwrap();
    for (name, epoch) in [("good.mcap", "2025-04-15T09:00:00Z"), ("bad.mcap", "noon")] {
        let mut log = McapLog::create(&dir.path().join(name)).unwrap();
        let entry =
            std::collections::BTreeMap::from([("epoch_utc".to_string(), epoch.to_string())]);
        log.metadata(TRACK_EPOCH, entry).unwrap();
        for o in &track.points[..10] {
            log.write(&OBSERVED, o.t_s, &observed_fix(o)).unwrap();
        }
        log.finish().unwrap();
    }
    let good = load(&dir.path().join("good.mcap"), &LoadOptions::default())
        .unwrap()
        .track;
    assert!(
        good.epoch_utc
            .as_deref()
            .unwrap()
            .starts_with("2025-04-15T09:00:00"),
        "{:?}",
        good.epoch_utc
    );
    let e = load(&dir.path().join("bad.mcap"), &LoadOptions::default())
        .unwrap_err()
        .to_string();
    assert!(
        e.contains("bad.mcap") && e.contains("reentry.track_epoch") && e.contains("noon"),
        "{e}"
    );
}
