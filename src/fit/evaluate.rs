//! The model as the fit sees it: one integration of the six-state equations with
//! their sensitivities to every parameter column, and the whitened residuals and
//! Jacobian at the observation times.

use std::ops::Range;
use std::sync::atomic::{AtomicUsize, Ordering};

use nalgebra::{DMatrix, DVector};

use super::lm::NormalEquations;
use super::params::ModelParams;
use crate::integrate::{DenseOutput, IntegrateError};
use crate::model::roll::Roll;
use crate::model::state::{idx, CORE_DIM};
use crate::model::variational::{RollColumn, RollTerms, VariationalDynamics};
use crate::model::{Earth, Vehicle};
use crate::propagate::{Propagator, SegmentedSystem};
use crate::track::Observation;

/// How the sensitivities (the Jacobian) are computed.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum JacobianMethod {
    /// Forward-sensitivity (variational) equations integrated with the state: one
    /// integration of 6 (1 + p) components.
    #[default]
    Variational,
    /// Central differences, one normalized unit either side, the 2p perturbed
    /// integrations run in parallel (rayon). Kept to measure against.
    CentralDifference,
}

/// Models and integrator settings of a fit, and its work counters.
#[derive(Debug, Default)]
pub struct FitModel {
    /// The models (planet, vehicle, heading convention) and integrator settings.
    pub propagator: Propagator,
    /// How sensitivities are computed.
    pub jacobian: JacobianMethod,
    /// Whether observations carry a range rate: 4 residual rows each instead of 3.
    pub with_range_rate: bool,
    /// Integrations run.
    pub integrations: AtomicUsize,
    /// Right-hand-side evaluations, all integrations together.
    pub rhs_evaluations: AtomicUsize,
    /// The prior of the density correction, when the drivers have one: its
    /// pseudo-observations follow the observations' rows.
    pub density_prior: Option<super::density_prior::DensityPrior>,
    /// The prior of the Mach correction, when the drivers have one: its
    /// pseudo-observations follow the density prior's.
    pub mach_prior: Option<super::mach_prior::MachPrior>,
    /// Whether a switch is a maneuver by its L/D change (the density correction is
    /// fitted and L/D is free: see `fit::significance`), or by its change of L/D and
    /// CD together.
    pub lift_to_drag_test: bool,
    /// The fit's work limit, counted against `integrations` (`fit::budget`).
    pub budget: super::budget::Budget,
}

/// The six-state equations of each segment of `p` with their sensitivities to the
/// columns `carried` of `p` (all of them, a part, or none): the system the fit flies
/// through [`Propagator::propagate`]. With rolls (`ModelParams::roll_s_per_rad`)
/// it flies pieces: the segments cut at the rolls' ends as well as at the switch
/// times, each piece a segment's equations, rolling or not.
struct Sensitivities<'a> {
    model: &'a FitModel,
    p: &'a ModelParams,
    /// The columns whose sensitivities are integrated (empty: the state alone).
    carried: Range<usize>,
    /// The model's Earth with `p`'s density correction.
    earth: Earth,
    /// The model's vehicle with `p`'s Mach correction.
    vehicle: Vehicle,
    /// The pieces' boundaries: the switch times, and the rolls' ends.
    cuts: Vec<f64>,
    /// Per piece: its segment, and the roll in progress with its switch.
    pieces: Vec<(usize, Option<(usize, Roll)>)>,
    /// Per cut: the switch it is, if it is one.
    switch_at_cut: Vec<Option<usize>>,
}

impl<'a> Sensitivities<'a> {
    fn new(
        model: &'a FitModel,
        p: &'a ModelParams,
        carried: Range<usize>,
    ) -> Result<Self, IntegrateError> {
        let rolls = p.rolls();
        let (cuts, pieces, switch_at_cut) = if rolls.is_empty() {
            let sw = p.switches_s().to_vec();
            (
                sw.clone(),
                (0..p.n_segments()).map(|j| (j, None)).collect(),
                (0..sw.len()).map(Some).collect(),
            )
        } else {
            if let Some(k) = crate::model::roll::first_conflict(&rolls, f64::NEG_INFINITY) {
                return Err(IntegrateError::Singular {
                    t_s: p.switches_s()[k],
                    what: "a roll that starts before the previous one ends",
                });
            }
            let bare: Vec<Roll> = rolls.iter().map(|r| r.1).collect();
            let (cuts, pieces) = crate::propagate::roll_pieces(&p.schedule, &bare);
            let pieces = pieces
                .into_iter()
                .map(|(j, roll)| {
                    (
                        j,
                        roll.map(|r| *rolls.iter().find(|x| x.1 == r).expect("a roll of the list")),
                    )
                })
                .collect();
            let switch_at_cut = cuts
                .iter()
                .map(|t| p.switches_s().iter().position(|s| s == t))
                .collect();
            (cuts, pieces, switch_at_cut)
        };
        Ok(Sensitivities {
            model,
            p,
            carried,
            earth: Earth {
                density_correction: p.density,
                ..model.propagator.earth.clone()
            },
            vehicle: Vehicle {
                mach_correction: p.mach,
                ..model.propagator.vehicle
            },
            cuts,
            pieces,
            switch_at_cut,
        })
    }

