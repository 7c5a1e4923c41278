//! Profile-likelihood intervals of the switch times (docs/model.md, "Switch-time
//! intervals").
//!
//! The profile of switch k is P(τ) = [min χ²(switch k held at τ, every other
//! driver free) − χ²_min] / s², s² the reduced χ² the covariance is scaled by. Its
//! 95 % interval is where P ≤ 3.84 and its 68 % interval where P ≤ 1 (Wilks, one
//! parameter). The curvature at the minimum gives the Gaussian approximation
//! P ≈ ((τ − t̂)/σ)², honest for a strong maneuver; near the detection limit the
//! likelihood is flat and skewed in τ, and only the profile says how far the truth
//! may be.
//!
//! Each side is found in three steps:
//!
//! 1. A **shape** S(τ), zero at t̂: for a weak switch (its curvature interval wider
//!    than a few samples) the linearized scan of the fit without the switch,
//!    S(τ) = [max Δχ² − Δχ²(τ)] / s² (`scan::segment_curve`, the GLR scan's linear
//!    algebra: the switch's profile, linearized about the fit without it); for a
//!    strong one the curvature's quadratic.
//! 2. **Real refits** held at a trial end τᵢ give the true P(τᵢ). The shape is
//!    rescaled to agree there, P ≈ c S with c = P(τᵢ)/S(τᵢ), and the next trial end
//!    solves c S(τ) = 3.84; once the level is bracketed, the next trial interpolates
//!    √P, which is linear in τ for a quadratic profile. At most
//!    [`MAX_REFITS_PER_SIDE`] refits; the end is accepted when √P is within
//!    [`SQRT_TOL`] of √3.84.
//! 3. The interval stops at the **bound** of the side (the neighbouring switch or
//!    the track's end, less the least spacing of switches) when the refit there is
//!    still below the level, and says so.
//!
//! The 68 % end is where the rescaled shape of its side reaches 1: confirmed by the
//! refits in scale, not by one of its own.

use schemars::JsonSchema;
use serde::{Deserialize, Serialize};

/// Most refits held at a trial end on each side of a switch.
pub const MAX_REFITS_PER_SIDE: usize = 4;
/// An end is accepted when √P there is within this fraction of √level.
pub const SQRT_TOL: f64 = 0.05;
/// The profile's rise at the 95 % ends: the 0.95 quantile of χ²(1).
pub const LEVEL_95: f64 = 3.841_458_820_694_124;
/// At the 68.27 % ends: χ²(1)'s one-sigma level.
pub const LEVEL_68: f64 = 1.0;
/// A profile half-width that differs from the curvature's by more than this
/// fraction is reported as a disagreement (a note, and the impact's sampling).
pub const DISAGREEMENT: f64 = 0.3;

/// What ends one side of a switch time's interval.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum IntervalEnd {
    /// The profile reached the level.
    Profile,
    /// The previous switch (less the least spacing of switches).
    PreviousSwitch,
    /// The next switch (less the least spacing).
    NextSwitch,
    /// The track's first observation (plus the least spacing).
    TrackStart,
    /// The track's last observation (less the least spacing).
    TrackEnd,
}

impl IntervalEnd {
    /// In words, for notes and the summary.
    pub fn as_str(self) -> &'static str {
        match self {
            IntervalEnd::Profile => "the profile",
            IntervalEnd::PreviousSwitch => "the previous switch",
            IntervalEnd::NextSwitch => "the next switch",
            IntervalEnd::TrackStart => "the track's start",
            IntervalEnd::TrackEnd => "the track's end",
        }
    }
}

/// Where the shape of a profile came from.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize, JsonSchema)]
#[serde(rename_all = "snake_case")]
pub enum ShapeSource {
    /// The linearized scan of the fit without the switch.
    Scan,
    /// The curvature's quadratic.
    Curvature,
}

