//! Issue 25, item 7: angles-only (optical) tracks — azimuth and elevation from two or
//! more sites, no range — fitted on the angles themselves. The truth is the inertial
//! Cartesian flight of `common/cartesian.rs` (a marv with three CL/CD steps), its
//! angles computed here with this file's own WGS-84 site geometry (not the fit's
//! `geodesy`), with seeded noise of 0.01 deg, 1 Hz from every site that sees the
//! vehicle above 5 deg.

mod common;

use common::cartesian::CartesianVehicle;
use rand::SeedableRng;
use rand_chacha::ChaCha8Rng;
use rand_distr::{Distribution, StandardNormal};
use reentry_fit::fit::{fit, FitOptions};
use reentry_fit::track::{load, LoadOptions};
use reentry_fit::FitReport;

/// Sites along the flight (lat, lon deg), at sea level: every 120 s of the truth's
/// ground track, 1.5 deg to either side in turn.
fn sites_along(truth: &[[f64; 4]]) -> Vec<(f64, f64)> {
    truth
        .iter()
        .step_by(120)
        .enumerate()
        .map(|(k, &[_, lat, lon, _])| {
            let side = if k % 2 == 0 { 1.5 } else { -1.5 };
            (lat.to_degrees() + side, lon.to_degrees())
        })
        .collect()
}

const SIGMA_DEG: f64 = 0.01;

/// WGS-84 geodetic (lat, lon rad, h km) to ECEF km, and the local east, north, up.
fn site_frame(lat: f64, lon: f64) -> ([f64; 3], [[f64; 3]; 3]) {
    let a = 6378.137;
    let f = 1.0 / 298.257223563;
    let e2 = f * (2.0 - f);
    let n = a / (1.0 - e2 * lat.sin().powi(2)).sqrt();
    let p = [
        n * lat.cos() * lon.cos(),
        n * lat.cos() * lon.sin(),
        n * (1.0 - e2) * lat.sin(),
    ];
    let east = [-lon.sin(), lon.cos(), 0.0];
    let north = [-lat.sin() * lon.cos(), -lat.sin() * lon.sin(), lat.cos()];
    let up = [lat.cos() * lon.cos(), lat.cos() * lon.sin(), lat.sin()];
    (p, [east, north, up])
}

/// The CSV of the angles of `truth` ((t, lat, lon, alt) on the 6378-km sphere) from
/// `sites`, every row of one time from each site that sees the vehicle.
fn angles_csv(truth: &[[f64; 4]], sites: &[(f64, f64)], seed: u64) -> String {
    let mut rng = ChaCha8Rng::seed_from_u64(seed);
    let mut s = String::from("# datum: sphere\nt_s,az_deg,el_deg,sigma_az_deg,sigma_el_deg,site_lat_deg,site_lon_deg,site_alt_km\n");
    let frames: Vec<_> = sites
        .iter()
        .map(|&(la, lo)| site_frame(la.to_radians(), lo.to_radians()))
        .collect();
    for &[t, lat, lon, alt] in truth {
        let r = 6378.0 + alt;
        let v = [
            r * lat.cos() * lon.cos(),
            r * lat.cos() * lon.sin(),
            r * lat.sin(),
        ];
        for (k, (p, [e, n, u])) in frames.iter().enumerate() {
            let d = [v[0] - p[0], v[1] - p[1], v[2] - p[2]];
            let dot = |a: &[f64; 3]| a[0] * d[0] + a[1] * d[1] + a[2] * d[2];
            let (de, dn, du) = (dot(e), dot(n), dot(u));
            let el = du.atan2(de.hypot(dn)).to_degrees();
            if el < 5.0 {
                continue;
            }
            let az = de.atan2(dn).to_degrees().rem_euclid(360.0);
            let mut noise = || -> f64 { StandardNormal.sample(&mut rng) };
            let (az, el) = (
                (az + SIGMA_DEG * noise() / el.to_radians().cos()).rem_euclid(360.0),
                el + SIGMA_DEG * noise(),
            );
            s += &format!(
                "{t},{az},{el},{},{SIGMA_DEG},{},{},0\n",
                SIGMA_DEG / el.to_radians().cos(),
                sites[k].0,
                sites[k].1
            );
        }
    }
    s
}

/// The camera `CAM{k}` at (lat, lon deg), sea level, with the angle sigma.
fn camera(k: usize, (lat, lon): (f64, f64)) -> reentry_fit::ccsds::sites::NamedSite {
    reentry_fit::ccsds::sites::NamedSite {
        name: format!("CAM{k}"),
        site: reentry_fit::geodesy::Site::wgs84(lat.to_radians(), lon.to_radians(), 0.0),
        sigma: [
            None,
            Some(SIGMA_DEG.to_radians()),
            Some(SIGMA_DEG.to_radians()),
            None,
        ],
    }
}