    /// The lift columns of segment `j` during the roll of switch `k`
    /// (`RollTerms`).
    fn roll_terms(&self, j: usize, k: usize, roll: Roll) -> RollTerms {
        let p = self.p;
        let lift_to_drag = p.aero(j).lift_to_drag();
        let mut columns = Vec::new();
        if !self.carried.is_empty() {
            let tau = p.roll_s_per_rad.expect("rolls have a roll time");
            let sign = (roll.to_rad - roll.from_rad).signum();
            let lateral = |i: usize| p.col_lateral(i).expect("rolls fly a fitted bank");
            let col = |col, d_lift, d_bank, d_bank_per_s| RollColumn {
                col,
                d_lift,
                d_bank,
                d_bank_per_s,
            };
            let (sj, cj) = p.aero(j).bank_rad.sin_cos();
            columns.push(col(p.col_ld(j), cj, 0.0, 0.0));
            columns.push(col(lateral(j), sj, 0.0, 0.0));
            for i in [k, k + 1] {
                let li = p.aero(i).lift_to_drag();
                if li > 1e-12 {
                    let (si, ci) = p.aero(i).bank_rad.sin_cos();
                    columns.push(col(p.col_ld(i), 0.0, -0.5 * si / li, 0.0));
                    columns.push(col(lateral(i), 0.0, 0.5 * ci / li, 0.0));
                }
            }
            let tk = p.switches_s()[k];
            columns.push(col(p.col_switch(k), 0.0, -sign / tau, 0.0));
            let t2 = tau * tau;
            columns.push(col(
                p.col_roll().expect("rolls have a roll column"),
                0.0,
                sign * tk / t2,
                -sign / t2,
            ));
        }
        RollTerms {
            roll,
            lift_to_drag,
            columns,
        }
    }
}

impl SegmentedSystem for Sensitivities<'_> {
    type Segment = VariationalDynamics;

    fn dim(&self) -> usize {
        CORE_DIM * (1 + self.carried.len())
    }

    fn segment(&self, piece: usize) -> VariationalDynamics {
        let (j, roll) = self.pieces[piece];
        let sys = self.segment_equations(j);
        match roll {
            None => sys,
            Some((k, r)) => sys.rolling(self.roll_terms(j, k, r)),
        }
    }

    /// The sensitivity to switch time k gains f_before − f_after there
    /// (docs/model.md, "Variational equations"); a cut that only ends a roll
    /// changes nothing.
    fn at_switch(&self, cut: usize, y: &mut [f64]) {
        let Some(k) = self.switch_at_cut[cut] else {
            return;
        };
        let c = self.p.col_switch(k);
        if !self.carried.contains(&c) {
            return;
        }
        let t = self.cuts[cut];
        let before = self.segment(cut).rates_at(t, &y[..CORE_DIM]);
        let after = self.segment(cut + 1).rates_at(t, &y[..CORE_DIM]);
        let slot = c - self.carried.start;
        for i in 0..CORE_DIM {
            y[CORE_DIM * (1 + slot) + i] += before[i] - after[i];
        }
    }
}

impl Sensitivities<'_> {
    /// The equations of segment `j`, not rolling.
    fn segment_equations(&self, j: usize) -> VariationalDynamics {
        let with = !self.carried.is_empty();
        let (ld_col, ln_cd_col, lat_col) = if with {
            (
                self.p.col_ld(j),
                self.p.col_ln_cd(j),
                self.p.col_lateral(j).unwrap_or(usize::MAX),
            )
        } else {
            (usize::MAX, usize::MAX, usize::MAX)
        };
        let prop = &self.model.propagator;
        VariationalDynamics::new(
            &self.earth,
            &self.vehicle,
            self.p.aero(j),
            prop.heading_rate,
            if with { self.p.n_columns() } else { 0 },
            ld_col,
            ln_cd_col,
            lat_col,
            if with {
                self.p.col_density(0)
            } else {
                usize::MAX
            },
            if with { self.p.col_mach(0) } else { usize::MAX },
        )
        .carrying(self.carried.clone())
    }
}

