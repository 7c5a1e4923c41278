//! A truth the fit did not make: the thesis vehicle flown as a point mass in
//! inertial Cartesian coordinates (position and velocity vectors about the centre of
//! a non-rotating spherical Earth) with classic fixed-step Runge–Kutta 4, sharing
//! no code with the tool's nine-state equations or its Dormand–Prince integrator.
//!
//! The forces, written from the physics and not from docs/model.md's equations:
//! gravity g toward the centre (constant magnitude, as the thesis's Earth), drag
//! along −v̂ of magnitude ρ v² S CD / (2m), and lift of magnitude ρ v² S CL / (2m)
//! perpendicular to v, at the bank angle σ from the vertical plane through v: the
//! direction cos σ · û⊥ + sin σ · (v̂ × û⊥), û⊥ the upward unit vector perpendicular
//! to v, so that a positive bank lifts to the right of the velocity seen from behind
//! (docs/model.md's convention, written here from the geometry). Density
//! ρ = ρ_s exp(−h/H) on the 6378-km sphere, or a tabulated profile (an NRLMSIS
//! table of data/atmospheres/, read here by its own few lines and interpolated
//! linearly in ln ρ). CL, CD and the bank may step at given times
//! (a maneuver), and a bank step may take time: with a roll rate, the bank moves
//! linearly from the old value to the new one over |Δσ|/rate, centred on the step's
//! time. The RK4 grid has a node at every step time and every output time.
//!
//! CL and CD may drift with Mach (the shape of a real aerodynamic database): each
//! times a factor interpolated linearly in Mach between `(mach, factor)` rows and
//! held at the end rows outside, the Mach number the speed over the speed of sound
//! sqrt(γ R T) of the air's temperature: a table's own column, else the U.S.
//! Standard Atmosphere 1976's temperature written here from its layers (to 86 km,
//! then its isothermal layer, elliptical and linear pieces to 120 km, held above).
//! The fit models a drift as B-splines in ln Mach on its own speed of sound: another
//! function family, another temperature. Simplified against US76 where it does not
//! matter for these tests: the molecular temperature to 86 km (0.08 K from the
//! kinetic one at its top), R held above 86 km (the speed of sound ~5 % low at
//! 120 km, where the tables are flat), 360 K held above 120 km.

use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use reentry_fit::track::{Geodetic, Observation, Track};

type V3 = [f64; 3];

