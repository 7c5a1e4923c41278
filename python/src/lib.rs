//! `reentry_fit._native`: the native half of the Python package `reentry_fit`
//! (python/reentry_fit/__init__.py is the other half, and the documented API).
//!
//! Every entry point takes the command line's arguments as a list of strings and
//! parses them with the CLI's own clap structs ([`FitArgs`], [`SynthArgs`]): an
//! option of the command line is an option here, checked the same way, with the same
//! message. An error the CLI reports with exit code 2 (bad input: a file, a value,
//! the command line) raises `ValueError` with the message the CLI prints after
//! `reentry-fit: error: `; any other raises `RuntimeError`. The GIL is released
//! while a flight is simulated or a track fitted.

use clap::Parser;
use pyo3::exceptions::{PyRuntimeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use reentry_fit::cli::fit::{FitArgs, FitOutcome};
use reentry_fit::cli::synth::SynthArgs;
use reentry_fit::error::{Error, EXIT_BAD_INPUT};
use reentry_fit::io::{residuals_csv, trajectory_csv};

/// `reentry-fit fit`'s arguments, parsed from a list of strings.
#[derive(Debug, Parser)]
#[command(name = "reentry-fit fit", no_binary_name = true)]
struct FitCommand {
    #[command(flatten)]
    fit: FitArgs,
}

/// `reentry-fit synth`'s arguments, parsed from a list of strings.
#[derive(Debug, Parser)]
#[command(name = "reentry-fit synth", no_binary_name = true)]
struct SynthCommand {
    #[command(flatten)]
    synth: SynthArgs,
}

/// The Python exception of a library error: ValueError for bad input.
fn py_err(e: Error) -> PyErr {
    if e.exit_code() == EXIT_BAD_INPUT {
        PyValueError::new_err(e.to_string())
    } else {
        PyRuntimeError::new_err(e.to_string())
    }
}

/// The ValueError of a command line clap refuses: clap's message without its
/// `error: ` prefix and the usage lines.
fn parse<T: Parser>(argv: Vec<String>) -> PyResult<T> {
    T::try_parse_from(argv).map_err(|e| {
        let text = e.render().to_string();
        let first = text
            .split("\n\n")
            .next()
            .unwrap_or(&text)
            .trim()
            .trim_start_matches("error: ")
            .to_string();
        PyValueError::new_err(first)
    })
}

/// Column names and columns (column-major) of a table.
type Table = (Vec<String>, Vec<Vec<f64>>);

/// Columns of `rows`, named `names`.
fn table(names: &[&str], rows: &[Vec<f64>]) -> Table {
    let columns = (0..names.len())
        .map(|j| rows.iter().map(|r| r[j]).collect())
        .collect();
    (names.iter().map(|s| s.to_string()).collect(), columns)
}

/// What a fit gives Python: the report's JSON, the fitted trajectory on the 1-s grid
/// of `fit.csv`, the residuals of `residuals.csv`, the exit code.
struct Fitted {
    report_json: String,
    trajectory: Table,
    residuals: Table,
    exit_code: i32,
}

fn fitted(outcome: &FitOutcome) -> Result<Fitted, Error> {
    let traj = outcome.result.trajectory()?;
    let rows: Vec<Vec<f64>> = traj
        .sample(1.0)
        .iter()
        .map(|s| trajectory_csv::row(&traj, s).to_vec())
        .collect();
    let residual_rows = residuals_csv::rows(&outcome.track, &outcome.result);
    let mut json = Vec::new();
    reentry_fit::cli::fit::write_report_json(&outcome.report, &mut json).map_err(|source| {
        Error::Output {
            path: "<report>".into(),
            source,
        }
    })?;
    Ok(Fitted {
        report_json: String::from_utf8(json).expect("serde_json writes UTF-8"),
        trajectory: table(&trajectory_csv::COLUMNS, &rows),
        residuals: table(&residuals_csv::columns(&outcome.track), &residual_rows),
        exit_code: outcome.exit_code(),
    })
}

/// Fits a track: `argv` is `reentry-fit fit`'s arguments after `fit` (the track
/// first). Writes what they ask for (`--json`, `--out-dir`, ...) like the CLI.
/// Returns a dict: `report_json` (str), `trajectory` and `residuals` ((names,
/// columns)), `exit_code` (0 converged, 3 not).
#[pyfunction]
fn fit(py: Python<'_>, argv: Vec<String>) -> PyResult<Py<PyDict>> {
    let cmd: FitCommand = parse(argv)?;
    let out = py
        .detach(|| reentry_fit::cli::fit::run_silent(&cmd.fit).and_then(|o| fitted(&o)))
        .map_err(py_err)?;
    let d = PyDict::new(py);
    d.set_item("report_json", out.report_json)?;
    d.set_item("trajectory", out.trajectory)?;
    d.set_item("residuals", out.residuals)?;
    d.set_item("exit_code", out.exit_code)?;
    Ok(d.unbind())
}

/// Flies a scenario given as TOML text (`path` names it in messages and anchors
/// the files it names); returns the trajectory sampled every `step` s (default the
/// scenario's output step) as (names, columns), the columns of `simulate`'s CSV.
#[pyfunction]
#[pyo3(signature = (toml_text, path, step=None))]
fn simulate(py: Python<'_>, toml_text: String, path: String, step: Option<f64>) -> PyResult<Table> {
    py.detach(|| {
        let scenario =
            reentry_fit::scenario::Scenario::parse(std::path::Path::new(&path), &toml_text)?;
        let step_s = match step {
            Some(s) if !(s.is_finite() && s > 0.0) => {
                return Err(Error::Usage(format!(
                    "--step must be a positive number of seconds (got {s})"
                )))
            }
            Some(s) => s,
            None => scenario.output_step_s,
        };
        let traj = scenario.fly()?;
        let rows_count = (traj.t_end_s() - traj.t_start_s()) / step_s;
        if rows_count > reentry_fit::limits::MAX_OUTPUT_ROWS {
            return Err(Error::Usage(format!(
                "a step of {step_s} s would make {rows_count:.3e} rows, more than the {:e} a trajectory may have",
                reentry_fit::limits::MAX_OUTPUT_ROWS
            )));
        }
        let rows: Vec<Vec<f64>> = traj
            .sample(step_s)
            .iter()
            .map(|s| trajectory_csv::row(&traj, s).to_vec())
            .collect();
        Ok(table(&trajectory_csv::COLUMNS, &rows))
    })
    .map_err(py_err)
}

/// Makes a synthetic track: `argv` is `reentry-fit synth`'s arguments after
/// `synth` (the scenario file first; `--out` required). Writes the track and its
/// `.truth.json` like the CLI; returns the exit code (0).
#[pyfunction]
fn synth(py: Python<'_>, argv: Vec<String>) -> PyResult<i32> {
    let cmd: SynthCommand = parse(argv)?;
    py.detach(|| reentry_fit::cli::synth::run(&cmd.synth))
        .map_err(py_err)
}

/// A scenario given as JSON (a dict from Python) as TOML text.
#[pyfunction]
fn json_to_toml(json: String) -> PyResult<String> {
    let value: serde_json::Value =
        serde_json::from_str(&json).map_err(|e| PyValueError::new_err(e.to_string()))?;
    toml::to_string(&value).map_err(|e| PyValueError::new_err(format!("not a TOML table: {e}")))
}

/// The native module.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(fit, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(synth, m)?)?;
    m.add_function(wrap_pyfunction!(json_to_toml, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
