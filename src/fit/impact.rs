//! Impact-point prediction from a fit: where and when the fitted flight reaches the
//! ground if it does not maneuver again, with its uncertainty.
//!
//! The fitted parameters are flown to the ground of the fit's altitude datum (the
//! model's sphere, or the WGS-84 ellipsoid) with the last fitted
//! segment's L/D and CD held to the ground. The spread of the impact (time, local north,
//! local east) is propagated from the fit's covariance two ways:
//!
//! - **linearized**: the Jacobian J of (t, north, east) with respect to the free
//!   columns by central differences (physical units, one pair of flights per column,
//!   in parallel), and the covariance J C Jᵀ;
//! - **Monte-Carlo**: `samples` parameter vectors θ̂ + L z, with L the Cholesky factor
//!   of C (or V √max(Λ, 0) from its eigen-decomposition when C is not positive
//!   definite) and z ~ N(0, I) from `ChaCha8Rng::seed_from_u64(seed)`, each flown to
//!   the ground; the sample mean and covariance (n − 1 denominator). A switch time
//!   whose profile-likelihood interval (`fit::profile`) differs from the curvature's
//!   by more than 30 % is drawn from the profile instead: the draw's deviate
//!   u = (θ_k − θ̂_k)/σ_k becomes θ̂_k + u σ₋ (u < 0) or θ̂_k + u σ₊, the split
//!   normal with the profile's 95 % ends, so that the other drivers keep their
//!   correlation with it.
//!
//! Every random number is drawn sequentially before the parallel part and every sum
//! is taken in sample order, so the result is the same, bit for bit, whatever the
//! number of threads.
//!
//! Local coordinates of a point (lat, lon) relative to the nominal (lat₀, lon₀):
//! north = R (lat − lat₀), east = R cos(lat₀) wrap(lon − lon₀), R the model's Earth
//! radius (the ground is h = 0), in km.

use nalgebra::{DMatrix, DVector};
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use rayon::prelude::*;

use super::params::{scale, ModelParams};
use super::result::FitResult;
use crate::geodesy::wrap_angle_rad;
use crate::integrate::IntegrateError;
use crate::model::state::idx;
use crate::trajectory::EndReason;

/// The 95 % quantile of the chi-square distribution with 2 degrees of freedom,
/// −2 ln(0.05) = 5.991: the squared Mahalanobis radius of a 95 % ellipse.
pub const CHI2_2DOF_95: f64 = 5.991_464_547_107_979;

/// How long after the first track time a flight may take to reach the ground before
/// it counts as a skip-out (s): one day.
pub const IMPACT_HORIZON_S: f64 = 86_400.0;

/// Default central-difference step of the linearized Jacobian, as a fraction of each
/// column's natural scale ([`scale`]: 1 m/s, 0.1 mrad, 50 m, 1e-5 rad, 1 % of CD,
/// 1 s).
pub const DEFAULT_STEP_FRACTION: f64 = 1e-1;

/// The assumption every prediction makes, as reported.
pub const ASSUMPTION: &str =
    "no further maneuver after the last track time: the last fitted segment's L/D and CD hold to the ground";

/// A predicted impact: the nominal point and time, and their spread (the report's
/// `impact`, and in the run log's `reentry.Impact`, `runlog::ImpactMessage`).
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
pub struct ImpactPrediction {
    /// What the prediction assumes ([`ASSUMPTION`]).
    pub assumption: String,
    /// Nominal impact time (s, the track's time scale).
    pub t_s: f64,
    /// The nominal impact time in UTC, when the track gave UTC times.
    #[serde(deserialize_with = "crate::messages::present")]
    #[schemars(with = "crate::messages::Nullable<String>")]
    pub time_utc: Option<String>,
    /// Nominal impact latitude (deg, geocentric on the model's sphere).
    pub lat_deg: f64,
    /// Nominal impact longitude (deg, in (−180, 180]).
    pub lon_deg: f64,
    /// WGS-84 geodetic latitude of the nominal impact (deg), when the fit's ground is
    /// the ellipsoid (`--geodetic wgs84`); `lat_deg` is geocentric.
    #[serde(deserialize_with = "crate::messages::present")]
    #[schemars(with = "crate::messages::Nullable<f64>")]
    pub lat_geodetic_deg: Option<f64>,
    /// Spread from the fit's covariance through the linearized map J C Jᵀ.
    pub linearized: ImpactSpread,
    /// Spread of the Monte-Carlo draws; None when `samples` is 0 or fewer than two
    /// draws reached the ground.
    #[serde(deserialize_with = "crate::messages::present")]
    #[schemars(with = "crate::messages::Nullable<ImpactSpread>")]
    pub monte_carlo: Option<ImpactSpread>,
    /// Monte-Carlo draws requested.
    pub samples: usize,
    /// Seed of the ChaCha8 generator of the draws.
    pub seed: u64,
    /// Draws that did not reach the ground (skip-out past [`IMPACT_HORIZON_S`],
    /// integration error) or were rejected (unordered switch times, CD ≤ 0, speed
    /// ≤ 0, not finite); excluded from the statistics.
    pub failed_samples: usize,
}

