//! Serializable views of a flight state and of a schedule segment, in the units
//! files use (degrees for heading and position, km, km/s): the one definition that
//! the fit report (`fit::report`) and the truth of a synthetic track (`synth`) both
//! write.

use serde::Serialize;

use crate::model::state::{idx, CoreState};
use crate::model::Aero;

/// A state as files show it.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct StateView {
    /// Speed (km/s).
    pub v_km_s: f64,
    /// Flight-path angle (rad).
    pub gamma_rad: f64,
    /// Heading (deg).
    pub psi_deg: f64,
    /// Altitude (km; above the datum the writer names).
    pub alt_km: f64,
    /// Latitude (deg).
    pub lat_deg: f64,
    /// Longitude (deg).
    pub lon_deg: f64,
}

impl StateView {
    /// The view of core state `x` (rad, km) with its altitude given as `alt_km`
    /// (the state's h, or the height above another datum).
    pub fn of(x: &CoreState, alt_km: f64) -> Self {
        StateView {
            v_km_s: x[idx::V],
            gamma_rad: x[idx::GAMMA],
            psi_deg: x[idx::PSI].to_degrees(),
            alt_km,
            lat_deg: x[idx::LAT].to_degrees(),
            lon_deg: x[idx::LON].to_degrees(),
        }
    }
}

/// A state at a time.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct TimedState {
    /// Time (s).
    pub t_s: f64,
    /// The state.
    #[serde(flatten)]
    pub state: StateView,
}

/// One segment of an aerodynamic schedule over the span it is in force.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct SegmentView {
    /// Start (s).
    pub start_s: f64,
    /// End (s).
    pub end_s: f64,
    /// Lift coefficient (at the writer's m/S).
    pub cl: f64,
    /// Drag coefficient (at the writer's m/S).
    pub cd: f64,
    /// Bank angle (deg).
    pub bank_deg: f64,
    /// CL / CD (independent of m/S).
    pub lift_to_drag: f64,
    /// m / (CD S) (kg/m², independent of m/S).
    pub ballistic_coefficient_kg_m2: f64,
}

impl SegmentView {
    /// The view of `aero` in force from `start_s` to `end_s`, for a vehicle of mass
    /// per area `mass_per_area_kg_m2`.
    pub fn new(start_s: f64, end_s: f64, aero: &Aero, mass_per_area_kg_m2: f64) -> Self {
        SegmentView {
            start_s,
            end_s,
            cl: aero.cl,
            cd: aero.cd,
            bank_deg: aero.bank_rad.to_degrees(),
            lift_to_drag: aero.lift_to_drag(),
            ballistic_coefficient_kg_m2: aero.ballistic_coefficient_kg_m2(mass_per_area_kg_m2),
        }
    }
}
