//! UTC times as text, in and out, with leap seconds.
//!
//! hifitime (the time library) counts leap seconds in its UTC–TAI offsets, so an
//! interval across 2016-12-31T23:59:60 is 1 SI second longer than its calendar
//! difference. But its calendar forms cannot name the leap second itself: it reads
//! `23:59:60.69` as `23:59:59.69` (one second early), and it writes an instant's UTC
//! fields one second early over the TAI − UTC seconds before a leap second and
//! through it (the leap second as `23:59:59.x`, the text of the instant a second
//! before). These functions mend both ends, so that every UTC time the tool reads or
//! writes (CCSDS epochs, a track's `epoch_utc` and `time_utc`, the report's times) is
//! the instant it names. An instant inside a leap second is kept as a TAI epoch: in
//! hifitime's UTC scale it would fall back one second. Hand-written because the
//! calendar–leap-second gap is the whole of it: hifitime does the arithmetic.

use std::str::FromStr;

use hifitime::{Duration, Epoch, TimeScale};

/// True if UTC second 60 exists at the end of the UTC day `year-month-day` (the day
/// from 23:59:59 to the next day's 00:00:00 lasts 2 SI seconds in hifitime's table).
pub fn has_leap_second(year: i32, month: u8, day: u8) -> bool {
    let Ok(last) = Epoch::maybe_from_gregorian(year, month, day, 23, 59, 59, 0, TimeScale::UTC)
    else {
        return false;
    };
    let next = last + Duration::from_seconds(86_400.0);
    let (y, m, d, ..) = next.to_gregorian(TimeScale::UTC);
    let Ok(midnight) = Epoch::maybe_from_gregorian(y, m, d, 0, 0, 0, 0, TimeScale::UTC) else {
        return false;
    };
    let span =
        (midnight.to_time_scale(TimeScale::TAI) - last.to_time_scale(TimeScale::TAI)).to_seconds();
    span > 1.5
}

/// The UTC instant `hh:mm:60.nanos` of `year-month-day`, which must end with a leap
/// second: one SI second after `23:59:59.nanos`.
pub fn leap_second_epoch(
    year: i32,
    month: u8,
    day: u8,
    hour: u8,
    minute: u8,
    nanos: u32,
) -> Result<Epoch, String> {
    if hour != 23 || minute != 59 || !has_leap_second(year, month, day) {
        return Err(format!(
            "{year:04}-{month:02}-{day:02}T{hour:02}:{minute:02}:60 is not a leap second \
             (UTC second 60 exists only at 23:59:60 of the days that end with one)"
        ));
    }
    let before = Epoch::maybe_from_gregorian(year, month, day, 23, 59, 59, nanos, TimeScale::UTC)
        .map_err(|e| e.to_string())?;
    // Kept in TAI: a hifitime epoch in the UTC scale cannot hold a leap second
    // (converted to UTC it falls back to 23:59:59.x).
    Ok(before.to_time_scale(TimeScale::TAI) + Duration::from_seconds(1.0))
}

/// True if `e` falls inside a leap second (UTC 23:59:60.x).
pub fn in_leap_second(e: Epoch) -> bool {
    utc_gregorian(e).5 == 60
}

/// UTC calendar fields of `e` (year, month, day, hour, minute, second, nanosecond),
/// with second 60 inside a leap second.
///
/// hifitime's own conversion from an instant to UTC fields takes the new offset early:
/// over the TAI − UTC seconds before a leap second (from 23:59:24 on 2016-12-31) it
/// writes one second less (…:58.x for 23:59:59.x, …:59.x for the leap second). Its calendar
/// constructor is right, so the fields are checked by building them back and
/// moved by the whole second they miss.
pub fn utc_gregorian(e: Epoch) -> (i32, u8, u8, u8, u8, u8, u32) {
    let g = e.to_gregorian(TimeScale::UTC);
    let (y, mo, d, h, mi, s, ns) = g;
    let Ok(named) = Epoch::maybe_from_gregorian(y, mo, d, h, mi, s, ns, TimeScale::UTC) else {
        return g;
    };
    let miss = (e.to_time_scale(TimeScale::TAI) - named.to_time_scale(TimeScale::TAI))
        .to_seconds()
        .round();
    if miss == 1.0 {
        if s < 59 {
            return (y, mo, d, h, mi, s + 1, ns);
        }
        if h == 23 && mi == 59 && has_leap_second(y, mo, d) {
            return (y, mo, d, h, mi, 60, ns);
        }
    } else if miss == -1.0 && s > 0 {
        return (y, mo, d, h, mi, s - 1, ns);
    }
    g
}

/// ISO-8601 UTC text of `e` as hifitime writes it, with a `Z` (the nanoseconds when
/// not zero; `2016-12-31T23:59:60.500000000Z` inside a leap second).
pub fn iso_text(e: Epoch) -> String {
    let (y, mo, d, h, mi, s, ns) = utc_gregorian(e);
    if ns == 0 {
        format!("{y:04}-{mo:02}-{d:02}T{h:02}:{mi:02}:{s:02}Z")
    } else {
        format!("{y:04}-{mo:02}-{d:02}T{h:02}:{mi:02}:{s:02}.{ns:09}Z")
    }
}

