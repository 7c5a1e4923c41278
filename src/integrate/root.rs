//! Scalar root bracketing for event location.

/// Finds a root of `f` in `[a, b]` given `fa = f(a)` and `fb = f(b)` of opposite
/// signs (or `fb == 0`), to an interval width of `tol`.
///
/// The Illinois variant of regula falsi (Dowell & Jarratt 1971), with a bisection step
/// whenever the interpolated point lands too close to an end: superlinear on the
/// smooth dense-output polynomials it is used on, never worse than bisection.
/// Hand-written because it is fifteen lines and runs inside the integrator loop, where
/// a solver framework's executor would cost more than the evaluations.
pub fn find_root<F: FnMut(f64) -> f64>(
    mut f: F,
    mut a: f64,
    mut b: f64,
    mut fa: f64,
    mut fb: f64,
    tol: f64,
) -> f64 {
    if fb == 0.0 {
        return b;
    }
    let mut side = 0i8;
    for _ in 0..200 {
        if (b - a).abs() <= tol {
            break;
        }
        let mut c = (a * fb - b * fa) / (fb - fa);
        let w = b - a;
        if !(c > a + 0.01 * w && c < b - 0.01 * w) {
            c = 0.5 * (a + b);
        }
        let fc = f(c);
        if fc == 0.0 {
            return c;
        }
        if (fc > 0.0) == (fb > 0.0) {
            b = c;
            fb = fc;
            if side == 1 {
                fa *= 0.5;
            }
            side = 1;
        } else {
            a = c;
            fa = fc;
            if side == -1 {
                fb *= 0.5;
            }
            side = -1;
        }
    }
    // The end where f is non-positive: the event has happened there.
    if fb <= 0.0 {
        b
    } else {
        a
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn finds_cubic_root_to_tolerance() {
        let f = |x: f64| x * x * x - 2.0;
        let r = find_root(f, 0.0, 2.0, f(0.0), f(2.0), 1e-14);
        assert!((r - 2f64.cbrt()).abs() < 1e-13);
    }

    #[test]
    fn decreasing_function() {
        let f = |x: f64| 1.0 - x;
        let r = find_root(f, 0.0, 3.0, 1.0, -2.0, 1e-14);
        assert!((r - 1.0).abs() < 1e-13);
    }
}
