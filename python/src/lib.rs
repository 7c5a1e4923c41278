//! `reentry_fit._native`: the native half of the Python package `reentry_fit`
//! (python/reentry_fit/__init__.py is the other half, and the documented API).
//!
//! [`fit`] takes a track (a path, or named columns in memory) and keyword options,
//! builds the library's options from them ([`Keywords::analysis`]: the library's
//! types, checked by the library, no command line in between) and runs the same
//! [`Analysis`] as `reentry-fit fit`, writing what the options ask for through the
//! library's [`Outputs`]. An in-memory track is read by the library's column
//! reader ([`Source::Columns`]): no temporary file, and a bad value names its row.
//!
//! An error the CLI reports with exit code 2 (bad input: a file, a value) raises
//! `ValueError` with the message the CLI prints after `reentry-fit: error: `; an
//! unknown keyword raises `TypeError`, as a Python function's would; any other
//! failure raises `RuntimeError`. The GIL is released while a flight is simulated
//! or a track fitted. `synth` still takes the command line's arguments (it writes
//! files, as `reentry-fit synth` does).

use std::path::{Path, PathBuf};

use clap::Parser;
use pyo3::exceptions::{PyRuntimeError, PyTypeError, PyValueError};
use pyo3::prelude::*;
use pyo3::types::{PyDict, PyList, PyString, PyTuple};

use reentry_fit::analysis::{Analysis, Outcome};
use reentry_fit::ccsds::sites::NamedSite;
use reentry_fit::cli::synth::SynthArgs;
use reentry_fit::error::{Error, EXIT_BAD_INPUT};
use reentry_fit::fit::impact::ImpactOptions;
use reentry_fit::fit::{Fixed, JacobianMethod};
use reentry_fit::io::{residuals_csv, trajectory_csv};
use reentry_fit::model::{constants, Gravity, HeadingRate};
use reentry_fit::outputs::{write_report_json, Outputs};
use reentry_fit::track::{Column, Geodetic, Source};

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

fn fitted(outcome: &Outcome) -> Result<Fitted, Error> {
    let traj = outcome.result.trajectory()?;
    let rows: Vec<Vec<f64>> = traj
        .sample(1.0)
        .iter()
        .map(|s| trajectory_csv::row(&traj, s).to_vec())
        .collect();
    let residual_rows = residuals_csv::rows(&outcome.track, &outcome.result);
    let mut json = Vec::new();
    write_report_json(&outcome.report, &mut json).map_err(|source| Error::Output {
        path: "<report>".into(),
        source,
    })?;
    Ok(Fitted {
        report_json: String::from_utf8(json).expect("serde_json writes UTF-8"),
        trajectory: table(&trajectory_csv::COLUMNS, &rows),
        residuals: table(&residuals_csv::columns(&outcome.track), &residual_rows),
        exit_code: outcome.exit_code(),
    })
}

/// The keyword options of `fit`, read into the library's options. Each keyword is
/// the command line's option of the same name with `_` for `-`; the values are
/// Python's (numbers, bools, strings, lists, dicts), never text to parse but for
/// what the command line itself writes as text (`fix="cd=1.3"`, `site="28,-134,0"`).
struct Keywords<'py> {
    dict: Bound<'py, PyDict>,
}

/// The ValueError of keyword `key` whose value is not `what`.
fn bad_value(key: &str, what: &str, v: &Bound<'_, PyAny>) -> PyErr {
    PyValueError::new_err(format!("{key}: expected {what} (got {v})"))
}

impl<'py> Keywords<'py> {
    /// Every keyword, checked against the known ones first (an unknown keyword is a
    /// TypeError naming it).
    fn new(dict: Bound<'py, PyDict>) -> PyResult<Self> {
        for key in dict.keys() {
            let k: String = key.extract()?;
            if !KEYWORDS.contains(&k.as_str()) {
                return Err(PyTypeError::new_err(format!(
                    "fit() got an unexpected keyword argument '{k}'"
                )));
            }
        }
        Ok(Keywords { dict })
    }

