//! Physical invariants, convergence and exactness of the simulator (issue 2).

use std::path::{Path, PathBuf};

use reentry_fit::model::state::idx;
use reentry_fit::scenario::Scenario;
use reentry_fit::trajectory::{EndReason, Trajectory};

fn scenario_path(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join(format!("data/scenarios/{name}.toml"))
}

/// A bundled scenario with textual edits applied (each `(from, to)` must match).
fn edited(name: &str, edits: &[(&str, &str)]) -> Scenario {
    let path = scenario_path(name);
    let mut text = std::fs::read_to_string(&path).unwrap();
    for (from, to) in edits {
        assert!(text.contains(from), "edit target {from:?} not in {name}");
        text = text.replacen(from, to, 1);
    }
    Scenario::parse(&path, &text).unwrap_or_else(|e| panic!("{e}"))
}

fn unit_vector(lat: f64, lon: f64) -> [f64; 3] {
    [lat.cos() * lon.cos(), lat.cos() * lon.sin(), lat.sin()]
}

fn cross(a: [f64; 3], b: [f64; 3]) -> [f64; 3] {
    [
        a[1] * b[2] - a[2] * b[1],
        a[2] * b[0] - a[0] * b[2],
        a[0] * b[1] - a[1] * b[0],
    ]
}

fn dot(a: [f64; 3], b: [f64; 3]) -> f64 {
    a[0] * b[0] + a[1] * b[1] + a[2] * b[2]
}

/// Largest angle (rad) between the ground track and the great circle through the
/// start point along the start heading.
fn cross_track_rad(traj: &Trajectory) -> f64 {
    let y0 = traj.state_at(traj.t_start_s());
    let (lat, lon, psi) = (y0[idx::LAT], y0[idx::LON], y0[idx::PSI]);
    let r = unit_vector(lat, lon);
    let north = [-lat.sin() * lon.cos(), -lat.sin() * lon.sin(), lat.cos()];
    let east = [-lon.sin(), lon.cos(), 0.0];
    let dir: [f64; 3] = std::array::from_fn(|i| psi.cos() * north[i] + psi.sin() * east[i]);
    let pole = cross(r, dir);
    traj.sample(1.0)
        .iter()
        .map(|s| {
            dot(pole, unit_vector(s.state[idx::LAT], s.state[idx::LON]))
                .asin()
                .abs()
        })
        .fold(0.0, f64::max)
}

#[test]
fn ground_track_is_great_circle_with_correct_sign() {
    // thesis-marv flies the correct sign: lift in the vertical plane only.
    let correct = Scenario::load(&scenario_path("thesis-marv")).unwrap();
    let traj = correct.fly().unwrap();
    let dev = cross_track_rad(&traj);
    eprintln!("cross-track deviation {dev:e} rad");
    assert!(dev < 1e-9, "cross-track deviation {dev:e} rad");
    // The thesis's sign bends the track away from the great circle (a test that can
    // fail: the same measure is large there).
    let thesis = Scenario::load(&scenario_path("thesis-marv-as-published"))
        .unwrap()
        .fly()
        .unwrap();
    assert!(cross_track_rad(&thesis) > 1e-2);
}

#[test]
fn vacuum_inverse_square_conserves_energy_and_angular_momentum() {
    // Above circular speed at perigee: an ellipse that stays clear of the ground.
    let s = edited(
        "thesis-constant",
        &[
            ("heading_rate = \"correct\"", ""),
            ("v_km_s = 7.6", "v_km_s = 7.9"),
            ("gamma_rad = -0.01", "gamma_rad = 0.0"),
            ("gravity = \"constant\"", "gravity = \"inverse-square\""),
            ("g_km_s2 = 9.81e-3", ""),
            ("model = \"exponential\"", "model = \"vacuum\""),
            ("rho_sea_level_kg_m3 = 1.752", ""),
            ("scale_height_km = 6.7", ""),
            ("# Optional: end_t_s = 1000.0", "end_t_s = 3000.0"),
        ],
    );
    let traj = s.fly().unwrap();
    assert_eq!(traj.end, EndReason::EndTime);
    assert_eq!(traj.t_end_s(), 3000.0);
    let mu = reentry_fit::model::constants::MU_EARTH_KM3_S2;
    let re = 6378.0;
    let invariants = |y: &[f64; 9]| {
        let r = re + y[idx::H];
        (
            0.5 * y[idx::V].powi(2) - mu / r,
            r * y[idx::V] * y[idx::GAMMA].cos(),
        )
    };
    let (e0, h0) = invariants(&traj.state_at(0.0));
    let (mut de, mut dh) = (0.0_f64, 0.0_f64);
    for s in traj.sample(1.0) {
        let (e, h) = invariants(&s.state);
        de = de.max(((e - e0) / e0).abs());
        dh = dh.max(((h - h0) / h0).abs());
    }
    eprintln!("energy drift {de:e}, angular momentum drift {dh:e}");
    assert!(de < 1e-8, "energy drift {de:e}");
    assert!(dh < 1e-8, "angular momentum drift {dh:e}");
    // It really orbited: the altitude changed by tens of km.
    let alt_span = traj
        .sample(1.0)
        .iter()
        .map(|s| s.state[idx::H])
        .fold(0.0_f64, f64::max);
    assert!(alt_span > 150.0, "apogee {alt_span} km");
}