/// Spread of the impact (time and local north/east) around the nominal.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
pub struct ImpactSpread {
    /// 1-sigma of the impact time (s).
    pub sigma_t_s: f64,
    /// 1-sigma of the local north offset (km).
    pub sigma_north_km: f64,
    /// 1-sigma of the local east offset (km).
    pub sigma_east_km: f64,
    /// Correlation of north and east (0 when either sigma is 0).
    pub corr_north_east: f64,
    /// Mean north offset from the nominal (km; 0 for the linearized spread).
    pub mean_north_km: f64,
    /// Mean east offset from the nominal (km; 0 for the linearized spread).
    pub mean_east_km: f64,
    /// Mean impact-time offset from the nominal (s; 0 for the linearized spread).
    pub mean_t_s: f64,
    /// The 95 % ellipse (chi-square 2 dof, k² = 5.991) of north/east, centred on the
    /// nominal plus (`mean_north_km`, `mean_east_km`).
    pub ellipse_95: Ellipse,
}

impl ImpactSpread {
    /// North/east covariance (km²): (c_nn, c_ne, c_ee).
    pub fn cov_north_east_km2(&self) -> (f64, f64, f64) {
        let (sn, se) = (self.sigma_north_km, self.sigma_east_km);
        (sn * sn, self.corr_north_east * sn * se, se * se)
    }

    /// Whether the point at (`north_km`, `east_km`) from the nominal lies inside the
    /// 95 % ellipse (centred on the mean).
    pub fn contains_95(&self, north_km: f64, east_km: f64) -> bool {
        self.ellipse_95
            .contains(self.mean_north_km, self.mean_east_km, north_km, east_km)
    }

    /// Squared Mahalanobis distance of (`north_km`, `east_km`) from the mean under
    /// the north/east covariance (∞ outside a degenerate ellipse's line, NaN if not
    /// finite); a point is inside the 95 % ellipse when it is ≤ [`CHI2_2DOF_95`].
    pub fn mahalanobis2(&self, north_km: f64, east_km: f64) -> f64 {
        let (a, b, c) = self.cov_north_east_km2();
        mahalanobis2(
            a,
            b,
            c,
            north_km - self.mean_north_km,
            east_km - self.mean_east_km,
        )
    }

    fn from_cov3(cov: &[[f64; 3]; 3], mean: [f64; 3]) -> ImpactSpread {
        let sd = |i: usize| cov[i][i].max(0.0).sqrt();
        let (st, sn, se) = (sd(0), sd(1), sd(2));
        let corr = if sn > 0.0 && se > 0.0 {
            (cov[1][2] / (sn * se)).clamp(-1.0, 1.0)
        } else {
            0.0
        };
        ImpactSpread {
            sigma_t_s: st,
            sigma_north_km: sn,
            sigma_east_km: se,
            corr_north_east: corr,
            mean_north_km: mean[1],
            mean_east_km: mean[2],
            mean_t_s: mean[0],
            ellipse_95: Ellipse::from_cov(cov[1][1], cov[1][2], cov[2][2], CHI2_2DOF_95),
        }
    }
}

/// An ellipse in local north/east (km), by its semi-axes and the azimuth of its
/// major axis.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize, schemars::JsonSchema)]
pub struct Ellipse {
    /// Semi-major axis (km).
    #[serde(deserialize_with = "crate::messages::number_or_null")]
    #[schemars(with = "crate::messages::Nullable<f64>")]
    pub semi_major_km: f64,
    /// Semi-minor axis (km).
    #[serde(deserialize_with = "crate::messages::number_or_null")]
    #[schemars(with = "crate::messages::Nullable<f64>")]
    pub semi_minor_km: f64,
    /// Azimuth of the major axis, clockwise from north (deg, in [0, 180)).
    #[serde(deserialize_with = "crate::messages::number_or_null")]
    #[schemars(with = "crate::messages::Nullable<f64>")]
    pub major_axis_azimuth_deg: f64,
}

