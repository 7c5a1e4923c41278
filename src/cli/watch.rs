//! `reentry-fit watch TRACK [--follow | --replay-rate R] [FIT OPTIONS]`: follow a
//! track as it arrives, one JSON line per update, alert and the final report
//! (`reentry_fit::live`).

use std::io::Write;
use std::path::PathBuf;
use std::time::Duration;

use clap::Args;
use reentry_fit::error::Error;
use reentry_fit::live::feed::Feed;
use reentry_fit::live::log::LiveLog;
use reentry_fit::live::{self, LiveOptions, Watch};

use super::fit::FitOptionArgs;

/// `reentry-fit watch`: the track, how it arrives, how often to look, and the
/// fit's options (`--false-alarm` is spent over every look).
#[derive(Debug, Args)]
#[command(
    after_help = "Each line of standard output is a JSON object whose `kind` is `update` (a look at the points so far), `alert` (a maneuver declared, withdrawn or changed) or `final` (the batch fit of the whole track, what `reentry-fit fit` reports). docs/live.md gives the fields and the false-alarm method.\n\nExamples:\n  reentry-fit watch fixtures/thesis-marv-1hz.csv --update-every 20      replay as fast as the looks go\n  reentry-fit watch track.csv --follow --idle-timeout 30                a file another program appends to\n  radar-feed | reentry-fit watch - --update-every 5                    standard input"
)]
pub struct WatchArgs {
    /// Track file, read by its content as `fit` reads it; `-` for standard input
    /// (followed to its end).
    pub track: PathBuf,
    /// Read the file as it grows (like `tail -f`): the points of its complete
    /// lines as they are written, until --idle-timeout passes without new data.
    #[arg(long, help_heading = "Watch")]
    pub follow: bool,
    /// Feed a finished file point by point at R times real time; 0 as fast as the
    /// looks go (each look then waits for nothing: "when would we have known?").
    #[arg(
        long,
        value_name = "R",
        default_value_t = 0.0,
        conflicts_with = "follow",
        allow_negative_numbers = true,
        help_heading = "Watch"
    )]
    pub replay_rate: f64,
    /// With --follow: stop after this many seconds without new data.
    #[arg(
        long,
        value_name = "S",
        default_value_t = 60.0,
        allow_negative_numbers = true,
        help_heading = "Watch"
    )]
    pub idle_timeout: f64,
    /// Look again when the track has grown by this much data time (s); 0 at every
    /// new point (or batch of points that arrived during the last look).
    #[arg(
        long,
        value_name = "S",
        default_value_t = LiveOptions::default().update_every_s,
        allow_negative_numbers = true,
        help_heading = "Watch"
    )]
    pub update_every: f64,
    /// Points before the first look.
    #[arg(long, value_name = "N", default_value_t = LiveOptions::default().min_points, help_heading = "Watch")]
    pub min_points: usize,
    /// Also write the final report here (JSON, as `fit --json` writes it).
    #[arg(long, value_name = "FILE", help_heading = "Outputs")]
    pub json: Option<PathBuf>,
    /// Log the run as MCAP here as it goes: the points as they arrive, each look
    /// and alert (flushed at each look), then the final fit's log; complete when
    /// the `final` line is written.
    #[arg(long, value_name = "FILE.mcap", help_heading = "Outputs")]
    pub log: Option<PathBuf>,
    /// Stream the run to a running Rerun viewer as it happens (e.g.
    /// rerun+http://127.0.0.1:9876/proxy): runs `reentry-fit-replay LOG --follow
    /// --connect URL`, beside this binary, on the run's log (--log, or a temporary
    /// one).
    #[arg(long, value_name = "URL", help_heading = "Outputs")]
    pub connect: Option<String>,
    #[command(flatten)]
    pub options: FitOptionArgs,
}

