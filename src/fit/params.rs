//! The fitted quantities as parameter drivers (after Orekit's `ParameterDriver`):
//! each has a name, a value, a scale for the normalized units the optimizer works
//! in, bounds, and a free/fixed flag.
//!
//! Column layout of the full parameter vector: the six initial-state components
//! (v, gamma, psi, h, lat, lon at the first track time), then the L/D and ln(CD) of
//! each segment (and its lateral L/D after them when the bank is fitted), then the
//! switch times, then the coefficients of the density
//! correction (docs/model.md, "Density correction"), then those of the Mach
//! correction: its d (ln CD factor) coefficients, then its l (ln L/D factor) ones
//! (docs/model.md, "Mach correction"), then, when rolls are flown, the roll time
//! per radian (docs/model.md, "Rolls flown by the fit").
//!
//! A segment's aerodynamics are driven as L/D and ln(CD) (CL = L/D · CD), not as CL
//! and CD: L/D is what a track determines best, and a density error delta
//! multiplies lift and drag alike, so that its trade with the coefficients is the
//! straight line ln(CD) + delta = const instead of a curved valley the optimizer
//! would crawl along.
//!
//! With the bank fitted (`ModelParams::lateral`), a segment's lift vector is driven
//! by its components: the vertical L/D, λv = (CL/CD) cos σ (the column that is L/D
//! at zero bank), and the lateral, λh = (CL/CD) sin σ; the segment flies
//! |L/D| = hypot(λv, λh) at the bank σ = atan2(λh, λv). The equations are linear
//! in (λv, λh) (γ' holds CD λv, ψ' holds CD λh), so the problem is as well
//! conditioned at zero bank and at ±180° as anywhere: the angle itself would lose
//! its meaning at zero lift and wrap at ±180°.

use crate::model::state::{from_core, CoreState, State, CORE_DIM};
use crate::model::{Aero, DensityCorrection, MachCorrection, Schedule};

/// Names of the initial-state drivers, in column order, with their units.
pub const STATE_NAMES: [&str; CORE_DIM] = [
    "v_km_s",
    "gamma_rad",
    "psi_rad",
    "alt_km",
    "lat_rad",
    "lon_rad",
];

/// The model's parameters: the initial state and the aerodynamic schedule (its
/// coefficients and switch times).
#[derive(Clone, Debug, PartialEq)]
pub struct ModelParams {
    /// Time of the initial state (the first track time) (s).
    pub t0_s: f64,
    /// Initial core state (v, gamma, psi, h, lat, lon) in km/s, rad, rad, km, rad,
    /// rad, indexed by `model::state::idx`.
    pub x0: CoreState,
    /// The segments (CL, CD and bank of each) and the switch times between them.
    pub schedule: Schedule,
    /// The density correction delta(h) = ln(rho / rho_model): its grid and
    /// coefficients (none: the model's air).
    pub density: DensityCorrection,
    /// The Mach correction of CL and CD: its grid, anchor and coefficients (none:
    /// the segments' coefficients at every Mach number).
    pub mach: MachCorrection,
    /// Whether each segment's bank is fitted: a third column per segment, its
    /// lateral L/D (the module's doc). False: the bank held where it is (zero in
    /// a fit), and the column layout of two per segment.
    pub lateral: bool,
    /// The time a roll takes per radian of bank change (s/rad, the inverse of the
    /// roll rate), when the fit flies its bank changes as rolls that take time
    /// (`model::roll`, centred on the switch times); its column is the last.
    /// None: the banks step at the switch times.
    pub roll_s_per_rad: Option<f64>,
}

/// What a column holds.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Column {
    /// Initial-state component `i`.
    State(usize),
    /// L/D = CL/CD of segment `j`; its vertical component (CL/CD) cos σ when the
    /// bank is fitted.
    LiftToDrag(usize),
    /// The lateral L/D, (CL/CD) sin σ, of segment `j` (the bank fitted).
    LateralLiftToDrag(usize),
    /// ln(CD) of segment `j` (its L/D held when it moves).
    LnCd(usize),
    /// Switch time `k`.
    Switch(usize),
    /// Coefficient `m` of the density correction.
    Density(usize),
    /// Coefficient `m` of the Mach correction's d (ln CD factor).
    MachCd(usize),
    /// Coefficient `m` of the Mach correction's l (ln L/D factor).
    MachLd(usize),
    /// The roll time per radian (s/rad), when the banks change by rolls.
    RollTime,
}