/// Over a rotating Earth with no air, the inertial motion is a Kepler orbit: the
/// inertial energy |v_I|²/2 − mu/r and the inertial angular-momentum vector, built
/// from the Earth-relative state as v_I = v_rel + omega × r and rotated to the inertial
/// frame by omega t, are conserved. This holds the Coriolis and transport terms of
/// Vinh's full equations to their signs and factors.
#[test]
fn rotating_vacuum_conserves_inertial_energy_and_angular_momentum() {
    let s = edited(
        "thesis-constant",
        &[
            ("heading_rate = \"correct\"", ""),
            ("v_km_s = 7.6", "v_km_s = 7.5"),
            ("gamma_rad = -0.01", "gamma_rad = 0.0"),
            ("gravity = \"constant\"", "gravity = \"inverse-square\""),
            ("rotating = false", "rotating = true"),
            ("g_km_s2 = 9.81e-3", ""),
            ("model = \"exponential\"", "model = \"vacuum\""),
            ("rho_sea_level_kg_m3 = 1.752", ""),
            ("scale_height_km = 6.7", ""),
            ("# Optional: end_t_s = 1000.0", "end_t_s = 3000.0"),
        ],
    );
    assert_eq!(
        s.propagator.earth.rotation_rad_s,
        reentry_fit::model::constants::EARTH_ROTATION_RAD_S
    );
    let traj = s.fly().unwrap();
    assert_eq!(traj.end, EndReason::EndTime);
    let mu = reentry_fit::model::constants::MU_EARTH_KM3_S2;
    let w = reentry_fit::model::constants::EARTH_ROTATION_RAD_S;
    let re = 6378.0;
    let inertial = |t: f64, y: &[f64; 9]| {
        let r = re + y[idx::H];
        let (lat, lon) = (y[idx::LAT], y[idx::LON]);
        let (v, g, p) = (y[idx::V], y[idx::GAMMA], y[idx::PSI]);
        let up = unit_vector(lat, lon);
        let east = [-lon.sin(), lon.cos(), 0.0];
        let north = cross(up, east);
        let (ve, vn, vu) = (v * g.cos() * p.sin(), v * g.cos() * p.cos(), v * g.sin());
        let pos = up.map(|c| c * r);
        let mut vel = [0.0; 3];
        for k in 0..3 {
            vel[k] = ve * east[k] + vn * north[k] + vu * up[k];
        }
        // v_I = v_rel + omega × r, omega along +z.
        vel[0] -= w * pos[1];
        vel[1] += w * pos[0];
        let energy = 0.5 * dot(vel, vel) - mu / r;
        let h = cross(pos, vel);
        // Earth-fixed → inertial: rotate by +omega t about z.
        let (sa, ca) = (w * t).sin_cos();
        (energy, [ca * h[0] - sa * h[1], sa * h[0] + ca * h[1], h[2]])
    };
    let (e0, h0) = inertial(0.0, &traj.state_at(0.0));
    let h0_norm = dot(h0, h0).sqrt();
    let (mut de, mut dh) = (0.0_f64, 0.0_f64);
    let mut lon_span = 0.0_f64;
    for smp in traj.sample(1.0) {
        let (e, h) = inertial(smp.t_s, &smp.state);
        de = de.max(((e - e0) / e0).abs());
        let diff = [h[0] - h0[0], h[1] - h0[1], h[2] - h0[2]];
        dh = dh.max(dot(diff, diff).sqrt() / h0_norm);
        lon_span = lon_span.max((smp.state[idx::LON] - traj.state_at(0.0)[idx::LON]).abs());
    }
    eprintln!("rotating: inertial energy drift {de:e}, angular momentum drift {dh:e}");
    // The numbers of docs/measurements.md: 3.8e-10 and 4.6e-9.
    assert!(de < 1e-9, "inertial energy drift {de:e}");
    assert!(dh < 1e-8, "inertial angular momentum drift {dh:e}");
    // In the Earth-fixed frame the Jacobi integral v²/2 − mu/r − omega² (r cos lat)²/2
    // is conserved, while the Earth-relative energy v²/2 − mu/r (the invariant of the
    // non-rotating model) is not.
    let rel = |y: &[f64; 9]| 0.5 * y[idx::V].powi(2) - mu / (re + y[idx::H]);
    let jacobi = |y: &[f64; 9]| rel(y) - 0.5 * (w * (re + y[idx::H]) * y[idx::LAT].cos()).powi(2);
    let y0 = traj.state_at(0.0);
    let (mut rel_change, mut jacobi_drift) = (0.0_f64, 0.0_f64);
    for smp in traj.sample(1.0) {
        rel_change = rel_change.max(((rel(&smp.state) - rel(&y0)) / rel(&y0)).abs());
        jacobi_drift = jacobi_drift.max(((jacobi(&smp.state) - jacobi(&y0)) / jacobi(&y0)).abs());
    }
    eprintln!("Jacobi integral drift {jacobi_drift:e}, relative energy change {rel_change:e}");
    // The numbers of docs/measurements.md: 2.6e-11 and 7.4e-4.
    assert!(
        jacobi_drift < 1e-10,
        "Jacobi integral drift {jacobi_drift:e}"
    );
    assert!(
        (5e-4..1e-3).contains(&rel_change),
        "relative energy changed by {rel_change:e}"
    );
    assert!(
        lon_span > 0.5,
        "the flight went {lon_span} rad in longitude"
    );
}

