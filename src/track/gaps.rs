//! Gaps in a track: stretches without data much longer than its sampling, which
//! the fit's windows step over ([`crate::fit::detector`]) and the report names
//! when a maneuver falls in one.

/// Shortest interval between observations (s) that may count as a gap; a gap is
/// also at least ten typical intervals ([`gap_threshold_s`]).
pub const MIN_GAP_S: f64 = 30.0;

/// The median of the positive intervals between consecutive observations (s), or
/// None with fewer than two distinct times. Intervals of zero (several sites at one
/// instant) are left out: they are one epoch, not a cadence.
pub fn median_interval_s(times_s: &[f64]) -> Option<f64> {
    let mut dt: Vec<f64> = times_s
        .windows(2)
        .map(|w| w[1] - w[0])
        .filter(|&d| d > 0.0)
        .collect();
    if dt.is_empty() {
        return None;
    }
    let mid = dt.len() / 2;
    Some(*dt.select_nth_unstable_by(mid, f64::total_cmp).1)
}

/// The interval (s) past which the time between consecutive observations is a
/// gap: `max(MIN_GAP_S, 10 × the median interval)` ([`median_interval_s`]).
/// `times_s` in order.
pub fn gap_threshold_s(times_s: &[f64]) -> f64 {
    median_interval_s(times_s).map_or(MIN_GAP_S, |m| MIN_GAP_S.max(10.0 * m))
}

/// The gaps of `times_s` (in order): each as the times of the observations
/// before and after it.
pub fn gaps(times_s: &[f64]) -> Vec<(f64, f64)> {
    let threshold = gap_threshold_s(times_s);
    times_s
        .windows(2)
        .filter(|w| w[1] - w[0] > threshold)
        .map(|w| (w[0], w[1]))
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_gap_is_ten_intervals_and_at_least_thirty_seconds() {
        let mut t: Vec<f64> = (0..100).map(f64::from).collect();
        assert!(gaps(&t).is_empty());
        t.extend((0..100).map(|k| 150.0 + f64::from(k)));
        assert_eq!(gaps(&t), vec![(99.0, 150.0)]);
        // 4-s sampling: 40 s is not a gap, 41 s is.
        let t: Vec<f64> = [0.0, 4.0, 8.0, 12.0, 52.0, 56.0, 97.0].to_vec();
        assert_eq!(gap_threshold_s(&t), 40.0);
        assert_eq!(gaps(&t), vec![(56.0, 97.0)]);
        // Three sites at each instant of a 5-s cadence: the cadence is 5 s, not 0.
        let t: Vec<f64> = (0..40).map(|k| f64::from(k / 3) * 5.0).collect();
        assert_eq!(median_interval_s(&t), Some(5.0));
        assert_eq!(gap_threshold_s(&t), 50.0);
        assert_eq!(median_interval_s(&[3.0, 3.0]), None);
    }
}
