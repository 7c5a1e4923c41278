//! The MCAP log of a watch, written as it goes (`reentry-fit watch --log`): the
//! points as they arrive (`/track/observed`, and `/track/radar` for radar), each
//! look (`/live/update`) and alert (`/live/alert`, and a `/log` line), each flushed
//! to the file as the look ends, so that a reader of the growing file (`reentry-fit
//! replay` of a copy, a viewer) sees the run so far. At the end, the final batch
//! fit's log (`runlog::log_fit`: the fitted flight, residuals, maneuvers, report)
//! and the summary; the file is complete when the `final` line is written.

use std::path::Path;

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use super::{Alert, AlertEvent, Message, Update};
use crate::analysis::Outcome;
use crate::error::Error;
use crate::io::mcap_log::McapLog;
use crate::messages::Channel;
use crate::runlog::{self, Level};
use crate::track::Track;

/// Each look, at its data time.
pub const UPDATES: Channel<LiveUpdate> = Channel::new("/live/update");
/// Each alert, at its data time.
pub const ALERTS: Channel<Alert> = Channel::new("/live/alert");

/// A look as the live log has it: the update's numbers, the state at the last
/// point (null where not known), the maneuvers' times.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct LiveUpdate {
    /// Time of the last point used (s).
    pub data_time_s: f64,
    /// Points used.
    pub points: usize,
    /// The look's number, from 1.
    pub look: usize,
    /// The false-alarm probability of its detector.
    pub look_false_alarm: f64,
    /// Wall time of the look (s).
    pub compute_s: f64,
    /// Whether its fit converged.
    pub converged: bool,
    /// χ²/dof of its fit.
    pub chi2_reduced: Option<f64>,
    /// The fitted position and speed at the last point, and the altitude's 1-sigma.
    pub lat_deg: Option<f64>,
    /// Longitude (deg).
    pub lon_deg: Option<f64>,
    /// Altitude (km).
    pub alt_km: Option<f64>,
    /// Its 1-sigma (km).
    pub sigma_alt_km: Option<f64>,
    /// Speed (km/s).
    pub v_km_s: Option<f64>,
    /// The maneuvers' times the look declares (s).
    pub maneuver_times_s: Vec<f64>,
    /// Why the look could not be made.
    pub error: Option<String>,
}

impl crate::messages::Message for LiveUpdate {
    const SCHEMA_NAME: &'static str = "reentry.LiveUpdate";
}

impl crate::messages::Message for Alert {
    const SCHEMA_NAME: &'static str = "reentry.LiveAlert";
}

impl LiveUpdate {
    /// The log's view of update `u`.
    pub fn of(u: &Update) -> LiveUpdate {
        let finite = |x: f64| x.is_finite().then_some(x);
        let state = u.state.as_ref();
        LiveUpdate {
            data_time_s: u.data_time_s,
            points: u.points,
            look: u.look,
            look_false_alarm: u.look_false_alarm,
            compute_s: u.compute_s,
            converged: u.converged,
            chi2_reduced: u.chi2_reduced.and_then(finite),
            lat_deg: state.and_then(|s| finite(s.at.state.lat_deg)),
            lon_deg: state.and_then(|s| finite(s.at.state.lon_deg)),
            alt_km: state.and_then(|s| finite(s.at.state.alt_km)),
            sigma_alt_km: state.and_then(|s| finite(s.sigma.alt_km)),
            v_km_s: state.and_then(|s| finite(s.at.state.v_km_s)),
            maneuver_times_s: u.maneuvers.iter().map(|m| m.t_s).collect(),
            error: u.error.clone(),
        }
    }
}

/// A live log being written.
pub struct LiveLog {
    log: McapLog,
    points_logged: usize,
}

impl LiveLog {
    /// Starts the live log at `path` (log time 0 at t = 0 s, or at the first
    /// whole second at or before `first_t_s` when that is negative).
    pub fn create(path: &Path, first_t_s: f64) -> Result<LiveLog, Error> {
        let mut log = McapLog::create_live(path, first_t_s.min(0.0))?;
        runlog::declare(&mut log, "/fit", true, false)?;
        log.declare(&UPDATES)?;
        log.declare(&ALERTS)?;
        log.flush()?;
        Ok(LiveLog {
            log,
            points_logged: 0,
        })
    }

    /// Logs the points of `track` not logged yet, of its first `n`.
    pub fn points(&mut self, track: &Track, n: usize) -> Result<(), Error> {
        let n = n.min(track.points.len());
        if self.points_logged == 0 && n > 0 {
            runlog::log_epoch(&mut self.log, track)?;
        }
        if n > self.points_logged {
            runlog::log_points(&mut self.log, &track.points[self.points_logged..n])?;
            self.points_logged = n;
        }
        Ok(())
    }

    /// Logs a message of the watch (the final one is logged by
    /// [`LiveLog::finish`]), and flushes the file after an update.
    pub fn message(&mut self, m: &Message) -> Result<(), Error> {
        match m {
            Message::Update(u) => {
                self.log
                    .write(&UPDATES, u.data_time_s, &LiveUpdate::of(u))?;
                self.log.flush()
            }
            Message::Alert(a) => {
                self.log.write(&ALERTS, a.data_time_s, a.as_ref())?;
                let what = match a.event {
                    AlertEvent::Declared => "declared",
                    AlertEvent::Changed => "changed",
                    AlertEvent::Withdrawn => "withdrawn",
                };
                let line = format!(
                    "look {} at {:.1} s: maneuver {what} at t = {:.2} s ({:.1} s of data after it)",
                    a.look, a.data_time_s, a.maneuver.t_s, a.latency_s
                );
                runlog::log_line(&mut self.log, a.data_time_s, Level::Warning, &line)?;
                self.log.flush()
            }
            Message::Final(_) => Ok(()),
        }
    }

    /// Logs the final batch fit (its fitted flight, residuals, maneuvers, summary,
    /// report) and writes the log's summary: the file is complete.
    pub fn finish(mut self, last: &Outcome, command_line: Option<&str>) -> Result<(), Error> {
        self.points(&last.track, last.track.points.len())?;
        let traj = last
            .result
            .trajectory()
            .map_err(|e| Error::Fit(format!("the final fit's flight: {e}")))?;
        runlog::log_fit(
            &mut self.log,
            (&last.track, false),
            &last.result,
            &traj,
            &last.report,
            command_line,
        )?;
        self.log.finish()
    }
}
