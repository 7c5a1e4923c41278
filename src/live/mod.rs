//! Following a track as it arrives (`reentry-fit watch`): a look at the points so
//! far every `update_every_s` of data, the maneuvers each look declares compared
//! with those standing, and an alert when one is declared, withdrawn or moved.
//!
//! **The false-alarm probability over every look** (docs/live.md). Testing again
//! at each new point multiplies the chances of a false alarm. The probability `P`
//! (`--false-alarm`) is spent over the track's data time `s` (from its first
//! point) by the spending function `F(s) = s / (s + τ)`, τ =
//! [`SPENDING_SCALE_S`]: the look at span `s_k` runs its detector at
//! `alpha_k = P · (F(s_k) − F(s_{k−1}))` ([`look_false_alarm`]). The increments sum
//! to `P · F(s_last) < P` whatever the looks' times, so by the union bound the
//! probability that any look declares a maneuver on a quiet track is below `P`;
//! the bound is conservative because the looks share their data. Spent by data
//! time, not by look, the alpha of a minute of data is the same however often it
//! is looked at: looking more often costs no latency. The final report is the
//! batch fit of the whole track at `P` itself, what `reentry-fit fit` gives.
//!
//! A look is [`crate::analysis::Analysis::run_track`] on the points so far: the
//! same fit as the batch one, from scratch, so that each update is what the batch
//! fit would say of the track cut there.

pub mod feed;
pub mod log;

use std::time::Instant;

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

use crate::analysis::{Analysis, Outcome};
use crate::error::Error;
use crate::fit::impact::ImpactPrediction;
use crate::fit::report::{FitReport, ManeuverReport, StateReport};
use crate::track::Track;

/// How to follow a track.
#[derive(Clone, Debug)]
pub struct LiveOptions {
    /// Data time between looks (s): a look when the last point is at least this
    /// much after the last look's (`--update-every`).
    pub update_every_s: f64,
    /// Points before the first look (`--min-points`).
    pub min_points: usize,
}

impl Default for LiveOptions {
    fn default() -> Self {
        LiveOptions {
            update_every_s: 10.0,
            min_points: 30,
        }
    }
}

impl LiveOptions {
    /// Checks the options alone.
    pub fn validate(&self) -> Result<(), Error> {
        if !(self.update_every_s.is_finite() && self.update_every_s >= 0.0) {
            return Err(Error::Usage(format!(
                "--update-every {}: give a number of seconds, 0 or more",
                self.update_every_s
            )));
        }
        if self.min_points < 10 {
            return Err(Error::Usage(format!(
                "--min-points {}: a look needs at least 10 points",
                self.min_points
            )));
        }
        Ok(())
    }
}

/// The data time τ over which half of the false-alarm probability is spent (s):
/// `F(s) = s / (s + τ)`. 600 s, a third of a re-entry from 120 km: a look at the
/// first 30 s gets 5 % of `P`, the first 10 minutes half of it, and a look every
/// 5 s at 20 minutes `P` · 9e-4.
pub const SPENDING_SCALE_S: f64 = 600.0;

/// The share of the false-alarm probability spent by data span `span_s`:
/// `F(s) = s / (s + τ)`, from 0 to 1.
pub fn spent(span_s: f64) -> f64 {
    let s = span_s.max(0.0);
    s / (s + SPENDING_SCALE_S)
}

/// The false-alarm probability of a look at data span `span_s` when the last
/// look was at `previous_s` (0 before the first): `total · (F(span) − F(previous))`.
pub fn look_false_alarm(total: f64, previous_s: f64, span_s: f64) -> f64 {
    total * (spent(span_s) - spent(previous_s)).max(0.0)
}

/// Converged looks in a row that must miss a standing maneuver to withdraw it.
pub const WITHDRAWN_AFTER_LOOKS: usize = 2;

/// One line of `watch`'s output (JSON, `kind` naming it).
#[derive(Clone, Debug, Serialize)]
#[serde(tag = "kind", rename_all = "snake_case")]
pub enum Message {
    /// A look's outcome.
    Update(Box<Update>),
    /// A maneuver declared, withdrawn or moved.
    Alert(Box<Alert>),
    /// The batch fit of the whole track, at the end.
    Final(Box<Final>),
}

