//! A natural cubic spline through tabulated points: C² between the knots, zero
//! second derivative at both ends, evaluated with its first derivative. Used for a
//! table atmosphere's ln(rho) and for aerodynamic factors against Mach.
//!
//! Hand-written: a tridiagonal solve and a cubic per interval, a few dozen lines;
//! the interpolation crates we looked at give no derivative or allocate per call.

/// A natural cubic spline y(x) through (x_i, y_i), x strictly increasing.
#[derive(Clone, Debug, PartialEq)]
pub struct NaturalSpline {
    x: Vec<f64>,
    y: Vec<f64>,
    /// Second derivative at the knots.
    m2: Vec<f64>,
    /// `(x0, 1/dx)` when the knots are evenly spaced: an interval is found by a
    /// multiplication instead of a binary search.
    uniform: Option<(f64, f64)>,
}

impl NaturalSpline {
    /// The spline through `x` (at least two points, strictly increasing, finite;
    /// the caller checks) and `y`.
    pub fn new(x: Vec<f64>, y: Vec<f64>) -> Self {
        assert!(
            x.len() >= 2 && x.len() == y.len(),
            "a spline needs two points"
        );
        let m2 = second_derivatives(&x, &y);
        let d0 = x[1] - x[0];
        let uniform = x
            .windows(2)
            .all(|w| ((w[1] - w[0]) - d0).abs() <= 1e-9 * d0.abs().max(1.0))
            .then_some((x[0], 1.0 / d0));
        NaturalSpline { x, y, m2, uniform }
    }

    /// First and last knot.
    pub fn span(&self) -> (f64, f64) {
        (self.x[0], self.x[self.x.len() - 1])
    }

    /// The knots' abscissae.
    pub fn knots(&self) -> &[f64] {
        &self.x
    }

    /// Index i of the interval [x_i, x_{i+1}] holding `x` (clamped).
    #[inline]
    pub fn interval(&self, x: f64) -> usize {
        let last = self.x.len() - 2;
        match self.uniform {
            Some((x0, inv)) => {
                let k = ((x - x0) * inv).floor();
                if k.is_nan() || k <= 0.0 {
                    0
                } else {
                    (k as usize).min(last)
                }
            }
            None => self
                .x
                .partition_point(|&a| a <= x)
                .saturating_sub(1)
                .min(last),
        }
    }

    /// Value and slope at `x` inside the knots' span (the end cubics continue
    /// outside it; see [`NaturalSpline::eval_extended`] and
    /// [`NaturalSpline::eval_clamped`]).
    #[inline]
    pub fn eval(&self, x: f64) -> (f64, f64) {
        let i = self.interval(x);
        let (x0, x1) = (self.x[i], self.x[i + 1]);
        let (y0, y1) = (self.y[i], self.y[i + 1]);
        let (m0, m1) = (self.m2[i], self.m2[i + 1]);
        let d = x1 - x0;
        let a = (x1 - x) / d;
        let b = 1.0 - a;
        let value = a * y0 + b * y1 + ((a * a * a - a) * m0 + (b * b * b - b) * m1) * d * d / 6.0;
        let slope = (y1 - y0) / d + ((1.0 - 3.0 * a * a) * m0 + (3.0 * b * b - 1.0) * m1) * d / 6.0;
        (value, slope)
    }

    /// Value and slope, continued outside the span as straight lines with the end
    /// slopes (C¹ at the ends).
    #[inline]
    pub fn eval_extended(&self, x: f64) -> (f64, f64) {
        let (lo, hi) = self.span();
        if x > hi {
            let (y, s) = self.eval(hi);
            (y + s * (x - hi), s)
        } else if x < lo {
            let (y, s) = self.eval(lo);
            (y + s * (x - lo), s)
        } else {
            self.eval(x)
        }
    }

    /// Value and slope, held constant outside the span (slope 0 there).
    #[inline]
    pub fn eval_clamped(&self, x: f64) -> (f64, f64) {
        let (lo, hi) = self.span();
        if x > hi {
            (self.y[self.y.len() - 1], 0.0)
        } else if x < lo {
            (self.y[0], 0.0)
        } else {
            self.eval(x)
        }
    }
}

/// Second derivatives of the natural cubic spline through (x, y): the tridiagonal
/// system of the C² conditions with zero second derivative at both ends (Thomas
/// algorithm).
fn second_derivatives(x: &[f64], y: &[f64]) -> Vec<f64> {
    let n = x.len();
    let mut m = vec![0.0; n];
    if n < 3 {
        return m;
    }
    // Interior equations i = 1..n-2:
    // h_{i-1} m_{i-1} + 2 (h_{i-1} + h_i) m_i + h_i m_{i+1} = 6 (s_i − s_{i-1}).
    let mut c_prime = vec![0.0; n];
    let mut d_prime = vec![0.0; n];
    for i in 1..n - 1 {
        let h0 = x[i] - x[i - 1];
        let h1 = x[i + 1] - x[i];
        let rhs = 6.0 * ((y[i + 1] - y[i]) / h1 - (y[i] - y[i - 1]) / h0);
        let diag = 2.0 * (h0 + h1) - h0 * c_prime[i - 1];
        c_prime[i] = h1 / diag;
        d_prime[i] = (rhs - h0 * d_prime[i - 1]) / diag;
    }
    for i in (1..n - 1).rev() {
        m[i] = d_prime[i] - c_prime[i] * m[i + 1];
    }
    m
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A straight line is reproduced exactly, inside and outside; a cubic's
    /// interior is approximated to the spline's order with the right slope.
    #[test]
    fn lines_are_exact_and_slopes_are_derivatives() {
        let x: Vec<f64> = (0..11).map(|i| i as f64 * 1.5).collect();
        let y: Vec<f64> = x.iter().map(|v| 2.0 - 0.3 * v).collect();
        let s = NaturalSpline::new(x, y);
        for v in [-2.0, 0.0, 3.3, 15.0, 20.0] {
            let (a, d) = s.eval_extended(v);
            assert!((a - (2.0 - 0.3 * v)).abs() < 1e-12 && (d + 0.3).abs() < 1e-12);
        }
        let x: Vec<f64> = (0..40).map(|i| (i as f64).powf(1.3)).collect();
        let y: Vec<f64> = x.iter().map(|v| (v / 7.0).sin()).collect();
        let s = NaturalSpline::new(x, y);
        for i in 0..300 {
            let v = 2.0 + i as f64 * 0.3;
            let e = 1e-6;
            let fd = (s.eval(v + e).0 - s.eval(v - e).0) / (2.0 * e);
            assert!((fd - s.eval(v).1).abs() < 1e-6);
        }
        assert_eq!(s.eval_clamped(-5.0), (y0(&s), 0.0));
    }

    fn y0(s: &NaturalSpline) -> f64 {
        s.eval(s.span().0).0
    }
}
