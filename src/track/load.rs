//! [`load`]: a track from whatever holds it (a file, bytes, columns in memory),
//! read by the reader its content calls for, never by its name's extension.
//!
//! What the bytes are is decided by what they begin with ([`Format::of`]): the
//! MCAP magic; an XML root element `<tdm>` or `<oem>`; a KVN message's first
//! keyword `CCSDS_TDM_VERS` or `CCSDS_OEM_VERS` (another CCSDS message is refused
//! by its name); anything else is a track CSV. A TDM named `.txt`, a GMAT ephemeris
//! named `.eph` read as what they are.
//!
//! Then, for every format alike: the options are checked against the track (a site
//! for a position track, a range-rate sigma without range rates, stations for
//! anything but a TDM), the datum in force is decided with its reason (the
//! options', else what the track says, else its format's default), and the
//! reader's notes and that reason become the track's notes, which a fit's report
//! carries.

use std::path::{Path, PathBuf};

use crate::ccsds;
use crate::error::{Error, InputError};

use super::columns::{track_from_columns, Column};
use super::options::LoadOptions;
use super::types::{datum_in_force, Format, Geodetic, Track};

/// Where a track comes from.
#[derive(Clone, Copy, Debug)]
pub enum Source<'a> {
    /// A file.
    Path(&'a Path),
    /// The bytes of a file, `name` naming them in messages and in the report.
    Bytes {
        /// The name (a path, or e.g. `<stdin>`).
        name: &'a Path,
        /// The content.
        bytes: &'a [u8],
    },
    /// Named columns in memory, with the names and units of a track CSV's
    /// (docs/formats.md, "Track CSV"); rows are counted from 1 in messages.
    Columns {
        /// The name in messages and in the report (`<memory>`).
        name: &'a Path,
        /// The columns, each a name and its values.
        columns: &'a [(String, Column)],
        /// The datum the columns' positions are in, if the caller says (a CSV's
        /// `# datum:` line).
        datum: Option<Geodetic>,
    },
}

impl<'a> Source<'a> {
    /// The bytes of a file named `name`.
    pub fn bytes(name: &'a Path, bytes: &'a [u8]) -> Self {
        Source::Bytes { name, bytes }
    }

    /// The name the track is known by.
    pub fn name(&self) -> &'a Path {
        match *self {
            Source::Path(p) => p,
            Source::Bytes { name, .. } | Source::Columns { name, .. } => name,
        }
    }
}

impl<'a> From<&'a Path> for Source<'a> {
    fn from(p: &'a Path) -> Self {
        Source::Path(p)
    }
}

impl<'a> From<&'a PathBuf> for Source<'a> {
    fn from(p: &'a PathBuf) -> Self {
        Source::Path(p)
    }
}

impl<'a> From<&'a String> for Source<'a> {
    fn from(p: &'a String) -> Self {
        Source::Path(Path::new(p))
    }
}

impl<'a> From<&'a str> for Source<'a> {
    fn from(p: &'a str) -> Self {
        Source::Path(Path::new(p))
    }
}