/// What a look found.
#[derive(Clone, Debug, Serialize)]
pub struct Update {
    /// Time of the last point used (s).
    pub data_time_s: f64,
    /// Points used.
    pub points: usize,
    /// The look's number, from 1.
    pub look: usize,
    /// The false-alarm probability this look's detector ran at.
    pub look_false_alarm: f64,
    /// Wall time of the look (s).
    pub compute_s: f64,
    /// Whether the look's fit converged (an alert is never withdrawn by a look
    /// that did not).
    pub converged: bool,
    /// χ²/dof of the look's fit.
    pub chi2_reduced: Option<f64>,
    /// The fitted state at the last point, with its 1-sigma.
    pub state: Option<StateReport>,
    /// The maneuvers this look declares.
    pub maneuvers: Vec<ManeuverReport>,
    /// The look's strongest candidate not declared (its final scan): what may be
    /// declared at the next looks.
    pub best_candidate: Option<crate::fit::scan::ScanResult>,
    /// The impact prediction, when asked (`--predict-impact`).
    pub impact: Option<ImpactPrediction>,
    /// Why the impact could not be predicted.
    pub impact_error: Option<String>,
    /// Why the look could not be made (too few points for the model, a fit that
    /// failed): the look is skipped, nothing standing changes.
    pub error: Option<String>,
}

/// What changed in the standing maneuvers.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum AlertEvent {
    /// A maneuver not standing before.
    Declared,
    /// A standing maneuver that [`WITHDRAWN_AFTER_LOOKS`] converged looks in a row
    /// did not declare (nor had as their best candidate at the total false-alarm
    /// probability).
    Withdrawn,
    /// A standing maneuver found elsewhere (its time moved by more than three
    /// sigmas and a second) or with its L/D change of the other sign.
    Changed,
}

/// An alert (also a message of the live log, `/live/alert`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct Alert {
    /// What happened.
    pub event: AlertEvent,
    /// Time of the last point of the look that raised it (s).
    pub data_time_s: f64,
    /// Wall time of that look (s).
    pub compute_s: f64,
    /// The look's number.
    pub look: usize,
    /// Data time since the maneuver (s): `data_time_s - maneuver.t_s`.
    pub latency_s: f64,
    /// The maneuver as this look has it (as it stood, when withdrawn).
    pub maneuver: ManeuverReport,
    /// As it stood before, when changed.
    pub previous: Option<ManeuverReport>,
}

/// The end of a run.
#[derive(Clone, Debug, Serialize)]
pub struct Final {
    /// Time of the last point (s).
    pub data_time_s: f64,
    /// Points.
    pub points: usize,
    /// Looks made.
    pub looks: usize,
    /// Wall time of the batch fit (s).
    pub compute_s: f64,
    /// The exit code `reentry-fit fit` would give (0, or 3 not converged).
    pub exit_code: i32,
    /// The report `reentry-fit fit` gives of the whole track.
    pub report: Box<FitReport>,
}

/// The state of a watch: the analysis every look runs, the looks made, the
/// maneuvers standing.
#[derive(Debug)]
pub struct Watch {
    analysis: Analysis,
    options: LiveOptions,
    looks: usize,
    last_look_s: Option<f64>,
    /// The maneuvers standing, each with the looks in a row that did not hold it.
    standing: Vec<(ManeuverReport, usize)>,
}

impl Watch {
    /// A watch running `analysis` at each look (its `fit.false_alarm` spent over
    /// the looks).
    pub fn new(analysis: Analysis, options: LiveOptions) -> Result<Watch, Error> {
        analysis.validate()?;
        options.validate()?;
        Ok(Watch {
            analysis,
            options,
            looks: 0,
            last_look_s: None,
            standing: Vec::new(),
        })
    }

    /// The looks made so far.
    pub fn looks(&self) -> usize {
        self.looks
    }

    /// The maneuvers standing: declared, and not withdrawn since.
    pub fn standing(&self) -> Vec<&ManeuverReport> {
        self.standing.iter().map(|(m, _)| m).collect()
    }

    /// Whether a look is due with the first `n` points of `track`.
    pub fn due(&self, track: &Track, n: usize) -> bool {
        if n < self.options.min_points || n > track.points.len() {
            return false;
        }
        let t = track.points[n - 1].t_s;
        self.last_look_s
            .is_none_or(|last| t > last && t - last >= self.options.update_every_s)
    }

