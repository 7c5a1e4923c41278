//! CCSDS Navigation Data Messages: tracking data in (TDM, CCSDS 503.0-B-2), position
//! tracks in and fitted trajectories out (OEM, CCSDS 502.0-B-3), re-entry predictions
//! out (RDM, CCSDS 508.1-B-1), each in KVN and XML (CCSDS 505.0-B-3).
//!
//! The messages themselves are parsed and serialized by the `ccsds-ndm` crate (its
//! data model follows the standards' keyword tables and the NDM/XML schemas). This
//! module adds what that crate does not do, or does not do as the standards say:
//!
//! - **Where**: its semantic checks, and our own (a participant without coordinates,
//!   `RANGE_UNITS = s`, ...), carry no line number, and its parsed observations do not
//!   remember their line. [`Lines`] indexes the message text once (keyword → line per
//!   segment, data line per observation) so that every error names file:line.
//! - **The XML root element**: it writes `<tdm id=... version=...>` without the
//!   `xmlns:xsi` attribute that 505.0-B-3 §4.3.3 requires and without a schema
//!   location (§4.3.6); [`with_xml_root_attributes`] adds both.
//! - **Epochs**: its `Epoch` is the text as written. [`parse_epoch`] reads the CCSDS
//!   forms (502.0-B-3 §7.5.10: `YYYY-MM-DDThh:mm:ss[.d…][Z]` and
//!   `YYYY-DDDThh:mm:ss[.d…][Z]`) into a hifitime epoch of the message's
//!   `TIME_SYSTEM`, and [`format_epoch`] writes `YYYY-MM-DDThh:mm:ss.fffffffff` (to the
//!   nanosecond, hifitime's resolution).
//!
//! Units of every keyword are those of the standards' tables (km, km/s, deg, km², but
//! m for the RDM's `NOMINAL_IMPACT_ALT`, kg/m² for `BALLISTIC_COEFF`, days for
//! `ORBIT_LIFETIME`); docs/ccsds.md lists what is read and written.

pub mod fit_outputs;
pub mod oem;
pub mod rdm;
pub mod sites;
pub mod tdm;
pub mod text;
pub mod xml;

use std::path::Path;

use hifitime::{Epoch, TimeScale};

use crate::error::InputError;

/// The speed of light in vacuum (km/s), exact by the SI definition of the metre.
pub const SPEED_OF_LIGHT_KM_S: f64 = 299_792.458;

/// Schema location of the NDM/XML schema set written in `xsi:noNamespaceSchemaLocation`
/// (505.0-B-3 §4.3.6, unqualified elements). The 4.0.0 set holds OEM 3.0, TDM 2.0 and
/// RDM 1.0.
pub const NDM_XML_SCHEMA: &str =
    "https://sanaregistry.org/r/ndmxml_unqualified/ndmxml-4.0.0-master-4.0.xsd";

/// KVN (keyword = value lines) or XML.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Encoding {
    /// Keyword-value notation.
    Kvn,
    /// NDM/XML (CCSDS 505.0-B-3).
    Xml,
}

/// The encoding of a message: XML when its first non-blank character is `<`.
pub fn encoding_of(text: &str) -> Encoding {
    if text
        .trim_start_matches('\u{feff}')
        .trim_start()
        .starts_with('<')
    {
        Encoding::Xml
    } else {
        Encoding::Kvn
    }
}

/// The hifitime scale of a CCSDS `TIME_SYSTEM` value this tool reads (UTC, TAI, GPS,
/// TT; 502.0-B-3 annex B, SANA time systems), or None.
pub fn time_scale(name: &str) -> Option<TimeScale> {
    match name.trim().to_ascii_uppercase().as_str() {
        "UTC" => Some(TimeScale::UTC),
        "TAI" => Some(TimeScale::TAI),
        "GPS" => Some(TimeScale::GPST),
        "TT" => Some(TimeScale::TT),
        _ => None,
    }
}