fn add(a: V3, b: V3, s: f64) -> V3 {
    [a[0] + s * b[0], a[1] + s * b[1], a[2] + s * b[2]]
}
fn dot(a: V3, b: V3) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}
fn norm(a: V3) -> f64 {
    dot(a, a).sqrt()
}
fn scale(a: V3, s: f64) -> V3 {
    [s * a[0], s * a[1], s * a[2]]
}
fn cross(a: V3, b: V3) -> V3 {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

/// The thesis's Earth and vehicle (docs/model.md, "Reference scenarios"), as plain
/// numbers.
#[derive(Clone, Debug)]
pub struct CartesianVehicle {
    pub radius_km: f64,
    pub g_km_s2: f64,
    pub rho_sea_level_kg_m3: f64,
    pub scale_height_km: f64,
    /// When set, the air instead: (altitude km, density kg/m³, temperature K),
    /// altitude increasing, ln ρ and T linear between rows and ln ρ extrapolated
    /// from the end rows (T held).
    pub air_table: Option<Vec<(f64, f64, f64)>>,
    pub mass_per_area_kg_m2: f64,
    pub cd: f64,
    /// CL from the start, then `(t_s, cl)` from each time on.
    pub cl: f64,
    pub cl_steps: Vec<(f64, f64)>,
    /// CD from each time on (after `cd` from the start).
    pub cd_steps: Vec<(f64, f64)>,
    /// The factors of CL and CD against Mach, `(mach, factor)` with Mach increasing
    /// (empty: 1).
    pub cl_mach: Vec<(f64, f64)>,
    pub cd_mach: Vec<(f64, f64)>,
    /// The bank (deg) from the start, then `(t_s, bank_deg)` from each time on.
    pub bank_deg: f64,
    pub bank_steps: Vec<(f64, f64)>,
    /// None: a bank step is instantaneous; else the roll's rate (deg/s), each roll
    /// centred on its step's time.
    pub roll_rate_deg_s: Option<f64>,
}

impl CartesianVehicle {
    /// The thesis-constant vehicle (CL 0.8, CD 1.3, m/S 4536/18.73).
    pub fn thesis_constant() -> Self {
        CartesianVehicle {
            radius_km: 6378.0,
            g_km_s2: 9.81e-3,
            rho_sea_level_kg_m3: 1.752,
            scale_height_km: 6.7,
            air_table: None,
            mass_per_area_kg_m2: 4536.0 / 18.73,
            cd: 1.3,
            cl: 0.8,
            cl_steps: Vec::new(),
            cd_steps: Vec::new(),
            cl_mach: Vec::new(),
            cd_mach: Vec::new(),
            bank_deg: 0.0,
            bank_steps: Vec::new(),
            roll_rate_deg_s: None,
        }
    }

    /// The bank (rad) at `t`: steps, or linear rolls centred on the steps' times.
    fn bank_at(&self, t: f64) -> f64 {
        let mut bank = self.bank_deg;
        for &(ts, to) in &self.bank_steps {
            match self.roll_rate_deg_s {
                None if t >= ts => bank = to,
                Some(rate) => {
                    let half = 0.5 * (to - bank).abs() / rate;
                    if t >= ts + half {
                        bank = to;
                    } else if t > ts - half {
                        bank += (to - bank) * (t - (ts - half)) / (2.0 * half);
                        break;
                    } else {
                        break;
                    }
                }
                None => break,
            }
        }
        bank.to_radians()
    }

    /// This vehicle in the air of the table at `path` (`alt_km,density_kg_m3,
    /// temperature_k` rows after `#` comments and a header).
    pub fn in_air_table(mut self, path: &std::path::Path) -> Self {
        let text = std::fs::read_to_string(path).unwrap();
        let rows: Vec<(f64, f64, f64)> = text
            .lines()
            .filter(|l| !l.starts_with('#') && !l.starts_with("alt_km"))
            .map(|l| {
                let mut f = l.split(',').map(|x| x.trim().parse::<f64>().unwrap());
                (f.next().unwrap(), f.next().unwrap(), f.next().unwrap())
            })
            .collect();
        assert!(rows.len() > 2 && rows.windows(2).all(|w| w[1].0 > w[0].0));
        self.air_table = Some(rows);
        self
    }

    /// The density (kg/m³) at `h_km`.
    pub fn density(&self, h_km: f64) -> f64 {
        let Some(rows) = &self.air_table else {
            return self.rho_sea_level_kg_m3 * (-h_km / self.scale_height_km).exp();
        };
        let k = rows
            .partition_point(|r| r.0 <= h_km)
            .clamp(1, rows.len() - 1);
        let ((h0, r0, _), (h1, r1, _)) = (rows[k - 1], rows[k]);
        (r0.ln() + (h_km - h0) / (h1 - h0) * (r1.ln() - r0.ln())).exp()
    }

    /// The air's temperature (K) at `h_km`: the table's, else US76's.
    fn temperature_k(&self, h_km: f64) -> f64 {
        let Some(rows) = &self.air_table else {
            return us76_temperature_k(h_km);
        };
        let k = rows
            .partition_point(|r| r.0 <= h_km)
            .clamp(1, rows.len() - 1);
        let ((h0, _, t0), (h1, _, t1)) = (rows[k - 1], rows[k]);
        let w = ((h_km - h0) / (h1 - h0)).clamp(0.0, 1.0);
        t0 + w * (t1 - t0)
    }

    /// The Mach number at `speed_km_s` and `h_km`: a = sqrt(γ R T), γ = 1.4,
    /// R = 287.053 J/(kg K) (US76's R*/M0).
    pub fn mach(&self, speed_km_s: f64, h_km: f64) -> f64 {
        1e3 * speed_km_s / (1.4 * 287.053 * self.temperature_k(h_km)).sqrt()
    }

    fn cl_at(&self, t: f64) -> f64 {
        self.cl_steps
            .iter()
            .rfind(|(ts, _)| t >= *ts)
            .map_or(self.cl, |s| s.1)
    }

    fn cd_at(&self, t: f64) -> f64 {
        self.cd_steps
            .iter()
            .rfind(|(ts, _)| t >= *ts)
            .map_or(self.cd, |s| s.1)
    }

    /// d(r, v)/dt (km, km/s), with `cl`, `cd` (before their Mach factors) and the
    /// bank `bank_rad` in force.
    fn rate(&self, r: V3, v: V3, (cl, cd): (f64, f64), bank_rad: f64) -> (V3, V3) {
        let rn = norm(r);
        let up = scale(r, 1.0 / rn);
        let speed = norm(v);
        let vhat = scale(v, 1.0 / speed);
        let h = rn - self.radius_km;
        let rho = self.density(h);
        let mach = self.mach(speed, h);
        let (cl, cd) = (
            cl * table_factor(&self.cl_mach, mach),
            cd * table_factor(&self.cd_mach, mach),
        );
        // ρ (kg/m³) v² (m²/s²) / (2 m/S) in m/s², then km/s².
        let q_over_ms = rho * (speed * 1e3).powi(2) / (2.0 * self.mass_per_area_kg_m2) * 1e-3;
        let up_perp = add(up, vhat, -dot(up, vhat));
        let up_perp = scale(up_perp, 1.0 / norm(up_perp));
        // Right of the velocity, seen from behind: v̂ × û⊥ (north × up = east).
        let right = cross(vhat, up_perp);
        let lift_dir = add(scale(up_perp, bank_rad.cos()), right, bank_rad.sin());
        let mut a = scale(up, -self.g_km_s2);
        a = add(a, vhat, -q_over_ms * cd);
        a = add(a, lift_dir, q_over_ms * cl);
        (v, a)
    }

    /// Flies from `alt_km`, `v_km_s`, flight-path angle `gamma_rad`, heading `psi_deg`
    /// (clockwise from north) at `lat_deg`, `lon_deg`, with RK4 steps of `dt_s`,
    /// returning (t, lat, lon, alt) every `out_s` until the ground or `t_end_s`.
    #[allow(clippy::too_many_arguments)]
    pub fn fly(
        &self,
        alt_km: f64,
        v_km_s: f64,
        gamma_rad: f64,
        psi_deg: f64,
        lat_deg: f64,
        lon_deg: f64,
        dt_s: f64,
        out_s: f64,
        t_end_s: f64,
    ) -> Vec<[f64; 4]> {
        let (lat, lon, psi) = (
            lat_deg.to_radians(),
            lon_deg.to_radians(),
            psi_deg.to_radians(),
        );
        let up = [lat.cos() * lon.cos(), lat.cos() * lon.sin(), lat.sin()];
        let east = [-lon.sin(), lon.cos(), 0.0];
        let north = [-lat.sin() * lon.cos(), -lat.sin() * lon.sin(), lat.cos()];
        let mut r = scale(up, self.radius_km + alt_km);
        let horiz = add(scale(north, psi.cos()), east, psi.sin());
        let mut v = add(
            scale(horiz, v_km_s * gamma_rad.cos()),
            up,
            v_km_s * gamma_rad.sin(),
        );
        let steps_per_out = (out_s / dt_s).round() as usize;
        let mut out = vec![geo(0.0, r, self.radius_km)];
        let mut step = 0usize;
        loop {
            let t = step as f64 * dt_s;
            if t >= t_end_s - 1e-9 {
                break;
            }
            // A CL or bank step inside this RK4 step? The grid must have a node
            // there: steps take the step's midpoint value; a roll is continuous and
            // is evaluated at each stage's time.
            let cl = (self.cl_at(t + 0.5 * dt_s), self.cd_at(t + 0.5 * dt_s));
            let bank = |ts: f64| match self.roll_rate_deg_s {
                None => self.bank_at(t + 0.5 * dt_s),
                Some(_) => self.bank_at(ts),
            };
            let h = 0.5 * dt_s;
            let (k1r, k1v) = self.rate(r, v, cl, bank(t));
            let (k2r, k2v) = self.rate(add(r, k1r, h), add(v, k1v, h), cl, bank(t + h));
            let (k3r, k3v) = self.rate(add(r, k2r, h), add(v, k2v, h), cl, bank(t + h));
            let (k4r, k4v) = self.rate(add(r, k3r, dt_s), add(v, k3v, dt_s), cl, bank(t + dt_s));
            for i in 0..3 {
                r[i] += dt_s / 6.0 * (k1r[i] + 2.0 * k2r[i] + 2.0 * k3r[i] + k4r[i]);
                v[i] += dt_s / 6.0 * (k1v[i] + 2.0 * k2v[i] + 2.0 * k3v[i] + k4v[i]);
            }
            step += 1;
            if norm(r) <= self.radius_km {
                break;
            }
            if step.is_multiple_of(steps_per_out) {
                out.push(geo(step as f64 * dt_s, r, self.radius_km));
            }
        }
        out
    }
}

/// A factor interpolated linearly in Mach between `rows`, held outside (1 if empty).
fn table_factor(rows: &[(f64, f64)], mach: f64) -> f64 {
    if rows.is_empty() {
        return 1.0;
    }
    let k = rows.partition_point(|r| r.0 <= mach);
    if k == 0 {
        return rows[0].1;
    }
    if k == rows.len() {
        return rows[k - 1].1;
    }
    let ((m0, f0), (m1, f1)) = (rows[k - 1], rows[k]);
    f0 + (mach - m0) / (m1 - m0) * (f1 - f0)
}

/// The U.S. Standard Atmosphere 1976's kinetic temperature (K) at geometric
/// altitude `h_km`: linear in geopotential altitude through its seven layers to
/// 84.852 km' (86 km), 186.87 K to 91 km, the elliptical piece to 110 km, +12 K/km
/// to 120 km, held above (NOAA-S/T 76-1562, tables 4 and 5, written from them).
fn us76_temperature_k(h_km: f64) -> f64 {
    const BASES: [(f64, f64); 8] = [
        (0.0, -6.5),
        (11.0, 0.0),
        (20.0, 1.0),
        (32.0, 2.8),
        (47.0, 0.0),
        (51.0, -2.8),
        (71.0, -2.0),
        (84.852, 0.0),
    ];
    if h_km < 86.0 {
        let hp = 6356.766 * h_km / (6356.766 + h_km);
        let mut t = 288.15;
        for (i, &(base, lapse)) in BASES.iter().enumerate().take(7) {
            let top = BASES[i + 1].0;
            if hp <= top {
                return t + lapse * (hp - base);
            }
            t += lapse * (top - base);
        }
        t
    } else if h_km < 91.0 {
        186.8673
    } else if h_km < 110.0 {
        let x = (h_km - 91.0) / 19.942_9;
        263.1905 - 76.3232 * (1.0 - x * x).max(0.0).sqrt()
    } else {
        240.0 + 12.0 * (h_km.min(120.0) - 110.0)
    }
}

/// (t, lat rad, lon rad, alt km) of an inertial position on the sphere.
fn geo(t: f64, r: V3, radius_km: f64) -> [f64; 4] {
    let rn = norm(r);
    [t, (r[2] / rn).asin(), r[1].atan2(r[0]), rn - radius_km]
}

/// A position track of the samples `truth` with seeded Gaussian noise of `sigma_km`
/// on north, east and up, on the sphere.
pub fn noisy_track(truth: &[[f64; 4]], sigma_km: f64, seed: u64, radius_km: f64) -> Track {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let points = truth
        .iter()
        .map(|&[t, lat, lon, alt]| {
            let mut n = || -> f64 { StandardNormal.sample(&mut rng) };
            let (dn, de, du) = (sigma_km * n(), sigma_km * n(), sigma_km * n());
            let r = radius_km + alt;
            Observation {
                t_s: t,
                lat_rad: lat + dn / r,
                lon_rad: lon + de / (r * lat.cos()),
                alt_km: alt + du,
                sigma_h_km: Some(sigma_km),
                sigma_v_km: Some(sigma_km),
                line: 0,
                radar: None,
            }
        })
        .collect();
    Track {
        datum: Some(Geodetic::Sphere),
        ..Track::new("<cartesian truth>".into(), points)
    }
}