impl Format {
    /// What `bytes` hold, from what they begin with (see the module's doc); a CCSDS
    /// message of another kind is refused by its name.
    pub fn of(bytes: &[u8]) -> Result<Format, String> {
        if bytes.starts_with(crate::io::mcap_track::MAGIC) {
            return Ok(Format::Mcap);
        }
        // The head is enough: a root element or a first keyword is near the top.
        let head = &bytes[..bytes.len().min(64 * 1024)];
        let text = String::from_utf8_lossy(head);
        let text = text.trim_start_matches('\u{feff}').trim_start();
        if text.starts_with('<') {
            return match xml_root(text) {
                Some(r) if r.eq_ignore_ascii_case("tdm") => Ok(Format::Tdm),
                Some(r) if r.eq_ignore_ascii_case("oem") => Ok(Format::Oem),
                // An NDM combined instantiation (505.0-B-3 §4.4): by the message in it.
                Some(r) if r.eq_ignore_ascii_case("ndm") => {
                    let tdm = text.contains("<tdm") || text.contains(":tdm");
                    let oem = text.contains("<oem") || text.contains(":oem");
                    match (tdm, oem) {
                        (true, false) => Ok(Format::Tdm),
                        (false, true) => Ok(Format::Oem),
                        (true, true) => Err("an NDM combined instantiation (root <ndm>) holding both a <tdm> and an <oem>: reentry-fit reads one track per file (put each message in its own file)".into()),
                        (false, false) => Err("an NDM combined instantiation (root <ndm>) without a <tdm> or <oem> message: reentry-fit reads tracks from those".into()),
                    }
                }
                Some(r) => Err(format!("an XML document with root <{r}>: reentry-fit reads CCSDS TDM (<tdm>) and OEM (<oem>) messages, track CSV and MCAP logs")),
                None => Err("an XML document without a root element".into()),
            };
        }
        match kvn_version_key(text) {
            Some(k) if k.eq_ignore_ascii_case("CCSDS_TDM_VERS") => Ok(Format::Tdm),
            Some(k) if k.eq_ignore_ascii_case("CCSDS_OEM_VERS") => Ok(Format::Oem),
            Some(k) => Err(format!(
                "a CCSDS {} message ({k}): reentry-fit reads tracks from TDM and OEM messages",
                k.trim_start_matches("CCSDS_").trim_end_matches("_VERS")
            )),
            None => Ok(Format::Csv),
        }
    }
}

/// The name of an XML document's root element: the first tag that is not a
/// declaration, a comment or a processing instruction.
fn xml_root(text: &str) -> Option<&str> {
    let mut rest = text;
    loop {
        rest = rest.trim_start();
        if let Some(r) = rest.strip_prefix("<!--") {
            rest = &r[r.find("-->")? + 3..];
        } else if rest.starts_with("<?") || rest.starts_with("<!") {
            rest = &rest[rest.find('>')? + 1..];
        } else if let Some(r) = rest.strip_prefix('<') {
            let end = r
                .find(|c: char| c.is_whitespace() || c == '>' || c == '/')
                .unwrap_or(r.len());
            let name = &r[..end];
            // A namespace prefix (ndm:tdm) names the same element.
            return Some(name.rsplit(':').next().unwrap_or(name));
        } else {
            return None;
        }
    }
}

/// The keyword of a KVN message's first line, when it is a CCSDS version keyword
/// (`CCSDS_xxx_VERS = ...`), skipping blank lines.
fn kvn_version_key(text: &str) -> Option<&str> {
    let first = text.lines().map(str::trim).find(|l| !l.is_empty())?;
    let (key, _) = first.split_once('=')?;
    let key = key.trim();
    let upper = key.to_ascii_uppercase();
    (upper.starts_with("CCSDS_") && upper.ends_with("_VERS")).then_some(key)
}

/// A track as loaded: the track (its notes and datum set) and how it was read.
#[derive(Clone, Debug, PartialEq)]
pub struct Loaded {
    /// The track (its `datum` the datum in force, its `notes` the reader's).
    pub track: Track,
    /// What it was read as.
    pub format: Format,
    /// The datum in force: of the positions, and of the air and ground a fit of
    /// it flies.
    pub datum: Geodetic,
    /// Why (`--geodetic`, the file's line, the format's default).
    pub datum_reason: String,
}

impl Loaded {
    /// What reading the track found that the analyst should know (besides the
    /// datum's reason): the track's notes, which a fit's report carries.
    pub fn notes(&self) -> &[String] {
        &self.track.notes
    }
}