/// Parses an ISO-8601 time (UTC unless it names another scale or an offset) with
/// hifitime, reading a leap second `…T23:59:60[.f]` as the instant it names.
pub fn parse_iso(text: &str) -> Result<Epoch, String> {
    let t = text.trim();
    if let Some((date, rest)) = t.split_once('T') {
        let b = rest.as_bytes();
        if b.len() >= 8 && b[..8].is_ascii() && b[2] == b':' && b[5] == b':' && &b[6..8] == b"60" {
            // Only the plain UTC forms: `…:60`, `…:60.f`, with an optional Z or " UTC".
            let after = &rest[8..];
            let frac = after
                .trim_end_matches(" UTC")
                .trim_end_matches('Z')
                .trim_end_matches('z');
            let digits = frac.strip_prefix('.').unwrap_or(frac);
            let hour = rest[0..2].parse::<u8>();
            let minute = rest[3..5].parse::<u8>();
            if let (true, true, Ok(hour), Ok(minute)) = (
                frac.is_empty() || frac.starts_with('.'),
                digits.bytes().all(|b| b.is_ascii_digit()),
                hour,
                minute,
            ) {
                let day =
                    Epoch::from_str(&format!("{date}T00:00:00Z")).map_err(|e| format!("{e}"))?;
                let (y, mo, d, ..) = day.to_gregorian(TimeScale::UTC);
                let mut nanos: u64 = 0;
                for (i, b) in digits.bytes().take(9).enumerate() {
                    nanos += (b - b'0') as u64 * 10u64.pow(8 - i as u32);
                }
                return leap_second_epoch(y, mo, d, hour, minute, nanos as u32);
            }
            return Err(format!(
                "{t:?}: second 60 is read only as a UTC leap second (…T23:59:60[.f][Z])"
            ));
        }
    }
    Epoch::from_str(t).map_err(|e| e.to_string())
}

/// `e` plus `t_s` SI seconds, in TAI (so that leap seconds are counted, and an
/// instant inside one is kept: in hifitime's UTC scale it would fall back a second).
pub fn epoch_plus(e: Epoch, t_s: f64) -> Epoch {
    e.to_time_scale(TimeScale::TAI) + Duration::from_seconds(t_s)
}

#[cfg(test)]
mod tests {
    use super::*;

    fn tai_seconds(a: Epoch, b: Epoch) -> f64 {
        (b.to_time_scale(TimeScale::TAI) - a.to_time_scale(TimeScale::TAI)).to_seconds()
    }

    #[test]
    fn leap_seconds_of_2008_and_2016_are_read_and_written_as_second_60() {
        for (y, text) in [
            (2008, "2008-12-31T23:59:60.690000000Z"),
            (2016, "2016-12-31T23:59:60.690000000Z"),
        ] {
            assert!(has_leap_second(y, 12, 31));
            assert!(!has_leap_second(y, 12, 30));
            let e = parse_iso(text).unwrap();
            let midnight = parse_iso(&format!("{}-01-01T00:00:00Z", y + 1)).unwrap();
            let before = parse_iso(&format!("{y}-12-31T23:59:59Z")).unwrap();
            // 0.31 s before midnight, 1.69 s after 23:59:59 (hifitime alone: 1.31, 0.69).
            assert!((tai_seconds(e, midnight) - 0.31).abs() < 1e-9);
            assert!((tai_seconds(before, e) - 1.69).abs() < 1e-9);
            assert!(in_leap_second(e));
            assert!(!in_leap_second(before));
            // The second before the leap second, which hifitime alone writes as :58.
            let b = before.to_time_scale(TimeScale::TAI) + Duration::from_seconds(0.69);
            assert_eq!(iso_text(b), format!("{y}-12-31T23:59:59.690000000Z"));
            assert_eq!(iso_text(e), text);
            assert_eq!(utc_gregorian(e).5, 60);
            // An interval across the leap second counts it.
            let later = before.to_time_scale(TimeScale::TAI) + Duration::from_seconds(2.5);
            assert_eq!(
                iso_text(later.to_time_scale(TimeScale::UTC)),
                format!("{}-01-01T00:00:00.500000000Z", y + 1)
            );
        }
        assert!(parse_iso("2015-12-31T23:59:60Z").is_err());
        // Not a panic on a multi-byte character where the seconds are (the review).
        assert!(parse_iso("2016-12-31T23:59:6\u{e9}").is_err());
        // hifitime's own UTC fields are off for TAI - UTC seconds before a leap
        // second (from 23:59:24 in 2016): written right all through.
        for s in [
            "23:59:23.500000000",
            "23:59:24.500000000",
            "23:59:30.500000000",
            "23:59:58.250000000",
            "23:59:59.750000000",
        ] {
            let text = format!("2016-12-31T{s}Z");
            assert_eq!(iso_text(parse_iso(&text).unwrap()), text);
            let t = parse_iso(&text).unwrap().to_time_scale(TimeScale::TAI);
            assert_eq!(iso_text(t), text);
        }
        assert!(parse_iso("2016-12-31T12:59:60Z").is_err());
        assert_eq!(
            iso_text(parse_iso("2026-12-13T11:15:38.25Z").unwrap()),
            "2026-12-13T11:15:38.250000000Z"
        );
    }
}
