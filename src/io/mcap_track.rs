//! Reading MCAP logs: where a file is damaged (byte offset), the messages of a typed
//! channel (`crate::messages`), and the observed track of a `/track/observed`
//! channel of `foxglove.LocationFix` messages, with the radar measurements of
//! `/track/radar` when the track is a radar track.
//!
//! The mcap crate reads records but its errors carry no file offset, so the damage
//! locator walks the top-level records itself: each is an opcode byte, a u64 length
//! and a body (MCAP spec, "Records"); a chunk's body carries the CRC-32 of its
//! records, checked here for uncompressed chunks (the ones this crate writes). The
//! Data End record carries the CRC-32 of the whole data section and the Footer that
//! of the summary section (MCAP spec, "Data End", "Footer"): both are checked too
//! (a stored 0 means "not computed"). Damage in the data section stops reading
//! there; damage in the summary section (the index: schemas and channels repeated,
//! chunk indexes, statistics) is reported as such, since the messages themselves are
//! read from the data section, which its own CRC vouches for.

use std::collections::BTreeMap;
use std::path::Path;

use mcap::MessageStream;

use crate::error::InputError;
use crate::limits::{self, PositionFix, Quantity, RadarFix, Refused};
use crate::messages::foxglove::PositionCovarianceType;
use crate::messages::{
    decode_all, BadMessage, Channel, Message, RadarMeasurement, OBSERVED, RADAR,
};
use crate::track::options::LoadOptions;
use crate::track::types::{datum_in_force, Format, Geodetic, Observation, Track};

/// The MCAP magic that opens and closes a file.
pub const MAGIC: &[u8; 8] = b"\x89MCAP0\r\n";
const OP_FOOTER: u8 = 0x02;
const OP_CHUNK: u8 = 0x06;
const OP_ATTACHMENT: u8 = 0x09;
const OP_DATA_END: u8 = 0x0F;

/// Where and how a file is damaged.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Damage {
    /// Byte offset of the first bad record.
    pub offset: u64,
    /// What is wrong there.
    pub what: String,
}

fn u64_at(buf: &[u8], at: usize) -> Option<u64> {
    buf.get(at..at + 8)
        .map(|b| u64::from_le_bytes(b.try_into().expect("8 bytes")))
}

fn u32_at(buf: &[u8], at: usize) -> Option<u32> {
    buf.get(at..at + 4)
        .map(|b| u32::from_le_bytes(b.try_into().expect("4 bytes")))
}

/// Checks an Attachment record's body holds what its header says: log_time,
/// create_time (2 × u64), name and media_type (u32-prefixed strings), data (u64-
/// prefixed), crc (u32). The mcap crate slices the body by these lengths and
/// panics on an attachment too short for its header (found by the fuzzer).
fn check_attachment(body: &[u8]) -> Result<(), String> {
    let cut = || "attachment record cut short".to_string();
    let mut at = 16usize;
    for _ in 0..2 {
        let n = u32_at(body, at).ok_or_else(cut)? as usize;
        at = at.checked_add(4 + n).ok_or_else(cut)?;
    }
    let data_len = u64_at(body, at).ok_or_else(cut)?;
    let end = (at as u64 + 8)
        .checked_add(data_len)
        .and_then(|e| e.checked_add(4))
        .ok_or_else(cut)?;
    if end > body.len() as u64 {
        return Err(format!(
            "attachment of {data_len} bytes runs past its record of {} bytes",
            body.len()
        ));
    }
    Ok(())
}