impl Ellipse {
    /// The ellipse { x : xᵀ C⁻¹ x ≤ k² } of the 2 × 2 north/east covariance
    /// C = [[c_nn, c_ne], [c_ne, c_ee]] (km²): semi-axes √(k² λ) for the eigenvalues
    /// λ = (c_nn + c_ee)/2 ± √(((c_nn − c_ee)/2)² + c_ne²) (negative ones clipped to
    /// 0), major axis at azimuth ½ atan2(2 c_ne, c_nn − c_ee). Use `k2` =
    /// [`CHI2_2DOF_95`] for 95 %. Not-finite input gives NaN fields.
    pub fn from_cov(c_nn: f64, c_ne: f64, c_ee: f64, k2: f64) -> Ellipse {
        if ![c_nn, c_ne, c_ee, k2].iter().all(|v| v.is_finite()) {
            return Ellipse {
                semi_major_km: f64::NAN,
                semi_minor_km: f64::NAN,
                major_axis_azimuth_deg: f64::NAN,
            };
        }
        let mid = 0.5 * (c_nn + c_ee);
        let rad = (0.5 * (c_nn - c_ee)).hypot(c_ne);
        let (l1, l2) = ((mid + rad).max(0.0), (mid - rad).max(0.0));
        let k2 = k2.max(0.0);
        let az = if rad > 0.0 {
            0.5 * (2.0 * c_ne).atan2(c_nn - c_ee)
        } else {
            0.0 // a circle (or a point): any axis; north by convention
        };
        let mut az_deg = az.to_degrees().rem_euclid(180.0);
        if az_deg >= 180.0 {
            az_deg = 0.0;
        }
        Ellipse {
            semi_major_km: (k2 * l1).sqrt(),
            semi_minor_km: (k2 * l2).sqrt(),
            major_axis_azimuth_deg: if az_deg.is_finite() { az_deg } else { f64::NAN },
        }
    }

    /// Whether (`north_km`, `east_km`) lies inside (or on) the ellipse centred on
    /// (`center_north_km`, `center_east_km`): (u/a)² + (w/b)² ≤ 1 along the axes. A
    /// degenerate ellipse (b = 0) contains only its major-axis segment.
    pub fn contains(
        &self,
        center_north_km: f64,
        center_east_km: f64,
        north_km: f64,
        east_km: f64,
    ) -> bool {
        let (dn, de) = (north_km - center_north_km, east_km - center_east_km);
        let th = self.major_axis_azimuth_deg.to_radians();
        let (s, c) = th.sin_cos();
        let u = dn * c + de * s; // along the major axis
        let w = -dn * s + de * c; // along the minor axis
        let (a, b) = (self.semi_major_km, self.semi_minor_km);
        // u² b² + w² a² ≤ a² b², which also holds for b = 0 (then w must be 0).
        let lhs = u * u * b * b + w * w * a * a;
        let rhs = a * a * b * b;
        if b > 0.0 {
            lhs <= rhs
        } else {
            w == 0.0 && u.abs() <= a
        }
    }

    /// The outline as `n_points` (north, east) offsets from the centre in km (first
    /// vertex on the major axis, not repeated): north = u cos az − w sin az, east =
    /// u sin az + w cos az with (u, w) = (a cos φ, b sin φ).
    pub fn outline_km(&self, n_points: usize) -> Vec<(f64, f64)> {
        let (s, c) = self.major_axis_azimuth_deg.to_radians().sin_cos();
        (0..n_points)
            .map(|i| {
                let phi = std::f64::consts::TAU * i as f64 / n_points as f64;
                let (sp, cp) = phi.sin_cos();
                let (u, w) = (self.semi_major_km * cp, self.semi_minor_km * sp);
                (u * c - w * s, u * s + w * c)
            })
            .collect()
    }

