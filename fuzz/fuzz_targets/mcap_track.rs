//! The MCAP track reader (`mcap_track::read_track`) and the damage walk over any
//! bytes: never a panic, errors located (a byte offset, a message).
#![no_main]
use libfuzzer_sys::fuzz_target;
use reentry_fit::io::mcap_track;
use reentry_fit_fuzz::{check_located, temp_file};

fuzz_target!(|data: &[u8]| {
    let _ = mcap_track::find_damage(data);
    let _ = mcap_track::find_index_damage(data);
    let (_topics, _damage) = mcap_track::read_all(data);
    let _ = mcap_track::log_time_origin_s(data);
    let path = temp_file("mcap", data);
    if let Some(t) = check_located(mcap_track::read_track(&path)) {
        assert!(!t.points.is_empty());
        for w in t.points.windows(2) {
            assert!(w[1].t_s > w[0].t_s, "times not increasing");
        }
        for p in &t.points {
            assert!(p.lat_rad.is_finite() && p.lon_rad.is_finite() && p.alt_km.is_finite());
        }
    }
});
