//! Places in an NDM/XML message (505.0-B-3), for the refusals the `ccsds-ndm` crate
//! makes without one: its XML reader is serde's, whose errors ("missing field
//! `EPOCH`", "Value for 'Percentage' is out of range: 4600") name neither the line
//! nor, often, the keyword. These scans of the text with quick-xml find the element
//! an error is about, so that each refusal names its line and its keyword.

use std::path::Path;

use quick_xml::events::Event;

use crate::error::{line_column, InputError};

/// An element of the document: its local name, the byte range of its start tag's
/// `<` to the end of its end tag, and its direct children's names.
#[derive(Clone, Debug)]
struct Element {
    name: String,
    start: usize,
    end: usize,
    children: Vec<String>,
    /// Its text, if it has no children (trimmed).
    text: String,
}

/// Every element of `text`, in the order of their start tags (an unreadable
/// document gives those before the fault).
fn elements(text: &str) -> Vec<Element> {
    let mut reader = quick_xml::Reader::from_str(text);
    let mut all: Vec<Element> = Vec::new();
    let mut open: Vec<usize> = Vec::new();
    loop {
        let before = reader.buffer_position() as usize;
        let at = |pos: usize| {
            text[pos.min(text.len())..]
                .find('<')
                .map_or(pos, |k| pos + k)
        };
        match reader.read_event() {
            Ok(ev @ (Event::Start(_) | Event::Empty(_))) => {
                let (e, empty) = match &ev {
                    Event::Start(e) => (e, false),
                    Event::Empty(e) => (e, true),
                    _ => unreachable!("matched above"),
                };
                let name = String::from_utf8_lossy(e.local_name().as_ref()).to_string();
                if let Some(&p) = open.last() {
                    all[p].children.push(name.clone());
                }
                all.push(Element {
                    name,
                    start: at(before),
                    end: reader.buffer_position() as usize,
                    children: Vec::new(),
                    text: String::new(),
                });
                if !empty {
                    open.push(all.len() - 1);
                }
            }
            Ok(Event::Text(t)) => {
                if let Some(&p) = open.last() {
                    let s = String::from_utf8_lossy(t.as_ref()).trim().to_string();
                    if !s.is_empty() {
                        all[p].text.push_str(&s);
                    }
                }
            }
            Ok(Event::End(_)) => {
                if let Some(p) = open.pop() {
                    all[p].end = reader.buffer_position() as usize;
                }
            }
            Ok(Event::Eof) | Err(_) => break,
            _ => {}
        }
    }
    all
}

fn line_of(text: &str, pos: usize) -> usize {
    line_column(text, pos).0
}

/// The `<segment>`s of the TDM `text`, in order: the line of each, and the data
/// element of each of its `<observation>`s.
pub fn segment_keys(text: &str) -> Vec<(usize, Vec<String>)> {
    let all = elements(text);
    let mut out: Vec<(usize, usize, Vec<String>)> = all
        .iter()
        .filter(|e| e.name == "segment")
        .map(|e| (e.start, e.end, Vec::new()))
        .collect();
    for e in all.iter().filter(|e| e.name == "observation") {
        if let Some(seg) = out.iter_mut().find(|s| s.0 <= e.start && e.start < s.1) {
            seg.2.extend(
                e.children
                    .iter()
                    .filter(|c| *c != "EPOCH" && *c != "COMMENT")
                    .cloned(),
            );
        }
    }
    out.into_iter()
        .map(|(start, _, keys)| (line_of(text, start), keys))
        .collect()
}

/// `text` with every `<observation>` whose data element is one of `keys` blanked,
/// and every `<segment>` whose index (from 0) is in `segments` (newlines kept, so
/// that lines and columns stay).
pub fn drop_observations(text: &str, keys: &[&str], segments: &[usize]) -> String {
    let mut bytes = text.as_bytes().to_vec();
    let mut blank = |start: usize, end: usize| {
        for b in &mut bytes[start..end.min(text.len())] {
            if *b != b'\n' {
                *b = b' ';
            }
        }
    };
    let mut segment = 0;
    for e in elements(text) {
        if e.name == "segment" {
            if segments.contains(&segment) {
                blank(e.start, e.end);
            }
            segment += 1;
        } else if e.name == "observation" && e.children.iter().any(|c| keys.contains(&c.as_str())) {
            blank(e.start, e.end);
        }
    }
    String::from_utf8(bytes).expect("ASCII blanks replace whole elements")
}

