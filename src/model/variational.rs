//! The six-state model the fit integrates (v, gamma, psi, h, lat, lon: the along-track
//! and north/east distances are not observed) together with its forward-sensitivity
//! (variational) equations S' = A S + B, where A = ∂f/∂x and B = ∂f/∂θ for the
//! parameters θ: the L/D and ln(CD) of the segment in force (and its lateral L/D
//! when the bank is fitted: L/D is then the vertical component), the density
//! correction's coefficients and the Mach correction's (a switch time's
//! sensitivity starts at the switch).
//!
//! A piece of a roll in progress (`fit::evaluate` flies the bank changes as rolls
//! when the fit has a roll time, [`RollTerms`]) flies the bank σ(t) of
//! `model::roll`, and its lift columns follow from the chain rule through
//! σ(t) (docs/model.md, "Rolls flown by the fit").
//!
//! Layout of the augmented state: the six states, then one six-vector per parameter
//! column, `y[6 + 6 c + i] = ∂x_i / ∂θ_c`.

use std::ops::Range;

use super::bspline::Basis;
use super::roll::Roll;
use super::{dynamics::EntryDynamics, Aero, Earth, HeadingRate, Vehicle};
use crate::integrate::OdeSystem;

use super::state::idx;
pub use super::state::CORE_DIM;

/// The six-state equations of one segment with their sensitivities to `n_params`
/// parameters; `ld_col` / `ln_cd_col` are the columns of this segment's L/D and
/// ln(CD) (CL = L/D · CD), `density_col` the column of the first coefficient of the
/// Earth's density correction (its others follow) and `mach_col` that of the
/// vehicle's Mach correction (its d coefficients, then its l coefficients), when
/// they are among the parameters. Their B columns, with CD and CL the
/// coefficients in force (the segment's times the Mach factors e^d, e^(d+l)):
/// ∂f/∂(L/D) = CD_j e^(d+l) ∂f/∂CL, ∂f/∂ln(CD) = CD ∂f/∂CD + CL ∂f/∂CL
/// (= ∂f/∂ln rho), ∂f/∂c_k = N_k(h) ∂f/∂ln rho, and for the Mach coefficients
/// (N_k(u) − N_k(u_a)) times ∂f/∂ln rho (d) or CL ∂f/∂CL (l). With the bank
/// fitted (`lat_col` a column), the lift is driven by its components λv = (CL/CD)
/// cos σ and λh = (CL/CD) sin σ (`fit::params`), in which the equations are linear:
/// ∂γ'/∂λv = CD e^(d+l) k v, ∂ψ'/∂λh = CD e^(d+l) k v / cos γ, nothing else.
#[derive(Clone, Debug)]
pub struct VariationalDynamics {
    eq: EntryDynamics,
    cd: f64,
    cos_bank: f64,
    sin_bank: f64,
    n_params: usize,
    /// The columns whose sensitivities this system carries (all `0..n_params`,
    /// or a part of them: [`VariationalDynamics::carrying`]), slot `c - start`.
    carried: Range<usize>,
    ld_col: usize,
    ln_cd_col: usize,
    /// The lateral L/D's column (`usize::MAX`: the bank not fitted).
    lat_col: usize,
    density_col: usize,
    mach_col: usize,
    /// The segment's CL.
    cl: f64,
    /// The roll in progress on this piece, if any.
    roll: Option<RollTerms>,
}

/// A roll in progress during a piece of a segment (`model::roll`): the bank
/// σ(t) = σ_mid + s (t − t_k)/τ between the roll's ends, σ_mid = (σ_k + σ_k+1)/2
/// the mean of the banks either side of switch k, s the sign of their difference
/// and τ the roll time per radian; the segment's |L/D| λ = hypot(λv, λh) flies at
/// it, λv(t) = λ cos σ(t), λh(t) = λ sin σ(t). Each column θ the lift depends on
/// adds (∂γ'/∂λv) ∂λv(t)/∂θ and (∂ψ'/∂λh) ∂λh(t)/∂θ, with
/// ∂λv(t)/∂θ = ∂λ/∂θ cos σ − λ sin σ ∂σ/∂θ and ∂λh(t)/∂θ = ∂λ/∂θ sin σ + λ cos σ ∂σ/∂θ:
/// ∂λ/∂λv = cos σ_j, ∂λ/∂λh = sin σ_j for the segment's own components;
/// ∂σ/∂λv_i = −sin σ_i / (2 λ_i), ∂σ/∂λh_i = cos σ_i / (2 λ_i) for i = k, k+1;
/// ∂σ/∂t_k = −s/τ; ∂σ/∂τ = −s (t − t_k)/τ². The bank is continuous at the roll's
/// ends, so that their moving adds no jump; only |L/D| and CD step, at t_k.
#[derive(Clone, Debug)]
pub struct RollTerms {
    /// The roll.
    pub roll: Roll,
    /// The segment's |L/D|.
    pub lift_to_drag: f64,
    /// The columns the lift depends on during the roll.
    pub columns: Vec<RollColumn>,
}

