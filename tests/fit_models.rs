//! The fit's model options (issue 6): a track flown over a rotating Earth with
//! inverse-square gravity is fitted with the same model and with the thesis's.

mod common;

use std::path::Path;

use reentry_fit::fit::{fit, BankFit, DensityCorrectionOptions, FitOptions, FitResult};
use reentry_fit::model::{constants, Aero, Earth, Gravity};
use reentry_fit::scenario::Scenario;
use reentry_fit::synth::synthesize;
use reentry_fit::trajectory::Trajectory;

/// thesis-marv with the correct heading sign, entering at 7.3 km/s and −0.02 rad
/// (at the thesis's 7.6 km/s and −0.01 rad a lifting vehicle over a rotating Earth
/// with mu/r² gravity skips back out and orbits), and an `[earth]` table of
/// `earth_lines`.
fn marv_with(earth_lines: &str) -> Scenario {
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/scenarios/thesis-marv.toml");
    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replacen("heading_rate = \"thesis\"", "", 1)
        .replacen("v_km_s = 7.6", "v_km_s = 7.3", 1)
        .replacen("gamma_rad = -0.01", "gamma_rad = -0.02", 1)
        + "\n[earth]\n"
        + earth_lines
        + "\n";
    Scenario::parse(&path, &text).unwrap_or_else(|e| panic!("{e}"))
}

fn real_earth() -> Earth {
    Earth {
        gravity: Gravity::InverseSquare {
            mu_km3_s2: constants::MU_EARTH_KM3_S2,
        },
        rotation_rad_s: constants::EARTH_ROTATION_RAD_S,
        ..Earth::default()
    }
}

#[test]
fn rotating_inverse_square_track_is_recovered_with_its_own_model() {
    let s = marv_with("gravity = \"inverse-square\"\nrotating = true");
    assert_eq!(s.propagator.earth, real_earth());
    let traj = s.fly().unwrap();
    assert!(traj.t_end_s() < 2000.0, "landed at {}", traj.t_end_s());
    let truth = &traj.schedule.switch_times_s;
    for seed in [1, 2, 3] {
        let track = synthesize(&traj, &common::sampling(1.0, 0.05, seed)).expect("synthesizes");
        let right = fit(
            &track,
            &FitOptions {
                earth: real_earth(),
                ..FitOptions::default()
            },
        )
        .unwrap();
        assert!(
            right.converged(),
            "seed {seed}: {}",
            right.convergence.termination
        );
        let p = &right.params;
        assert_eq!(p.switches_s().len(), 3, "seed {seed}: {:?}", p.switches_s());
        for (k, (&t, &t0)) in p.switches_s().iter().zip(truth).enumerate() {
            let sig = right.sigma_of(p.col_switch(k));
            assert!(
                (t - t0).abs() <= 3.0 * sig + 0.5,
                "seed {seed}: {t} ± {sig} vs {t0}"
            );
        }
        for (j, (&Aero { cl, cd, .. }, a)) in p
            .schedule
            .segments
            .iter()
            .zip(&traj.schedule.segments)
            .enumerate()
        {
            assert!(
                ((cl / cd) / a.lift_to_drag() - 1.0).abs() < 0.01,
                "seed {seed}: segment {j} L/D {} vs {}",
                cl / cd,
                a.lift_to_drag()
            );
        }
        let chi2 = right.chi2_reduced();
        assert!((chi2 - 1.0).abs() < 0.1, "seed {seed}: reduced chi2 {chi2}");
        if seed == 1 {
            // The thesis's model (constant g, no rotation) cannot follow this track:
            // with the file's sigmas its misfit is plain. At zero bank: with the
            // bank left to the data (`--bank auto`), a bank takes up part of the
            // Coriolis force, and the report warns that it may.
            let wrong = fit(
                &track,
                &FitOptions {
                    bank: BankFit::Zero,
                    ..FitOptions::default()
                },
            )
            .unwrap();
            let auto = fit(&track, &FitOptions::default()).unwrap();
            let notes = reentry_fit::FitReport::from(&auto).notes;
            eprintln!(
                "with --bank auto: chi2/dof {:.1}, bank fitted {:?}",
                auto.chi2_reduced(),
                auto.bank_choice.as_ref().map(|c| c.bank_fitted)
            );
            assert!(
                auto.chi2_reduced() > 20.0
                    && notes.iter().any(|n| n.contains("a bank can stand in for")),
                "{notes:?}"
            );
            eprintln!(
                "reduced chi2: own model {chi2:.3}, thesis model {:.3} with {} switches",
                wrong.chi2_reduced(),
                wrong.params.switches_s().len()
            );
            // The number of docs/measurements.md: chi2/dof 152 298.
            assert!(
                wrong.chi2_reduced() > 1e5,
                "the thesis model fits a rotating-Earth track as well: {}",
                wrong.chi2_reduced()
            );
        }
    }
}

