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
//! (∂f/∂ln rho) · N_k(h). At any altitude at most four coefficients act. The
//! spline itself is `model::bspline`'s, shared with the Mach correction.

pub use super::bspline::Basis;

/// Most coefficients a correction can have.
pub const MAX_COEFFICIENTS: usize = 48;

/// delta(h) = Σ c_k N((h − h0)/dh − k), x in km; zero coefficients (or none) mean
/// no correction.
pub type DensityCorrection = super::bspline::CubicBSpline<MAX_COEFFICIENTS>;
