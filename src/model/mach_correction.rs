//! A smooth correction of the aerodynamics with Mach number, the fit's model of
//! a vehicle whose CL and CD drift as it slows (docs/model.md, "Mach
//! correction"):
//!
//! ```text
//! CD = CD_j · exp(d(u)),   CL = CL_j · exp(d(u) + l(u)),   u = ln(M) = ln(v / a(h))
//! d(u) = Σ_k c_k (N_k(u) − N_k(u_a)),   l(u) = Σ_k e_k (N_k(u) − N_k(u_a))
//! ```
//!
//! with CD_j, CL_j the coefficients of segment j, N_k the cubic B-splines of
//! `model::bspline` on knots evenly spaced in ln(Mach), and u_a the anchor: the
//! Mach number at which the factors are one, so that a segment's coefficients are
//! its coefficients there (without the anchor a constant d or l would trade
//! exactly with every segment's ln CD or L/D). d multiplies lift and drag alike
//! (what a density error does, but against Mach instead of altitude); l moves L/D
//! alone. Outside the grid's span the factors hold their end values (as a
//! vehicle's Mach table does, `MachFactors`).
//!
//! The speed of sound a(h) is the base atmosphere's (a table's temperature, else
//! the U.S. Standard Atmosphere 1976's), sampled once on a cubic B-spline in
//! altitude by the quasi-interpolant c_k = (−y_{k−1} + 8 y_k − y_{k+1}) / 6 of
//! y = ln a (exact for cubics), so that ∂u/∂h is continuous for the variational
//! equations: US76's temperature has corners; its ln a is within 0.7 % of this
//! (at the tropopause's, 11 km; within 0.3 % away from the corners).

use super::bspline::{Basis, CubicBSpline};
use super::Atmosphere;

/// Most coefficients each of d and l can have.
pub const MAX_COEFFICIENTS: usize = 16;

/// d(u) or l(u) against u = ln(Mach).
pub type MachSpline = CubicBSpline<MAX_COEFFICIENTS>;

/// ln a(h) (a in m/s) against altitude (km), −5 to 200 km every 2.5 km.
type SoundSpline = CubicBSpline<88>;

/// Knot spacing of the speed of sound's spline (km).
const SOUND_SPACING_KM: f64 = 2.5;

/// d and l with their grid, anchor and speed of sound; empty (no correction)
/// unless a fit estimates it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MachCorrection {
    /// d(u): ln of the factor of CD (and of CL: lift and drag alike).
    pub drag: MachSpline,
    /// l(u): ln of the factor of L/D (CL alone).
    pub lift_to_drag: MachSpline,
    /// u_a = ln(M_a), where both factors are one.
    pub anchor_ln_mach: f64,
    ln_sound: SoundSpline,
}

impl Default for MachCorrection {
    fn default() -> Self {
        MachCorrection::none()
    }
}

/// The factors at one Mach number, as logarithms, with their slopes in u = ln(M).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MachFactorsAt {
    /// d(u) (the ln of the CD factor).
    pub ln_cd: f64,
    /// l(u) (the ln of the L/D factor).
    pub ln_ld: f64,
    /// d'(u) (0 outside the grid's span).
    pub dln_cd: f64,
    /// l'(u) (0 outside the grid's span).
    pub dln_ld: f64,
}

impl MachCorrection {
    /// No correction.
    pub const fn none() -> Self {
        MachCorrection {
            drag: MachSpline::none(),
            lift_to_drag: MachSpline::none(),
            anchor_ln_mach: 0.0,
            ln_sound: SoundSpline::none(),
        }
    }

    /// Zero d and l on knots about `spacing` apart in ln(Mach) covering
    /// `lo_ln_mach..hi_ln_mach`, anchored at `anchor_ln_mach`, with the speed of
    /// sound of `atmosphere`.
    pub fn zeros_over(
        atmosphere: &Atmosphere,
        lo_ln_mach: f64,
        hi_ln_mach: f64,
        spacing: f64,
        anchor_ln_mach: f64,
    ) -> Self {
        let grid = MachSpline::grid_over(lo_ln_mach, hi_ln_mach, spacing);
        let mut ln_sound = SoundSpline::grid_over(-5.0, 200.0, SOUND_SPACING_KM);
        let (x0, dx) = (ln_sound.x0, ln_sound.dx);
        let y = |k: isize| {
            let h = x0 + k as f64 * dx;
            atmosphere.speed_of_sound_m_s(h.clamp(-5.0, 1000.0)).ln()
        };
        for (k, c) in ln_sound.coefficients_mut().iter_mut().enumerate() {
            let k = k as isize;
            *c = (-y(k - 1) + 8.0 * y(k) - y(k + 1)) / 6.0;
        }
        MachCorrection {
            drag: grid,
            lift_to_drag: grid,
            anchor_ln_mach,
            ln_sound,
        }
    }