    /// The value of `key`, when given and not None.
    fn get(&self, key: &str) -> PyResult<Option<Bound<'py, PyAny>>> {
        Ok(self.dict.get_item(key)?.filter(|v| !v.is_none()))
    }

    fn f64(&self, key: &str) -> PyResult<Option<f64>> {
        self.get(key)?
            .map(|v| {
                if v.is_instance_of::<pyo3::types::PyBool>() {
                    return Err(bad_value(key, "a number", &v));
                }
                v.extract::<f64>()
                    .map_err(|_| bad_value(key, "a number", &v))
            })
            .transpose()
    }

    fn int<T: for<'a> FromPyObject<'a, 'py>>(&self, key: &str) -> PyResult<Option<T>> {
        self.get(key)?
            .map(|v| {
                if v.is_instance_of::<pyo3::types::PyBool>()
                    || v.is_instance_of::<pyo3::types::PyFloat>()
                {
                    return Err(bad_value(key, "a whole number", &v));
                }
                v.extract::<T>()
                    .map_err(|_| bad_value(key, "a whole number", &v))
            })
            .transpose()
    }

    fn bool(&self, key: &str) -> PyResult<Option<bool>> {
        self.get(key)?
            .map(|v| {
                v.extract::<bool>()
                    .map_err(|_| bad_value(key, "True or False", &v))
            })
            .transpose()
    }

    fn string(&self, key: &str) -> PyResult<Option<String>> {
        self.get(key)?
            .map(|v| {
                if let Ok(p) = v.extract::<PathBuf>() {
                    return Ok(p.to_string_lossy().into_owned());
                }
                v.extract::<String>()
                    .map_err(|_| bad_value(key, "a string", &v))
            })
            .transpose()
    }

    fn path(&self, key: &str) -> PyResult<Option<PathBuf>> {
        Ok(self.string(key)?.map(PathBuf::from))
    }

    /// One of `choices` (a bool for an on/off choice: True is "on").
    fn choice(&self, key: &str, choices: &[&str]) -> PyResult<Option<String>> {
        let Some(v) = self.get(key)? else {
            return Ok(None);
        };
        let text = match v.extract::<bool>() {
            Ok(b) if v.is_instance_of::<pyo3::types::PyBool>() => {
                if b { "on" } else { "off" }.to_string()
            }
            _ => v
                .extract::<String>()
                .map_err(|_| bad_value(key, &format!("one of {}", choices.join(", ")), &v))?,
        };
        if choices.contains(&text.as_str()) {
            Ok(Some(text))
        } else {
            Err(bad_value(
                key,
                &format!("one of {}", choices.join(", ")),
                &v,
            ))
        }
    }

    /// A list of values (a single value is a list of one).
    fn list(&self, key: &str) -> PyResult<Vec<Bound<'py, PyAny>>> {
        let Some(v) = self.get(key)? else {
            return Ok(Vec::new());
        };
        if v.is_instance_of::<PyList>() || v.is_instance_of::<PyTuple>() {
            return v.try_iter()?.collect();
        }
        Ok(vec![v])
    }
}

/// The keywords `fit` takes: the command line's fit options.
const KEYWORDS: &[&str] = &[
    "sigma_km",
    "mass_per_area",
    "max_maneuvers",
    "false_alarm",
    "fix",
    "switch",
    "heading_rate",
    "max_iterations",
    "jacobian",
    "gravity",
    "rotating",
    "atmosphere",
    "site",
    "sites",
    "geodetic",
    "two_way_range",
    "t_start",
    "t_end",
    "max_work",
    "time_limit",
    "sigma_range_km",
    "sigma_angle_deg",
    "sigma_range_rate_km_s",
    "density_correction",
    "mach_correction",
    "bank",
    "roll_rate",
    "mach_sigma",
    "mach_correlation",
    "mach_knot_spacing",
    "density_sigma",
    "density_correlation_km",
    "density_knot_spacing_km",
    "predict_impact",
    "samples",
    "seed",
    "json",
    "out_dir",
    "log",
    "oem",
    "oem_frame",
    "rdm",
    "epoch",
    "object_name",
    "object_id",
    "originator",
];

