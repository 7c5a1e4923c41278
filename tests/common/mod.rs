//! Helpers shared by the integration tests: the binary, the bundled scenarios,
//! synthetic tracks, the radar sites under the thesis's ground track, and the
//! recovery check of a fitted schedule against its truth.
#![allow(dead_code)]

pub mod cartesian;
pub mod fixture_text;

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

use reentry_fit::fit::FitResult;
use reentry_fit::geodesy::Site;
use reentry_fit::model::HeadingRate;
use reentry_fit::scenario::Scenario;
use reentry_fit::synth::{synthesize, SynthOptions};
use reentry_fit::track::Track;
use reentry_fit::trajectory::Trajectory;

/// The repository's root.
pub fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The `reentry-fit` binary.
pub fn bin() -> Command {
    Command::new(env!("CARGO_BIN_EXE_reentry-fit"))
}

/// Runs the binary with `args` in `dir`.
pub fn run_in(dir: &Path, args: &[&str]) -> Output {
    bin()
        .current_dir(dir)
        .args(args)
        .output()
        .expect("binary runs")
}

/// A JSON file, parsed.
pub fn json(path: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(path).unwrap()).unwrap()
}

/// A bundled scenario (`data/scenarios/NAME.toml`) as it is written.
pub fn scenario(name: &str) -> Scenario {
    Scenario::load(&root().join(format!("data/scenarios/{name}.toml"))).unwrap()
}

/// A bundled scenario with the correct heading-rate sign (the fit's default).
pub fn scenario_correct(name: &str) -> Scenario {
    let mut s = scenario(name);
    s.propagator.heading_rate = HeadingRate::Correct;
    s
}

/// A bundled scenario flown with the correct heading-rate sign.
pub fn flight(name: &str) -> Trajectory {
    scenario_correct(name).fly().unwrap()
}

/// Sampling every `dt_s` from the start to the end of a flight with `sigma_km` of
/// noise on north, east and up, seeded.
pub fn sampling(dt_s: f64, sigma_km: f64, seed: u64) -> SynthOptions {
    SynthOptions {
        dt_s,
        sigma_km,
        seed,
        t_start_s: None,
        t_end_s: None,
    }
}

/// A position track of `traj` (see [`sampling`]).
pub fn track(traj: &Trajectory, dt_s: f64, sigma_km: f64, seed: u64) -> Track {
    synthesize(traj, &sampling(dt_s, sigma_km, seed)).expect("synthesizes")
}

/// Nine sites under the thesis-marv ground track (as flown with the thesis's
/// heading sign), about 800 km apart: every second of the flight is seen above 1°.
pub fn marv_sites() -> Vec<Site> {
    [
        (28.0, -134.0),
        (33.0, -127.0),
        (38.0, -120.0),
        (44.0, -112.0),
        (50.0, -104.0),
        (56.0, -97.0),
        (62.0, -91.0),
        (67.0, -86.0),
        (70.5, -84.0),
    ]
    .iter()
    .map(|&(lat, lon): &(f64, f64)| Site::wgs84(lat.to_radians(), lon.to_radians(), 0.0))
    .collect()
}

/// How a fit missed its truth: empty when it converged, found as many switches as
/// `truth` flew inside the fitted span, each within `slack_s` (plus `sigmas` of its
/// own reported sigma), and every segment's L/D within `rel` (relative).
pub fn recovery_misses(
    r: &FitResult,
    truth: &Trajectory,
    slack_s: f64,
    sigmas: f64,
    rel: f64,
) -> Vec<String> {
    let mut misses = Vec::new();
    if !r.converged() {
        misses.push(format!("did not converge: {}", r.convergence.termination));
    }
    let (t0, t1) = (r.params.t0_s, r.run.t_end());
    let sch = &truth.schedule;
    let first = sch.segment_index(t0);
    let last = sch.segment_index(t1);
    let true_switches = &sch.switch_times_s[first..last];
    let p = &r.params;
    if p.switches_s().len() != true_switches.len() {
        misses.push(format!(
            "switches {:?}, true {true_switches:?}",
            p.switches_s()
        ));
        return misses;
    }
    for (k, (&t, &t_true)) in p.switches_s().iter().zip(true_switches).enumerate() {
        let allowed = slack_s + sigmas * r.sigma_of(p.col_switch(k));
        if (t - t_true).abs() > allowed {
            misses.push(format!(
                "switch {k} at {t}, true {t_true} (allowed ± {allowed})"
            ));
        }
    }
    for (j, a) in sch.segments[first..=last].iter().enumerate() {
        // The L/D the segment flew (its own without a Mach correction).
        let ld = reentry_fit::fit::aero::flown_lift_to_drag(r, j).0;
        if (ld / a.lift_to_drag() - 1.0).abs() > rel {
            misses.push(format!("segment {j}: L/D {ld}, true {}", a.lift_to_drag()));
        }
    }
    misses
}

/// The fitted factor rho/rho_model against the truth's `real_density` (kg/m³ at an
/// air altitude in km) over the altitudes the data constrain (more than 20 of the
/// report's 2-km grid): within 3 sigma at each. Returns the largest |z|.
pub fn assert_air_factor(r: &FitResult, real_density: impl Fn(f64) -> f64, what: &str) -> f64 {
    let air = reentry_fit::fit::air::AtmosphereReport::of(r);
    let model = &r.propagator.earth.atmosphere;
    let constrained: Vec<_> = air.profile.iter().filter(|f| f.constrained).collect();
    assert!(
        constrained.len() > 20,
        "{what}: {} constrained",
        constrained.len()
    );
    let mut worst: f64 = 0.0;
    for f in constrained {
        let true_ln = (real_density(f.alt_km) / model.density_kg_m3(f.alt_km)).ln();
        let z = (f.factor.ln() - true_ln) / f.sigma_ln;
        worst = worst.max(z.abs());
        assert!(
            z.abs() < 3.0,
            "{what}: at {} km fitted {:.3} ± {:.3} (ln), true ln {:.3}",
            f.alt_km,
            f.factor.ln(),
            f.sigma_ln,
            true_ln
        );
    }
    worst
}

/// The maneuvers' times (s) of a report's JSON.
pub fn maneuver_times(r: &serde_json::Value) -> Vec<f64> {
    r["maneuvers"]
        .as_array()
        .unwrap()
        .iter()
        .map(|m| m["t_s"].as_f64().unwrap())
        .collect()
}
