//! The Dormand–Prince 5(4) pair (Dormand & Prince 1980; Hairer, Nørsett & Wanner,
//! "Solving ODEs I", §II.5 and the DOPRI5 code) with MATLAB ode45's step-size
//! control (Shampine & Reichelt 1997, "The MATLAB ODE Suite").

use super::{root::find_root, OdeSystem, Tolerances};

// Butcher tableau (Hairer's DOPRI5 coefficients).
const C2: f64 = 1.0 / 5.0;
const C3: f64 = 3.0 / 10.0;
const C4: f64 = 4.0 / 5.0;
const C5: f64 = 8.0 / 9.0;
const A21: f64 = 1.0 / 5.0;
const A31: f64 = 3.0 / 40.0;
const A32: f64 = 9.0 / 40.0;
const A41: f64 = 44.0 / 45.0;
const A42: f64 = -56.0 / 15.0;
const A43: f64 = 32.0 / 9.0;
const A51: f64 = 19372.0 / 6561.0;
const A52: f64 = -25360.0 / 2187.0;
const A53: f64 = 64448.0 / 6561.0;
const A54: f64 = -212.0 / 729.0;
const A61: f64 = 9017.0 / 3168.0;
const A62: f64 = -355.0 / 33.0;
const A63: f64 = 46732.0 / 5247.0;
const A64: f64 = 49.0 / 176.0;
const A65: f64 = -5103.0 / 18656.0;
const A71: f64 = 35.0 / 384.0;
const A73: f64 = 500.0 / 1113.0;
const A74: f64 = 125.0 / 192.0;
const A75: f64 = -2187.0 / 6784.0;
const A76: f64 = 11.0 / 84.0;
// Error estimate: 5th-order weights minus the embedded 4th-order ones.
const E1: f64 = 71.0 / 57600.0;
const E3: f64 = -71.0 / 16695.0;
const E4: f64 = 71.0 / 1920.0;
const E5: f64 = -17253.0 / 339200.0;
const E6: f64 = 22.0 / 525.0;
const E7: f64 = -1.0 / 40.0;
// Hairer's continuous extension of order 4 (DOPRI5's `contd5`).
const D1: f64 = -12715105075.0 / 11282082432.0;
const D3: f64 = 87487479700.0 / 32700410799.0;
const D4: f64 = -10690763975.0 / 1880347072.0;
const D5: f64 = 701980252875.0 / 199316789632.0;
const D6: f64 = -1453857185.0 / 822651844.0;
const D7: f64 = 69997945.0 / 29380423.0;

/// Number of dense-output coefficient vectors stored per step.
const NCOEF: usize = 5;
/// Steps a dense output has room for before it grows (a re-entry takes ~300).
const INITIAL_STEPS: usize = 512;

/// How the per-component local errors are combined into one number.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum ErrorNorm {
    /// The largest component, as MATLAB's ode45 (strictest).
    Max,
    /// The root mean square, as Hairer's DOPRI5 and scipy's RK45.
    #[default]
    Rms,
}

/// How one call to [`integrate`] is run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Settings {
    /// Error tolerances.
    pub tol: Tolerances,
    /// How component errors are combined.
    pub norm: ErrorNorm,
    /// Largest step allowed (s). ode45 defaults to a tenth of the span; we default to
    /// no limit, the error control alone decides (fewer evaluations, same accuracy).
    pub max_step_s: f64,
    /// Guard against a run that never ends.
    pub max_steps: usize,
}

impl Default for Settings {
    fn default() -> Self {
        Settings {
            tol: Tolerances::default(),
            norm: ErrorNorm::default(),
            max_step_s: f64::INFINITY,
            max_steps: 1_000_000,
        }
    }
}

/// Work counters, accumulated over calls.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Stats {
    /// Right-hand-side evaluations (what an integration costs).
    pub rhs_evaluations: usize,
    /// Accepted steps.
    pub accepted_steps: usize,
    /// Rejected steps.
    pub rejected_steps: usize,
}

impl std::ops::AddAssign for Stats {
    fn add_assign(&mut self, o: Stats) {
        self.rhs_evaluations += o.rhs_evaluations;
        self.accepted_steps += o.accepted_steps;
        self.rejected_steps += o.rejected_steps;
    }
}

