//! Many tracks fitted in parallel, one report per track, a summary table of them
//! all (`reentry-fit batch TRACKS... --out-dir D [--jobs N] [fit options]`, and
//! the Dask example's workers through the Python bindings).
//!
//! - The inputs are files, directories (every track file under them: `.csv`,
//!   `.mcap`, `.tdm`, `.oem`, and any other file whose content is a CCSDS TDM or
//!   OEM or an MCAP log) or glob patterns (every file they match), sorted and
//!   deduplicated. Each is read and fitted by
//!   [`Analysis::run`] with one [`Analysis`], so a track fitted here gets the
//!   report `reentry-fit fit --json` writes.
//! - Rayon runs the tracks on a pool of `--jobs` threads (default: the available
//!   cores). Each track is one task; what a fit runs in parallel itself (the initial
//!   guess's scan, central differences, the impact's Monte-Carlo draws) runs on the
//!   same pool, so the batch never has more than `--jobs` threads busy.
//! - Track `NAME` (the file's stem; `STEM-HASH8` when two inputs share a stem, HASH8
//!   the first 8 hex digits of the SHA-256 of the input's path) gets
//!   `D/NAME/report.json` and `D/NAME/batch.json` (its summary row and the hashes
//!   that decide resumption). `D/summary.csv` and `D/summary.jsonl` have one row per
//!   track, in input order. Every file is written atomically.
//! - Resumable: a track whose `batch.json` records the same input SHA-256 and the
//!   same options hash, with its `report.json` present, is not fitted again (its row
//!   says `resumed`). A track that failed is tried again.
//! - A track that cannot be read or fitted is recorded (status, exit code, the
//!   message the single fit prints) and the batch goes on.
//! - Exit code ([`exit_code`]): 0 when every track converged, 3 when some did not
//!   converge (and none failed), 2 when some track was refused as bad input, 1 when
//!   some failed for another reason (I/O, numerics). A bad batch command line (an
//!   option, no track found) is refused before any fit with exit code 2.

use std::path::{Path, PathBuf};
use std::time::Instant;

use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use sha2::{Digest, Sha256};

use crate::analysis::Analysis;
use crate::error::{Error, EXIT_BAD_INPUT, EXIT_FAILURE, EXIT_NOT_CONVERGED, EXIT_OK};
use crate::fit::report::FitReport;
use crate::io::write_atomically;
use crate::outputs::write_report_json;

/// What became of a track.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Status {
    /// Fitted, converged.
    Converged,
    /// Fitted, not converged (its report is written, flagged).
    NotConverged,
    /// Refused: the file or an option does not hold for it (exit code 2).
    BadInput,
    /// Failed for another reason (exit code 1).
    Failed,
}

/// One row of the summary: a track and what its fit found.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SummaryRow {
    /// The input, as given or found (the report's `track_file`).
    pub file: String,
    /// The track's name: its folder under the output directory.
    pub name: String,
    /// SHA-256 of the input file's bytes (hex); empty when it could not be read.
    pub sha256: String,
    /// What became of it.
    pub status: Status,
    /// The single fit's exit code for it (0, 3; 2 or 1 for a failure).
    pub exit_code: i32,
    /// Whether the fit converged.
    pub converged: bool,
    /// Number of maneuvers found; null for a track that could not be fitted.
    pub maneuvers: Option<usize>,
    /// Their switch times (s).
    pub maneuver_t_s: Vec<f64>,
    /// Their 1-sigmas (s).
    pub maneuver_sigma_s: Vec<f64>,
    /// The lower and upper ends of their profile-likelihood 95 % intervals (s);
    /// null for a maneuver without one (and absent in records before them).
    #[serde(default)]
    pub maneuver_lo95_s: Vec<Option<f64>>,
    /// Upper ends likewise.
    #[serde(default)]
    pub maneuver_hi95_s: Vec<Option<f64>>,
    /// L/D of each segment.
    pub lift_to_drag: Vec<f64>,
    /// Ballistic coefficient beta = m/(CD S) of each segment (kg/m²).
    pub ballistic_coefficient_kg_m2: Vec<f64>,
    /// Reduced chi-square (chi2/dof).
    pub chi2_reduced: Option<f64>,
    /// Wall time of reading and fitting the track (s).
    pub wall_s: f64,
    /// Whether this run found the track done and did not fit it again.
    #[serde(default)]
    pub resumed: bool,
    /// The error, as the single fit prints it (after `reentry-fit: error: `).
    pub error: Option<String>,
}

/// Columns of `summary.csv` (lists are `;`-separated).
pub const SUMMARY_COLUMNS: [&str; 17] = [
    "file",
    "name",
    "sha256",
    "status",
    "exit_code",
    "converged",
    "maneuvers",
    "maneuver_t_s",
    "maneuver_sigma_s",
    "maneuver_lo95_s",
    "maneuver_hi95_s",
    "lift_to_drag",
    "ballistic_coefficient_kg_m2",
    "chi2_reduced",
    "wall_s",
    "resumed",
    "error",
];

