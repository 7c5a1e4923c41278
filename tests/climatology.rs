//! The climatology as the base air (docs/model.md, "Climatology base air"): a dated
//! track is fitted over NRLMSISE-00 at its date and place by default, with the
//! density prior's 0.2; the air it recovers is NRLMSIS 2.0's, flown by code other
//! than the fit's (tests/common/cartesian.rs).

mod common;

use common::cartesian::{noisy_track, CartesianVehicle};
use common::{root, run_in};
use reentry_fit::climatology::Climatology;
use reentry_fit::fit::air::AtmosphereReport;
use reentry_fit::fit::{fit_observed, FitOptions, FitResult};
use reentry_fit::track::Track;

/// The bundled profiles with their dates and places (first line of each file).
const PROFILES: [(&str, &str, f64, f64); 3] = [
    (
        "msis2-2025-04-15-lat+30-lon-150-f130-ap12",
        "2025-04-15T09:00:00Z",
        30.0,
        -150.0,
    ),
    (
        "msis2-2025-12-01-lat+60-lon+30-f90-ap6",
        "2025-12-01T22:00:00Z",
        60.0,
        30.0,
    ),
    (
        "msis2-2026-07-30-lat+5-lon-60-f110-ap9",
        "2026-07-30T04:00:00Z",
        5.0,
        -60.0,
    ),
];

fn profile_path(name: &str) -> std::path::PathBuf {
    root().join(format!("data/atmospheres/{name}.csv"))
}

/// The profile's time as its first line gives it (the `T..:..Z` after " at ").
fn profile_time(name: &str) -> String {
    let text = std::fs::read_to_string(profile_path(name)).unwrap();
    let at = text.lines().next().unwrap().split(" at ").nth(1).unwrap();
    format!("{}:00Z", &at[..16])
}

/// A dated position track of `v` through profile `name`'s air, 1 Hz, 0.05 km.
fn dated_track(v: CartesianVehicle, name: &str, seed: u64) -> Track {
    let truth = v
        .in_air_table(&profile_path(name))
        .fly(122.0, 7.6, -0.01, 57.0, 25.0, -140.0, 0.05, 1.0, 1e9);
    Track {
        epoch_utc: Some(profile_time(name)),
        ..noisy_track(&truth, 0.05, seed, 6378.0)
    }
}

fn fit_over(track: &Track, atmosphere: &str) -> FitResult {
    let options = FitOptions {
        climatology: Climatology::parse(atmosphere).unwrap(),
        ..FitOptions::default()
    };
    fit_observed(track, &options, None).unwrap()
}

#[test]
fn the_profiles_times_are_the_ones_this_test_states() {
    for (name, time, _, _) in PROFILES {
        assert_eq!(profile_time(name), time, "{name}");
    }
}

/// A quiet vehicle through three profiles, the climatology at each profile's
/// place: no false maneuver, a converged fit, and the fitted factor
/// rho/rho_model matching NRLMSIS 2.0 against NRLMSISE-00 within 3 sigma
/// wherever the data constrain it. The prior over the climatology is 0.2.
#[test]
fn a_quiet_vehicle_over_the_climatology_recovers_the_real_air_and_makes_no_maneuver() {
    for (name, time, lat, lon) in PROFILES {
        let track = dated_track(CartesianVehicle::thesis_constant(), name, 1);
        let r = fit_over(&track, &format!("nrlmsise00:{time},{lat},{lon}"));
        assert!(r.converged(), "{name}");
        assert!(
            r.params.switches_s().is_empty(),
            "{name}: {:?}",
            r.params.switches_s()
        );
        let air = AtmosphereReport::of(&r);
        assert!(air.base_model.contains("NRLMSISE-00"), "{}", air.base_model);
        assert_eq!(air.prior.unwrap().sigma_ln, 0.2);
        let real = CartesianVehicle::thesis_constant().in_air_table(&profile_path(name));
        common::assert_air_factor(&r, |h| real.density(h), name);
    }
}