/// One column's share in a roll's lift: ∂λ/∂θ = `d_lift`, and
/// ∂σ/∂θ = `d_bank` + `d_bank_per_s` t.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RollColumn {
    /// The column.
    pub col: usize,
    /// ∂λ/∂θ (the segment's |L/D| against the column).
    pub d_lift: f64,
    /// ∂σ/∂θ at t = 0 (rad per unit of the column).
    pub d_bank: f64,
    /// The rate of ∂σ/∂θ in t (1/s per unit of the column).
    pub d_bank_per_s: f64,
}

/// f, A = ∂f/∂x and the B columns ∂f/∂CL, ∂f/∂CD at one state.
#[derive(Clone, Copy, Debug)]
pub struct Linearization {
    /// f(x).
    pub f: [f64; CORE_DIM],
    /// A[i][j] = ∂f_i/∂x_j.
    pub a: [[f64; CORE_DIM]; CORE_DIM],
    /// ∂f/∂CL.
    pub b_cl: [f64; CORE_DIM],
    /// ∂f/∂CD.
    pub b_cd: [f64; CORE_DIM],
    /// ∂f/∂ln(rho): what a density factor does (−k CD v², k CL cos(sigma) v,
    /// k CL sin(sigma) v / cos(gamma)); the column of a density-correction
    /// coefficient c_k is this times its basis function N_k(h).
    pub b_ln_rho: [f64; CORE_DIM],
    /// The density correction's basis functions acting at this altitude.
    pub basis: crate::model::density_correction::Basis,
    /// CL ∂f/∂CL: what the Mach correction's l does (the column of an l
    /// coefficient is this times its weight).
    pub b_lift: [f64; CORE_DIM],
    /// e^(d+l), the Mach correction's factor of CL (1 without one).
    pub cl_factor: f64,
    /// The Mach correction's basis functions at this Mach number and at its
    /// anchor (a coefficient weighs their difference), if it has one.
    pub mach_basis: Option<(Basis, Basis)>,
    /// ∂γ'/∂(CL cos σ) = k v and ∂ψ'/∂(CL sin σ) = k v / cos γ: the lift
    /// components' columns (times CD e^(d+l)).
    pub b_lift_components: [f64; 2],
}

