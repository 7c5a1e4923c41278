//! Earth models and the ground-radar measurement model: WGS-84 geodetic and spherical
//! conversions, a radar site's local (east, north, up) frame, and range, azimuth,
//! elevation and range rate of the fitted state with their analytic partials.
//!
//! Hand-written on `std` alone: crates such as `map_3d`, `nav-types` or `geodesy`
//! convert between geodetic, ECEF and ENU/AER coordinates, but none gives the
//! partials of a radar measurement with respect to this model's state
//! `x = [v, gamma, psi, h, lat, lon]` (spherical Earth, Earth-relative velocity in
//! flight-path/heading form), which the fit needs and which are short to derive.
//!
//! Frames and conventions:
//! - ECEF: Earth-centred, Earth-fixed, km; x towards (lat 0, lon 0), z towards the
//!   north pole.
//! - The vehicle flies over a *sphere* of radius `radius_km`; its `lat` is geocentric.
//!   Position `p = (R + h) [cos lat cos lon, cos lat sin lon, sin lat]`; Earth-relative
//!   velocity in the local (east, north, up) frame of the sphere
//!   `v [cos gamma sin psi, cos gamma cos psi, sin gamma]` (psi clockwise from north).
//! - A radar [`Site`] stands on the WGS-84 ellipsoid (geodetic latitude); its azimuth is
//!   clockwise from geodetic north, its elevation above the plane normal to the
//!   ellipsoid normal.
//! - The local frame at (lat, lon): `e = [-sin lon, cos lon, 0]`,
//!   `n = [-sin lat cos lon, -sin lat sin lon, cos lat]`,
//!   `u = [cos lat cos lon, cos lat sin lon, sin lat]`; ECEF → ENU is the matrix with
//!   rows e, n, u (the standard rotation R1(pi/2 - lat) R3(pi/2 + lon)).

use std::f64::consts::{FRAC_PI_2, PI, TAU};

/// WGS-84 semi-major axis (km).
pub const WGS84_A_KM: f64 = 6378.137;
/// WGS-84 flattening.
pub const WGS84_F: f64 = 1.0 / 298.257_223_563;
/// WGS-84 semi-minor axis b = a (1 - f) (km).
pub const WGS84_B_KM: f64 = WGS84_A_KM * (1.0 - WGS84_F);
/// WGS-84 first eccentricity squared e² = f (2 - f).
pub const WGS84_E2: f64 = WGS84_F * (2.0 - WGS84_F);
/// WGS-84 second eccentricity squared e'² = e² / (1 - e²).
pub const WGS84_EP2: f64 = WGS84_E2 / (1.0 - WGS84_E2);

use crate::model::state::idx::{GAMMA, H, LAT, LON, PSI, V};

#[inline]
fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

#[inline]
fn sub(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [a[0] - b[0], a[1] - b[1], a[2] - b[2]]
}

#[inline]
fn norm(a: [f64; 3]) -> f64 {
    dot(a, a).sqrt()
}

/// `m · a` for a matrix given by rows.
#[inline]
fn mat_vec(m: &[[f64; 3]; 3], a: [f64; 3]) -> [f64; 3] {
    [dot(m[0], a), dot(m[1], a), dot(m[2], a)]
}

/// `mᵀ · a` for a matrix given by rows.
#[inline]
fn mat_t_vec(m: &[[f64; 3]; 3], a: [f64; 3]) -> [f64; 3] {
    [
        m[0][0] * a[0] + m[1][0] * a[1] + m[2][0] * a[2],
        m[0][1] * a[0] + m[1][1] * a[1] + m[2][1] * a[2],
        m[0][2] * a[0] + m[1][2] * a[1] + m[2][2] * a[2],
    ]
}