/// One model run: the state and (if asked) its sensitivities to every column.
#[derive(Clone, Debug)]
pub struct ModelRun {
    /// Dense output of the state, with the variational sensitivities of the
    /// columns `0..` its size holds appended when they were integrated with it.
    dense: DenseOutput,
    /// The other columns' sensitivities, integrated apart with the state
    /// ([`FitModel::integrate`]): the first column each holds and its dense output
    /// (the state, then those columns).
    parts: Vec<(usize, DenseOutput)>,
    /// Perturbed runs (+h, −h, h) per column, for central differences.
    differences: Vec<(DenseOutput, DenseOutput, f64)>,
    /// Number of sensitivity columns (0 for the state alone).
    pub n_cols: usize,
}

impl ModelRun {
    /// Length of the buffer [`ModelRun::eval`] fills: 6 (1 + n_cols).
    pub fn dim(&self) -> usize {
        CORE_DIM * (1 + self.n_cols)
    }

    /// End of the run (s).
    pub fn t_end(&self) -> f64 {
        self.dense.t_end()
    }

    /// The six states alone at `t_s` (cheaper than [`ModelRun::eval`]).
    pub fn eval_state(&self, t_s: f64, hint: &mut usize, buf: &mut [f64; CORE_DIM]) {
        self.dense.eval_with_hint(t_s, hint, buf);
    }

    /// The dense outputs with the first column each holds: the state's with
    /// columns `0..`, then the other parts.
    fn dense_parts(&self) -> impl Iterator<Item = (usize, &DenseOutput)> {
        std::iter::once((0, &self.dense)).chain(self.parts.iter().map(|(s, d)| (*s, d)))
    }

    /// The sensitivities of the columns `cols` (ascending) into `buf`'s blocks,
    /// each from the part that holds it, in runs of consecutive columns.
    fn eval_columns(&self, t_s: f64, hint: &mut usize, buf: &mut [f64], cols: &[usize]) {
        for (start, dense) in self.dense_parts() {
            let end = start + dense.dim() / CORE_DIM - 1;
            let spans = column_runs(cols, start..end).map(|(first, count)| {
                (
                    CORE_DIM * (1 + first - start),
                    CORE_DIM * (1 + first),
                    CORE_DIM * count,
                )
            });
            dense.eval_spans(t_s, hint, buf, spans);
        }
    }

    /// As [`ModelRun::eval`], but only the altitude, latitude and longitude of the
    /// state (what a position observation needs) of a run without sensitivities;
    /// the other components of `buf` are left as they are. (With sensitivities,
    /// [`ModelRun::eval`].)
    pub fn eval_position_components(&self, t_s: f64, hint: &mut usize, buf: &mut [f64]) {
        const _: () = assert!(idx::H + 1 == idx::LAT && idx::LAT + 1 == idx::LON);
        if self.differences.is_empty() && self.n_cols == 0 {
            self.dense
                .eval_strided(t_s, hint, buf, CORE_DIM, idx::H, idx::LON + 1);
        } else {
            self.eval(t_s, hint, buf);
        }
    }

    /// The state and the sensitivities of the columns `cols` (ascending) only, the
    /// others of `buf` left as they are: a run that holds the air or some
    /// switches needs fewer.
    pub fn eval_position_columns(
        &self,
        t_s: f64,
        hint: &mut usize,
        buf: &mut [f64],
        cols: &[usize],
    ) {
        if self.differences.is_empty() && self.n_cols > 0 {
            self.dense
                .eval_spans(t_s, hint, buf, std::iter::once((0, 0, CORE_DIM)));
            self.eval_columns(t_s, hint, buf, cols);
        } else {
            self.eval_position_components(t_s, hint, buf);
        }
    }

    /// State and sensitivities at `t_s` into `buf` (length `dim()`):
    /// `buf[6 + 6 c + i] = ∂x_i/∂θ_c`.
    pub fn eval(&self, t_s: f64, hint: &mut usize, buf: &mut [f64]) {
        if self.differences.is_empty() {
            self.dense.eval_with_hint(t_s, hint, buf);
            for (start, dense) in &self.parts {
                let len = dense.dim() - CORE_DIM;
                let span = (CORE_DIM, CORE_DIM * (1 + start), len);
                dense.eval_spans(t_s, hint, buf, std::iter::once(span));
            }
            return;
        }
        self.dense.eval_with_hint(t_s, hint, &mut buf[..CORE_DIM]);
        let (mut a, mut b) = ([0.0; CORE_DIM], [0.0; CORE_DIM]);
        for (c, (plus, minus, h)) in self.differences.iter().enumerate() {
            plus.eval(t_s, &mut a);
            minus.eval(t_s, &mut b);
            for i in 0..CORE_DIM {
                buf[CORE_DIM * (1 + c) + i] = (a[i] - b[i]) / (2.0 * h);
            }
        }
    }
}

