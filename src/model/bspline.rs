//! Cubic B-splines on evenly spaced knots, the smooth functions the fit's
//! corrections are made of (docs/model.md, "Density correction", "Mach
//! correction"):
//!
//! ```text
//! f(x) = Σ_k c_k N((x − x_k) / dx),   x_k = x0 + k dx
//! ```
//!
//! with N the centred cubic B-spline (support |x| < 2). f is C², so the
//! variational equations get its slope, and at any x at most four coefficients
//! act. The coefficients are held in a fixed-capacity array so that a spline is
//! `Copy` like the rest of the equations' parameters: the right-hand side reads it
//! on every evaluation and nothing is allocated per integration. (Hand-written:
//! the spline crates allocate, or give no basis functions to differentiate the
//! coefficients by.)

/// f(x) = Σ c_k N((x − x0)/dx − k) with at most `N` coefficients; zero
/// coefficients (or none) give f = 0.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CubicBSpline<const N: usize> {
    /// The first knot (in the units of x: km for altitude, ln(Mach) for Mach).
    pub x0: f64,
    /// Knot spacing (units of x).
    pub dx: f64,
    n: usize,
    coef: [f64; N],
}

impl<const N: usize> Default for CubicBSpline<N> {
    fn default() -> Self {
        CubicBSpline::none()
    }
}

/// The up to four basis functions acting at one x.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Basis {
    /// Index of the first coefficient acting (may be out of range: weights of
    /// coefficients outside 0..n are to be ignored).
    pub first: isize,
    /// N_k(h) for k = first .. first + 3.
    pub value: [f64; 4],
    /// dN_k/dx.
    pub slope: [f64; 4],
}

impl<const N: usize> CubicBSpline<N> {
    /// No coefficients: f = 0.
    pub const fn none() -> Self {
        CubicBSpline {
            x0: 0.0,
            dx: 1.0,
            n: 0,
            coef: [0.0; N],
        }
    }

    /// `n` coefficients, all zero, on knots from `x0` every `dx`. Panics if `n`
    /// exceeds `N` or the spacing is not positive (a programming error: grids come
    /// from [`CubicBSpline::grid_over`]).
    pub fn zeros(x0: f64, dx: f64, n: usize) -> Self {
        assert!(n <= N && dx > 0.0, "B-spline grid {n} x {dx}");
        CubicBSpline {
            x0,
            dx,
            n,
            coef: [0.0; N],
        }
    }

    /// A grid of knots about `dx` apart covering `lo..hi` with one knot to spare
    /// at each end (so that the function is free over the whole span), at most
    /// `N` (the spacing grows if the span needs it).
    pub fn grid_over(lo: f64, hi: f64, dx: f64) -> Self {
        let span = (hi - lo).max(dx);
        let mut d = dx;
        let mut n = (span / d).ceil() as usize + 3;
        if n > N {
            d = span / (N - 3) as f64;
            n = N;
        }
        CubicBSpline::zeros(lo - d, d, n)
    }

    /// The span [`CubicBSpline::grid_over`] was asked to cover: from the second
    /// knot to the last but one.
    pub fn covered_span(&self) -> (f64, f64) {
        (self.knot(1), self.knot(self.n.saturating_sub(2)))
    }

    /// Number of coefficients.
    pub fn len(&self) -> usize {
        self.n
    }

    /// Whether there are no coefficients (no correction).
    pub fn is_empty(&self) -> bool {
        self.n == 0
    }

    /// The coefficients.
    pub fn coefficients(&self) -> &[f64] {
        &self.coef[..self.n]
    }

    /// The coefficients, to set.
    pub fn coefficients_mut(&mut self) -> &mut [f64] {
        &mut self.coef[..self.n]
    }

    /// Knot `k` (units of x).
    pub fn knot(&self, k: usize) -> f64 {
        self.x0 + k as f64 * self.dx
    }

