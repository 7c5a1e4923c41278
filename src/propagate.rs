//! Flies a schedule: one integration per segment, restarted at every switch time,
//! stopped at the ground event or at an end time.

use crate::integrate::{integrate, DenseOutput, EventFn, IntegrateError, Outcome, Settings, Stats};
use crate::model::{
    state::{idx, DIM},
    AltitudeDatum, Earth, EntryDynamics, HeadingRate, Schedule, State, Vehicle,
};
use crate::trajectory::{EndReason, Trajectory};

/// Latitude beyond which a flight is refused: the spherical-coordinate equations
/// are singular at the poles (rad, 89.9 deg).
pub const POLE_LIMIT_RAD: f64 = 89.9 * std::f64::consts::PI / 180.0;

/// A reusable propagator configuration: models and integrator settings.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Propagator {
    /// Planet.
    pub earth: Earth,
    /// Vehicle.
    pub vehicle: Vehicle,
    /// Heading-rate convention.
    pub heading_rate: HeadingRate,
    /// Integrator settings.
    pub settings: Settings,
}

impl Propagator {
    /// Flies `schedule` from state `y0` at `t0_s` until the ground (if
    /// `stop_at_ground`) or `end_t_s`, whichever comes first.
    ///
    /// Switch times at or before `t0_s` are already past: the segment in force at
    /// `t0_s` starts the flight. The integrator never steps across a switch.
    pub fn fly(
        &self,
        t0_s: f64,
        y0: &State,
        schedule: &Schedule,
        end_t_s: f64,
        stop_at_ground: bool,
    ) -> Result<Trajectory, IntegrateError> {
        let mut dense = DenseOutput::new(DIM);
        let mut stats = Stats::default();
        let mut y = *y0;
        let mut t = t0_s;
        let mut end = EndReason::EndTime;
        let mut seg = schedule.segment_index(t0_s);
        // The ground (h = 0), and a pole: the heading and longitude rates hold
        // tan(lat) and 1/cos(lat), singular there (SPEC §2). Both stop the
        // integration; only the ground ends the flight.
        let radius = self.earth.radius_km;
        let earth = self.earth;
        let pole_margin = |y: &[f64]| (POLE_LIMIT_RAD - y[idx::LAT].abs()) * radius;
        let mut ground = |_t: f64, y: &[f64]| {
            let pole = pole_margin(y);
            if stop_at_ground {
                let h_air = match earth.altitude_datum {
                    // The sphere's ground is h = 0: no trigonometry on every step.
                    AltitudeDatum::Sphere => y[idx::H],
                    AltitudeDatum::Wgs84 => {
                        let (sl, cl) = y[idx::LAT].sin_cos();
                        earth.air_altitude_km(y[idx::H], sl, cl).0
                    }
                };
                h_air.min(pole)
            } else {
                pole
            }
        };
        loop {
            let t_next = schedule
                .switch_times_s
                .get(seg)
                .copied()
                .unwrap_or(f64::INFINITY)
                .min(end_t_s);
            let sys = EntryDynamics::new(
                &self.earth,
                &self.vehicle,
                &schedule.segments[seg],
                self.heading_rate,
            );
            let event: Option<EventFn> = if stop_at_ground {
                Some(&mut ground)
            } else {
                None
            };
            let out = integrate(
                &sys,
                t,
                &mut y,
                t_next,
                &self.settings,
                event,
                &mut dense,
                &mut stats,
            )?;
            if let Outcome::Event { t } = out {
                if pole_margin(&y) <= 1e-6 {
                    return Err(IntegrateError::Singular {
                        t_s: t,
                        what: "a pole (|lat| = 89.9 deg)",
                    });
                }
                end = EndReason::Ground;
                break;
            }
            t = t_next;
            if t >= end_t_s {
                break;
            }
            seg += 1;
        }
        Ok(Trajectory {
            earth: self.earth,
            vehicle: self.vehicle,
            heading_rate: self.heading_rate,
            schedule: schedule.clone(),
            end,
            stats,
            dense,
        })
    }
}