/// Checks a chunk body: its layout and, if uncompressed, the CRC of its records.
fn check_chunk(body: &[u8]) -> Result<(), String> {
    // message_start_time, message_end_time, uncompressed_size: 3 × u64; crc: u32;
    // compression: u32-prefixed string; records: u64-prefixed bytes.
    let crc = u32_at(body, 24).ok_or("chunk header cut short")?;
    let clen = u32_at(body, 28).ok_or("chunk header cut short")? as usize;
    let compression = body
        .get(32..32 + clen)
        .ok_or("chunk compression name cut short")?;
    let at = 32 + clen;
    let rlen = u64_at(body, at).ok_or("chunk records length cut short")? as usize;
    let records = body
        .get(at + 8..(at + 8).saturating_add(rlen))
        .ok_or("chunk records run past the chunk")?;
    if compression.is_empty() && crc != 0 {
        let got = crc32fast::hash(records);
        if got != crc {
            return Err(format!(
                "chunk CRC mismatch (stored {crc:08x}, computed {got:08x})"
            ));
        }
    }
    if compression.is_empty() {
        // Each record inside must fit in the chunk: a chunk without a CRC (stored 0)
        // is not vouched for, and the mcap crate's reader overflows on a length
        // that does not fit (found by the fuzzer).
        let mut r = 0usize;
        while r < records.len() {
            let len = u64_at(records, r + 1)
                .ok_or_else(|| format!("chunk record at offset {r} cut short"))?;
            let end = (r as u64 + 9)
                .checked_add(len)
                .filter(|&e| e <= records.len() as u64);
            let end = end.ok_or_else(|| {
                format!("chunk record at offset {r} of {len} bytes runs past the chunk")
            })? as usize;
            if records[r] == OP_ATTACHMENT {
                check_attachment(&records[r + 9..end])
                    .map_err(|e| format!("chunk record at offset {r}: {e}"))?;
            }
            r = end;
        }
    }
    Ok(())
}

/// The first damage of an MCAP file's data, if any: bad magic, a record running
/// past the end (a truncated file), a chunk whose CRC does not match, a data
/// section whose CRC does not match, a missing footer. (Damage of the index alone
/// is [`find_index_damage`]'s.)
pub fn find_damage(buf: &[u8]) -> Option<Damage> {
    check(buf).0
}

/// Damage of the summary section (the index), in a file whose data are whole: its
/// CRC in the Footer does not match, or the Footer points outside the file.
pub fn find_index_damage(buf: &[u8]) -> Option<Damage> {
    check(buf).1
}

/// The data section's damage and the summary section's.
fn check(buf: &[u8]) -> (Option<Damage>, Option<Damage>) {
    match walk(buf) {
        Err(d) => (Some(d), None),
        Ok((footer_at, _)) => (None, check_summary(buf, footer_at)),
    }
}

/// The bytes of a whole file that hold its messages: up to the end of the Data End
/// record (the summary section after it only repeats and indexes them).
fn data_section(buf: &[u8]) -> Option<&[u8]> {
    walk(buf).ok().map(|(_, data_end)| &buf[..data_end])
}

/// Checks the Footer's summary CRC: over the bytes from the summary's start up to
/// the CRC field itself (MCAP spec, "Footer").
fn check_summary(buf: &[u8], footer_at: usize) -> Option<Damage> {
    let body = footer_at + 9;
    let (summary_start, crc) = (u64_at(buf, body)?, u32_at(buf, body + 16)?);
    if summary_start == 0 {
        return None; // no summary section
    }
    let bad = |what: String| {
        Some(Damage {
            offset: summary_start.min(footer_at as u64),
            what,
        })
    };
    if summary_start < 8 || summary_start > footer_at as u64 {
        return bad(format!(
            "the index (summary section) is damaged: the footer puts it at byte {summary_start}, outside the file's records"
        ));
    }
    if crc != 0 {
        let got = crc32fast::hash(&buf[summary_start as usize..body + 16]);
        if got != crc {
            return bad(format!(
                "the index (summary section, from byte {summary_start}) is damaged: CRC mismatch (stored {crc:08x}, computed {got:08x})"
            ));
        }
    }
    None
}

