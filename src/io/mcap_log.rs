//! Run logs as MCAP: JSON messages with `jsonschema` schemas (Foxglove's well-known
//! ones under their exact names `foxglove.X`, ours as `reentry.X`), metadata and
//! attachments, with the summary, chunk indexes and statistics. The file is written
//! under a temporary name beside its target and renamed when complete.

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use mcap::records::{MessageHeader, Metadata};
use mcap::{Attachment, WriteOptions, Writer};
use serde_json::{json, Value};

use crate::error::Error;

/// JSON Schema of Foxglove's `foxglove.LocationFix`, with our optional velocity.
pub const LOCATION_FIX_SCHEMA: &str = r#"{
  "title": "foxglove.LocationFix",
  "description": "A navigation satellite fix for any Global Navigation Satellite System",
  "type": "object",
  "properties": {
    "timestamp": {"type": "object", "title": "time", "properties": {"sec": {"type": "integer", "minimum": 0}, "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999}}},
    "frame_id": {"type": "string"},
    "latitude": {"type": "number", "description": "Latitude in degrees"},
    "longitude": {"type": "number", "description": "Longitude in degrees"},
    "altitude": {"type": "number", "description": "Altitude in meters"},
    "position_covariance": {"type": "array", "items": {"type": "number"}, "minItems": 9, "maxItems": 9, "description": "Position covariance (m^2) in the ENU frame, row-major 3x3"},
    "position_covariance_type": {"type": "integer", "oneOf": [{"title": "UNKNOWN", "const": 0}, {"title": "APPROXIMATED", "const": 1}, {"title": "DIAGONAL_KNOWN", "const": 2}, {"title": "KNOWN", "const": 3}]},
    "velocity_enu_m_s": {"type": "array", "items": {"type": "number"}, "minItems": 3, "maxItems": 3, "description": "reentry-fit extension: Earth-relative velocity east, north, up (m/s)"}
  }
}"#;

/// JSON Schema of Foxglove's `foxglove.Log`.
pub const LOG_SCHEMA: &str = r#"{
  "title": "foxglove.Log",
  "type": "object",
  "properties": {
    "timestamp": {"type": "object", "properties": {"sec": {"type": "integer", "minimum": 0}, "nsec": {"type": "integer", "minimum": 0, "maximum": 999999999}}},
    "level": {"type": "integer", "oneOf": [{"title": "UNKNOWN", "const": 0}, {"title": "DEBUG", "const": 1}, {"title": "INFO", "const": 2}, {"title": "WARNING", "const": 3}, {"title": "ERROR", "const": 4}, {"title": "FATAL", "const": 5}]},
    "message": {"type": "string"},
    "name": {"type": "string"},
    "file": {"type": "string"},
    "line": {"type": "integer", "minimum": 0}
  }
}"#;

/// A schema of our own: every listed field a number.
pub fn numeric_schema(title: &str, fields: &[&str]) -> String {
    let props: serde_json::Map<String, Value> = fields
        .iter()
        .map(|f| ((*f).to_string(), json!({"type": "number"})))
        .collect();
    json!({"title": title, "type": "object", "properties": props}).to_string()
}

/// Foxglove time of `t_s` seconds (negative times clamp to zero).
pub fn stamp(t_s: f64) -> Value {
    let ns = time_ns(t_s);
    json!({"sec": ns / 1_000_000_000, "nsec": ns % 1_000_000_000})
}

/// Nanoseconds of `t_s` seconds, the MCAP log time (negative times clamp to zero).
pub fn time_ns(t_s: f64) -> u64 {
    (t_s.max(0.0) * 1e9).round() as u64
}

/// An MCAP file being written.
pub struct McapLog {
    writer: Writer<BufWriter<File>>,
    tmp: tempfile::TempPath,
    path: PathBuf,
    channels: HashMap<String, (u16, u32)>,
    schemas: HashMap<String, u16>,
    /// Messages held until `finish`, which writes them in log-time order (as a
    /// recorder would): a truncated log then holds the start of the flight.
    pending: Vec<(MessageHeader, Vec<u8>)>,
}