/// The fit of `track` finds the marv's three maneuvers, each within 1 s and 4 sigma
/// of the truth, with chi2/dof within 0.1 of 1; its report.
fn assert_marv_found(track: &reentry_fit::track::Track, what: &str) -> FitReport {
    let r = fit(track, &FitOptions::default().validated().unwrap()).unwrap();
    let report = FitReport::from(&r);
    let times: Vec<(f64, f64)> = report
        .maneuvers
        .iter()
        .map(|m| (m.t_s, m.sigma_s))
        .collect();
    eprintln!(
        "{what}: {} rows, maneuvers {times:?}, chi2/dof {:.3}, {}",
        track.points.len(),
        r.goodness.chi2_reduced(),
        report.measurements
    );
    assert_eq!(times.len(), 3, "{what}: {times:?}");
    for ((t, s), truth_t) in times.iter().zip([400.0, 800.0, 1200.0]) {
        assert!(
            (t - truth_t).abs() < 1.0 && (t - truth_t).abs() < 4.0 * s,
            "{what}: {t} ± {s} for {truth_t}"
        );
    }
    assert!((r.goodness.chi2_reduced() - 1.0).abs() < 0.1, "{what}");
    report
}

fn marv() -> Vec<[f64; 4]> {
    let mut v = CartesianVehicle::thesis_constant();
    v.cl_steps = vec![(400.0, 0.336), (800.0, 0.655), (1200.0, 0.8)];
    v.cd_steps = vec![(400.0, 0.244), (800.0, 0.892), (1200.0, 1.3)];
    v.fly(122.0, 7.6, -0.01, 57.0, 25.0, -140.0, 0.05, 1.0, 1e9)
}

/// The marv's three maneuvers from the angles of the sites along it (two seeds): each within
/// 1 s and 4 sigma of the truth, chi2/dof near 1, and the positions the angles imply
/// triangulated.
#[test]
fn a_marv_is_fitted_from_the_angles_of_several_sites() {
    let truth = marv();
    let dir = tempfile::tempdir().unwrap();
    for seed in [1, 2] {
        let p = dir.path().join(format!("angles-{seed}.csv"));
        std::fs::write(&p, angles_csv(&truth, &sites_along(&truth), seed)).unwrap();
        let loaded = load(&p, &LoadOptions::default()).unwrap();
        assert!(
            loaded.notes().iter().any(|n| n.starts_with("angles only:")),
            "{:?}",
            loaded.notes()
        );
        let report = assert_marv_found(&loaded.track, &format!("seed {seed}"));
        assert!(report.measurements.contains("angles only"));
    }
}

/// One site's angles leave the distance along its line of sight free: refused, with
/// what to give instead.
#[test]
fn one_site_with_angles_only_is_refused() {
    let truth = marv();
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("one.csv");
    std::fs::write(&p, angles_csv(&truth, &sites_along(&truth)[2..3], 1)).unwrap();
    let e = load(&p, &LoadOptions::default()).unwrap_err().to_string();
    assert!(
        e.contains("one.csv:3:")
            && e.contains("from one site leaves the distance along its line of sight unobservable"),
        "{e}"
    );
}

