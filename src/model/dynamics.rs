//! The 3-DOF point-mass equations of motion over a spherical Earth (docs/model.md, "Equations of motion", after
//! Vinh, "Hypersonic and Planetary Entry Flight Mechanics", ch. 2, non-rotating).

use super::{state::idx, trig::sin_cos_n, Aero, Earth};
use crate::integrate::OdeSystem;

/// Sign convention of the great-circle term of the heading rate.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum HeadingRate {
    /// psi' = … + (v/r) cos(gamma) sin(psi) tan(lat): heading from north, correct.
    #[default]
    Correct,
    /// psi' = … − (v/r) cos(gamma) sin(psi) tan(lat): the sign the thesis's code
    /// carried, kept to reproduce its published trajectories.
    Thesis,
}

impl HeadingRate {
    /// Sign applied to the great-circle term.
    pub fn sign(self) -> f64 {
        match self {
            HeadingRate::Correct => 1.0,
            HeadingRate::Thesis => -1.0,
        }
    }
}

/// What of the vehicle enters the dynamics or the derived quantities.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Vehicle {
    /// Mass per reference area m/S (kg/m²). Only CD S/m and CL S/m are observable.
    pub mass_per_area_kg_m2: f64,
    /// Nose radius for the Sutton–Graves heating rate (m).
    pub nose_radius_m: f64,
    /// The fit's smooth correction of CL and CD with Mach, common to every
    /// segment (none unless a fit estimates it; `model::mach_correction`).
    pub mach_correction: super::MachCorrection,
}

impl Default for Vehicle {
    /// The thesis vehicle: 4536 kg over 18.73 m², 1 m nose radius.
    fn default() -> Self {
        Vehicle {
            mass_per_area_kg_m2: super::constants::THESIS_MASS_PER_AREA_KG_M2,
            nose_radius_m: 1.0,
            mach_correction: super::MachCorrection::none(),
        }
    }
}

/// The nine-state equations of docs/model.md ("Nine-state equations") for one segment of the schedule:
///
/// ```text
/// v'     = -k CD v² - g sin(gamma)
/// gamma' = k CL v cos(sigma) + (v/r - g/v) cos(gamma)
/// psi'   = k CL v sin(sigma) / cos(gamma) ± (v/r) cos(gamma) sin(psi) tan(lat)
/// h'     = v sin(gamma)
/// s'     = v cos(gamma)
/// n'     = v cos(gamma) cos(psi)
/// e'     = v cos(gamma) sin(psi)
/// lat'   = v cos(gamma) cos(psi) / r
/// lon'   = v cos(gamma) sin(psi) / (r cos(lat))
/// ```
///
/// with r = Re + h and k = rho S / (2 m) (1/km).
///
/// Over a rotating Earth (omega = `Earth::rotation_rad_s` ≠ 0) the Earth-relative
/// state gains the Coriolis and transport terms of Vinh's full equations (Vinh,
/// Busemann & Culp 1980, eqs. 2.17–2.19, written for the heading from north as in
/// Lu, "Entry guidance: a unified method", JGCD 37(3), 2014, eq. 1):
///
/// ```text
/// v'     += omega² r cos(lat) (sin(gamma) cos(lat) − cos(gamma) sin(lat) cos(psi))
/// gamma' += 2 omega cos(lat) sin(psi)
///         + (omega² r / v) cos(lat) (cos(gamma) cos(lat) + sin(gamma) sin(lat) cos(psi))
/// psi'   += −2 omega (tan(gamma) cos(psi) cos(lat) − sin(lat))
///         + (omega² r / (v cos(gamma))) sin(psi) sin(lat) cos(lat)
/// ```
#[derive(Clone, Debug)]
pub struct EntryDynamics {
    earth: Earth,
    heading_sign: f64,
    /// rho [kg/m³] → k [1/km]: 1e3 / (2 m/S).
    k_per_rho: f64,
    cd: f64,
    /// The segment's CL, and CL cos(sigma), CL sin(sigma) at its bank.
    lift_coefficient: f64,
    cl_cos_bank: f64,
    cl_sin_bank: f64,
    /// The segment's CL and CD factors against Mach, if any.
    mach: Option<std::sync::Arc<super::MachFactors>>,
    /// The fit's Mach correction (empty: none) and its values at its anchor.
    mach_correction: super::MachCorrection,
    mach_anchor: (f64, f64),
}

