//! Tracking Data Message (CCSDS 503.0-B-2) in and out: radar range, azimuth and
//! elevation (`ANGLE_TYPE = AZEL`) and range rate (`DOPPLER_INSTANTANEOUS`) from
//! ground stations, as a [`Track`].
//!
//! **What the numbers mean (our ICD, 503.0-B-2 §3.5.2.2 and §3.5.2.7 leave it to
//! one):** for a two-way path `RANGE` is half the round-trip light time times c (km),
//! `DOPPLER_INSTANTANEOUS` its rate of change with respect to the time tag (km/s, what
//! a radar gets from the Doppler shift as (c/2)(1 − f_r/f_t)); for a one-way path
//! (vehicle → station) the one-way range and its rate. Angles are the direction of the
//! received signal, azimuth clockwise from the station's geodetic north, elevation
//! above its geodetic horizontal (deg).
//!
//! **Light time.** Time tags are reception times (`TIMETAG_REF = RECEIVE`, the
//! default of §3.3 for received data) unless `TIMETAG_REF = TRANSMIT`. Every
//! measurement of one tag refers to the instant the signal left the vehicle, the
//! *bounce* time
//!
//! ```text
//! t_b = t_r − ρ/c          (RECEIVE, one- or two-way)
//! t_b = t_t + ρ/c          (TRANSMIT, two-way: the tag is the station's emission)
//! t_b = t_t                (TRANSMIT, one-way: the vehicle emitted at the tag)
//! ```
//!
//! with ρ the message's own `RANGE` at that tag. The measurement is then the model's
//! instantaneous Earth-fixed geometry at t_b: range |p(t_b) − s|, its azimuth and
//! elevation, and range rate ρ̇ = (p − s)·v/ρ, with the reported rate converted from
//! the tag's time scale: ρ̇ = m / (1 − m/c) (RECEIVE), m / (1 + m/c) (TRANSMIT,
//! two-way), m (TRANSMIT, one-way), since dt_b/dt_r = 1/(1 + ρ̇/c). What this leaves
//! out, all far below the measurement noise of a skin-tracking radar: the station
//! moves with the Earth during the signal's flight (≤ 0.47 km/s, so up- and down-leg
//! differ by ≤ 2 ω R ρ/c ≈ 3 m at 1000 km; in two-way range and in the bounce time the
//! first-order terms cancel, leaving ≤ 5 ns in t_b (0.04 mm of flight) and ~1e-9 m in
//! range; in one-way range a Sagnac bias ≤ 1.6 m is not modelled); the aberration of the
//! angles (v_station/c ≤ 1.6e-6 rad); relativity (v²/c² ~ 1e-9); the troposphere and
//! ionosphere (corrections come through `CORRECTION_*`). Ignoring the light time
//! instead would misplace a 1000-km measurement by 3.3 ms, 25 m of flight at 7.5 km/s.
//!
//! **Several stations.** Each segment is one station's session; segments may
//! interleave in time. The observations of all segments are merged into one track
//! sorted by bounce time; equal bounce times (possible only with equal ranges, or
//! one-way TRANSMIT tags) keep the message's order (segment, then line) and both
//! observations stay in the track, each with its own residual rows.

use std::path::Path;

use ccsds_ndm::messages::tdm::{
    Tdm, TdmBody, TdmData, TdmHeader, TdmMetadata, TdmObservation, TdmObservationData, TdmSegment,
};
use ccsds_ndm::traits::Ndm;
use ccsds_ndm::types::{TdmAngleType, TdmMode, TdmPath, TdmRangeUnits, TdmTimetagRef, YesNo};
use hifitime::{Epoch, TimeScale};

use super::sites::{self, NamedSite};
use super::{
    check_xml_syntax, encoding_of, format_epoch, ndm_error, parse_epoch, time_scale,
    with_xml_root_attributes, Encoding, Lines, SPEED_OF_LIGHT_KM_S as C_KM_S,
};
use crate::earth_orientation::Inertial;
use crate::error::InputError;
use crate::geodesy::Site;
use crate::limits::{self, Quantity, RadarFix};
use crate::track::types::{Observation, Track};

/// A track read from a CCSDS message: its positions are not geodetic, so its datum
/// is the sphere's unless the load options say otherwise (`track::load`).
pub(crate) fn ccsds_track(path: &Path, points: Vec<Observation>) -> Track {
    let (datum, why) =
        crate::track::types::datum_in_force(None, None, crate::track::types::Format::Tdm);
    Track {
        datum: Some(datum),
        datum_reason: Some(why),
        ..Track::new(path.to_path_buf(), points)
    }
}

/// What a two-way `RANGE` (and its `DOPPLER_INSTANTANEOUS`) counts: 503.0-B-2
/// §3.5.2.7 leaves it to the agreement between the parties.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum TwoWayRange {
    /// Half the round-trip light time times c: the station–vehicle distance (our
    /// ICD, what a radar reports; `--two-way-range half`).
    #[default]
    Half,
    /// The whole round trip, 2ρ (beyond writes it; `--two-way-range round-trip`):
    /// halved on reading, the rate too.
    RoundTrip,
}

impl TwoWayRange {
    /// What the reader did, for the note.
    fn said(self) -> &'static str {
        match self {
            TwoWayRange::Half => "as half the round trip (the station-vehicle distance and its rate: --two-way-range half, the default)",
            TwoWayRange::RoundTrip => "as the whole round trip 2 rho and its rate, both halved (--two-way-range round-trip)",
        }
    }
}

/// What a TDM does not say: where the stations stand, the sigmas, the model sphere.
#[derive(Clone, Debug, PartialEq)]
pub struct TdmReadOptions {
    /// The stations, by participant name (from `--site NAME=...` and `--sites`).
    pub sites: Vec<NamedSite>,
    /// Command-line 1-sigmas (range km, azimuth and elevation rad, range rate km/s):
    /// they override a station's own from the sites file.
    pub radar_sigma: [Option<f64>; 4],
    /// Radius of the model sphere (km), for the positions the measurements imply.
    pub radius_km: f64,
    /// What a two-way `RANGE` counts.
    pub two_way_range: TwoWayRange,
}