impl McapLog {
    /// Starts a log that will be `path` when [`McapLog::finish`] succeeds.
    pub fn create(path: &Path) -> Result<Self, Error> {
        let out_err = |source: std::io::Error| Error::Output {
            path: path.to_path_buf(),
            source,
        };
        let tmp = super::atomic::temp_beside(path).map_err(out_err)?;
        let (file, tmp) = tmp.into_parts();
        let writer = WriteOptions::new()
            .profile("")
            .use_chunks(true)
            .chunk_size(Some(256 * 1024))
            .compression(None)
            .emit_statistics(true)
            .emit_chunk_indexes(true)
            .emit_metadata_indexes(true)
            .emit_attachment_indexes(true)
            .create(BufWriter::new(file))
            .map_err(|e| out_err(std::io::Error::other(e)))?;
        Ok(McapLog {
            writer,
            tmp,
            path: path.to_path_buf(),
            channels: HashMap::new(),
            schemas: HashMap::new(),
            pending: Vec::new(),
        })
    }

    fn err(&self, e: mcap::McapError) -> Error {
        Error::Output {
            path: self.path.clone(),
            source: std::io::Error::other(e),
        }
    }

    /// Declares `topic` with the schema `schema_name` (JSON Schema text).
    pub fn channel(&mut self, topic: &str, schema_name: &str, schema: &str) -> Result<(), Error> {
        let sid = match self.schemas.get(schema_name) {
            Some(&id) => id,
            None => {
                let id = self
                    .writer
                    .add_schema(schema_name, "jsonschema", schema.as_bytes())
                    .map_err(|e| self.err(e))?;
                self.schemas.insert(schema_name.to_string(), id);
                id
            }
        };
        let cid = self
            .writer
            .add_channel(sid, topic, "json", &BTreeMap::new())
            .map_err(|e| self.err(e))?;
        self.channels.insert(topic.to_string(), (cid, 0));
        Ok(())
    }

    /// Writes one JSON message on `topic` (declared first) at `t_s`.
    pub fn message(&mut self, topic: &str, t_s: f64, msg: &Value) -> Result<(), Error> {
        let (cid, seq) = *self
            .channels
            .get(topic)
            .unwrap_or_else(|| panic!("channel {topic} not declared"));
        let data = serde_json::to_vec(msg).expect("JSON values serialize");
        let t = time_ns(t_s);
        let header = MessageHeader {
            channel_id: cid,
            sequence: seq,
            log_time: t,
            publish_time: t,
        };
        self.pending.push((header, data));
        self.channels.insert(topic.to_string(), (cid, seq + 1));
        Ok(())
    }

    /// A metadata record.
    pub fn metadata(&mut self, name: &str, entries: BTreeMap<String, String>) -> Result<(), Error> {
        self.writer
            .write_metadata(&Metadata {
                name: name.into(),
                metadata: entries,
            })
            .map_err(|e| self.err(e))
    }

    /// An attachment.
    pub fn attachment(&mut self, name: &str, media_type: &str, data: Vec<u8>) -> Result<(), Error> {
        self.writer
            .attach(&Attachment {
                log_time: 0,
                create_time: 0,
                name: name.into(),
                media_type: media_type.into(),
                data: std::borrow::Cow::Owned(data),
            })
            .map_err(|e| self.err(e))
    }

    /// Writes the messages in log-time order (stable), the summary section, and
    /// renames the file to its final name.
    pub fn finish(mut self) -> Result<(), Error> {
        let mut pending = std::mem::take(&mut self.pending);
        pending.sort_by_key(|(h, _)| h.log_time);
        for (header, data) in &pending {
            self.writer
                .write_to_known_channel(header, data)
                .map_err(|e| self.err(e))?;
        }
        self.writer.finish().map_err(|e| self.err(e))?;
        let McapLog {
            writer, tmp, path, ..
        } = self;
        let mut inner = writer.into_inner();
        inner.flush().map_err(|source| Error::Output {
            path: path.clone(),
            source,
        })?;
        drop(inner);
        tmp.persist(&path).map_err(|e| Error::Output {
            path: path.clone(),
            source: e.error,
        })?;
        std::fs::File::open(&path)
            .and_then(|f| super::atomic::readable(&f))
            .map_err(|source| Error::Output { path, source })
    }
}
