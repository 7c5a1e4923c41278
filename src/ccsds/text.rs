//! A message's text as the standards and other tools write it, made what the
//! `ccsds-ndm` crate reads, with every line number kept.
//!
//! The crate's KVN parser wants each keyword at the start of its line and no blank
//! line between `META_STOP` and `DATA_START`; the standards allow both (503.0-B-2
//! §4.2.7: blanks before a keyword; §4.2.9–10: blank lines anywhere) and Orekit,
//! beyond and the Python `ccsds-ndm` write them. Its XML reader wants the message as
//! the root, not inside an NDM combined instantiation (`<ndm>`, 505.0-B-3 §4.4).
//! [`prepare`] tidies a KVN message (leading and trailing blanks, blank lines, TABs
//! read as blanks with a note: KVN lines hold printable ASCII and blanks only; blanks
//! inside `PATH`), and takes the one message out of an `<ndm>` root, blanking the
//! rest so that every byte keeps its line and column. [`Prepared`] maps the lines of
//! the tidied text back to the file's, for the errors and the [`Lines`] index.
//! Hand-written: no crate tidies CCSDS KVN; the XML part uses quick-xml.

use std::path::Path;

use super::{encoding_of, Encoding, Lines};
use crate::error::InputError;

/// The message text to parse, and where its lines stand in the file.
#[derive(Clone, Debug)]
pub struct Prepared {
    /// The text the crate parses.
    pub text: String,
    /// For each line of `text` (0-based), the file's 1-based line and the number of
    /// characters stripped before it; None when the lines are the file's own.
    origin: Option<Vec<(usize, usize)>>,
    /// What the tidying did that the user should know.
    pub notes: Vec<String>,
}

impl Prepared {
    /// The file's line of line `l` (1-based) of the prepared text.
    pub fn line(&self, l: usize) -> usize {
        match &self.origin {
            Some(o) if l >= 1 && l <= o.len() => o[l - 1].0,
            Some(o) if l > o.len() => o.last().map_or(l, |&(n, _)| n),
            _ => l,
        }
    }

    /// `e`, which names a place in the prepared text, moved to the file's place.
    pub fn place(&self, mut e: InputError) -> InputError {
        if let (Some(o), Some(l)) = (&self.origin, e.line) {
            if l >= 1 && l <= o.len() {
                let (line, indent) = o[l - 1];
                e.line = Some(line);
                e.column = e.column.map(|c| c + indent);
            } else {
                // Past the tidied text's end (a message cut short): the file's last line.
                e.line = Some(self.line(l));
                e.column = None;
            }
        }
        e
    }

    /// The [`Lines`] index of the message, in the file's lines.
    pub fn lines(&self) -> Lines {
        let mut lines = Lines::index(&self.text);
        if self.origin.is_some() {
            for s in &mut lines.segments {
                s.start = self.line(s.start);
                for (_, l) in s.meta.iter_mut().chain(s.data.iter_mut()) {
                    *l = self.line(*l);
                }
                for l in &mut s.covariance {
                    *l = self.line(*l);
                }
            }
        }
        lines
    }

    /// Drops the prepared lines (1-based) for which `drop` is true, keeping the map.
    pub fn drop_lines(&mut self, drop: impl Fn(usize, &str) -> bool) {
        let origin: Vec<(usize, usize)> = match &self.origin {
            Some(o) => o.clone(),
            None => (1..=self.text.lines().count()).map(|l| (l, 0)).collect(),
        };
        let mut text = String::with_capacity(self.text.len());
        let mut kept = Vec::with_capacity(origin.len());
        for (i, line) in self.text.lines().enumerate() {
            if drop(i + 1, line) {
                continue;
            }
            text.push_str(line);
            text.push('\n');
            kept.push(origin.get(i).copied().unwrap_or((i + 1, 0)));
        }
        self.text = text;
        self.origin = Some(kept);
    }
}

/// Prepares the message `raw` of the file `path` whose message element is `root`
/// (`tdm` or `oem`): see the module's documentation.
pub fn prepare(path: &Path, raw: &str, root: &str) -> Result<Prepared, InputError> {
    let raw = raw.strip_prefix('\u{feff}').unwrap_or(raw);
    match encoding_of(raw) {
        Encoding::Kvn => Ok(tidy_kvn(raw)),
        Encoding::Xml => Ok(Prepared {
            text: unwrap_ndm(path, raw, root)?,
            origin: None,
            notes: Vec::new(),
        }),
    }
}

/// KVN with each line trimmed, blank lines dropped, TABs read as blanks, and blanks
/// removed inside `PATH`, `PATH_1` and `PATH_2` values (`2, 1`: Orekit reads it).
fn tidy_kvn(raw: &str) -> Prepared {
    let mut text = String::with_capacity(raw.len());
    let mut origin = Vec::new();
    let mut first_tab: Option<(usize, usize)> = None;
    let mut tabs = 0usize;
    for (i, line) in raw.lines().enumerate() {
        let n = i + 1;
        if let Some(c) = line.find('\t') {
            tabs += 1;
            first_tab.get_or_insert((n, line[..c].chars().count() + 1));
        }
        let body = line.trim_end_matches(|c: char| c == ' ' || c == '\t' || c == '\r');
        let trimmed = body.trim_start_matches([' ', '\t']);
        if trimmed.is_empty() {
            continue;
        }
        let indent = body.chars().count() - trimmed.chars().count();
        let mut l = trimmed.replace('\t', " ");
        if let Some((key, value)) = l.split_once('=') {
            let k = key.trim().to_ascii_uppercase();
            if k == "PATH" || k == "PATH_1" || k == "PATH_2" {
                let v: String = value.chars().filter(|c| !c.is_whitespace()).collect();
                l = format!("{} = {v}", key.trim());
            }
        }
        text.push_str(&l);
        text.push('\n');
        origin.push((n, indent));
    }
    let mut notes = Vec::new();
    if let Some((line, column)) = first_tab {
        notes.push(format!(
            "TAB characters on {tabs} line(s), the first at line {line}, column {column}, were read as blanks (KVN lines hold printable ASCII and blanks only)"
        ));
    }
    Prepared {
        text,
        origin: Some(origin),
        notes,
    }
}

