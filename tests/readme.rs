//! The README says what the tool does on a first try (issue 22): its summary is
//! what the first command prints, its example CSV is a track, its second command
//! writes what it says, it stays a first screen (about 200 lines), and no link of
//! the README or docs/ leads nowhere.

mod common;

use std::collections::BTreeSet;
use std::path::Path;

use common::{root, run_in};

fn readme() -> String {
    std::fs::read_to_string(root().join("README.md")).unwrap()
}

/// The body of the first fenced block of language `lang` after `heading`.
fn block_after(text: &str, heading: &str, lang: &str) -> String {
    let at = text.find(heading).unwrap_or_else(|| panic!("no {heading}"));
    let fence = format!("```{lang}\n");
    let start = at + text[at..].find(&fence).expect("a block") + fence.len();
    let end = start + text[start..].find("```").expect("its end");
    text[start..end].to_string()
}

#[test]
fn the_readme_summary_is_what_the_first_command_prints() {
    let shown = block_after(&readme(), "## What the summary says", "text");
    let o = run_in(&root(), &["fixtures/thesis-marv-1hz.csv"]);
    assert_eq!(o.status.code(), Some(0));
    let printed = String::from_utf8(o.stdout).unwrap();
    assert_eq!(
        shown, printed,
        "the README's summary is not what `reentry-fit fixtures/thesis-marv-1hz.csv` prints"
    );
}

#[test]
fn the_readme_csv_example_is_a_track_with_its_datum() {
    let csv = block_after(&readme(), "## Three commands", "csv");
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("my-track.csv"), &csv).unwrap();
    let o = run_in(dir.path(), &["check", "my-track.csv"]);
    let out = String::from_utf8_lossy(&o.stdout);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    assert!(
        out.contains("datum: sphere (the track's `# datum: sphere` line)")
            && out.contains("3 points")
            && out.contains("sigmas: the file"),
        "{out}"
    );
}

#[test]
fn the_readme_second_command_writes_the_outputs_it_names() {
    let text = readme();
    let cmds = block_after(&text, "## Three commands", "sh");
    let line = cmds
        .lines()
        .find(|l| l.contains("--out-dir out"))
        .expect("the second command");
    let args: Vec<&str> = line.split_whitespace().skip(1).collect();
    let dir = tempfile::tempdir().unwrap();
    let track = root().join(args[0]);
    let mut argv = vec![track.to_str().unwrap()];
    argv.extend(&args[1..]);
    let o = run_in(dir.path(), &argv);
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
    let first = String::from_utf8_lossy(&o.stdout)
        .lines()
        .next()
        .unwrap()
        .to_string();
    assert!(
        first.contains("2 maneuvers") && first.contains("impact at"),
        "{first}"
    );
    for f in [
        "fit.csv",
        "residuals.csv",
        "report.json",
        "run.mcap",
        "plots",
    ] {
        assert!(dir.path().join("out").join(f).exists(), "no out/{f}");
        assert!(cmds.contains(f), "the README does not name {f}");
    }
    // "lands about 18 km from that prediction": the track's last point (t = 1652 s,
    // on the ground) against the predicted impact.
    assert!(cmds.contains("lands about 18 km from that prediction"));
    let report: serde_json::Value = common::json(&dir.path().join("out/report.json"));
    let text = std::fs::read_to_string(&track).unwrap();
    let last: Vec<f64> = text
        .lines()
        .last()
        .unwrap()
        .split(',')
        .map(|x| x.parse().unwrap())
        .collect();
    let rad = |x: &serde_json::Value| x.as_f64().unwrap().to_radians();
    let (la1, lo1) = (
        rad(&report["impact"]["lat_deg"]),
        rad(&report["impact"]["lon_deg"]),
    );
    let (la2, lo2) = (last[1].to_radians(), last[2].to_radians());
    let h = ((la2 - la1) / 2.0).sin().powi(2)
        + la1.cos() * la2.cos() * ((lo2 - lo1) / 2.0).sin().powi(2);
    let miss_km = 2.0 * h.sqrt().asin() * 6378.0;
    assert!((17.5..19.0).contains(&miss_km), "{miss_km} km");
}

#[test]
fn the_readme_is_a_first_screen() {
    let n = readme().lines().count();
    assert!(
        n <= 230,
        "README.md has {n} lines (about 200: the rest in docs/)"
    );
}

/// GitHub's anchor of a heading: lower case, punctuation but `-` and `_` dropped,
/// spaces as `-`.
fn slug(heading: &str) -> String {
    heading
        .trim()
        .to_lowercase()
        .chars()
        .filter(|c| c.is_alphanumeric() || matches!(c, ' ' | '-' | '_'))
        .map(|c| if c == ' ' { '-' } else { c })
        .collect()
}

fn anchors(md: &str) -> BTreeSet<String> {
    let mut fenced = false;
    let mut out = BTreeSet::new();
    for l in md.lines() {
        if l.starts_with("```") {
            fenced = !fenced;
        } else if !fenced && l.starts_with('#') {
            out.insert(slug(l.trim_start_matches('#')));
        }
    }
    // Explicit anchors (`<a id="...">`).
    for part in md.split("<a id=\"").skip(1) {
        out.insert(part.split('"').next().unwrap().to_string());
    }
    out
}

#[test]
fn no_link_of_the_readme_or_docs_leads_nowhere() {
    let mut files = vec![root().join("README.md"), root().join("ARCHITECTURE.md")];
    for e in std::fs::read_dir(root().join("docs")).unwrap() {
        let p = e.unwrap().path();
        if p.extension().is_some_and(|x| x == "md") {
            files.push(p);
        }
    }
    let mut broken = Vec::new();
    for file in &files {
        let text = std::fs::read_to_string(file).unwrap();
        let dir = file.parent().unwrap();
        for part in text.split("](").skip(1) {
            let target = part.split(')').next().unwrap();
            if target.contains("://") || target.starts_with("mailto:") || target.contains(' ') {
                continue;
            }
            let (path, anchor) = match target.split_once('#') {
                Some((p, a)) => (p, Some(a)),
                None => (target, None),
            };
            let linked = if path.is_empty() {
                file.clone()
            } else {
                dir.join(path)
            };
            let name = file
                .strip_prefix(root())
                .unwrap_or(file)
                .display()
                .to_string();
            if !linked.exists() {
                broken.push(format!("{name}: {target}: no file"));
                continue;
            }
            if let Some(a) = anchor {
                let md = linked.extension().is_some_and(|x| x == "md");
                if md && !anchors(&std::fs::read_to_string(&linked).unwrap()).contains(a) {
                    broken.push(format!("{name}: {target}: no such heading"));
                }
            }
        }
    }
    assert!(broken.is_empty(), "broken links:\n{}", broken.join("\n"));
    assert!(Path::new(&root().join("docs/cli.md")).exists());
}