/// Largest altitude difference (km) between two flights on the 1-s grid they share.
fn max_alt_diff_km(a: &Trajectory, b: &Trajectory) -> f64 {
    let t_end = a.t_end_s().min(b.t_end_s());
    a.output_times(1.0)
        .into_iter()
        .filter(|&t| t <= t_end)
        .map(|t| (a.state_at(t)[idx::H] - b.state_at(t)[idx::H]).abs())
        .fold(0.0, f64::max)
}

#[test]
fn self_convergence_of_thesis_marv() {
    let at_tol = |rel: &str, abs: &str| {
        let text = format!("[integrator]\nrel_tol = {rel}\nabs_tol = {abs}\n");
        edited(
            "thesis-marv",
            &[("[vehicle]", &format!("{text}\n[vehicle]"))],
        )
        .fly()
        .unwrap()
    };
    let reference = at_tol("1e-12", "1e-12");
    let default = Scenario::load(&scenario_path("thesis-marv"))
        .unwrap()
        .fly()
        .unwrap();
    let err_default = max_alt_diff_km(&default, &reference);
    eprintln!("default-tolerance altitude error {err_default:e} km");
    assert!(
        err_default < 1e-3,
        "default-tolerance altitude error {err_default} km"
    );
    let mut last = f64::INFINITY;
    for (rel, abs) in [
        ("1e-6", "1e-9"),
        ("1e-7", "1e-10"),
        ("1e-8", "1e-11"),
        ("1e-9", "1e-12"),
        ("1e-10", "1e-13"),
    ] {
        let err = max_alt_diff_km(&at_tol(rel, abs), &reference);
        eprintln!("rel_tol {rel}: max altitude error {err:e} km");
        assert!(
            err < last,
            "rel_tol {rel}: error {err} km did not shrink (was {last})"
        );
        last = err;
    }
    assert!(last < 1e-5, "tightest error {last} km");
}

#[test]
fn switch_is_a_restart_equal_to_a_spliced_run() {
    let full = edited(
        "thesis-marv",
        &[("[initial]", "end_t_s = 1400.0\n\n[initial]")],
    )
    .fly()
    .unwrap();
    // First piece: segment 1 only, to 400 s.
    let first = Scenario::parse(
        &scenario_path("first-piece"),
        std::fs::read_to_string(scenario_path("thesis-marv"))
            .unwrap()
            .replacen("[initial]", "end_t_s = 400.0\n\n[initial]", 1)
            .split("# segment 2")
            .next()
            .unwrap(),
    )
    .unwrap()
    .fly()
    .unwrap();
    let y400 = first.state_at(400.0);
    // Second piece: from the state at 400 s, the remaining segments.
    let mut second = edited(
        "thesis-marv",
        &[("[initial]", "end_t_s = 1400.0\n\n[initial]")],
    );
    second.t0_s = 400.0;
    second.initial = y400;
    let second = second.fly().unwrap();
    let a = full.state_at(1400.0);
    let b = second.state_at(1400.0);
    for i in 0..9 {
        let rel = (a[i] - b[i]).abs() / a[i].abs().max(1e-300);
        assert!(
            rel < 1e-10,
            "component {i}: {} vs {} (rel {rel:e})",
            a[i],
            b[i]
        );
    }
    assert_eq!(full.t_end_s(), 1400.0);
}

