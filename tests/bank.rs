//! Bank (issue 23, first part: the truth the fit will be held to). The lift vector's
//! direction flown two ways that share no code: the simulator's nine states with a
//! bank per segment, and the inertial Cartesian point mass of `common::cartesian`,
//! whose lift direction is built from the geometry (cos σ · û⊥ + sin σ · v̂ × û⊥).
//! They agree to metres at constant bank, across a bank step and across a roll
//! reversal; a positive bank turns the vehicle right (the heading, clockwise from
//! north, grows); and a roll that takes time is best matched by a step at the roll's
//! midpoint (what a step model's switch time means for a finite roll), though a
//! reversal's lift passing through the vertical leaves a signature no step flies.
mod common;

use common::cartesian::CartesianVehicle;
use reentry_fit::model::aero::Aero;
use reentry_fit::model::state::idx;
use reentry_fit::trajectory::Trajectory;

/// `(start_s, bank_deg)` per segment, the first at 0.
type Banks = [(f64, f64)];

/// The thesis-constant vehicle (CL 0.8, CD 1.3) flown by the simulator with `banks`.
fn simulated(banks: &Banks) -> Trajectory {
    let mut s = common::scenario_correct("thesis-constant");
    let base = s.schedule.segments[0].clone();
    s.schedule.segments = banks
        .iter()
        .map(|&(_, b)| Aero {
            bank_rad: b.to_radians(),
            ..base.clone()
        })
        .collect();
    s.schedule.switch_times_s = banks[1..].iter().map(|&(t, _)| t).collect();
    s.fly().unwrap()
}

/// The same vehicle flown by the Cartesian truth (RK4 at 0.05 s), sampled at 1 Hz.
fn cartesian(banks: &Banks, roll_rate_deg_s: Option<f64>) -> Vec<[f64; 4]> {
    let mut v = CartesianVehicle::thesis_constant();
    v.bank_deg = banks[0].1;
    v.bank_steps = banks[1..].to_vec();
    v.roll_rate_deg_s = roll_rate_deg_s;
    v.fly(122.0, 7.6, -0.01, 57.0, 25.0, -140.0, 0.05, 1.0, 1e9)
}

/// The largest distance (km) between two position histories `(t, lat, lon, alt)`
/// at their common times up to `t_max_s`.
fn worst_km(a: &[[f64; 4]], b: &[[f64; 4]], t_max_s: f64) -> f64 {
    a.iter()
        .zip(b)
        .filter(|(p, _)| p[0] <= t_max_s)
        .map(|(p, q)| {
            assert_eq!(p[0], q[0]);
            let r = 6378.0 + p[3];
            ((p[1] - q[1]) * r)
                .hypot((p[2] - q[2]) * r * p[1].cos())
                .hypot(p[3] - q[3])
        })
        .fold(0.0, f64::max)
}

/// The simulator's flight at the truth's sample times.
fn sampled(traj: &Trajectory, at: &[[f64; 4]]) -> Vec<[f64; 4]> {
    at.iter()
        .filter(|p| p[0] <= traj.t_end_s())
        .map(|p| {
            let y = traj.state_at(p[0]);
            [p[0], y[idx::LAT], y[idx::LON], y[idx::H]]
        })
        .collect()
}

const CASES: [(&str, &Banks); 4] = [
    ("constant bank 15 deg", &[(0.0, 15.0)]),
    ("bank 0 -> 30 deg at 600 s", &[(0.0, 0.0), (600.0, 30.0)]),
    (
        "+30 -> -30 deg (reversal) at 900 s",
        &[(0.0, 0.0), (500.0, 30.0), (900.0, -30.0)],
    ),
    (
        "glide-like: 60 deg with reversals",
        &[(0.0, 60.0), (400.0, -60.0), (800.0, 60.0)],
    ),
];

#[test]
fn the_cartesian_truth_with_bank_agrees_with_the_simulator() {
    for (name, banks) in CASES {
        let truth = cartesian(banks, None);
        let traj = simulated(banks);
        let sim = sampled(&traj, &truth);
        assert!(sim.len() > 900, "{name}: {} samples", sim.len());
        let d = worst_km(&truth, &sim, traj.t_end_s());
        assert!(d < 0.005, "{name}: the formulations differ by {d} km");
    }
}