/// The same angles as a TDM (one segment per site, ANGLE_1/ANGLE_2 without RANGE,
/// `ANGLE_TYPE = AZEL`): the same fit as the CSV's.
#[test]
fn an_angles_only_tdm_fits_as_its_csv() {
    let truth = marv();
    let sites = sites_along(&truth);
    let csv = angles_csv(&truth, &sites, 3);
    let dir = tempfile::tempdir().unwrap();
    let (pc, pt) = (dir.path().join("a.csv"), dir.path().join("a.tdm"));
    std::fs::write(&pc, &csv).unwrap();
    let epoch = hifitime::Epoch::from_gregorian_utc(2026, 12, 24, 12, 0, 0, 0);
    let mut tdm = String::from(
        "CCSDS_TDM_VERS = 2.0\nCREATION_DATE = 2026-12-24T00:00:00\nORIGINATOR = TEST\n",
    );
    for (k, &(la, lo)) in sites.iter().enumerate() {
        let rows: Vec<&str> = csv
            .lines()
            .skip(2)
            .filter(|l| l.ends_with(&format!(",{la},{lo},0")))
            .collect();
        if rows.is_empty() {
            continue;
        }
        tdm += &format!("META_START\nTIME_SYSTEM = UTC\nPARTICIPANT_1 = CAM{k}\nPARTICIPANT_2 = V\nMODE = SEQUENTIAL\nPATH = 2,1\nANGLE_TYPE = AZEL\nMETA_STOP\nDATA_START\n");
        for r in rows {
            let f: Vec<f64> = r.split(',').map(|x| x.parse().unwrap()).collect();
            let e = reentry_fit::ccsds::format_epoch(
                reentry_fit::ccsds::epoch_plus(epoch, f[0]),
                hifitime::TimeScale::UTC,
            );
            tdm += &format!("ANGLE_1 = {e} {}\nANGLE_2 = {e} {}\n", f[1], f[2]);
        }
        tdm += "DATA_STOP\n";
    }
    std::fs::write(&pt, &tdm).unwrap();
    let stations: Vec<_> = sites
        .iter()
        .enumerate()
        .map(|(k, &s)| camera(k, s))
        .collect();
    let o = LoadOptions {
        stations,
        ..LoadOptions::default()
    };
    let from_tdm = load(&pt, &o).unwrap();
    assert!(from_tdm
        .notes()
        .iter()
        .any(|n| n.contains("angles only (no RANGE)")));
    let from_csv = load(&pc, &LoadOptions::default()).unwrap();
    assert_eq!(from_tdm.track.points.len(), from_csv.track.points.len());
    // One base air for both: the TDM is dated, the CSV not (`--atmosphere
    // exponential`; the default would fly the dated one over the climatology).
    let opts = FitOptions {
        climatology: None,
        ..FitOptions::default()
    }
    .validated()
    .unwrap();
    let a = FitReport::from(&fit(&from_csv.track, &opts).unwrap());
    let b = FitReport::from(&fit(&from_tdm.track, &opts).unwrap());
    assert_eq!(a.maneuvers.len(), 3);
    assert_eq!(b.maneuvers.len(), 3);
    for (x, y) in a.maneuvers.iter().zip(&b.maneuvers) {
        // The CSV's azimuth sigma grows as 1/cos(el), the TDM's station sigma is one
        // number: the two fits weigh alike to a few per cent.
        assert!(
            (x.t_s - y.t_s).abs() < 0.5 * x.sigma_s,
            "{} vs {} (sigma {})",
            x.t_s,
            y.t_s,
            x.sigma_s
        );
    }
}