/// Parses a CCSDS epoch (`YYYY-MM-DDThh:mm:ss[.d…][Z]` or `YYYY-DDDThh:mm:ss[.d…][Z]`,
/// 502.0-B-3 §7.5.10, 503.0-B-2 §4.3.9) in the time scale `scale`. Fractions past the
/// nanosecond are rounded to it. A leap second (`:60`) is accepted in UTC only.
pub fn parse_epoch(text: &str, scale: TimeScale) -> Result<Epoch, String> {
    let bad = |why: &str| {
        format!("cannot read {text:?} as a CCSDS epoch such as 2026-12-13T11:15:38.250 ({why})")
    };
    let t = text.trim();
    let t = t.strip_suffix('Z').unwrap_or(t);
    let (date, time) = t.split_once('T').ok_or_else(|| bad("no 'T'"))?;
    let num = |s: &str, what: &str| -> Result<u32, String> {
        if s.is_empty() || !s.bytes().all(|b| b.is_ascii_digit()) {
            return Err(bad(what));
        }
        s.parse::<u32>().map_err(|_| bad(what))
    };
    let mut d = date.split('-');
    let year_s = d.next().ok_or_else(|| bad("no year"))?;
    if year_s.len() != 4 {
        return Err(bad("the year needs four digits"));
    }
    let year = num(year_s, "year")? as i32;
    let (month, day) = match (d.next(), d.next(), d.next()) {
        (Some(m), Some(dd), None) if m.len() == 2 && dd.len() == 2 => {
            (num(m, "month")? as u8, num(dd, "day")? as u8)
        }
        (Some(doy), None, None) if doy.len() == 3 => {
            let doy = num(doy, "day of year")?;
            month_day(year, doy).ok_or_else(|| bad("day of year out of range"))?
        }
        _ => return Err(bad("date is neither YYYY-MM-DD nor YYYY-DDD")),
    };
    let mut hms = time.split(':');
    let (h, mi, s) = match (hms.next(), hms.next(), hms.next(), hms.next()) {
        (Some(h), Some(m), Some(s), None) if h.len() == 2 && m.len() == 2 => (h, m, s),
        _ => return Err(bad("time is not hh:mm:ss")),
    };
    let (sec_s, frac_s) = s.split_once('.').unwrap_or((s, ""));
    if sec_s.len() != 2 {
        return Err(bad("seconds need two digits"));
    }
    let second = num(sec_s, "seconds")?;
    if !frac_s.is_empty() && !frac_s.bytes().all(|b| b.is_ascii_digit()) {
        return Err(bad("fraction of a second"));
    }
    // Nanoseconds, rounded from the digits given.
    let mut nanos: u64 = 0;
    for (i, b) in frac_s.bytes().enumerate() {
        let digit = (b - b'0') as u64;
        if i < 9 {
            nanos = nanos * 10 + digit;
        } else if i == 9 {
            if digit >= 5 {
                nanos += 1;
            }
            break;
        }
    }
    for _ in frac_s.len()..9 {
        nanos *= 10;
    }
    let (mut second, mut carry) = (second, 0.0);
    if nanos >= 1_000_000_000 {
        // .9999999999 rounded up: add the second after building the epoch.
        nanos = 0;
        carry = 1.0;
    }
    if second == 60 && scale != TimeScale::UTC {
        return Err(bad("a leap second exists in UTC only"));
    }
    if second > 60 {
        second = 99; // refused below
    }
    let (hour, minute) = (num(h, "hour")? as u8, num(mi, "minute")? as u8);
    let e = if second == 60 {
        // hifitime would read :60 as :59 (one second early): crate::utc counts it.
        crate::utc::leap_second_epoch(year, month, day, hour, minute, nanos as u32)
            .map_err(|e| bad(&e))?
    } else {
        Epoch::maybe_from_gregorian(
            year,
            month,
            day,
            hour,
            minute,
            second as u8,
            nanos as u32,
            scale,
        )
        .map_err(|e| bad(&e.to_string()))?
    };
    Ok(if carry > 0.0 { epoch_plus(e, carry) } else { e })
}

/// Month and day of day-of-year `doy` (1-based) in `year`.
fn month_day(year: i32, doy: u32) -> Option<(u8, u8)> {
    let leap = (year % 4 == 0 && year % 100 != 0) || year % 400 == 0;
    let lengths = [
        31,
        if leap { 29 } else { 28 },
        31,
        30,
        31,
        30,
        31,
        31,
        30,
        31,
        30,
        31,
    ];
    let mut left = doy;
    if left == 0 {
        return None;
    }
    for (m, &len) in lengths.iter().enumerate() {
        if left <= len {
            return Some((m as u8 + 1, left as u8));
        }
        left -= len;
    }
    None
}

