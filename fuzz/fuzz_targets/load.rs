//! `track::load` of any bytes (the reader chosen by the content: CSV, MCAP, TDM,
//! OEM, or a refusal): never a panic, a bad input's error located, every point
//! finite, times increasing.
#![no_main]
use libfuzzer_sys::fuzz_target;
use reentry_fit::error::Error;
use reentry_fit::track::{load, LoadOptions, Source};
use reentry_fit_fuzz::check_located;

fuzz_target!(|data: &[u8]| {
    let name = std::path::Path::new("fuzz.bin");
    let loaded = match load(Source::bytes(name, data), &LoadOptions::default()) {
        Ok(l) => l,
        Err(Error::Input(e)) => {
            check_located::<()>(Err(e));
            return;
        }
        // An option that does not apply to what the bytes turned out to be.
        Err(Error::Usage(m)) => {
            assert!(!m.is_empty());
            return;
        }
        Err(e) => panic!("not bad input: {e}"),
    };
    let t = &loaded.track;
    assert!(!t.points.is_empty());
    assert_eq!(t.datum, Some(loaded.datum));
    assert!(t.datum_reason.is_some());
    for w in t.points.windows(2) {
        assert!(w[1].t_s >= w[0].t_s, "times not in order");
    }
    for p in &t.points {
        assert!(p.t_s.is_finite() && p.lat_rad.is_finite() && p.lon_rad.is_finite());
        assert!(p.alt_km.is_finite());
    }
});