impl EntryDynamics {
    /// The equations for `earth`, `vehicle` and one segment `aero`.
    pub fn new(earth: &Earth, vehicle: &Vehicle, aero: &Aero, heading: HeadingRate) -> Self {
        let (sb, cb) = aero.bank_rad.sin_cos();
        EntryDynamics {
            earth: earth.clone(),
            heading_sign: heading.sign(),
            k_per_rho: 1e3 / (2.0 * vehicle.mass_per_area_kg_m2),
            cd: aero.cd,
            lift_coefficient: aero.cl,
            cl_cos_bank: aero.cl * cb,
            cl_sin_bank: aero.cl * sb,
            mach: aero.mach.clone(),
            mach_correction: vehicle.mach_correction,
            mach_anchor: vehicle.mach_correction.anchor_values(),
        }
    }
}

/// The right-hand side at one state, with the intermediate values the variational
/// equations reuse.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Rates {
    pub sg: f64,
    pub cg: f64,
    pub sp: f64,
    pub cp: f64,
    pub sl: f64,
    pub cl: f64,
    pub r: f64,
    pub g: f64,
    pub k: f64,
    /// v' (km/s²).
    pub dv: f64,
    /// gamma' (rad/s).
    pub dgamma: f64,
    /// psi' (rad/s).
    pub dpsi: f64,
    /// h' (km/s).
    pub dh: f64,
    /// s' = v cos(gamma) (km/s).
    pub ground: f64,
    /// lat' (rad/s).
    pub dlat: f64,
    /// lon' (rad/s).
    pub dlon: f64,
    /// The coefficients in force: CD, CL cos(sigma), CL sin(sigma) (the segment's
    /// times its Mach factors, when it has any).
    pub cd: f64,
    pub clc: f64,
    pub cls: f64,
    /// With the fit's Mach correction: u = ln M, ∂u/∂h, d and l with their
    /// slopes, and e^(d+l), for the variational equations.
    pub mach: Option<MachTerms>,
}

/// The Mach correction where the equations were evaluated (`Rates::mach`).
#[derive(Clone, Copy, Debug)]
pub(crate) struct MachTerms {
    /// u = ln M.
    pub ln_mach: f64,
    /// ∂u/∂h (1/km).
    pub dln_mach_dh: f64,
    /// d, l and their slopes.
    pub factors: super::mach_correction::MachFactorsAt,
    /// e^(d+l), the factor of CL.
    pub cl_factor: f64,
}

impl EntryDynamics {
    /// The equations of docs/model.md ("Nine-state equations") at (v, gamma, psi, h, lat): the one place they are
    /// written, shared by the nine-state system and the variational equations.
    #[inline(always)]
    pub(crate) fn rates(&self, v: f64, gamma: f64, psi: f64, h: f64, lat: f64) -> Rates {
        self.rates_with_lift(v, gamma, psi, h, lat, self.cl_cos_bank, self.cl_sin_bank)
    }

