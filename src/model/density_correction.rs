//! A smooth correction of the air's density as a function of altitude
//! (docs/model.md, "Density correction"):
//!
//! ```text
//! rho(h) = rho_model(h) · exp(delta(h)),   delta(h) = Σ_k c_k N((h − h_k) / dh)
//! ```
//!
//! with N the centred cubic B-spline (support |x| < 2) and knots h_k = h0 + k dh
//! evenly spaced. delta is C² in altitude, so the variational equations get its
//! slope delta'(h) in the A matrix and each coefficient's column ∂f/∂c_k =
//! (∂f/∂ln rho) · N_k(h). At any altitude at most four coefficients act.
//!
//! The coefficients are held in a fixed-capacity array so that the correction is
//! `Copy` like the rest of the equations' parameters: the right-hand side reads it
//! on every evaluation and nothing is allocated per integration.

/// Most coefficients a correction can have.
pub const MAX_COEFFICIENTS: usize = 48;

/// delta(h) = Σ c_k N((h − h0)/dh − k); zero coefficients (or none) mean no
/// correction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DensityCorrection {
    /// Altitude of the first knot (km).
    pub h0_km: f64,
    /// Knot spacing (km).
    pub dh_km: f64,
    n: usize,
    coef: [f64; MAX_COEFFICIENTS],
}

impl Default for DensityCorrection {
    fn default() -> Self {
        DensityCorrection::none()
    }
}

/// The up to four basis functions acting at one altitude.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Basis {
    /// Index of the first coefficient acting (may be out of range: weights of
    /// coefficients outside 0..n are to be ignored).
    pub first: isize,
    /// N_k(h) for k = first .. first + 3.
    pub value: [f64; 4],
    /// dN_k/dh (1/km).
    pub slope: [f64; 4],
}

impl DensityCorrection {
    /// No correction.
    pub const fn none() -> Self {
        DensityCorrection {
            h0_km: 0.0,
            dh_km: 1.0,
            n: 0,
            coef: [0.0; MAX_COEFFICIENTS],
        }
    }

    /// `n` coefficients, all zero, on knots from `h0_km` every `dh_km`. Panics if
    /// `n` exceeds [`MAX_COEFFICIENTS`] or the spacing is not positive (a
    /// programming error: grids come from [`DensityCorrection::grid_over`]).
    pub fn zeros(h0_km: f64, dh_km: f64, n: usize) -> Self {
        assert!(
            n <= MAX_COEFFICIENTS && dh_km > 0.0,
            "density grid {n} x {dh_km}"
        );
        DensityCorrection {
            h0_km,
            dh_km,
            n,
            coef: [0.0; MAX_COEFFICIENTS],
        }
    }

    /// A grid of knots about `dh_km` apart covering `lo_km..hi_km` with one knot to
    /// spare at each end (so that the correction is free over the whole span), at
    /// most [`MAX_COEFFICIENTS`] (the spacing grows if the span needs it).
    pub fn grid_over(lo_km: f64, hi_km: f64, dh_km: f64) -> Self {
        let span = (hi_km - lo_km).max(dh_km);
        let mut dh = dh_km;
        let mut n = (span / dh).ceil() as usize + 3;
        if n > MAX_COEFFICIENTS {
            dh = span / (MAX_COEFFICIENTS - 3) as f64;
            n = MAX_COEFFICIENTS;
        }
        DensityCorrection::zeros(lo_km - dh, dh, n)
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

    /// Altitude of knot `k` (km).
    pub fn knot_km(&self, k: usize) -> f64 {
        self.h0_km + k as f64 * self.dh_km
    }

    /// The basis functions acting at `alt_km`: with x = (h − h0)/dh, j = floor(x),
    /// u = x − j, the coefficients j − 1 .. j + 2 weigh (1 − u)³/6,
    /// (3u³ − 6u² + 4)/6, (−3u³ + 3u² + 3u + 1)/6 and u³/6.
    #[inline]
    pub fn basis(&self, alt_km: f64) -> Basis {
        let x = (alt_km - self.h0_km) / self.dh_km;
        let j = x.floor();
        let u = x - j;
        let (u2, u3) = (u * u, u * u * u);
        let w = 1.0 - u;
        let inv = 1.0 / self.dh_km;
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

    /// delta(h) and delta'(h) (1/km).
    #[inline]
    pub fn value_and_slope(&self, alt_km: f64) -> (f64, f64) {
        if self.n == 0 {
            return (0.0, 0.0);
        }
        let b = self.basis(alt_km);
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
        let mut c = DensityCorrection::grid_over(0.0, 120.0, 7.0);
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
        let mut c = DensityCorrection::zeros(0.0, 5.0, 10);
        for (k, x) in c.coefficients_mut().iter_mut().enumerate() {
            *x = k as f64 * k as f64 * 0.01 - 0.2;
        }
        for k in 0..10 {
            let h = c.knot_km(k);
            let (a, sa) = c.value_and_slope(h - 1e-9);
            let (b, sb) = c.value_and_slope(h + 1e-9);
            assert!((a - b).abs() < 1e-8 && (sa - sb).abs() < 1e-7);
        }
        assert_eq!(c.value_and_slope(-20.0), (0.0, 0.0));
        assert_eq!(c.value_and_slope(80.0), (0.0, 0.0));
        assert_eq!(DensityCorrection::none().value_and_slope(10.0), (0.0, 0.0));
    }

    #[test]
    fn a_long_span_widens_the_spacing() {
        let c = DensityCorrection::grid_over(0.0, 1000.0, 7.0);
        assert_eq!(c.len(), MAX_COEFFICIENTS);
        assert!(c.knot_km(c.len() - 2) >= 1000.0);
        assert!(c.knot_km(1) <= 0.0);
    }
}
