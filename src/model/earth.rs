//! The planet: its radius, gravity and atmosphere.

use super::{constants::EARTH_RADIUS_KM, Atmosphere, DensityCorrection, Gravity};

/// A spherical Earth (docs/model.md, "Altitude datum", "Rotating Earth"), non-rotating unless `rotation_rad_s` is set.
#[derive(Clone, Debug, PartialEq)]
pub struct Earth {
    /// Radius Re (km); altitude is measured above this sphere.
    pub radius_km: f64,
    /// Gravity model.
    pub gravity: Gravity,
    /// Atmosphere model.
    pub atmosphere: Atmosphere,
    /// Rotation rate omega (rad/s) about the polar axis; 0 for the thesis's
    /// non-rotating Earth, `EARTH_ROTATION_RAD_S` for Vinh's full equations. The
    /// state is Earth-relative either way.
    pub rotation_rad_s: f64,
    /// What altitude the air and the ground are measured in.
    pub altitude_datum: AltitudeDatum,
    /// A smooth correction of the atmosphere's density with altitude, rho =
    /// rho_model exp(delta(h)) (none unless a fit estimates it).
    pub density_correction: DensityCorrection,
}

/// The surface the atmosphere's altitude and the ground (h = 0) refer to. The
/// dynamics stay those of a sphere (r = Re + h, central gravity) either way.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum AltitudeDatum {
    /// The model sphere (the thesis's model): the air altitude is the state's h.
    #[default]
    Sphere,
    /// The WGS-84 ellipsoid: the air altitude is the height of the point above the
    /// ellipsoid along its radius, r − R(lat), with R(lat) = b / sqrt(1 − e² cos²lat)
    /// the ellipsoid's geocentric radius (within a metre of the geodetic height
    /// below 200 km). Over the poles the sphere of 6378 km stands 21 km above it.
    Wgs84,
}

use crate::geodesy::{WGS84_B_KM, WGS84_E2};

impl Earth {
    /// The altitude the air (and the ground) sees at state altitude `h_km` and
    /// geocentric latitude with sine `sin_lat` and cosine `cos_lat`, and its
    /// derivative with respect to the latitude (km/rad); d/dh is 1.
    #[inline]
    pub fn air_altitude_km(&self, h_km: f64, sin_lat: f64, cos_lat: f64) -> (f64, f64) {
        match self.altitude_datum {
            AltitudeDatum::Sphere => (h_km, 0.0),
            AltitudeDatum::Wgs84 => {
                let q = 1.0 - WGS84_E2 * cos_lat * cos_lat;
                let r_ell = WGS84_B_KM / q.sqrt();
                // dR/dlat = −b e² sin cos / q^(3/2); the air altitude is r − R.
                let dr_dlat = -WGS84_B_KM * WGS84_E2 * sin_lat * cos_lat / (q * q.sqrt());
                (self.radius_km + h_km - r_ell, -dr_dlat)
            }
        }
    }
}

impl Earth {
    /// The air's density (kg/m³) at air altitude `h_air_km`: the atmosphere's,
    /// times exp(delta(h)) of the density correction.
    #[inline]
    pub fn density_kg_m3(&self, h_air_km: f64) -> f64 {
        let (delta, _) = self.density_correction.value_and_slope(h_air_km);
        self.atmosphere.density_times_exp(h_air_km, delta)
    }

    /// The air's density (kg/m³) and its altitude derivative (kg/m³ per km) at air
    /// altitude `h_air_km`, the correction included:
    /// d/dh [rho_m e^delta] = (rho_m' + rho_m delta') e^delta.
    #[inline]
    pub fn density_and_slope(&self, h_air_km: f64) -> (f64, f64) {
        let (rho, slope) = self.atmosphere.density_and_slope(h_air_km);
        if self.density_correction.is_empty() {
            return (rho, slope);
        }
        let (delta, d_delta) = self.density_correction.value_and_slope(h_air_km);
        let e = delta.exp();
        (rho * e, (slope + rho * d_delta) * e)
    }
}

impl Default for Earth {
    /// The thesis's Earth: Re = 6378 km, constant g, exponential atmosphere.
    fn default() -> Self {
        Earth {
            radius_km: EARTH_RADIUS_KM,
            gravity: Gravity::default(),
            atmosphere: Atmosphere::default(),
            rotation_rad_s: 0.0,
            altitude_datum: AltitudeDatum::Sphere,
            density_correction: DensityCorrection::none(),
        }
    }
}