    /// The outline as `n_points` (latitude, longitude) vertices in degrees (first
    /// vertex, on the major axis, not repeated), around the centre
    /// (`center_lat_deg`, `center_lon_deg`) on a sphere of `radius_km`: lat = lat₀ +
    /// n / R, lon = lon₀ + e / (R cos lat₀), longitudes wrapped into (−180, 180].
    /// Empty if `n_points` is 0 or the radius or centre is not usable.
    pub fn outline(
        &self,
        center_lat_deg: f64,
        center_lon_deg: f64,
        radius_km: f64,
        n_points: usize,
    ) -> Vec<(f64, f64)> {
        let lat0 = center_lat_deg.to_radians();
        let coslat = lat0.cos();
        if n_points == 0
            || radius_km.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater)
            || !radius_km.is_finite()
            || coslat.partial_cmp(&0.0) != Some(std::cmp::Ordering::Greater)
            || !center_lon_deg.is_finite()
        {
            return Vec::new();
        }
        self.outline_km(n_points)
            .into_iter()
            .map(|(n, e)| {
                let lat = lat0 + n / radius_km;
                let lon = center_lon_deg.to_radians() + e / (radius_km * coslat);
                (lat.to_degrees(), wrap_angle_rad(lon).to_degrees())
            })
            .collect()
    }
}

/// Squared Mahalanobis distance of (dn, de) under [[a, b], [b, c]] (pseudo-inverse
/// for a singular matrix: ∞ off its range).
fn mahalanobis2(a: f64, b: f64, c: f64, dn: f64, de: f64) -> f64 {
    let det = a * c - b * b;
    let tr = a + c;
    if !(det.is_finite() && tr.is_finite()) {
        return f64::NAN;
    }
    if det > 1e-14 * tr * tr && det > 0.0 {
        (c * dn * dn - 2.0 * b * dn * de + a * de * de) / det
    } else if tr > 0.0 {
        // Rank one: C = tr · v vᵀ with v the unit range direction.
        let (vn, ve) = if a >= c { (a, b) } else { (b, c) };
        let norm = vn.hypot(ve);
        let (vn, ve) = (vn / norm, ve / norm);
        let along = dn * vn + de * ve;
        let off = -dn * ve + de * vn;
        if off.abs() > 1e-12 * (dn.abs() + de.abs()) {
            f64::INFINITY
        } else {
            along * along / tr
        }
    } else if dn == 0.0 && de == 0.0 {
        0.0
    } else {
        f64::INFINITY
    }
}

/// Local (north, east) offsets (km) of (`lat_deg`, `lon_deg`) from (`lat0_deg`,
/// `lon0_deg`) on a sphere of `radius_km`: north = R (lat − lat₀), east = R cos(lat₀)
/// wrap(lon − lon₀), with the longitude difference wrapped into (−π, π].
pub fn local_north_east_km(
    lat0_deg: f64,
    lon0_deg: f64,
    lat_deg: f64,
    lon_deg: f64,
    radius_km: f64,
) -> (f64, f64) {
    north_east_rad(
        lat0_deg.to_radians(),
        lon0_deg.to_radians(),
        lat_deg.to_radians(),
        lon_deg.to_radians(),
        radius_km,
    )
}

fn north_east_rad(lat0: f64, lon0: f64, lat: f64, lon: f64, r: f64) -> (f64, f64) {
    (
        r * (lat - lat0),
        r * lat0.cos() * wrap_angle_rad(lon - lon0),
    )
}

impl ImpactPrediction {
    /// Local (north, east) offsets (km) of a point (`lat_deg`, `lon_deg`) from the
    /// nominal impact, on a sphere of `radius_km` (the fit's `earth.radius_km`).
    pub fn offset_km(&self, lat_deg: f64, lon_deg: f64, radius_km: f64) -> (f64, f64) {
        local_north_east_km(self.lat_deg, self.lon_deg, lat_deg, lon_deg, radius_km)
    }
}

/// Where a flight of `p` reaches the ground: (t_s, lat_rad, lon_rad), None if it
/// is still aloft [`IMPACT_HORIZON_S`] after `p.t0_s`.
fn impact_of(res: &FitResult, p: &ModelParams) -> Result<Option<(f64, f64, f64)>, IntegrateError> {
    let traj = res.fly(p, p.t0_s + IMPACT_HORIZON_S, true)?;
    if traj.end != EndReason::Ground {
        return Ok(None);
    }
    let t = traj.t_end_s();
    let y = traj.state_at(t);
    Ok(Some((t, y[idx::LAT], y[idx::LON])))
}