/// A track read from a TDM, and what the reader did that the user should know
/// (corrections applied, keywords ignored, the light-time model).
#[derive(Clone, Debug, PartialEq)]
pub struct TdmTrack {
    /// The merged, time-ordered track (t = 0 at the earliest bounce time).
    pub track: Track,
    /// Notes for the user, one sentence each.
    pub notes: Vec<String>,
}

/// How the note on two-way ranges begins (the fit's misfit warning looks for it).
pub const TWO_WAY_NOTE: &str = "Two-way RANGE and DOPPLER_INSTANTANEOUS were read";

/// Data keywords read as measurements.
const MEASURED: [&str; 4] = ["RANGE", "ANGLE_1", "ANGLE_2", "DOPPLER_INSTANTANEOUS"];

/// Data keywords that carry nothing the fit uses and are skipped (signal strength,
/// radar cross-section, weather, media delays).
const SKIPPED: [&str; 11] = [
    "CARRIER_POWER",
    "MAG",
    "PC_N0",
    "PR_N0",
    "RCS",
    "PRESSURE",
    "RHUMIDITY",
    "TEMPERATURE",
    "TROPO_DRY",
    "TROPO_WET",
    "STEC",
];

/// Whether `key` is a data keyword of 503.0-B-2 (table 3-5; `_n` for participants
/// 1 to 5), or `RANGE_RATE`, which some tools write for `DOPPLER_INSTANTANEOUS`.
fn is_data_keyword(key: &str) -> bool {
    const PLAIN: [&str; 22] = [
        "ANGLE_1",
        "ANGLE_2",
        "CARRIER_POWER",
        "CLOCK_BIAS",
        "CLOCK_DRIFT",
        "DOPPLER_COUNT",
        "DOPPLER_INSTANTANEOUS",
        "DOPPLER_INTEGRATED",
        "DOR",
        "MAG",
        "PC_N0",
        "PR_N0",
        "PRESSURE",
        "RANGE",
        "RANGE_RATE",
        "RCS",
        "RECEIVE_FREQ",
        "RHUMIDITY",
        "STEC",
        "TEMPERATURE",
        "TROPO_DRY",
        "TROPO_WET",
    ];
    const NUMBERED: [&str; 5] = [
        "RECEIVE_FREQ_",
        "RECEIVE_PHASE_CT_",
        "TRANSMIT_FREQ_",
        "TRANSMIT_FREQ_RATE_",
        "TRANSMIT_PHASE_CT_",
    ];
    PLAIN.contains(&key)
        || key == "VLBI_DELAY"
        || NUMBERED.iter().any(|p| {
            key.strip_prefix(p)
                .is_some_and(|n| matches!(n, "1" | "2" | "3" | "4" | "5"))
        })
}

/// What [`check_kvn_data`] and [`drop_skipped_xml`] left out: how many observations
/// of [`SKIPPED`] keywords, and the segments that held nothing else (their
/// numbers in the file, from 1, and their notes); `kept` numbers the segments left,
/// in order, as the file does.
#[derive(Default)]
struct Skipped {
    observations: usize,
    kept: Vec<usize>,
    /// The line of each segment dropped, and why.
    notes: Vec<(usize, String)>,
}

impl Skipped {
    /// Records segment `number` (of the file), at line `line`, with the data
    /// keywords `keys` (sorted, deduplicated): dropped when it holds only
    /// [`SKIPPED`] keywords, kept otherwise. Returns whether it is dropped.
    fn segment(&mut self, number: usize, line: usize, keys: &[String], skipped: usize) -> bool {
        let dropped = !keys.is_empty() && keys.iter().all(|k| SKIPPED.contains(&k.as_str()));
        if dropped {
            self.notes.push((
                line,
                format!(
                    "segment {number} (line {line}) holds only {}: weather, media, signal or cross-section data, which the fit does not use",
                    keys.join(", ")
                ),
            ));
        } else {
            self.kept.push(number);
            self.observations += skipped;
        }
        dropped
    }
}

/// Checks each data line of the tidied KVN `p` (`KEYWORD = EPOCH VALUE`, 503.0-B-2
/// §4.3: the crate says only "Expected TDM observation key" of an unknown keyword or
/// a third field), and drops the lines of [`SKIPPED`] keywords, which the fit does
/// not use and whose values the crate range-checks (Orekit's example writes
/// `RHUMIDITY = 4600`); a segment with nothing else is dropped whole (the crate
/// refuses an empty data section).
fn check_kvn_data(path: &Path, p: &mut super::text::Prepared) -> Result<Skipped, InputError> {
    let mut in_data = false;
    let mut drop_lines = Vec::new();
    let mut out = Skipped::default();
    // The segment being read: its number, its META_START line, its data keywords
    // and its skipped lines.
    let mut number = 0;
    let mut meta_line = 1;
    let mut keys: Vec<String> = Vec::new();
    let mut skipped: Vec<usize> = Vec::new();
    for (i, line) in p.text.lines().enumerate() {
        let n = i + 1;
        let upper = line.to_ascii_uppercase();
        match upper.split([' ', '=']).next().unwrap_or("") {
            "META_START" => {
                number += 1;
                meta_line = n;
                keys.clear();
                skipped.clear();
                continue;
            }
            "DATA_START" => {
                in_data = true;
                continue;
            }
            "DATA_STOP" => {
                in_data = false;
                keys.sort_unstable();
                keys.dedup();
                if out.segment(number, p.line(meta_line), &keys, skipped.len()) {
                    drop_lines.extend(meta_line..=n);
                } else {
                    drop_lines.append(&mut skipped);
                }
                continue;
            }
            "COMMENT" => continue,
            _ => {}
        }
        if !in_data {
            continue;
        }
        let at = |col: usize, msg: String| p.place(InputError::at_line(path, n, Some(col), msg));
        let Some((key, value)) = line.split_once('=') else {
            return Err(at(
                1,
                format!("{line:?} is not a data line: a TDM data line is KEYWORD = EPOCH VALUE (503.0-B-2 §4.3)"),
            ));
        };
        let key = key.trim().to_ascii_uppercase();
        if !is_data_keyword(&key) {
            return Err(at(
                1,
                format!("{key} is not a TDM data keyword (503.0-B-2 table 3-5)"),
            ));
        }
        let fields: Vec<&str> = value.split_whitespace().collect();
        if fields.len() != 2 {
            let col = line.find('=').map_or(1, |k| k + 2);
            return Err(at(
                col,
                format!(
                    "{key} has {} field(s) after '=' ({}): a TDM data line is KEYWORD = EPOCH VALUE (503.0-B-2 §4.3)",
                    fields.len(),
                    fields.join(" ")
                ),
            ));
        }
        if SKIPPED.contains(&key.as_str()) {
            skipped.push(n);
        }
        keys.push(key);
    }
    drop_lines.sort_unstable();
    p.drop_lines(|n, _| drop_lines.binary_search(&n).is_ok());
    Ok(out)
}