/// Runs `watch`: the exit code of the final fit (0, or 3 not converged).
pub fn run(a: &WatchArgs) -> Result<i32, Error> {
    let analysis = a.options.analysis()?;
    let options = LiveOptions {
        update_every_s: a.update_every,
        min_points: a.min_points,
    };
    let mut watch = Watch::new(analysis.clone(), options)?;
    if !(a.idle_timeout.is_finite() && a.idle_timeout > 0.0) {
        return Err(Error::Usage(format!(
            "--idle-timeout {}: give a number of seconds above 0",
            a.idle_timeout
        )));
    }
    let stdin = a.track == std::path::Path::new("-");
    let mut feed = if a.follow || stdin {
        Feed::follow(
            &a.track,
            analysis.load.clone(),
            Duration::from_secs_f64(a.idle_timeout),
        )
    } else {
        let track = reentry_fit::track::load(&a.track, &analysis.load)?.track;
        Feed::replay(track, a.replay_rate)?
    };
    let first_t_s = feed
        .track()
        .and_then(|t| t.points.first())
        .map_or(0.0, |p| p.t_s);
    // --connect without --log: the log the viewer follows is a temporary one.
    let scratch = match (&a.log, &a.connect) {
        (None, Some(_)) => Some(tempfile::tempdir().map_err(|source| Error::Output {
            path: std::env::temp_dir(),
            source,
        })?),
        _ => None,
    };
    let log_path = a
        .log
        .clone()
        .or_else(|| scratch.as_ref().map(|d| d.path().join("watch.mcap")));
    let mut log = log_path
        .as_deref()
        .map(|path| LiveLog::create(path, first_t_s))
        .transpose()?;
    let viewer = match (&a.connect, &log_path) {
        (Some(url), Some(path)) => Some(Viewer::start(path, url)?),
        _ => None,
    };
    let stdout = std::io::stdout();
    let (last, outcome) = live::follow(&mut watch, &mut feed, log.as_mut(), |m| {
        let mut out = stdout.lock();
        serde_json::to_writer(&mut out, m)
            .map_err(std::io::Error::other)
            .and_then(|_| writeln!(out))
            .and_then(|_| out.flush())
            .map_err(|source| Error::Output {
                path: PathBuf::from("<stdout>"),
                source,
            })
    })?;
    if let Some(log) = log {
        let command_line = std::env::args().collect::<Vec<_>>().join(" ");
        log.finish(&outcome, Some(&command_line))?;
    }
    if let Some(v) = viewer {
        v.wait();
    }
    if let Some(path) = &a.json {
        reentry_fit::io::write_atomically(path, |w| {
            serde_json::to_writer_pretty(&mut *w, &last.report).map_err(std::io::Error::other)?;
            writeln!(w)
        })?;
    }
    Ok(last.exit_code)
}

/// The replay binary following the run's log to a viewer (`--connect`); killed if
/// the run fails before the log is complete.
struct Viewer(Option<std::process::Child>);

impl Viewer {
    /// Starts `reentry-fit-replay LOG --follow --connect URL`.
    fn start(log: &std::path::Path, url: &str) -> Result<Viewer, Error> {
        let Some(bin) = super::replay_binary() else {
            return Err(Error::Replay(
                "--connect streams through the replay binary, which needs the Rerun SDK: build it with `cargo build --release -p reentry-fit-replay` (it goes beside this binary)".into(),
            ));
        };
        let child = std::process::Command::new(&bin)
            .arg(log)
            .args(["--follow", "--connect", url, "--idle-timeout", "3600"])
            .stdout(std::process::Stdio::null())
            .spawn()
            .map_err(|e| Error::Replay(format!("{}: {e}", bin.display())))?;
        Ok(Viewer(Some(child)))
    }

    /// Waits for the replay to send the complete log, and warns if it failed.
    fn wait(mut self) {
        if let Some(mut child) = self.0.take() {
            match child.wait() {
                Ok(s) if s.success() => {}
                Ok(s) => eprintln!("warning: the replay to the viewer ended with {s}"),
                Err(e) => eprintln!("warning: the replay to the viewer: {e}"),
            }
        }
    }
}

impl Drop for Viewer {
    fn drop(&mut self) {
        if let Some(mut child) = self.0.take() {
            let _ = child.kill();
            let _ = child.wait();
        }
    }
}
