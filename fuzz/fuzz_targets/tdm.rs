//! The CCSDS TDM reader (`ccsds::tdm::parse_tdm`, KVN and XML): never a panic,
//! errors located.
#![no_main]
use libfuzzer_sys::fuzz_target;
use reentry_fit::ccsds::sites::parse_sites_toml;
use reentry_fit::ccsds::tdm::{parse_tdm, TdmReadOptions};
use reentry_fit_fuzz::check_located;

/// The stations of the seeds (synth's thesis-marv TDM): fixtures/ccsds.
const SITES: &str = include_str!("../../fixtures/ccsds/sites-marv.toml");

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    let sites = parse_sites_toml(std::path::Path::new("sites.toml"), SITES).expect("fixture");
    for (name, sigma) in [
        ("fuzz.tdm", [Some(0.03), Some(3e-4), Some(3e-4), Some(1e-3)]),
        ("fuzz.xml", [None; 4]),
    ] {
        let path = std::path::Path::new(name);
        let o = TdmReadOptions {
            sites: sites.clone(),
            radar_sigma: sigma,
            radius_km: 6378.0,
            two_way_range: if name.ends_with(".xml") {
                reentry_fit::ccsds::tdm::TwoWayRange::RoundTrip
            } else {
                reentry_fit::ccsds::tdm::TwoWayRange::Half
            },
        };
        if let Some(t) = check_located(parse_tdm(path, text, &o)) {
            for p in &t.track.points {
                assert!(p.t_s.is_finite());
            }
        }
    }
});