/// The XML form of [`check_kvn_data`]'s dropping: every `<observation>` of a
/// [`SKIPPED`] keyword blanked, and every `<segment>` that held nothing else.
fn drop_skipped_xml(p: &mut super::text::Prepared) -> Skipped {
    let mut out = Skipped::default();
    let segments = super::xml::segment_keys(&p.text);
    let mut dropped = Vec::new();
    for (k, (line, keys)) in segments.iter().enumerate() {
        let skipped = keys
            .iter()
            .filter(|k| SKIPPED.contains(&k.as_str()))
            .count();
        let mut distinct = keys.clone();
        distinct.sort_unstable();
        distinct.dedup();
        if out.segment(k + 1, p.line(*line), &distinct, skipped) {
            dropped.push(k);
        }
    }
    p.text = super::xml::drop_observations(&p.text, &SKIPPED, &dropped);
    out
}

/// `RANGE_RATE` is not a data keyword of 503.0-B-2 (table 3-5); some tools write it
/// for `DOPPLER_INSTANTANEOUS`, and it is read as that (with a note). The crate
/// refuses it, so it is renamed in the text before parsing.
fn rename_range_rate(text: &str, enc: Encoding) -> (String, bool) {
    match enc {
        Encoding::Xml => {
            if text.contains("<RANGE_RATE>") {
                (
                    text.replace("<RANGE_RATE>", "<DOPPLER_INSTANTANEOUS>")
                        .replace("</RANGE_RATE>", "</DOPPLER_INSTANTANEOUS>"),
                    true,
                )
            } else {
                (text.to_string(), false)
            }
        }
        Encoding::Kvn => {
            let mut renamed = false;
            let mut out = String::with_capacity(text.len() + 64);
            for line in text.split_inclusive('\n') {
                let body = line.trim_start();
                let is_rr = body
                    .strip_prefix("RANGE_RATE")
                    .is_some_and(|rest| rest.trim_start().starts_with('='));
                if is_rr {
                    renamed = true;
                    out.push_str(&line.replacen("RANGE_RATE", "DOPPLER_INSTANTANEOUS", 1));
                } else {
                    out.push_str(line);
                }
            }
            (out, renamed)
        }
    }
}

/// Reads a TDM file (KVN or XML) as a radar track; see the module documentation.
pub fn read_tdm(path: &Path, o: &TdmReadOptions) -> Result<TdmTrack, InputError> {
    let text = std::fs::read_to_string(path).map_err(|e| {
        InputError::whole_file(path, format!("cannot read tracking data message: {e}"))
    })?;
    parse_tdm(path, &text, o)
}

/// Parses the TDM `text`; `path` names it in errors.
pub fn parse_tdm(path: &Path, text: &str, o: &TdmReadOptions) -> Result<TdmTrack, InputError> {
    let enc = encoding_of(text);
    if enc == Encoding::Xml {
        check_xml_syntax(path, text)?;
    }
    let mut prepared = super::text::prepare(path, text, "tdm")?;
    let skipped = match enc {
        Encoding::Kvn => check_kvn_data(path, &mut prepared)?,
        Encoding::Xml => drop_skipped_xml(&mut prepared),
    };
    if let ([], [(line, why), ..]) = (skipped.kept.as_slice(), skipped.notes.as_slice()) {
        return Err(InputError::at_line(
            path,
            *line,
            None,
            format!("{why}, and no segment holds RANGE, ANGLE_1, ANGLE_2 or DOPPLER_INSTANTANEOUS"),
        ));
    }
    let (renamed_text, renamed) = rename_range_rate(&prepared.text, enc);
    prepared.text = renamed_text;
    let text = prepared.text.as_str();
    let tdm = match enc {
        Encoding::Xml => {
            super::xml::check_tdm(path, text, is_data_keyword)?;
            Tdm::from_xml(text)
        }
        Encoding::Kvn => Tdm::from_kvn(text),
    }
    .map_err(|e| prepared.place(ndm_error(path, text, &e)))?;
    let lines = prepared.lines();
    let mut notes = vec![format!(
        "light time: each measurement refers to the time the signal left the vehicle, t_tag ∓ RANGE/c (docs/ccsds.md)"
    )];
    notes.extend(prepared.notes.iter().cloned());
    if skipped.observations > 0 {
        notes.push(format!("{} observation(s) of signal strength, radar cross-section, weather or media delay ({}) were skipped: the fit does not use them", skipped.observations, SKIPPED.join(", ")));
    }
    notes.extend(
        skipped
            .notes
            .iter()
            .map(|(_, why)| format!("{why}; the segment was skipped")),
    );
    if renamed {
        notes.push("RANGE_RATE (not a 503.0-B-2 keyword) was read as DOPPLER_INSTANTANEOUS".into());
    }
    let mut pending: Vec<Pending> = Vec::new();
    let mut reference: Option<Epoch> = None;
    // Segments of clock, frequency or other data this tool does not read are
    // skipped with a note when another segment is read, else the first is the
    // refusal.
    let mut unread: Vec<InputError> = Vec::new();
    for (k, seg) in tdm.body.segments.iter().enumerate() {
        let r = SegmentReader {
            path,
            lines: &lines,
            k,
            number: skipped.kept.get(k).copied().unwrap_or(k + 1),
            seg,
        };
        r.time_scale()?;
        if let Some(e) = r.unread() {
            unread.push(e);
            continue;
        }
        r.read(o, &mut reference, &mut pending, &mut notes)?;
    }
    if pending.is_empty() {
        return Err(unread.into_iter().next().unwrap_or_else(|| {
            InputError::whole_file(
                path,
                "the message has no RANGE/ANGLE_1/ANGLE_2 observations",
            )
        }));
    }
    notes.extend(
        unread
            .iter()
            .map(|e| format!("{e}; the segment was skipped, the others read")),
    );
    if pending
        .iter()
        .any(|p| p.obs.radar.is_some_and(|r| r.range_rate_km_s.is_some()))
        && pending
            .iter()
            .any(|p| p.obs.radar.is_some_and(|r| r.range_rate_km_s.is_none()))
    {
        notes.push("some observations have no DOPPLER_INSTANTANEOUS: their range-rate rows carry no weight".into());
    }
    pending.sort_by(|a, b| {
        a.obs
            .t_s
            .total_cmp(&b.obs.t_s)
            .then(a.seg.cmp(&b.seg))
            .then(a.order.cmp(&b.order))
    });
    let t0 = pending[0].obs.t_s;
    let epoch0 = super::epoch_plus(reference.expect("set with the first observation"), t0);
    let mut points: Vec<Observation> = pending
        .into_iter()
        .map(|p| Observation {
            t_s: p.obs.t_s - t0,
            ..p.obs
        })
        .collect();
    // Angles-only segments: the positions from pairs of stations.
    crate::track::angles::locate(&mut points, o.radius_km)
        .map_err(|(line, m)| InputError::at_line(path, line, None, m))?;
    Ok(TdmTrack {
        track: Track {
            epoch_utc: Some(super::track_epoch_text(epoch0)),
            ..ccsds_track(path, points)
        },
        notes,
    })
}