/// Why an integration stopped.
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Outcome {
    /// It reached the requested end time exactly (the last step is cut to land on it).
    Reached,
    /// The event function crossed zero (from positive to non-positive) at `t`.
    Event {
        /// Event time, located on the dense output.
        t: f64,
    },
}

/// An integration that could not go on.
#[derive(Clone, Copy, Debug, PartialEq, thiserror::Error)]
pub enum IntegrateError {
    /// The step size fell below the resolution of `t`.
    #[error("step size underflow at t = {t_s} s (the equations may be singular there)")]
    StepSizeUnderflow {
        /// Where it happened.
        t_s: f64,
    },
    /// More than `Settings::max_steps` steps.
    #[error("more than {steps} steps before t = {t_s} s")]
    TooManySteps {
        /// Steps taken.
        steps: usize,
        /// Where it gave up.
        t_s: f64,
    },
    /// The flight reached a place where the model's equations are singular.
    #[error("at t = {t_s} s the flight reaches {what}, where the model's equations are singular")]
    Singular {
        /// Where.
        t_s: f64,
        /// What (e.g. "a pole").
        what: &'static str,
    },
    /// The state became NaN or infinite and no smaller step helped.
    #[error("the state is not finite at t = {t_s} s")]
    NotFinite {
        /// Where it happened.
        t_s: f64,
    },
    /// The span asked for is empty, backwards or not finite (`t_end <= t0`, e.g. a
    /// start so far out that adding the flight's length does not change it).
    #[error("cannot integrate from t = {t0_s} s to t = {t_end_s} s: the end must be after the start, both finite")]
    BadSpan {
        /// Start.
        t0_s: f64,
        /// End.
        t_end_s: f64,
    },
    /// The caller's work limit refused the integration (a fit's `Budget`).
    #[error("the work limit was reached")]
    WorkLimit,
}

/// An event function g(t, y): the integration stops where it crosses from positive to
/// non-positive.
pub type EventFn<'a> = &'a mut dyn FnMut(f64, &[f64]) -> f64;

/// Piecewise-polynomial dense output over accepted steps: the state at any time in
/// `[t_start, t_end]`, from Hairer's 4th-order continuous extension of DOPRI5
/// (local error O(h^5), the order of the embedded error estimate that controls it).
///
/// Steps of several calls may be appended one after another (one call per segment of
/// the aerodynamic schedule); at a shared boundary time the later step is used, so
/// the output is right-continuous.
#[derive(Clone, Debug, Default)]
pub struct DenseOutput {
    dim: usize,
    t_starts: Vec<f64>,
    /// 1 / step size, so that locating a time in its step is a multiplication.
    inv_steps: Vec<f64>,
    coeffs: Vec<f64>,
    t_end: f64,
}

impl DenseOutput {
    /// An empty dense output for a system of `dim` components.
    pub fn new(dim: usize) -> Self {
        DenseOutput {
            dim,
            t_starts: Vec::with_capacity(INITIAL_STEPS),
            inv_steps: Vec::with_capacity(INITIAL_STEPS),
            coeffs: Vec::with_capacity(INITIAL_STEPS * NCOEF * dim),
            t_end: f64::NAN,
        }
    }

    /// System size.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Number of stored steps.
    pub fn len(&self) -> usize {
        self.t_starts.len()
    }

    /// No step stored yet.
    pub fn is_empty(&self) -> bool {
        self.t_starts.is_empty()
    }

    /// First time covered.
    pub fn t_start(&self) -> f64 {
        self.t_starts.first().copied().unwrap_or(f64::NAN)
    }

    /// Last time covered.
    pub fn t_end(&self) -> f64 {
        self.t_end
    }

    /// Start times of the stored steps (the integrator's mesh).
    pub fn mesh(&self) -> &[f64] {
        &self.t_starts
    }

    fn step_index(&self, t: f64) -> usize {
        // The last step starting at or before t (right-continuous at boundaries).
        let i = self.t_starts.partition_point(|&ts| ts <= t);
        i.saturating_sub(1)
    }