impl SummaryRow {
    /// The row of a fitted track.
    pub fn of_report(
        file: &str,
        name: &str,
        sha256: &str,
        report: &FitReport,
        wall_s: f64,
    ) -> Self {
        SummaryRow {
            file: file.to_string(),
            name: name.to_string(),
            sha256: sha256.to_string(),
            status: if report.converged {
                Status::Converged
            } else {
                Status::NotConverged
            },
            exit_code: if report.converged {
                EXIT_OK
            } else {
                EXIT_NOT_CONVERGED
            },
            converged: report.converged,
            maneuvers: Some(report.maneuvers.len()),
            maneuver_t_s: report.maneuvers.iter().map(|m| m.t_s).collect(),
            maneuver_sigma_s: report.maneuvers.iter().map(|m| m.sigma_s).collect(),
            maneuver_lo95_s: report
                .maneuvers
                .iter()
                .map(|m| m.interval_95_s.map(|i| i[0]))
                .collect(),
            maneuver_hi95_s: report
                .maneuvers
                .iter()
                .map(|m| m.interval_95_s.map(|i| i[1]))
                .collect(),
            lift_to_drag: report
                .segments
                .iter()
                .map(|s| s.segment.lift_to_drag)
                .collect(),
            ballistic_coefficient_kg_m2: report
                .segments
                .iter()
                .map(|s| s.segment.ballistic_coefficient_kg_m2)
                .collect(),
            chi2_reduced: Some(report.fit.chi2_reduced).filter(|x| x.is_finite()),
            wall_s,
            resumed: false,
            error: None,
        }
    }

    /// The row of a track that could not be read or fitted.
    pub fn of_error(file: &str, name: &str, sha256: &str, e: &Error, wall_s: f64) -> Self {
        let exit_code = e.exit_code();
        SummaryRow {
            file: file.to_string(),
            name: name.to_string(),
            sha256: sha256.to_string(),
            status: if exit_code == EXIT_BAD_INPUT {
                Status::BadInput
            } else {
                Status::Failed
            },
            exit_code,
            converged: false,
            maneuvers: None,
            maneuver_t_s: Vec::new(),
            maneuver_sigma_s: Vec::new(),
            maneuver_lo95_s: Vec::new(),
            maneuver_hi95_s: Vec::new(),
            lift_to_drag: Vec::new(),
            ballistic_coefficient_kg_m2: Vec::new(),
            chi2_reduced: None,
            wall_s,
            resumed: false,
            error: Some(e.to_string()),
        }
    }

    /// The row as the text fields of `summary.csv` ([`SUMMARY_COLUMNS`]).
    pub fn csv_fields(&self) -> Vec<String> {
        let mut buf = ryu::Buffer::new();
        let mut num = |x: f64| crate::io::fmt_f64(&mut buf, x).to_string();
        let list = |v: &[f64]| {
            let mut b = ryu::Buffer::new();
            v.iter()
                .map(|&x| crate::io::fmt_f64(&mut b, x).to_string())
                .collect::<Vec<_>>()
                .join(";")
        };
        // A list with gaps: an element without a value is empty.
        let list_opt = |v: &[Option<f64>]| {
            let mut b = ryu::Buffer::new();
            v.iter()
                .map(|x| x.map_or(String::new(), |x| crate::io::fmt_f64(&mut b, x).to_string()))
                .collect::<Vec<_>>()
                .join(";")
        };
        vec![
            self.file.clone(),
            self.name.clone(),
            self.sha256.clone(),
            serde_json::to_value(self.status)
                .ok()
                .and_then(|v| v.as_str().map(str::to_string))
                .unwrap_or_default(),
            self.exit_code.to_string(),
            self.converged.to_string(),
            self.maneuvers.map_or(String::new(), |n| n.to_string()),
            list(&self.maneuver_t_s),
            list(&self.maneuver_sigma_s),
            list_opt(&self.maneuver_lo95_s),
            list_opt(&self.maneuver_hi95_s),
            list(&self.lift_to_drag),
            list(&self.ballistic_coefficient_kg_m2),
            self.chi2_reduced.map(&mut num).unwrap_or_default(),
            num(self.wall_s),
            self.resumed.to_string(),
            self.error.clone().unwrap_or_default(),
        ]
    }
}

/// What `D/NAME/batch.json` holds: the row and what decides resumption.
#[derive(Debug, Serialize, Deserialize)]
struct Record {
    /// [`options_hash`] of the run that wrote it.
    options_sha256: String,
    row: SummaryRow,
}

