//! `reentry-fit synth SCENARIO.toml --dt S --sigma-km X --seed N [--t-start T]
//! [--t-end T] --out TRACK.csv`.

use std::path::PathBuf;

use clap::Args;
use reentry_fit::error::{Error, EXIT_OK};
use reentry_fit::io::write_atomically;
use reentry_fit::scenario::Scenario;
use reentry_fit::synth::{synthesize, truth, SynthOptions};
use reentry_fit::track;

use super::{positive, HeadingArg};

#[derive(Debug, Args)]
pub struct SynthArgs {
    /// Scenario file (TOML).
    scenario: PathBuf,
    /// Sampling interval (s).
    #[arg(long, value_name = "S", allow_negative_numbers = true)]
    dt: f64,
    /// Gaussian noise on north, east and up (km, 1 sigma).
    #[arg(long, value_name = "X", allow_negative_numbers = true)]
    sigma_km: f64,
    /// Seed of the noise.
    #[arg(long, value_name = "N")]
    seed: u64,
    /// First sample time (s; default: the scenario's start).
    #[arg(long, value_name = "T", allow_negative_numbers = true)]
    t_start: Option<f64>,
    /// Last sample time at most (s; default: the ground).
    #[arg(long, value_name = "T", allow_negative_numbers = true)]
    t_end: Option<f64>,
    /// Override the scenario's heading-rate sign.
    #[arg(long, value_enum)]
    heading_rate: Option<HeadingArg>,
    /// The track file to write; the truth goes to the same name with .truth.json.
    #[arg(long, value_name = "TRACK.csv")]
    out: PathBuf,
    /// Also log the track and the true flight as MCAP (`/track/observed` is then an
    /// input the fit reads like the CSV).
    #[arg(long, value_name = "FILE.mcap")]
    log: Option<PathBuf>,
}

pub fn run(a: &SynthArgs) -> Result<i32, Error> {
    let o = SynthOptions {
        dt_s: positive("--dt", a.dt)?,
        sigma_km: positive("--sigma-km", a.sigma_km)?,
        seed: a.seed,
        t_start_s: a.t_start,
        t_end_s: a.t_end,
    };
    if let (Some(s), Some(e)) = (a.t_start, a.t_end) {
        if e <= s {
            return Err(Error::Usage(format!(
                "--t-end ({e}) must be after --t-start ({s})"
            )));
        }
    }
    let mut scenario = Scenario::load(&a.scenario)?;

    if let Some(h) = a.heading_rate {
        scenario.propagator.heading_rate = h.into();
    }
    let traj = scenario.fly()?;
    let span = a.t_end.unwrap_or(traj.t_end_s()).min(traj.t_end_s())
        - a.t_start.unwrap_or(traj.t_start_s()).max(traj.t_start_s());
    if span / o.dt_s > 1e7 {
        return Err(Error::Usage(format!(
            "--dt {} would make more than 10 million points over {span} s",
            o.dt_s
        )));
    }
    let track = synthesize(&traj, &o);
    if track.points.len() < 2 {
        return Err(Error::Usage(format!(
            "the sampled span holds {} point(s): check --t-start/--t-end against the flight ({} to {} s)",
            track.points.len(),
            traj.t_start_s(),
            traj.t_end_s()
        )));
    }
    let file = a.scenario.display().to_string();
    let t = truth(&scenario.name, &file, &traj, &track, &o);
    let comments = vec![
        format!(
            "synthetic track: {} ({file}), every {} s, sigma {} km on north/east/up, seed {}",
            scenario.name, o.dt_s, o.sigma_km, o.seed
        ),
        "made by: reentry-fit synth (truth in the .truth.json file beside this one)".to_string(),
    ];
    let truth_path = a.out.with_extension("truth.json");
    write_atomically(&a.out, |w| track::write_csv(&track, &comments, w))?;
    write_atomically(&truth_path, |w| {
        serde_json::to_writer_pretty(&mut *w, &t).map_err(std::io::Error::other)?;
        writeln!(w)
    })?;
    if let Some(path) = &a.log {
        use reentry_fit::io::mcap_log::McapLog;
        use reentry_fit::runlog;
        let mut l = McapLog::create(path)?;
        runlog::declare(&mut l, "/truth", true, false)?;
        let track = reentry_fit::track::Track {
            source: a.out.clone(),
            ..track.clone()
        };
        runlog::log_track(&mut l, &track)?;
        runlog::log_trajectory(&mut l, "/truth", &traj, 1.0)?;
        for c in &comments {
            runlog::log_line(&mut l, track.span_s().0, runlog::Level::Info, c)?;
        }
        l.metadata(
            "reentry.run",
            runlog::run_metadata(
                Some(&a.scenario),
                &[
                    ("dt_s", o.dt_s.to_string()),
                    ("sigma_km", o.sigma_km.to_string()),
                    ("seed", o.seed.to_string()),
                ],
            ),
        )?;
        l.attachment(
            "truth.json",
            "application/json",
            serde_json::to_vec_pretty(&t)
                .map_err(std::io::Error::other)
                .map_err(|source| Error::Output {
                    path: path.clone(),
                    source,
                })?,
        )?;
        l.finish()?;
    }
    eprintln!(
        "{}: {} points from {} to {} s; truth in {}",
        a.out.display(),
        track.points.len(),
        track.span_s().0,
        track.span_s().1,
        truth_path.display()
    );
    Ok(EXIT_OK)
}