/// Writes `e` in `scale` as a CCSDS epoch `YYYY-MM-DDThh:mm:ss.fffffffff` (no zone
/// letter: the message's `TIME_SYSTEM` names the scale).
pub fn format_epoch(e: Epoch, scale: TimeScale) -> String {
    let (y, mo, d, h, mi, s, ns) = if scale == TimeScale::UTC {
        crate::utc::utc_gregorian(e) // second 60 inside a leap second
    } else {
        e.to_gregorian(scale)
    };
    format!("{y:04}-{mo:02}-{d:02}T{h:02}:{mi:02}:{s:02}.{ns:09}")
}

pub use crate::utc::epoch_plus;

/// SI seconds from `from` to `to`.
pub fn seconds_between(from: Epoch, to: Epoch) -> f64 {
    (to.to_time_scale(TimeScale::TAI) - from.to_time_scale(TimeScale::TAI)).to_seconds()
}

/// The epoch of an ISO-8601 UTC text as the track keeps it (`epoch_utc`); in TAI
/// inside a leap second ([`crate::utc`]).
pub fn epoch_from_track(text: &str) -> Result<Epoch, String> {
    crate::utc::parse_iso(text)
        .map_err(|e| format!("cannot read {text:?} as an ISO-8601 UTC time ({e})"))
}

/// The ISO-8601 UTC text (`…Z`) the track keeps as its `epoch_utc`.
pub fn track_epoch_text(e: Epoch) -> String {
    crate::utc::iso_text(e)
}

/// Longest line of a KVN message (502.0-B-3 §7.4.6, 503.0-B-2 §4.2.2, 508.1-B-1:
/// 254 characters).
pub const MAX_KVN_LINE: usize = 254;

/// `kvn` with every `COMMENT` line longer than [`MAX_KVN_LINE`] split at blanks into
/// several `COMMENT` lines (the crate writes a comment as one line, however long).
/// Other lines are left as they are: no keyword and value this tool writes comes near
/// the limit, which a test checks.
pub fn with_kvn_comments_wrapped(kvn: &str) -> String {
    let mut out = String::with_capacity(kvn.len() + 64);
    for line in kvn.split_inclusive('\n') {
        let body = line.trim_end_matches(['\n', '\r']);
        let indent_len = body.len() - body.trim_start().len();
        let (indent, rest) = body.split_at(indent_len);
        let Some(text) = rest.strip_prefix("COMMENT") else {
            out.push_str(line);
            continue;
        };
        if body.chars().count() <= MAX_KVN_LINE {
            out.push_str(line);
            continue;
        }
        let lead = format!("{indent}COMMENT ");
        let room = MAX_KVN_LINE - lead.chars().count();
        let mut current = String::new();
        for word in text.split_whitespace() {
            // A word longer than a line is cut (URLs, hashes).
            let mut word = word.to_string();
            while word.chars().count() > room {
                let cut: String = word.chars().take(room).collect();
                word = word.chars().skip(room).collect();
                if !current.is_empty() {
                    out.push_str(&format!("{lead}{current}\n"));
                    current.clear();
                }
                out.push_str(&format!("{lead}{cut}\n"));
            }
            if !current.is_empty() && current.chars().count() + 1 + word.chars().count() > room {
                out.push_str(&format!("{lead}{current}\n"));
                current.clear();
            }
            if !current.is_empty() {
                current.push(' ');
            }
            current.push_str(&word);
        }
        if !current.is_empty() {
            out.push_str(&format!("{lead}{current}\n"));
        }
    }
    out
}