impl ModelParams {
    /// One segment of coefficients `aero` from state `x0` at `t0_s`.
    pub fn new(t0_s: f64, x0: CoreState, aero: Aero) -> Self {
        ModelParams {
            t0_s,
            x0,
            schedule: Schedule::constant(aero),
            density: DensityCorrection::none(),
            mach: MachCorrection::none(),
            lateral: false,
            roll_s_per_rad: None,
        }
    }

    /// Columns per segment: L/D and ln(CD), and the lateral L/D when the bank is
    /// fitted. Also the degrees of freedom of a step of the schedule (the switch
    /// time aside, which the scan's candidates count).
    pub fn per_segment(&self) -> usize {
        if self.lateral {
            3
        } else {
            2
        }
    }

    /// The nine-state initial state (s, n, e from zero at `t0_s`).
    pub fn initial_state(&self) -> State {
        from_core(&self.x0)
    }

    /// The switch times (s), increasing.
    pub fn switches_s(&self) -> &[f64] {
        &self.schedule.switch_times_s
    }

    /// The coefficients of segment `j`.
    pub fn aero(&self, j: usize) -> &Aero {
        &self.schedule.segments[j]
    }

    /// Number of segments.
    pub fn n_segments(&self) -> usize {
        self.schedule.segments.len()
    }

    /// Total number of columns.
    pub fn n_columns(&self) -> usize {
        self.col_mach(0) + self.mach.len() + usize::from(self.roll_s_per_rad.is_some())
    }

    /// Column of the roll time per radian, when the banks change by rolls.
    pub fn col_roll(&self) -> Option<usize> {
        self.roll_s_per_rad
            .map(|_| self.col_mach(0) + self.mach.len())
    }

    /// The rolls the schedule flies (`model::roll::rolls`, with the switch each is
    /// centred on): none when the banks step, or with a roll time that is not
    /// positive (a step, its limit: a perturbation or a Monte-Carlo draw of the
    /// roll time past zero). A bank change under [`MIN_ROLL_RAD`], or next to a
    /// segment with an |L/D| under [`MIN_ROLL_LIFT_TO_DRAG`] (whose bank means
    /// nothing), steps: a lift or drag change's hair of bank change would
    /// otherwise be a roll that a real roll through it could not overlap.
    pub fn rolls(&self) -> Vec<(usize, crate::model::roll::Roll)> {
        let Some(tau) = self.roll_s_per_rad.filter(|t| t.is_finite() && *t > 0.0) else {
            return Vec::new();
        };
        let lifting = |j: usize| self.aero(j).lift_to_drag().abs() >= MIN_ROLL_LIFT_TO_DRAG;
        crate::model::roll::rolls(&self.schedule, 1.0 / tau)
            .into_iter()
            .filter(|(k, r)| {
                (r.to_rad - r.from_rad).abs() >= MIN_ROLL_RAD && lifting(*k) && lifting(k + 1)
            })
            .collect()
    }

    /// Column of L/D (its vertical component when the bank is fitted) of segment `j`.
    pub fn col_ld(&self, j: usize) -> usize {
        CORE_DIM + self.per_segment() * j
    }

    /// Column of ln(CD) of segment `j`.
    pub fn col_ln_cd(&self, j: usize) -> usize {
        CORE_DIM + self.per_segment() * j + 1
    }

    /// Column of the lateral L/D of segment `j`, when the bank is fitted.
    pub fn col_lateral(&self, j: usize) -> Option<usize> {
        self.lateral.then(|| CORE_DIM + self.per_segment() * j + 2)
    }