/// Right ascension and declination in EME2000 (`ANGLE_TYPE = RADEC`,
/// `REFERENCE_FRAME = EME2000`), the lines of sight of the truth turned from ITRF by
/// `earth_orientation` (checked on its own against Vallado's and Orekit's numbers,
/// tests in src/earth_orientation.rs and tests/peer_messages.rs), 0.01 deg on the
/// sky: the marv's three maneuvers within 1 s and 4 sigma.
#[test]
fn right_ascension_and_declination_in_eme2000_fit_the_marv() {
    use reentry_fit::earth_orientation::{rotation_to_itrf, Inertial};
    let truth = marv();
    let sites = sites_along(&truth);
    let epoch = hifitime::Epoch::from_gregorian_utc(2026, 6, 24, 12, 0, 0, 0);
    let mut rng = ChaCha8Rng::seed_from_u64(4);
    let mut tdm = String::from(
        "CCSDS_TDM_VERS = 2.0\nCREATION_DATE = 2026-12-24T00:00:00\nORIGINATOR = TEST\n",
    );
    let mut stations = Vec::new();
    // The same angles as a CSV (issue 25 item 7: RA/Dec in CSV, the frame stated).
    let mut csv_rows: Vec<(f64, String)> = Vec::new();
    for (k, &(la, lo)) in sites.iter().enumerate() {
        let (p, [_, _, u]) = site_frame(la.to_radians(), lo.to_radians());
        let mut data = String::new();
        for &[t, lat, lon, alt] in &truth {
            let r = 6378.0 + alt;
            let v = [
                r * lat.cos() * lon.cos(),
                r * lat.cos() * lon.sin(),
                r * lat.sin(),
            ];
            let d = [v[0] - p[0], v[1] - p[1], v[2] - p[2]];
            let dn = (d[0] * d[0] + d[1] * d[1] + d[2] * d[2]).sqrt();
            let el = (d[0] * u[0] + d[1] * u[1] + d[2] * u[2]) / dn;
            if el.asin().to_degrees() < 5.0 {
                continue;
            }
            let when = reentry_fit::ccsds::epoch_plus(epoch, t);
            let rot = rotation_to_itrf(Inertial::Eme2000, when).unwrap();
            let w = rot.transpose() * nalgebra::Vector3::new(d[0] / dn, d[1] / dn, d[2] / dn);
            let mut noise = || -> f64 { StandardNormal.sample(&mut rng) };
            let dec = w[2].asin();
            let ra = w[1].atan2(w[0]);
            let dec_deg = dec.to_degrees() + SIGMA_DEG * noise();
            let ra_deg = (ra.to_degrees() + SIGMA_DEG * noise() / dec.cos()).rem_euclid(360.0);
            let tag = reentry_fit::ccsds::format_epoch(when, hifitime::TimeScale::UTC);
            data += &format!("ANGLE_1 = {tag} {ra_deg}\nANGLE_2 = {tag} {dec_deg}\n");
            csv_rows.push((
                t,
                format!("{tag}Z,{ra_deg},{dec_deg},{SIGMA_DEG},{la},{lo},0\n"),
            ));
        }
        if data.is_empty() {
            continue;
        }
        tdm += &format!("META_START\nTIME_SYSTEM = UTC\nPARTICIPANT_1 = CAM{k}\nPARTICIPANT_2 = V\nMODE = SEQUENTIAL\nPATH = 2,1\nANGLE_TYPE = RADEC\nREFERENCE_FRAME = EME2000\nMETA_STOP\nDATA_START\n{data}DATA_STOP\n");
        stations.push(camera(k, (la, lo)));
    }
    let dir = tempfile::tempdir().unwrap();
    let p = dir.path().join("radec.tdm");
    std::fs::write(&p, &tdm).unwrap();
    let o = LoadOptions {
        stations,
        ..LoadOptions::default()
    };
    let loaded = load(&p, &o).unwrap();
    assert!(loaded
        .notes()
        .iter()
        .any(|n| n.contains("RADEC angles in EME2000")));
    assert_marv_found(&loaded.track, "RADEC");
    // The CSV form reads as the TDM: the same rows, azimuths, elevations and sigmas.
    csv_rows.sort_by(|a, b| a.0.total_cmp(&b.0));
    let header = "time_utc,ra_deg,dec_deg,sigma_angle_deg,site_lat_deg,site_lon_deg,site_alt_km\n";
    let csv: String = csv_rows.iter().map(|(_, r)| r.as_str()).collect();
    let c = dir.path().join("radec.csv");
    std::fs::write(&c, format!("# frame: EME2000\n{header}{csv}")).unwrap();
    let from_csv = load(&c, &LoadOptions::default()).unwrap();
    assert!(from_csv
        .notes()
        .iter()
        .any(|n| n.contains("right ascension and declination in EME2000")));
    let (a, b) = (&loaded.track.points, &from_csv.track.points);
    assert_eq!(a.len(), b.len());
    for (x, y) in a.iter().zip(b) {
        let (rx, ry) = (x.radar.unwrap(), y.radar.unwrap());
        assert!((x.t_s - y.t_s).abs() < 1e-6, "{} {}", x.t_s, y.t_s);
        for (u, v) in [
            (rx.az_rad, ry.az_rad),
            (rx.el_rad, ry.el_rad),
            (rx.sigma[1], ry.sigma[1]),
            (rx.sigma[2], ry.sigma[2]),
        ] {
            assert!((u - v).abs() < 1e-9, "line {}: {u} {v}", y.line);
        }
    }
    // Without the frame line, or with t_s, refused at the header; a bad frame at its line.
    for (text, words) in [
        (
            format!("{header}{csv}"),
            "radec.csv:1: ra_deg and dec_deg need their inertial frame",
        ),
        (
            format!("# frame: EME2000\n{}", header.replace("time_utc", "t_s")),
            "need the time as time_utc",
        ),
        (
            format!("# frame: TOD\n{header}{csv}"),
            "radec.csv:1: `# frame: TOD`",
        ),
    ] {
        std::fs::write(&c, text).unwrap();
        let e = load(&c, &LoadOptions::default()).unwrap_err().to_string();
        assert!(e.contains(words), "{e}");
    }
    // Columns in memory (the Python bindings') cannot state a frame: refused.
    let num = |k: usize| -> Vec<f64> {
        csv_rows
            .iter()
            .map(|(_, r)| r.trim_end().split(',').nth(k).unwrap().parse().unwrap())
            .collect()
    };
    let mut columns: Vec<(String, reentry_fit::track::Column)> = vec![(
        "time_utc".into(),
        reentry_fit::track::Column::Texts(
            csv_rows
                .iter()
                .map(|(_, r)| r.split(',').next().unwrap().to_string())
                .collect(),
        ),
    )];
    for (k, name) in header.trim_end().split(',').enumerate().skip(1) {
        columns.push((name.into(), reentry_fit::track::Column::Numbers(num(k))));
    }
    let e = reentry_fit::track::track_from_columns(
        std::path::Path::new("<memory>"),
        &columns,
        None,
        &LoadOptions::default(),
    )
    .unwrap_err()
    .to_string();
    assert!(
        e.contains("<memory>") && e.contains("columns in memory cannot state"),
        "{e}"
    );
    // Without a frame, RADEC is refused at its segment's metadata.
    std::fs::write(&p, tdm.replace("REFERENCE_FRAME = EME2000\n", "")).unwrap();
    let e = load(&p, &o).unwrap_err().to_string();
    assert!(
        e.contains("REFERENCE_FRAME is missing") && e.contains("radec.tdm:4:"),
        "{e}"
    );
}