/// Walks the top-level records: the first damage of the data, or the Footer's
/// offset and the end of the data section (after the Data End record; the
/// Footer's offset when there is none).
fn walk(buf: &[u8]) -> Result<(usize, usize), Damage> {
    let mut data_end: Option<usize> = None;
    if buf.len() < 8 || &buf[..8] != MAGIC {
        return Err(Damage {
            offset: 0,
            what: "not an MCAP file (bad magic)".into(),
        });
    }
    let mut at = 8usize;
    loop {
        let Some(op) = buf.get(at).copied() else {
            return Err(Damage {
                offset: at as u64,
                what: format!(
                    "the file ends at byte {} before its footer (truncated)",
                    buf.len()
                ),
            });
        };
        let Some(len) = u64_at(buf, at + 1) else {
            return Err(Damage {
                offset: at as u64,
                what: format!(
                    "record header cut short: the file ends at byte {} (truncated)",
                    buf.len()
                ),
            });
        };
        let body_start = at + 9;
        let end = (body_start as u64).saturating_add(len);
        if end > buf.len() as u64 {
            return Err(Damage {
                offset: at as u64,
                what: format!(
                    "record (opcode {op:#04x}) of {len} bytes runs past the end of the file at byte {} (truncated or corrupted)",
                    buf.len()
                ),
            });
        }
        let body = &buf[body_start..end as usize];
        if op == OP_ATTACHMENT {
            if let Err(e) = check_attachment(body) {
                return Err(Damage {
                    offset: at as u64,
                    what: e,
                });
            }
        }
        if op == OP_CHUNK {
            if let Err(e) = check_chunk(body) {
                return Err(Damage {
                    offset: at as u64,
                    what: e,
                });
            }
        }
        if op == OP_DATA_END {
            data_end.get_or_insert(end as usize);
            // data_section_crc: of every byte before this record.
            let stored = u32_at(body, 0).unwrap_or(0);
            if stored != 0 {
                let got = crc32fast::hash(&buf[..at]);
                if got != stored {
                    return Err(Damage {
                        offset: at as u64,
                        what: format!(
                            "data section CRC mismatch (stored {stored:08x}, computed {got:08x}): a record before byte {at} is damaged"
                        ),
                    });
                }
            }
        }
        let record_at = at;
        at = end as usize;
        if op == OP_FOOTER {
            return if buf.get(at..at + 8) == Some(&MAGIC[..]) {
                Ok((record_at, data_end.unwrap_or(record_at)))
            } else {
                Err(Damage {
                    offset: at as u64,
                    what: "no closing magic after the footer".into(),
                })
            };
        }
    }
}

/// Messages by topic: topic → (log time ns, JSON payload), in file order.
pub type TopicMessages = BTreeMap<String, Vec<(u64, Vec<u8>)>>;

/// The messages of every topic that can be read, in file order, up to the first
/// damage; and the damage if reading stopped.
pub fn read_all(buf: &[u8]) -> (TopicMessages, Option<Damage>) {
    let mut damage = find_damage(buf);
    // Read only the bytes before the damage: every record there is whole.
    let good = match &damage {
        Some(d) => &buf[..(d.offset as usize).max(8).min(buf.len())],
        // Only the data section: a damaged index must not stop the reading.
        None => data_section(buf).unwrap_or(buf),
    };
    let mut out: BTreeMap<String, Vec<(u64, Vec<u8>)>> = BTreeMap::new();
    let opts = mcap::read::Options::IgnoreEndMagic.into();
    match MessageStream::new_with_options(good, opts) {
        Ok(stream) => {
            for m in stream {
                match m {
                    Ok(m) => out
                        .entry(m.channel.topic.clone())
                        .or_default()
                        .push((m.log_time, m.data.into_owned())),
                    Err(e) => {
                        // A compressed chunk, or records whose CRCs hold but whose
                        // content does not read; the crate does not say where.
                        damage.get_or_insert(Damage {
                            offset: good.len() as u64,
                            what: format!("reading stopped before byte {}: {e}", good.len()),
                        });
                        break;
                    }
                }
            }
        }
        Err(e) => {
            damage.get_or_insert(Damage {
                offset: 0,
                what: format!("cannot read: {e}"),
            });
        }
    }
    (out, damage)
}

