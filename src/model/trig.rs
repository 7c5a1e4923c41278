//! sin and cos of the three angles of the state (gamma, psi, lat) at once.
//!
//! Hand-written because the right-hand side is latency-bound: three calls to glibc's
//! `sincos` (~40 cycles each, opaque to the optimizer, issued one after another) are
//! most of an evaluation, and the integrator cannot start the next stage before the
//! derivative is known. Evaluating the three angles in lock-step lets the CPU (and
//! the auto-vectorizer) overlap them. No maintained stable-Rust crate offers a
//! batched f64 sin/cos: `libm` is a scalar musl port, `sleef` needs nightly SIMD,
//! `micromath` and `fastapprox` are f32 approximations.
//!
//! The kernels are fdlibm's `__kernel_sin` / `__kernel_cos` (minimax on
//! [-pi/4, pi/4], error below 1 ulp there), behind a Cody–Waite reduction by pi/2 in
//! two parts, accurate to ~1e-16 absolute for |x| < 1e5 rad. Arguments outside that
//! range, or not finite, take the standard library's path.

#![allow(clippy::excessive_precision)] // fdlibm's published constants, kept digit for digit

use std::f64::consts::FRAC_2_PI;

const PIO2_1: f64 = 1.570_796_326_734_125_614_17e+00; // first 33 bits of pi/2
const PIO2_1T: f64 = 6.077_100_506_506_192_249_32e-11; // pi/2 - PIO2_1
/// Adding and subtracting 1.5 · 2^52 rounds to the nearest integer (|x| < 2^51).
const ROUND_MAGIC: f64 = 6_755_399_441_055_744.0;

const S1: f64 = -1.666_666_666_666_663_243_48e-01;
const S2: f64 = 8.333_333_333_322_489_461_24e-03;
const S3: f64 = -1.984_126_982_985_794_931_34e-04;
const S4: f64 = 2.755_731_370_707_006_767_89e-06;
const S5: f64 = -2.505_076_025_340_686_341_95e-08;
const S6: f64 = 1.589_690_995_211_550_102_21e-10;

const C1: f64 = 4.166_666_666_666_660_190_37e-02;
const C2: f64 = -1.388_888_888_887_410_957_49e-03;
const C3: f64 = 2.480_158_728_947_672_941_78e-05;
const C4: f64 = -2.755_731_435_139_066_330_35e-07;
const C5: f64 = 2.087_572_321_298_174_827_90e-09;
const C6: f64 = -1.135_964_755_778_819_482_65e-11;

/// (sin x_i, cos x_i) for the `N` angles `x`, element by element.
#[inline(always)]
pub fn sin_cos_n<const N: usize>(x: [f64; N]) -> ([f64; N], [f64; N]) {
    if !x.iter().all(|v| v.abs() < 1e5) {
        let mut s = [0.0; N];
        let mut c = [0.0; N];
        for i in 0..N {
            (s[i], c[i]) = x[i].sin_cos();
        }
        return (s, c);
    }
    let mut s = [0.0; N];
    let mut c = [0.0; N];
    for i in 0..N {
        let n = (x[i] * FRAC_2_PI + ROUND_MAGIC) - ROUND_MAGIC;
        let r = (x[i] - n * PIO2_1) - n * PIO2_1T;
        let z = r * r;
        let w = z * z;
        let p = S2 + z * (S3 + z * S4) + z * w * (S5 + z * S6);
        let sr = r + z * r * (S1 + z * p);
        let q = z * (C1 + z * (C2 + z * C3)) + w * w * (C4 + z * (C5 + z * C6));
        let hz = 0.5 * z;
        let one_m = 1.0 - hz;
        let cr = one_m + (((1.0 - one_m) - hz) + z * q);
        // Quadrant: swap for odd n, negate sin for n = 2, 3 and cos for n = 1, 2.
        let quadrant = (n as i64) & 3;
        let (a, b) = if quadrant & 1 == 0 {
            (sr, cr)
        } else {
            (cr, sr)
        };
        s[i] = if quadrant >= 2 { -a } else { a };
        c[i] = if quadrant == 1 || quadrant == 2 {
            -b
        } else {
            b
        };
    }
    (s, c)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn matches_std_to_an_ulp_or_two() {
        let mut worst = 0.0_f64;
        let mut x = -40.0;
        while x < 40.0 {
            let (s, c) = sin_cos_n([x, -0.5 * x, 0.01 * x]);
            for (k, xi) in [x, -0.5 * x, 0.01 * x].into_iter().enumerate() {
                let (s0, c0) = xi.sin_cos();
                worst = worst.max((s[k] - s0).abs()).max((c[k] - c0).abs());
            }
            x += 0.000_731;
        }
        assert!(worst < 4.5e-16, "worst error {worst}");
        assert_eq!(sin_cos_n([1e300]).0[0], 1e300_f64.sin());
        assert!(sin_cos_n([f64::NAN, 0.0]).0[0].is_nan());
        assert_eq!(sin_cos_n([0.0]), ([0.0], [1.0]));
    }
}