#[test]
fn ground_event_is_exact_and_thesis_constant_lands_at_1412_26() {
    for name in ["thesis-constant", "thesis-marv", "thesis-validation"] {
        let traj = Scenario::load(&scenario_path(name)).unwrap().fly().unwrap();
        assert_eq!(traj.end, EndReason::Ground, "{name}");
        let h = traj.state_at(traj.t_end_s())[idx::H];
        assert!(h.abs() < 1e-9, "{name}: h = {h:e} km at the ground time");
        // Just before, the vehicle is above ground.
        assert!(traj.state_at(traj.t_end_s() - 1e-3)[idx::H] > 0.0);
    }
    let traj = Scenario::load(&scenario_path("thesis-constant"))
        .unwrap()
        .fly()
        .unwrap();
    // The number of docs/measurements.md: 1412.2600 s (scipy's RK45 gives the same).
    assert!(
        (traj.t_end_s() - 1412.26).abs() < 5e-5,
        "thesis-constant lands at {} s",
        traj.t_end_s()
    );
    assert_eq!(
        traj.stats.rhs_evaluations, 1579,
        "the evaluation count of docs/measurements.md"
    );
}

#[test]
fn heading_sign_leaves_v_gamma_h_unchanged() {
    let thesis = Scenario::load(&scenario_path("thesis-constant-as-published"))
        .unwrap()
        .fly()
        .unwrap();
    let correct = Scenario::load(&scenario_path("thesis-constant"))
        .unwrap()
        .fly()
        .unwrap();
    // The equations for v, gamma, h do not involve psi; the numerical solutions differ
    // only through the step sequence (psi, lat, lon enter the error control).
    assert!((thesis.t_end_s() - correct.t_end_s()).abs() < 1e-4);
    for t in [100.0, 700.0, 1400.0] {
        let (a, b) = (thesis.state_at(t), correct.state_at(t));
        for i in [idx::V, idx::GAMMA, idx::H] {
            assert!(
                (a[i] - b[i]).abs() <= 1e-6 * a[i].abs(),
                "component {i} at {t} s"
            );
        }
        if t > 100.0 {
            assert!(
                (a[idx::PSI] - b[idx::PSI]).abs() > 1e-3,
                "the sign does change psi"
            );
        }
    }
}

/// thesis-validation over a rotating and a non-rotating Earth, from the same
/// Earth-relative start: docs/measurements.md reports the difference (the thesis attributed
/// its gap to the FORTRAN program to Earth rotation). A 24-s, 18-km/s plunge moves
/// by the Coriolis acceleration 2 omega v ~ 2.7 m/s² over t²/2: several hundred
/// metres, not kilometres per second of flight and not zero.
#[test]
fn validation_scenario_with_and_without_rotation() {
    let still = edited("thesis-validation", &[]).fly().unwrap();
    let mut text = std::fs::read_to_string(scenario_path("thesis-validation")).unwrap();
    text += "\n[earth]\nrotating = true\n";
    let turning = Scenario::parse(&scenario_path("thesis-validation"), &text)
        .unwrap()
        .fly()
        .unwrap();
    let (a, b) = (
        still.state_at(still.t_end_s()),
        turning.state_at(turning.t_end_s()),
    );
    let re = 6378.0;
    let north_km = (b[idx::LAT] - a[idx::LAT]) * re;
    let east_km = (b[idx::LON] - a[idx::LON]) * re * a[idx::LAT].cos();
    let shift_km = north_km.hypot(east_km);
    let dt_s = turning.t_end_s() - still.t_end_s();
    eprintln!(
        "thesis-validation, rotating minus non-rotating: flight time {dt_s:+.4} s, impact {north_km:+.3} km north {east_km:+.3} km east ({shift_km:.3} km), speed at impact {:+.4} km/s",
        b[idx::V] - a[idx::V]
    );
    // The numbers of docs/measurements.md: 0.0139 s later, 0.675 km away (0.106 km south,
    // 0.667 km east), 6.3 m/s slower.
    assert!(
        (0.0135..0.0145).contains(&dt_s),
        "flight time changed by {dt_s} s"
    );
    assert!(
        (0.670..0.680).contains(&shift_km),
        "impact shift {shift_km} km"
    );
    assert!((-0.110..-0.100).contains(&north_km), "north {north_km} km");
    assert!((0.662..0.672).contains(&east_km), "east {east_km} km");
    let dv_m_s = 1e3 * (b[idx::V] - a[idx::V]);
    assert!((-6.5..-6.1).contains(&dv_m_s), "speed change {dv_m_s} m/s");
}