/// Rows (e, n, u) of the local frame at latitude `lat_rad`, longitude `lon_rad`: the
/// rotation ECEF → (east, north, up), `R1(pi/2 - lat) R3(pi/2 + lon)`. With a geodetic
/// latitude it is the frame of the ellipsoid normal; with a geocentric one, the
/// sphere's.
#[inline]
pub fn enu_rows(lat_rad: f64, lon_rad: f64) -> [[f64; 3]; 3] {
    let (sl, cl) = lat_rad.sin_cos();
    let (so, co) = lon_rad.sin_cos();
    [
        [-so, co, 0.0],
        [-sl * co, -sl * so, cl],
        [cl * co, cl * so, sl],
    ]
}

/// Angle `a_rad` wrapped into (-pi, pi]: use it on azimuth (or longitude) differences,
/// e.g. residual = `wrap_angle_rad(az_obs - az_model)`. Not-finite input gives NaN.
#[inline]
pub fn wrap_angle_rad(a_rad: f64) -> f64 {
    let r = a_rad.rem_euclid(TAU); // [0, 2pi]; may round to exactly 2pi
    if r > PI {
        r - TAU
    } else {
        r
    }
}

/// Geodetic WGS-84 (latitude, longitude in rad; height above the ellipsoid in km) to
/// ECEF (km): with the prime-vertical radius `N = a / sqrt(1 - e² sin² lat)`,
/// `x = (N + h) cos lat cos lon`, `y = (N + h) cos lat sin lon`,
/// `z = (N (1 - e²) + h) sin lat`.
pub fn wgs84_to_ecef_km(lat_rad: f64, lon_rad: f64, alt_km: f64) -> [f64; 3] {
    let (sl, cl) = lat_rad.sin_cos();
    let (so, co) = lon_rad.sin_cos();
    let n = WGS84_A_KM / (1.0 - WGS84_E2 * sl * sl).sqrt();
    [
        (n + alt_km) * cl * co,
        (n + alt_km) * cl * so,
        (n * (1.0 - WGS84_E2) + alt_km) * sl,
    ]
}

/// ECEF (km) to geodetic WGS-84 (latitude rad, longitude rad in (-pi, pi], height
/// above the ellipsoid km).
///
/// Latitude by Bowring's (1976) formula, iterated on the parametric latitude beta
/// (`tan beta = (1 - f) tan lat`):
/// `lat = atan2(z + e'² b sin³ beta, p - e² a cos³ beta)`, `p = hypot(x, y)`; the
/// first beta from `atan2(a z, b p)`. Each step multiplies the error by ~1e-3 or less
/// for heights from the surface to thousands of km, so four steps are far below
/// 1e-12 rad; it stops early once a step changes beta by < 1e-15. Height by the form
/// that is well conditioned at every latitude (no 1/cos at the poles):
/// `h = p cos lat + z sin lat - a sqrt(1 - e² sin² lat)`.
///
/// On the polar axis (`p = 0`) the longitude is 0. Not meant for points within a few
/// hundred km of the Earth's centre.
pub fn ecef_to_wgs84(p_km: [f64; 3]) -> (f64, f64, f64) {
    let [x, y, z] = p_km;
    let p = x.hypot(y);
    let lon = y.atan2(x);
    let a = WGS84_A_KM;
    let b = WGS84_B_KM;
    let mut beta = (a * z).atan2(b * p);
    let mut lat = 0.0;
    for _ in 0..4 {
        let (sb, cb) = beta.sin_cos();
        lat = (z + WGS84_EP2 * b * sb * sb * sb).atan2(p - WGS84_E2 * a * cb * cb * cb);
        let (sl, cl) = lat.sin_cos();
        let next = ((1.0 - WGS84_F) * sl).atan2(cl);
        let done = (next - beta).abs() < 1e-15;
        beta = next;
        if done {
            break;
        }
    }
    let (sl, cl) = lat.sin_cos();
    let alt = p * cl + z * sl - a * (1.0 - WGS84_E2 * sl * sl).sqrt();
    (lat, lon, alt)
}