/// thesis-marv's schedule through NRLMSIS air, written as a dated CSV and fitted
/// by the command line with no option (`--atmosphere auto`, the default): the
/// climatology along the track, its three maneuvers within 1 s and 4 sigma, and
/// its log's refit the same. The same rows without their dates are fitted over
/// the exponential air, as is the dated track with `--atmosphere exponential`;
/// `--atmosphere nrlmsise00` refuses the undated rows, naming the file and the
/// forms that date them.
#[test]
fn the_command_line_fits_a_dated_track_over_the_climatology_by_default() {
    let (name, _, _, _) = PROFILES[0];
    let mut v = CartesianVehicle::thesis_constant();
    v.cl_steps = vec![(400.0, 0.336), (800.0, 0.655), (1200.0, 0.8)];
    v.cd_steps = vec![(400.0, 0.244), (800.0, 0.892), (1200.0, 1.3)];
    let track = dated_track(v, name, 2);
    let dir = tempfile::tempdir().unwrap();
    let epoch = track.epoch_utc.clone().unwrap();
    let mut dated = String::from("# datum: sphere\ntime_utc,lat_deg,lon_deg,alt_km,sigma_km\n");
    let mut undated = String::from("# datum: sphere\nt_s,lat_deg,lon_deg,alt_km,sigma_km\n");
    for p in &track.points {
        let row = format!(
            "{:.9},{:.9},{:.6},0.05\n",
            p.lat_rad.to_degrees(),
            p.lon_rad.to_degrees(),
            p.alt_km
        );
        let utc = reentry_fit::track::utc_at(&epoch, p.t_s).unwrap();
        dated.push_str(&format!("{utc},{row}"));
        undated.push_str(&format!("{},{row}", p.t_s));
    }
    std::fs::write(dir.path().join("dated.csv"), dated).unwrap();
    std::fs::write(dir.path().join("undated.csv"), undated).unwrap();

    // `fit FILE ARGS --json JSON`, exit 0, its report.
    let fit = |file: &str, args: &[&str], json: &str| {
        let mut a = vec!["fit", file, "--json", json];
        a.extend_from_slice(args);
        let out = run_in(dir.path(), &a);
        let err = String::from_utf8_lossy(&out.stderr);
        assert_eq!(out.status.code(), Some(0), "{file} {args:?}: {err}");
        common::json(&dir.path().join(json))
    };
    let auto = ["--atmosphere", "auto"];
    let j = fit("dated.csv", &["--log", "dated.mcap"], "dated.json");
    let base = j["atmosphere"]["base_model"].as_str().unwrap();
    assert!(
        base.starts_with("table NRLMSISE-00 along the track from 2025-04-15T09:00:00"),
        "{base}"
    );
    // The run's log keeps the date (`reentry.track_epoch`): its refit flies the
    // same air and finds the same maneuvers.
    let from_log = fit("dated.mcap", &[], "log.json");
    assert_eq!(
        from_log["atmosphere"]["base_model"],
        j["atmosphere"]["base_model"]
    );
    let (a, b) = (
        common::maneuver_times(&from_log),
        common::maneuver_times(&j),
    );
    assert!(
        a.len() == b.len() && a.iter().zip(&b).all(|(x, y)| (x - y).abs() < 1e-6),
        "{a:?} vs {b:?}"
    );
    let notes = j["notes"].as_array().unwrap();
    assert!(
        notes.iter().any(|n| n.as_str().unwrap().starts_with(
            "Base air: the NRLMSISE-00 climatology (--atmosphere auto: the track is dated)"
        )),
        "{notes:#?}"
    );
    assert_eq!(j["atmosphere"]["prior"]["sigma_ln"], 0.2);
    let m = j["maneuvers"].as_array().unwrap();
    assert_eq!(m.len(), 3, "{m:#?}");
    for (m, truth) in m.iter().zip([400.0, 800.0, 1200.0]) {
        let (t, s) = (m["t_s"].as_f64().unwrap(), m["sigma_s"].as_f64().unwrap());
        assert!(
            (t - truth).abs() < 1.0 && (t - truth).abs() < 4.0 * s,
            "{t} ± {s}"
        );
    }

    let exponential = ["--atmosphere", "exponential"];
    for (file, args) in [("undated.csv", auto), ("dated.csv", exponential)] {
        let j = fit(file, &args, "other.json");
        assert!(j["atmosphere"]["base_model"]
            .as_str()
            .unwrap()
            .starts_with("exponential"));
        assert_eq!(j["atmosphere"]["prior"]["sigma_ln"], 0.5);
    }

    let out = run_in(
        dir.path(),
        &["fit", "undated.csv", "--atmosphere", "nrlmsise00"],
    );
    assert_eq!(out.status.code(), Some(2));
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(
        err.contains("undated.csv has no date") && err.contains("nrlmsise00:UTC,LAT,LON"),
        "{err}"
    );
}