/// One input track with its name in the output directory.
#[derive(Clone, Debug)]
pub struct Input {
    /// The file.
    pub path: PathBuf,
    /// Its folder name under the output directory.
    pub name: String,
}

/// Whether the file at `path` holds a track in a format that says so by its
/// content (a CCSDS TDM or OEM, an MCAP log), whatever its name.
fn holds_a_message(path: &Path) -> bool {
    use std::io::Read;
    let mut head = Vec::new();
    let read = std::fs::File::open(path).and_then(|f| f.take(64 * 1024).read_to_end(&mut head));
    read.is_ok()
        && matches!(
            crate::track::Format::of(&head),
            Ok(crate::track::Format::Tdm | crate::track::Format::Oem | crate::track::Format::Mcap)
        )
}

/// Whether a directory's file at `path` is a track file: a `.csv`, `.mcap`,
/// `.tdm` or `.oem`, or any other (not hidden) file whose content is a TDM, an OEM
/// or an MCAP log (an Orekit TDM named `.txt`, a GMAT ephemeris named `.eph`). A
/// file of another name that would read only as a CSV is left out: a directory
/// holds READMEs and reports too.
fn is_track_file(path: &Path) -> bool {
    let hidden = path
        .file_name()
        .and_then(|n| n.to_str())
        .is_some_and(|n| n.starts_with('.'));
    let ext = path
        .extension()
        .and_then(|e| e.to_str())
        .map(str::to_ascii_lowercase);
    !hidden
        && match ext.as_deref() {
            Some("csv" | "mcap" | "tdm" | "oem") => true,
            _ => holds_a_message(path),
        }
}

/// The input files that `specs` name: a file as it is, a directory's track files
/// (recursively, in name order), a glob pattern's matches; sorted, without
/// duplicates, leaving out anything under `out_dir`.
pub fn expand_inputs(specs: &[String], out_dir: &Path) -> Result<Vec<Input>, Error> {
    let out_abs = std::fs::canonicalize(out_dir).ok();
    let mut files: Vec<PathBuf> = Vec::new();
    for spec in specs {
        let path = Path::new(spec);
        if path.is_dir() {
            for entry in walkdir::WalkDir::new(path).sort_by_file_name() {
                let entry = entry
                    .map_err(|e| Error::Usage(format!("{spec}: cannot list the directory: {e}")))?;
                if entry.file_type().is_file() && is_track_file(entry.path()) {
                    files.push(entry.into_path());
                }
            }
        } else if path.exists() {
            files.push(path.to_path_buf());
        } else if spec.contains(['*', '?', '[']) {
            let matches = glob::glob(spec)
                .map_err(|e| Error::Usage(format!("{spec}: not a valid glob pattern: {e}")))?;
            let before = files.len();
            for m in matches {
                let p = m.map_err(|e| Error::Usage(format!("{spec}: {e}")))?;
                // A pattern names its files: each is a track, read by its content.
                if p.is_file() {
                    files.push(p);
                }
            }
            if files.len() == before {
                return Err(Error::Usage(format!("{spec}: no track file matches")));
            }
        } else {
            return Err(Error::Usage(format!(
                "{spec}: no such file, directory or glob pattern"
            )));
        }
    }
    if let Some(out) = &out_abs {
        files.retain(|f| !std::fs::canonicalize(f).is_ok_and(|c| c.starts_with(out)));
    }
    files.sort();
    files.dedup();
    if files.is_empty() {
        return Err(Error::Usage("no track to fit".into()));
    }
    let stem = |p: &Path| {
        p.file_stem()
            .map_or_else(|| "track".to_string(), |s| s.to_string_lossy().into_owned())
    };
    let mut count = std::collections::HashMap::new();
    for f in &files {
        *count.entry(stem(f)).or_insert(0usize) += 1;
    }
    Ok(files
        .iter()
        .map(|f| {
            let s = stem(f);
            let name = if count[&s] > 1 {
                let h = hex(&Sha256::digest(f.to_string_lossy().as_bytes()));
                format!("{s}-{}", &h[..8])
            } else {
                s
            };
            Input {
                path: f.clone(),
                name,
            }
        })
        .collect())
}

/// Lower-case hex.
fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

/// The hash of a batch's options: the tool's version and the analysis with every
/// default filled in (so `--max-maneuvers 6` and nothing are the same options),
/// which holds a table atmosphere's values and a TDM's stations (not only the
/// names of their files).
pub fn options_hash(analysis: &Analysis) -> String {
    let mut h = Sha256::new();
    h.update(env!("CARGO_PKG_VERSION").as_bytes());
    h.update(format!("{analysis:?}").as_bytes());
    hex(&h.finalize())
}