/// Geocentric latitude and longitude (rad) and altitude above a sphere of radius
/// `radius_km` to ECEF (km): `(R + h) [cos lat cos lon, cos lat sin lon, sin lat]`,
/// the model's position.
#[inline]
pub fn spherical_to_ecef_km(lat_rad: f64, lon_rad: f64, alt_km: f64, radius_km: f64) -> [f64; 3] {
    let (sl, cl) = lat_rad.sin_cos();
    let (so, co) = lon_rad.sin_cos();
    let r = radius_km + alt_km;
    [r * cl * co, r * cl * so, r * sl]
}

/// ECEF (km) to geocentric latitude `atan2(z, hypot(x, y))`, longitude `atan2(y, x)`
/// (rad, in (-pi, pi]) and altitude `|p| - R` above a sphere of radius `radius_km`.
/// On the polar axis the longitude is 0.
#[inline]
pub fn ecef_to_spherical(p_km: [f64; 3], radius_km: f64) -> (f64, f64, f64) {
    let [x, y, z] = p_km;
    let horiz = x.hypot(y);
    (z.atan2(horiz), y.atan2(x), horiz.hypot(z) - radius_km)
}

/// The model's ECEF position (km) of state `x = [v, gamma, psi, h, lat, lon]` over a
/// sphere of radius `radius_km`.
#[inline]
pub fn state_position_ecef_km(x: &[f64; 6], radius_km: f64) -> [f64; 3] {
    spherical_to_ecef_km(x[LAT], x[LON], x[H], radius_km)
}

/// The model's Earth-relative velocity (km/s) of state `x` rotated to ECEF:
/// `v cos gamma sin psi e + v cos gamma cos psi n + v sin gamma u`, with (e, n, u)
/// the sphere's local frame at (lat, lon) (see [`enu_rows`]).
#[inline]
pub fn state_velocity_ecef_km_s(x: &[f64; 6]) -> [f64; 3] {
    let (sg, cg) = x[GAMMA].sin_cos();
    let (sp, cp) = x[PSI].sin_cos();
    let local = [x[V] * cg * sp, x[V] * cg * cp, x[V] * sg];
    mat_t_vec(&enu_rows(x[LAT], x[LON]), local)
}

/// A ground radar on the WGS-84 ellipsoid, with its ECEF position and local frame
/// precomputed. Build it with [`Site::wgs84`]; the public angles are for reading
/// (changing them does not move the cached position or frame).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Site {
    /// Geodetic latitude (rad).
    pub lat_rad: f64,
    /// Longitude (rad, east positive).
    pub lon_rad: f64,
    /// Height above the WGS-84 ellipsoid (km).
    pub alt_km: f64,
    ecef_km: [f64; 3],
    /// Rows e, n, u of the local frame of the ellipsoid normal (ECEF → ENU).
    enu: [[f64; 3]; 3],
}

impl Site {
    /// A site at WGS-84 geodetic latitude `lat_rad`, longitude `lon_rad`, height
    /// `alt_km` above the ellipsoid; position by [`wgs84_to_ecef_km`], local frame by
    /// [`enu_rows`] at the geodetic latitude.
    pub fn wgs84(lat_rad: f64, lon_rad: f64, alt_km: f64) -> Site {
        Site {
            lat_rad,
            lon_rad,
            alt_km,
            ecef_km: wgs84_to_ecef_km(lat_rad, lon_rad, alt_km),
            enu: enu_rows(lat_rad, lon_rad),
        }
    }

    /// The site's ECEF position (km).
    #[inline]
    pub fn ecef_km(&self) -> [f64; 3] {
        self.ecef_km
    }

    /// Rows (e, n, u) of the site's geodetic local frame: the rotation ECEF → ENU.
    #[inline]
    pub fn enu(&self) -> [[f64; 3]; 3] {
        self.enu
    }
}