impl VariationalDynamics {
    /// The system for one segment. (The columns are separate arguments because
    /// the two callers, the fit's model and the tests, name each.)
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        earth: &Earth,
        vehicle: &Vehicle,
        aero: &Aero,
        heading: HeadingRate,
        n_params: usize,
        ld_col: usize,
        ln_cd_col: usize,
        lat_col: usize,
        density_col: usize,
        mach_col: usize,
    ) -> Self {
        // A check, not a debug assertion: the tests run in release mode. (The fit's
        // segments never carry the simulator's Mach tables: its own Mach
        // correction is a column, `mach_col`.)
        assert!(
            aero.mach.is_none(),
            "the variational equations have no terms for CL/CD factors against Mach"
        );
        let (sin_bank, cos_bank) = aero.bank_rad.sin_cos();
        VariationalDynamics {
            eq: EntryDynamics::new(earth, vehicle, aero, heading),
            cd: aero.cd,
            cos_bank,
            sin_bank,
            n_params,
            carried: 0..n_params,
            ld_col,
            ln_cd_col,
            lat_col,
            density_col,
            mach_col,
            cl: aero.cl,
            roll: None,
        }
    }

    /// This system carrying the sensitivities of the columns `carried` only (a
    /// range within `0..n_params`), column c in slot c − `carried.start`: the
    /// columns' sensitivities are independent of each other given the state, and
    /// the step control reads the state alone, so parts of the columns integrated
    /// apart take the same steps and give the same numbers as all of them at once
    /// (`fit::evaluate` integrates two parts on two cores).
    pub fn carrying(mut self, carried: Range<usize>) -> Self {
        assert!(
            carried.end <= self.n_params,
            "columns {carried:?} beyond the {} parameters",
            self.n_params
        );
        self.carried = carried;
        self
    }

    /// The slot of column `c` among the carried ones, if carried.
    #[inline]
    fn slot(&self, c: usize) -> Option<usize> {
        self.carried.contains(&c).then(|| c - self.carried.start)
    }

    /// This system during a roll (`RollTerms`): the bank that of the roll at the
    /// time, and its lift columns those of the chain rule through it.
    pub fn rolling(mut self, roll: RollTerms) -> Self {
        self.roll = Some(roll);
        self
    }

    /// (sin, cos) of the bank flown at `t_s`: the segment's, or the roll's.
    #[inline]
    fn bank_sin_cos(&self, t_s: f64) -> (f64, f64) {
        match &self.roll {
            None => (self.sin_bank, self.cos_bank),
            Some(r) => r.roll.bank_at(t_s).sin_cos(),
        }
    }

    /// f(x) at `t_s` (the bank of a roll in progress moves).
    #[inline]
    pub fn rates_at(&self, t_s: f64, x: &[f64]) -> [f64; CORE_DIM] {
        use idx::*;
        let (sb, cb) = self.bank_sin_cos(t_s);
        let f = self.eq.rates_with_lift(
            x[V],
            x[GAMMA],
            x[PSI],
            x[H],
            x[LAT],
            self.cl * cb,
            self.cl * sb,
        );
        [f.dv, f.dgamma, f.dpsi, f.dh, f.dlat, f.dlon]
    }

    /// f(x) of the six-state model (docs/model.md, "Six-state model").
    #[inline]
    pub fn rates(&self, x: &[f64]) -> [f64; CORE_DIM] {
        use idx::*;
        let f = self.eq.rates(x[V], x[GAMMA], x[PSI], x[H], x[LAT]);
        [f.dv, f.dgamma, f.dpsi, f.dh, f.dlat, f.dlon]
    }

    /// f, A and B at `x`: the partial derivatives of the equations of docs/model.md, "Nine-state equations".
    #[inline]
    pub fn linearize(&self, x: &[f64]) -> Linearization {
        self.linearize_at_bank(x, self.sin_bank, self.cos_bank)
    }

    /// [`Self::linearize`] with the segment's CL flown at the bank whose sine and
    /// cosine are `sin_bank`, `cos_bank` (a roll in progress).
    #[inline]
    fn linearize_at_bank(&self, x: &[f64], sin_bank: f64, cos_bank: f64) -> Linearization {
        use idx::*;
        let v = x[V];
        let f = self.eq.rates_with_lift(
            v,
            x[GAMMA],
            x[PSI],
            x[H],
            x[LAT],
            self.cl * cos_bank,
            self.cl * sin_bank,
        );
        let earth: &Earth = self.eq.earth();
        let (h_air, dhair_dlat) = earth.air_altitude_km(x[H], f.sl, f.cl);
        let (_, drho_dh) = earth.density_and_slope(h_air);
        let (_, dg_dr) = earth.gravity.accel_and_slope(f.r);
        let dk_dh = self.eq.k_per_rho() * drho_dh;
        let (sg, cg, sp, cp, sl, cl, r, g, k) = (f.sg, f.cg, f.sp, f.cp, f.sl, f.cl, f.r, f.g, f.k);
        let mc = self.eq.mach_correction();
        let (cd, clc, cls, mach) = (f.cd, f.clc, f.cls, f.mach);
        let sgn = self.eq.heading_sign();
        let tl = sl / cl;
        let r2 = r * r;
        let mut a = [[0.0; CORE_DIM]; CORE_DIM];
        // v' = -k CD v² - g sin γ
        a[V][V] = -2.0 * k * cd * v;
        a[V][GAMMA] = -g * cg;
        a[V][H] = -dk_dh * cd * v * v - dg_dr * sg;
        // γ' = k CL cosσ v + (v/r - g/v) cos γ
        a[GAMMA][V] = k * clc + (1.0 / r + g / (v * v)) * cg;
        a[GAMMA][GAMMA] = -(v / r - g / v) * sg;
        a[GAMMA][H] = dk_dh * clc * v + (-v / r2 - dg_dr / v) * cg;
        // ψ' = k CL sinσ v / cos γ + s (v/r) cos γ sin ψ tan(lat)
        let gc = sgn * cg * sp * tl;
        a[PSI][V] = k * cls / cg + gc / r;
        a[PSI][GAMMA] = k * cls * v * sg / (cg * cg) - sgn * (v / r) * sg * sp * tl;
        a[PSI][PSI] = sgn * (v / r) * cg * cp * tl;
        a[PSI][H] = dk_dh * cls * v / cg - gc * v / r2;
        a[PSI][LAT] = sgn * (v / r) * cg * sp / (cl * cl);
        // h' = v sin γ
        a[H][V] = sg;
        a[H][GAMMA] = v * cg;
        // lat' = v cos γ cos ψ / r
        a[LAT][V] = cg * cp / r;
        a[LAT][GAMMA] = -v * sg * cp / r;
        a[LAT][PSI] = -v * cg * sp / r;
        a[LAT][H] = -v * cg * cp / r2;
        // lon' = v cos γ sin ψ / (r cos lat)
        let rc = r * cl;
        a[LON][V] = cg * sp / rc;
        a[LON][GAMMA] = -v * sg * sp / rc;
        a[LON][PSI] = v * cg * cp / rc;
        a[LON][H] = -v * cg * sp / (r2 * cl);
        a[LON][LAT] = v * cg * sp * sl / (rc * cl);
        let w = earth.rotation_rad_s;
        if w != 0.0 {
            // Partials of the Coriolis and transport terms (see EntryDynamics).
            let w2 = w * w;
            let (cl2, sl2, slcl) = (cl * cl, sl * sl, sl * cl);
            let c2l = cl2 - sl2; // d(sin lat cos lat)/d lat
            let tg = sg / cg;
            // v' += ω² r (sγ cl² − cγ cψ sl cl)
            let pv = sg * cl2 - cg * cp * slcl;
            a[V][GAMMA] += w2 * r * (cg * cl2 + sg * cp * slcl);
            a[V][PSI] += w2 * r * cg * sp * slcl;
            a[V][H] += w2 * pv;
            a[V][LAT] += w2 * r * (-2.0 * sg * slcl - cg * cp * c2l);
            // γ' += 2ω cl sψ + (ω² r / v)(cγ cl² + sγ cψ sl cl)
            let pg = cg * cl2 + sg * cp * slcl;
            a[GAMMA][V] += -w2 * r / (v * v) * pg;
            a[GAMMA][GAMMA] += w2 * r / v * (-sg * cl2 + cg * cp * slcl);
            a[GAMMA][PSI] += 2.0 * w * cl * cp - w2 * r / v * sg * sp * slcl;
            a[GAMMA][H] += w2 / v * pg;
            a[GAMMA][LAT] += -2.0 * w * sl * sp + w2 * r / v * (-2.0 * cg * slcl + sg * cp * c2l);
            // ψ' += −2ω (tγ cψ cl − sl) + (ω² r / (v cγ)) sψ sl cl
            let pp = w2 * r / (v * cg);
            a[PSI][V] += -pp / v * sp * slcl;
            a[PSI][GAMMA] += -2.0 * w * cp * cl / (cg * cg) + pp * tg * sp * slcl;
            a[PSI][PSI] += 2.0 * w * tg * sp * cl + pp * cp * slcl;
            a[PSI][H] += w2 / (v * cg) * sp * slcl;
            a[PSI][LAT] += 2.0 * w * (tg * cp * sl + cl) + pp * sp * c2l;
        }
        if dhair_dlat != 0.0 {
            // Over the ellipsoid the air altitude depends on the latitude too: every
            // ∂/∂h of k above has a ∂/∂lat twin, times ∂h_air/∂lat.
            let dk_dlat = dk_dh * dhair_dlat;
            a[V][LAT] += -dk_dlat * cd * v * v;
            a[GAMMA][LAT] += dk_dlat * clc * v;
            a[PSI][LAT] += dk_dlat * cls * v / cg;
        }
        if let Some(m) = mach {
            let (du_dh, fa) = (m.dln_mach_dh, m.factors);
            // The coefficients in force depend on the state through u = ln(v/a(h)):
            // ∂f/∂u = (−k v² CD d', k v CL cosσ (d' + l'), k v CL sinσ (d' + l') / cos γ),
            // ∂u/∂v = 1/v, ∂u/∂h = −a'/a, ∂u/∂lat = ∂u/∂h ∂h_air/∂lat.
            let dl = fa.dln_cd + fa.dln_ld;
            for (i, fu) in [
                (V, -k * v * v * cd * fa.dln_cd),
                (GAMMA, k * v * clc * dl),
                (PSI, k * v * cls / cg * dl),
            ] {
                a[i][V] += fu / v;
                a[i][H] += fu * du_dh;
                a[i][LAT] += fu * du_dh * dhair_dlat;
            }
        }
        let mut b_cl = [0.0; CORE_DIM];
        b_cl[GAMMA] = k * v * cos_bank;
        b_cl[PSI] = k * v * sin_bank / cg;
        let mut b_cd = [0.0; CORE_DIM];
        b_cd[V] = -k * v * v;
        let mut b_ln_rho = [0.0; CORE_DIM];
        b_ln_rho[V] = b_cd[V] * cd;
        b_ln_rho[GAMMA] = k * clc * v;
        b_ln_rho[PSI] = k * cls * v / cg;
        let mut b_lift = [0.0; CORE_DIM];
        b_lift[GAMMA] = b_ln_rho[GAMMA];
        b_lift[PSI] = b_ln_rho[PSI];
        Linearization {
            f: [f.dv, f.dgamma, f.dpsi, f.dh, f.dlat, f.dlon],
            a,
            b_cl,
            b_cd,
            b_ln_rho,
            basis: earth.density_correction.basis(h_air),
            b_lift,
            cl_factor: mach.map_or(1.0, |m| m.cl_factor),
            mach_basis: mach.map(|m| mc.basis(m.ln_mach)),
            b_lift_components: [k * v, k * v / cg],
        }
    }
}