/// Adds the root attributes 505.0-B-3 §4.3.3 and §4.3.6 ask for
/// (`xmlns:xsi="http://www.w3.org/2001/XMLSchema-instance"` and
/// `xsi:noNamespaceSchemaLocation`) to the root element `root` of `xml`, which
/// `ccsds-ndm` writes without them, and breaks the one-line document into one
/// element per line so that a reader's messages can point at a line.
pub fn with_xml_root_attributes(xml: &str, root: &str) -> String {
    let open = format!("<{root} ");
    let attrs = format!(
        "<{root} xmlns:xsi=\"http://www.w3.org/2001/XMLSchema-instance\" xsi:noNamespaceSchemaLocation=\"{NDM_XML_SCHEMA}\" "
    );
    let fixed = if xml.contains("xmlns:xsi") {
        xml.to_string()
    } else {
        xml.replacen(&open, &attrs, 1)
    };
    // One element per line: a newline before every start tag that follows an end
    // tag or another start tag (text content is never split).
    let mut out = String::with_capacity(fixed.len() + fixed.len() / 8);
    let mut prev = '\0';
    for c in fixed.chars() {
        if c == '<' && prev == '>' {
            out.push('\n');
        }
        out.push(c);
        prev = c;
    }
    if !out.ends_with('\n') {
        out.push('\n');
    }
    out
}

/// An error of the `ccsds-ndm` parser as an [`InputError`] naming the file and, where
/// it knows it (KVN syntax) or our index finds it, the line.
pub fn ndm_error(path: &Path, text: &str, e: &ccsds_ndm::error::CcsdsNdmError) -> InputError {
    if let Some(k) = e.as_kvn_parse_error() {
        let what = if k.message.is_empty() {
            k.contexts.join(": ")
        } else if k.contexts.is_empty() {
            k.message.clone()
        } else {
            format!("{} ({})", k.message, k.contexts.join(": "))
        };
        // The parser may say nothing about what it expected (found by the fuzzer).
        let what = if what.trim().is_empty() {
            "the message does not parse here (expected KEYWORD = value, in the standard's order)"
                .to_string()
        } else {
            what
        };
        // Name the keyword of the line when the parser does not ("Invalid float").
        let key = text
            .lines()
            .nth(k.line.saturating_sub(1))
            .and_then(|l| l.split(['=', ' ']).next())
            .filter(|key| !key.is_empty() && !what.contains(*key))
            .map(str::to_string);
        let what = match key {
            Some(key) => format!("{key}: {what}"),
            None => what,
        };
        return InputError::at_line(path, k.line, Some(k.column), what);
    }
    // Its value and validation errors name the keyword ("... for field 'KEY'",
    // "Missing required field: KEY ..."): point at the keyword's first line.
    let msg = e.to_string();
    let key = msg
        .split_once("field '")
        .and_then(|(_, rest)| rest.split_once('\''))
        .map(|(k, _)| k.to_string());
    if let Some(key) = key {
        let found = text.lines().position(|l| {
            let l = l.trim_start();
            l.strip_prefix(key.as_str())
                .is_some_and(|r| r.starts_with([' ', '=', '\t']))
                || l.starts_with(&format!("<{key}>"))
        });
        if let Some(i) = found {
            return InputError::at_line(path, i + 1, None, msg);
        }
    }
    if let Some(e) = missing_required(path, text, &msg) {
        return e;
    }
    // serde's XML errors: "missing field `X`" (the first element of a kind that
    // should hold X and does not), "... out of range: V ..." (the element holding V).
    if encoding_of(text) == Encoding::Xml {
        if let Some(field) = msg
            .split_once("missing field `")
            .and_then(|(_, r)| r.split_once('`'))
            .map(|(f, _)| f.to_string())
        {
            if let Some((line, parent)) = xml::locate_missing(text, &field) {
                return InputError::at_line(
                    path,
                    line,
                    None,
                    format!("<{parent}> has no <{field}>, which it needs ({msg})"),
                );
            }
        }
        if let Some(value) = msg
            .split_once("out of range: ")
            .and_then(|(_, r)| r.split_whitespace().next())
        {
            if let Some((line, name)) = xml::locate_value(text, value) {
                return InputError::at_line(path, line, None, format!("<{name}>{value}: {msg}"));
            }
        }
    }
    // Other errors quote the value that failed ('...' or "..."): the first line
    // holding it (found by the fuzzer: an epoch or a number without a line).
    for quote in ['\'', '"'] {
        for value in msg.split(quote).skip(1).step_by(2) {
            if value.trim().is_empty() {
                continue;
            }
            if encoding_of(text) == Encoding::Xml {
                if let Some((line, name)) = xml::locate_value(text, value) {
                    return InputError::at_line(path, line, None, format!("<{name}>: {msg}"));
                }
            }
            if let Some(i) = text.lines().position(|l| l.contains(value)) {
                return InputError::at_line(path, i + 1, None, msg);
            }
        }
    }
    InputError::whole_file(path, format!("{msg} (the parser does not say where)"))
}