    #[inline]
    fn theta(&self, i: usize, t: f64) -> (f64, f64) {
        let th = (t - self.t_starts[i]) * self.inv_steps[i];
        (th, 1.0 - th)
    }

    /// The state at `t` (clamped to the covered interval) written into `out`.
    pub fn eval(&self, t: f64, out: &mut [f64]) {
        let mut hint = usize::MAX;
        self.eval_with_hint(t, &mut hint, out)
    }

    /// As [`DenseOutput::eval`], starting the search for the step at `*hint` (updated):
    /// evaluating at increasing times costs O(1) per call instead of a binary search.
    pub fn eval_with_hint(&self, t: f64, hint: &mut usize, out: &mut [f64]) {
        let (i, th, th1) = self.locate(t, hint);
        let n = self.dim;
        let c = &self.coeffs[i * NCOEF * n..(i + 1) * NCOEF * n];
        let (r1, rest) = c.split_at(n);
        let (r2, rest) = rest.split_at(n);
        let (r3, rest) = rest.split_at(n);
        let (r4, r5) = rest.split_at(n);
        // The first `out.len()` components (all `dim` when `out` is that long): the
        // state alone of a run that carries sensitivities costs a sixth as much.
        let m = out.len().min(n);
        for j in 0..m {
            out[j] = contd5([r1[j], r2[j], r3[j], r4[j], r5[j]], th, th1);
        }
    }

    /// As [`DenseOutput::eval_with_hint`], but only the components j with
    /// `j % period` in `lo..hi` (the others of `out` are left as they are): the
    /// position rows of a fit without sensitivities need three of its six states.
    pub fn eval_strided(
        &self,
        t: f64,
        hint: &mut usize,
        out: &mut [f64],
        period: usize,
        lo: usize,
        hi: usize,
    ) {
        let m = out.len().min(self.dim);
        let bases = (0..m).step_by(period.max(1));
        self.eval_spans(t, hint, out, bases.map(|b| (b + lo, b + lo, hi - lo)));
    }

    /// Components `src .. src + len` into `out[dst .. dst + len]` for each
    /// `(src, dst, len)` of `spans` (cut at the system's size and at `out`'s),
    /// the others of `out` left as they are: a fit reads the state and the
    /// sensitivities of the columns its Jacobian needs, in runs of whole blocks
    /// of six (contiguous, so the loop is vectorized: cheaper than the three of
    /// six components a position row reads, one by one), from a dense output
    /// that may hold a part of the columns (`fit::evaluate`'s parts), into the
    /// whole system's layout.
    pub fn eval_spans(
        &self,
        t: f64,
        hint: &mut usize,
        out: &mut [f64],
        spans: impl Iterator<Item = (usize, usize, usize)>,
    ) {
        let (i, th, th1) = self.locate(t, hint);
        let n = self.dim;
        let c = &self.coeffs[i * NCOEF * n..(i + 1) * NCOEF * n];
        for (src, dst, len) in spans {
            let len = len
                .min(n.saturating_sub(src))
                .min(out.len().saturating_sub(dst));
            let o = &mut out[dst..dst + len];
            let r = |k: usize| &c[k * n + src..k * n + src + len];
            let (r1, r2, r3, r4, r5) = (r(0), r(1), r(2), r(3), r(4));
            for j in 0..len {
                o[j] = contd5([r1[j], r2[j], r3[j], r4[j], r5[j]], th, th1);
            }
        }
    }

    /// The first `N` components of the state at `t` (clamped to the covered
    /// interval), as [`DenseOutput::eval_with_hint`]; the fixed size lets the
    /// compiler unroll and vectorize the polynomial.
    ///
    /// # Panics
    /// If `N` exceeds the system size.
    #[inline]
    pub fn eval_array<const N: usize>(&self, t: f64, hint: &mut usize) -> [f64; N] {
        assert!(N <= self.dim, "more components than the system has");
        let (i, th, th1) = self.locate(t, hint);
        let n = self.dim;
        let c = &self.coeffs[i * NCOEF * n..(i + 1) * NCOEF * n];
        let part =
            |k: usize| -> &[f64; N] { c[k * n..k * n + N].try_into().expect("slice of length N") };
        let (r1, r2, r3, r4, r5) = (part(0), part(1), part(2), part(3), part(4));
        let mut out = [0.0; N];
        for j in 0..N {
            out[j] = contd5([r1[j], r2[j], r3[j], r4[j], r5[j]], th, th1);
        }
        out
    }