/// The profile-likelihood interval of a function of the drivers other than a switch
/// time (an L/D or ballistic-coefficient change): its 95 % interval over the switch
/// time's 95 % interval, against the curvature's.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct ChangeInterval {
    /// The 95 % interval: the change's value at each refit across the switch time's
    /// 95 % interval, widened by 1.96 of its sigma with the switch time held.
    #[serde(deserialize_with = "crate::messages::pair_or_null")]
    #[schemars(with = "[Option<f64>; 2]")]
    pub interval_95: [f64; 2],
    /// Its half-width over the curvature's 1.96 sigma.
    #[serde(deserialize_with = "crate::messages::number_or_null")]
    #[schemars(with = "crate::messages::Nullable<f64>")]
    pub width_over_curvature: f64,
}

impl ChangeInterval {
    /// The interval of a change whose value is `at_best` at the best switch time
    /// and `at_ends` at the refits held at the switch time's 95 % ends, with
    /// curvature sigma `sigma` and correlation `rho` with the switch time: on each
    /// side, the farthest value's offset and 1.96 sigma with the switch time held,
    /// in quadrature (for a Gaussian likelihood, exactly the curvature's ±1.96
    /// sigma: the ends move the change by ±1.96 |rho| sigma).
    pub fn new(at_best: f64, at_ends: &[f64], sigma: f64, rho: f64) -> Self {
        let held = 1.96 * sigma * (1.0 - rho * rho).max(0.0).sqrt();
        let below = at_ends.iter().map(|v| at_best - v).fold(0.0_f64, f64::max);
        let above = at_ends.iter().map(|v| v - at_best).fold(0.0_f64, f64::max);
        let (lo, hi) = (at_best - held.hypot(below), at_best + held.hypot(above));
        ChangeInterval {
            interval_95: [lo, hi],
            width_over_curvature: 0.5 * (hi - lo) / (1.96 * sigma),
        }
    }

    /// Whether it differs from the curvature's by more than [`DISAGREEMENT`].
    pub fn disagrees(&self) -> bool {
        (self.width_over_curvature - 1.0).abs() > DISAGREEMENT
    }
}

/// The profile-likelihood intervals of one switch time (the report's
/// `maneuvers[].profile`, with `interval_95_s` and `interval_68_s` beside it).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize, JsonSchema)]
pub struct SwitchProfile {
    /// The best switch time t̂ (s).
    pub t_s: f64,
    /// Where the profile rises by 3.84 (s), below and above t̂.
    pub interval_95_s: [f64; 2],
    /// Where it rises by 1 (s).
    pub interval_68_s: [f64; 2],
    /// What ends the 95 % interval below and above.
    pub limited_by: [IntervalEnd; 2],
    /// The profile's rise (Δχ² / s²) of the held refit at each 95 % end: 3.84
    /// within the tolerance where the profile ends it, less where a bound does.
    #[serde(deserialize_with = "crate::messages::pair_or_null")]
    #[schemars(with = "[Option<f64>; 2]")]
    pub rise_at_ends: [f64; 2],
    /// The curvature's 1-sigma (s), the report's `sigma_s`.
    #[serde(deserialize_with = "crate::messages::number_or_null")]
    #[schemars(with = "crate::messages::Nullable<f64>")]
    pub curvature_sigma_s: f64,
    /// Each half-width of the 95 % interval over the curvature's 1.96 sigma.
    #[serde(deserialize_with = "crate::messages::pair_or_null")]
    #[schemars(with = "[Option<f64>; 2]")]
    pub width_over_curvature: [f64; 2],
    /// Where the shape the refits rescaled came from.
    pub shape: ShapeSource,
    /// Refits made, both sides together.
    pub refits: usize,
    /// The L/D change across the switch over the switch time's interval.
    #[serde(deserialize_with = "crate::messages::present")]
    #[schemars(with = "crate::messages::Nullable<ChangeInterval>")]
    pub lift_to_drag_change: Option<ChangeInterval>,
    /// The ballistic-coefficient change (kg/m²).
    #[serde(deserialize_with = "crate::messages::present")]
    #[schemars(with = "crate::messages::Nullable<ChangeInterval>")]
    pub ballistic_coefficient_change_kg_m2: Option<ChangeInterval>,
}