/// One predicted radar measurement with its partials.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RadarPrediction {
    /// Slant range `|p - s|` (km).
    pub range_km: f64,
    /// Azimuth clockwise from the site's geodetic north (rad, in [0, 2pi)).
    pub az_rad: f64,
    /// Elevation above the site's geodetic horizontal plane (rad, in [-pi/2, pi/2]).
    pub el_rad: f64,
    /// Range rate `(p - s) · v_ecef / range` (km/s), Earth-relative.
    pub range_rate_km_s: f64,
    /// d[range, az, el, range_rate] / d x, x = [v, gamma, psi, h, lat, lon]
    /// (km, rad, rad, km/s over km/s, rad, rad, km, rad, rad).
    pub partials: [[f64; 6]; 4],
}

/// Predicted range, azimuth, elevation and range rate of state
/// `x = [v, gamma, psi, h, lat, lon]` (the model over a sphere of radius `radius_km`)
/// seen from `site`, with analytic partials.
///
/// With `d = p - s` (ECEF) and `(d_e, d_n, d_u) = E d` in the site's frame:
/// `range = |d|`, `az = atan2(d_e, d_n)`, `el = atan2(d_u, hypot(d_e, d_n))`,
/// `range_rate = d · v_ecef / range`. Partials by the chain rule:
/// - `dp/dh = u`, `dp/dlat = (R + h) n`, `dp/dlon = (R + h) cos lat e` (sphere frame
///   at the vehicle), nothing from v, gamma, psi;
/// - `v_ecef = v_e e + v_n n + v_u u` with `de/dlat = 0`, `dn/dlat = -u`,
///   `du/dlat = n`, `de/dlon = sin lat n - cos lat u`, `dn/dlon = -sin lat e`,
///   `du/dlon = cos lat e`;
/// - `d range = d̂ · dp`; `d az = (d_n dd_e - d_e dd_n) / rho²` with
///   `rho = hypot(d_e, d_n)`; `d el = (rho² dd_u - d_u (d_e dd_e + d_n dd_n)) /
///   (rho range²)`; `d range_rate = (dp · v_ecef + d · dv_ecef - range_rate d range) /
///   range`.
///
/// Directly overhead (`rho < 1e-9` km) azimuth is undefined and elevation is at its
/// maximum (a cone point, not differentiable): both rows are then zeros, never NaN.
/// At `range = 0` every value is NaN-free but meaningless (range-rate row zero).
/// No allocation, no branches that can panic: four `sin_cos` (gamma, psi, lat, lon),
/// one `atan2` and two `sqrt` per call (~0.3 us in release); the site's frame is
/// cached in [`Site`].
pub fn radar_predict(site: &Site, x: &[f64; 6], radius_km: f64) -> RadarPrediction {
    let (sl, cl) = x[LAT].sin_cos();
    let (so, co) = x[LON].sin_cos();
    let (sg, cg) = x[GAMMA].sin_cos();
    let (sp, cp) = x[PSI].sin_cos();
    let r = radius_km + x[H];
    let v = x[V];

    // The sphere's local frame at the vehicle.
    let e = [-so, co, 0.0];
    let n = [-sl * co, -sl * so, cl];
    let u = [cl * co, cl * so, sl];
    let p = [r * u[0], r * u[1], r * u[2]];

    // Velocity in the vehicle's local frame and its partials.
    let ve = v * cg * sp;
    let vn = v * cg * cp;
    let vu = v * sg;
    let comb = |a: f64, b: f64, c: f64| -> [f64; 3] {
        [
            a * e[0] + b * n[0] + c * u[0],
            a * e[1] + b * n[1] + c * u[1],
            a * e[2] + b * n[2] + c * u[2],
        ]
    };
    let vel = comb(ve, vn, vu);
    // dv_ecef / dx_j, j = V, GAMMA, PSI, H, LAT, LON.
    let dvel: [[f64; 3]; 6] = [
        comb(cg * sp, cg * cp, sg),
        comb(-v * sg * sp, -v * sg * cp, v * cg),
        comb(v * cg * cp, -v * cg * sp, 0.0),
        [0.0; 3],
        // ve de/dlat + vn dn/dlat + vu du/dlat = -vn u + vu n
        comb(0.0, vu, -vn),
        // ve (sl n - cl u) - vn sl e + vu cl e
        comb(-vn * sl + vu * cl, ve * sl, -ve * cl),
    ];
    // dp / dx_j.
    let dp: [[f64; 3]; 6] = [
        [0.0; 3],
        [0.0; 3],
        [0.0; 3],
        u,
        [r * n[0], r * n[1], r * n[2]],
        [r * cl * e[0], r * cl * e[1], r * cl * e[2]],
    ];

    let d = sub(p, site.ecef_km);
    let range = norm(d);
    let [d_e, d_n, d_u] = mat_vec(&site.enu, d);
    let rho2 = d_e * d_e + d_n * d_n;
    let rho = rho2.sqrt();
    let overhead = rho < 1e-9;
    let dv = dot(d, vel);
    let (inv_range, range_rate) = if range > 0.0 {
        (1.0 / range, dv / range)
    } else {
        (0.0, 0.0)
    };

    let mut az = d_e.atan2(d_n);
    if az < 0.0 {
        az += TAU;
    }
    if az >= TAU {
        az -= TAU;
    }
    let el = if range > 0.0 {
        d_u.atan2(rho)
    } else {
        FRAC_PI_2
    };

    let mut partials = [[0.0; 6]; 4];
    for j in 0..6 {
        let dpj = dp[j];
        let d_range = dot(d, dpj) * inv_range;
        partials[0][j] = d_range;
        partials[3][j] = (dot(dpj, vel) + dot(d, dvel[j]) - range_rate * d_range) * inv_range;
        if !overhead {
            let [dd_e, dd_n, dd_u] = mat_vec(&site.enu, dpj);
            partials[1][j] = (d_n * dd_e - d_e * dd_n) / rho2;
            partials[2][j] =
                (rho2 * dd_u - d_u * (d_e * dd_e + d_n * dd_n)) * inv_range * inv_range / rho;
        }
    }

    RadarPrediction {
        range_km: range,
        az_rad: az,
        el_rad: el,
        range_rate_km_s: range_rate,
        partials,
    }
}