/// Checks each `<observation>` of the TDM `text`: an `<EPOCH>` and one data element,
/// a 503.0-B-2 data keyword (the crate says only "Missing TDM observation data" or
/// "missing field `EPOCH`", for the whole file); `is_data_keyword` tells the table's
/// keywords.
pub fn check_tdm(
    path: &Path,
    text: &str,
    is_data_keyword: fn(&str) -> bool,
) -> Result<(), InputError> {
    for e in elements(text) {
        if e.name != "observation" {
            continue;
        }
        let at = |msg: String| InputError::at_line(path, line_of(text, e.start), None, msg);
        if !e.children.iter().any(|c| c == "EPOCH") {
            return Err(at("<observation> has no <EPOCH>".into()));
        }
        let data: Vec<&String> = e
            .children
            .iter()
            .filter(|c| *c != "EPOCH" && *c != "COMMENT")
            .collect();
        match data.as_slice() {
            [key] if is_data_keyword(key) => {}
            [key] => {
                return Err(at(format!(
                    "<observation> holds <{key}>, which is not a TDM data keyword (503.0-B-2 table 3-5)"
                )))
            }
            [] => return Err(at("<observation> has <EPOCH> but no data element".into())),
            more => {
                return Err(at(format!(
                    "<observation> holds {} data elements ({}): one per observation (503.0-B-2 §4.3)",
                    more.len(),
                    more.iter().map(|s| s.as_str()).collect::<Vec<_>>().join(", ")
                )))
            }
        }
    }
    Ok(())
}

/// The line and name of the first element that lacks the child `field`, among the
/// kinds of element that have it elsewhere in `text`, or else the kinds the
/// standards give it to (`EPOCH` to an observation or a state, `TIME_SYSTEM` to a
/// segment's metadata, ...).
pub fn locate_missing(text: &str, field: &str) -> Option<(usize, String)> {
    let all = elements(text);
    let mut parents: Vec<String> = all
        .iter()
        .filter(|e| e.children.iter().any(|c| c == field))
        .map(|e| e.name.clone())
        .collect();
    if parents.is_empty() {
        parents = match field {
            "EPOCH" => vec!["observation", "stateVector", "covarianceMatrix"],
            "CREATION_DATE" | "ORIGINATOR" => vec!["header"],
            "header" | "body" => vec!["tdm", "oem", "rdm"],
            "segment" => vec!["body"],
            "metadata" | "data" => vec!["segment"],
            _ => vec!["metadata"],
        }
        .into_iter()
        .map(String::from)
        .collect();
    }
    all.iter()
        .find(|e| parents.contains(&e.name) && !e.children.iter().any(|c| c == field))
        .map(|e| (line_of(text, e.start), e.name.clone()))
}

/// The line and name of the first element whose text is `value`.
pub fn locate_value(text: &str, value: &str) -> Option<(usize, String)> {
    elements(text)
        .into_iter()
        .find(|e| e.children.is_empty() && e.text == value)
        .map(|e| (line_of(text, e.start), e.name))
}

#[cfg(test)]
mod tests {
    use super::*;

    const TDM: &str = "<tdm>\n<body>\n<segment>\n<metadata>\n<TIME_SYSTEM>UTC</TIME_SYSTEM>\n</metadata>\n<data>\n<observation>\n<EPOCH>2020-01-01T00:00:00</EPOCH>\n<RANGE>1</RANGE>\n</observation>\n<observation>\n<RANGE>2</RANGE>\n</observation>\n<observation><EPOCH>x</EPOCH><RHUMIDITY>4600</RHUMIDITY></observation>\n</data>\n</segment>\n</body>\n</tdm>\n";

    #[test]
    fn refusals_find_their_element() {
        assert_eq!(
            locate_missing(TDM, "EPOCH"),
            Some((12, "observation".into()))
        );
        assert_eq!(
            locate_missing(TDM, "PARTICIPANT_1"),
            Some((4, "metadata".into()))
        );
        assert_eq!(locate_value(TDM, "4600"), Some((15, "RHUMIDITY".into())));
        let e = check_tdm(Path::new("m.xml"), TDM, |k| k == "RANGE").unwrap_err();
        assert_eq!(e.line, Some(12));
        let t = drop_observations(TDM, &["RHUMIDITY"], &[]);
        assert_eq!(
            (t.len(), t.lines().count()),
            (TDM.len(), TDM.lines().count())
        );
        assert!(!t.contains("RHUMIDITY") && t.contains("<segment>"));
        let keys = segment_keys(TDM);
        assert_eq!(keys.len(), 1);
        assert!(keys[0].1.iter().any(|k| k == "RHUMIDITY"));
        let t = drop_observations(TDM, &[], &[0]);
        assert!(!t.contains("<segment>") && t.contains("<body>"));
    }
}
