//! Run logs as MCAP: JSON messages with `jsonschema` schemas, metadata and
//! attachments, with the summary, chunk indexes and statistics. Every message is a
//! [`Message`] on a typed [`Channel`] (`crate::messages`): its schema is the one
//! derived from its type, and a message that would not read back as that type is
//! refused before anything is written. The file is written under a temporary name
//! beside its target and renamed when complete.

use std::collections::{BTreeMap, HashMap};
use std::fs::File;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};

use mcap::records::{MessageHeader, Metadata};
use mcap::{Attachment, WriteOptions, Writer};

use crate::error::Error;
use crate::messages::{Channel, Message};

/// Nanoseconds of `t_s` seconds, the MCAP log time (negative times clamp to zero).
pub fn time_ns(t_s: f64) -> u64 {
    (t_s.max(0.0) * 1e9).round() as u64
}

/// An MCAP file being written.
pub struct McapLog {
    writer: Writer<BufWriter<File>>,
    tmp: tempfile::TempPath,
    path: PathBuf,
    /// Topic → (channel id, next sequence number, schema name).
    channels: HashMap<String, (u16, u32, &'static str)>,
    /// Schema name → schema id.
    schemas: HashMap<&'static str, u16>,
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

    /// Declares `channel` with its message's schema (once; declaring it again is a
    /// no-op). A topic declared with another message type is an error.
    pub fn declare<M: Message>(&mut self, channel: &Channel<M>) -> Result<(), Error> {
        let topic = channel.topic();
        if let Some(&(_, _, name)) = self.channels.get(topic) {
            return if name == M::SCHEMA_NAME {
                Ok(())
            } else {
                Err(self.misuse(format!(
                    "{topic} is a {name} channel, not {}",
                    M::SCHEMA_NAME
                )))
            };
        }
        let sid = match self.schemas.get(M::SCHEMA_NAME) {
            Some(&id) => id,
            None => {
                let text = crate::messages::schema::<M>().to_string();
                let id = self
                    .writer
                    .add_schema(M::SCHEMA_NAME, "jsonschema", text.as_bytes())
                    .map_err(|e| self.err(e))?;
                self.schemas.insert(M::SCHEMA_NAME, id);
                id
            }
        };
        let cid = self
            .writer
            .add_channel(sid, topic, "json", &BTreeMap::new())
            .map_err(|e| self.err(e))?;
        self.channels
            .insert(topic.to_string(), (cid, 0, M::SCHEMA_NAME));
        Ok(())
    }

    /// Writes `msg` on `channel` (declared on first use) at `t_s`. A message that
    /// would not read back as `M` (a NaN where a number is required: JSON writes
    /// it as null) is an error naming the channel and the field.
    pub fn write<M: Message>(
        &mut self,
        channel: &Channel<M>,
        t_s: f64,
        msg: &M,
    ) -> Result<(), Error> {
        self.declare(channel)?;
        let topic = channel.topic();
        let value = serde_json::to_value(msg)
            .map_err(|e| self.misuse(format!("{topic} message at {t_s} s: {e}")))?;
        if let Err(e) = serde_path_to_error::deserialize::<_, M>(&value) {
            return Err(self.misuse(format!(
                "{topic} message at {t_s} s would not read back: field `{}`: {}",
                e.path(),
                e.inner()
            )));
        }
        let data = serde_json::to_vec(&value).expect("JSON values serialize");
        let entry = self.channels.get_mut(topic).expect("declared above");
        let t = time_ns(t_s);
        let header = MessageHeader {
            channel_id: entry.0,
            sequence: entry.1,
            log_time: t,
            publish_time: t,
        };
        entry.1 += 1;
        self.pending.push((header, data));
        Ok(())
    }

    fn misuse(&self, what: String) -> Error {
        Error::Output {
            path: self.path.clone(),
            source: std::io::Error::other(what),
        }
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