/// The crate's "Missing required field: X ... in block B" placed: the header's first
/// line, or the first metadata block that needs X ("required when K=V": only those
/// saying K = V) and lacks it; XML through [`xml::locate_missing`].
fn missing_required(path: &Path, text: &str, msg: &str) -> Option<InputError> {
    let field = msg
        .split_once("Missing required field: ")
        .and_then(|(_, r)| r.split_whitespace().next())
        .map(|f| f.trim_end_matches([',', '.']).to_string())?;
    let what = format!("{field} is missing: {msg}");
    // "(required when K=V)": only blocks that say K = V need it.
    let when = msg
        .split_once("required when ")
        .and_then(|(_, r)| r.split_once('='))
        .map(|(k, v)| {
            let v: String = v
                .chars()
                .take_while(|c| c.is_ascii_alphanumeric() || *c == '_')
                .collect();
            (k.trim().to_ascii_uppercase(), v.to_ascii_uppercase())
        });
    if encoding_of(text) == Encoding::Xml {
        let (line, parent) = xml::locate_missing(text, &field)?;
        return Some(InputError::at_line(
            path,
            line,
            None,
            format!("<{parent}>: {what}"),
        ));
    }
    if msg.contains("in block") && msg.contains("Header") {
        // The header: the message's first keyword line.
        let first = text
            .lines()
            .position(|l| !l.trim().is_empty())
            .map_or(1, |i| i + 1);
        return Some(InputError::at_line(
            path,
            first,
            None,
            format!("the header: {what}"),
        ));
    }
    let mut start: Option<usize> = None;
    let (mut has, mut applies) = (false, when.is_none());
    for (i, l) in text.lines().enumerate() {
        let (key, value) = l.split_once('=').unwrap_or((l, ""));
        let key = key.trim().to_ascii_uppercase();
        match key.as_str() {
            "META_START" => {
                start = Some(i + 1);
                has = false;
                applies = when.is_none();
            }
            "META_STOP" => {
                if let (Some(s), false, true) = (start, has, applies) {
                    return Some(InputError::at_line(
                        path,
                        s,
                        None,
                        format!("the metadata block here: {what}"),
                    ));
                }
                start = None;
            }
            k if k == field => has = true,
            k => {
                if let Some((wk, wv)) = &when {
                    if k == wk && value.trim().eq_ignore_ascii_case(wv) {
                        applies = true;
                    }
                }
            }
        }
    }
    None
}

/// Lines of one segment of a message: where each metadata keyword stands, and the
/// line of every data entry, in order (the `ccsds-ndm` crate's observations and
/// states are in the same order).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct SegmentLines {
    /// Line of the segment's start (`META_START`, or `<segment>`).
    pub start: usize,
    /// (keyword, line) of the metadata entries.
    pub meta: Vec<(String, usize)>,
    /// (keyword, line) of the data entries (TDM observations, OEM states; an XML
    /// `<observation>` or `<stateVector>` element's line).
    pub data: Vec<(String, usize)>,
    /// Lines of the OEM covariance blocks (`EPOCH` lines, or `<covarianceMatrix>`).
    pub covariance: Vec<usize>,
}

impl SegmentLines {
    /// Line of metadata keyword `key` in this segment (its start if absent).
    pub fn meta_line(&self, key: &str) -> usize {
        self.meta
            .iter()
            .find(|(k, _)| k.eq_ignore_ascii_case(key))
            .map_or(self.start, |&(_, l)| l)
    }
}

/// Where the parts of a message stand in its text (1-based lines).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct Lines {
    /// The segments, in order.
    pub segments: Vec<SegmentLines>,
}

impl Lines {
    /// Indexes `text` (KVN or XML).
    pub fn index(text: &str) -> Lines {
        match encoding_of(text) {
            Encoding::Kvn => index_kvn(text),
            Encoding::Xml => index_xml(text),
        }
    }

    /// Line of metadata keyword `key` of segment `seg` (0 if unknown).
    pub fn meta(&self, seg: usize, key: &str) -> usize {
        self.segments.get(seg).map_or(0, |s| s.meta_line(key))
    }