impl Keywords<'_> {
    /// The analysis and the outputs the keywords ask for.
    fn analysis(&self) -> PyResult<(Analysis, Outputs)> {
        let mut a = Analysis::default();
        self.fit_options(&mut a.fit)?;
        self.corrections(&mut a.fit)?;
        self.load_options(&mut a.load)?;
        a.fit.earth.gravity = match self
            .choice("gravity", &["constant", "inverse-square"])?
            .as_deref()
        {
            Some("inverse-square") => Gravity::InverseSquare {
                mu_km3_s2: constants::MU_EARTH_KM3_S2,
            },
            _ => Gravity::default(),
        };
        if self.bool("rotating")?.unwrap_or(false) {
            a.fit.earth.rotation_rad_s = constants::EARTH_ROTATION_RAD_S;
        }
        if let Some(spec) = self.string("atmosphere")? {
            a.fit.earth.atmosphere =
                reentry_fit::io::atmosphere_csv::atmosphere(&spec).map_err(py_err)?;
            a.fit.climatology =
                reentry_fit::climatology::Climatology::parse(&spec).map_err(py_err)?;
        }
        let impact = ImpactOptions::default();
        let (samples, seed) = (self.int::<usize>("samples")?, self.int::<u64>("seed")?);
        a.impact = if self.bool("predict_impact")?.unwrap_or(false) {
            Some(ImpactOptions {
                samples: samples.unwrap_or(impact.samples),
                seed: seed.unwrap_or(impact.seed),
            })
        } else if samples.is_some() || seed.is_some() {
            return Err(PyValueError::new_err(
                "samples and seed set the Monte-Carlo draws of predict_impact=True; give it too",
            ));
        } else {
            None
        };
        Ok((a, self.outputs()?))
    }

    /// The core fit options.
    fn fit_options(&self, f: &mut reentry_fit::fit::FitOptions) -> PyResult<()> {
        f.sigma_km = self.f64("sigma_km")?;
        if let Some(m) = self.f64("mass_per_area")? {
            f.mass_per_area_kg_m2 = m;
        }
        if let Some(k) = self.int("max_maneuvers")? {
            f.max_maneuvers = k;
        }
        if let Some(p) = self.f64("false_alarm")? {
            f.false_alarm = p;
        }
        f.fixed = self.fixed()?;
        f.known_switches_s = self
            .list("switch")?
            .iter()
            .map(|v| {
                v.extract::<f64>()
                    .map_err(|_| bad_value("switch", "a time (s) or a list of times", v))
            })
            .collect::<PyResult<_>>()?;
        let heading = self.choice("heading_rate", &["correct", "thesis"])?;
        f.heading_from_track = heading.is_none();
        f.heading = match heading.as_deref() {
            Some("thesis") => HeadingRate::Thesis,
            _ => HeadingRate::Correct,
        };
        if let Some(n) = self.int("max_iterations")? {
            f.max_iterations = n;
        }
        f.jacobian = match self
            .choice("jacobian", &["variational", "central-differences"])?
            .as_deref()
        {
            Some("central-differences") => JacobianMethod::CentralDifference,
            _ => JacobianMethod::Variational,
        };
        if let Some(n) = self.int("max_work")? {
            f.work_limit.max_integrations = n;
        }
        if let Some(s) = self.f64("time_limit")? {
            f.work_limit.time_limit_s = s;
        }
        Ok(())
    }

    /// `fix`: a dict {NAME: VALUE}, or `NAME=VALUE` strings (`--fix`'s form).
    fn fixed(&self) -> PyResult<Vec<Fixed>> {
        let texts: Vec<String> = match self.get("fix")? {
            None => Vec::new(),
            Some(v) if v.is_instance_of::<PyDict>() => {
                let d = v.cast::<PyDict>()?;
                d.iter()
                    .map(|(k, x)| {
                        let value: f64 = x
                            .extract()
                            .map_err(|_| bad_value("fix", "numbers as the dict's values", &x))?;
                        Ok(format!("{k}={value:?}"))
                    })
                    .collect::<PyResult<_>>()?
            }
            Some(_) => self
                .list("fix")?
                .iter()
                .map(|v| {
                    v.extract::<String>()
                        .map_err(|_| bad_value("fix", "a dict or NAME=VALUE strings", v))
                })
                .collect::<PyResult<_>>()?,
        };
        texts
            .iter()
            .map(|t| t.parse::<Fixed>().map_err(py_err))
            .collect()
    }

    /// The density and Mach corrections.
    fn corrections(&self, f: &mut reentry_fit::fit::FitOptions) -> PyResult<()> {
        let dc = &mut f.density_correction;
        if let Some(c) = self.choice("density_correction", &["on", "off"])? {
            dc.enabled = c == "on";
        }
        dc.sigma_ln = self.f64("density_sigma")?;
        if let Some(x) = self.f64("density_correlation_km")? {
            dc.correlation_km = x;
        }
        if let Some(x) = self.f64("density_knot_spacing_km")? {
            dc.knot_spacing_km = x;
        }
        let mc = &mut f.mach_correction;
        if let Some(c) = self.choice("mach_correction", &["on", "off", "auto"])? {
            mc.enabled = c == "on";
            mc.auto = c == "auto";
        }
        if let Some(x) = self.f64("mach_sigma")? {
            mc.sigma_ln = x;
        }
        if let Some(x) = self.f64("mach_correlation")? {
            mc.correlation_ln_mach = x;
        }
        if let Some(x) = self.f64("mach_knot_spacing")? {
            mc.knot_spacing_ln_mach = x;
        }
        if let Some(c) = self.choice("bank", &["zero", "free", "auto"])? {
            f.bank = match c.as_str() {
                "free" => reentry_fit::fit::BankFit::Free,
                "zero" => reentry_fit::fit::BankFit::Zero,
                _ => reentry_fit::fit::BankFit::Auto,
            };
        }
        // "step", "free", or a rate in deg/s (a number or its text).
        if let Some(v) = self.get("roll_rate")? {
            let text = match v.extract::<f64>() {
                Ok(x) if !v.is_instance_of::<pyo3::types::PyBool>() => x.to_string(),
                _ => v
                    .extract::<String>()
                    .map_err(|_| bad_value("roll_rate", "step, free or a rate in deg/s", &v))?,
            };
            f.roll_rate = reentry_fit::fit::RollRate::parse(&text)
                .map_err(|_| bad_value("roll_rate", "step, free or a rate in deg/s above 0", &v))?;
        }
        Ok(())
    }

    /// How the track is read: the datum, the radar site or the TDM's stations, the
    /// radar sigmas (angles in degrees).
    fn load_options(&self, l: &mut reentry_fit::track::LoadOptions) -> PyResult<()> {
        l.geodetic = self.choice("geodetic", &["sphere", "wgs84"])?.map(|g| {
            if g == "sphere" {
                Geodetic::Sphere
            } else {
                Geodetic::Wgs84
            }
        });
        if let Some(f) = self.path("sites")? {
            l.stations =
                reentry_fit::ccsds::sites::read_sites_toml(&f).map_err(|e| py_err(e.into()))?;
        }
        self.sites(l)?;
        l.t_start_s = self.f64("t_start")?;
        l.t_end_s = self.f64("t_end")?;
        if let Some(c) = self.choice("two_way_range", &["half", "round-trip"])? {
            l.two_way_range = if c == "half" {
                reentry_fit::ccsds::tdm::TwoWayRange::Half
            } else {
                reentry_fit::ccsds::tdm::TwoWayRange::RoundTrip
            };
        }
        l.radar_sigma = [
            self.f64("sigma_range_km")?,
            self.f64("sigma_angle_deg")?.map(f64::to_radians),
            self.f64("sigma_angle_deg")?.map(f64::to_radians),
            self.f64("sigma_range_rate_km_s")?,
        ];
        Ok(())
    }

    /// `site`: a CSV track's site, `(lat, lon, alt)` or `"LAT,LON,ALT"`; or a TDM's
    /// stations, a dict {NAME: (lat, lon, alt)} (moving a station of `sites`).
    fn sites(&self, l: &mut reentry_fit::track::LoadOptions) -> PyResult<()> {
        let Some(v) = self.get("site")? else {
            return Ok(());
        };
        let site_of = |x: &Bound<'_, PyAny>| -> PyResult<reentry_fit::geodesy::Site> {
            let text = if x.is_instance_of::<PyString>() {
                x.extract::<String>()?
            } else {
                let [a, b, c]: [f64; 3] = x
                    .extract()
                    .map_err(|_| bad_value("site", "(lat_deg, lon_deg, alt_km)", x))?;
                format!("{a:?},{b:?},{c:?}")
            };
            reentry_fit::limits::parse_site(&text)
                .map_err(|why| PyValueError::new_err(format!("site {text}: {why}")))
        };
        if let Ok(d) = v.cast::<PyDict>() {
            for (name, x) in d.iter() {
                let name: String = name.extract()?;
                let site = site_of(&x)?;
                match l
                    .stations
                    .iter_mut()
                    .find(|t| t.name.eq_ignore_ascii_case(&name))
                {
                    Some(t) => t.site = site,
                    None => l.stations.push(NamedSite {
                        name,
                        site,
                        sigma: [None; 4],
                    }),
                }
            }
        } else {
            l.site = Some(site_of(&v)?);
        }
        Ok(())
    }

    /// The files to write.
    fn outputs(&self) -> PyResult<Outputs> {
        let mut o = Outputs {
            json: self.path("json")?,
            out_dir: self.path("out_dir")?,
            log: self.path("log")?,
            ..Outputs::default()
        };
        let c = &mut o.ccsds;
        c.oem = self.path("oem")?;
        if let Some(f) = self.choice("oem_frame", &["itrf", "eme2000", "gcrf", "icrf", "teme"])? {
            c.oem_frame = reentry_fit::earth_orientation::Inertial::from_ccsds(&f);
        }
        c.rdm = self.path("rdm")?;
        c.epoch = self.string("epoch")?;
        if let Some(s) = self.string("object_name")? {
            c.object_name = s;
        }
        if let Some(s) = self.string("object_id")? {
            c.object_id = s;
        }
        if let Some(s) = self.string("originator")? {
            c.originator = s;
        }
        // As the command line does: a reproducible date when SOURCE_DATE_EPOCH says.
        c.creation = Some(reentry_fit::ccsds::fit_outputs::creation_date(
            std::env::var("SOURCE_DATE_EPOCH").ok().as_deref(),
        ));
        Ok(o)
    }
}

