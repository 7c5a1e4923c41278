//! A flown trajectory as a value: dense output over the whole flight, the models it
//! was flown with, and how it ended. Fits, plots and logs read from it.

use crate::integrate::{DenseOutput, Stats};
use crate::model::roll::Roll;
use crate::model::{state::DIM, Aero, Derived, Earth, HeadingRate, Schedule, State, Vehicle};

/// How a flight ended.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum EndReason {
    /// It reached h = 0, located as an event.
    Ground,
    /// It reached the requested end time.
    EndTime,
}

/// One output row: time, state and the segment in force.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Sample {
    /// Time (s).
    pub t_s: f64,
    /// State at `t_s`.
    pub state: State,
    /// Index of the schedule segment in force at `t_s` (the later one at a switch).
    pub segment: usize,
}

/// A flight from `t_start_s()` to `t_end_s()`.
#[derive(Clone, Debug)]
pub struct Trajectory {
    /// Planet it was flown over.
    pub earth: Earth,
    /// Vehicle.
    pub vehicle: Vehicle,
    /// Heading-rate convention.
    pub heading_rate: HeadingRate,
    /// Aerodynamic schedule (switch times past the end were never reached).
    pub schedule: Schedule,
    /// The rolls it flew, by time (`model::roll`; none when its banks stepped).
    pub rolls: Vec<Roll>,
    /// How it ended.
    pub end: EndReason,
    /// Integrator work.
    pub stats: Stats,
    /// The state at any time inside the flight.
    pub dense: DenseOutput,
}

impl Trajectory {
    /// Start time (s).
    pub fn t_start_s(&self) -> f64 {
        self.dense.t_start()
    }

    /// End time (s): the ground time or the requested end.
    pub fn t_end_s(&self) -> f64 {
        self.dense.t_end()
    }

    /// The state at `t_s`, clamped to the flight.
    pub fn state_at(&self, t_s: f64) -> State {
        let mut y = [0.0; DIM];
        self.dense.eval(t_s, &mut y);
        y
    }

    /// The segment in force at `t_s`.
    pub fn aero_at(&self, t_s: f64) -> &Aero {
        self.schedule.at(t_s)
    }

    /// The bank flown at `t_s` (rad): a roll's while one is under way (it may start
    /// before its switch), else the bank of `segment`, the segment in force.
    pub fn bank_rad_at(&self, t_s: f64, segment: usize) -> f64 {
        self.rolls
            .iter()
            .find(|r| r.start_s < t_s && t_s < r.end_s)
            .map_or(self.schedule.segments[segment].bank_rad, |r| r.bank_at(t_s))
    }

    /// Loads and heating at `t_s`.
    pub fn derived_at(&self, t_s: f64) -> Derived {
        Derived::at(
            &self.earth,
            &self.vehicle,
            self.aero_at(t_s),
            &self.state_at(t_s),
        )
    }

    /// Output times: the start, every `step_s` after it, and the end (once, even if it
    /// falls on the grid). Grid times are `t0 + i · step_s`, never accumulated.
    pub fn output_times(&self, step_s: f64) -> Vec<f64> {
        self.output_grid(step_s).collect()
    }

    /// The times of [`Trajectory::output_times`], without collecting them.
    fn output_grid(&self, step_s: f64) -> impl Iterator<Item = f64> {
        let (t0, t1) = (self.t_start_s(), self.t_end_s());
        let n = ((t1 - t0) / step_s).floor() as usize;
        // A grid point within a nanosecond of the end is dropped: the end row
        // replaces it.
        (0..=n)
            .map(move |i| t0 + i as f64 * step_s)
            .take_while(move |&t| t <= t1 - 1e-9)
            .chain(std::iter::once(t1))
    }

    /// The flight on the output grid of `step_s` seconds.
    ///
    /// One sweep over the grid and the integrator's steps together (the step and the
    /// segment of each row follow from the previous row's), with the state
    /// evaluated on fixed-size arrays: this is most of what `simulate` costs after
    /// the integration itself.
    pub fn sample(&self, step_s: f64) -> Vec<Sample> {
        let (t0, t1) = (self.t_start_s(), self.t_end_s());
        let rows = ((t1 - t0) / step_s).floor().max(0.0) as usize + 2;
        let mut out = Vec::with_capacity(rows);
        let mut hint = 0;
        let switches = &self.schedule.switch_times_s;
        let mut segment = self.schedule.segment_index(t0);
        for t_s in self.output_grid(step_s) {
            // The later segment at a switch, as `Schedule::segment_index`.
            while segment < switches.len() && switches[segment] <= t_s {
                segment += 1;
            }
            out.push(Sample {
                t_s,
                state: self.dense.eval_array(t_s, &mut hint),
                segment,
            });
        }
        out
    }
}