    /// The step columns of segment `j`: L/D, ln(CD) and, with the bank fitted, the
    /// lateral L/D (the scan's and the switch tests' order).
    pub fn step_columns(&self, j: usize) -> Vec<usize> {
        let mut c = vec![self.col_ld(j), self.col_ln_cd(j)];
        c.extend(self.col_lateral(j));
        c
    }

    /// Column of switch `k`.
    pub fn col_switch(&self, k: usize) -> usize {
        CORE_DIM + self.per_segment() * self.n_segments() + k
    }

    /// Column of density coefficient `m`.
    pub fn col_density(&self, m: usize) -> usize {
        self.col_switch(0) + self.switches_s().len() + m
    }

    /// Column of the Mach correction's coefficient `m`: d's for `m` below
    /// `mach.drag.len()`, then l's.
    pub fn col_mach(&self, m: usize) -> usize {
        self.col_density(0) + self.density.len() + m
    }

    /// What column `c` holds.
    pub fn column(&self, c: usize) -> Column {
        let per = self.per_segment();
        let na = per * self.n_segments();
        if c < CORE_DIM {
            Column::State(c)
        } else if c < CORE_DIM + na {
            let j = (c - CORE_DIM) / per;
            match (c - CORE_DIM) % per {
                0 => Column::LiftToDrag(j),
                1 => Column::LnCd(j),
                _ => Column::LateralLiftToDrag(j),
            }
        } else if c < self.col_density(0) {
            Column::Switch(c - CORE_DIM - na)
        } else if c < self.col_mach(0) {
            Column::Density(c - self.col_density(0))
        } else if c < self.col_mach(self.mach.drag.len()) {
            Column::MachCd(c - self.col_mach(0))
        } else if c < self.col_mach(self.mach.len()) {
            Column::MachLd(c - self.col_mach(self.mach.drag.len()))
        } else {
            Column::RollTime
        }
    }

    /// Value of column `c`.
    pub fn get(&self, c: usize) -> f64 {
        match self.column(c) {
            Column::State(i) => self.x0[i],
            Column::LiftToDrag(j) if self.lateral => self.lift_components(j).0,
            Column::LiftToDrag(j) => self.schedule.segments[j].lift_to_drag(),
            Column::LateralLiftToDrag(j) => self.lift_components(j).1,
            Column::LnCd(j) => self.schedule.segments[j].cd.ln(),
            Column::Switch(k) => self.schedule.switch_times_s[k],
            Column::Density(m) => self.density.coefficients()[m],
            Column::MachCd(m) => self.mach.drag.coefficients()[m],
            Column::MachLd(m) => self.mach.lift_to_drag.coefficients()[m],
            Column::RollTime => self.roll_s_per_rad.expect("a roll column"),
        }
    }

    /// Sets column `c`.
    pub fn set(&mut self, c: usize, v: f64) {
        match self.column(c) {
            Column::State(i) => self.x0[i] = v,
            Column::LiftToDrag(j) if self.lateral => {
                let (_, h) = self.lift_components(j);
                self.set_lift_components(j, v, h);
            }
            Column::LiftToDrag(j) => {
                let a = &mut self.schedule.segments[j];
                a.cl = v * a.cd;
            }
            Column::LateralLiftToDrag(j) => {
                let (l, _) = self.lift_components(j);
                self.set_lift_components(j, l, v);
            }
            Column::LnCd(j) => {
                let a = &mut self.schedule.segments[j];
                let e = a.lift_to_drag();
                a.cd = v.exp();
                a.cl = e * a.cd;
            }
            Column::Switch(k) => self.schedule.switch_times_s[k] = v,
            Column::Density(m) => self.density.coefficients_mut()[m] = v,
            Column::MachCd(m) => self.mach.drag.coefficients_mut()[m] = v,
            Column::MachLd(m) => self.mach.lift_to_drag.coefficients_mut()[m] = v,
            Column::RollTime => self.roll_s_per_rad = Some(v),
        }
    }