/// An in-memory track: a dict of column name → list of floats (or of strings, for
/// `time_utc`).
fn columns_of(d: &Bound<'_, PyDict>) -> PyResult<Vec<(String, Column)>> {
    d.iter()
        .map(|(k, v)| {
            let name: String = k.extract()?;
            let col = match v.extract::<Vec<f64>>() {
                Ok(x) => Column::Numbers(x),
                Err(_) => Column::Texts(v.extract::<Vec<String>>().map_err(|_| {
                    PyValueError::new_err(format!(
                        "track: column `{name}` is neither numbers nor strings"
                    ))
                })?),
            };
            Ok((name, col))
        })
        .collect()
}

/// Fits a track: `track` is a path (str) or a dict of columns (name → list), with
/// the `datum` of an in-memory track's positions ("sphere", "wgs84" or None), and
/// `options` the keyword options. Writes what they ask for (`json=`, `out_dir=`,
/// ...) like the CLI. Returns a dict: `report_json` (str), `trajectory` and
/// `residuals` ((names, columns)), `exit_code` (0 converged, 3 not).
#[pyfunction]
#[pyo3(signature = (track, datum, options))]
fn fit(
    py: Python<'_>,
    track: &Bound<'_, PyAny>,
    datum: Option<String>,
    options: Bound<'_, PyDict>,
) -> PyResult<Py<PyDict>> {
    let (analysis, outputs) = Keywords::new(options)?.analysis()?;
    let datum = match datum.as_deref() {
        None => None,
        Some("sphere") => Some(Geodetic::Sphere),
        Some("wgs84") => Some(Geodetic::Wgs84),
        Some(other) => {
            return Err(PyValueError::new_err(format!(
                "datum: expected \"sphere\" or \"wgs84\" (got {other:?})"
            )))
        }
    };
    enum Input {
        File(PathBuf),
        Memory(Vec<(String, Column)>),
    }
    let input = if let Ok(d) = track.cast::<PyDict>() {
        Input::Memory(columns_of(d)?)
    } else {
        Input::File(track.extract::<PathBuf>().map_err(|_| {
            PyTypeError::new_err("track: expected a path, a pandas DataFrame or a dict of arrays")
        })?)
    };
    let out = py
        .detach(|| {
            let source = match &input {
                Input::File(p) => Source::Path(p),
                Input::Memory(columns) => Source::Columns {
                    name: Path::new("<memory>"),
                    columns,
                    datum,
                },
            };
            fitted(&outputs.run(&analysis, source, None)?)
        })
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
    py.detach(|| reentry_fit::cli::synth::make(&cmd.synth).map(|_| 0))
        .map_err(py_err)
}

/// A scenario given as JSON (a dict from Python) as TOML text.
#[pyfunction]
fn json_to_toml(json: String) -> PyResult<String> {
    let value: serde_json::Value =
        serde_json::from_str(&json).map_err(|e| PyValueError::new_err(e.to_string()))?;
    toml::to_string(&value).map_err(|e| PyValueError::new_err(format!("not a TOML table: {e}")))
}

/// The keywords `fit` takes (the command line's fit options, `_` for `-`):
/// `python/tests/test_fit.py` checks they are `reentry-fit fit`'s.
#[pyfunction]
fn fit_keywords() -> Vec<&'static str> {
    KEYWORDS.to_vec()
}

/// The native module.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    m.add_function(wrap_pyfunction!(fit, m)?)?;
    m.add_function(wrap_pyfunction!(fit_keywords, m)?)?;
    m.add_function(wrap_pyfunction!(simulate, m)?)?;
    m.add_function(wrap_pyfunction!(synth, m)?)?;
    m.add_function(wrap_pyfunction!(json_to_toml, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