    /// [`Self::rates`] with the lift split `cl_cos_bank`, `cl_sin_bank` in place of
    /// the segment's (CL cos(sigma), CL sin(sigma) of a bank that changes during a
    /// roll, `model::roll`).
    #[inline(always)]
    #[allow(clippy::too_many_arguments)]
    pub(crate) fn rates_with_lift(
        &self,
        v: f64,
        gamma: f64,
        psi: f64,
        h: f64,
        lat: f64,
        cl_cos_bank: f64,
        cl_sin_bank: f64,
    ) -> Rates {
        let ([sg, sp, sl], [cg, cp, cl]) = sin_cos_n([gamma, psi, lat]);
        let r = self.earth.radius_km + h;
        let g = self.earth.gravity.accel_km_s2(r);
        let (h_air, _) = self.earth.air_altitude_km(h, sl, cl);
        let k = self.k_per_rho * self.earth.density_kg_m3(h_air);
        // Four reciprocals that start together (1/r and 1/v before the sines are
        // known): the evaluation is latency-bound, and chained divisions were a
        // third of it.
        let (inv_r, inv_v, inv_cg, inv_cl) = (1.0 / r, 1.0 / v, 1.0 / cg, 1.0 / cl);
        let kv = k * v;
        // CL and CD in force: the segment's, times their factors at the Mach
        // number when the vehicle has them.
        let (cd, clc, cls) = match &self.mach {
            None => (self.cd, cl_cos_bank, cl_sin_bank),
            Some(m) => {
                let mach = v * 1e3 / self.earth.atmosphere.speed_of_sound_m_s(h_air);
                let (fl, fd) = m.at(mach);
                (self.cd * fd, cl_cos_bank * fl, cl_sin_bank * fl)
            }
        };
        // The fit's Mach correction, when it has one: CD e^d, CL e^(d + l).
        let mach = (!self.mach_correction.is_empty()).then(|| {
            let (u, du_dh, f) = self.mach_at(v, h_air);
            MachTerms {
                ln_mach: u,
                dln_mach_dh: du_dh,
                factors: f,
                cl_factor: (f.ln_cd + f.ln_ld).exp(),
            }
        });
        let (cd, clc, cls) = match mach {
            None => (cd, clc, cls),
            Some(m) => (
                cd * m.factors.ln_cd.exp(),
                clc * m.cl_factor,
                cls * m.cl_factor,
            ),
        };
        let v_r = v * inv_r;
        let ground = v * cg;
        let ground_r = ground * inv_r;
        let mut rates = Rates {
            sg,
            cg,
            sp,
            cp,
            sl,
            cl,
            r,
            g,
            k,
            dv: -kv * v * cd - g * sg,
            dgamma: kv * clc + (v_r - g * inv_v) * cg,
            dpsi: kv * cls * inv_cg + (self.heading_sign * v_r) * (cg * sp) * (sl * inv_cl),
            dh: v * sg,
            ground,
            dlat: ground_r * cp,
            dlon: ground_r * (sp * inv_cl),
            cd,
            clc,
            cls,
            mach,
        };
        if self.earth.rotation_rad_s != 0.0 {
            let w = self.earth.rotation_rad_s;
            let w2r = w * w * r;
            rates.dv += w2r * cl * (sg * cl - cg * sl * cp);
            rates.dgamma += 2.0 * w * cl * sp + w2r / v * cl * (cg * cl + sg * sl * cp);
            rates.dpsi += -2.0 * w * (sg / cg * cp * cl - sl) + w2r / (v * cg) * sp * sl * cl;
        }
        rates
    }

    /// u = ln(M), ∂u/∂h and the Mach correction's d, l and slopes at speed `v`
    /// and air altitude `h_air`.
    #[inline]
    pub(crate) fn mach_at(
        &self,
        v: f64,
        h_air: f64,
    ) -> (f64, f64, super::mach_correction::MachFactorsAt) {
        let (u, du_dh) = self.mach_correction.ln_mach(v, h_air);
        (
            u,
            du_dh,
            self.mach_correction.at_relative(u, self.mach_anchor),
        )
    }

    pub(crate) fn mach_correction(&self) -> &super::MachCorrection {
        &self.mach_correction
    }

    pub(crate) fn earth(&self) -> &Earth {
        &self.earth
    }
    pub(crate) fn heading_sign(&self) -> f64 {
        self.heading_sign
    }
    pub(crate) fn k_per_rho(&self) -> f64 {
        self.k_per_rho
    }
}

impl OdeSystem for EntryDynamics {
    fn dim(&self) -> usize {
        super::state::DIM
    }

    #[inline(always)]
    fn rhs(&self, _t: f64, y: &[f64], d: &mut [f64]) {
        let f = self.rates(
            y[idx::V],
            y[idx::GAMMA],
            y[idx::PSI],
            y[idx::H],
            y[idx::LAT],
        );
        nine_state_rates(&f, d);
    }
}

impl EntryDynamics {
    /// The nine-state right-hand side with the segment's CL flown at the bank
    /// `bank_rad` (a roll in progress, `model::roll`).
    pub fn rhs_at_bank(&self, bank_rad: f64, y: &[f64], d: &mut [f64]) {
        let (sb, cb) = bank_rad.sin_cos();
        let f = self.rates_with_lift(
            y[idx::V],
            y[idx::GAMMA],
            y[idx::PSI],
            y[idx::H],
            y[idx::LAT],
            self.lift_coefficient * cb,
            self.lift_coefficient * sb,
        );
        nine_state_rates(&f, d);
    }
}

/// The nine states' rates (docs/model.md, "Nine-state equations") from `f`.
#[inline(always)]
fn nine_state_rates(f: &Rates, d: &mut [f64]) {
    d[idx::V] = f.dv;
    d[idx::GAMMA] = f.dgamma;
    d[idx::PSI] = f.dpsi;
    d[idx::H] = f.dh;
    d[idx::S] = f.ground;
    d[idx::N] = f.ground * f.cp;
    d[idx::E] = f.ground * f.sp;
    d[idx::LAT] = f.dlat;
    d[idx::LON] = f.dlon;
}