/// The ECEF point (km) at slant range `range_km`, azimuth `az_rad` (clockwise from
/// geodetic north) and elevation `el_rad` from `site`:
/// `s + Eᵀ range [cos el sin az, cos el cos az, sin el]`.
pub fn radar_to_ecef_km(site: &Site, range_km: f64, az_rad: f64, el_rad: f64) -> [f64; 3] {
    let (sa, ca) = az_rad.sin_cos();
    let (se, ce) = el_rad.sin_cos();
    let local = [range_km * ce * sa, range_km * ce * ca, range_km * se];
    let d = mat_t_vec(&site.enu, local);
    let s = site.ecef_km;
    [s[0] + d[0], s[1] + d[1], s[2] + d[2]]
}

/// Range (km), azimuth (rad, in [0, 2pi)) and elevation (rad) of the ECEF point
/// `p_km` from `site`: `d = E (p - s)`, `range = |d|`, `az = atan2(d_e, d_n)`,
/// `el = atan2(d_u, hypot(d_e, d_n))`. Inverse of [`radar_to_ecef_km`].
pub fn radar_from_ecef(site: &Site, p_km: [f64; 3]) -> (f64, f64, f64) {
    let [d_e, d_n, d_u] = mat_vec(&site.enu, sub(p_km, site.ecef_km));
    let rho = d_e.hypot(d_n);
    let mut az = d_e.atan2(d_n);
    if az < 0.0 {
        az += TAU;
    }
    if az >= TAU {
        az -= TAU;
    }
    (rho.hypot(d_u), az, d_u.atan2(rho))
}

#[cfg(test)]
mod tests {
    use super::*;

    const R: f64 = 6378.0;

    fn deg(a: f64) -> f64 {
        a.to_radians()
    }

    /// A state seen from `site` at (range, az, el), flying with (v, gamma, psi).
    fn state_at(
        site: &Site,
        range: f64,
        az: f64,
        el: f64,
        v: f64,
        gamma: f64,
        psi: f64,
    ) -> [f64; 6] {
        let p = radar_to_ecef_km(site, range, az, el);
        let (lat, lon, h) = ecef_to_spherical(p, R);
        [v, gamma, psi, h, lat, lon]
    }