#[test]
fn a_positive_bank_turns_the_vehicle_right() {
    let level = simulated(&[(0.0, 0.0)]);
    let right = simulated(&[(0.0, 15.0)]);
    let left = simulated(&[(0.0, -15.0)]);
    for t in [300.0, 600.0, 1000.0] {
        let psi = |tr: &Trajectory| tr.state_at(t)[idx::PSI];
        assert!(
            psi(&right) > psi(&level) + 1e-3 && psi(&left) < psi(&level) - 1e-3,
            "t {t}: psi {} (+15 deg), {} (0), {} (-15 deg)",
            psi(&right),
            psi(&level),
            psi(&left)
        );
    }
    // And the truth agrees: flying north-east, right is south-east of the level
    // flight's ground track (the bank-15 flight ends south of it).
    let level = cartesian(&[(0.0, 0.0)], None);
    let right = cartesian(&[(0.0, 15.0)], None);
    let i = level.len().min(right.len()) - 1;
    assert!(
        right[i][1] < level[i][1],
        "{:?} vs {:?}",
        right[i],
        level[i]
    );
}

/// The bank steps of `banks` (all but the first segment's start) moved by `dt_s`.
fn shifted(banks: &Banks, dt_s: f64) -> Vec<(f64, f64)> {
    let mut out = banks.to_vec();
    for b in &mut out[1..] {
        b.0 += dt_s;
    }
    out
}

/// What a step model's switch time means for a roll that takes time. A roll at
/// 10 deg/s (6 s for a reversal from +30 to -30 deg, 3 s from 0 to 30) is best
/// matched by a step within 0.3 s of the roll's midpoint; a roll converges on the
/// step as it gets fast, and its distance from the step grows with its duration
/// (first order: doubling the duration doubles it). What a step cannot fly is the
/// lift's path through the vertical during a reversal: a 10 deg/s reversal ends
/// more than 0.1 km from any step of the same banks (0.24 km measured), a
/// signature the fit of issue 23 must absorb or model, against tracks with
/// 0.05-km noise.
#[test]
fn a_finite_roll_is_best_matched_by_a_step_at_its_midpoint() {
    let reversal: &Banks = &[(0.0, 30.0), (900.0, -30.0)];
    let roll: &Banks = &[(0.0, 0.0), (900.0, 30.0)];
    for (name, banks) in [("reversal", reversal), ("roll 0 -> 30 deg", roll)] {
        let step = cartesian(banks, None);
        let at = |rate: f64| worst_km(&step, &cartesian(banks, Some(rate)), 1e9);
        let (slow, medium, fast) = (at(5.0), at(10.0), at(1000.0));
        assert!(
            fast < 0.005,
            "{name}: a 1000 deg/s roll is {fast} km from the step"
        );
        let ratio = slow / medium;
        assert!(
            (1.8..2.2).contains(&ratio),
            "{name}: 5 and 10 deg/s rolls are {slow} and {medium} km from the step"
        );
        let rolled = cartesian(banks, Some(10.0));
        let (best_dt, best_km) = (-20..=20)
            .map(|k| {
                let dt = 0.1 * k as f64;
                (
                    dt,
                    worst_km(&cartesian(&shifted(banks, dt), None), &rolled, 1e9),
                )
            })
            .min_by(|a, b| a.1.total_cmp(&b.1))
            .unwrap();
        assert!(
            best_dt.abs() <= 0.3,
            "{name}: the best step is {best_dt} s from the roll's midpoint ({best_km} km)"
        );
        if name == "reversal" {
            assert!(
                best_km > 0.1,
                "the reversal's best step is {best_km} km off"
            );
        }
    }
}

/// The bundled banked scenarios (a glide with reversals, a Shuttle-like entry) fly
/// as the Cartesian truth flies their vehicles, and as long as their comments say.
#[test]
fn the_bank_scenarios_fly_as_the_cartesian_truth_does() {
    for (name, flight_s) in [("glide-reversals", 3381.48), ("shuttle-like", 905.72)] {
        let s = common::scenario(name);
        let traj = s.fly().unwrap();
        assert!(
            (traj.t_end_s() - flight_s).abs() < 0.01,
            "{name}: lands at {} s",
            traj.t_end_s()
        );
        let seg = &s.schedule.segments;
        let mut v = CartesianVehicle::thesis_constant();
        v.mass_per_area_kg_m2 = s.propagator.vehicle.mass_per_area_kg_m2;
        v.cl = seg[0].cl;
        v.cd = seg[0].cd;
        assert!(seg.iter().all(|a| a.cl == v.cl && a.cd == v.cd));
        v.bank_deg = seg[0].bank_rad.to_degrees();
        v.bank_steps = s
            .schedule
            .switch_times_s
            .iter()
            .zip(&seg[1..])
            .map(|(&t, a)| (t, a.bank_rad.to_degrees()))
            .collect();
        let y0 = &s.initial;
        let truth = v.fly(
            y0[idx::H],
            y0[idx::V],
            y0[idx::GAMMA],
            y0[idx::PSI].to_degrees(),
            y0[idx::LAT].to_degrees(),
            y0[idx::LON].to_degrees(),
            0.05,
            1.0,
            1e9,
        );
        let sim = sampled(&traj, &truth);
        let d = worst_km(&truth, &sim, traj.t_end_s());
        assert!(d < 0.01, "{name}: the formulations differ by {d} km");
    }
}