/// Loads a track from `source` with `o` (see the module's doc): the reader chosen
/// by the content, the options checked against the track, the datum in force and
/// why, the reader's notes.
///
/// ```
/// use reentry_fit::track::{load, LoadOptions};
/// let loaded = load("fixtures/thesis-marv-1hz.csv", &LoadOptions::default()).unwrap();
/// assert_eq!(loaded.track.points.len(), 1653);
/// assert_eq!(loaded.datum_reason, "the track's `# datum: sphere` line");
/// ```
pub fn load<'a>(source: impl Into<Source<'a>>, o: &LoadOptions) -> Result<Loaded, Error> {
    let source = source.into();
    o.validate()?;
    let name = source.name();
    let (mut track, format, notes) = match source {
        Source::Columns { columns, datum, .. } => {
            refuse_stations(o, name, Format::Columns)?;
            let t = track_from_columns(name, columns, datum, o)?;
            (t, Format::Columns, Vec::new())
        }
        Source::Path(path) => {
            if path.is_dir() {
                return Err(InputError::whole_file(
                    path,
                    "a directory, not a track file (fit the tracks in it with `reentry-fit batch DIR`)",
                )
                .into());
            }
            let bytes = std::fs::read(path)
                .map_err(|e| InputError::whole_file(path, format!("cannot read track: {e}")))?;
            read_bytes(path, &bytes, o)?
        }
        Source::Bytes { bytes, .. } => read_bytes(name, bytes, o)?,
    };
    o.check_against(&track)?;
    o.window(&mut track)?;
    // After --t-start/--t-end: the rows kept must be one flight.
    refuse_long_gap(&track)?;
    note_angles_only(&mut track);
    // A CCSDS reader knows no `--geodetic`: its default gives way to the options'.
    if matches!(format, Format::Tdm | Format::Oem) {
        let (d, why) = datum_in_force(o.geodetic, None, format);
        track.datum = Some(d);
        track.datum_reason = Some(why);
    }
    let datum = track.datum.expect("every reader sets the datum");
    let datum_reason = track.datum_reason.clone().unwrap_or_default();
    track.sigmas_from_options = track.is_radar() && o.radar_sigma.iter().any(Option::is_some);
    track.notes.splice(0..0, notes);
    Ok(Loaded {
        track,
        format,
        datum,
        datum_reason,
    })
}

/// The note of an angles-only track (its readers triangulated its positions).
fn note_angles_only(track: &mut Track) {
    let total = track
        .points
        .iter()
        .filter(|p| super::angles::is_angles_only(p))
        .count();
    if total > 0 {
        track.notes.push(format!(
            "angles only: {total} observations without range, their positions triangulated from two sites' lines of sight (for the first guess, the air's span and the plots; the fit uses the angles, the range rows carry no weight)"
        ));
    }
}

/// Refuses a track with a gap longer than any flight ([`crate::limits::MAX_TRACK_GAP_S`]),
/// at the row after it: a fit would fly the gap (or stop at its work limit) for
/// rows that cannot be one re-entry.
fn refuse_long_gap(track: &Track) -> Result<(), InputError> {
    let max = crate::limits::MAX_TRACK_GAP_S;
    for w in track.points.windows(2) {
        let gap = w[1].t_s - w[0].t_s;
        if gap > max {
            return Err(InputError::at_line(
                &track.source,
                w[1].line,
                None,
                format!(
                    "a gap of {gap:.0} s after the row at line {} (t = {} s): longer than any re-entry flight ({max:.0} s); these rows are two tracks, fit each on its own (--t-start/--t-end)",
                    w[0].line, w[0].t_s
                ),
            ));
        }
    }
    Ok(())
}