    fn cases() -> Vec<(Site, [f64; 6])> {
        let mut out = Vec::new();
        // Mid-latitude north, moderate elevation.
        let s = Site::wgs84(deg(34.5), deg(-120.6), 0.1);
        out.push((
            s,
            state_at(&s, 900.0, deg(250.0), deg(12.0), 6.8, deg(-3.0), deg(95.0)),
        ));
        // Southern hemisphere site, descending steeply.
        let s = Site::wgs84(deg(-31.9), deg(115.9), 0.02);
        out.push((
            s,
            state_at(&s, 350.0, deg(40.0), deg(25.0), 4.2, deg(-20.0), deg(200.0)),
        ));
        // Site just east of the antimeridian, vehicle across it (negative longitude).
        let s = Site::wgs84(deg(9.4), deg(179.6), 0.0);
        let x = state_at(&s, 600.0, deg(80.0), deg(8.0), 7.1, deg(-1.5), deg(260.0));
        assert!(x[LON] < 0.0, "vehicle should be west-negative across 180");
        out.push((s, x));
        // Kwajalein-like, low elevation ~2 deg.
        let s = Site::wgs84(deg(9.4), deg(167.5), 0.01);
        out.push((
            s,
            state_at(&s, 2000.0, deg(45.0), deg(2.0), 7.3, deg(-0.5), deg(230.0)),
        ));
        // High elevation ~85 deg, southern site.
        let s = Site::wgs84(deg(-60.0), deg(-30.0), 0.5);
        out.push((
            s,
            state_at(&s, 80.0, deg(300.0), deg(85.0), 3.0, deg(-45.0), deg(10.0)),
        ));
        // Near the pole.
        let s = Site::wgs84(deg(89.5), deg(10.0), 0.0);
        out.push((
            s,
            state_at(&s, 500.0, deg(170.0), deg(30.0), 6.0, deg(5.0), deg(180.0)),
        ));
        // Rising vehicle, near-north azimuth (az across 0/2pi).
        let s = Site::wgs84(deg(45.0), deg(0.0), 0.0);
        out.push((
            s,
            state_at(
                &s,
                400.0,
                deg(359.999),
                deg(40.0),
                2.5,
                deg(30.0),
                deg(300.0),
            ),
        ));
        out
    }

    fn values(p: &RadarPrediction) -> [f64; 4] {
        [p.range_km, p.az_rad, p.el_rad, p.range_rate_km_s]
    }

    #[test]
    fn partials_match_central_differences() {
        // Fourth-order central differences, (8 (f(h) - f(-h)) - (f(2h) - f(-2h))) / 12h,
        // so that steps can be large enough to keep rounding (~1e-12 km of a 6400 km
        // position) small. Steps: km/s, rad, rad, km, rad, rad.
        let steps = [1e-4, 1e-5, 1e-5, 1e-3, 1e-6, 1e-6];
        let mut worst: f64 = 0.0;
        for (k, (site, x)) in cases().into_iter().enumerate() {
            let pred = radar_predict(&site, &x, R);
            for j in 0..6 {
                let at = |m: f64| {
                    let mut xs = x;
                    xs[j] += m * steps[j];
                    values(&radar_predict(&site, &xs, R))
                };
                let (f1, fm1, f2, fm2) = (at(1.0), at(-1.0), at(2.0), at(-2.0));
                for i in 0..4 {
                    let delta = |a: f64, b: f64| if i == 1 { wrap_angle_rad(a - b) } else { a - b };
                    let fd =
                        (8.0 * delta(f1[i], fm1[i]) - delta(f2[i], fm2[i])) / (12.0 * steps[j]);
                    let an = pred.partials[i][j];
                    let tol = 1e-6 * (1.0 + an.abs());
                    worst = worst.max((fd - an).abs() / tol);
                    assert!(
                        (fd - an).abs() <= tol,
                        "case {k} d[{i}]/dx[{j}]: analytic {an:e}, fd {fd:e}"
                    );
                }
            }
        }
        eprintln!("worst |fd - analytic| / tolerance: {worst:e}");
    }