/// An observation of the merged track before its times are shifted to start at
/// zero, with what orders it among observations of equal bounce time.
struct Pending {
    seg: usize,
    order: usize,
    obs: Observation,
}

/// The observations of one epoch of a segment, in the order of first appearance.
struct Slot {
    epoch: Epoch,
    line: usize,
    /// RANGE, ANGLE_1, ANGLE_2, DOPPLER_INSTANTANEOUS.
    values: [Option<f64>; 4],
}

/// The slot of RADEC angles (right ascension, declination in `frame`, deg) with the
/// equivalent azimuth and elevation from `site` at its epoch, and the sigmas of an
/// isotropic error on the sky of `sigma[1]` (elevation: it; azimuth: it over
/// cos(elevation)).
fn radec_to_azel(
    g: &Slot,
    frame: Inertial,
    site: &Site,
    sigma: [f64; 4],
) -> Result<(Slot, [f64; 4]), String> {
    let mut values = g.values;
    let (Some(ra), Some(dec)) = (values[1], values[2]) else {
        return Ok((
            Slot {
                epoch: g.epoch,
                line: g.line,
                values,
            },
            sigma,
        ));
    };
    let (az, el) = crate::earth_orientation::radec_to_azel(
        frame,
        g.epoch,
        site,
        ra.to_radians(),
        dec.to_radians(),
    )?;
    values[1] = Some(az.to_degrees());
    values[2] = Some(el.to_degrees());
    let mut sigma = sigma;
    sigma[1] /= el.cos().max(1e-3);
    Ok((
        Slot {
            epoch: g.epoch,
            line: g.line,
            values,
        },
        sigma,
    ))
}

/// Who takes part in a segment's measurements, from its `PATH`.
struct Path3<'a> {
    /// `PATH` as written.
    text: String,
    /// Two-way (station, vehicle, station) rather than one-way.
    two_way: bool,
    /// The receiving station's participant index and name.
    receiver: usize,
    station_name: &'a str,
    /// The vehicle's participant index and name.
    vehicle: usize,
    vehicle_name: &'a str,
}

/// Reads segment `k` of a TDM.
struct SegmentReader<'a> {
    path: &'a Path,
    lines: &'a Lines,
    /// Its index among the segments parsed.
    k: usize,
    /// Its number in the file, from 1 (segments of skipped data only are not
    /// parsed), for the messages.
    number: usize,
    seg: &'a TdmSegment,
}

impl<'a> SegmentReader<'a> {
    /// The segment's time scale; a scale or a mode this tool does not read is
    /// refused (before anything else of the segment is looked at).
    fn time_scale(&self) -> Result<TimeScale, InputError> {
        let m = &self.seg.metadata;
        let scale = time_scale(&m.time_system).ok_or_else(|| {
            self.at(
                "TIME_SYSTEM",
                format!(
                    "TIME_SYSTEM = {}: only UTC, TAI, GPS and TT are read",
                    m.time_system
                ),
            )
        })?;
        if m.mode == Some(TdmMode::SingleDiff) {
            return Err(self.at(
                "MODE",
                "MODE = SINGLE_DIFF: differenced data are not read (only MODE = SEQUENTIAL)".into(),
            ));
        }
        Ok(scale)
    }

    /// Why the segment is not read, if it holds clock, frequency or other data
    /// only (said before its PATH is checked).
    fn unread(&self) -> Option<InputError> {
        let obs = &self.seg.data.observations;
        if obs.iter().any(|ob| MEASURED.contains(&ob.data.key())) {
            return None;
        }
        let mut keys: Vec<&str> = obs.iter().map(|ob| ob.data.key()).collect();
        keys.sort_unstable();
        keys.dedup();
        Some(InputError::at_line(
            self.path,
            self.lines.data(self.k, 0).max(self.lines.meta(self.k, "META_START")),
            None,
            format!(
                "segment {} holds no RANGE, ANGLE_1, ANGLE_2 or DOPPLER_INSTANTANEOUS, only {}: reentry-fit does not read those",
                self.number,
                if keys.is_empty() { "no data".to_string() } else { keys.join(", ") }
            ),
        ))
    }