    /// No coefficients, only the speed of sound of `atmosphere`: what
    /// [`MachCorrection::ln_mach`] needs to give a flight's Mach numbers.
    pub fn sound_only(atmosphere: &Atmosphere) -> Self {
        Self::zeros_over(atmosphere, 0.0, 1.0, 1.0, 0.0)
    }

    /// Number of coefficients, d's and l's (0: no correction).
    pub fn len(&self) -> usize {
        self.drag.len() + self.lift_to_drag.len()
    }

    /// Whether there is no correction.
    pub fn is_empty(&self) -> bool {
        self.lift_to_drag.is_empty()
    }

    /// The knot nearest the anchor: its coefficients are the gauge (adding a
    /// constant to every coefficient leaves the anchored d and l as they are), so
    /// the fit holds them at zero.
    pub fn anchor_knot(&self) -> usize {
        let g = &self.lift_to_drag;
        (((self.anchor_ln_mach - g.x0) / g.dx).round().max(0.0) as usize)
            .min(g.len().saturating_sub(1))
    }

    /// ln a(h) (a in m/s) and its slope (1/km) at air altitude `alt_km`, held at
    /// the spline's ends outside −5..200 km.
    #[inline]
    pub fn ln_sound_speed(&self, alt_km: f64) -> (f64, f64) {
        let (lo, hi) = self.ln_sound.covered_span();
        let h = alt_km.clamp(lo, hi);
        let (y, s) = self.ln_sound.value_and_slope(h);
        (y, if h == alt_km { s } else { 0.0 })
    }

    /// u = ln(M) at speed `v_km_s` and air altitude `alt_km`, and ∂u/∂h (1/km);
    /// ∂u/∂v = 1/v.
    #[inline]
    pub fn ln_mach(&self, v_km_s: f64, alt_km: f64) -> (f64, f64) {
        let (ln_a, s) = self.ln_sound_speed(alt_km);
        ((v_km_s * 1e3).ln() - ln_a, -s)
    }

    /// u held to the grid's span, and whether it was inside.
    #[inline]
    fn held(&self, u: f64) -> (f64, bool) {
        let (lo, hi) = self.lift_to_drag.covered_span();
        let c = u.clamp(lo, hi);
        (c, c == u)
    }

    /// The basis functions acting at `u` (held to the span) and at the anchor: a
    /// coefficient's weight is their difference.
    #[inline]
    pub fn basis(&self, u: f64) -> (Basis, Basis) {
        (
            self.lift_to_drag.basis(self.held(u).0),
            self.lift_to_drag.basis(self.anchor_ln_mach),
        )
    }

    /// d(u_a) and l(u_a), what [`MachCorrection::at_relative`] subtracts: fixed
    /// for an integration (its coefficients are), so the equations take them once.
    pub fn anchor_values(&self) -> (f64, f64) {
        let b = self.lift_to_drag.basis(self.anchor_ln_mach);
        let (d, l, _, _) = self.sums(&b);
        (d, l)
    }

    /// Σ c_k N_k and Σ e_k N_k with their slopes over the basis `b`.
    #[inline]
    fn sums(&self, b: &Basis) -> (f64, f64, f64, f64) {
        let (cd, cl) = (self.drag.coefficients(), self.lift_to_drag.coefficients());
        let (mut d, mut l, mut sd, mut sl) = (0.0, 0.0, 0.0, 0.0);
        for i in 0..4 {
            let k = b.first + i as isize;
            if k < 0 || k as usize >= cl.len() {
                continue;
            }
            let k = k as usize;
            l += cl[k] * b.value[i];
            sl += cl[k] * b.slope[i];
            d += cd[k] * b.value[i];
            sd += cd[k] * b.slope[i];
        }
        (d, l, sd, sl)
    }