/// The runs of consecutive columns of `cols` (ascending) within `range`: (first,
/// count).
fn column_runs(cols: &[usize], range: Range<usize>) -> impl Iterator<Item = (usize, usize)> + '_ {
    let mut i = 0;
    std::iter::from_fn(move || {
        while i < cols.len() && !range.contains(&cols[i]) {
            i += 1;
        }
        let first = *cols.get(i)?;
        let mut count = 1;
        i += 1;
        while i < cols.len() && cols[i] == first + count && range.contains(&cols[i]) {
            count += 1;
            i += 1;
        }
        Some((first, count))
    })
}

/// Most residual rows one observation gives: range, azimuth, elevation, range rate
/// (a position gives north, east, up).
pub const MAX_ROWS: usize = 4;

/// Weights of one observation: the 1-sigma of each of its rows, in the row's units
/// (km, rad, km/s). `f64::INFINITY` takes a row out of the fit (whitened to zero):
/// a range rate not measured, or an observation edited out as an outlier.
pub type Sigma = [f64; MAX_ROWS];

/// The weights of a position observation: horizontal and vertical 1-sigma (km).
pub fn position_sigma(h_km: f64, v_km: f64) -> Sigma {
    [h_km, h_km, v_km, f64::INFINITY]
}

/// The number of residual rows with a finite sigma among the first `m` of each
/// observation: the rows that count in the degrees of freedom.
pub fn weighted_rows(sigma: &[Sigma], m: usize) -> usize {
    sigma
        .iter()
        .map(|s| s[..m].iter().filter(|x| x.is_finite()).count())
        .sum()
}

/// The residual rows model − observed of one observation and their partials with
/// respect to the six states (v, gamma, psi, h, lat, lon).
#[derive(Clone, Copy, Debug)]
pub struct Rows {
    /// Residuals, unwhitened (km, rad or km/s).
    pub res: [f64; MAX_ROWS],
    /// ∂res/∂x.
    pub h: [[f64; CORE_DIM]; MAX_ROWS],
}

/// The measurement model of one observation at state `x`: a position's north, east,
/// up residual ([`residual_km`]), or a radar's range, azimuth (wrapped to ±π),
/// elevation and range-rate residual with the analytic partials of
/// [`crate::geodesy::radar_predict`].
pub fn measurement_rows(o: &Observation, x: &[f64], radius_km: f64) -> Rows {
    let mut rows = Rows {
        res: [0.0; MAX_ROWS],
        h: [[0.0; CORE_DIM]; MAX_ROWS],
    };
    match &o.radar {
        None => {
            let (res, d) = residual_km(o, x, radius_km);
            rows.res[..3].copy_from_slice(&res);
            rows.h[0][idx::LAT] = d[0];
            rows.h[1][idx::LON] = d[1];
            rows.h[2][idx::H] = d[2];
        }
        Some(m) => {
            let mut x6 = [0.0; CORE_DIM];
            x6.copy_from_slice(&x[..CORE_DIM]);
            let p = crate::geodesy::radar_predict(&m.site, &x6, radius_km);
            rows.res = [
                // Angles only (range NaN): a zero residual without weight.
                if m.range_km.is_nan() {
                    0.0
                } else {
                    p.range_km - m.range_km
                },
                crate::geodesy::wrap_angle_rad(p.az_rad - m.az_rad),
                p.el_rad - m.el_rad,
                m.range_rate_km_s.map_or(0.0, |rr| p.range_rate_km_s - rr),
            ];
            rows.h = p.partials;
        }
    }
    rows
}

/// Position residual model − observed at `x` (north, east, up; km), and the partials
/// of (north, east, up) with respect to (lat, lon, h): the local frame of the
/// observation, its radius fixed, so that the residual is linear in the model's
/// latitude, longitude and altitude.
#[inline]
pub fn residual_km(o: &Observation, x: &[f64], radius_km: f64) -> ([f64; 3], [f64; 3]) {
    let r = radius_km + o.alt_km;
    let dlon = (x[idx::LON] - o.lon_rad + std::f64::consts::PI).rem_euclid(std::f64::consts::TAU)
        - std::f64::consts::PI;
    let dn_dlat = r;
    let de_dlon = r * o.lat_rad.cos();
    (
        [
            (x[idx::LAT] - o.lat_rad) * dn_dlat,
            dlon * de_dlon,
            x[idx::H] - o.alt_km,
        ],
        [dn_dlat, de_dlon, 1.0],
    )
}