    /// An error at the line of metadata keyword `key`.
    fn at(&self, key: &str, msg: String) -> InputError {
        InputError::at_line(self.path, self.lines.meta(self.k, key), None, msg)
    }

    /// Reads the segment: its metadata checked, its corrections applied, its
    /// observations appended to `pending` (times relative to `reference`, the
    /// message's first epoch).
    fn read(
        &self,
        o: &TdmReadOptions,
        reference: &mut Option<Epoch>,
        pending: &mut Vec<Pending>,
        notes: &mut Vec<String>,
    ) -> Result<(), InputError> {
        let m = &self.seg.metadata;
        let scale = self.time_scale()?;
        let path3 = self.signal_path()?;
        let station = sites::find(&o.sites, path3.station_name).ok_or_else(|| {
            self.at(
                &format!("PARTICIPANT_{}", path3.receiver),
                format!(
                    "PARTICIPANT_{} = {} receives the signal (PATH = {}) but has no coordinates: give --site {}=LAT,LON,ALT or a [[site]] named {:?} in --sites FILE.toml",
                    path3.receiver, path3.station_name, path3.text, path3.station_name, path3.station_name
                ),
            )
        })?;
        if sites::find(&o.sites, path3.vehicle_name).is_some() {
            return Err(self.at(
                &format!("PARTICIPANT_{}", path3.vehicle),
                format!("PARTICIPANT_{} = {} is a station of the sites list, but PATH = {} makes it the vehicle", path3.vehicle, path3.vehicle_name, path3.text),
            ));
        }
        self.refuse_unsupported()?;
        let add = self.corrections(path3.station_name, notes)?;
        if let Some(q) = &m.data_quality {
            let q = q.to_string();
            let what = match q.to_ascii_uppercase().as_str() {
                "VALIDATED" => "validated by the sender",
                "DEGRADED" => "degraded, by the sender's word: read and fitted like the rest; their sigmas may be too small, so look at this station's residuals",
                _ => "raw, not validated by the sender: read and fitted like the rest",
            };
            notes.push(format!(
                "segment {} ({}): DATA_QUALITY = {q}: the data are {what}",
                self.number, path3.station_name
            ));
        }
        let (groups, has_angles) = self.group(scale, &add)?;
        let radec = self.angle_frame(has_angles, path3.station_name, notes)?;
        let sigma = self.sigmas(o, station, &path3, &groups)?;
        if !groups.iter().any(|g| g.values[0].is_some()) {
            notes.push(format!(
                "segment {} ({}): angles only (no RANGE): its tags are read as the time the light left the vehicle (the light time, about 3 ms at 1000 km, is not removed without a range)",
                self.number,
                path3.station_name
            ));
        }
        if path3.two_way {
            let note = format!(
                "{TWO_WAY_NOTE} {} in segment {} ({}); 503.0-B-2 leaves the convention to the parties' agreement",
                o.two_way_range.said(),
                self.number,
                path3.station_name
            );
            notes.push(note);
        }
        let transmit = m.timetag_ref == Some(TdmTimetagRef::Transmit);
        for (order, g) in groups.iter().enumerate() {
            let (g, sigma) = match radec {
                Some(f) => radec_to_azel(g, f, &station.site, sigma)
                    .map_err(|e| InputError::at_line(self.path, g.line, None, e))?,
                None => (
                    Slot {
                        epoch: g.epoch,
                        line: g.line,
                        values: g.values,
                    },
                    sigma,
                ),
            };
            let g = &g;
            let obs = self.observation(
                g,
                scale,
                station.site,
                sigma,
                (transmit, path3.two_way, o.two_way_range),
                reference,
                o.radius_km,
            )?;
            pending.push(Pending {
                seg: self.k,
                order,
                obs,
            });
        }
        Ok(())
    }

    /// The frame of a segment's RADEC angles (None for AZEL or no angles), with a
    /// note; another angle type, or RADEC without an inertial REFERENCE_FRAME, is
    /// refused at its keyword.
    fn angle_frame(
        &self,
        has_angles: bool,
        station_name: &str,
        notes: &mut Vec<String>,
    ) -> Result<Option<Inertial>, InputError> {
        // RADEC: right ascension and declination in the segment's REFERENCE_FRAME,
        // read as the equivalent azimuth and elevation at each tag.
        let m = &self.seg.metadata;
        let radec = match (has_angles, &m.angle_type) {
            (false, _) | (true, Some(TdmAngleType::Azel)) => None,
            (true, Some(TdmAngleType::Radec)) => {
                let frame = m.reference_frame.as_ref().map(|f| f.to_string());
                match frame.as_deref().and_then(Inertial::from_ccsds) {
                    Some(f) => Some(f),
                    None => {
                        return Err(self.at(
                            "REFERENCE_FRAME",
                            format!("ANGLE_TYPE = RADEC needs REFERENCE_FRAME = EME2000 or ICRF (the inertial frame of the right ascension and declination; found {})", frame.as_deref().unwrap_or("none")),
                        ))
                    }
                }
            }
            (true, other) => {
                let found = other.as_ref().map_or("none".to_string(), |a| a.to_string());
                return Err(self.at(
                    "ANGLE_TYPE",
                    format!("ANGLE_TYPE = {found}: ANGLE_1/ANGLE_2 are read as azimuth/elevation (AZEL) or right ascension/declination (RADEC)"),
                ));
            }
        };
        if let Some(f) = radec {
            notes.push(format!(
                "segment {} ({}): RADEC angles in {} read as the topocentric direction and turned into azimuth and elevation at each tag (IAU 2006/2000A with the bundled EOP); an isotropic sigma on the sky: elevation sigma the angle sigma, azimuth sigma it over cos(elevation); aberration is not removed (give corrected angles)",
                self.number,
                station_name,
                f.ccsds_name()
            ));
        }
        Ok(radec)
    }