    /// The step holding `t` (clamped to the covered interval), found from `*hint`
    /// (updated), and θ, 1 − θ there.
    #[inline]
    fn locate(&self, t: f64, hint: &mut usize) -> (usize, f64, f64) {
        let t = t.clamp(self.t_start(), self.t_end);
        let i = self.step_near(t, *hint);
        *hint = i;
        let (th, th1) = self.theta(i, t);
        (i, th, th1)
    }

    /// The step holding `t`, searched forward from `hint` (binary search when `t`
    /// lies before it).
    #[inline]
    fn step_near(&self, t: f64, hint: usize) -> usize {
        let mut i = hint;
        if i >= self.t_starts.len() || self.t_starts[i] > t {
            i = self.step_index(t);
        } else {
            while i + 1 < self.t_starts.len() && self.t_starts[i + 1] <= t {
                i += 1;
            }
        }
        i
    }

    /// One component of the state at `t`.
    pub fn eval_component(&self, t: f64, j: usize) -> f64 {
        let t = t.clamp(self.t_start(), self.t_end);
        let i = self.step_index(t);
        let (th, th1) = self.theta(i, t);
        let n = self.dim;
        let b = i * NCOEF * n;
        let c = |k: usize| self.coeffs[b + k * n + j];
        contd5([c(0), c(1), c(2), c(3), c(4)], th, th1)
    }

    /// Appends one accepted step from `t` to `t + h`: Hairer's `contd5` coefficients,
    /// all five in one pass over the components.
    #[inline(always)]
    fn push<B: StateBuf>(&mut self, t: f64, h: f64, y: &[f64], ynew: &[f64], k: &[B; 7]) {
        let n = y.len();
        // Checked in every build (the tests run in release mode): one comparison a
        // step of seven right-hand sides.
        assert_eq!(n, self.dim, "a step of another system's size");
        self.t_starts.push(t);
        self.inv_steps.push(1.0 / h);
        self.t_end = t + h;
        let ynew = &ynew[..n];
        let [k0, _, k2, k3, k4, k5, k6] = k;
        let (k0, k2, k3, k4, k5, k6) = (
            &k0.as_ref()[..n],
            &k2.as_ref()[..n],
            &k3.as_ref()[..n],
            &k4.as_ref()[..n],
            &k5.as_ref()[..n],
            &k6.as_ref()[..n],
        );
        let base = self.coeffs.len();
        self.coeffs.resize(base + NCOEF * n, 0.0);
        let c = &mut self.coeffs[base..];
        let (r1, rest) = c.split_at_mut(n);
        let (r2, rest) = rest.split_at_mut(n);
        let (r3, rest) = rest.split_at_mut(n);
        let (r4, r5) = rest.split_at_mut(n);
        let r5 = &mut r5[..n];
        for j in 0..n {
            let dy = ynew[j] - y[j];
            let hk0 = h * k0[j] - dy;
            r1[j] = y[j];
            r2[j] = dy;
            r3[j] = hk0;
            r4[j] = dy - h * k6[j] - hk0;
            r5[j] =
                h * (D1 * k0[j] + D3 * k2[j] + D4 * k3[j] + D5 * k4[j] + D6 * k5[j] + D7 * k6[j]);
        }
    }

    /// Ends the output at `t` (inside the last step), after an event.
    fn truncate_at(&mut self, t: f64) {
        self.t_end = t;
    }
}

/// One state vector's storage inside the stepper.
///
/// The bare states of this crate's two systems run on arrays, `[f64; 9]` (the flight
/// of docs/model.md) and `[f64; 6]` (the fit's model without sensitivities: its central
/// differences and its Monte-Carlo impact flights). With the size known at compile time
/// every stage loop is unrolled and vectorized, the bounds checks vanish and the
/// right-hand side is inlined between them, so each stage starts as soon as its
/// inputs are ready (the integration is latency-bound: every stage waits for the
/// previous derivative). Any other size (the variational runs, 6 + 6·p) runs on
/// `Vec<f64>`: the same code, monomorphized three times.
trait StateBuf: Clone + AsRef<[f64]> + AsMut<[f64]> {
    fn zeros(n: usize) -> Self;
}