impl FitModel {
    /// Residual rows per observation: 3 (a position; range, azimuth, elevation), or
    /// 4 with range rate.
    pub fn rows(&self) -> usize {
        if self.with_range_rate {
            4
        } else {
            3
        }
    }

    /// Rows of the density prior's pseudo-observations (0 without a prior).
    pub fn prior_rows(&self) -> usize {
        self.density_prior.as_ref().map_or(0, |p| p.rows())
            + self.mach_prior.as_ref().map_or(0, |p| p.rows())
    }

    /// Residual rows that carry weight: the observations' (`weighted_rows`) and the
    /// prior's pseudo-observations. The degrees of freedom count these.
    pub fn weighted_rows(&self, sigma: &[Sigma]) -> usize {
        weighted_rows(sigma, self.rows()) + self.prior_rows()
    }

    /// [`FitModel::residuals`] with the priors' pseudo-observations of `p`'s
    /// correction coefficients appended (rows and Jacobian).
    pub fn residuals_with_prior(
        &self,
        run: &ModelRun,
        p: &ModelParams,
        obs: &[Observation],
        sigma: &[Sigma],
        cols: &[usize],
        scales: &[f64],
    ) -> (DVector<f64>, Option<DMatrix<f64>>) {
        let (r, jt) = self.whitened(run, Some(p), obs, sigma, cols, scales);
        (r, jt.map(|jt| jt.transpose()))
    }

    /// Integrates the model of `p` from `p.t0_s` to `t_end_s`, with sensitivities
    /// to every column if `sensitivities`. The integrator restarts at each switch;
    /// there the sensitivity to the switch time starts as f_before − f_after.
    pub fn integrate(
        &self,
        p: &ModelParams,
        t_end_s: f64,
        sensitivities: bool,
    ) -> Result<ModelRun, IntegrateError> {
        if self
            .budget
            .check(self.integrations.load(Ordering::Relaxed))
            .is_err()
        {
            return Err(IntegrateError::WorkLimit);
        }
        if sensitivities && self.jacobian == JacobianMethod::CentralDifference {
            return self.integrate_differences(p, t_end_s);
        }
        let n = if sensitivities { p.n_columns() } else { 0 };
        // Two parts of the columns on two cores, when there are cores and columns
        // enough: each integrates the state with its columns, the same steps as
        // one run of all (`VariationalDynamics::carrying`), so the numbers do not
        // depend on the split; only part 0's right-hand sides are counted (the
        // work a run is, whatever the cores).
        let split = if n >= SPLIT_COLUMNS && rayon::current_num_threads() > 1 {
            n / 2
        } else {
            n
        };
        let (first, second) = if split < n {
            rayon::join(
                || self.integrate_part(p, t_end_s, 0..split),
                || Some(self.integrate_part(p, t_end_s, split..n)),
            )
        } else {
            (self.integrate_part(p, t_end_s, 0..n), None)
        };
        self.integrations.fetch_add(1, Ordering::Relaxed);
        let (dense, stats) = first?;
        self.rhs_evaluations
            .fetch_add(stats.rhs_evaluations, Ordering::Relaxed);
        let parts = match second {
            Some(part) => vec![(split, part?.0)],
            None => Vec::new(),
        };
        Ok(ModelRun {
            dense,
            parts,
            differences: Vec::new(),
            n_cols: n,
        })
    }

    /// The state of `p` with the sensitivities of the columns `carried`, from
    /// `p.t0_s` to `t_end_s`.
    fn integrate_part(
        &self,
        p: &ModelParams,
        t_end_s: f64,
        carried: Range<usize>,
    ) -> Result<(DenseOutput, crate::integrate::Stats), IntegrateError> {
        let system = Sensitivities::new(self, p, carried.clone())?;
        let mut y = vec![0.0; system.dim()];
        y[..CORE_DIM].copy_from_slice(&p.x0);
        // The initial state's own columns start as the identity.
        for i in carried.start..carried.end.min(CORE_DIM) {
            y[CORE_DIM * (1 + i - carried.start) + i] = 1.0;
        }
        let mut stats = crate::integrate::Stats::default();
        let (dense, _) = self.propagator.propagate(
            &system,
            &system.cuts,
            p.t0_s,
            &y,
            t_end_s,
            false,
            &mut stats,
        )?;
        Ok((dense, stats))
    }