/// Why a parameter vector cannot be flown (None: it can).
fn reject_reason(p: &ModelParams) -> Option<&'static str> {
    if !p.t0_s.is_finite()
        || p.x0.iter().any(|v| !v.is_finite())
        || p.schedule
            .segments
            .iter()
            .any(|a| !(a.cl.is_finite() && a.cd.is_finite() && a.bank_rad.is_finite()))
        || p.switches_s().iter().any(|v| !v.is_finite())
    {
        return Some("a parameter that is not finite");
    }
    if p.n_segments() == 0 || p.switches_s().len() + 1 != p.n_segments() {
        return Some("a schedule whose switch count does not match its segments");
    }
    if p.schedule.segments.iter().any(|a| a.cd <= 0.0) {
        return Some("a drag coefficient CD <= 0");
    }
    if p.x0[idx::V] <= 0.0 {
        return Some("a speed <= 0");
    }
    let mut prev = p.t0_s;
    for &s in p.switches_s() {
        if s <= prev {
            return Some("switch times out of order (or before the first track time)");
        }
        prev = s;
    }
    if crate::model::roll::first_conflict(&p.rolls(), f64::NEG_INFINITY).is_some() {
        return Some("rolls that overlap");
    }
    None
}

/// The point (lat, lon in degrees, lon wrapped to ±180) `north_km`, `east_km` from
/// (`lat_deg`, `lon_deg`) on a sphere of `radius_km`: the inverse of
/// [`local_north_east_km`].
pub fn point_at_offset(
    lat_deg: f64,
    lon_deg: f64,
    north_km: f64,
    east_km: f64,
    radius_km: f64,
) -> (f64, f64) {
    let lat = lat_deg + (north_km / radius_km).to_degrees();
    let lon = lon_deg + (east_km / (radius_km * lat_deg.to_radians().cos())).to_degrees();
    (lat, wrap_angle_rad(lon.to_radians()).to_degrees())
}

pub use crate::error::ImpactError;

/// A fit that cannot be flown to the ground.
fn bad_input(t_s: f64, what: impl Into<String>) -> ImpactError {
    ImpactError::Unusable {
        t_s: if t_s.is_finite() { t_s } else { 0.0 },
        what: what.into(),
    }
}

/// Jacobian (3 × free) of (t_s, north_km, east_km) of the impact with respect to the
/// free columns of `res` (order of `res.free`, physical units), by central
/// differences with step `step_fraction ×` [`scale`] per column, the 2 × free
/// flights in parallel. `nominal` is (t_s, lat_rad, lon_rad) of the unperturbed
/// impact.
fn jacobian_at(
    res: &FitResult,
    nominal: (f64, f64, f64),
    step_fraction: f64,
) -> Result<DMatrix<f64>, ImpactError> {
    let p = &res.params;
    let (t0, lat0, lon0) = nominal;
    let r = res.propagator.earth.radius_km;
    let cols: Vec<(usize, f64)> = res
        .free
        .iter()
        .map(|&c| (c, step_fraction * scale(p, c)))
        .collect();
    let flights: Vec<Result<[f64; 3], ImpactError>> = cols
        .par_iter()
        .flat_map_iter(|&(c, h)| [(c, h), (c, -h)])
        .map(|(c, h)| {
            let mut q = p.clone();
            q.set(c, p.get(c) + h);
            if let Some(why) = reject_reason(&q) {
                return Err(bad_input(q.t0_s, why));
            }
            match impact_of(res, &q)? {
                Some((t, lat, lon)) => {
                    let (n, e) = north_east_rad(lat0, lon0, lat, lon, r);
                    Ok([t - t0, n, e])
                }
                None => Err(bad_input(
                    q.t0_s + IMPACT_HORIZON_S,
                    "no ground within a day of the track (a perturbed flight skips out)",
                )),
            }
        })
        .collect();
    let mut j = DMatrix::zeros(3, cols.len());
    for (k, &(_, h)) in cols.iter().enumerate() {
        let plus = flights[2 * k].clone()?;
        let minus = flights[2 * k + 1].clone()?;
        for i in 0..3 {
            j[(i, k)] = (plus[i] - minus[i]) / (2.0 * h);
        }
    }
    Ok(j)
}