/// Reads `bytes` (of the file `path`) by their format: the track, the format and
/// the reader's notes.
fn read_bytes(
    path: &Path,
    bytes: &[u8],
    o: &LoadOptions,
) -> Result<(Track, Format, Vec<String>), Error> {
    let format = Format::of(bytes).map_err(|m| InputError::whole_file(path, m))?;
    // A name that says otherwise: the content decides, but a message named
    // .tdm that reads as CSV is a damaged message, not a CSV without its columns.
    if format == Format::Csv {
        let ext = path
            .extension()
            .and_then(|e| e.to_str())
            .map(str::to_ascii_lowercase);
        let expected = match ext.as_deref() {
            Some("tdm") => {
                Some("a CCSDS TDM (its first keyword CCSDS_TDM_VERS, or an XML root <tdm>)")
            }
            Some("oem") => {
                Some("a CCSDS OEM (its first keyword CCSDS_OEM_VERS, or an XML root <oem>)")
            }
            Some("mcap") => Some("an MCAP log (the MCAP magic)"),
            _ => None,
        };
        if let Some(what) = expected {
            return Err(InputError::whole_file(
                path,
                format!("named as {what} but it does not begin as one; read by its content it would be a track CSV"),
            )
            .into());
        }
    }
    Ok(match format {
        Format::Csv | Format::Columns => {
            refuse_stations(o, path, format)?;
            (
                super::csv::parse_csv_with(path, bytes, o)?,
                format,
                Vec::new(),
            )
        }
        Format::Mcap => {
            refuse_stations(o, path, format)?;
            let t = crate::io::mcap_track::parse_track(path, bytes, o)?;
            (t, format, Vec::new())
        }
        Format::Tdm => {
            if o.site.is_some() {
                return Err(Error::Usage(format!(
                    "--site LAT,LON,ALT: {} names its stations (PARTICIPANT_n); give --site NAME=LAT,LON,ALT or --sites FILE.toml",
                    path.display()
                )));
            }
            let text = crate::io::text::utf8(path, bytes)?;
            let read = ccsds::tdm::TdmReadOptions {
                sites: o.stations.clone(),
                radar_sigma: o.radar_sigma,
                radius_km: o.radius_km,
                two_way_range: o.two_way_range,
            };
            let t = ccsds::tdm::parse_tdm(path, text, &read)?;
            (t.track, format, t.notes)
        }
        Format::Oem => {
            if o.site.is_some()
                || !o.stations.is_empty()
                || o.radar_sigma.iter().any(Option::is_some)
            {
                return Err(Error::Usage(format!(
                    "--site, --sites and the radar sigma options apply to radar tracks; {} is an ephemeris (positions)",
                    path.display()
                )));
            }
            let text = crate::io::text::utf8(path, bytes)?;
            let t = ccsds::oem::parse_oem(path, text, o.radius_km)?;
            (t.track, format, t.notes)
        }
    })
}

/// Stations name the participants of a TDM; for any other track they would not act.
fn refuse_stations(o: &LoadOptions, path: &Path, format: Format) -> Result<(), Error> {
    if o.stations.is_empty() {
        return Ok(());
    }
    Err(Error::Usage(format!(
        "--sites and --site NAME=LAT,LON,ALT name the stations of a CCSDS TDM track; {} is not one ({})",
        path.display(),
        format.name()
    )))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_format_is_the_contents() {
        assert_eq!(
            Format::of(b"\xEF\xBB\xBF  CCSDS_TDM_VERS = 2.0\n"),
            Ok(Format::Tdm)
        );
        assert_eq!(Format::of(b"\nCCSDS_OEM_VERS = 3.0\n"), Ok(Format::Oem));
        assert_eq!(
            Format::of(b"<?xml version=\"1.0\"?>\n<!-- c -->\n<tdm id=\"x\">"),
            Ok(Format::Tdm)
        );
        assert_eq!(Format::of(b"<oem>"), Ok(Format::Oem));
        assert_eq!(
            Format::of(b"# datum: sphere\nt_s,lat_deg\n"),
            Ok(Format::Csv)
        );
        assert_eq!(Format::of(crate::io::mcap_track::MAGIC), Ok(Format::Mcap));
        assert!(Format::of(b"CCSDS_OPM_VERS = 2.0\n")
            .unwrap_err()
            .contains("CCSDS OPM message"));
        assert_eq!(Format::of(b"<ndm><tdm/></ndm>"), Ok(Format::Tdm));
        assert!(Format::of(b"<ndm><tdm/><oem/></ndm>")
            .unwrap_err()
            .contains("<ndm>"));
        assert!(Format::of(b"<html>").unwrap_err().contains("<html>"));
    }
}