/// A flight through the U.S. Standard Atmosphere 1976, fitted with it.
#[test]
fn us76_track_is_recovered_with_us76() {
    use reentry_fit::model::Atmosphere;
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/scenarios/thesis-marv.toml");
    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replacen("heading_rate = \"thesis\"", "", 1)
        + "\n[atmosphere]\nmodel = \"us76\"\n";
    let s = Scenario::parse(&path, &text).unwrap();
    assert_eq!(s.propagator.earth.atmosphere, Atmosphere::Us76);
    let traj = s.fly().unwrap();
    let track = synthesize(&traj, &common::sampling(1.0, 0.05, 7)).expect("synthesizes");
    let earth = Earth {
        atmosphere: Atmosphere::Us76,
        ..Earth::default()
    };
    for correction in [true, false] {
        let r = fit(
            &track,
            &FitOptions {
                earth: earth.clone(),
                density_correction: correction_options(correction),
                ..FitOptions::default()
            },
        )
        .unwrap();
        assert!(r.converged(), "{}", r.convergence.termination);
        let p = &r.params;
        assert_eq!(p.switches_s().len(), 3, "{:?}", p.switches_s());
        for (&t, &t0) in p.switches_s().iter().zip(&traj.schedule.switch_times_s) {
            assert!((t - t0).abs() < 1.0, "switch {t} vs {t0}");
        }
        assert_scale_recovered(&r, &traj, correction);
        assert!((r.chi2_reduced() - 1.0).abs() < 0.1, "{}", r.chi2_reduced());
    }
}

fn correction_options(on: bool) -> DensityCorrectionOptions {
    if on {
        DensityCorrectionOptions::default()
    } else {
        DensityCorrectionOptions::off()
    }
}

/// L/D within 1 % always. The scale m/(CD S): with the density model right and the
/// correction off, CD within 1 %; with the correction on, within 3 of its reported
/// sigma, which carries the air's prior (issue 12, item 4).
fn assert_scale_recovered(r: &FitResult, traj: &Trajectory, correction: bool) {
    for (j, a) in traj
        .schedule
        .segments
        .iter()
        .enumerate()
        .take(r.params.n_segments())
    {
        let Aero { cl, cd, .. } = *r.params.aero(j);
        assert!(((cl / cd) / a.lift_to_drag() - 1.0).abs() < 0.01);
        let sigma = r.segment_sigmas(j).cd;
        if correction {
            assert!(
                (cd - a.cd).abs() < 3.0 * sigma,
                "CD {cd} +- {sigma} vs {}",
                a.cd
            );
        } else {
            assert!((cd / a.cd - 1.0).abs() < 0.01, "CD {cd} vs {}", a.cd);
        }
    }
}