    /// The driver name of column `c` (e.g. `ln_cd[2]`, `switch[0]_s`).
    pub fn name(&self, c: usize) -> String {
        match self.column(c) {
            Column::State(i) => STATE_NAMES[i].to_string(),
            Column::LiftToDrag(j) if self.lateral => format!("ld_vertical[{j}]"),
            Column::LiftToDrag(j) => format!("lift_to_drag[{j}]"),
            Column::LateralLiftToDrag(j) => format!("ld_lateral[{j}]"),
            Column::LnCd(j) => format!("ln_cd[{j}]"),
            Column::Switch(k) => format!("switch[{k}]_s"),
            Column::Density(m) => format!("density[{m}]"),
            Column::MachCd(m) => format!("mach_ln_cd[{m}]"),
            Column::MachLd(m) => format!("mach_ln_ld[{m}]"),
            Column::RollTime => "roll_s_per_rad".to_string(),
        }
    }

    /// The vertical and lateral L/D of segment `j`: (CL/CD)(cos σ, sin σ).
    pub fn lift_components(&self, j: usize) -> (f64, f64) {
        let a = &self.schedule.segments[j];
        let (s, c) = a.bank_rad.sin_cos();
        let e = a.lift_to_drag();
        (e * c, e * s)
    }

    /// Sets segment `j`'s lift vector from its vertical and lateral L/D: CL/CD =
    /// hypot(vertical, lateral) and σ = atan2(lateral, vertical) (zero bank at zero
    /// lift).
    pub fn set_lift_components(&mut self, j: usize, vertical: f64, lateral: f64) {
        let a = &mut self.schedule.segments[j];
        a.cl = vertical.hypot(lateral) * a.cd;
        a.bank_rad = if lateral == 0.0 && vertical >= 0.0 {
            0.0
        } else {
            lateral.atan2(vertical)
        };
    }

    /// The bank flown at `t_s` (rad): a roll's while one is under way
    /// ([`ModelParams::rolls`]), else the segment's.
    pub fn bank_rad_at(&self, t_s: f64) -> f64 {
        self.rolls()
            .iter()
            .find(|(_, r)| r.start_s < t_s && t_s < r.end_s)
            .map_or_else(|| self.schedule.at(t_s).bank_rad, |(_, r)| r.bank_at(t_s))
    }

    /// The corners of the bank flown from `t0_s` to `t_end_s` (s, rad), by time:
    /// each segment's bank from the end of the roll into it to the start of the
    /// roll out of it (its ends without rolls), so that the line through them is
    /// the bank flown, rolls and steps alike.
    pub fn bank_corners(&self, t_end_s: f64) -> Vec<(f64, f64)> {
        let rolls = self.rolls();
        let roll = |k: usize| rolls.iter().find(|(i, _)| *i == k).map(|(_, r)| *r);
        let mut corners = Vec::with_capacity(2 * self.n_segments());
        for j in 0..self.n_segments() {
            let (a, b) = self.segment_span_s(j, t_end_s);
            let start = j.checked_sub(1).and_then(roll).map_or(a, |r| r.end_s);
            let end = roll(j).map_or(b, |r| r.start_s);
            let bank = self.aero(j).bank_rad;
            corners.push((start.clamp(self.t0_s, t_end_s), bank));
            corners.push((end.clamp(self.t0_s, t_end_s), bank));
        }
        corners
    }

    /// Start and end (s) of segment `j`, the last one closed by `t_end_s`.
    pub fn segment_span_s(&self, j: usize, t_end_s: f64) -> (f64, f64) {
        let sw = self.switches_s();
        (
            if j == 0 { self.t0_s } else { sw[j - 1] },
            sw.get(j).copied().unwrap_or(t_end_s),
        )
    }

    /// Takes `other`'s density and Mach corrections (grids and coefficients):
    /// what the air and the aerodynamics' drift were agreed to be.
    pub fn adopt_corrections(&mut self, other: &ModelParams) {
        self.density = other.density;
        self.mach = other.mach;
    }