/// The time (s) that log time 0 stands for: the `origin_s` of a
/// [`LOG_TIME_ORIGIN`](super::mcap_log::LOG_TIME_ORIGIN) metadata record (a log
/// whose times were negative), else 0. Reads the records before the damage only.
pub fn log_time_origin_s(buf: &[u8]) -> f64 {
    metadata_entry(buf, super::mcap_log::LOG_TIME_ORIGIN, "origin_s")
        .and_then(|v| v.parse::<f64>().ok())
        .filter(|v| v.is_finite())
        .unwrap_or(0.0)
}

/// The value of `key` in the first metadata record named `name`, if any. Reads
/// the records before the damage only.
fn metadata_entry(buf: &[u8], name: &str, key: &str) -> Option<String> {
    let good = match find_damage(buf) {
        Some(d) => &buf[..(d.offset as usize).max(8).min(buf.len())],
        None => buf,
    };
    let Ok(reader) = mcap::read::LinearReader::new_with_options(
        good,
        mcap::read::Options::IgnoreEndMagic.into(),
    ) else {
        return None;
    };
    for r in reader {
        match r {
            Ok(mcap::records::Record::Metadata(m)) if m.name == name => {
                return m.metadata.get(key).cloned();
            }
            Ok(_) => {}
            Err(_) => break,
        }
    }
    None
}

/// The messages of `channel` in `topics` (none if the log has no such channel),
/// decoded as its type: (log time s, message), in file order. A message that does
/// not read is an error naming the channel, the message, its log time and the field.
pub fn read_channel<M: Message>(
    topics: &TopicMessages,
    channel: &Channel<M>,
) -> Result<Vec<(f64, M)>, BadMessage> {
    topics
        .get(channel.topic())
        .map_or(Ok(Vec::new()), |msgs| decode_all(channel, msgs))
}

/// Reads the observed track of an MCAP log with the default options: see
/// [`parse_track`].
pub fn read_track(path: &Path) -> Result<Track, InputError> {
    read_track_with(path, &LoadOptions::default())
}

/// Reads the observed track of the MCAP log at `path`: see [`parse_track`].
pub fn read_track_with(path: &Path, o: &LoadOptions) -> Result<Track, InputError> {
    let buf = std::fs::read(path)
        .map_err(|e| InputError::whole_file(path, format!("cannot read: {e}")))?;
    parse_track(path, &buf, o)
}