/// The nominal impact (t_s, lat_rad, lon_rad) of `res`, checking its inputs.
fn nominal_impact(res: &FitResult) -> Result<(f64, f64, f64), ImpactError> {
    let p = &res.params;
    let t0 = p.t0_s;
    if let Some(why) = reject_reason(p) {
        return Err(bad_input(t0, why));
    }
    let n = res.free.len();
    if res.covariance.matrix.nrows() != n
        || res.covariance.matrix.ncols() != n
        || res.free.iter().any(|&c| c >= p.n_columns())
    {
        return Err(bad_input(
            t0,
            "a fit whose covariance does not match its free columns",
        ));
    }
    if res.covariance.matrix.iter().any(|v| !v.is_finite()) {
        return Err(bad_input(t0, "a covariance that is not finite"));
    }
    if !(res.propagator.earth.radius_km > 0.0 && res.propagator.earth.radius_km.is_finite()) {
        return Err(bad_input(t0, "an Earth radius that is not positive"));
    }
    impact_of(res, p)?.ok_or_else(|| {
        bad_input(
            t0 + IMPACT_HORIZON_S,
            "no ground within a day of the track (the fitted flight skips out)",
        )
    })
}

/// The linearized impact Jacobian (3 × free: rows t_s, north_km, east_km; columns
/// in the order of `res.free`, physical units) by central differences with step
/// `step_fraction ×` [`scale`] per column ([`DEFAULT_STEP_FRACTION`] in
/// [`predict_impact`]); for checking the linearity of the map.
pub fn impact_jacobian(res: &FitResult, step_fraction: f64) -> Result<DMatrix<f64>, ImpactError> {
    if !(step_fraction > 0.0 && step_fraction.is_finite()) {
        return Err(bad_input(
            res.params.t0_s,
            "a difference step that is not positive",
        ));
    }
    let nominal = nominal_impact(res)?;
    jacobian_at(res, nominal, step_fraction)
}

/// A square-root factor L with L Lᵀ = C: Cholesky, or V √max(Λ, 0) from the
/// symmetric eigen-decomposition when C is not positive definite.
fn sqrt_factor(c: &DMatrix<f64>) -> DMatrix<f64> {
    let sym = (c + c.transpose()) * 0.5;
    if let Some(ch) = sym.clone().cholesky() {
        return ch.l();
    }
    let eig = sym.symmetric_eigen();
    let d = eig.eigenvalues.map(|l| l.max(0.0).sqrt());
    &eig.eigenvectors * DMatrix::from_diagonal(&d)
}

/// The switch times the Monte-Carlo draws from their profile likelihood rather than
/// the covariance's Gaussian: those whose profile interval differs from the
/// curvature's by more than `profile::DISAGREEMENT` (`SwitchProfile::disagrees`).
/// Per switch: its index among the free columns, its curvature sigma and the split
/// normal's sigmas below and above (`SwitchProfile::split_sigmas_s`).
fn profile_switch_sigmas(res: &FitResult) -> Vec<(usize, f64, [f64; 2])> {
    let p = &res.params;
    res.switch_profiles
        .iter()
        .enumerate()
        .filter_map(|(k, q)| {
            let q = q.filter(|q| q.disagrees())?;
            let i = res.free.iter().position(|&c| c == p.col_switch(k))?;
            let sigma = res.covariance.matrix[(i, i)].sqrt();
            (sigma.is_finite() && sigma > 0.0).then(|| (i, sigma, q.split_sigmas_s()))
        })
        .collect()
}