    /// The segment's `PATH`: one-way (vehicle to station) or two-way (station,
    /// vehicle, station), its participants named.
    fn signal_path(&self) -> Result<Path3<'a>, InputError> {
        let m = &self.seg.metadata;
        let text = m
            .path
            .as_ref()
            .map(|p| p.0.trim().to_string())
            .ok_or_else(|| {
                InputError::at_line(
                    self.path,
                    self.lines.segments.get(self.k).map_or(0, |s| s.start),
                    None,
                    "missing PATH: a segment needs its signal path (e.g. PATH = 1,2,1)".to_string(),
                )
            })?;
        let participants = [
            Some(&m.participant_1),
            m.participant_2.as_ref(),
            m.participant_3.as_ref(),
            m.participant_4.as_ref(),
            m.participant_5.as_ref(),
        ];
        let idx: Vec<usize> = text
            .split(',')
            .map(|s| {
                s.trim()
                    .parse::<usize>()
                    .ok()
                    .filter(|&i| (1..=5).contains(&i))
            })
            .collect::<Option<_>>()
            .ok_or_else(|| {
                self.at(
                    "PATH",
                    format!("PATH = {text}: not a list of participant indices 1 to 5"),
                )
            })?;
        for &i in &idx {
            if participants[i - 1].is_none() {
                return Err(self.at(
                    "PATH",
                    format!("PATH = {text} names participant {i}, but there is no PARTICIPANT_{i}"),
                ));
            }
        }
        let two_way = match idx.as_slice() {
            [a, b] if a != b => false,
            [a, b, c] if a == c && a != b => true,
            _ => {
                return Err(self.at(
                    "PATH",
                    format!("PATH = {text}: only one-way (vehicle to station, e.g. 2,1) and two-way (station, vehicle, station, e.g. 1,2,1) paths are read"),
                ))
            }
        };
        let receiver = *idx.last().expect("two or three entries");
        let vehicle = if two_way { idx[1] } else { idx[0] };
        Ok(Path3 {
            text,
            two_way,
            receiver,
            station_name: participants[receiver - 1].expect("checked").as_str(),
            vehicle,
            vehicle_name: participants[vehicle - 1].expect("checked").as_str(),
        })
    }

    /// Refuses what the reader does not model: a range in other units than km, an
    /// ambiguous range, station delays.
    fn refuse_unsupported(&self) -> Result<(), InputError> {
        let m = &self.seg.metadata;
        match &m.range_units {
            None | Some(TdmRangeUnits::Km) => {}
            Some(u) => {
                return Err(self.at(
                    "RANGE_UNITS",
                    format!("RANGE_UNITS = {u}: only km is read (a range in seconds or range units needs the ICD's conversion)"),
                ))
            }
        }
        // A modulus longer than any range this tool reads cannot make one
        // ambiguous (the standard's E-9 writes 1.0E7 km for ranges of 3000 km).
        if m.range_modulus
            .is_some_and(|x| x != 0.0 && x < crate::limits::MAX_RANGE_KM)
        {
            return Err(self.at(
                "RANGE_MODULUS",
                format!(
                    "RANGE_MODULUS: ambiguous range is not read (a modulus of 0, or of at least {} km, which no range read here reaches)",
                    crate::limits::MAX_RANGE_KM
                ),
            ));
        }
        for (key, v) in [
            (
                "TRANSMIT_DELAY",
                [
                    m.transmit_delay_1,
                    m.transmit_delay_2,
                    m.transmit_delay_3,
                    m.transmit_delay_4,
                    m.transmit_delay_5,
                ],
            ),
            (
                "RECEIVE_DELAY",
                [
                    m.receive_delay_1,
                    m.receive_delay_2,
                    m.receive_delay_3,
                    m.receive_delay_4,
                    m.receive_delay_5,
                ],
            ),
        ] {
            for (i, d) in v.iter().enumerate() {
                if d.is_some_and(|d| d != 0.0) {
                    let key = format!("{key}_{}", i + 1);
                    return Err(self.at(&key, format!("{key}: station delays are not applied by reentry-fit; give data corrected for them")));
                }
            }
        }
        Ok(())
    }

    /// The corrections to add to range (km), ANGLE_1 and ANGLE_2 (deg) and Doppler
    /// (km/s): when CORRECTIONS_APPLIED = NO (503.0-B-2 table 3-3: "corrections that
    /// have been added to the data or should be added"), with a note each.
    fn corrections(
        &self,
        station_name: &str,
        notes: &mut Vec<String>,
    ) -> Result<[f64; 4], InputError> {
        let m = &self.seg.metadata;
        let number = self.number;
        let applied = m
            .corrections_applied
            .as_ref()
            .is_some_and(|y| matches!(y, YesNo::Yes | YesNo::YesLower));
        let mut add = [0.0f64; 4];
        let corrections = [
            ("CORRECTION_RANGE", m.correction_range, Some(0)),
            ("CORRECTION_ANGLE_1", m.correction_angle_1, Some(1)),
            ("CORRECTION_ANGLE_2", m.correction_angle_2, Some(2)),
            ("CORRECTION_DOPPLER", m.correction_doppler, Some(3)),
            (
                "CORRECTION_ABERRATION_YEARLY",
                m.correction_aberration_yearly,
                None,
            ),
            (
                "CORRECTION_ABERRATION_DIURNAL",
                m.correction_aberration_diurnal,
                None,
            ),
        ];
        for (key, value, slot) in corrections {
            let Some(v) = value else { continue };
            if applied {
                notes.push(format!("segment {} ({station_name}): {key} = {v} was already applied by the sender (CORRECTIONS_APPLIED = YES)", number));
                continue;
            }
            match slot {
                Some(s) => {
                    add[s] = v;
                    notes.push(format!("segment {} ({station_name}): {key} = {v} added to the data (CORRECTIONS_APPLIED = NO)", number));
                }
                None if v != 0.0 => {
                    return Err(self.at(key, format!("{key} = {v} not applied (CORRECTIONS_APPLIED = NO): aberration corrections of AZEL angles are not applied by reentry-fit; give corrected angles")));
                }
                None => {}
            }
        }
        if m.integration_ref.is_some() || m.integration_interval.is_some() {
            notes.push(format!("segment {} ({station_name}): INTEGRATION_INTERVAL/INTEGRATION_REF qualify integrated data only; RANGE, angles and DOPPLER_INSTANTANEOUS are instantaneous and are read at their tags", number));
        }
        Ok(add)
    }

    /// The observations grouped by epoch, in the order of first appearance, the
    /// corrections `add` added; and whether any gives angles.
    fn group(&self, scale: TimeScale, add: &[f64; 4]) -> Result<(Vec<Slot>, bool), InputError> {
        let mut groups: Vec<Slot> = Vec::new();
        let mut has_angles = false;
        for (j, ob) in self.seg.data.observations.iter().enumerate() {
            let line = self.lines.data(self.k, j);
            let at_line = |msg: String| InputError::at_line(self.path, line, None, msg);
            let key = ob.data.key();
            let Some(slot) = MEASURED.iter().position(|&m| m == key) else {
                if SKIPPED.contains(&key) {
                    continue;
                }
                return Err(at_line(format!(
                    "data keyword {key} is not read by reentry-fit (it reads RANGE, ANGLE_1, ANGLE_2, DOPPLER_INSTANTANEOUS)"
                )));
            };
            let epoch = parse_epoch(ob.epoch.as_str(), scale).map_err(&at_line)?;
            let value = match ob.data {
                TdmObservationData::Range(v)
                | TdmObservationData::Angle1(v)
                | TdmObservationData::Angle2(v)
                | TdmObservationData::DopplerInstantaneous(v) => v,
                _ => unreachable!("only measured keywords reach here"),
            };
            if !value.is_finite() {
                return Err(at_line(format!("{key}: {value} is not finite")));
            }
            if slot == 1 || slot == 2 {
                has_angles = true;
            }
            let g = match groups.iter().rposition(|g| g.epoch == epoch) {
                Some(i) => &mut groups[i],
                None => {
                    groups.push(Slot {
                        epoch,
                        line,
                        values: [None; 4],
                    });
                    groups.last_mut().expect("pushed")
                }
            };
            if g.values[slot].is_some() {
                return Err(at_line(format!(
                    "{key} at {} is given twice in this segment",
                    ob.epoch.as_str()
                )));
            }
            g.values[slot] = Some(value + add[slot]);
        }
        Ok((groups, has_angles))
    }

    /// The sigmas of the segment's measurements: the options', else the station's
    /// own (the range rate's only when some observation has a Doppler).
    fn sigmas(
        &self,
        o: &TdmReadOptions,
        station: &NamedSite,
        path3: &Path3,
        groups: &[Slot],
    ) -> Result<[f64; 4], InputError> {
        let has_doppler = groups.iter().any(|g| g.values[3].is_some());
        let has_range = groups.iter().any(|g| g.values[0].is_some());
        let mut sigma = [f64::INFINITY; 4];
        let names = [
            "range (--sigma-range-km or sigma_range_km)",
            "azimuth (--sigma-angle-deg or sigma_angle_deg)",
            "elevation (--sigma-angle-deg or sigma_angle_deg)",
            "range rate (--sigma-range-rate-km-s or sigma_range_rate_km_s)",
        ];
        for (i, s) in sigma.iter_mut().enumerate() {
            if (i == 3 && !has_doppler) || (i == 0 && !has_range) {
                continue;
            }
            *s = o.radar_sigma[i].or(station.sigma[i]).ok_or_else(|| {
                self.at(
                    &format!("PARTICIPANT_{}", path3.receiver),
                    format!("station {} has no 1-sigma for {}: give the option, or the key in its [[site]] of --sites", path3.station_name, names[i]),
                )
            })?;
        }
        Ok(sigma)
    }

    /// The observation of one epoch's measurements, at the bounce time (t_tag ∓
    /// RANGE/c, see the module's doc), its range rate converted from the tag's time
    /// scale, made by `limits::radar`.
    #[allow(clippy::too_many_arguments)]
    fn observation(
        &self,
        g: &Slot,
        scale: TimeScale,
        site: Site,
        sigma: [f64; 4],
        (transmit, two_way, convention): (bool, bool, TwoWayRange),
        reference: &mut Option<Epoch>,
        radius_km: f64,
    ) -> Result<Observation, InputError> {
        let at_line = |msg: String| InputError::at_line(self.path, g.line, None, msg);
        let mut values = g.values;
        if two_way && convention == TwoWayRange::RoundTrip {
            values[0] = values[0].map(|r| r / 2.0);
            values[3] = values[3].map(|r| r / 2.0);
        }
        // Angles without RANGE in a segment that gives none: an optical sensor's
        // (angles only, `track::angles`); the tag is read as the light's emission.
        let angles_only = values[0].is_none() && sigma[0].is_infinite() && values[3].is_none();
        if let (true, [Some(az_deg), Some(el_deg)]) = (angles_only, [values[1], values[2]]) {
            let r0 = *reference.get_or_insert(g.epoch);
            let fix = RadarFix {
                t_s: super::seconds_between(r0, g.epoch),
                site,
                range_km: f64::NAN,
                az_rad: az_deg.to_radians(),
                el_rad: el_deg.to_radians(),
                range_rate_km_s: None,
                sigma,
                line: g.line,
            };
            return limits::radar(fix, radius_km).map_err(|r| at_line(r.why));
        }
        let [Some(range_km), Some(az_deg), Some(el_deg)] = [values[0], values[1], values[2]] else {
            let missing: Vec<&str> = (0..3)
                .filter(|&i| g.values[i].is_none())
                .map(|i| MEASURED[i])
                .collect();
            return Err(at_line(format!(
                "at {}: every time needs RANGE, ANGLE_1 and ANGLE_2 (missing {})",
                format_epoch(g.epoch, scale),
                missing.join(", ")
            )));
        };
        let r0 = *reference.get_or_insert(g.epoch);
        let tag_s = super::seconds_between(r0, g.epoch);
        let lt = range_km / C_KM_S;
        let (t_s, rate) = match (transmit, two_way) {
            (false, _) => (tag_s - lt, values[3].map(|m| m / (1.0 - m / C_KM_S))),
            (true, true) => (tag_s + lt, values[3].map(|m| m / (1.0 + m / C_KM_S))),
            (true, false) => (tag_s, values[3]),
        };
        let fix = RadarFix {
            t_s,
            site,
            range_km,
            az_rad: az_deg.to_radians(),
            el_rad: el_deg.to_radians(),
            range_rate_km_s: rate,
            sigma,
            line: g.line,
        };
        limits::radar(fix, radius_km).map_err(|r| {
            let key = match r.quantity {
                Quantity::Range => "RANGE",
                Quantity::Azimuth => "ANGLE_1 (azimuth)",
                Quantity::Elevation => "ANGLE_2 (elevation)",
                Quantity::RangeRate => "DOPPLER_INSTANTANEOUS (range rate)",
                Quantity::Time => "the bounce time (s after the first tag)",
                _ => "a station's sigma",
            };
            at_line(format!("{key}: {}", r.why))
        })
    }
}