    /// A look at the first `n` points of `track`: the update, and the alerts it
    /// raises.
    pub fn look(&mut self, track: &Track, n: usize) -> Vec<Message> {
        let start = Instant::now();
        self.looks += 1;
        let prefix = track.first(n);
        let data_time_s = prefix.points.last().map_or(f64::NAN, |p| p.t_s);
        let t0 = prefix.points.first().map_or(f64::NAN, |p| p.t_s);
        let previous_s = self.last_look_s.map_or(0.0, |t| t - t0);
        self.last_look_s = Some(data_time_s);
        let mut analysis = self.analysis.clone();
        analysis.fit.false_alarm =
            look_false_alarm(self.analysis.fit.false_alarm, previous_s, data_time_s - t0);
        let mut update = Update {
            data_time_s,
            points: n,
            look: self.looks,
            look_false_alarm: analysis.fit.false_alarm,
            compute_s: 0.0,
            converged: false,
            chi2_reduced: None,
            state: None,
            maneuvers: Vec::new(),
            best_candidate: None,
            impact: None,
            impact_error: None,
            error: None,
        };
        match analysis.run_track(prefix, None) {
            Ok(o) => {
                update.converged = o.report.converged;
                update.chi2_reduced = Some(o.report.fit.chi2_reduced);
                update.state = StateReport::at(&o.result, data_time_s);
                update.maneuvers = o.report.maneuvers.clone();
                update.best_candidate = o.report.detection.final_scan;
                update.impact = o.report.impact.clone();
                update.impact_error = o.report.impact_error.clone();
            }
            Err(e) => update.error = Some(e.to_string()),
        }
        update.compute_s = start.elapsed().as_secs_f64();
        let alerts = if update.converged {
            self.compare(&update)
        } else {
            Vec::new()
        };
        let mut out = vec![Message::Update(Box::new(update))];
        out.extend(alerts.into_iter().map(|a| Message::Alert(Box::new(a))));
        out
    }

    /// The alerts of a converged look against the maneuvers standing; the look's
    /// maneuvers stand after it.
    fn compare(&mut self, u: &Update) -> Vec<Alert> {
        let alert = |event, maneuver: &ManeuverReport, previous: Option<&ManeuverReport>| Alert {
            event,
            data_time_s: u.data_time_s,
            compute_s: u.compute_s,
            look: u.look,
            latency_s: u.data_time_s - maneuver.t_s,
            maneuver: maneuver.clone(),
            previous: previous.cloned(),
        };
        let mut alerts = Vec::new();
        let mut matched = vec![false; self.standing.len()];
        for m in &u.maneuvers {
            let nearest = (0..self.standing.len())
                .filter(|&i| !matched[i])
                .min_by(|&a, &b| {
                    (self.standing[a].0.t_s - m.t_s)
                        .abs()
                        .total_cmp(&(self.standing[b].0.t_s - m.t_s).abs())
                })
                .filter(|&i| same_maneuver(&self.standing[i].0, m));
            match nearest {
                Some(i) => {
                    matched[i] = true;
                    if moved(&self.standing[i].0, m) {
                        alerts.push(alert(AlertEvent::Changed, m, Some(&self.standing[i].0)));
                    }
                }
                None => alerts.push(alert(AlertEvent::Declared, m, None)),
            }
        }
        // A standing maneuver the look did not declare stays while the look's best
        // candidate is it at the total false-alarm probability (a look's own level
        // is stricter), and is withdrawn by the second look in a row without it
        // (one look may explain a step by a drift the next one does not keep):
        // without this, one maneuver would be withdrawn and declared again.
        let total = self.analysis.fit.false_alarm;
        let mut standing: Vec<(ManeuverReport, usize)> =
            u.maneuvers.iter().map(|m| (m.clone(), 0)).collect();
        for (i, (s, misses)) in self.standing.iter().enumerate() {
            if matched[i] {
                continue;
            }
            let held = u
                .best_candidate
                .is_some_and(|c| c.p_family < total && near(s, c.t_s, 0.0));
            if held {
                standing.push((s.clone(), 0));
            } else if *misses + 1 < WITHDRAWN_AFTER_LOOKS {
                standing.push((s.clone(), misses + 1));
            } else {
                alerts.push(alert(AlertEvent::Withdrawn, s, None));
            }
        }
        standing.sort_by(|a, b| a.0.t_s.total_cmp(&b.0.t_s));
        alerts.sort_by(|a, b| a.maneuver.t_s.total_cmp(&b.maneuver.t_s));
        self.standing = standing;
        alerts
    }