    /// d, l and their slopes at u = ln(M), given the anchor's values
    /// ([`MachCorrection::anchor_values`]).
    #[inline]
    pub fn at_relative(&self, u: f64, anchor: (f64, f64)) -> MachFactorsAt {
        if self.is_empty() {
            return MachFactorsAt {
                ln_cd: 0.0,
                ln_ld: 0.0,
                dln_cd: 0.0,
                dln_ld: 0.0,
            };
        }
        let (h, inside) = self.held(u);
        let (d, l, sd, sl) = self.sums(&self.lift_to_drag.basis(h));
        let keep = if inside { 1.0 } else { 0.0 };
        MachFactorsAt {
            ln_cd: d - anchor.0,
            ln_ld: l - anchor.1,
            dln_cd: sd * keep,
            dln_ld: sl * keep,
        }
    }

    /// d, l and their slopes at u = ln(M).
    pub fn at(&self, u: f64) -> MachFactorsAt {
        self.at_relative(u, self.anchor_values())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn corrected() -> MachCorrection {
        let mut m = MachCorrection::zeros_over(&Atmosphere::Us76, 1.5, 3.4, 0.4, 3.0);
        for (k, c) in m.drag.coefficients_mut().iter_mut().enumerate() {
            *c = 0.03 * (k as f64 * 0.9).sin();
        }
        for (k, c) in m.lift_to_drag.coefficients_mut().iter_mut().enumerate() {
            *c = -0.02 * (k as f64 * 0.6).cos();
        }
        m
    }

    /// The factors are one at the anchor; the slopes are the derivatives inside
    /// the span and zero outside, where the factors hold.
    #[test]
    fn anchored_with_consistent_slopes_held_outside() {
        let m = corrected();
        let a = m.at(3.0);
        assert!(a.ln_cd.abs() < 1e-15 && a.ln_ld.abs() < 1e-15);
        for i in 0..200 {
            let u = 1.55 + i as f64 * 0.009;
            let e = 1e-6;
            let (p, q) = (m.at(u + e), m.at(u - e));
            let f = m.at(u);
            assert!(
                ((p.ln_cd - q.ln_cd) / (2.0 * e) - f.dln_cd).abs() < 1e-7,
                "{u}"
            );
            assert!(
                ((p.ln_ld - q.ln_ld) / (2.0 * e) - f.dln_ld).abs() < 1e-7,
                "{u}"
            );
        }
        let (lo, hi) = m.lift_to_drag.covered_span();
        assert!(lo <= 1.5 && hi >= 3.4);
        assert_eq!(m.at(lo - 1.0).ln_cd, m.at(lo).ln_cd);
        assert_eq!(m.at(hi + 1.0).ln_ld, m.at(hi).ln_ld);
        assert_eq!(m.at(hi + 1.0).dln_cd, 0.0);
    }

    /// The speed of sound's spline follows US76's to 0.3 %, and to 0.75 % within
    /// two knot spacings of its temperature's corners, and its slope is the derivative of its value.
    #[test]
    fn sound_speed_follows_the_atmosphere() {
        let m = corrected();
        for i in 0..400 {
            let h = 0.25 + i as f64 * 0.45;
            let a = Atmosphere::Us76.speed_of_sound_m_s(h).ln();
            let (y, s) = m.ln_sound_speed(h);
            // US76's temperature corners (geopotential layer bases, 86 km):
            // within a knot spacing of one the spline smooths it (to 0.7 %
            // measured); elsewhere it follows to 0.3 %.
            let corner = [11.0, 20.0, 32.2, 47.4, 51.4, 71.8, 86.0]
                .iter()
                .any(|c| (h - c).abs() < 2.0 * SOUND_SPACING_KM);
            let tol = if corner { 7.5e-3 } else { 3e-3 };
            assert!((y - a).abs() < tol, "{h}: {y} vs {a}");
            let e = 1e-5;
            let fd = (m.ln_sound_speed(h + e).0 - m.ln_sound_speed(h - e).0) / (2.0 * e);
            assert!((fd - s).abs() < 1e-6, "{h}");
        }
        let (u, du_dh) = m.ln_mach(7.0, 60.0);
        let a = Atmosphere::Us76.speed_of_sound_m_s(60.0);
        assert!((u - (7000.0 / a).ln()).abs() < 5e-3 && du_dh.is_finite());
    }

    #[test]
    fn none_is_no_correction() {
        let m = MachCorrection::none();
        assert!(m.is_empty());
        assert_eq!(m.at(3.0).ln_cd, 0.0);
    }
}