impl<const N: usize> StateBuf for [f64; N] {
    #[inline]
    fn zeros(n: usize) -> Self {
        assert_eq!(n, N, "a fixed-size state of another size");
        [0.0; N]
    }
}

impl StateBuf for Vec<f64> {
    #[inline]
    fn zeros(n: usize) -> Self {
        vec![0.0; n]
    }
}

/// Hairer's continuous extension at θ (θ1 = 1 − θ) from one component's five
/// coefficients: r1 + θ (r2 + θ1 (r3 + θ (r4 + θ1 r5))).
#[inline(always)]
fn contd5(r: [f64; NCOEF], th: f64, th1: f64) -> f64 {
    r[0] + th * (r[1] + th1 * (r[2] + th * (r[3] + th1 * r[4])))
}

/// Integrates `sys` from `t0` with state `y` (overwritten with the final state) until
/// `t_end`, or until `event(t, y)` crosses from positive to non-positive, whichever
/// comes first. Accepted steps are appended to `dense`; work is added to `stats`.
///
/// Each call is a fresh start (ode45's initial step, new first-same-as-last stage):
/// calling it once per schedule segment is the restart at every switch time, and a
/// run spliced from two calls is bit-identical to one call per piece.
///
/// The event is located on the dense output of the step where it changes sign, to
/// `max(1e-12, 4 ε |t|)` seconds; the final state is the dense output there.
#[allow(clippy::too_many_arguments)]
pub fn integrate<S: OdeSystem + ?Sized>(
    sys: &S,
    t0: f64,
    y: &mut [f64],
    t_end: f64,
    settings: &Settings,
    event: Option<EventFn<'_>>,
    dense: &mut DenseOutput,
    stats: &mut Stats,
) -> Result<Outcome, IntegrateError> {
    let n = sys.dim();
    assert_eq!(y.len(), n, "state length must equal the system size");
    assert_eq!(
        dense.dim(),
        n,
        "dense output size must equal the system size"
    );
    if !(t0.is_finite() && t_end.is_finite() && t_end > t0) {
        return Err(IntegrateError::BadSpan {
            t0_s: t0,
            t_end_s: t_end,
        });
    }
    match n {
        9 => integrate_on::<S, [f64; 9]>(sys, t0, y, t_end, settings, event, dense, stats),
        6 => integrate_on::<S, [f64; 6]>(sys, t0, y, t_end, settings, event, dense, stats),
        _ => integrate_on::<S, Vec<f64>>(sys, t0, y, t_end, settings, event, dense, stats),
    }
}