    /// Removes switch `k`, merging segments `k` and `k + 1` into one with the
    /// coefficients of the longer of the two (`t_end_s` closes the last segment).
    pub fn merge(&mut self, k: usize, t_end_s: f64) {
        let (start, t) = self.segment_span_s(k, t_end_s);
        let (_, end) = self.segment_span_s(k + 1, t_end_s);
        let keep = if t - start >= end - t { k } else { k + 1 };
        let s = &mut self.schedule;
        s.segments[k] = s.segments[keep].clone();
        s.segments.remove(k + 1);
        s.switch_times_s.remove(k);
    }

    /// Splits the segment in force at `t_s` there: the new segment starts at `t_s`
    /// with coefficients `after`. Returns the new switch's index.
    pub fn split(&mut self, t_s: f64, after: Aero) -> usize {
        let j = self.schedule.segment_index(t_s);
        self.schedule.segments.insert(j + 1, after);
        self.schedule.switch_times_s.insert(j, t_s);
        j
    }
}

/// Natural scale of a column (one normalized unit): about what a track pins down,
/// so that the normalized problem is well conditioned.
pub fn scale(p: &ModelParams, c: usize) -> f64 {
    match p.column(c) {
        Column::State(0) => 1e-3,                                     // v: 1 m/s
        Column::State(1) | Column::State(2) => 1e-4,                  // gamma, psi: 0.1 mrad
        Column::State(3) => 0.05,                                     // h: 50 m
        Column::State(_) => 1e-5,                                     // lat, lon: ~64 m
        Column::LiftToDrag(_) | Column::LateralLiftToDrag(_) => 1e-2, // 0.01 in L/D
        Column::LnCd(_) => 1e-2,                                      // 1 % of CD
        Column::Switch(_) => 1.0,
        // 10 % of the density: a fifth to a third of the prior's sd, so that the
        // directions only the prior holds are as well scaled as the others.
        Column::Density(_) => 0.1,
        // 1 % of CD or of L/D: about what a track pins a smooth drift to.
        Column::MachCd(_) | Column::MachLd(_) => 1e-2,
        // 0.1 s per radian: a 60° roll 0.1 s longer.
        Column::RollTime => 0.1,
    }
}

/// Bounds of column `c` given the current parameters; `min_gap_s` keeps switch
/// times apart from each other and from the ends of the fitted span.
pub fn bounds(p: &ModelParams, c: usize, t_end_s: f64, min_gap_s: f64) -> (f64, f64) {
    use std::f64::consts::FRAC_PI_2;
    match p.column(c) {
        Column::State(0) => (0.05, 30.0),
        Column::State(1) => (-FRAC_PI_2 + 1e-3, FRAC_PI_2 - 1e-3),
        Column::State(2) => (f64::NEG_INFINITY, f64::INFINITY),
        Column::State(3) => (-5.0, 2000.0),
        Column::State(4) => (-FRAC_PI_2 + 1e-3, FRAC_PI_2 - 1e-3),
        Column::State(_) => (f64::NEG_INFINITY, f64::INFINITY),
        Column::LiftToDrag(_) | Column::LateralLiftToDrag(_) => (-50.0, 50.0),
        Column::LnCd(_) => (1e-4_f64.ln(), 50.0_f64.ln()),
        Column::Switch(k) => {
            let (lo, _) = p.segment_span_s(k, t_end_s);
            let (_, hi) = p.segment_span_s(k + 1, t_end_s);
            (lo + min_gap_s, hi - min_gap_s)
        }
        // ln(rho / rho_model) within ±1.5, a factor of 4.5 either way: three
        // times the largest prior sd (the exponential model's 0.5); a base model
        // further off than that is the wrong model, not an error to correct.
        Column::Density(_) => (-1.5, 1.5),
        // A factor of 1.65 either way: five times the prior's sd; an aerodynamic
        // drift larger than that is a different vehicle, not a drift.
        Column::MachCd(_) | Column::MachLd(_) => (-0.5, 0.5),
        // From a step (a 60° roll in a millisecond, [`ROLL_MIN_S_PER_RAD`]) to a
        // roll rate of 1°/s. Not zero: a roll of no duration has no window to
        // integrate its sensitivity over, though the limit of that sensitivity
        // is finite (docs/model.md, "Rolls flown by the fit").
        Column::RollTime => (ROLL_MIN_S_PER_RAD, 180.0 / std::f64::consts::PI),
    }
}

