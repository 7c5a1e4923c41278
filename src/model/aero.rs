//! The piecewise-constant aerodynamic schedule (docs/model.md, "Aerodynamic schedule").

use std::sync::Arc;

use super::spline::NaturalSpline;

/// Aerodynamic coefficients and bank angle of one segment.
#[derive(Clone, Debug, PartialEq)]
pub struct Aero {
    /// Lift coefficient CL (at the reference Mach number, where the factors are 1).
    pub cl: f64,
    /// Drag coefficient CD (likewise).
    pub cd: f64,
    /// Bank angle sigma (rad); 0 keeps the lift in the vertical plane.
    pub bank_rad: f64,
    /// How CL and CD drift with Mach (a vehicle's aerodynamic database), if they
    /// do: the coefficients in force are CL f_L(M) and CD f_D(M).
    pub mach: Option<Arc<MachFactors>>,
}

/// Factors of CL and CD against the Mach number: natural cubic splines through
/// tabulated (Mach, factor) points, held at their end values outside them
/// (docs/model.md, "Aerodynamics against Mach"). Only the simulator flies them; the
/// fit's segments have none.
#[derive(Clone, Debug, PartialEq)]
pub struct MachFactors {
    /// f_L(M); None: 1.
    pub cl: Option<NaturalSpline>,
    /// f_D(M); None: 1.
    pub cd: Option<NaturalSpline>,
}

impl MachFactors {
    /// (f_L, f_D) at Mach number `mach`.
    #[inline]
    pub fn at(&self, mach: f64) -> (f64, f64) {
        let f = |s: &Option<NaturalSpline>| s.as_ref().map_or(1.0, |s| s.eval_clamped(mach).0);
        (f(&self.cl), f(&self.cd))
    }
}

impl Aero {
    /// Coefficients CL and CD with the lift in the vertical plane (no bank), as
    /// the fit's segments are.
    pub const fn unbanked(cl: f64, cd: f64) -> Self {
        Aero {
            cl,
            cd,
            bank_rad: 0.0,
            mach: None,
        }
    }

    /// Lift-to-drag ratio CL / CD.
    pub fn lift_to_drag(&self) -> f64 {
        self.cl / self.cd
    }

    /// Ballistic coefficient beta = m / (CD S) (kg/m²) for a mass per area m/S.
    pub fn ballistic_coefficient_kg_m2(&self, mass_per_area_kg_m2: f64) -> f64 {
        mass_per_area_kg_m2 / self.cd
    }
}

/// Segments separated by switch times: segment `i` holds on
/// `[switch_times_s[i-1], switch_times_s[i])` (the first from the start of flight, the
/// last to its end). At a switch time the later segment applies.
#[derive(Clone, Debug, PartialEq)]
pub struct Schedule {
    /// One entry per segment, at least one.
    pub segments: Vec<Aero>,
    /// Strictly increasing, one fewer than `segments`.
    pub switch_times_s: Vec<f64>,
}

impl Schedule {
    /// A schedule of one segment.
    pub fn constant(aero: Aero) -> Self {
        Schedule {
            segments: vec![aero],
            switch_times_s: Vec::new(),
        }
    }

    /// Index of the segment in force at `t_s` (right-continuous).
    pub fn segment_index(&self, t_s: f64) -> usize {
        self.switch_times_s.partition_point(|&ts| ts <= t_s)
    }

    /// The segment in force at `t_s`.
    pub fn at(&self, t_s: f64) -> &Aero {
        &self.segments[self.segment_index(t_s)]
    }
}