    #[test]
    fn predictions_agree_with_radar_from_ecef() {
        for (site, x) in cases() {
            let pred = radar_predict(&site, &x, R);
            let (rg, az, el) = radar_from_ecef(&site, state_position_ecef_km(&x, R));
            assert!((pred.range_km - rg).abs() < 1e-9);
            assert!(wrap_angle_rad(pred.az_rad - az).abs() < 1e-12);
            assert!((pred.el_rad - el).abs() < 1e-12);
            assert!((0.0..TAU).contains(&pred.az_rad));
        }
    }

    #[test]
    fn overhead_on_equator() {
        let lon = deg(-47.0);
        let site = Site::wgs84(0.0, lon, 0.0);
        for h in [30.0, 80.0, 120.0] {
            let x = [6.5, deg(-5.0), deg(90.0), h, 0.0, lon];
            let pred = radar_predict(&site, &x, R);
            let expected = (R + h) - WGS84_A_KM;
            assert!(
                (pred.range_km - expected).abs() < 1e-9,
                "range {}",
                pred.range_km
            );
            assert!(
                (pred.el_rad - FRAC_PI_2).abs() < 1e-12,
                "el {}",
                pred.el_rad
            );
            // Straight up, the range rate is the vertical speed.
            assert!((pred.range_rate_km_s - 6.5 * deg(-5.0).sin()).abs() < 1e-12);
            for row in pred.partials {
                assert!(row.iter().all(|v| v.is_finite()));
            }
            // Overhead: azimuth undefined, elevation at its maximum: zero rows.
            assert_eq!(pred.partials[1], [0.0; 6]);
            assert_eq!(pred.partials[2], [0.0; 6]);
            // d range / dh = 1 straight up.
            assert!((pred.partials[0][H] - 1.0).abs() < 1e-12);
        }
    }

    #[test]
    fn radar_round_trip() {
        for lat in [0.0, 45.0, 89.99, -60.0] {
            for alt in [-5.0, 0.0, 120.0, 1500.0] {
                let site = Site::wgs84(deg(lat), deg(-75.0), alt);
                for (range, az, el) in [(300.0, 0.3, 0.1), (2500.0, 4.0, 1.2), (50.0, 6.2, -0.05)] {
                    let p = radar_to_ecef_km(&site, range, az, el);
                    let (r2, az2, el2) = radar_from_ecef(&site, p);
                    assert!((r2 - range).abs() < 1e-9, "range {r2} vs {range}");
                    assert!(wrap_angle_rad(az2 - az).abs() < 1e-9);
                    assert!((el2 - el).abs() < 1e-9);
                }
            }
        }
    }

    #[test]
    fn wgs84_round_trip() {
        for lat in [0.0, 45.0, 89.99, -60.0, 90.0, -89.9999] {
            for lon in [0.0, 123.4, -179.99] {
                for alt in [-10.0, -5.0, 0.0, 120.0, 1500.0, 2000.0] {
                    let p = wgs84_to_ecef_km(deg(lat), deg(lon), alt);
                    let (lat2, lon2, alt2) = ecef_to_wgs84(p);
                    assert!(
                        (lat2 - deg(lat)).abs() < 1e-12,
                        "lat {lat} alt {alt}: {}",
                        lat2 - deg(lat)
                    );
                    assert!((alt2 - alt).abs() < 1e-9, "alt {lat} {alt}: {}", alt2 - alt);
                    if lat.abs() < 90.0 {
                        assert!(wrap_angle_rad(lon2 - deg(lon)).abs() < 1e-12);
                    }
                    // Recomputing the point closes to 1e-9 km.
                    let q = wgs84_to_ecef_km(lat2, lon2, alt2);
                    assert!(norm(sub(p, q)) < 1e-9);
                }
            }
        }
    }

