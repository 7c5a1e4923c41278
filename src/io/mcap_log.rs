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

pub use crate::messages::time_ns;

/// The metadata record of a log whose times were shifted because some were
/// negative (MCAP log times are unsigned): key `origin_s`, the time (s, a whole
/// number, < 0) that log time 0 stands for. A reader adds it to every log time.
pub const LOG_TIME_ORIGIN: &str = "reentry.log_time";

/// The metadata record of a log whose track is dated: key `epoch_utc`, the UTC
/// (ISO-8601) of the track's t = 0. A reader dates the track it reads with it, so
/// that a refit of the log reports UTC times and flies the air the track's date
/// gives (`--atmosphere auto`), as the track's own fit did.
pub const TRACK_EPOCH: &str = "reentry.track_epoch";

/// Where a log's bytes go: a temporary file beside the target (renamed at the
/// end), or memory for a special-file target (a device, a FIFO: not seekable, and
/// never replaced), copied to it at the end.
enum Sink {
    File(BufWriter<File>),
    Memory(std::io::Cursor<Vec<u8>>),
}

impl Write for Sink {
    fn write(&mut self, buf: &[u8]) -> std::io::Result<usize> {
        match self {
            Sink::File(f) => f.write(buf),
            Sink::Memory(m) => m.write(buf),
        }
    }
    fn flush(&mut self) -> std::io::Result<()> {
        match self {
            Sink::File(f) => f.flush(),
            Sink::Memory(m) => m.flush(),
        }
    }
}

impl std::io::Seek for Sink {
    fn seek(&mut self, pos: std::io::SeekFrom) -> std::io::Result<u64> {
        match self {
            Sink::File(f) => f.seek(pos),
            Sink::Memory(m) => m.seek(pos),
        }
    }
}

/// The MCAP writer of every log: uncompressed 256-KiB chunks, with statistics and
/// the chunk, metadata and attachment indexes.
fn writer(sink: Sink) -> std::io::Result<Writer<Sink>> {
    WriteOptions::new()
        .profile("")
        .use_chunks(true)
        .chunk_size(Some(256 * 1024))
        .compression(None)
        .emit_statistics(true)
        .emit_chunk_indexes(true)
        .emit_metadata_indexes(true)
        .emit_attachment_indexes(true)
        .create(sink)
        .map_err(std::io::Error::other)
}

/// An MCAP file being written.
pub struct McapLog {
    writer: Writer<Sink>,
    /// The temporary file (None for a special-file target).
    tmp: Option<tempfile::TempPath>,
    path: PathBuf,
    /// Topic → (channel id, next sequence number, schema name).
    channels: HashMap<String, (u16, u32, &'static str)>,
    /// Schema name → schema id.
    schemas: HashMap<&'static str, u16>,
    /// Messages held until `finish`, which writes them in log-time order (as a
    /// recorder would): a truncated log then holds the start of the flight.
    pending: Vec<(MessageHeader, Vec<u8>, f64)>,
    /// A live log ([`McapLog::create_live`]): the time (s) log time 0 stands for;
    /// its messages are written as they come, at the path itself.
    live_origin_s: Option<f64>,
}

impl McapLog {
    /// Starts a log that will be `path` when [`McapLog::finish`] succeeds.
    pub fn create(path: &Path) -> Result<Self, Error> {
        let out_err = |source: std::io::Error| Error::Output {
            path: path.to_path_buf(),
            source,
        };
        let (sink, tmp) = match super::atomic::target(path) {
            super::atomic::Target::Directory => {
                return Err(out_err(std::io::Error::other(
                    "is a directory: give a file name",
                )))
            }
            super::atomic::Target::Special => {
                // Opened now, so that a FIFO without a reader fails before the run.
                drop(super::atomic::open_special(path).map_err(out_err)?);
                (Sink::Memory(std::io::Cursor::new(Vec::new())), None)
            }
            super::atomic::Target::Regular => {
                let (file, tmp) = super::atomic::temp_beside(path)
                    .map_err(out_err)?
                    .into_parts();
                (Sink::File(BufWriter::new(file)), Some(tmp))
            }
        };
        let writer = writer(sink).map_err(out_err)?;
        Ok(McapLog {
            writer,
            tmp,
            path: path.to_path_buf(),
            channels: HashMap::new(),
            schemas: HashMap::new(),
            pending: Vec::new(),
            live_origin_s: None,
        })
    }