/// Reads the observed track of an MCAP log's bytes `buf` (`path` names it)
/// ([`OBSERVED`], `foxglove.LocationFix`: degrees, altitude in metres, covariance
/// in m² ENU), with the radar measurements of [`RADAR`] when the log has them. Time
/// is the log time. A damaged file is an error naming the byte offset; a bad
/// message one naming the channel, the message, its log time and the field. A
/// damaged index (summary section) over whole data is a note of the track's, and
/// the track is read.
///
/// The positions' datum: `o.geodetic` when given, else the messages' `frame_id`
/// (`"sphere"`, what this tool writes, or `"wgs84"`), else WGS-84 (Foxglove's
/// definition of a `LocationFix`). The radar sigmas of `o` override the logged ones,
/// as they do a CSV's columns; `o.site` is checked against the logged sites by
/// [`LoadOptions::check_against`]. Every point is made by `limits::position` or
/// `limits::radar` (a radar point's position is the one its measurement implies).
pub fn parse_track(path: &Path, buf: &[u8], o: &LoadOptions) -> Result<Track, InputError> {
    let mut notes = Vec::new();
    if let Some(d) = find_index_damage(buf) {
        notes.push(format!(
            "byte {}: {}; the messages are read from the data section, whose CRC holds",
            d.offset, d.what
        ));
    }
    if let Some(d) = find_damage(buf) {
        return Err(InputError::file(
            path,
            format!("byte {}: {}", d.offset, d.what),
        ));
    }
    let (all, damage) = read_all(buf);
    if let Some(d) = damage {
        return Err(InputError::file(
            path,
            format!("byte {}: {}", d.offset, d.what),
        ));
    }
    let bad_message = |e: BadMessage| InputError::file(path, e.to_string());
    let origin = log_time_origin_s(buf);
    fn shift<M>(v: Vec<(f64, M)>, origin: f64) -> Vec<(f64, M)> {
        v.into_iter().map(|(t, m)| (t + origin, m)).collect()
    }
    let fixes = shift(read_channel(&all, &OBSERVED).map_err(bad_message)?, origin);
    if fixes.is_empty() {
        return Err(InputError::whole_file(
            path,
            format!("no messages on {}", OBSERVED.topic()),
        ));
    }
    let said = match fixes[0].1.frame_id.as_str() {
        "sphere" => Some(Geodetic::Sphere),
        "wgs84" => Some(Geodetic::Wgs84),
        _ => None,
    };
    let (datum, datum_reason) = datum_in_force(o.geodetic, said, Format::Mcap);
    let radar = shift(read_channel(&all, &RADAR).map_err(bad_message)?, origin);
    if !radar.is_empty() && radar.len() != fixes.len() {
        return Err(InputError::whole_file(
            path,
            format!(
                "{} has {} messages for the {} of {}: a radar log has one per point",
                RADAR.topic(),
                radar.len(),
                fixes.len(),
                OBSERVED.topic()
            ),
        ));
    }
    let mut points: Vec<Observation> = Vec::with_capacity(fixes.len());
    for (i, (t_s, f)) in fixes.iter().enumerate() {
        let obs = match radar.get(i) {
            None => fix_observation(path, i, *t_s, f, datum, o)?,
            Some((t_r, m)) => radar_observation(path, i, (*t_s, *t_r), m, o)?,
        };
        if let Some(prev) = points.last() {
            if obs.t_s <= prev.t_s {
                return Err(InputError::file(
                    path,
                    format!(
                        "{} message {i} (log time {t_s} s): time {t_s} s is not after the previous message's {} s",
                        OBSERVED.topic(),
                        prev.t_s
                    ),
                ));
            }
        }
        points.push(obs);
    }
    // Angles-only measurements (range null): their positions from pairs of sites.
    crate::track::angles::locate(&mut points, o.radius_km)
        .map_err(|(i, m)| InputError::file(path, format!("{} message {i}: {m}", RADAR.topic())))?;
    let epoch_utc = match metadata_entry(buf, super::mcap_log::TRACK_EPOCH, "epoch_utc") {
        Some(e) => Some(crate::track::parse_utc(&e).map_err(|m| {
            InputError::whole_file(
                path,
                format!(
                    "metadata {}: epoch_utc '{e}': {m}",
                    super::mcap_log::TRACK_EPOCH
                ),
            )
        })?),
        None => None,
    };
    Ok(Track {
        datum: Some(datum),
        datum_reason: Some(datum_reason),
        notes,
        epoch_utc,
        ..Track::new(path.to_path_buf(), points)
    })
}

/// The field of a `foxglove.LocationFix` a refused quantity was read from.
fn fix_field(q: Quantity) -> &'static str {
    match q {
        Quantity::Time => "log time",
        Quantity::Latitude => "field `latitude`",
        Quantity::Longitude => "field `longitude`",
        Quantity::Altitude => "field `altitude`",
        _ => "field `position_covariance`",
    }
}