    /// Sensitivities by central differences: 2 p state-only runs in parallel.
    fn integrate_differences(
        &self,
        p: &ModelParams,
        t_end_s: f64,
    ) -> Result<ModelRun, IntegrateError> {
        use rayon::prelude::*;
        let nominal = self.integrate(p, t_end_s, false)?;
        let differences = (0..p.n_columns())
            .into_par_iter()
            .map(|c| {
                let h = super::params::scale(p, c);
                let run = |sign: f64| {
                    let mut q = p.clone();
                    q.set(c, p.get(c) + sign * h);
                    self.integrate(&q, t_end_s, false).map(|r| r.dense)
                };
                Ok((run(1.0)?, run(-1.0)?, h))
            })
            .collect::<Result<Vec<_>, IntegrateError>>()?;
        Ok(ModelRun {
            dense: nominal.dense,
            parts: Vec::new(),
            differences,
            n_cols: p.n_columns(),
        })
    }

    /// Whitened residuals (model − observed)/sigma, `rows()` rows per
    /// observation, and if the run has sensitivities, the whitened Jacobian with
    /// respect to the columns `cols`, each multiplied by `scales` (normalized
    /// units).
    pub fn residuals(
        &self,
        run: &ModelRun,
        obs: &[Observation],
        sigma: &[Sigma],
        cols: &[usize],
        scales: &[f64],
    ) -> (DVector<f64>, Option<DMatrix<f64>>) {
        let (r, jt) = self.whitened(run, None, obs, sigma, cols, scales);
        (r, jt.map(|jt| jt.transpose()))
    }

    /// The whitened residuals with the priors' pseudo-observations
    /// ([`FitModel::residuals_with_prior`]) and the normal equations JᵀJ, Jᵀr of
    /// their Jacobian with respect to `cols` ([`normal_of`]); Jᵀ itself too, which
    /// the caller may keep (the window's solution needs its J).
    pub fn normal_equations(
        &self,
        run: &ModelRun,
        p: &ModelParams,
        obs: &[Observation],
        sigma: &[Sigma],
        cols: &[usize],
        scales: &[f64],
    ) -> (NormalEquations, DMatrix<f64>) {
        let (r, jt) = self.whitened(run, Some(p), obs, sigma, cols, scales);
        let jt = jt.expect("a run with sensitivities");
        let (jtj, g) = normal_of(&jt, &r, self.rows() * OBSERVATION_BLOCK);
        (NormalEquations { r, jtj, g }, jt)
    }

    /// The priors' pseudo-observations of `p` (the density's, then the Mach
    /// correction's), with their Jacobian if `jacobian`.
    fn prior_residuals(
        &self,
        p: &ModelParams,
        cols: &[usize],
        scales: &[f64],
        jacobian: bool,
    ) -> Vec<(DVector<f64>, Option<DMatrix<f64>>)> {
        let density = self
            .density_prior
            .as_ref()
            .map(|prior| prior.residuals(p, cols, scales, jacobian));
        let mach = self
            .mach_prior
            .as_ref()
            .map(|prior| prior.residuals(p, cols, scales, jacobian));
        density.into_iter().chain(mach).collect()
    }

    /// The whitened residuals of `obs` (then the priors' of `p`, if given) and,
    /// if the run has sensitivities, the transposed Jacobian Jᵀ (columns × rows:
    /// each row of J contiguous, so that the observations' blocks of
    /// [`OBSERVATION_BLOCK`] fill their own rows in parallel, rayon).
    fn whitened(
        &self,
        run: &ModelRun,
        p: Option<&ModelParams>,
        obs: &[Observation],
        sigma: &[Sigma],
        cols: &[usize],
        scales: &[f64],
    ) -> (DVector<f64>, Option<DMatrix<f64>>) {
        use rayon::prelude::*;
        let (m, n) = (self.rows(), cols.len());
        let with_j = run.n_cols > 0;
        let priors = p.map_or_else(Vec::new, |p| self.prior_residuals(p, cols, scales, with_j));
        let obs_rows = m * obs.len();
        let rows = obs_rows + priors.iter().map(|(r, _)| r.len()).sum::<usize>();
        let mut r = DVector::zeros(rows);
        let mut jt = with_j.then(|| DMatrix::zeros(n, rows));
        if obs.len() <= OBSERVATION_BLOCK {
            // One block: no handing over to the pool (its cost would show on the
            // first windows' small runs).
            let jt_obs = jt
                .as_mut()
                .filter(|_| n > 0)
                .map(|jt| &mut jt.as_mut_slice()[..obs_rows * n]);
            self.fill(
                run,
                obs,
                sigma,
                cols,
                scales,
                &mut r.as_mut_slice()[..obs_rows],
                jt_obs,
            );
            return self.with_priors(r, jt, obs_rows, priors);
        }
        let blocks = obs
            .par_chunks(OBSERVATION_BLOCK)
            .zip(sigma.par_chunks(OBSERVATION_BLOCK))
            .zip(r.as_mut_slice()[..obs_rows].par_chunks_mut(m * OBSERVATION_BLOCK));
        match jt.as_mut().filter(|_| n > 0) {
            Some(jt) => blocks
                .zip(jt.as_mut_slice()[..obs_rows * n].par_chunks_mut(m * OBSERVATION_BLOCK * n))
                .for_each(|(((o, s), rb), jb)| self.fill(run, o, s, cols, scales, rb, Some(jb))),
            None => blocks.for_each(|((o, s), rb)| self.fill(run, o, s, cols, scales, rb, None)),
        }
        self.with_priors(r, jt, obs_rows, priors)
    }