impl SwitchProfile {
    /// Whether the profile's interval differs from the curvature's by more than
    /// [`DISAGREEMENT`] on either side.
    pub fn disagrees(&self) -> bool {
        self.width_over_curvature
            .iter()
            .any(|w| (w - 1.0).abs() > DISAGREEMENT)
    }

    /// The standard deviations (s) below and above t̂ of the split normal whose
    /// 95 % interval is the profile's: what the impact prediction samples.
    pub fn split_sigmas_s(&self) -> [f64; 2] {
        [
            (self.t_s - self.interval_95_s[0]) / 1.96,
            (self.interval_95_s[1] - self.t_s) / 1.96,
        ]
    }
}

/// The shape S(τ) of a profile, zero at t̂ and growing away from it.
#[derive(Clone, Debug)]
pub enum Shape {
    /// ((τ − t̂)/σ)².
    Quadratic { t_hat: f64, sigma: f64 },
    /// Piecewise linear through (τ, S) in time order.
    Table(Vec<(f64, f64)>),
}

impl Shape {
    /// The shape of the linearized scan `curve` (τ, Δχ²) of the fit without the
    /// switch: [Δχ²(t̂) − Δχ²(τ)] / `s2`, its value at the refit's minimum t̂ (not
    /// the linearization's maximum, which may lie elsewhere on a flat likelihood)
    /// the zero, made non-negative. It may dip again away from t̂ (a flat,
    /// many-moded likelihood near the detection limit): the interval is the hull of
    /// the set below the level (`crossing`). None when the curve has fewer than three
    /// points or none on one side of t̂.
    pub fn from_scan(curve: &[(f64, f64)], t_hat: f64, s2: f64) -> Option<Shape> {
        if curve.len() < 3 || curve[0].0 >= t_hat || curve[curve.len() - 1].0 <= t_hat {
            return None;
        }
        let i = curve.partition_point(|p| p.0 < t_hat);
        let (a, b) = (curve[i - 1], curve[i]);
        let at_hat = a.1 + (b.1 - a.1) * (t_hat - a.0) / (b.0 - a.0);
        let mut pts: Vec<(f64, f64)> = curve
            .iter()
            .map(|&(t, d)| (t, ((at_hat - d) / s2).max(0.0)))
            .collect();
        pts.insert(i, (t_hat, 0.0));
        Some(Shape::Table(pts))
    }

    /// S(τ) (the table held constant beyond its ends).
    pub fn value(&self, tau: f64) -> f64 {
        match self {
            Shape::Quadratic { t_hat, sigma } => ((tau - t_hat) / sigma).powi(2),
            Shape::Table(pts) => {
                let i = pts.partition_point(|p| p.0 < tau);
                if i == 0 {
                    return pts[0].1;
                }
                if i == pts.len() {
                    return pts[i - 1].1;
                }
                let (a, b) = (pts[i - 1], pts[i]);
                a.1 + (b.1 - a.1) * (tau - a.0) / (b.0 - a.0)
            }
        }
    }

    /// The outermost τ from `t_hat` toward `bound` where S rises through `level`
    /// (beyond it S stays at or above the level up to the bound), or None if S is
    /// below the level at the bound. For a shape with several dips below the level
    /// this is the end of the hull of the set {S < level}: an interval that leaves
    /// out a second minimum of the likelihood would leave out the truth as often.
    pub fn crossing(&self, t_hat: f64, bound: f64, level: f64) -> Option<f64> {
        let dir = (bound - t_hat).signum();
        match self {
            Shape::Quadratic { sigma, .. } => {
                let t = t_hat + dir * sigma * level.max(0.0).sqrt();
                ((t - t_hat) * dir >= 0.0 && (bound - t) * dir >= 0.0).then_some(t)
            }
            Shape::Table(pts) => {
                let beyond = |t: f64| (t - bound) * dir > 0.0;
                let walk: Vec<(f64, f64)> = if dir > 0.0 {
                    pts.iter().copied().filter(|p| p.0 > t_hat).collect()
                } else {
                    pts.iter().rev().copied().filter(|p| p.0 < t_hat).collect()
                };
                let mut prev = (t_hat, 0.0);
                let mut last_up: Option<f64> = None;
                for (t, s) in walk {
                    // The last piece ends at the bound.
                    let (t, s, done) = if beyond(t) {
                        let sb = prev.1 + (s - prev.1) * (bound - prev.0) / (t - prev.0);
                        (bound, sb, true)
                    } else {
                        (t, s, false)
                    };
                    if prev.1 < level && s >= level {
                        last_up = Some(prev.0 + (level - prev.1) / (s - prev.1) * (t - prev.0));
                    } else if s < level {
                        last_up = None;
                    }
                    prev = (t, s);
                    if done {
                        break;
                    }
                }
                last_up
            }
        }
    }
}