/// [`integrate`] on state vectors stored as `B`.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn integrate_on<S: OdeSystem + ?Sized, B: StateBuf>(
    sys: &S,
    t0: f64,
    y_io: &mut [f64],
    t_end: f64,
    settings: &Settings,
    mut event: Option<EventFn<'_>>,
    dense: &mut DenseOutput,
    stats: &mut Stats,
) -> Result<Outcome, IntegrateError> {
    let n = y_io.len();
    let ne = sys.error_dim().min(n);
    let rtol = settings.tol.rel;
    let atol = settings.tol.abs;
    let mut y = B::zeros(n);
    y.as_mut().copy_from_slice(y_io);
    let mut k: [B; 7] = std::array::from_fn(|_| B::zeros(n));
    let mut ytmp = B::zeros(n);
    let mut ynew = B::zeros(n);
    let mut t = t0;

    sys.rhs(t, y.as_ref(), k[0].as_mut());
    stats.rhs_evaluations += 1;
    let mut g_old = event.as_mut().map(|g| g(t, y.as_ref())).unwrap_or(1.0);

    // Initial step, as ode45: bounded by the span, and by 0.8 rtol^(1/5) over the
    // largest relative rate of change.
    let hmax = settings.max_step_s.min(t_end - t0);
    let threshold = atol / rtol;
    let rh = y.as_ref()[..ne]
        .iter()
        .zip(&k[0].as_ref()[..ne])
        .map(|(yi, fi)| (fi / yi.abs().max(threshold)).abs())
        .fold(0.0, f64::max)
        / (0.8 * rtol.powf(0.2));
    let mut h = hmax;
    if h * rh > 1.0 {
        h = 1.0 / rh;
    }
    h = h.max(16.0 * f64::EPSILON * t.abs());
    // The error measure m and the exponent that turns it into err^(1/5): the RMS
    // norm is kept squared (m = err², so err^(1/5) = m^(1/10), no square root).
    let exponent = match settings.norm {
        ErrorNorm::Max => 0.2,
        ErrorNorm::Rms => 0.1,
    };

    let mut steps = 0usize;
    loop {
        let hmin = 16.0 * f64::EPSILON * t.abs().max(f64::MIN_POSITIVE);
        h = h.min(hmax).max(hmin);
        let mut last = false;
        if 1.1 * h >= t_end - t {
            h = t_end - t;
            last = true;
        }
        let mut no_failed = true;
        let m = loop {
            steps += 1;
            if steps > settings.max_steps {
                return Err(IntegrateError::TooManySteps { steps, t_s: t });
            }
            stages(sys, t, h, &y, &mut k, &mut ytmp, &mut ynew);
            stats.rhs_evaluations += 6;
            // Spelled out for ne = n so that a fixed-size state keeps a fixed-size loop.
            let m = if ne == y.as_ref().len() {
                error_measure(
                    settings.norm,
                    h,
                    &y,
                    &ynew,
                    &k,
                    y.as_ref().len(),
                    rtol,
                    atol,
                )
            } else {
                error_measure(settings.norm, h, &y, &ynew, &k, ne, rtol, atol)
            };
            if m <= 1.0 {
                break m;
            }
            stats.rejected_steps += 1;
            if h <= hmin {
                return Err(if m.is_finite() {
                    IntegrateError::StepSizeUnderflow { t_s: t }
                } else {
                    IntegrateError::NotFinite { t_s: t }
                });
            }
            h = if no_failed && m.is_finite() {
                (h * (0.8 * m.powf(-exponent)).max(0.1)).max(hmin)
            } else {
                (0.5 * h).max(hmin)
            };
            no_failed = false;
            last = false;
        };
        stats.accepted_steps += 1;
        dense.push(t, h, y.as_ref(), ynew.as_ref(), &k);
        let t_new = if last { t_end } else { t + h };

        if let Some(g) = event.as_mut() {
            let g_new = g(t_new, ynew.as_ref());
            if g_old > 0.0 && g_new <= 0.0 {
                let tol = 1e-12_f64.max(4.0 * f64::EPSILON * t_new.abs());
                let mut buf = B::zeros(n);
                let te = find_root(
                    |tt| {
                        dense.eval(tt, buf.as_mut());
                        g(tt, buf.as_ref())
                    },
                    t,
                    t_new,
                    g_old,
                    g_new,
                    tol,
                );
                dense.truncate_at(te);
                dense.eval(te, y_io);
                return Ok(Outcome::Event { t: te });
            }
            g_old = g_new;
        }

        std::mem::swap(&mut y, &mut ynew);
        k.swap(0, 6); // first same as last
        t = t_new;
        if last {
            y_io.copy_from_slice(y.as_ref());
            return Ok(Outcome::Reached);
        }
        if no_failed {
            let temp = 1.25 * m.powf(exponent);
            h = if temp > 0.2 { h / temp } else { 5.0 * h };
        }
    }
}

