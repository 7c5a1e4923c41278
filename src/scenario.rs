//! Scenario files (TOML, docs/formats.md, "Scenario TOML"): initial state, vehicle, aerodynamic schedule,
//! models, tolerances, output step and end. Unknown keys and invalid values are
//! errors naming the file, line, column and key. The schema is documented by the
//! commented files under `data/scenarios/`.

use std::path::{Path, PathBuf};

use serde::Deserialize;
use toml::Spanned;

use crate::error::InputError;
use crate::integrate::{Settings, Tolerances};
use crate::model::{
    state::{idx, DIM},
    Aero, Atmosphere, Earth, Gravity, HeadingRate, MachFactors, Schedule, State, Vehicle,
};
use crate::propagate::Propagator;
use crate::trajectory::Trajectory;

/// Default limit on a flight that never reaches the ground (s after the start).
pub const DEFAULT_MAX_FLIGHT_S: f64 = 86_400.0;

type Num = Spanned<f64>;

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawScenario {
    name: Option<String>,
    description: Option<String>,
    heading_rate: Option<Spanned<String>>,
    end_t_s: Option<Num>,
    max_flight_s: Option<Num>,
    initial: RawInitial,
    vehicle: RawVehicle,
    segments: Spanned<Vec<RawSegment>>,
    earth: Option<RawEarth>,
    atmosphere: Option<RawAtmosphere>,
    integrator: Option<RawIntegrator>,
    output: Option<RawOutput>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawInitial {
    t_s: Option<Num>,
    v_km_s: Num,
    gamma_deg: Option<Num>,
    gamma_rad: Option<Num>,
    psi_deg: Option<Num>,
    psi_rad: Option<Num>,
    alt_km: Num,
    lat_deg: Option<Num>,
    lat_rad: Option<Num>,
    lon_deg: Option<Num>,
    lon_rad: Option<Num>,
    s_km: Option<Num>,
    n_km: Option<Num>,
    e_km: Option<Num>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawVehicle {
    mass_kg: Option<Num>,
    area_m2: Option<Num>,
    mass_per_area_kg_m2: Option<Num>,
    nose_radius_m: Option<Num>,
    roll_rate_deg_s: Option<Num>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawSegment {
    start_s: Option<Num>,
    cl: Num,
    cd: Num,
    bank_deg: Option<Num>,
    bank_rad: Option<Num>,
    cl_mach: Option<Spanned<Vec<(f64, f64)>>>,
    cd_mach: Option<Spanned<Vec<(f64, f64)>>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawEarth {
    radius_km: Option<Num>,
    gravity: Option<Spanned<String>>,
    g_km_s2: Option<Num>,
    mu_km3_s2: Option<Num>,
    rotating: Option<bool>,
    rotation_rad_s: Option<Num>,
    altitude_datum: Option<Spanned<String>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawAtmosphere {
    model: Option<Spanned<String>>,
    rho_sea_level_kg_m3: Option<Num>,
    scale_height_km: Option<Num>,
    file: Option<Spanned<String>>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawIntegrator {
    rel_tol: Option<Num>,
    abs_tol: Option<Num>,
    max_step_s: Option<Num>,
}

#[derive(Deserialize)]
#[serde(deny_unknown_fields)]
struct RawOutput {
    step_s: Option<Num>,
}

/// A validated scenario.
#[derive(Clone, Debug)]
pub struct Scenario {
    /// Where it was read from.
    pub path: PathBuf,
    /// Its name (the file stem if the file gives none).
    pub name: String,
    /// Free text.
    pub description: String,
    /// Models and integrator settings.
    pub propagator: Propagator,
    /// Start time (s).
    pub t0_s: f64,
    /// State at `t0_s`.
    pub initial: State,
    /// Aerodynamic schedule.
    pub schedule: Schedule,
    /// End time, if the flight is cut before the ground (s).
    pub end_t_s: Option<f64>,
    /// Flight-time limit when no end is given (s after `t0_s`).
    pub max_flight_s: f64,
    /// Output step (s).
    pub output_step_s: f64,
    /// The vehicle's roll rate (rad/s): None, every bank change a step; else each
    /// a roll at this rate centred on its switch time (`model::roll`).
    pub roll_rate_rad_s: Option<f64>,
    /// The rolls flown (none without a roll rate), by time.
    pub rolls: Vec<crate::model::roll::Roll>,
    /// Where each switch time stands in the file, for errors found after flying.
    switch_offsets: Vec<usize>,
    text: String,
}

/// Reads and checks values against the file's text, for located errors.
struct Checker<'a> {
    path: &'a Path,
    text: &'a str,
}

impl Checker<'_> {
    fn err(&self, offset: usize, msg: String) -> InputError {
        InputError::at_offset(self.path, self.text, offset, msg)
    }

    /// A factor table against Mach: at least two `[mach, factor]` pairs, Mach
    /// numbers positive and strictly increasing, factors positive.
    fn mach_table(
        &self,
        t: &Spanned<Vec<(f64, f64)>>,
        key: &str,
    ) -> Result<crate::model::spline::NaturalSpline, InputError> {
        let at = t.span().start;
        let rows = t.get_ref();
        if rows.len() < 2 {
            return Err(self.err(at, format!("{key} needs at least two [mach, factor] pairs")));
        }
        for (i, &(m, f)) in rows.iter().enumerate() {
            if !(m.is_finite() && m > 0.0 && f.is_finite() && f > 0.0) {
                return Err(self.err(
                    at,
                    format!(
                        "{key}[{i}] = [{m}, {f}]: the Mach number and the factor must be positive"
                    ),
                ));
            }
            if i > 0 && m <= rows[i - 1].0 {
                return Err(self.err(
                    at,
                    format!(
                        "{key}[{i}]: Mach numbers must increase strictly ({m} after {})",
                        rows[i - 1].0
                    ),
                ));
            }
        }
        Ok(crate::model::spline::NaturalSpline::new(
            rows.iter().map(|r| r.0).collect(),
            rows.iter().map(|r| r.1).collect(),
        ))
    }

    fn finite(&self, v: &Num, key: &str) -> Result<f64, InputError> {
        let x = *v.get_ref();
        if x.is_finite() {
            Ok(x)
        } else {
            Err(self.err(v.span().start, format!("{key} must be finite (got {x})")))
        }
    }

    fn positive(&self, v: &Num, key: &str) -> Result<f64, InputError> {
        let x = self.finite(v, key)?;
        if x > 0.0 {
            Ok(x)
        } else {
            Err(self.err(v.span().start, format!("{key} must be > 0 (got {x})")))
        }
    }

    fn non_negative(&self, v: &Num, key: &str) -> Result<f64, InputError> {
        let x = self.finite(v, key)?;
        if x >= 0.0 {
            Ok(x)
        } else {
            Err(self.err(v.span().start, format!("{key} must be >= 0 (got {x})")))
        }
    }

    fn opt<F>(&self, v: &Option<Num>, default: f64, f: F) -> Result<f64, InputError>
    where
        F: Fn(&Num) -> Result<f64, InputError>,
    {
        v.as_ref().map_or(Ok(default), f)
    }

    /// Exactly one of `<name>_deg` / `<name>_rad`, returned in radians.
    fn angle(
        &self,
        deg: &Option<Num>,
        rad: &Option<Num>,
        name: &str,
        table: &str,
        table_offset: usize,
        default: Option<f64>,
    ) -> Result<(f64, Option<usize>), InputError> {
        match (deg, rad) {
            (Some(d), None) => Ok((
                self.finite(d, &format!("{table}.{name}_deg"))?.to_radians(),
                Some(d.span().start),
            )),
            (None, Some(r)) => Ok((
                self.finite(r, &format!("{table}.{name}_rad"))?,
                Some(r.span().start),
            )),
            (Some(_), Some(r)) => Err(self.err(
                r.span().start,
                format!("{table}: give {name}_deg or {name}_rad, not both"),
            )),
            (None, None) => default.map(|x| (x, None)).ok_or_else(|| {
                self.err(
                    table_offset,
                    format!("{table}: missing {name}_deg (or {name}_rad)"),
                )
            }),
        }
    }
}

/// The tables of a scenario, one method each (called by [`Scenario::parse`]).
impl Checker<'_> {
    /// `heading_rate`: "correct" (the default) or "thesis".
    fn heading_rate(&self, h: Option<&Spanned<String>>) -> Result<HeadingRate, InputError> {
        Ok(match h {
            None => HeadingRate::Correct,
            Some(s) => match s.get_ref().as_str() {
                "correct" => HeadingRate::Correct,
                "thesis" => HeadingRate::Thesis,
                other => {
                    return Err(self.err(
                        s.span().start,
                        format!("heading_rate must be \"correct\" or \"thesis\" (got \"{other}\")"),
                    ))
                }
            },
        })
    }

    /// `[initial]`: the start time and the nine-state initial state.
    fn initial(&self, ini: &RawInitial) -> Result<(f64, State), InputError> {
        let c = self;
        let ini_at = ini.v_km_s.span().start;
        let t0_s = c.opt(&ini.t_s, 0.0, |v| {
            crate::limits::time_s("initial.t_s", c.finite(v, "initial.t_s")?)
                .map_err(|m| c.err(v.span().start, m))
        })?;
        let v = c.positive(&ini.v_km_s, "initial.v_km_s")?;
        let alt = c.positive(&ini.alt_km, "initial.alt_km")?;
        let (gamma, gamma_at) = c.angle(
            &ini.gamma_deg,
            &ini.gamma_rad,
            "gamma",
            "initial",
            ini_at,
            None,
        )?;
        if gamma.abs() >= std::f64::consts::FRAC_PI_2 {
            return Err(c.err(
                gamma_at.unwrap_or(ini_at),
                format!(
                    "initial.gamma must lie strictly between -90 and 90 deg (got {} deg)",
                    gamma.to_degrees()
                ),
            ));
        }
        let (psi, _) = c.angle(&ini.psi_deg, &ini.psi_rad, "psi", "initial", ini_at, None)?;
        let (lat, lat_at) = c.angle(&ini.lat_deg, &ini.lat_rad, "lat", "initial", ini_at, None)?;
        if lat.abs() >= crate::propagate::POLE_LIMIT_RAD {
            return Err(c.err(
                lat_at.unwrap_or(ini_at),
                format!("initial.lat must lie strictly between -89.9 and 89.9 deg (the pole limit: the heading equation is singular at the poles; got {} deg)", lat.to_degrees()),
            ));
        }
        let (lon, _) = c.angle(&ini.lon_deg, &ini.lon_rad, "lon", "initial", ini_at, None)?;
        let mut initial = [0.0; DIM];
        initial[idx::V] = v;
        initial[idx::GAMMA] = gamma;
        initial[idx::PSI] = psi;
        initial[idx::H] = alt;
        initial[idx::S] = c.opt(&ini.s_km, 0.0, |x| c.finite(x, "initial.s_km"))?;
        initial[idx::N] = c.opt(&ini.n_km, 0.0, |x| c.finite(x, "initial.n_km"))?;
        initial[idx::E] = c.opt(&ini.e_km, 0.0, |x| c.finite(x, "initial.e_km"))?;
        initial[idx::LAT] = lat;
        initial[idx::LON] = lon;
        Ok((t0_s, initial))
    }

    /// `[vehicle]`: m/S from mass and area, or given; the nose radius.
    fn vehicle(&self, veh: &RawVehicle, ini_at: usize) -> Result<Vehicle, InputError> {
        let c = self;
        let mass_per_area_kg_m2 = match (&veh.mass_kg, &veh.area_m2, &veh.mass_per_area_kg_m2) {
            (Some(m), Some(a), None) => {
                c.positive(m, "vehicle.mass_kg")? / c.positive(a, "vehicle.area_m2")?
            }
            (None, None, Some(ms)) => c.positive(ms, "vehicle.mass_per_area_kg_m2")?,
            (_, _, Some(ms)) => {
                return Err(c.err(
                    ms.span().start,
                    "vehicle: give mass_kg and area_m2, or mass_per_area_kg_m2, not both".into(),
                ))
            }
            _ => {
                return Err(c.err(
                    ini_at.min(self.text.find("[vehicle]").unwrap_or(0)),
                    "vehicle: give mass_kg and area_m2 (or mass_per_area_kg_m2)".into(),
                ))
            }
        };
        Ok(Vehicle {
            mass_per_area_kg_m2,
            nose_radius_m: c.opt(&veh.nose_radius_m, 1.0, |x| {
                c.positive(x, "vehicle.nose_radius_m")
            })?,
            ..Vehicle::default()
        })
    }

    /// `vehicle.roll_rate_deg_s`: the rate, and the rolls of `schedule` at it,
    /// refused where one starts before the flight or before the previous one ends
    /// (named at its segment's `start_s`).
    fn rolls(
        &self,
        veh: &RawVehicle,
        schedule: &Schedule,
        switch_offsets: &[usize],
        t0_s: f64,
    ) -> Result<(Option<f64>, Vec<crate::model::roll::Roll>), InputError> {
        use crate::model::roll;
        let Some(rate) = &veh.roll_rate_deg_s else {
            return Ok((None, Vec::new()));
        };
        let rate_deg_s = self.positive(rate, "vehicle.roll_rate_deg_s")?;
        let rate_rad_s = rate_deg_s.to_radians();
        let rolls = roll::rolls(schedule, rate_rad_s);
        if let Some(k) = roll::first_conflict(&rolls, t0_s) {
            let r = rolls
                .iter()
                .find(|x| x.0 == k)
                .expect("a conflict is a roll")
                .1;
            return Err(self.err(
                switch_offsets[k],
                format!(
                    "segments[{}].start_s: at vehicle.roll_rate_deg_s = {rate_deg_s}, the roll from {} to {} deg takes {:.2} s (from t = {:.2} to {:.2} s) and starts before {}",
                    k + 1,
                    r.from_rad.to_degrees(),
                    r.to_rad.to_degrees(),
                    r.end_s - r.start_s,
                    r.start_s,
                    r.end_s,
                    if rolls.first().is_some_and(|x| x.0 == k) {
                        "the flight does"
                    } else {
                        "the previous roll ends"
                    }
                ),
            ));
        }
        Ok((Some(rate_rad_s), rolls.into_iter().map(|x| x.1).collect()))
    }

    /// `[earth]`: radius, altitude datum, rotation and gravity (the atmosphere is
    /// its own table).
    fn earth(&self, e: &RawEarth) -> Result<Earth, InputError> {
        let c = self;
        let mut earth = Earth::default();
        earth.radius_km = c.opt(&e.radius_km, earth.radius_km, |x| {
            c.positive(x, "earth.radius_km")
        })?;
        earth.altitude_datum = match e
            .altitude_datum
            .as_ref()
            .map(|s| (s.get_ref().as_str(), s.span().start))
        {
            None | Some(("sphere", _)) => crate::model::AltitudeDatum::Sphere,
            Some(("wgs84", _)) => crate::model::AltitudeDatum::Wgs84,
            Some((other, at)) => {
                return Err(c.err(
                    at,
                    format!(
                        "earth.altitude_datum must be \"sphere\" or \"wgs84\" (got \"{other}\")"
                    ),
                ))
            }
        };
        earth.rotation_rad_s = match (e.rotating, &e.rotation_rad_s) {
            (None | Some(false), None) => 0.0,
            (Some(true), None) => crate::model::constants::EARTH_ROTATION_RAD_S,
            (Some(true), Some(w)) => c.finite(w, "earth.rotation_rad_s")?,
            (_, Some(w)) => {
                return Err(c.err(
                    w.span().start,
                    "earth.rotation_rad_s needs rotating = true".into(),
                ))
            }
        };
        earth.gravity = c.gravity(e)?;
        Ok(earth)
    }

    /// `earth.gravity` with its constant `g_km_s2` or `mu_km3_s2`.
    fn gravity(&self, e: &RawEarth) -> Result<Gravity, InputError> {
        let c = self;
        let kind = e
            .gravity
            .as_ref()
            .map(|s| (s.get_ref().as_str(), s.span().start));
        Ok(match kind {
            None | Some(("constant", _)) => {
                if let Some(mu) = &e.mu_km3_s2 {
                    return Err(c.err(
                        mu.span().start,
                        "earth.mu_km3_s2 needs gravity = \"inverse-square\"".into(),
                    ));
                }
                Gravity::Constant {
                    g_km_s2: c.opt(&e.g_km_s2, crate::model::constants::G_THESIS_KM_S2, |x| {
                        c.positive(x, "earth.g_km_s2")
                    })?,
                }
            }
            Some(("inverse-square", _)) => {
                if let Some(g) = &e.g_km_s2 {
                    return Err(c.err(
                        g.span().start,
                        "earth.g_km_s2 needs gravity = \"constant\"".into(),
                    ));
                }
                Gravity::InverseSquare {
                    mu_km3_s2: c.opt(
                        &e.mu_km3_s2,
                        crate::model::constants::MU_EARTH_KM3_S2,
                        |x| c.positive(x, "earth.mu_km3_s2"),
                    )?,
                }
            }
            Some((other, at)) => {
                return Err(c.err(
                    at,
                    format!(
                    "earth.gravity must be \"constant\" or \"inverse-square\" (got \"{other}\")"
                ),
                ))
            }
        })
    }

    /// `[atmosphere]`: the model and its parameters (a table's file relative to
    /// the scenario).
    fn atmosphere(&self, a: &RawAtmosphere) -> Result<Atmosphere, InputError> {
        let c = self;
        let kind = a
            .model
            .as_ref()
            .map(|s| (s.get_ref().as_str(), s.span().start));
        if let (Some(f), false) = (&a.file, matches!(kind, Some(("table", _)))) {
            return Err(c.err(
                f.span().start,
                "atmosphere.file gives the densities of model = \"table\"; set model = \"table\" or remove it".into(),
            ));
        }
        let no_parameters = |at: usize, model: &str| {
            if a.rho_sea_level_kg_m3.is_some() || a.scale_height_km.is_some() {
                Err(c.err(
                    at,
                    format!("atmosphere: model = \"{model}\" takes no density parameters"),
                ))
            } else {
                Ok(())
            }
        };
        Ok(match kind {
            None | Some(("exponential", _)) => {
                let Atmosphere::Exponential {
                    rho_sea_level_kg_m3: rho0,
                    scale_height_km: h0,
                } = Atmosphere::default()
                else {
                    unreachable!("the default atmosphere is exponential")
                };
                Atmosphere::Exponential {
                    rho_sea_level_kg_m3: c.opt(&a.rho_sea_level_kg_m3, rho0, |x| {
                        c.positive(x, "atmosphere.rho_sea_level_kg_m3")
                    })?,
                    scale_height_km: c.opt(&a.scale_height_km, h0, |x| {
                        c.positive(x, "atmosphere.scale_height_km")
                    })?,
                }
            }
            Some(("table", at)) => {
                if a.rho_sea_level_kg_m3.is_some() || a.scale_height_km.is_some() {
                    return Err(c.err(
                        at,
                        "atmosphere: model = \"table\" takes its densities from `file`, no density parameters".into(),
                    ));
                }
                let Some(file) = &a.file else {
                    return Err(c.err(
                        at,
                        "atmosphere: model = \"table\" needs `file = \"...\"` (a CSV of alt_km, density_kg_m3[, temperature_k]; relative to this scenario)".into(),
                    ));
                };
                let dir = self.path.parent().unwrap_or(Path::new("."));
                Atmosphere::Table(crate::io::atmosphere_csv::read(&dir.join(file.get_ref()))?)
            }
            Some(("us76", at)) => {
                no_parameters(at, "us76")?;
                Atmosphere::Us76
            }
            Some(("vacuum", at)) => {
                no_parameters(at, "vacuum")?;
                Atmosphere::Vacuum
            }
            Some((other, at)) => {
                return Err(c.err(
                    at,
                    format!(
                        "atmosphere.model must be \"exponential\", \"us76\", \"table\" or \"vacuum\" (got \"{other}\")"
                    ),
                ))
            }
        })
    }

    /// `[integrator]`: tolerances and the largest step.
    fn integrator(&self, i: &RawIntegrator) -> Result<Settings, InputError> {
        let c = self;
        let mut settings = Settings::default();
        settings.tol = Tolerances {
            rel: c.opt(&i.rel_tol, settings.tol.rel, |x| {
                c.positive(x, "integrator.rel_tol")
            })?,
            abs: c.opt(&i.abs_tol, settings.tol.abs, |x| {
                c.positive(x, "integrator.abs_tol")
            })?,
        };
        if let Some(r) = &i.rel_tol {
            if settings.tol.rel >= 1.0 || settings.tol.rel < 1e-15 {
                return Err(c.err(
                    r.span().start,
                    format!(
                        "integrator.rel_tol must lie in [1e-15, 1) (got {})",
                        settings.tol.rel
                    ),
                ));
            }
        }
        settings.max_step_s = c.opt(&i.max_step_s, settings.max_step_s, |x| {
            c.positive(x, "integrator.max_step_s")
        })?;
        Ok(settings)
    }

    /// `end_t_s` (after the start, by at most the longest flight) and
    /// `max_flight_s`.
    fn flight_end(&self, raw: &RawScenario, t0_s: f64) -> Result<(Option<f64>, f64), InputError> {
        let c = self;
        let end_t_s = match &raw.end_t_s {
            None => None,
            Some(e) => {
                let x = c.finite(e, "end_t_s")?;
                if x <= t0_s || x - t0_s > crate::limits::MAX_FLIGHT_S {
                    return Err(c.err(
                        e.span().start,
                        format!(
                            "end_t_s must be after initial.t_s = {t0_s}, by at most {} s (got {x})",
                            crate::limits::MAX_FLIGHT_S
                        ),
                    ));
                }
                Some(x)
            }
        };
        let max_flight_s = c.opt(&raw.max_flight_s, DEFAULT_MAX_FLIGHT_S, |x| {
            let v = c.positive(x, "max_flight_s")?;
            crate::limits::in_range("max_flight_s", v, 0.0, crate::limits::MAX_FLIGHT_S, "s")
                .map_err(|m| c.err(x.span().start, m))
        })?;
        Ok((end_t_s, max_flight_s))
    }

    /// `[[segments]]`: the schedule, and where each switch time stands in the file.
    fn schedule(
        &self,
        raw: &Spanned<Vec<RawSegment>>,
        t0_s: f64,
        end_t_s: Option<f64>,
    ) -> Result<(Schedule, Vec<usize>), InputError> {
        let segs = raw.get_ref();
        if segs.is_empty() {
            return Err(self.err(
                raw.span().start,
                "segments: at least one [[segments]] table is needed".into(),
            ));
        }
        let mut segments = Vec::with_capacity(segs.len());
        let mut switch_times_s = Vec::new();
        let mut switch_offsets = Vec::new();
        let mut last = t0_s;
        for (i, s) in segs.iter().enumerate() {
            let aero = self.segment(s, i)?;
            if let Some((x, at)) = self.switch_time(s, i, t0_s, last, end_t_s)? {
                last = x;
                switch_times_s.push(x);
                switch_offsets.push(at);
            }
            segments.push(aero);
        }
        Ok((
            Schedule {
                segments,
                switch_times_s,
            },
            switch_offsets,
        ))
    }

    /// `segments[i].start_s`: none for the first segment (or the start time
    /// itself), after the previous switch and before the end for the others; the
    /// time and its offset in the file.
    fn switch_time(
        &self,
        s: &RawSegment,
        i: usize,
        t0_s: f64,
        last: f64,
        end_t_s: Option<f64>,
    ) -> Result<Option<(f64, usize)>, InputError> {
        let c = self;
        let key = |k: &str| format!("segments[{i}].{k}");
        match (&s.start_s, i) {
            (Some(st), 0) => {
                let x = c.finite(st, &key("start_s"))?;
                if x != t0_s {
                    return Err(c.err(
                        st.span().start,
                        format!("segments[0].start_s must equal initial.t_s = {t0_s} or be left out (got {x})"),
                    ));
                }
                Ok(None)
            }
            (None, 0) => Ok(None),
            (None, _) => Err(c.err(
                s.cl.span().start,
                format!("segments[{i}]: missing start_s (the switch time)"),
            )),
            (Some(st), _) => {
                let x = c.finite(st, &key("start_s"))?;
                if x <= last {
                    return Err(c.err(
                        st.span().start,
                        format!("{} = {x} must be after the previous switch or start ({last}): switch times out of order", key("start_s")),
                    ));
                }
                if let Some(end) = end_t_s {
                    if x >= end {
                        return Err(c.err(
                            st.span().start,
                            format!(
                                "{} = {x} is not before end_t_s = {end}: outside the flight",
                                key("start_s")
                            ),
                        ));
                    }
                }
                Ok(Some((x, st.span().start)))
            }
        }
    }

    /// `segments[i]`'s coefficients, bank and Mach factor tables.
    fn segment(&self, s: &RawSegment, i: usize) -> Result<Aero, InputError> {
        let c = self;
        let key = |k: &str| format!("segments[{i}].{k}");
        let cl = c.finite(&s.cl, &key("cl"))?;
        let cd = c.non_negative(&s.cd, &key("cd"))?;
        let (bank_rad, _) = c.angle(
            &s.bank_deg,
            &s.bank_rad,
            "bank",
            &format!("segments[{i}]"),
            s.cl.span().start,
            Some(0.0),
        )?;
        let mach = match (&s.cl_mach, &s.cd_mach) {
            (None, None) => None,
            (l, d) => Some(std::sync::Arc::new(MachFactors {
                cl: l
                    .as_ref()
                    .map(|t| c.mach_table(t, &key("cl_mach")))
                    .transpose()?,
                cd: d
                    .as_ref()
                    .map(|t| c.mach_table(t, &key("cd_mach")))
                    .transpose()?,
            })),
        };
        Ok(Aero {
            cl,
            cd,
            bank_rad,
            mach,
        })
    }
}

/// The dotted key (`table.key`) of the `key = value` line holding byte `offset`, for
/// messages from the TOML parser, which name the value but not where it belongs.
fn key_path_at(text: &str, offset: usize) -> Option<String> {
    let offset = offset.min(text.len());
    let line_start = text[..offset].rfind('\n').map_or(0, |i| i + 1);
    let line = text[line_start..].lines().next()?;
    let key = line.split_once('=')?.0.trim();
    if key.is_empty() || key.starts_with('#') || key.starts_with('[') {
        return None;
    }
    let table = text[..line_start].lines().rev().find_map(|l| {
        let l = l.trim();
        l.starts_with('[')
            .then(|| l.trim_matches(|c| c == '[' || c == ']').trim().to_string())
    });
    Some(match table {
        Some(t) => format!("{t}.{key}"),
        None => key.to_string(),
    })
}

impl Scenario {
    /// Reads and validates a scenario file.
    pub fn load(path: &Path) -> Result<Self, InputError> {
        let text = crate::io::text::read_utf8(path, "scenario")?;
        Self::parse(path, &text)
    }

    /// Parses and validates scenario text; `path` names it in errors. Each table
    /// is checked by its own [`Checker`] method, in the order of the file.
    pub fn parse(path: &Path, text: &str) -> Result<Self, InputError> {
        let raw: RawScenario = toml::from_str(text).map_err(|e| {
            let msg = e.message().trim().to_string();
            match e.span() {
                Some(span) => {
                    let msg = match key_path_at(text, span.start) {
                        Some(key) if !msg.contains(&key) => format!("{key}: {msg}"),
                        _ => msg,
                    };
                    InputError::at_offset(path, text, span.start, msg)
                }
                None => InputError::whole_file(path, msg),
            }
        })?;
        let c = Checker { path, text };
        let heading_rate = c.heading_rate(raw.heading_rate.as_ref())?;
        let (t0_s, initial) = c.initial(&raw.initial)?;
        let vehicle = c.vehicle(&raw.vehicle, raw.initial.v_km_s.span().start)?;
        let mut earth = match &raw.earth {
            Some(e) => c.earth(e)?,
            None => Earth::default(),
        };
        if let Some(a) = &raw.atmosphere {
            earth.atmosphere = c.atmosphere(a)?;
        }
        let settings = match &raw.integrator {
            Some(i) => c.integrator(i)?,
            None => Settings::default(),
        };
        let output_step_s = match raw.output.as_ref().and_then(|o| o.step_s.as_ref()) {
            Some(s) => c.positive(s, "output.step_s")?,
            None => 1.0,
        };
        let (end_t_s, max_flight_s) = c.flight_end(&raw, t0_s)?;
        let (schedule, switch_offsets) = c.schedule(&raw.segments, t0_s, end_t_s)?;
        let (roll_rate_rad_s, rolls) = c.rolls(&raw.vehicle, &schedule, &switch_offsets, t0_s)?;
        let name = raw.name.clone().unwrap_or_else(|| {
            path.file_stem()
                .map_or("scenario".into(), |s| s.to_string_lossy().into_owned())
        });
        Ok(Scenario {
            path: path.to_path_buf(),
            name,
            description: raw.description.clone().unwrap_or_default(),
            propagator: Propagator {
                earth,
                vehicle,
                heading_rate,
                settings,
            },
            t0_s,
            initial,
            schedule,
            end_t_s,
            max_flight_s,
            output_step_s,
            roll_rate_rad_s,
            rolls,
            switch_offsets,
            text: text.to_string(),
        })
    }

    /// Flies the scenario to the ground or its end. A switch time the flight never
    /// reached is an error naming its key: the scenario asked for something that
    /// did not happen.
    pub fn fly(&self) -> Result<Trajectory, crate::error::Error> {
        let end = self.end_t_s.unwrap_or(self.t0_s + self.max_flight_s);
        let traj = self.propagator.fly_with_rolls(
            self.t0_s,
            &self.initial,
            &self.schedule,
            &self.rolls,
            end,
            true,
        )?;
        let t_end = traj.t_end_s();
        for (i, (&ts, &at)) in self
            .schedule
            .switch_times_s
            .iter()
            .zip(&self.switch_offsets)
            .enumerate()
        {
            if ts >= t_end {
                return Err(InputError::at_offset(
                    &self.path,
                    &self.text,
                    at,
                    format!(
                        "segments[{}].start_s = {ts} is outside the flight, which ended at t = {t_end} s",
                        i + 1
                    ),
                )
                .into());
            }
        }
        Ok(traj)
    }
}