/// The thesis-constant vehicle with `banks` (the first at 0) and, if given, a roll
/// rate, as scenario text.
fn banked_scenario(banks: &Banks, roll_rate_deg_s: Option<f64>) -> String {
    let mut s = String::from(
        "name = \"banked\"\n[initial]\nalt_km = 122.0\nv_km_s = 7.6\ngamma_rad = -0.01\npsi_deg = 57.0\nlat_deg = 25.0\nlon_deg = -140.0\n[vehicle]\nmass_kg = 4536.0\narea_m2 = 18.73\n",
    );
    if let Some(r) = roll_rate_deg_s {
        s += &format!("roll_rate_deg_s = {r}\n");
    }
    for (i, &(t, b)) in banks.iter().enumerate() {
        s += "[[segments]]\n";
        if i > 0 {
            s += &format!("start_s = {t}\n");
        }
        s += &format!("cl = 0.8\ncd = 1.3\nbank_deg = {b}\n");
    }
    s
}

/// A scenario's `vehicle.roll_rate_deg_s` flies each bank change as a roll centred
/// on its switch time, as the Cartesian truth flies it (within 5 m); without it, the
/// steps; rolls that overlap or start before the flight are refused, located.
#[test]
fn a_scenario_flies_rolls_at_its_roll_rate() {
    use reentry_fit::scenario::Scenario;
    let banks: &Banks = &[(0.0, 0.0), (500.0, 30.0), (900.0, -30.0)];
    for rate in [None, Some(5.0), Some(10.0)] {
        let text = banked_scenario(banks, rate);
        let s = Scenario::parse(std::path::Path::new("banked.toml"), &text).unwrap();
        assert_eq!(s.rolls.len(), if rate.is_some() { 2 } else { 0 });
        let traj = s.fly().unwrap();
        let truth = cartesian(banks, rate);
        let d = worst_km(&truth, &sampled(&traj, &truth), traj.t_end_s());
        assert!(d < 0.005, "roll rate {rate:?}: {d} km from the truth");
        // The trajectory's bank column (`bank_deg`) is the bank flown: at 10°/s
        // the first roll runs from 498.5 to 501.5 s and the reversal from 897 to
        // 903 s (at 5°/s, 497–503 and 894–906 s), linear in time.
        let bank_at = |t_s: f64| {
            let s = traj.sample(0.5).into_iter().find(|s| s.t_s == t_s).unwrap();
            reentry_fit::io::trajectory_csv::row(&traj, &s)[16]
        };
        let expect: [(f64, f64); 4] = match rate {
            Some(r) if r == 10.0 => [(500.0, 15.0), (896.0, 30.0), (898.5, 15.0), (903.0, -30.0)],
            _ if rate.is_some() => [(500.0, 15.0), (894.0, 30.0), (897.0, 15.0), (906.0, -30.0)],
            _ => [(499.5, 0.0), (500.0, 30.0), (899.5, 30.0), (900.0, -30.0)],
        };
        for (t, b) in expect {
            assert!(
                (bank_at(t) - b).abs() < 1e-9,
                "rate {rate:?}, t {t}: {}",
                bank_at(t)
            );
        }
    }
    let refused = |banks: &Banks, rate: f64| {
        let text = banked_scenario(banks, Some(rate));
        Scenario::parse(std::path::Path::new("banked.toml"), &text)
            .unwrap_err()
            .to_string()
    };
    // At 0.1 deg/s the first roll takes 300 s (350 to 650 s) and the reversal 600
    // s (600 to 1200 s): it starts before the first ends.
    let e = refused(banks, 0.1);
    assert!(
        e.starts_with("banked.toml:")
            && e.contains("segments[2].start_s")
            && e.contains("starts before the previous roll ends"),
        "{e}"
    );
    let e = refused(&[(0.0, 0.0), (1.0, 30.0)], 10.0);
    assert!(e.contains("starts before the flight does"), "{e}");
    let e = refused(banks, 0.0);
    assert!(e.contains("roll_rate_deg_s"), "{e}");
}
