//! The CCSDS OEM reader (`ccsds::oem::parse_oem`, KVN and XML): never a panic,
//! errors located.
#![no_main]
use libfuzzer_sys::fuzz_target;
use reentry_fit::ccsds::oem;
use reentry_fit_fuzz::check_located;

fuzz_target!(|data: &[u8]| {
    let Ok(text) = std::str::from_utf8(data) else {
        return;
    };
    for name in ["fuzz.oem", "fuzz.xml"] {
        let path = std::path::Path::new(name);
        if let Some(t) = check_located(oem::parse_oem(path, text, 6378.0)) {
            for p in &t.track.points {
                assert!(p.t_s.is_finite() && p.lat_rad.is_finite());
            }
        }
    }
});