/// How to write a track as a TDM.
#[derive(Clone, Debug, PartialEq)]
pub struct TdmWriteOptions {
    /// Name of the vehicle participant (PARTICIPANT_2).
    pub vehicle: String,
    /// `ORIGINATOR` of the header.
    pub originator: String,
    /// `CREATION_DATE` (UTC).
    pub creation: Epoch,
    /// Header comments.
    pub comments: Vec<String>,
    /// KVN or XML.
    pub encoding: Encoding,
}

/// Writes the radar `track` (its points measure at `t_s` after its `epoch_utc`, the
/// bounce time) as a two-way TDM (`PATH = 1,2,1`, station first): one segment per
/// station named `names[i]` for `stations[i]`, time tags the reception times
/// `t_b + light_time_s[i]` (None: `RANGE/c` of the written range, which the reader
/// inverts exactly), range rates written as the rate with respect to the reception
/// time, m = ρ̇ / (1 + ρ̇/c). Fails (as an I/O error) for a track without an epoch or
/// with a point that is not a radar measurement from one of `stations`.
pub fn write_tdm(
    track: &Track,
    stations: &[(String, Site)],
    light_time_s: Option<&[f64]>,
    o: &TdmWriteOptions,
    out: &mut dyn std::io::Write,
) -> std::io::Result<()> {
    let other = |m: String| std::io::Error::other(m);
    let epoch0 = super::epoch_from_track(track.epoch_utc.as_deref().ok_or_else(|| {
        other("a TDM needs calendar time tags: the track has no UTC epoch".into())
    })?)
    .map_err(other)?;
    let ep = |e: Epoch| -> std::io::Result<ccsds_ndm::types::Epoch> {
        format_epoch(e, TimeScale::UTC)
            .parse()
            .map_err(|e| other(format!("{e}")))
    };
    let mut segments = Vec::new();
    for (name, site) in stations {
        let mut obs = Vec::new();
        let (mut first, mut last) = (None, None);
        for (i, p) in track.points.iter().enumerate() {
            let Some(r) = p.radar.filter(|r| r.site == *site) else {
                continue;
            };
            // Angles only (range NaN): no RANGE, and the tag at the light's emission.
            let angles_only = r.range_km.is_nan();
            let lt = if angles_only {
                0.0
            } else {
                light_time_s.map_or(r.range_km / C_KM_S, |l| l[i])
            };
            let tag = super::epoch_plus(epoch0, p.t_s + lt);
            first.get_or_insert(tag);
            last = Some(tag);
            let e = ep(tag)?;
            let mut push = |d: TdmObservationData| {
                obs.push(TdmObservation { epoch: e, data: d });
            };
            if !angles_only {
                push(TdmObservationData::Range(r.range_km));
            }
            push(TdmObservationData::Angle1(r.az_rad.to_degrees()));
            push(TdmObservationData::Angle2(r.el_rad.to_degrees()));
            if let Some(rr) = r.range_rate_km_s {
                push(TdmObservationData::DopplerInstantaneous(
                    rr / (1.0 + rr / C_KM_S),
                ));
            }
        }
        let (Some(first), Some(last)) = (first, last) else {
            continue;
        };
        let metadata = TdmMetadata::builder()
            .time_system("UTC")
            .start_time(ep(first)?)
            .stop_time(ep(last)?)
            .participant_1(name.clone())
            .participant_2(o.vehicle.clone())
            .mode(TdmMode::Sequential)
            .path(TdmPath("1,2,1".into()))
            .timetag_ref(TdmTimetagRef::Receive)
            .range_units(TdmRangeUnits::Km)
            .angle_type(TdmAngleType::Azel)
            .comment(vec![
                "RANGE: half the round-trip light time times c (km); DOPPLER_INSTANTANEOUS: its rate with respect to the reception time tag (km/s)".to_string(),
            ])
            .build();
        segments.push(TdmSegment {
            metadata,
            data: TdmData {
                comment: Vec::new(),
                observations: obs,
            },
        });
    }
    if track.points.iter().any(|p| {
        p.radar
            .is_none_or(|r| !stations.iter().any(|(_, s)| *s == r.site))
    }) {
        return Err(other(
            "every point of a TDM must be a radar measurement from a named station".into(),
        ));
    }
    let tdm = Tdm::builder()
        .header(
            TdmHeader::builder()
                .comment(o.comments.clone())
                .creation_date(ep(o.creation)?)
                .originator(o.originator.clone())
                .build(),
        )
        .body(TdmBody::builder().segments(segments).build())
        .build();
    let text = match o.encoding {
        Encoding::Kvn => tdm.to_kvn().map(|t| super::with_kvn_comments_wrapped(&t)),
        Encoding::Xml => tdm.to_xml().map(|x| with_xml_root_attributes(&x, "tdm")),
    }
    .map_err(|e| other(e.to_string()))?;
    out.write_all(text.as_bytes())
}

/// Names for the distinct sites of a radar track, in order of first appearance:
/// `SITE_1`, `SITE_2`, ...
pub fn station_names(track: &Track) -> Vec<(String, Site)> {
    let mut out: Vec<(String, Site)> = Vec::new();
    for p in &track.points {
        if let Some(r) = p.radar {
            if !out.iter().any(|(_, s)| *s == r.site) {
                out.push((format!("SITE_{}", out.len() + 1), r.site));
            }
        }
    }
    out
}
