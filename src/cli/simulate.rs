//! `reentry-fit simulate SCENARIO.toml [--out FILE.csv] [--step S]`.

use std::io::Write;
use std::path::Path;

use reentry_fit::error::{Error, EXIT_OK};
use reentry_fit::io::{trajectory_csv, write_atomically};
use reentry_fit::scenario::Scenario;
use reentry_fit::summary::{summarize, Peak};
use reentry_fit::trajectory::EndReason;

pub fn run(
    scenario_path: &Path,
    out: Option<&Path>,
    step: Option<f64>,
    log: Option<&Path>,
) -> Result<i32, Error> {
    let scenario = Scenario::load(scenario_path)?;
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
    let rows = (traj.t_end_s() - traj.t_start_s()) / step_s;
    if rows > reentry_fit::limits::MAX_OUTPUT_ROWS {
        return Err(Error::Usage(format!(
            "a step of {step_s} s would make {rows:.3e} rows over the {} s flight, more than the {:e} a trajectory may have: give a larger --step (or output.step_s)",
            traj.t_end_s() - traj.t_start_s(),
            reentry_fit::limits::MAX_OUTPUT_ROWS
        )));
    }
    match out {
        Some(path) => write_atomically(path, |w| trajectory_csv::write(&traj, step_s, w))?,
        None => {
            let stdout = std::io::stdout();
            let mut lock = stdout.lock();
            trajectory_csv::write(&traj, step_s, &mut lock)
                .and_then(|_| lock.flush())
                .map_err(|source| Error::Output {
                    path: "<stdout>".into(),
                    source,
                })?;
        }
    }
    let s = summarize(&traj, step_s);
    if let Some(path) = log {
        use reentry_fit::io::mcap_log::McapLog;
        use reentry_fit::runlog;
        let mut l = McapLog::create(path)?;
        runlog::declare(&mut l, "/sim", false, false)?;
        runlog::log_trajectory(&mut l, "/sim", &traj, step_s)?;
        runlog::log_line(
            &mut l,
            traj.t_end_s(),
            runlog::Level::Info,
            &format!(
                "flight time {:.6} s, range {:.3} km, peak q {:.1} Pa",
                s.flight_time_s, s.range_km, s.peak_q_pa.value
            ),
        )?;
        l.metadata(
            "reentry.run",
            runlog::run_metadata(
                Some(&std::env::args().collect::<Vec<_>>().join(" ")),
                Some(scenario_path),
                &[
                    ("rel_tol", scenario.propagator.settings.tol.rel.to_string()),
                    ("abs_tol", scenario.propagator.settings.tol.abs.to_string()),
                    ("rhs_evaluations", traj.stats.rhs_evaluations.to_string()),
                ],
            ),
        )?;
        let text = std::fs::read(scenario_path).unwrap_or_default();
        l.attachment("scenario.toml", "application/toml", text)?;
        l.finish()?;
    }
    let end = match s.end {
        EndReason::Ground => "ground",
        EndReason::EndTime => "end time",
    };
    let peak = |name: &str, unit: &str, p: &Peak| {
        eprintln!(
            "  peak {name:<15} {:>12.6e} {unit:<5} at t = {:9.3} s, h = {:8.3} km",
            p.value, p.t_s, p.alt_km
        )
    };
    eprintln!("{}: {}", scenario.name, scenario.path.display());
    eprintln!(
        "  flight time      {:.6} s (to the {end}; {} RHS evaluations)",
        s.flight_time_s, traj.stats.rhs_evaluations
    );
    eprintln!(
        "  range            {:.3} km along track, {:.3} km great circle",
        s.range_km, s.ground_range_km
    );
    peak("dynamic pressure", "Pa", &s.peak_q_pa);
    peak("load factor", "g", &s.peak_load_g);
    peak("heating rate", "W/m2", &s.peak_heat_w_m2);
    Ok(EXIT_OK)
}