/// The Monte-Carlo spread of `samples` draws θ̂ + L z of `res` seeded by `seed`
/// (every z drawn first, in order, then the flights in parallel), about the
/// `nominal` impact (t_s, lat_rad, lon_rad); and the draws that failed. None for
/// no draws, or fewer than two that reached the ground.
fn monte_carlo(
    res: &FitResult,
    samples: usize,
    seed: u64,
    (t_nom, lat0, lon0): (f64, f64, f64),
) -> (Option<ImpactSpread>, usize) {
    let r = res.propagator.earth.radius_km;
    let c = &res.covariance.matrix;
    let n = res.free.len();
    if samples == 0 {
        return (None, 0);
    }
    {
        let l = sqrt_factor(c);
        let mut rng = ChaCha8Rng::seed_from_u64(seed);
        let theta_hat = DVector::from_iterator(n, res.free.iter().map(|&k| res.params.get(k)));
        let split = profile_switch_sigmas(res);
        let draws: Vec<DVector<f64>> = (0..samples)
            .map(|_| {
                let z = DVector::from_fn(n, |_, _| StandardNormal.sample(&mut rng));
                let mut theta = &theta_hat + &l * z;
                for &(i, sigma, [below, above]) in &split {
                    // The draw's standard normal deviate in the switch time, mapped
                    // onto the profile's split normal: the other drivers keep their
                    // correlation with it.
                    let u = (theta[i] - theta_hat[i]) / sigma;
                    theta[i] = theta_hat[i] + u * if u < 0.0 { below } else { above };
                }
                theta
            })
            .collect();
        let results: Vec<Option<[f64; 3]>> = draws
            .par_iter()
            .map(|theta| {
                let mut q = res.params.clone();
                for (k, &col) in res.free.iter().enumerate() {
                    q.set(col, theta[k]);
                }
                if reject_reason(&q).is_some() {
                    return None;
                }
                // Switch times must also stay inside the track (the last fitted
                // segment is the one that holds to the ground).
                if q.switches_s().last().is_some_and(|&t| t >= res.run.t_end()) {
                    return None;
                }
                match impact_of(res, &q) {
                    Ok(Some((t, lat, lon))) => {
                        let (dn, de) = north_east_rad(lat0, lon0, lat, lon, r);
                        let v = [t - t_nom, dn, de];
                        v.iter().all(|x| x.is_finite()).then_some(v)
                    }
                    _ => None,
                }
            })
            .collect();
        let ok: Vec<[f64; 3]> = results.iter().flatten().copied().collect();
        let failed = samples - ok.len();
        if ok.len() < 2 {
            (None, failed)
        } else {
            let m = ok.len() as f64;
            let mut mean = [0.0; 3];
            for v in &ok {
                for i in 0..3 {
                    mean[i] += v[i];
                }
            }
            mean.iter_mut().for_each(|x| *x /= m);
            let mut cov = [[0.0; 3]; 3];
            for v in &ok {
                for a in 0..3 {
                    for b in 0..3 {
                        cov[a][b] += (v[a] - mean[a]) * (v[b] - mean[b]);
                    }
                }
            }
            cov.iter_mut().flatten().for_each(|x| *x /= m - 1.0);
            (Some(ImpactSpread::from_cov3(&cov, mean)), failed)
        }
    }
}

/// How many times the linearized 95 % ellipse's semi-major axis the Monte-Carlo
/// one may be (or its inverse) before the report says they disagree.
const ELLIPSE_DISAGREEMENT: f64 = 2.0;

/// What an analyst should know of the prediction `p` of a fit whose track ends at
/// `t_last_s`: an impact before the last observation (the track reaches the
/// ground: nothing is predicted), and Monte-Carlo and linearized 95 % ellipses
/// that disagree (the impact is not linear in the drivers over their spread).
pub fn impact_notes(t_last_s: f64, p: &ImpactPrediction) -> Vec<String> {
    let mut notes = Vec::new();
    if p.t_s <= t_last_s {
        notes.push(format!(
            "The predicted impact (t = {:.2} s) is not after the track's last observation (t = {t_last_s:.2} s): the track reaches the ground, and the prediction only says where the fitted flight ends; to predict from what was seen up to a time, fit part of the track (--t-end).",
            p.t_s
        ));
    }
    if let Some(mc) = &p.monte_carlo {
        let (a, b) = (
            mc.ellipse_95.semi_major_km,
            p.linearized.ellipse_95.semi_major_km,
        );
        let q = a / b;
        if q.is_finite() && !(1.0 / ELLIPSE_DISAGREEMENT..=ELLIPSE_DISAGREEMENT).contains(&q) {
            notes.push(format!(
                "The Monte-Carlo 95 % ellipse's semi-major axis ({a:.3} km) is {q:.1} times the linearized one's ({b:.3} km): the impact is not linear in the drivers over their uncertainty (a maneuver's time or size moves it more than its slope says), so the Monte-Carlo ellipse is the one to use."
            ));
        }
    }
    notes
}

/// Fewest Monte-Carlo draws of an impact prediction (a covariance of 3 quantities
/// from fewer is noise).
pub const MIN_SAMPLES: usize = 10;
/// Most Monte-Carlo draws (each holds a normal vector per driver until it is flown).
pub const MAX_SAMPLES: usize = 1_000_000;

/// How to predict an impact: the Monte-Carlo draws.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct ImpactOptions {
    /// Monte-Carlo draws (`--samples`): 0 (linearized only) or
    /// [`MIN_SAMPLES`]..=[`MAX_SAMPLES`].
    pub samples: usize,
    /// Their seed (`--seed`).
    pub seed: u64,
}

impl Default for ImpactOptions {
    fn default() -> Self {
        ImpactOptions {
            samples: 500,
            seed: 1,
        }
    }
}