    /// The batch fit of the first `n` points (the whole track at the end of a
    /// stream), with the analysis as given: what `reentry-fit fit` reports.
    pub fn finish(&self, track: &Track, n: usize) -> Result<(Final, Outcome), Error> {
        let start = Instant::now();
        let prefix = track.first(n);
        let data_time_s = prefix.points.last().map_or(f64::NAN, |p| p.t_s);
        let o = self.analysis.run_track(prefix, None)?;
        let last = Final {
            data_time_s,
            points: n,
            looks: self.looks,
            compute_s: start.elapsed().as_secs_f64(),
            exit_code: o.exit_code(),
            report: Box::new(o.report.clone()),
        };
        Ok((last, o))
    }
}

/// Whether two looks' maneuvers are the same one: within four combined sigmas, or
/// 30 s (a switch time poorly determined on little data moves far).
fn same_maneuver(a: &ManeuverReport, b: &ManeuverReport) -> bool {
    let sigma_b = if b.sigma_s.is_finite() {
        b.sigma_s
    } else {
        0.0
    };
    near(a, b.t_s, sigma_b)
}

/// Whether time `t_s` (of sigma `sigma_s`) is within four combined sigmas, or
/// 30 s, of maneuver `m`.
fn near(m: &ManeuverReport, t_s: f64, sigma_s: f64) -> bool {
    let own = if m.sigma_s.is_finite() {
        m.sigma_s
    } else {
        0.0
    };
    (m.t_s - t_s).abs() <= 30.0_f64.max(4.0 * own.hypot(sigma_s))
}

/// Whether a maneuver matched across looks moved materially: its time by more
/// than three combined sigmas and a second, or its L/D change to the other sign.
fn moved(before: &ManeuverReport, now: &ManeuverReport) -> bool {
    let dt = (before.t_s - now.t_s).abs();
    let shifted = dt > 1.0 && dt > 3.0 * combined_sigma_s(before, now);
    let flipped = before.lift_to_drag_change_rel.signum() != now.lift_to_drag_change_rel.signum()
        && before.lift_to_drag_change_rel != 0.0
        && now.lift_to_drag_change_rel != 0.0;
    shifted || flipped
}

/// √(σa² + σb²) of two switch times, 0 where a sigma is not finite.
fn combined_sigma_s(a: &ManeuverReport, b: &ManeuverReport) -> f64 {
    let s = |m: &ManeuverReport| {
        if m.sigma_s.is_finite() {
            m.sigma_s
        } else {
            0.0
        }
    };
    s(a).hypot(s(b))
}

/// Follows `feed` with `watch` to the end of the stream: each look's update and
/// alerts given to `emit` as they come (and to `log`, with the points as they
/// arrive), then the final batch fit (also returned, with its outcome, which the
/// caller logs: [`log::LiveLog::finish`]).
pub fn follow(
    watch: &mut Watch,
    feed: &mut feed::Feed,
    mut log: Option<&mut log::LiveLog>,
    mut emit: impl FnMut(&Message) -> Result<(), Error>,
) -> Result<(Final, Outcome), Error> {
    while let Some(n) = feed.wait()? {
        let Some(track) = feed.track() else { continue };
        if let Some(l) = log.as_deref_mut() {
            l.points(track, n)?;
        }
        if watch.due(track, n) {
            for m in watch.look(track, n) {
                if let Some(l) = log.as_deref_mut() {
                    l.message(&m)?;
                }
                emit(&m)?;
            }
        }
    }
    let n = feed.arrived();
    let track = feed
        .track()
        .filter(|_| n > 0)
        .ok_or_else(|| Error::Usage("the stream ended before its first point".into()))?;
    let (last, outcome) = watch.finish(track, n)?;
    emit(&Message::Final(Box::new(last.clone())))?;
    Ok((last, outcome))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_looks_spend_no_more_than_the_total() {
        let total = 1e-3;
        for step in [1.0, 5.0, 37.0] {
            let mut spent_total = 0.0;
            let mut previous = 0.0;
            for k in 1..=200_000 {
                let s = k as f64 * step;
                spent_total += look_false_alarm(total, previous, s);
                previous = s;
            }
            assert!(spent_total < total, "{step}: {spent_total}");
            assert!(spent_total > 0.99 * total, "{step}: {spent_total}");
        }
        // Half at τ, and the same alpha for a minute of data looked at once or twelve times.
        assert!((spent(SPENDING_SCALE_S) - 0.5).abs() < 1e-15);
        let once = look_false_alarm(total, 600.0, 660.0);
        let often: f64 = (0..12)
            .map(|i| look_false_alarm(total, 600.0 + 5.0 * i as f64, 605.0 + 5.0 * i as f64))
            .sum();
        assert!((once - often).abs() < 1e-15 * total, "{once} {often}");
    }
}