    /// The priors' rows put after the observations' (`obs_rows` of them) in `r`
    /// and `jt`.
    fn with_priors(
        &self,
        mut r: DVector<f64>,
        mut jt: Option<DMatrix<f64>>,
        obs_rows: usize,
        priors: Vec<(DVector<f64>, Option<DMatrix<f64>>)>,
    ) -> (DVector<f64>, Option<DMatrix<f64>>) {
        let mut row = obs_rows;
        for (rp, jp) in priors {
            r.rows_mut(row, rp.len()).copy_from(&rp);
            if let (Some(jt), Some(jp)) = (jt.as_mut(), jp) {
                jt.columns_mut(row, jp.nrows()).copy_from(&jp.transpose());
            }
            row += rp.len();
        }
        (r, jt)
    }

    /// The whitened residual rows of `obs` into `r` and, if the run has
    /// sensitivities and `jt` is given, their Jacobian with respect to `cols`
    /// (scaled by `scales`) into `jt`, row `q` of J at `jt[q n .. (q + 1) n]`.
    #[allow(clippy::too_many_arguments)]
    fn fill(
        &self,
        run: &ModelRun,
        obs: &[Observation],
        sigma: &[Sigma],
        cols: &[usize],
        scales: &[f64],
        r: &mut [f64],
        mut jt: Option<&mut [f64]>,
    ) {
        let m = self.rows();
        let n = cols.len();
        let with_j = run.n_cols > 0;
        let mut buf = vec![0.0; run.dim()];
        let mut hint = 0;
        for (i, o) in obs.iter().enumerate() {
            if o.radar.is_none() {
                // A position's rows read h, lat and lon of the state and of each
                // sensitivity.
                if with_j {
                    run.eval_position_columns(o.t_s, &mut hint, &mut buf, cols);
                } else {
                    run.eval_position_components(o.t_s, &mut hint, &mut buf);
                }
            } else {
                run.eval(o.t_s, &mut hint, &mut buf);
            }
            let w = sigma[i].map(|s| 1.0 / s);
            if o.radar.is_none() {
                // A position: each row depends on one state (the fast path).
                let (res, d) = residual_km(o, &buf, self.propagator.earth.radius_km);
                for a in 0..3 {
                    r[m * i + a] = res[a] * w[a];
                }
                if let Some(jt) = jt.as_deref_mut() {
                    let rows = &mut jt[m * i * n..(m * i + 3) * n];
                    let (north, rest) = rows.split_at_mut(n);
                    let (east, up) = rest.split_at_mut(n);
                    for (k, (&c, &s)) in cols.iter().zip(scales).enumerate() {
                        let sc = &buf[CORE_DIM * (1 + c)..CORE_DIM * (2 + c)];
                        north[k] = d[0] * sc[idx::LAT] * w[0] * s;
                        east[k] = d[1] * sc[idx::LON] * w[1] * s;
                        up[k] = d[2] * sc[idx::H] * w[2] * s;
                    }
                }
                continue;
            }
            let rows = measurement_rows(o, &buf, self.propagator.earth.radius_km);
            for a in 0..m {
                r[m * i + a] = rows.res[a] * w[a];
            }
            if let Some(jt) = jt.as_deref_mut() {
                for (k, (&c, &s)) in cols.iter().zip(scales).enumerate() {
                    let sc = &buf[CORE_DIM * (1 + c)..CORE_DIM * (2 + c)];
                    for a in 0..m {
                        let h = &rows.h[a];
                        let dot: f64 = (0..CORE_DIM).map(|q| h[q] * sc[q]).sum();
                        jt[(m * i + a) * n + k] = dot * w[a] * s;
                    }
                }
            }
        }
    }
}

