//! Rolls that take time (docs/model.md, "A roll that takes time"): at a switch
//! where the bank changes, a real vehicle rolls at a finite rate (5–15°/s), so the
//! bank moves linearly from the old value to the new one over |Δσ|/rate, centred on
//! the switch time; CL and CD still step at the switch. A step model's switch time
//! is the roll's midpoint. Simulations fly rolls at a scenario's
//! `vehicle.roll_rate_deg_s`, the fit at the rate it estimates (docs/model.md,
//! "Rolls flown by the fit": `ModelParams::roll_s_per_rad`).

use super::Schedule;

/// One roll: the bank from `from_rad` at `start_s` to `to_rad` at `end_s`, linear
/// in time.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Roll {
    /// When it starts (s).
    pub start_s: f64,
    /// When it ends (s).
    pub end_s: f64,
    /// The bank before it (rad).
    pub from_rad: f64,
    /// The bank after it (rad).
    pub to_rad: f64,
}

impl Roll {
    /// The bank at `t_s` (rad): `from_rad` before the roll, `to_rad` after it.
    pub fn bank_at(&self, t_s: f64) -> f64 {
        if t_s <= self.start_s {
            self.from_rad
        } else if t_s >= self.end_s {
            self.to_rad
        } else {
            let f = (t_s - self.start_s) / (self.end_s - self.start_s);
            self.from_rad + f * (self.to_rad - self.from_rad)
        }
    }
}

/// The rolls of `schedule` at `rate_rad_s` (> 0): one per switch where the bank
/// changes, centred on it, with the switch's index. Whether they overlap or start
/// before the flight is the caller's to check ([`first_conflict`]).
pub fn rolls(schedule: &Schedule, rate_rad_s: f64) -> Vec<(usize, Roll)> {
    assert!(rate_rad_s > 0.0, "a roll rate is positive");
    schedule
        .switch_times_s
        .iter()
        .enumerate()
        .filter_map(|(k, &t)| {
            let (from, to) = (
                schedule.segments[k].bank_rad,
                schedule.segments[k + 1].bank_rad,
            );
            let half = 0.5 * (to - from).abs() / rate_rad_s;
            (from != to).then_some((
                k,
                Roll {
                    start_s: t - half,
                    end_s: t + half,
                    from_rad: from,
                    to_rad: to,
                },
            ))
        })
        .collect()
}

/// The first roll (its switch index) that starts before `t0_s` or before the
/// previous roll has ended, if any: such a schedule cannot be flown with rolls.
pub fn first_conflict(rolls: &[(usize, Roll)], t0_s: f64) -> Option<usize> {
    let mut last_end = t0_s;
    for &(k, r) in rolls {
        if r.start_s < last_end {
            return Some(k);
        }
        last_end = r.end_s;
    }
    None
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::Aero;

    fn schedule(banks_deg: &[f64], switches: &[f64]) -> Schedule {
        Schedule {
            segments: banks_deg
                .iter()
                .map(|b| Aero {
                    bank_rad: b.to_radians(),
                    ..Aero::unbanked(0.8, 1.3)
                })
                .collect(),
            switch_times_s: switches.to_vec(),
        }
    }

    #[test]
    fn rolls_are_centred_on_their_switches_and_linear() {
        let s = schedule(&[0.0, 30.0, 30.0, -30.0], &[500.0, 700.0, 900.0]);
        let r = rolls(&s, 10f64.to_radians());
        // No roll where the bank does not change (the CL/CD switch at 700 s).
        assert_eq!(r.iter().map(|x| x.0).collect::<Vec<_>>(), [0, 2]);
        let (a, b) = (r[0].1, r[1].1);
        assert!((a.start_s - 498.5).abs() < 1e-9 && (a.end_s - 501.5).abs() < 1e-9);
        assert!((b.start_s - 897.0).abs() < 1e-9 && (b.end_s - 903.0).abs() < 1e-9);
        assert!((a.bank_at(500.0).to_degrees() - 15.0).abs() < 1e-9);
        assert!((b.bank_at(900.0)).abs() < 1e-12);
        assert_eq!(b.bank_at(800.0), 30f64.to_radians());
        assert_eq!(b.bank_at(1000.0), -(30f64.to_radians()));
        assert_eq!(first_conflict(&r, 0.0), None);
        // Rolls that overlap, or start before the flight.
        let slow = rolls(&s, 0.1f64.to_radians());
        assert_eq!(first_conflict(&slow, 0.0), Some(2));
        assert_eq!(first_conflict(&r, 499.0), Some(0));
    }
}