impl OdeSystem for VariationalDynamics {
    fn dim(&self) -> usize {
        CORE_DIM * (1 + self.carried.len())
    }

    fn error_dim(&self) -> usize {
        CORE_DIM
    }

    #[inline]
    fn rhs(&self, t: f64, y: &[f64], d: &mut [f64]) {
        if self.carried.is_empty() {
            // The state alone (a least-squares trial): f without A and B.
            d[..CORE_DIM].copy_from_slice(&self.rates_at(t, &y[..CORE_DIM]));
            return;
        }
        let (sb, cb) = self.bank_sin_cos(t);
        let lin = self.linearize_at_bank(&y[..CORE_DIM], sb, cb);
        let rolling = self.roll.is_some();
        d[..CORE_DIM].copy_from_slice(&lin.f);
        let a = &lin.a;
        for (slot, c) in self.carried.clone().enumerate() {
            let s = &y[CORE_DIM * (slot + 1)..CORE_DIM * (slot + 2)];
            let ds = &mut d[CORE_DIM * (slot + 1)..CORE_DIM * (slot + 2)];
            // A sensitivity still exactly zero (a segment, switch or density knot
            // the flight has not reached yet) has A s = 0: exact, and most of the
            // columns for most of a flight.
            if s.iter().all(|&x| x == 0.0) {
                ds.fill(0.0);
            } else {
                for i in 0..CORE_DIM {
                    let row = &a[i];
                    ds[i] = row[0] * s[0]
                        + row[1] * s[1]
                        + row[2] * s[2]
                        + row[3] * s[3]
                        + row[4] * s[4]
                        + row[5] * s[5];
                }
            }
            if c == self.ld_col && !rolling {
                let w = self.cd * lin.cl_factor;
                if self.lat_col < self.n_params {
                    ds[idx::GAMMA] += w * lin.b_lift_components[0];
                } else {
                    for (d, b) in ds.iter_mut().zip(&lin.b_cl) {
                        *d += w * b;
                    }
                }
            }
            if c == self.lat_col && !rolling {
                ds[idx::PSI] += self.cd * lin.cl_factor * lin.b_lift_components[1];
            }
            if c == self.ln_cd_col {
                for (d, b) in ds.iter_mut().zip(&lin.b_ln_rho) {
                    *d += b;
                }
            }
        }
        // A roll's lift columns (`RollTerms`).
        if let Some(roll) = &self.roll {
            let w = self.cd * lin.cl_factor;
            let (bv, bh) = (w * lin.b_lift_components[0], w * lin.b_lift_components[1]);
            let lambda = roll.lift_to_drag;
            for rc in &roll.columns {
                let Some(slot) = self.slot(rc.col) else {
                    continue;
                };
                let d_bank = rc.d_bank + rc.d_bank_per_s * t;
                let dv = rc.d_lift * cb - lambda * sb * d_bank;
                let dh = rc.d_lift * sb + lambda * cb * d_bank;
                let ds = &mut d[CORE_DIM * (slot + 1)..CORE_DIM * (slot + 2)];
                ds[idx::GAMMA] += bv * dv;
                ds[idx::PSI] += bh * dh;
            }
        }
        // The density coefficients acting at this altitude (at most four).
        let n_density = self.eq.earth().density_correction.len();
        if self.density_col < self.n_params && n_density > 0 {
            for (i, &w) in lin.basis.value.iter().enumerate() {
                let k = lin.basis.first + i as isize;
                if k < 0 || k as usize >= n_density || w == 0.0 {
                    continue;
                }
                let Some(slot) = self.slot(self.density_col + k as usize) else {
                    continue;
                };
                let ds = &mut d[CORE_DIM * (slot + 1)..CORE_DIM * (slot + 2)];
                for (d, b) in ds.iter_mut().zip(&lin.b_ln_rho) {
                    *d += w * b;
                }
            }
        }
        // The Mach coefficients acting at this Mach number and at the anchor (at
        // most eight of each of d and l).
        // d's coefficients, then l's (as many: one grid).
        let n = self.eq.mach_correction().lift_to_drag.len();
        if let (true, Some((at, anchor))) = (self.mach_col < self.n_params, lin.mach_basis) {
            let mut add = |first: isize, values: &[f64; 4], sign: f64| {
                for (i, &w) in values.iter().enumerate() {
                    let k = first + i as isize;
                    if k < 0 || k as usize >= n || w == 0.0 {
                        continue;
                    }
                    let (k, w) = (k as usize, sign * w);
                    for (col, b) in [
                        (self.mach_col + k, &lin.b_ln_rho),
                        (self.mach_col + n + k, &lin.b_lift),
                    ] {
                        let Some(slot) = self.slot(col) else {
                            continue;
                        };
                        let ds = &mut d[CORE_DIM * (slot + 1)..CORE_DIM * (slot + 2)];
                        for (d, b) in ds.iter_mut().zip(b) {
                            *d += w * b;
                        }
                    }
                }
            };
            add(at.first, &at.value, 1.0);
            add(anchor.first, &anchor.value, -1.0);
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The system of one segment without sensitivities (every column absent).
    fn state_only(earth: &Earth, aero: &Aero, heading: HeadingRate) -> VariationalDynamics {
        VariationalDynamics::new(
            earth,
            &Vehicle::default(),
            aero,
            heading,
            0,
            0,
            0,
            usize::MAX,
            usize::MAX,
            usize::MAX,
        )
    }
    use crate::model::Gravity;

    /// A segment with the simulator's Mach tables is refused: the variational
    /// equations would fly it without their terms.
    #[test]
    #[should_panic(expected = "no terms for CL/CD factors against Mach")]
    fn a_segment_with_mach_tables_is_refused() {
        let table = crate::model::spline::NaturalSpline::new(vec![1.0, 10.0], vec![1.0, 1.1]);
        let aero = Aero {
            mach: Some(std::sync::Arc::new(crate::model::MachFactors {
                cl: None,
                cd: Some(table),
            })),
            ..Aero::unbanked(0.6, 1.1)
        };
        let _ = state_only(&Earth::default(), &aero, HeadingRate::Correct);
    }

    /// The analytic A and B agree with central differences of f.
    #[test]
    fn linearization_matches_finite_differences() {
        for (gravity, bank, rotation_rad_s) in [
            (Gravity::default(), 0.0, 0.0),
            (
                Gravity::InverseSquare {
                    mu_km3_s2: 398600.4418,
                },
                0.4,
                0.0,
            ),
            (
                Gravity::default(),
                0.0,
                crate::model::constants::EARTH_ROTATION_RAD_S,
            ),
            (
                Gravity::InverseSquare {
                    mu_km3_s2: 398600.4418,
                },
                -0.3,
                crate::model::constants::EARTH_ROTATION_RAD_S,
            ),
        ] {
            let earth = Earth {
                gravity,
                rotation_rad_s,
                ..Earth::default()
            };
            let aero = Aero {
                bank_rad: bank,
                ..Aero::unbanked(0.6, 1.1)
            };
            for heading in [HeadingRate::Correct, HeadingRate::Thesis] {
                let sys = state_only(&earth, &aero, heading);
                let x = [6.5, -0.03, 0.9, 60.0, 0.6, -2.3];
                let lin = sys.linearize(&x);
                for j in 0..CORE_DIM {
                    let hstep = 1e-6 * x[j].abs().max(1e-3);
                    let (mut xp, mut xm) = (x, x);
                    xp[j] += hstep;
                    xm[j] -= hstep;
                    let (fp, fm) = (sys.rates(&xp), sys.rates(&xm));
                    for i in 0..CORE_DIM {
                        let fd = (fp[i] - fm[i]) / (2.0 * hstep);
                        let scale = fd.abs().max(lin.a[i][j].abs()).max(1e-12);
                        assert!(
                            (fd - lin.a[i][j]).abs() / scale < 1e-5,
                            "A[{i}][{j}]: analytic {} vs fd {fd}",
                            lin.a[i][j]
                        );
                    }
                }
                for (col, b) in [(0, lin.b_cl), (1, lin.b_cd)] {
                    let d = 1e-6;
                    let mut ap = aero.clone();
                    let mut am = aero.clone();
                    if col == 0 {
                        ap.cl += d;
                        am.cl -= d;
                    } else {
                        ap.cd += d;
                        am.cd -= d;
                    }
                    let fp = state_only(&earth, &ap, heading).rates(&x);
                    let fm = state_only(&earth, &am, heading).rates(&x);
                    for i in 0..CORE_DIM {
                        let fd = (fp[i] - fm[i]) / (2.0 * d);
                        assert!(
                            (fd - b[i]).abs() <= 1e-6 * fd.abs().max(1e-12),
                            "B{col}[{i}]"
                        );
                    }
                }
            }
        }
    }

    /// The lift components' columns: ∂f/∂λv and ∂f/∂λh (λ = (CL/CD)(cos σ, sin σ))
    /// against central differences of the flown rates, at a bank of 0, 50° and
    /// 180° (where an angle driver would wrap).
    #[test]
    fn lift_component_columns_match_finite_differences() {
        let earth = Earth::default();
        let x = [6.5, -0.03, 0.9, 60.0, 0.6, -2.3];
        let cd = 1.1;
        for bank in [0.0, 50f64.to_radians(), std::f64::consts::PI] {
            let flown = |lv: f64, lh: f64| {
                let aero = Aero {
                    bank_rad: lh.atan2(lv),
                    ..Aero::unbanked(lv.hypot(lh) * cd, cd)
                };
                state_only(&earth, &aero, HeadingRate::Correct)
            };
            let (lv, lh) = (0.5 * f64::cos(bank), 0.5 * f64::sin(bank));
            let lin = flown(lv, lh).linearize(&x);
            let d = 1e-6;
            for (which, i_row) in [(0, idx::GAMMA), (1, idx::PSI)] {
                let (dv, dh) = if which == 0 { (d, 0.0) } else { (0.0, d) };
                let fp = flown(lv + dv, lh + dh).rates(&x);
                let fm = flown(lv - dv, lh - dh).rates(&x);
                for i in 0..CORE_DIM {
                    let fd = (fp[i] - fm[i]) / (2.0 * d);
                    let analytic = if i == i_row {
                        cd * lin.b_lift_components[which]
                    } else {
                        0.0
                    };
                    let scale = cd * lin.b_lift_components[which].abs();
                    assert!(
                        (fd - analytic).abs() <= 1e-6 * scale,
                        "bank {bank}: column {which}, row {i}: {fd} vs {analytic}"
                    );
                }
            }
        }
    }
}