/// JᵀJ and Jᵀr from Jᵀ (columns × rows) by blocks of `chunk` rows of J in
/// parallel (rayon), each block's products by matrixmultiply (Jᵀ_b J_b, J_b a view
/// of Jᵀ_b's storage: no transposed copy) and summed in the blocks' order: the
/// blocks are fixed by the rows, never by the threads, so the sums are the same
/// on any number of cores. (The blocks' order of summation is not that of one
/// product over all rows: the numbers differ from it in the last bits.)
pub fn normal_of(
    jt: &DMatrix<f64>,
    r: &DVector<f64>,
    chunk: usize,
) -> (DMatrix<f64>, DVector<f64>) {
    use rayon::prelude::*;
    let (n, rows) = jt.shape();
    let chunk = chunk.max(1);
    if rows <= chunk {
        // One block: its products, without the pool.
        let j = nalgebra::DMatrixView::from_slice_with_strides(jt.as_slice(), rows, n, n, 1);
        return (jt * j, jt * r);
    }
    let parts: Vec<(DMatrix<f64>, DVector<f64>)> = (0..rows.div_ceil(chunk))
        .into_par_iter()
        .map(|b| {
            let (start, len) = (b * chunk, chunk.min(rows - b * chunk));
            // Jᵀ_b (contiguous columns) times J_b (a strided view), never the other
            // way round: nalgebra 0.34's product of matrices with a dimension of 5
            // or less writes out of bounds when its left operand's columns are
            // strided (`axcpy_uninit` loops over the strided slice's length:
            // dimforge/nalgebra#1616, open).
            let block = jt.columns(start, len);
            let j = nalgebra::DMatrixView::from_slice_with_strides(
                &jt.as_slice()[start * n..(start + len) * n],
                len,
                n,
                n,
                1,
            );
            (block * j, block * r.rows(start, len))
        })
        .collect();
    let mut jtj = DMatrix::zeros(n, n);
    let mut g = DVector::zeros(n);
    for (p, q) in parts {
        jtj += p;
        g += q;
    }
    (jtj, g)
}

/// Fewest sensitivity columns whose integration is split in two parts on two
/// cores ([`FitModel::integrate`]): below it the state's share, integrated by
/// both, outweighs the half of the columns each is spared.
pub const SPLIT_COLUMNS: usize = 12;

/// Observations per block of the residuals' and the Jacobian's assembly: the
/// blocks spread over the cores, each large enough that its work dwarfs its
/// scheduling. Each block fills its own rows, so the numbers are the same on any
/// number of cores.
pub const OBSERVATION_BLOCK: usize = 256;

#[cfg(test)]
mod tests {
    use super::*;

    /// The blocked normal equations are JᵀJ and Jᵀr (to rounding), and the same
    /// numbers on one thread as on two, whatever the rows' count against the
    /// blocks (among them blocks of 5 rows or fewer, and fewer than 6 columns).
    #[test]
    fn blocked_normal_equations_are_the_products_on_any_cores() {
        for (n, rows, chunk) in [
            (45, 4959, 768),
            (7, 3, 768),
            (3, 17, 4),
            (12, 769, 768),
            (30, 1000, 7),
        ] {
            let jt = DMatrix::from_fn(n, rows, |c, k| {
                ((c * 31 + k * 17) % 101) as f64 / 7.0 - 6.9 + 1e-3 * (k as f64).sin()
            });
            let r = DVector::from_fn(rows, |k, _| (k as f64 * 0.37).cos() * 3.1);
            let j = jt.transpose();
            let (jtj, g) = normal_of(&jt, &r, chunk);
            let (jtj_ref, g_ref) = (super::super::lm::gram(&j), j.tr_mul(&r));
            assert!(
                (&jtj - &jtj_ref).amax() <= 1e-12 * jtj_ref.amax(),
                "{n} x {rows}"
            );
            assert!((&g - &g_ref).amax() <= 1e-12 * g_ref.amax(), "{n} x {rows}");
            let one = rayon::ThreadPoolBuilder::new()
                .num_threads(1)
                .build()
                .unwrap();
            let two = rayon::ThreadPoolBuilder::new()
                .num_threads(2)
                .build()
                .unwrap();
            let on = |pool: &rayon::ThreadPool| pool.install(|| normal_of(&jt, &r, chunk));
            assert_eq!(on(&one), on(&two), "{n} x {rows}");
        }
    }
}