/// One side of an interval, as found by [`search_side`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Side {
    /// The 95 % end (s).
    pub end_95_s: f64,
    /// The 68 % end (s).
    pub end_68_s: f64,
    /// Whether the bound, not the profile, ends it.
    pub at_bound: bool,
    /// The profile's rise of the refit at the 95 % end.
    pub rise: f64,
    /// Refits made.
    pub refits: usize,
}

/// Finds one side of a switch time's intervals: from `t_hat` toward `bound`, the
/// first τ where the profile `real(τ)` (a refit held at τ; its rise Δχ²/s²) reaches
/// [`LEVEL_95`], guided by `shape` (module docs). `real` may fail (the work limit,
/// a flight that cannot be integrated): the error is returned.
pub fn search_side<E>(
    shape: &Shape,
    t_hat: f64,
    bound: f64,
    mut real: impl FnMut(f64) -> Result<f64, E>,
) -> Result<Side, E> {
    if bound == t_hat || bound.is_nan() {
        // No room on this side (the switch at its bound): the interval ends here.
        return Ok(Side {
            end_95_s: t_hat,
            end_68_s: t_hat,
            at_bound: true,
            rise: 0.0,
            refits: 0,
        });
    }
    let dist = |t: f64| (t - t_hat).abs();
    let mut scale = 1.0;
    // Every refit (τ, P), the farthest below the level and the nearest above it.
    let mut points: Vec<(f64, f64)> = Vec::new();
    let mut below = (t_hat, 0.0_f64);
    let mut above: Option<(f64, f64)> = None;
    let accept = |p: f64| (p.sqrt() - LEVEL_95.sqrt()).abs() <= SQRT_TOL * LEVEL_95.sqrt();
    let mut end: Option<(f64, f64, bool)> = None;
    while points.len() < MAX_REFITS_PER_SIDE {
        let (mut tau, mut at_bound) = match shape.crossing(t_hat, bound, LEVEL_95 / scale) {
            Some(t) => (t, false),
            None => (bound, true),
        };
        if let Some(a) = above {
            // Bracketed: a proposal outside the bracket is replaced by the
            // interpolation of √P, linear in τ for a quadratic profile.
            if !(dist(tau) > dist(below.0) && dist(tau) < dist(a.0)) {
                tau = interpolate_sqrt(below, a, LEVEL_95);
                at_bound = false;
            }
        }
        let p = real(tau)?.max(0.0);
        points.push((tau, p));
        if accept(p) || (at_bound && p < LEVEL_95) {
            end = Some((tau, p, at_bound && p < LEVEL_95));
            break;
        }
        if p < LEVEL_95 {
            if dist(tau) > dist(below.0) {
                below = (tau, p);
            }
        } else if above.is_none_or(|a| dist(tau) < dist(a.0)) {
            above = Some((tau, p));
        }
        let s = shape.value(tau);
        if s > 0.0 {
            // A flat refit (P near zero) moves the next trial far out, not to
            // infinity.
            scale = p.max(0.05 * LEVEL_95) / s;
        }
    }
    // Out of refits: the bracket's interpolation, else the farthest point below.
    let (end_95_s, rise, at_bound) = end.unwrap_or_else(|| match above {
        Some(a) => (interpolate_sqrt(below, a, LEVEL_95), LEVEL_95, false),
        None => (below.0, below.1, false),
    });
    Ok(Side {
        end_95_s,
        end_68_s: end_68(shape, t_hat, end_95_s, &points),
        at_bound,
        rise,
        refits: points.len(),
    })
}

