//! Robust data editing: observations whose residual stands out from their
//! neighbours' are taken out of the fit (their weight set to zero) and given back when
//! a later fit finds them consistent, as the iterative sigma editing of GMAT's batch
//! estimator and Orekit's outlier filter do. The test differs from theirs (a residual
//! over k times the weighted RMS) in one respect that matters here: a maneuver the
//! fit has not found yet makes the residuals of every later point grow, and a test
//! against the RMS would edit exactly the data that reveal it. The residual of a
//! point is therefore compared with the median of its neighbours' (a Hampel filter on
//! the residual series): a maneuver moves the neighbours with the point, a gross
//! error moves the point alone.

use super::evaluate::{measurement_rows, FitModel, ModelRun, Sigma, MAX_ROWS};
use crate::track::Observation;

/// Neighbours on each side whose median residual a point is compared with.
pub const HALF_WINDOW: usize = 7;

/// Edit threshold: a point goes when one of its whitened residual rows is farther
/// than this many robust standard deviations (1.4826 MAD) from its neighbours'
/// median. For Gaussian noise a row passes it with probability 2e-9, so a clean
/// 1-Hz track of 1500 points loses no point (false-edit probability ~1e-5).
pub const THRESHOLD_SIGMA: f64 = 6.0;

/// Fewest observations the filter works on (below it nothing is edited).
pub const MIN_POINTS: usize = 2 * HALF_WINDOW + 1;

/// One edited observation (the report's `edited_points[]`).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
pub struct EditedPoint {
    /// Index in the track.
    #[serde(skip)]
    pub index: usize,
    /// Its time (s).
    pub t_s: f64,
    /// Its line in the file (0 if none).
    pub line: usize,
    /// How far it stood out: the largest |residual − neighbours' median| in robust
    /// standard deviations.
    pub score: f64,
}

/// Median of a slice (reordered in place; linear-time selection).
fn median(v: &mut [f64]) -> f64 {
    let n = v.len();
    if n == 0 {
        return 0.0;
    }
    let (lower, mid, _) = v.select_nth_unstable_by(n / 2, f64::total_cmp);
    let mid = *mid;
    if n % 2 == 1 {
        mid
    } else {
        // The largest of the lower half is the other middle value.
        let below = lower.iter().copied().fold(f64::NEG_INFINITY, f64::max);
        0.5 * (below + mid)
    }
}

/// Scores every observation of `obs` under the fitted `run`: the largest, over its
/// residual rows (whitened by `base` sigmas, which are never infinite for a row that
/// is measured), of |z_i − median of z over the HALF_WINDOW neighbours each side|
/// divided by the row's robust standard deviation of that difference over the track.
///
/// Within HALF_WINDOW of either end the neighbours lie on one side only, and a
/// residual signature that bends fast there (at the end of a growing window, a
/// maneuver not found yet; at the start, a model that does not fit) would stand out
/// from their median. There a point scores only if it is isolated: its immediate
/// neighbours must score below half the threshold or a quarter of its own score, as
/// beside a gross error (which may bend the fit a little around it) and not along a
/// signature (where neighbours deviate nearly as much).
pub fn scores(model: &FitModel, run: &ModelRun, obs: &[Observation], base: &[Sigma]) -> Vec<f64> {
    let n = obs.len();
    let m = model.rows();
    if n < MIN_POINTS {
        return vec![0.0; n];
    }
    let mut z = vec![[0.0; MAX_ROWS]; n];
    let mut buf = [0.0; crate::model::state::CORE_DIM];
    let mut hint = 0;
    for (i, o) in obs.iter().enumerate() {
        run.eval_state(o.t_s, &mut hint, &mut buf);
        let rows = measurement_rows(o, &buf, model.propagator.earth.radius_km);
        for a in 0..m {
            z[i][a] = if base[i][a].is_finite() {
                rows.res[a] / base[i][a]
            } else {
                f64::NAN
            };
        }
    }
    let mut d = vec![[f64::NAN; MAX_ROWS]; n];
    let mut window = Vec::with_capacity(2 * HALF_WINDOW);
    for i in 0..n {
        // Near an end the window shifts inward, keeping 2 HALF_WINDOW neighbours.
        let lo = i.saturating_sub(HALF_WINDOW).min(n - 1 - 2 * HALF_WINDOW);
        let hi = lo + 2 * HALF_WINDOW;
        for a in 0..m {
            if z[i][a].is_nan() {
                continue;
            }
            window.clear();
            window.extend(
                (lo..=hi)
                    .filter(|&j| j != i)
                    .map(|j| z[j][a])
                    .filter(|x| !x.is_nan()),
            );
            if window.len() >= HALF_WINDOW {
                d[i][a] = z[i][a] - median(&mut window);
            }
        }
    }
    let mut score = vec![0.0_f64; n];
    for a in 0..m {
        let mut col: Vec<f64> = d.iter().map(|r| r[a]).filter(|x| !x.is_nan()).collect();
        if col.len() < MIN_POINTS {
            continue;
        }
        let med = median(&mut col);
        let mut dev: Vec<f64> = col.iter().map(|x| (x - med).abs()).collect();
        let s = 1.4826 * median(&mut dev);
        if s.is_nan() || s <= 0.0 {
            continue;
        }
        for i in 0..n {
            if !d[i][a].is_nan() {
                score[i] = score[i].max((d[i][a] - med).abs() / s);
            }
        }
    }
    let raw = score.clone();
    let isolated = |i: usize| {
        let left = i.checked_sub(1).map_or(0.0, |j| raw[j]);
        let right = raw.get(i + 1).copied().unwrap_or(0.0);
        left.max(right) < (0.5 * THRESHOLD_SIGMA).max(0.25 * raw[i])
    };
    for i in (0..HALF_WINDOW).chain(n - HALF_WINDOW..n) {
        if !isolated(i) {
            score[i] = 0.0;
        }
    }
    score
}

/// Re-decides which observations are edited out (`edited[i]`) from `scores`, and
/// returns how many changed.
pub fn update(scores: &[f64], edited: &mut [bool]) -> usize {
    let mut changed = 0;
    for (e, &s) in edited.iter_mut().zip(scores) {
        let out = s > THRESHOLD_SIGMA;
        if out != *e {
            *e = out;
            changed += 1;
        }
    }
    changed
}

/// The weights in force: `base`, with every row of an edited observation removed.
pub fn effective_sigma(base: &[Sigma], edited: &[bool]) -> Vec<Sigma> {
    base.iter()
        .zip(edited)
        .map(|(s, &e)| if e { [f64::INFINITY; MAX_ROWS] } else { *s })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn median_of_odd_and_even() {
        assert_eq!(median(&mut [3.0, 1.0, 2.0]), 2.0);
        assert_eq!(median(&mut [4.0, 1.0, 2.0, 3.0]), 2.5);
    }

    #[test]
    fn update_edits_and_restores() {
        let mut e = vec![false, true, false];
        assert_eq!(update(&[0.5, 1.0, 50.0], &mut e), 2);
        assert_eq!(e, vec![false, false, true]);
        assert_eq!(update(&[0.5, 1.0, 50.0], &mut e), 0);
    }
}