    /// Line of data entry `i` of segment `seg` (0 if unknown).
    pub fn data(&self, seg: usize, i: usize) -> usize {
        self.segments
            .get(seg)
            .and_then(|s| s.data.get(i))
            .map_or(0, |&(_, l)| l)
    }
}

fn index_kvn(text: &str) -> Lines {
    let mut lines = Lines::default();
    #[derive(PartialEq)]
    enum In {
        Header,
        Meta,
        Data,
        Covariance,
    }
    let mut state = In::Header;
    for (i, raw) in text.lines().enumerate() {
        let line = i + 1;
        let l = raw.trim_start_matches('\u{feff}').trim();
        if l.is_empty() || l.starts_with("COMMENT") {
            continue;
        }
        let key = l
            .split(|c: char| c == '=' || c.is_whitespace())
            .next()
            .unwrap_or("")
            .to_ascii_uppercase();
        match key.as_str() {
            "META_START" => {
                lines.segments.push(SegmentLines {
                    start: line,
                    ..SegmentLines::default()
                });
                state = In::Meta;
                continue;
            }
            "META_STOP" => {
                state = In::Data;
                continue;
            }
            "DATA_START" | "DATA_STOP" | "COVARIANCE_STOP" => {
                if key == "COVARIANCE_STOP" {
                    state = In::Data;
                }
                continue;
            }
            "COVARIANCE_START" => {
                state = In::Covariance;
                continue;
            }
            _ => {}
        }
        let Some(seg) = lines.segments.last_mut() else {
            continue;
        };
        match state {
            In::Header => {}
            In::Meta => seg.meta.push((key, line)),
            In::Data => seg.data.push((key, line)),
            In::Covariance => {
                if key == "EPOCH" {
                    seg.covariance.push(line);
                }
            }
        }
    }
    lines
}

fn index_xml(text: &str) -> Lines {
    use quick_xml::events::Event;
    let mut lines = Lines::default();
    let mut reader = quick_xml::Reader::from_str(text);
    let line_at = |pos: usize| crate::error::line_column(text, pos).0;
    let mut in_meta = false;
    let mut in_data = false;
    let mut depth_in_data = 0usize;
    loop {
        let pos = reader.buffer_position() as usize;
        match reader.read_event() {
            Ok(Event::Start(e)) | Ok(Event::Empty(e)) => {
                let name = String::from_utf8_lossy(e.local_name().as_ref()).to_string();
                // The tag starts at the first '<' at or after `pos`.
                let at = text[pos.min(text.len())..]
                    .find('<')
                    .map_or(pos, |k| pos + k);
                let line = line_at(at);
                match name.as_str() {
                    "segment" => lines.segments.push(SegmentLines {
                        start: line,
                        ..SegmentLines::default()
                    }),
                    "metadata" => in_meta = true,
                    "data" => {
                        in_data = true;
                        depth_in_data = 0;
                    }
                    _ => {
                        if let Some(seg) = lines.segments.last_mut() {
                            if in_meta {
                                seg.meta.push((name.to_ascii_uppercase(), line));
                            } else if in_data {
                                if depth_in_data == 0 {
                                    match name.as_str() {
                                        "observation" | "stateVector" => {
                                            seg.data.push((name.clone(), line))
                                        }
                                        "covarianceMatrix" => seg.covariance.push(line),
                                        _ => {}
                                    }
                                }
                                depth_in_data += 1;
                            }
                        }
                    }
                }
            }
            Ok(Event::End(e)) => {
                let name = String::from_utf8_lossy(e.local_name().as_ref()).to_string();
                match name.as_str() {
                    "metadata" => in_meta = false,
                    "data" => in_data = false,
                    _ => {
                        if in_data {
                            depth_in_data = depth_in_data.saturating_sub(1);
                        }
                    }
                }
            }
            Ok(Event::Eof) | Err(_) => break,
            _ => {}
        }
    }
    lines
}