/// The exit code of a batch whose tracks ended with `codes` (see the module's doc).
pub fn exit_code(codes: impl IntoIterator<Item = i32>) -> i32 {
    let codes: Vec<i32> = codes.into_iter().collect();
    if codes.contains(&EXIT_FAILURE) {
        EXIT_FAILURE
    } else if codes.contains(&EXIT_BAD_INPUT) {
        EXIT_BAD_INPUT
    } else if codes.contains(&EXIT_NOT_CONVERGED) {
        EXIT_NOT_CONVERGED
    } else {
        EXIT_OK
    }
}

/// Whether the track in `dir` is done for this input and these options: its row.
fn done(dir: &Path, sha256: &str, options_sha256: &str) -> Option<SummaryRow> {
    let text = std::fs::read(dir.join("batch.json")).ok()?;
    let r: Record = serde_json::from_slice(&text).ok()?;
    let fitted = matches!(r.row.status, Status::Converged | Status::NotConverged);
    (fitted
        && r.options_sha256 == options_sha256
        && r.row.sha256 == sha256
        && dir.join("report.json").is_file())
    .then_some(SummaryRow {
        resumed: true,
        ..r.row
    })
}

/// Fits one track (or finds it done), writes its report and record; its row.
fn process(input: &Input, out_dir: &Path, analysis: &Analysis, options_sha256: &str) -> SummaryRow {
    let start = Instant::now();
    let file = input.path.display().to_string();
    let dir = out_dir.join(&input.name);
    let bytes = std::fs::read(&input.path);
    let sha256 = bytes
        .as_ref()
        .map(|b| hex(&Sha256::digest(b)))
        .unwrap_or_default();
    if let Some(row) = done(&dir, &sha256, options_sha256) {
        return row;
    }
    let fitted = (|| {
        std::fs::create_dir_all(&dir).map_err(|source| Error::Output {
            path: dir.clone(),
            source,
        })?;
        // The bytes hashed are the bytes fitted.
        let bytes = bytes.as_ref().map_err(|e| {
            crate::error::InputError::whole_file(&input.path, format!("cannot read track: {e}"))
        })?;
        let outcome = analysis.run(crate::track::Source::bytes(&input.path, bytes), None)?;
        write_atomically(&dir.join("report.json"), |w| {
            write_report_json(&outcome.report, w)
        })?;
        Ok::<_, Error>(outcome.report)
    })();
    let wall_s = start.elapsed().as_secs_f64();
    let row = match &fitted {
        Ok(report) => SummaryRow::of_report(&file, &input.name, &sha256, report, wall_s),
        Err(e) => {
            // No report of an earlier run stays beside a record of this failure.
            let _ = std::fs::remove_file(dir.join("report.json"));
            SummaryRow::of_error(&file, &input.name, &sha256, e, wall_s)
        }
    };
    let record = Record {
        options_sha256: options_sha256.to_string(),
        row,
    };
    if dir.is_dir() {
        let written = write_atomically(&dir.join("batch.json"), |w| {
            serde_json::to_writer_pretty(&mut *w, &record).map_err(std::io::Error::other)?;
            writeln!(w)
        });
        if let (Err(e), Ok(_)) = (written, &fitted) {
            return SummaryRow::of_error(&file, &input.name, &sha256, &e, wall_s);
        }
    }
    record.row
}

/// Writes `summary.csv` and `summary.jsonl` of `rows` into `out_dir`.
pub fn write_summary(out_dir: &Path, rows: &[SummaryRow]) -> Result<(), Error> {
    write_atomically(&out_dir.join("summary.csv"), |w| {
        let mut c = csv::Writer::from_writer(w);
        c.write_record(SUMMARY_COLUMNS)?;
        for r in rows {
            c.write_record(r.csv_fields())?;
        }
        c.flush()
    })?;
    write_atomically(&out_dir.join("summary.jsonl"), |w| {
        for r in rows {
            serde_json::to_writer(&mut *w, r).map_err(std::io::Error::other)?;
            writeln!(w)?;
        }
        Ok(())
    })
}

/// The rows of a batch: fits `inputs` on `jobs` threads into `out_dir`, calling
/// `done` after each track (for a progress bar). Rows in input order.
pub fn fit_all(
    inputs: &[Input],
    out_dir: &Path,
    analysis: &Analysis,
    jobs: usize,
    done: &(dyn Fn(&SummaryRow) + Sync),
) -> Result<Vec<SummaryRow>, Error> {
    analysis.validate()?;
    std::fs::create_dir_all(out_dir).map_err(|source| Error::Output {
        path: out_dir.to_path_buf(),
        source,
    })?;
    let options_sha256 = options_hash(analysis);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs)
        .build()
        .map_err(|e| Error::Usage(format!("--jobs {jobs}: cannot start the threads: {e}")))?;
    Ok(pool.install(|| {
        inputs
            .par_iter()
            .with_max_len(1)
            .map(|i| {
                let row = process(i, out_dir, analysis, &options_sha256);
                done(&row);
                row
            })
            .collect()
    }))
}