/// The shortest roll time per radian a fit flies (s/rad): a step, for any track.
pub const ROLL_MIN_S_PER_RAD: f64 = 1e-3;

/// The least bank change (rad, 1°) a fit flies as a roll (a smaller one steps: it
/// cannot tell a roll's rate, a 1° roll at 10°/s taking a tenth of a second), and
/// the least a fit refits with rolls for (`fit::detector`).
pub const MIN_ROLL_RAD: f64 = std::f64::consts::PI / 180.0;

/// The least |L/D| of the segments either side of a bank change flown as a roll:
/// below it the bank of a segment means nothing.
pub const MIN_ROLL_LIFT_TO_DRAG: f64 = 0.01;

#[cfg(test)]
mod tests {
    use super::*;

    /// The bank flown and its corners: steps without a roll time, ramps centred on
    /// the switches with one (a 60° reversal at 2 s/rad takes 2.09 s).
    #[test]
    fn the_bank_flown_steps_or_rolls() {
        let banked = |deg: f64| Aero {
            bank_rad: deg.to_radians(),
            ..Aero::unbanked(0.5, 1.0)
        };
        let mut p = ModelParams::new(0.0, [7.0, -0.01, 1.0, 120.0, 0.4, -2.0], banked(30.0));
        p.lateral = true;
        p.split(100.0, banked(-30.0));
        let deg = |c: Vec<(f64, f64)>| -> Vec<(f64, f64)> {
            c.into_iter().map(|(t, b)| (t, b.to_degrees())).collect()
        };
        let steps = deg(p.bank_corners(200.0));
        assert_eq!(steps.len(), 4);
        assert_eq!((steps[1].0, steps[2].0), (100.0, 100.0));
        assert!((p.bank_rad_at(99.0).to_degrees() - 30.0).abs() < 1e-9);
        p.roll_s_per_rad = Some(2.0);
        assert_eq!(p.col_roll(), Some(p.n_columns() - 1));
        let half = 60f64.to_radians();
        let rolled = deg(p.bank_corners(200.0));
        assert!((rolled[1].0 - (100.0 - half)).abs() < 1e-9, "{rolled:?}");
        assert!((rolled[2].0 - (100.0 + half)).abs() < 1e-9, "{rolled:?}");
        assert!((rolled[0].0, rolled[3].0) == (0.0, 200.0));
        assert!(p.bank_rad_at(100.0).abs() < 1e-12);
        assert!((p.bank_rad_at(100.0 - 0.5 * half).to_degrees() - 15.0).abs() < 1e-9);
        assert!((p.bank_rad_at(150.0).to_degrees() + 30.0).abs() < 1e-9);
        // A roll time at or below zero (a perturbation, a Monte-Carlo draw) steps.
        for tau in [0.0, -0.5, f64::NAN] {
            p.roll_s_per_rad = Some(tau);
            assert!(p.rolls().is_empty() && p.bank_corners(200.0) == steps_rad(&p));
        }
        // A bank change under 1° steps, and so does one from a segment without lift.
        p.roll_s_per_rad = Some(2.0);
        p.schedule.segments[1].bank_rad = 30.5f64.to_radians();
        assert!(p.rolls().is_empty());
        p.schedule.segments[1].bank_rad = (-30f64).to_radians();
        p.schedule.segments[0].cl = 0.001;
        assert!(p.rolls().is_empty());
    }

    /// The corners of a stepped bank: each segment's ends.
    fn steps_rad(p: &ModelParams) -> Vec<(f64, f64)> {
        (0..p.n_segments())
            .flat_map(|j| {
                let (a, b) = p.segment_span_s(j, 200.0);
                [(a, p.aero(j).bank_rad), (b, p.aero(j).bank_rad)]
            })
            .collect()
    }
}