/// The 68 % end of a side whose refits are `points` and whose 95 % end is
/// `end_95_s`: where the shape, rescaled to the nearest refit at or above
/// [`LEVEL_68`], reaches it; the 95 % end when no refit reaches the level.
fn end_68(shape: &Shape, t_hat: f64, end_95_s: f64, points: &[(f64, f64)]) -> f64 {
    let dist = |t: f64| (t - t_hat).abs();
    let Some(&(ta, pa)) = points
        .iter()
        .filter(|p| p.1 >= LEVEL_68)
        .min_by(|a, b| dist(a.0).total_cmp(&dist(b.0)))
    else {
        return end_95_s;
    };
    let limit = if dist(ta) < dist(end_95_s) {
        ta
    } else {
        end_95_s
    };
    let s = shape.value(ta);
    let from_shape = (s > 0.0)
        .then(|| shape.crossing(t_hat, limit, LEVEL_68 * s / pa))
        .flatten();
    from_shape.unwrap_or_else(|| {
        // The shape is flat there: √P interpolated from the farthest refit
        // below the level.
        let b = points
            .iter()
            .copied()
            .filter(|p| p.1 < LEVEL_68 && dist(p.0) < dist(ta))
            .max_by(|a, b| dist(a.0).total_cmp(&dist(b.0)))
            .unwrap_or((t_hat, 0.0));
        interpolate_sqrt(b, (ta, pa), LEVEL_68)
    })
}