/// The six new stages of one step from (t, y) with size h; k[0] holds f(t, y) on
/// entry, k[6] holds f(t + h, ynew) on exit.
///
/// Each stage sums the terms of the older stages first and adds the newest one
/// last: only that last product waits for the right-hand side just evaluated.
#[inline(always)]
fn stages<S: OdeSystem + ?Sized, B: StateBuf>(
    sys: &S,
    t: f64,
    h: f64,
    y: &B,
    k: &mut [B; 7],
    ytmp: &mut B,
    ynew: &mut B,
) {
    let [k0, k1, k2, k3, k4, k5, k6] = k;
    let (y, ytmp, ynew) = (y.as_ref(), ytmp.as_mut(), ynew.as_mut());
    let n = y.len();
    let k0 = &k0.as_ref()[..n];
    for j in 0..n {
        ytmp[j] = y[j] + (h * A21) * k0[j];
    }
    sys.rhs(t + C2 * h, ytmp, k1.as_mut());
    let k1 = &k1.as_ref()[..n];
    for j in 0..n {
        ytmp[j] = (y[j] + h * (A31 * k0[j])) + (h * A32) * k1[j];
    }
    sys.rhs(t + C3 * h, ytmp, k2.as_mut());
    let k2 = &k2.as_ref()[..n];
    for j in 0..n {
        ytmp[j] = (y[j] + h * (A41 * k0[j] + A42 * k1[j])) + (h * A43) * k2[j];
    }
    sys.rhs(t + C4 * h, ytmp, k3.as_mut());
    let k3 = &k3.as_ref()[..n];
    for j in 0..n {
        ytmp[j] = (y[j] + h * (A51 * k0[j] + A52 * k1[j] + A53 * k2[j])) + (h * A54) * k3[j];
    }
    sys.rhs(t + C5 * h, ytmp, k4.as_mut());
    let k4 = &k4.as_ref()[..n];
    for j in 0..n {
        ytmp[j] = (y[j] + h * (A61 * k0[j] + A62 * k1[j] + A63 * k2[j] + A64 * k3[j]))
            + (h * A65) * k4[j];
    }
    sys.rhs(t + h, ytmp, k5.as_mut());
    let k5 = &k5.as_ref()[..n];
    for j in 0..n {
        ynew[j] = (y[j] + h * (A71 * k0[j] + A73 * k2[j] + A74 * k3[j] + A75 * k4[j]))
            + (h * A76) * k5[j];
    }
    sys.rhs(t + h, ynew, k6.as_mut());
}