    /// The basis functions acting at `x`: with y = (x − x0)/dx, j = floor(y),
    /// u = y − j, the coefficients j − 1 .. j + 2 weigh (1 − u)³/6,
    /// (3u³ − 6u² + 4)/6, (−3u³ + 3u² + 3u + 1)/6 and u³/6.
    #[inline]
    pub fn basis(&self, x: f64) -> Basis {
        let y = (x - self.x0) / self.dx;
        let j = y.floor();
        let u = y - j;
        let (u2, u3) = (u * u, u * u * u);
        let w = 1.0 - u;
        let inv = 1.0 / self.dx;
        Basis {
            first: if j.is_finite() {
                j as isize - 1
            } else {
                isize::MIN / 2
            },
            value: [
                w * w * w / 6.0,
                (3.0 * u3 - 6.0 * u2 + 4.0) / 6.0,
                (-3.0 * u3 + 3.0 * u2 + 3.0 * u + 1.0) / 6.0,
                u3 / 6.0,
            ],
            slope: [
                -0.5 * w * w * inv,
                (1.5 * u2 - 2.0 * u) * inv,
                (-1.5 * u2 + u + 0.5) * inv,
                0.5 * u2 * inv,
            ],
        }
    }

    /// f(x) and f'(x).
    #[inline]
    pub fn value_and_slope(&self, x: f64) -> (f64, f64) {
        if self.n == 0 {
            return (0.0, 0.0);
        }
        let b = self.basis(x);
        let (mut d, mut s) = (0.0, 0.0);
        for i in 0..4 {
            let k = b.first + i as isize;
            if k >= 0 && (k as usize) < self.n {
                let c = self.coef[k as usize];
                d += c * b.value[i];
                s += c * b.slope[i];
            }
        }
        (d, s)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Inside the grid the basis sums to one (constant coefficients give a
    /// constant correction) and the slope is the derivative of the value.
    #[test]
    fn basis_is_a_partition_of_unity_with_its_derivative() {
        let mut c = CubicBSpline::<48>::grid_over(0.0, 120.0, 7.0);
        c.coefficients_mut().iter_mut().for_each(|x| *x = 0.3);
        for i in 0..500 {
            let h = 0.2 + i as f64 * 0.24;
            let (d, s) = c.value_and_slope(h);
            assert!((d - 0.3).abs() < 1e-12 && s.abs() < 1e-12, "{h}: {d} {s}");
        }
        for (k, x) in c.coefficients_mut().iter_mut().enumerate() {
            *x = (k as f64 * 0.7).sin();
        }
        for i in 0..500 {
            let h = 0.1 + i as f64 * 0.241;
            let e = 1e-6;
            let fd = (c.value_and_slope(h + e).0 - c.value_and_slope(h - e).0) / (2.0 * e);
            assert!((fd - c.value_and_slope(h).1).abs() < 1e-7, "{h}");
        }
    }

    /// Continuous with its slope at the knots; zero far from the grid.
    #[test]
    fn smooth_at_the_knots_and_zero_outside() {
        let mut c = CubicBSpline::<48>::zeros(0.0, 5.0, 10);
        for (k, x) in c.coefficients_mut().iter_mut().enumerate() {
            *x = k as f64 * k as f64 * 0.01 - 0.2;
        }
        for k in 0..10 {
            let h = c.knot(k);
            let (a, sa) = c.value_and_slope(h - 1e-9);
            let (b, sb) = c.value_and_slope(h + 1e-9);
            assert!((a - b).abs() < 1e-8 && (sa - sb).abs() < 1e-7);
        }
        assert_eq!(c.value_and_slope(-20.0), (0.0, 0.0));
        assert_eq!(c.value_and_slope(80.0), (0.0, 0.0));
        assert_eq!(CubicBSpline::<48>::none().value_and_slope(10.0), (0.0, 0.0));
    }

    #[test]
    fn a_long_span_widens_the_spacing() {
        let c = CubicBSpline::<48>::grid_over(0.0, 1000.0, 7.0);
        assert_eq!(c.len(), 48);
        assert!(c.knot(c.len() - 2) >= 1000.0);
        assert!(c.knot(1) <= 0.0);
    }
}