/// The τ between `a` (below the level) and `b` (above) where √P, interpolated
/// linearly in τ, reaches √`level`.
fn interpolate_sqrt(a: (f64, f64), b: (f64, f64), level: f64) -> f64 {
    let (sa, sb) = (a.1.max(0.0).sqrt(), b.1.max(0.0).sqrt());
    if sb <= sa {
        return 0.5 * (a.0 + b.0);
    }
    a.0 + (level.sqrt() - sa) / (sb - sa) * (b.0 - a.0)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn quad(t_hat: f64, sigma: f64) -> Shape {
        Shape::Quadratic { t_hat, sigma }
    }

    #[test]
    fn a_quadratic_profile_matching_its_shape_takes_one_refit() {
        let side = search_side(&quad(100.0, 2.0), 100.0, 200.0, |t| {
            Ok::<_, ()>(((t - 100.0) / 2.0).powi(2))
        })
        .unwrap();
        assert_eq!(side.refits, 1);
        assert!((side.end_95_s - (100.0 + 1.96 * 2.0)).abs() < 1e-3);
        assert!((side.end_68_s - 102.0).abs() < 1e-9);
        assert!(!side.at_bound);
    }

    #[test]
    fn a_profile_three_times_wider_than_its_shape_is_found() {
        // The truth: sigma 6 s below t̂; the shape says 2 s.
        let side = search_side(&quad(100.0, 2.0), 100.0, 0.0, |t| {
            Ok::<_, ()>(((t - 100.0) / 6.0).powi(2))
        })
        .unwrap();
        assert!(side.refits <= MAX_REFITS_PER_SIDE);
        let want = 100.0 - 1.96 * 6.0;
        assert!((side.end_95_s - want).abs() < 0.1 * 1.96 * 6.0, "{side:?}");
        assert!((side.end_68_s - 94.0).abs() < 0.15 * 6.0, "{side:?}");
    }

    #[test]
    fn a_skewed_profile_is_found_within_the_tolerance() {
        // P = (|τ − t̂|/5)^1.5: not the shape's quadratic.
        let truth = |t: f64| ((t - 100.0).abs() / 5.0).powf(1.5);
        let side = search_side(&quad(100.0, 3.0), 100.0, 300.0, |t| Ok::<_, ()>(truth(t))).unwrap();
        let p = truth(side.end_95_s);
        assert!(
            (p.sqrt() - LEVEL_95.sqrt()).abs() < 2.0 * SQRT_TOL * LEVEL_95.sqrt(),
            "{side:?} P {p}"
        );
    }

    #[test]
    fn a_flat_profile_stops_at_the_bound() {
        let side = search_side(&quad(100.0, 2.0), 100.0, 130.0, |t| {
            Ok::<_, ()>(((t - 100.0) / 40.0).powi(2))
        })
        .unwrap();
        assert!(side.at_bound, "{side:?}");
        assert_eq!(side.end_95_s, 130.0);
        assert!(side.rise < LEVEL_95);
        // The 68 % end, from the rescaled shape: 40 s of sigma reach past the bound.
        assert_eq!(side.end_68_s, 130.0);
    }

    #[test]
    fn a_side_without_room_ends_at_the_switch_without_a_refit() {
        let side = search_side(&quad(100.0, 2.0), 100.0, 100.0, |_| -> Result<f64, ()> {
            panic!("no refit")
        })
        .unwrap();
        assert!(side.at_bound && side.end_95_s == 100.0 && side.refits == 0);
    }

    #[test]
    fn a_table_shape_crosses_where_it_interpolates() {
        let curve: Vec<(f64, f64)> = (0..=20)
            .map(|i| {
                let t = 90.0 + i as f64;
                (t, 10.0 - ((t - 100.0) / 3.0).powi(2))
            })
            .collect();
        let s = Shape::from_scan(&curve, 100.0, 1.0).unwrap();
        let up = s.crossing(100.0, 200.0, 1.0).unwrap();
        let down = s.crossing(100.0, 0.0, 1.0).unwrap();
        assert!(
            (up - 103.0).abs() < 1e-9 && (down - 97.0).abs() < 1e-9,
            "{up} {down}"
        );
        // Beyond the table's end the shape is constant: no crossing above its top.
        assert!(s.crossing(100.0, 200.0, 1e3).is_none());
        // The bound inside a piece.
        assert_eq!(s.crossing(100.0, 102.5, 1.0), None);
    }

    #[test]
    fn a_second_dip_below_the_level_is_inside_the_interval() {
        // A dip to 1 at τ = 70, 30 s below t̂ = 100, past a hump of 6.
        let pts: Vec<(f64, f64)> = (0..=60)
            .map(|i| {
                let t = 50.0 + i as f64;
                let main = ((t - 100.0) / 3.0).powi(2);
                let second = 1.0 + ((t - 70.0) / 3.0).powi(2);
                (t, main.min(second).min(40.0))
            })
            .collect();
        let s = Shape::Table(pts);
        let lo = s.crossing(100.0, 0.0, LEVEL_95).unwrap();
        assert!(lo < 70.0 - 3.0 && lo > 60.0, "{lo}");
        // At a level below the dip's floor, only the main well counts.
        let lo68 = s.crossing(100.0, 0.0, 0.5).unwrap();
        assert!(lo68 > 97.0, "{lo68}");
    }

    #[test]
    fn a_change_interval_is_the_curvatures_for_a_gaussian_and_wider_when_skewed() {
        // Gaussian: the ends move the change by ±1.96 rho sigma.
        let (sigma, rho) = (0.1, 0.6);
        let g = ChangeInterval::new(
            1.0,
            &[1.0 - 1.96 * rho * sigma, 1.0 + 1.96 * rho * sigma],
            sigma,
            rho,
        );
        assert!(
            (g.width_over_curvature - 1.0).abs() < 1e-12 && !g.disagrees(),
            "{g:?}"
        );
        assert!((g.interval_95[0] - (1.0 - 0.196)).abs() < 1e-12);
        // A flat time profile that moves the change three times as far above.
        let w = ChangeInterval::new(1.0, &[1.0 - 0.1176, 1.0 + 3.0 * 0.1176], sigma, rho);
        assert!(
            w.disagrees() && w.interval_95[1] > 1.0 + 3.0 * 0.1176,
            "{w:?}"
        );
    }
}
