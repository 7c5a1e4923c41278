//! The probability of detection against maneuver size: what a sensor and this
//! tool find together (docs/measurements.md's figure, made by
//! `tests/switch_intervals.rs`).

use super::{Figure, Panel, Series, Style};

/// One size of maneuver and how often it was found.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DetectionRate {
    /// The size (the x axis's unit, e.g. a CL step in %).
    pub size: f64,
    /// Tracks in which it was found.
    pub found: usize,
    /// Tracks fitted.
    pub tracks: usize,
}

impl DetectionRate {
    /// The fraction found.
    pub fn probability(&self) -> f64 {
        self.found as f64 / self.tracks.max(1) as f64
    }

    /// Its binomial 1-sigma, sqrt(p (1 − p) / n), at least that of one track in n
    /// (so that 0 and 1 do not read as certain).
    pub fn sigma(&self) -> f64 {
        let (p, n) = (self.probability(), self.tracks.max(1) as f64);
        (p * (1.0 - p) / n).sqrt().max(1.0 / n)
    }
}

/// The figure `name`: the probability of detection against `x_label` with binomial
/// 1-sigma error bars, and a line at the false-alarm probability the tests
/// controlled, `false_alarm`.
pub fn detection_probability(
    name: &str,
    title: &str,
    x_label: &str,
    rates: &[DetectionRate],
    false_alarm: f64,
) -> Figure {
    let pts: Vec<(f64, f64)> = rates.iter().map(|r| (r.size, r.probability())).collect();
    let bars = rates
        .iter()
        .map(|r| {
            let (p, s) = (r.probability(), r.sigma());
            ((p - s).max(0.0), (p + s).min(1.0))
        })
        .collect();
    Figure {
        name: name.into(),
        title: title.into(),
        x_label: x_label.into(),
        panels: vec![Panel {
            y_label: "probability of detection".into(),
            series: vec![
                Series::line("detected", pts.clone(), 0),
                Series::markers("", pts.clone(), 0),
                Series {
                    label: "±1 sigma (binomial)".into(),
                    points: pts,
                    style: Style::ErrorBars(bars),
                    color: 0,
                },
            ],
            hlines: vec![0.0, 1.0, false_alarm],
            ..Panel::default()
        }],
    }
}
