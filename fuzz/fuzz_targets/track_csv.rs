//! The track CSV reader (`track::parse_csv_with`): positions or radar, with and
//! without a --site, on the sphere or WGS-84; never a panic, errors located, every
//! accepted point finite and within the documented ranges.
#![no_main]
use libfuzzer_sys::fuzz_target;
use reentry_fit::geodesy::Site;
use reentry_fit::track::{parse_csv_with, Geodetic, LoadOptions};
use reentry_fit_fuzz::check_located;

fuzz_target!(|data: &[u8]| {
    let path = std::path::Path::new("fuzz.csv");
    let site = Site::wgs84(0.5, -2.0, 0.0);
    for (geodetic, site) in [(None, None), (Some(Geodetic::Sphere), Some(site))] {
        let o = LoadOptions {
            geodetic,
            site,
            ..LoadOptions::default()
        };
        if let Some(t) = check_located(parse_csv_with(path, data, &o)) {
            assert!(!t.points.is_empty());
            for w in t.points.windows(2) {
                assert!(w[1].t_s >= w[0].t_s, "times decreasing");
            }
            for p in &t.points {
                assert!(p.t_s.is_finite() && p.lat_rad.is_finite() && p.lon_rad.is_finite());
                assert!(p.alt_km.is_finite(), "altitude {}", p.alt_km);
                assert!(p.lat_rad.abs() < std::f64::consts::FRAC_PI_2);
                if let Some(r) = p.radar {
                    // NaN: angles only (its range row without weight).
                    assert!(
                        (r.range_km.is_nan() && r.sigma[0].is_infinite())
                            || (r.range_km > 0.0 && r.range_km.is_finite())
                    );
                    assert!(r.sigma.iter().all(|s| *s > 0.0));
                }
            }
        }
    }
});
