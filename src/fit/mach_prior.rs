//! The prior of the Mach correction (docs/model.md, "Mach correction"): how far a
//! vehicle's CD and L/D may drift with Mach number over a flight, as a Gaussian
//! on the coefficients of d (ln CD factor) and l (ln L/D factor), entered in the
//! least squares as pseudo-observations like the density prior's
//! (`fit::density_prior`): each of d and l has c ~ N(0, K), K the
//! squared-exponential kernel over the knots in u = ln(Mach), independently.
//!
//! The factors are anchored (one at the first tracked Mach number), so the
//! anchored function d(u) − d(u_a) has a prior sd that grows from 0 at the anchor
//! to sigma √2 a few correlation lengths away.

use nalgebra::{DMatrix, DVector};

use super::density_prior::KernelPrior;
use super::params::{Column, ModelParams};
use crate::geodesy::spherical_to_ecef_km;
use crate::model::{Earth, MachCorrection};
use crate::track::Observation;

/// Prior sd of d and of l (ln of the factors): 0.1. Above Mach 5 the
/// coefficients of a blunt or slender body at fixed attitude change little with
/// Mach (the Mach-number independence of hypersonic flow: Anderson, "Hypersonic
/// and High-Temperature Gas Dynamics", 2nd ed., 2006, sec. 4.8), but real
/// aerodynamic databases still drift by 5 to 10 % over the flight (viscous and
/// rarefaction effects at high altitude, real-gas effects): twice the ±5 % drift
/// of the issue that asked for this, and enough for the 10 % of a database.
pub const SIGMA_LN: f64 = 0.1;

/// Correlation length in ln(Mach): 0.5, a factor of 1.65 in Mach (issue 24; 1.4
/// before). A real database's coefficients change between breakpoints a factor
/// of 1.5 to 2 apart, with corners: on the Cartesian truth with a piecewise-linear
/// ±5 % CD table (breakpoints at Mach 3, 7, 12, 19, 28), 1 Hz, 0.05 km, the fit
/// with the correction on made 3 false maneuvers at 1.4 (2 at 0.7 with knots
/// alike) and none at 0.5 with knots 0.35 apart, nor on a transonic bump (±7 %
/// between Mach 0.85 and 1.4) or a 10 % slope from Mach 8 to 28 (2 seeds each).
/// The price, a drift that takes up more of a small step, is paid only when the
/// correction is kept: `--mach-correction auto` (the default) keeps the fit
/// without it unless a drift explains its maneuvers better (`fit::mach_choice`).
pub const CORRELATION_LN_MACH: f64 = 0.5;

/// The Mach number above which a body's coefficients at fixed attitude are
/// nearly independent of Mach (Anderson, sec. 4.8, as for `SIGMA_LN`): 5. A
/// track whose maneuvers without the correction are all below it is asked
/// whether a drift below it explains them (`mach_choice::drift_top`).
pub const HYPERSONIC_MACH: f64 = 5.0;

/// Knot spacing in ln(Mach): 0.35 (at most 16 knots: wider on a flight spanning
/// more than 4.6 in ln Mach, 0.45 on the fixture), 0.7 of the correlation length, so that a
/// corner of the table is a bend the cubic B-splines can follow (the knots 1.4
/// apart of before could not: each corner was a false maneuver).
pub const KNOT_SPACING_LN_MACH: f64 = 0.35;

/// The Gaussian prior of the Mach correction's coefficients (d's and l's, the
/// same kernel).
#[derive(Clone, Debug)]
pub struct MachPrior {
    /// Prior sd of d and of l at a knot (ln of the factor).
    pub sigma_ln: f64,
    /// Correlation length (ln Mach).
    pub correlation_ln_mach: f64,
    kernel: KernelPrior,
}

impl MachPrior {
    /// The prior of the coefficients of `grid`.
    pub fn new(grid: &MachCorrection, sigma_ln: f64, correlation_ln_mach: f64) -> Self {
        let l = &grid.lift_to_drag;
        let knots: Vec<f64> = (0..l.len()).map(|k| l.knot(k)).collect();
        MachPrior {
            sigma_ln,
            correlation_ln_mach,
            kernel: KernelPrior::new(&knots, sigma_ln, correlation_ln_mach).repeated(2),
        }
    }

    /// Number of pseudo-observation rows (one per coefficient of d and of l).
    pub fn rows(&self) -> usize {
        self.kernel.rows()
    }

    /// The pseudo-observations of `p`'s d and l coefficients (d's rows first),
    /// and (if `jacobian`) their Jacobian with respect to the columns `cols` in
    /// normalized units (`scales`).
    pub fn residuals(
        &self,
        p: &ModelParams,
        cols: &[usize],
        scales: &[f64],
        jacobian: bool,
    ) -> (DVector<f64>, Option<DMatrix<f64>>) {
        let m = &p.mach;
        let n = m.drag.len();
        let coefficients: Vec<f64> = m
            .drag
            .coefficients()
            .iter()
            .chain(m.lift_to_drag.coefficients())
            .copied()
            .collect();
        let index = |c| match c {
            Column::MachCd(k) => Some(k),
            Column::MachLd(k) => Some(n + k),
            _ => None,
        };
        self.kernel
            .residuals(&coefficients, index, p, cols, scales, jacobian)
    }
}

/// Half-width of the chord a track's speed is estimated over (s).
const CHORD_HALF_S: f64 = 5.0;

/// u = ln(Mach) along a track, from the chord speed of its positions over about
/// ±5 s (the air's speed of sound from `mach`'s spline at the point's air
/// altitude): for the Mach correction's grid and anchor, and for which of its
/// coefficients a window reaches. The chords' noise (tens of metres over ten
/// seconds, under 1 % of the speed) is far below a knot spacing.
pub fn track_ln_mach(obs: &[Observation], earth: &Earth, mach: &MachCorrection) -> Vec<f64> {
    let pos: Vec<[f64; 3]> = obs
        .iter()
        .map(|o| spherical_to_ecef_km(o.lat_rad, o.lon_rad, o.alt_km, earth.radius_km))
        .collect();
    let mut out = Vec::with_capacity(obs.len());
    let (mut lo, mut hi) = (0, 0);
    for (i, o) in obs.iter().enumerate() {
        while obs[lo].t_s < o.t_s - CHORD_HALF_S {
            lo += 1;
        }
        while hi + 1 < obs.len() && obs[hi + 1].t_s <= o.t_s + CHORD_HALF_S {
            hi += 1;
        }
        let hi = hi.max(i);
        let (a, b) = if hi > lo {
            (lo, hi)
        } else if i + 1 < obs.len() {
            (i, i + 1)
        } else if i > 0 {
            (i - 1, i)
        } else {
            continue;
        };
        let d = [0, 1, 2].map(|k| pos[b][k] - pos[a][k]);
        let v_km_s = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt() / (obs[b].t_s - obs[a].t_s);
        let (sl, cl) = o.lat_rad.sin_cos();
        let h_air = earth.air_altitude_km(o.alt_km, sl, cl).0;
        let u = mach.ln_mach(v_km_s, h_air).0;
        if u.is_finite() {
            out.push(u);
        }
    }
    out
}
