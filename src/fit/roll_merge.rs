//! A slow roll found as two steps (docs/model.md, "Rolls flown by the fit"): the
//! scan and the confirming refits test steps, and a roll that takes long (a
//! 140° reversal at 10°/s, 14 s) is fitted best by a step model with two
//! switches, one near each of its quarter points, and a short segment between
//! them at a bank halfway. Once the fit flies rolls, the pair is one roll: these
//! are the pairs to try merging, and the merged start.

use super::params::ModelParams;

/// The slowest roll rate a pair is tried at (rad/s, 2°/s): two bank changes of
/// the same sense closer in time than a roll through both at this rate would
/// take may be one roll.
pub const SLOWEST_ROLL_RAD_S: f64 = 2.0 * std::f64::consts::PI / 180.0;

/// The pairs of switches (k, k + 1) of `p` that may be one roll, by time and not
/// sharing a switch: both bank changes of the same sense and at least
/// `min_change_rad`, the segment between them shorter than the roll through both
/// would take at [`SLOWEST_ROLL_RAD_S`].
pub fn split_rolls(p: &ModelParams, min_change_rad: f64) -> Vec<usize> {
    let n = p.switches_s().len();
    let change = |k: usize| p.aero(k + 1).bank_rad - p.aero(k).bank_rad;
    let mut pairs = Vec::new();
    let mut k = 0;
    while k + 1 < n {
        let (d1, d2) = (change(k), change(k + 1));
        let between_s = p.switches_s()[k + 1] - p.switches_s()[k];
        if d1.signum() == d2.signum()
            && d1.abs().min(d2.abs()) >= min_change_rad
            && between_s <= (d1.abs() + d2.abs()) / SLOWEST_ROLL_RAD_S
        {
            pairs.push(k);
            k += 2;
        } else {
            k += 1;
        }
    }
    pairs
}

/// `p` with each pair of `pairs` (from [`split_rolls`]) made one roll: the
/// segment between them removed, the switch at the middle of the two rolls'
/// span (from the first's start to the second's end), and, if `free_rate`, the
/// roll time the median of what the merged rolls' spans imply (a known rate
/// stays).
pub fn merged(p: &ModelParams, pairs: &[usize], free_rate: bool) -> ModelParams {
    let mut q = p.clone();
    let rolls = p.rolls();
    let roll = |k: usize| rolls.iter().find(|(i, _)| *i == k).map(|(_, r)| *r);
    let mut taus = Vec::new();
    for &k in pairs.iter().rev() {
        let sw = p.switches_s();
        let (start, end) = match (roll(k), roll(k + 1)) {
            (Some(a), Some(b)) => (a.start_s, b.end_s),
            _ => (sw[k], sw[k + 1]),
        };
        let change = (p.aero(k + 2).bank_rad - p.aero(k).bank_rad).abs();
        if change > 0.0 {
            taus.push((end - start) / change);
        }
        let s = &mut q.schedule;
        s.segments.remove(k + 1);
        s.switch_times_s.remove(k + 1);
        s.switch_times_s[k] = 0.5 * (start + end);
    }
    if let (Some(_), false, true) = (q.roll_s_per_rad, taus.is_empty(), free_rate) {
        taus.sort_by(f64::total_cmp);
        q.roll_s_per_rad = Some(taus[taus.len() / 2]);
    }
    q
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Aero;

    fn banked(deg: f64) -> Aero {
        Aero {
            bank_rad: deg.to_radians(),
            ..Aero::unbanked(0.5, 0.5)
        }
    }

    /// A 140° reversal found as 70 → 5 at 497 s and 5 → −70 at 504 s is one
    /// pair; a reversal back 250 s later is not paired with it, nor two changes of
    /// opposite sense; the merged roll spans both and is centred between them.
    #[test]
    fn a_reversal_found_as_two_steps_is_merged_into_one_roll() {
        let mut p = ModelParams::new(0.0, [7.0, -0.01, 1.0, 120.0, 0.4, -2.0], banked(70.0));
        p.lateral = true;
        p.split(497.0, banked(5.0));
        p.split(504.0, banked(-70.0));
        p.split(750.0, banked(70.0));
        p.roll_s_per_rad = Some(5.0);
        let min = 1f64.to_radians();
        assert_eq!(split_rolls(&p, min), [0]);
        assert_eq!(merged(&p, &[0], false).roll_s_per_rad, Some(5.0));
        let q = merged(&p, &[0], true);
        assert_eq!(q.switches_s().len(), 2);
        assert_eq!(q.aero(1).bank_rad, (-70f64).to_radians());
        let rolls = p.rolls();
        let (start, end) = (rolls[0].1.start_s, rolls[1].1.end_s);
        assert!((q.switches_s()[0] - 0.5 * (start + end)).abs() < 1e-9);
        let tau = q.roll_s_per_rad.unwrap();
        assert!((tau - (end - start) / 140f64.to_radians()).abs() < 1e-9);
        // The merged roll spans what the two did.
        let r = q.rolls()[0].1;
        assert!((r.start_s - start).abs() < 1e-9 && (r.end_s - end).abs() < 1e-9);
        // Changes of opposite sense, or too far apart for 2°/s, are no pair.
        p.schedule.segments[1].bank_rad = 80f64.to_radians();
        assert!(split_rolls(&p, min).is_empty());
        p.schedule.segments[1].bank_rad = 5f64.to_radians();
        p.schedule.switch_times_s[1] = 497.0 + 75.0;
        assert!(split_rolls(&p, min).is_empty());
    }
}