/// A flight whose air and ground are WGS-84 (the real Earth's shape: along this
/// track, 25° to 39° N, the ellipsoid lies 4 to 8 km inside the 6378-km sphere),
/// observed as WGS-84 geodetic positions, fitted with `--geodetic wgs84`'s model:
/// the maneuvers and the ballistic coefficients come back. Read as sphere
/// coordinates with the sphere's air, the same track gives a ballistic coefficient
/// off by a large factor, which is why the datum is an option of the fit and not
/// only of the reader.
#[test]
fn wgs84_air_and_ground_are_recovered_from_geodetic_positions() {
    use reentry_fit::geodesy;
    use reentry_fit::model::AltitudeDatum;
    use reentry_fit::track::{parse_csv_with, Geodetic, LoadOptions};
    let path = Path::new(env!("CARGO_MANIFEST_DIR")).join("data/scenarios/thesis-marv.toml");
    let text = std::fs::read_to_string(&path)
        .unwrap()
        .replacen("heading_rate = \"thesis\"", "", 1)
        + "\n[earth]\naltitude_datum = \"wgs84\"\n";
    let s = Scenario::parse(&path, &text).unwrap();
    assert_eq!(s.propagator.earth.altitude_datum, AltitudeDatum::Wgs84);
    let traj = s.fly().unwrap();
    // It lands on the ellipsoid: the sphere altitude at the end is negative.
    let end = traj.state_at(traj.t_end_s());
    assert!(end[reentry_fit::model::state::idx::H] < -5.0);
    let track = synthesize(&traj, &common::sampling(1.0, 0.05, 21)).expect("synthesizes");
    let mut csv = String::from("t_s,lat_deg,lon_deg,alt_km,sigma_km\n");
    for p in &track.points {
        let e = geodesy::spherical_to_ecef_km(p.lat_rad, p.lon_rad, p.alt_km, 6378.0);
        let (lat, lon, alt) = geodesy::ecef_to_wgs84(e);
        csv += &format!(
            "{},{},{},{},0.05\n",
            p.t_s,
            lat.to_degrees(),
            lon.to_degrees(),
            alt
        );
    }
    let read = |geodetic| {
        parse_csv_with(
            Path::new("wgs84.csv"),
            csv.as_bytes(),
            &LoadOptions {
                geodetic,
                ..LoadOptions::default()
            },
        )
        .unwrap()
    };
    let earth = Earth {
        altitude_datum: AltitudeDatum::Wgs84,
        ..Earth::default()
    };
    for correction in [true, false] {
        let r = fit(
            &read(Some(Geodetic::Wgs84)),
            &FitOptions {
                earth: earth.clone(),
                density_correction: correction_options(correction),
                ..FitOptions::default()
            },
        )
        .unwrap();
        assert!(r.converged(), "{}", r.convergence.termination);
        assert_eq!(
            r.params.switches_s().len(),
            3,
            "{:?}",
            r.params.switches_s()
        );
        assert_scale_recovered(&r, &traj, correction);
        assert!((r.chi2_reduced() - 1.0).abs() < 0.1, "{}", r.chi2_reduced());
    }
    let r = fit(
        &read(Some(Geodetic::Wgs84)),
        &FitOptions {
            earth,
            density_correction: DensityCorrectionOptions::off(),
            ..FitOptions::default()
        },
    )
    .unwrap();
    // The thesis's sphere, reading the geodetic numbers as if they were its own
    // (the pure model at zero bank, as the numbers of docs/measurements.md).
    let naive = fit(
        &read(Some(Geodetic::Sphere)),
        &FitOptions {
            density_correction: DensityCorrectionOptions::off(),
            bank: BankFit::Zero,
            ..FitOptions::default()
        },
    )
    .unwrap();
    let cd0 = naive.params.aero(0).cd;
    eprintln!(
        "WGS-84 track: own model CD {:.4} (true 1.3), chi2/dof {:.3}; as sphere coordinates CD {cd0:.4}, chi2/dof {:.1}, {} switches",
        r.params.aero(0).cd,
        r.chi2_reduced(),
        naive.chi2_reduced(),
        naive.params.switches_s().len()
    );
    // The numbers of docs/measurements.md: CD 1.299 with the datum, 3.56 and six false
    // maneuvers without it.
    assert!(
        (r.params.aero(0).cd - 1.299).abs() < 5e-4,
        "CD {}",
        r.params.aero(0).cd
    );
    assert!(
        (cd0 - 3.56).abs() < 0.01,
        "the datum made no difference: CD {cd0}"
    );
    assert_eq!(naive.params.switches_s().len(), 6, "false switches");
}
