//! Flies a schedule: one integration per segment, restarted at every switch time,
//! stopped at the ground event or at an end time.
//!
//! There is one per-segment loop ([`Propagator::propagate`]), generic over what it
//! carries ([`SegmentedSystem`]): the bare nine states of a simulation
//! ([`Propagator::fly`], which returns a [`Trajectory`]), or the fit's six states with
//! their sensitivities (`fit::evaluate`). Both go through the same restarts, the same
//! ground and pole events and the same dense output.

use crate::integrate::OdeSystem;
use crate::integrate::{integrate, DenseOutput, EventFn, IntegrateError, Outcome, Settings, Stats};
use crate::model::{
    roll::Roll,
    state::{idx, DIM},
    AltitudeDatum, Earth, EntryDynamics, HeadingRate, Schedule, State, Vehicle,
};
use crate::trajectory::{EndReason, Trajectory};

/// Latitude beyond which a flight is refused: the spherical-coordinate equations
/// are singular at the poles (rad, 89.9 deg).
pub const POLE_LIMIT_RAD: f64 = 89.9 * std::f64::consts::PI / 180.0;

/// A model flown one schedule segment at a time: the equations in force on each
/// segment, and what jumps at a switch. Its integrated vector starts with the core
/// state (v, gamma, psi, h, lat, lon, indexed by [`idx`]), which the ground and pole
/// events read.
pub trait SegmentedSystem {
    /// The equations of one segment.
    type Segment: crate::integrate::OdeSystem;
    /// Length of the integrated vector.
    fn dim(&self) -> usize;
    /// The equations in force on segment `j`.
    fn segment(&self, j: usize) -> Self::Segment;
    /// What changes discontinuously in `y` at switch `k` (segment `k` ends, `k + 1`
    /// begins). The state itself is continuous (docs/model.md, "Aerodynamic
    /// schedule"); the default changes nothing.
    fn at_switch(&self, _k: usize, _y: &mut [f64]) {}
}

/// The bare nine-state equations of a schedule's segments.
struct NineState<'a> {
    prop: &'a Propagator,
    schedule: &'a Schedule,
}

impl SegmentedSystem for NineState<'_> {
    type Segment = EntryDynamics;

    fn dim(&self) -> usize {
        DIM
    }

    fn segment(&self, j: usize) -> EntryDynamics {
        EntryDynamics::new(
            &self.prop.earth,
            &self.prop.vehicle,
            &self.schedule.segments[j],
            self.prop.heading_rate,
        )
    }
}

/// The nine-state equations of a schedule flown with rolls that take time
/// (`model::roll`): its pieces run between the switch times and the rolls' starts
/// and ends, so that the integrator restarts at every kink of the bank.
struct RollingNineState<'a> {
    prop: &'a Propagator,
    schedule: &'a Schedule,
    /// Per piece: the segment in force and the roll in progress, if any.
    pieces: Vec<(usize, Option<Roll>)>,
}

/// One piece of a flight with rolls: a segment's equations, at a bank that moves
/// when a roll is in progress.
struct RollingSegment {
    dynamics: EntryDynamics,
    roll: Option<Roll>,
}

impl OdeSystem for RollingSegment {
    fn dim(&self) -> usize {
        DIM
    }

    fn rhs(&self, t: f64, y: &[f64], d: &mut [f64]) {
        match &self.roll {
            None => self.dynamics.rhs(t, y, d),
            Some(r) => self.dynamics.rhs_at_bank(r.bank_at(t), y, d),
        }
    }
}

impl SegmentedSystem for RollingNineState<'_> {
    type Segment = RollingSegment;

    fn dim(&self) -> usize {
        DIM
    }

    fn segment(&self, j: usize) -> RollingSegment {
        let (seg, roll) = self.pieces[j];
        RollingSegment {
            dynamics: EntryDynamics::new(
                &self.prop.earth,
                &self.prop.vehicle,
                &self.schedule.segments[seg],
                self.prop.heading_rate,
            ),
            roll,
        }
    }
}

/// The pieces of `schedule` with `rolls` (non-overlapping, by time): their
/// boundaries (the switch times and the rolls' ends), and per piece the segment in
/// force and the roll in progress.
pub(crate) fn roll_pieces(
    schedule: &Schedule,
    rolls: &[Roll],
) -> (Vec<f64>, Vec<(usize, Option<Roll>)>) {
    let mut cuts: Vec<f64> = schedule.switch_times_s.clone();
    for r in rolls {
        cuts.push(r.start_s);
        cuts.push(r.end_s);
    }
    cuts.sort_by(f64::total_cmp);
    cuts.dedup();
    let starts = std::iter::once(f64::NEG_INFINITY).chain(cuts.iter().copied());
    let ends = cuts.iter().copied().chain(std::iter::once(f64::INFINITY));
    let pieces = starts
        .zip(ends)
        .map(|(a, b)| {
            let seg = schedule.switch_times_s.partition_point(|&ts| ts <= a);
            let mid = if a.is_finite() && b.is_finite() {
                0.5 * (a + b)
            } else if a.is_finite() {
                a + 1.0
            } else {
                b - 1.0
            };
            let roll = rolls
                .iter()
                .find(|r| r.start_s <= mid && mid < r.end_s)
                .copied();
            (seg, roll)
        })
        .collect();
    (cuts, pieces)
}