impl ImpactOptions {
    /// Checks the draws: 0 (linearized only) or enough for a covariance, and few
    /// enough to hold (the message names `--samples`).
    pub fn validate(&self) -> Result<(), ImpactError> {
        if self.samples != 0 && !(MIN_SAMPLES..=MAX_SAMPLES).contains(&self.samples) {
            return Err(ImpactError::Options(format!(
                "--samples {}: give 0 (linearized only) or {MIN_SAMPLES} to {MAX_SAMPLES} Monte-Carlo draws",
                self.samples
            )));
        }
        Ok(())
    }
}

/// Predicts the impact of the fitted flight `res` under [`ASSUMPTION`]: the nominal
/// (the end of the flight of `res.params` from its first track time with
/// `stop_at_ground`, up to [`IMPACT_HORIZON_S`]), the linearized spread J C Jᵀ
/// (central differences, step [`DEFAULT_STEP_FRACTION`] × [`scale`]), and, if
/// `samples` > 0, a Monte-Carlo spread of `samples` draws θ̂ + L z seeded by `seed`
/// (a switch time whose profile likelihood disagrees with the curvature drawn from
/// the profile's split normal, `profile_switch_sigmas`).
///
/// Errors: [`ImpactError::Integrate`] when the nominal or a difference flight fails
/// to integrate; [`ImpactError::Unusable`], saying which, for non-finite parameters
/// or covariance, a covariance of the wrong size, CD ≤ 0, unordered switches, a
/// nominal flight still aloft a day after the track, or an impact that depends on
/// a driver the data do not determine. Monte-Carlo draws that
/// fail are counted in `failed_samples`, not errors.
///
/// `o` is checked first ([`ImpactOptions::validate`]: 0 draws or enough for a
/// covariance, and few enough to hold); the impact's UTC time is given when the
/// track gave UTC times.
pub fn predict_impact(res: &FitResult, o: &ImpactOptions) -> Result<ImpactPrediction, ImpactError> {
    o.validate()?;
    let (samples, seed) = (o.samples, o.seed);
    let nominal = nominal_impact(res)?;
    let (t_nom, lat0, lon0) = nominal;
    let r = res.propagator.earth.radius_km;
    let c = &res.covariance.matrix;

    // Linearized: J C Jᵀ.
    let j = jacobian_at(res, nominal, DEFAULT_STEP_FRACTION)?;
    // A driver the data do not determine has no bounded variance (the fit's
    // covariance is a pseudo-inverse there): an impact that depends on it has no
    // honest spread.
    for (k, &c) in res.free.iter().enumerate() {
        if res.covariance.unobservable.contains(&c) && j.column(k).norm() > 0.0 {
            return Err(bad_input(
                nominal.0,
                format!(
                    "the impact depends on {}, which the data do not determine (see the notes)",
                    res.params.name(c)
                ),
            ));
        }
    }
    let cov_lin = &j * c * j.transpose();
    let mut cl = [[0.0; 3]; 3];
    for (a, row) in cl.iter_mut().enumerate() {
        for (b, v) in row.iter_mut().enumerate() {
            *v = 0.5 * (cov_lin[(a, b)] + cov_lin[(b, a)]);
        }
    }
    let linearized = ImpactSpread::from_cov3(&cl, [0.0; 3]);

    let (monte_carlo, failed) = monte_carlo(res, samples, seed, (t_nom, lat0, lon0));
    Ok(ImpactPrediction {
        assumption: ASSUMPTION.to_string(),
        t_s: t_nom,
        time_utc: res
            .epoch_utc
            .as_deref()
            .and_then(|e| crate::track::utc_at(e, t_nom)),
        lat_deg: lat0.to_degrees(),
        lon_deg: wrap_angle_rad(lon0).to_degrees(),
        lat_geodetic_deg: (res.propagator.earth.altitude_datum
            == crate::model::AltitudeDatum::Wgs84)
            .then(|| {
                // On the ground h_air = 0: the state's altitude is R_ell(lat) − Re.
                let (sl, cl) = lat0.sin_cos();
                let h_km = -res.propagator.earth.air_altitude_km(0.0, sl, cl).0;
                let p = crate::geodesy::spherical_to_ecef_km(lat0, lon0, h_km, r);
                crate::geodesy::ecef_to_wgs84(p).0.to_degrees()
            }),
        linearized,
        monte_carlo,
        samples,
        seed,
        failed_samples: failed,
    })
}