    #[test]
    fn spherical_round_trip() {
        for lat in [0.0, 45.0, 89.99, -60.0] {
            for alt in [-5.0, 0.0, 120.0, 1500.0] {
                let p = spherical_to_ecef_km(deg(lat), deg(-170.0), alt, R);
                let (lat2, lon2, alt2) = ecef_to_spherical(p, R);
                assert!((lat2 - deg(lat)).abs() < 1e-12);
                assert!(wrap_angle_rad(lon2 - deg(-170.0)).abs() < 1e-12);
                assert!((alt2 - alt).abs() < 1e-9);
            }
        }
    }

    #[test]
    fn wgs84_known_value() {
        let p = wgs84_to_ecef_km(deg(45.0), 0.0, 0.0);
        assert!((p[0] - 4517.590879).abs() < 1e-6, "x {}", p[0]);
        assert!(p[1].abs() < 1e-12);
        assert!((p[2] - 4487.348409).abs() < 1e-6, "z {}", p[2]);
        // Equator and pole: a and b.
        let q = wgs84_to_ecef_km(0.0, 0.0, 0.0);
        assert!((q[0] - WGS84_A_KM).abs() < 1e-12);
        let n = wgs84_to_ecef_km(FRAC_PI_2, 0.0, 0.0);
        assert!((n[2] - 6356.752314245).abs() < 1e-8, "b {}", n[2]);
    }

    #[test]
    fn range_rate_is_time_derivative_of_range() {
        let dt = 1e-3;
        for (site, x) in cases() {
            let pred = radar_predict(&site, &x, R);
            let p = state_position_ecef_km(&x, R);
            let vel = state_velocity_ecef_km_s(&x);
            let at = |t: f64| {
                let q = [p[0] + vel[0] * t, p[1] + vel[1] * t, p[2] + vel[2] * t];
                // Through the state, so the model's position path is exercised too.
                let (lat, lon, h) = ecef_to_spherical(q, R);
                radar_predict(&site, &[x[V], x[GAMMA], x[PSI], h, lat, lon], R).range_km
            };
            let fd = (at(dt) - at(-dt)) / (2.0 * dt);
            assert!(
                (fd - pred.range_rate_km_s).abs() < 1e-7,
                "fd {fd} vs {}",
                pred.range_rate_km_s
            );
        }
    }

    #[test]
    fn velocity_convention() {
        // Heading 90 deg, level, on the equator at lon 0: due east = +y.
        let x = [7.0, 0.0, FRAC_PI_2, 100.0, 0.0, 0.0];
        let v = state_velocity_ecef_km_s(&x);
        assert!((v[0]).abs() < 1e-12 && (v[1] - 7.0).abs() < 1e-12 && v[2].abs() < 1e-12);
        // Heading 0 = north = +z there; gamma 90 = up = +x.
        let v = state_velocity_ecef_km_s(&[7.0, 0.0, 0.0, 100.0, 0.0, 0.0]);
        assert!((v[2] - 7.0).abs() < 1e-12);
        let v = state_velocity_ecef_km_s(&[7.0, FRAC_PI_2, 0.0, 100.0, 0.0, 0.0]);
        assert!((v[0] - 7.0).abs() < 1e-12);
    }

    #[test]
    fn wrap_angle_range() {
        assert_eq!(wrap_angle_rad(PI), PI);
        assert!((wrap_angle_rad(-PI) - PI).abs() < 1e-15);
        assert!((wrap_angle_rad(TAU - 0.1) + 0.1).abs() < 1e-12);
        assert!((wrap_angle_rad(0.1 - TAU) - 0.1).abs() < 1e-12);
        assert!((wrap_angle_rad(7.0 * PI + 0.2) - (0.2 - PI)).abs() < 1e-12);
        assert_eq!(wrap_angle_rad(0.0), 0.0);
        let tiny = wrap_angle_rad(-1e-300);
        assert!(tiny > -PI && tiny <= PI);
    }
}