/// The XML message `raw`, or the one `<root>` element of an `<ndm>` combined
/// instantiation with every other byte but the declaration and the newlines
/// blanked (so that lines and columns stay the file's).
fn unwrap_ndm(path: &Path, raw: &str, root: &str) -> Result<String, InputError> {
    use quick_xml::events::Event;
    let mut reader = quick_xml::Reader::from_str(raw);
    let mut depth = 0usize;
    let mut outer: Option<String> = None;
    let mut found: Vec<(usize, usize)> = Vec::new();
    let mut start: Option<usize> = None;
    loop {
        let before = reader.buffer_position() as usize;
        match reader.read_event() {
            Ok(Event::Start(e)) => {
                let name = String::from_utf8_lossy(e.local_name().as_ref()).to_ascii_lowercase();
                if depth == 0 {
                    if name != "ndm" {
                        return Ok(raw.to_string());
                    }
                    outer = Some(name);
                } else if depth == 1 && name == root {
                    let at = raw[before..].find('<').map_or(before, |k| before + k);
                    start = Some(at);
                }
                depth += 1;
            }
            Ok(Event::End(e)) => {
                depth = depth.saturating_sub(1);
                let name = String::from_utf8_lossy(e.local_name().as_ref()).to_ascii_lowercase();
                if depth == 1 && name == root {
                    if let Some(s) = start.take() {
                        found.push((s, reader.buffer_position() as usize));
                    }
                }
            }
            Ok(Event::Eof) | Err(_) => break,
            _ => {}
        }
    }
    if outer.is_none() {
        return Ok(raw.to_string());
    }
    let line_of = |pos: usize| crate::error::line_column(raw, pos).0;
    match found.as_slice() {
        [(s, e)] => {
            let (s, e) = (*s, *e);
            let decl_end = if raw.trim_start().starts_with("<?xml") {
                raw.find("?>").map_or(0, |k| k + 2)
            } else {
                0
            };
            let blank = |part: &str| -> String {
                part.bytes()
                    .map(|b| if b == b'\n' { '\n' } else { ' ' })
                    .collect()
            };
            Ok(format!(
                "{}{}{}{}",
                &raw[..decl_end.min(s)],
                blank(&raw[decl_end.min(s)..s]),
                &raw[s..e],
                blank(&raw[e..])
            ))
        }
        [] => Err(InputError::whole_file(
            path,
            format!("an NDM combined instantiation (root <ndm>) without a <{root}> message"),
        )),
        [_, (s2, _), ..] => Err(InputError::at_line(
            path,
            line_of(*s2),
            None,
            format!(
                "an <ndm> with {} <{root}> messages: reentry-fit reads one track per file (put each in its own file)",
                found.len()
            ),
        )),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn kvn_is_tidied_and_its_lines_map_back_to_the_file() {
        let raw = "CCSDS_TDM_VERS = 2.0\n  CREATION_DATE = 2026-01-01T00:00:00\n\tORIGINATOR = X   \nMETA_START\nPATH = 2, 1\nMETA_STOP\n\n   \nDATA_START\n";
        let p = prepare(Path::new("m.tdm"), raw, "tdm").unwrap();
        assert_eq!(
            p.text,
            "CCSDS_TDM_VERS = 2.0\nCREATION_DATE = 2026-01-01T00:00:00\nORIGINATOR = X\nMETA_START\nPATH = 2,1\nMETA_STOP\nDATA_START\n"
        );
        assert_eq!(p.line(7), 9);
        assert_eq!(p.line(2), 2);
        assert!(p.notes[0].contains("line 3, column 1"), "{:?}", p.notes);
        let e = p.place(InputError::at_line(Path::new("m.tdm"), 2, Some(1), "x"));
        assert_eq!((e.line, e.column), (Some(2), Some(3)));
    }

    #[test]
    fn a_message_inside_an_ndm_keeps_its_lines_and_columns() {
        let raw = "<?xml version=\"1.0\"?>\n<ndm>\n  <tdm id=\"CCSDS_TDM_VERS\" version=\"2.0\">\n<header/>\n  </tdm>\n</ndm>\n";
        let t = prepare(Path::new("m.xml"), raw, "tdm").unwrap().text;
        assert_eq!(t.len(), raw.len());
        assert!(t.starts_with("<?xml version=\"1.0\"?>\n     \n  <tdm id="));
        assert!(!t.contains("ndm>"));
        let two = raw.replace("</ndm>", "<tdm></tdm></ndm>");
        let e = prepare(Path::new("m.xml"), &two, "tdm").unwrap_err();
        assert!(e.message.contains("2 <tdm> messages"), "{}", e.message);
    }
}