/// Checks that `text` is well-formed XML, so that a syntax error names its line
/// (the `ccsds-ndm` crate's XML errors carry no position).
pub fn check_xml_syntax(path: &Path, text: &str) -> Result<(), InputError> {
    use quick_xml::events::Event;
    let mut reader = quick_xml::Reader::from_str(text);
    reader.config_mut().check_end_names = true;
    loop {
        match reader.read_event() {
            Ok(Event::Eof) => return Ok(()),
            Ok(_) => {}
            Err(e) => {
                let pos = reader.error_position() as usize;
                return Err(InputError::at_offset(
                    path,
                    text,
                    pos,
                    format!("malformed XML: {e}"),
                ));
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn epochs_parse_in_both_calendar_forms_and_round_trip() {
        let a = parse_epoch("2026-12-13T11:15:38.250", TimeScale::UTC).unwrap();
        let b = parse_epoch("2026-347T11:15:38.25Z", TimeScale::UTC).unwrap();
        assert_eq!(a, b);
        assert_eq!(
            format_epoch(a, TimeScale::UTC),
            "2026-12-13T11:15:38.250000000"
        );
        let c = parse_epoch("2026-12-13T11:15:38.1234567894", TimeScale::TAI).unwrap();
        assert_eq!(
            format_epoch(c, TimeScale::TAI),
            "2026-12-13T11:15:38.123456789"
        );
        let d = parse_epoch("2026-12-13T11:15:38.1234567895", TimeScale::TAI).unwrap();
        assert_eq!(
            format_epoch(d, TimeScale::TAI),
            "2026-12-13T11:15:38.123456790"
        );
        // UTC and TAI differ by the leap seconds (37 s since 2017).
        let u = parse_epoch("2020-01-01T00:00:00", TimeScale::UTC).unwrap();
        let t = parse_epoch("2020-01-01T00:00:37", TimeScale::TAI).unwrap();
        assert!(seconds_between(u, t).abs() < 1e-9);
        for bad in [
            "2026-12-13 11:15:38",
            "26-12-13T11:15:38",
            "2026-13-13T11:15:38",
            "2026-12-13T11:15",
            "2026-366T00:00:00",
            "2026-12-13T11:15:3x",
            "2026-12-13T23:59:60.5",
        ] {
            let scale = if bad.ends_with("60.5") {
                TimeScale::TAI
            } else {
                TimeScale::UTC
            };
            assert!(parse_epoch(bad, scale).is_err(), "{bad}");
        }
    }

    #[test]
    fn kvn_lines_are_indexed_per_segment() {
        let text = "CCSDS_TDM_VERS = 2.0\nMETA_START\nTIME_SYSTEM = UTC\nPARTICIPANT_1 = A\nMETA_STOP\nDATA_START\nCOMMENT x\nRANGE = 2026-01-01T00:00:00 1\n\nANGLE_1 = 2026-01-01T00:00:00 2\nDATA_STOP\nMETA_START\nTIME_SYSTEM = TAI\nMETA_STOP\nDATA_START\nRANGE = 2026-01-01T00:00:00 1\nDATA_STOP\n";
        let l = Lines::index(text);
        assert_eq!(l.segments.len(), 2);
        assert_eq!(l.meta(0, "PARTICIPANT_1"), 4);
        assert_eq!(l.data(0, 1), 10);
        assert_eq!(l.meta(1, "TIME_SYSTEM"), 13);
        assert_eq!(l.data(1, 0), 16);
    }

    #[test]
    fn xml_root_gets_the_schema_instance_namespace() {
        let x = with_xml_root_attributes(
            "<?xml version=\"1.0\" encoding=\"UTF-8\"?><tdm id=\"CCSDS_TDM_VERS\" version=\"2.0\"><header></header></tdm>",
            "tdm",
        );
        assert!(x.contains("<tdm xmlns:xsi=\"http://www.w3.org/2001/XMLSchema-instance\" xsi:noNamespaceSchemaLocation="));
        assert_eq!(x.lines().count(), 5);
        let l = Lines::index("<tdm>\n<body>\n<segment>\n<metadata>\n<TIME_SYSTEM>UTC</TIME_SYSTEM>\n</metadata>\n<data>\n<observation>\n<EPOCH>x</EPOCH>\n<RANGE>1</RANGE>\n</observation>\n</data>\n</segment>\n</body>\n</tdm>\n");
        assert_eq!(l.meta(0, "TIME_SYSTEM"), 5);
        assert_eq!(l.data(0, 0), 8);
    }
}