/// The local error measure over the first `ne` components, scaled so that 1 is the
/// acceptance limit: with r_j = |h Σ e_i k_ij| / max(rtol · max(|y_j|, |ynew_j|), atol),
/// max_j r_j (ode45) or the mean of r_j² (the square of DOPRI5's and scipy's RMS
/// norm; kept squared, see [`integrate_on`]).
///
/// The scales and the terms of the first six stages do not wait for the last
/// derivative; only `h e_7 k_7` does.
#[allow(clippy::too_many_arguments)]
#[inline(always)]
fn error_measure<B: StateBuf>(
    norm: ErrorNorm,
    h: f64,
    y: &B,
    ynew: &B,
    k: &[B; 7],
    ne: usize,
    rtol: f64,
    atol: f64,
) -> f64 {
    let (y, ynew) = (&y.as_ref()[..ne], &ynew.as_ref()[..ne]);
    let [k0, _, k2, k3, k4, k5, k6] = k;
    let (k0, k2, k3, k4, k5, k6) = (
        &k0.as_ref()[..ne],
        &k2.as_ref()[..ne],
        &k3.as_ref()[..ne],
        &k4.as_ref()[..ne],
        &k5.as_ref()[..ne],
        &k6.as_ref()[..ne],
    );
    // Four partial accumulators: a short dependency chain, in a fixed order.
    let mut acc = [0.0_f64; 4];
    for j in 0..ne {
        let inv_scale = 1.0 / (rtol * y[j].abs().max(ynew[j].abs())).max(atol);
        let e =
            h * (E1 * k0[j] + E3 * k2[j] + E4 * k3[j] + E5 * k4[j] + E6 * k5[j]) + (h * E7) * k6[j];
        let r = (e * inv_scale).abs();
        let a = &mut acc[j % 4];
        match norm {
            // f64::max drops a NaN; adding 0·(r + a) keeps it sticky (NaN rejects).
            ErrorNorm::Max => *a = a.max(r) + 0.0 * (r + *a),
            ErrorNorm::Rms => *a += r * r,
        }
    }
    match norm {
        ErrorNorm::Max => {
            let m = acc[0].max(acc[1]).max(acc[2].max(acc[3]));
            m + 0.0 * (acc[0] + acc[1] + acc[2] + acc[3])
        }
        ErrorNorm::Rms => ((acc[0] + acc[1]) + (acc[2] + acc[3])) / ne as f64,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// y' = -y: the exact solution is exp(-t).
    struct Decay;
    impl OdeSystem for Decay {
        fn dim(&self) -> usize {
            1
        }
        fn rhs(&self, _t: f64, y: &[f64], d: &mut [f64]) {
            d[0] = -y[0];
        }
    }

    /// Harmonic oscillator, y'' = -y.
    struct Oscillator;
    impl OdeSystem for Oscillator {
        fn dim(&self) -> usize {
            2
        }
        fn rhs(&self, _t: f64, y: &[f64], d: &mut [f64]) {
            d[0] = y[1];
            d[1] = -y[0];
        }
    }

    fn run<S: OdeSystem>(sys: &S, y0: &[f64], t_end: f64, rel: f64) -> (Vec<f64>, DenseOutput) {
        let mut y = y0.to_vec();
        let mut dense = DenseOutput::new(sys.dim());
        let mut stats = Stats::default();
        let s = Settings {
            tol: Tolerances {
                rel,
                abs: rel * 1e-3,
            },
            ..Settings::default()
        };
        let out = integrate(sys, 0.0, &mut y, t_end, &s, None, &mut dense, &mut stats).unwrap();
        assert_eq!(out, Outcome::Reached);
        (y, dense)
    }

    #[test]
    fn exponential_decay_error_follows_tolerance() {
        let mut last = f64::INFINITY;
        for rel in [1e-5, 1e-7, 1e-9, 1e-11] {
            let (y, _) = run(&Decay, &[1.0], 10.0, rel);
            let err = (y[0] - (-10.0_f64).exp()).abs() / (-10.0_f64).exp();
            assert!(err < 100.0 * rel, "rel {rel}: error {err}");
            assert!(err < last, "error must shrink with the tolerance");
            last = err;
        }
    }

    #[test]
    fn lands_exactly_on_end_time() {
        let (_, dense) = run(&Oscillator, &[1.0, 0.0], 7.3, 1e-8);
        assert_eq!(dense.t_end(), 7.3);
    }

    #[test]
    fn dense_output_is_accurate_between_steps() {
        let (_, dense) = run(&Oscillator, &[1.0, 0.0], 20.0, 1e-10);
        assert!(dense.len() > 10);
        let mut y = [0.0; 2];
        let mut worst = 0.0_f64;
        for i in 0..2000 {
            let t = 20.0 * i as f64 / 1999.0;
            dense.eval(t, &mut y);
            worst = worst
                .max((y[0] - t.cos()).abs())
                .max((y[1] + t.sin()).abs());
            assert!((dense.eval_component(t, 0) - y[0]).abs() < 1e-15);
        }
        assert!(worst < 1e-8, "dense output error {worst}");
    }

    #[test]
    fn event_is_located_on_dense_output() {
        // cos(t) first crosses zero at pi/2.
        let mut y = vec![1.0, 0.0];
        let mut dense = DenseOutput::new(2);
        let mut stats = Stats::default();
        let s = Settings {
            tol: Tolerances {
                rel: 1e-10,
                abs: 1e-13,
            },
            ..Settings::default()
        };
        let mut g = |_t: f64, y: &[f64]| y[0];
        let out = integrate(
            &Oscillator,
            0.0,
            &mut y,
            10.0,
            &s,
            Some(&mut g),
            &mut dense,
            &mut stats,
        )
        .unwrap();
        let Outcome::Event { t } = out else {
            panic!("no event")
        };
        assert!((t - std::f64::consts::FRAC_PI_2).abs() < 1e-9, "{t}");
        assert!(y[0].abs() < 1e-12);
        assert_eq!(dense.t_end(), t);
        assert_eq!(
            stats.rhs_evaluations,
            1 + 6 * (stats.accepted_steps + stats.rejected_steps)
        );
    }
}