/// The observation of fix `i` on [`OBSERVED`] at log time `t_s`: its sigmas from
/// the covariance's diagonal (east = north, up), when given.
fn fix_observation(
    path: &Path,
    i: usize,
    t_s: f64,
    f: &crate::messages::foxglove::LocationFix,
    datum: Geodetic,
    o: &LoadOptions,
) -> Result<Observation, InputError> {
    let cov = &f.position_covariance;
    let (sigma_h_km, sigma_v_km) = if f.position_covariance_type != PositionCovarianceType::Unknown
        && cov[0] > 0.0
        && cov[8] > 0.0
    {
        (Some(cov[0].sqrt() * 1e-3), Some(cov[8].sqrt() * 1e-3))
    } else {
        (None, None)
    };
    let fix = PositionFix {
        t_s,
        lat_rad: f.latitude.to_radians(),
        lon_rad: f.longitude.to_radians(),
        alt_km: f.altitude * 1e-3,
        sigma_h_km,
        sigma_v_km,
        line: i + 1,
    };
    limits::position(fix, datum, o.radius_km).map_err(|r| {
        InputError::file(
            path,
            format!(
                "{} message {i} (log time {t_s} s): {}: {}",
                OBSERVED.topic(),
                fix_field(r.quantity),
                r.why
            ),
        )
    })
}

/// The field of a `reentry.RadarMeasurement` a refused quantity was read from.
fn radar_field(q: Quantity) -> &'static str {
    match q {
        Quantity::Time => "log time",
        Quantity::SiteLatitude => "site_lat_deg",
        Quantity::SiteLongitude => "site_lon_deg",
        Quantity::SiteAltitude => "site_alt_km",
        Quantity::Range => "range_km",
        Quantity::Azimuth => "az_deg",
        Quantity::Elevation => "el_deg",
        Quantity::RangeRate => "range_rate_km_s",
        Quantity::SigmaRange => "sigma_range_km",
        Quantity::SigmaAzimuth => "sigma_az_deg",
        Quantity::SigmaElevation => "sigma_el_deg",
        _ => "sigma_range_rate_km_s",
    }
}

/// The observation of the radar measurement logged with fix `i` (message i of
/// [`RADAR`], at the fix's log time `t_s.0`; its own log time is `t_s.1`). A null
/// sigma is unbounded (the row is not fitted); a null range rate is not measured;
/// the options' sigmas override the logged ones.
fn radar_observation(
    path: &Path,
    i: usize,
    (t_s, t_radar): (f64, f64),
    m: &RadarMeasurement,
    o: &LoadOptions,
) -> Result<Observation, InputError> {
    let bad = |what: String| {
        InputError::file(
            path,
            format!(
                "{} message {i} (log time {t_radar} s): {what}",
                RADAR.topic()
            ),
        )
    };
    if (t_radar - t_s).abs() > 1e-9 {
        return Err(bad(format!(
            "its log time is not that of {} message {i} ({t_s} s)",
            OBSERVED.topic()
        )));
    }
    let refused = |r: Refused| {
        let field = radar_field(r.quantity);
        if field == "log time" {
            bad(format!("log time: {}", r.why))
        } else {
            bad(format!("field `{field}`: {}", r.why))
        }
    };
    let site = limits::site(
        m.site_lat_deg.to_radians(),
        m.site_lon_deg.to_radians(),
        m.site_alt_km,
    )
    .map_err(refused)?;
    let logged = [
        m.sigma_range_km,
        m.sigma_az_deg.map(f64::to_radians),
        m.sigma_el_deg.map(f64::to_radians),
        m.sigma_range_rate_km_s,
    ];
    let fix = RadarFix {
        t_s,
        site,
        // Null: angles only (positions triangulated after all rows: track::angles).
        range_km: m.range_km.unwrap_or(f64::NAN),
        az_rad: m.az_deg.to_radians(),
        el_rad: m.el_deg.to_radians(),
        range_rate_km_s: m.range_rate_km_s,
        sigma: std::array::from_fn(|k| o.radar_sigma[k].or(logged[k]).unwrap_or(f64::INFINITY)),
        line: i + 1,
    };
    limits::radar(fix, o.radius_km).map_err(refused)
}