/// A reusable propagator configuration: models and integrator settings.
#[derive(Clone, Debug, Default, PartialEq)]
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
        let system = NineState {
            prop: self,
            schedule,
        };
        let cuts = &schedule.switch_times_s;
        self.fly_pieces(
            &system,
            cuts,
            t0_s,
            y0,
            schedule,
            &[],
            end_t_s,
            stop_at_ground,
        )
    }

    /// [`Self::fly`] with rolls that take time (`model::roll::rolls`: non-
    /// overlapping, each after `t0_s`): the bank moves linearly during each roll,
    /// CL and CD step at the switch times.
    pub fn fly_with_rolls(
        &self,
        t0_s: f64,
        y0: &State,
        schedule: &Schedule,
        rolls: &[Roll],
        end_t_s: f64,
        stop_at_ground: bool,
    ) -> Result<Trajectory, IntegrateError> {
        if rolls.is_empty() {
            return self.fly(t0_s, y0, schedule, end_t_s, stop_at_ground);
        }
        let (cuts, pieces) = roll_pieces(schedule, rolls);
        let system = RollingNineState {
            prop: self,
            schedule,
            pieces,
        };
        self.fly_pieces(
            &system,
            &cuts,
            t0_s,
            y0,
            schedule,
            rolls,
            end_t_s,
            stop_at_ground,
        )
    }

    /// The trajectory of `schedule` flown as `system`'s pieces between `cuts`.
    #[allow(clippy::too_many_arguments)]
    fn fly_pieces<M: SegmentedSystem>(
        &self,
        system: &M,
        cuts: &[f64],
        t0_s: f64,
        y0: &State,
        schedule: &Schedule,
        rolls: &[Roll],
        end_t_s: f64,
        stop_at_ground: bool,
    ) -> Result<Trajectory, IntegrateError> {
        let mut stats = Stats::default();
        let (dense, end) =
            self.propagate(system, cuts, t0_s, y0, end_t_s, stop_at_ground, &mut stats)?;
        Ok(Trajectory {
            earth: self.earth.clone(),
            vehicle: self.vehicle,
            heading_rate: self.heading_rate,
            schedule: schedule.clone(),
            rolls: rolls.to_vec(),
            end,
            stats,
            dense,
        })
    }

    /// The per-segment loop: flies `system` from `y0` at `t0_s`, one integration per
    /// segment between the `switch_times_s`, calling
    /// [`SegmentedSystem::at_switch`] at each switch reached, until the ground (if
    /// `stop_at_ground`) or `end_t_s`. A flight that reaches the pole margin
    /// ([`POLE_LIMIT_RAD`]) is an error: the equations are singular there
    /// (docs/model.md, "Ground and pole events"). Returns the dense output of the
    /// whole flight and how it ended; the work is added to `stats`, also when the
    /// flight fails.
    #[allow(clippy::too_many_arguments)]
    pub fn propagate<M: SegmentedSystem>(
        &self,
        system: &M,
        switch_times_s: &[f64],
        t0_s: f64,
        y0: &[f64],
        end_t_s: f64,
        stop_at_ground: bool,
        stats: &mut Stats,
    ) -> Result<(DenseOutput, EndReason), IntegrateError> {
        let mut dense = DenseOutput::new(system.dim());
        let mut y = y0.to_vec();
        let mut t = t0_s;
        let mut end = EndReason::EndTime;
        let mut seg = switch_times_s.partition_point(|&ts| ts <= t0_s);
        // The ground (h = 0), and a pole: the heading and longitude rates hold
        // tan(lat) and 1/cos(lat), singular there. Both stop the integration; only
        // the ground ends the flight.
        let radius = self.earth.radius_km;
        let earth = &self.earth;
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
            let t_next = switch_times_s
                .get(seg)
                .copied()
                .unwrap_or(f64::INFINITY)
                .min(end_t_s);
            if t_next > t {
                let sys = system.segment(seg);
                let event: Option<EventFn> = Some(&mut ground);
                let out = integrate(
                    &sys,
                    t,
                    &mut y,
                    t_next,
                    &self.settings,
                    event,
                    &mut dense,
                    stats,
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
            }
            if t >= end_t_s {
                break;
            }
            system.at_switch(seg, &mut y);
            seg += 1;
        }
        Ok((dense, end))
    }
}