    /// Starts a log written as it goes, at `path` itself (not renamed at the end),
    /// for a run that lasts (`reentry-fit watch --log`): each message is written
    /// when it is given, and [`McapLog::flush`] closes the chunk so far, so that a
    /// reader of the growing file sees every message up to the last flush (MCAP's
    /// chunks read without the summary, which `finish` writes). Log time 0 is
    /// `origin_s` (a whole number of seconds, at most 0: the metadata
    /// [`LOG_TIME_ORIGIN`] says so when it is not 0); a message before it is an
    /// error. A special file (a device, a FIFO) is refused: it cannot grow in place.
    pub fn create_live(path: &Path, origin_s: f64) -> Result<Self, Error> {
        let out_err = |source: std::io::Error| Error::Output {
            path: path.to_path_buf(),
            source,
        };
        if !matches!(super::atomic::target(path), super::atomic::Target::Regular) {
            return Err(out_err(std::io::Error::other(
                "a live log grows in place: give a regular file",
            )));
        }
        let file = File::create(path).map_err(out_err)?;
        let writer = writer(Sink::File(BufWriter::new(file))).map_err(out_err)?;
        let mut log = McapLog {
            writer,
            tmp: None,
            path: path.to_path_buf(),
            channels: HashMap::new(),
            schemas: HashMap::new(),
            pending: Vec::new(),
            live_origin_s: Some(origin_s.min(0.0).floor()),
        };
        if origin_s < 0.0 {
            log.metadata(
                LOG_TIME_ORIGIN,
                BTreeMap::from([("origin_s".to_string(), origin_s.floor().to_string())]),
            )?;
        }
        Ok(log)
    }

    /// Writes what a live log holds so far to its file (closing the chunk being
    /// filled); nothing for a log written at its end.
    pub fn flush(&mut self) -> Result<(), Error> {
        if self.live_origin_s.is_none() {
            return Ok(());
        }
        self.writer.flush().map_err(|e| self.err(e))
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
        let shifted = t_s - self.live_origin_s.unwrap_or(0.0);
        if self.live_origin_s.is_some() && shifted < 0.0 {
            return Err(self.misuse(format!(
                "{topic} message at {t_s} s: before the live log's origin"
            )));
        }
        let entry = self.channels.get_mut(topic).expect("declared above");
        let t = time_ns(shifted);
        let header = MessageHeader {
            channel_id: entry.0,
            sequence: entry.1,
            log_time: t,
            publish_time: t,
        };
        entry.1 += 1;
        if self.live_origin_s.is_some() {
            return self
                .writer
                .write_to_known_channel(&header, &data)
                .map_err(|e| self.err(e));
        }
        self.pending.push((header, data, t_s));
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
        // Times before 0 cannot be log times: shift the whole log by a whole number
        // of seconds and say so (a reader adds it back).
        let first = pending.iter().map(|p| p.2).fold(f64::INFINITY, f64::min);
        if first < 0.0 {
            let origin = first.floor();
            for (h, _, t_s) in &mut pending {
                h.log_time = time_ns(*t_s - origin);
                h.publish_time = h.log_time;
            }
            self.metadata(
                LOG_TIME_ORIGIN,
                BTreeMap::from([("origin_s".to_string(), origin.to_string())]),
            )?;
        }
        pending.sort_by_key(|(h, _, _)| h.log_time);
        for (header, data, _) in &pending {
            self.writer
                .write_to_known_channel(header, data)
                .map_err(|e| self.err(e))?;
        }
        self.writer.finish().map_err(|e| self.err(e))?;
        let McapLog {
            writer, tmp, path, ..
        } = self;
        let out_err = |source| Error::Output {
            path: path.clone(),
            source,
        };
        let mut inner = writer.into_inner();
        inner.flush().map_err(out_err)?;
        let tmp = match (inner, tmp) {
            // A live log is its file already.
            (Sink::File(_), None) => return Ok(()),
            (Sink::Memory(bytes), None) => {
                return super::atomic::open_special(&path)
                    .and_then(|mut f| f.write_all(bytes.get_ref()))
                    .map_err(out_err);
            }
            (_, Some(tmp)) => tmp,
        };
        tmp.persist(&path).map_err(|e| Error::Output {
            path: path.clone(),
            source: e.error,
        })?;
        std::fs::File::open(&path)
            .and_then(|f| super::atomic::readable(&f))
            .map_err(|source| Error::Output { path, source })
    }
}
