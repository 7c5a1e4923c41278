//! `reentry-fit replay FILE.mcap [--save FILE.rrd] [--connect URL] [--spawn]
//! [--follow]`.

use std::path::PathBuf;

use clap::Args;
use reentry_fit::error::{Error, InputError, EXIT_OK};
use reentry_fit::io::mcap_track::read_all;
use reentry_fit::replay::{layout, replay, replay_part};

#[derive(Debug, Args)]
pub struct ReplayArgs {
    /// MCAP run log (from `--log`, a fit's `--out-dir`, or a recorder).
    log: PathBuf,
    /// Save the recording here (the default, beside the input, when no sink is given).
    #[arg(long, value_name = "FILE.rrd")]
    save: Option<PathBuf>,
    /// Stream to a running viewer (e.g. rerun+http://127.0.0.1:9876/proxy).
    #[arg(long, value_name = "URL")]
    connect: Option<String>,
    /// Start a viewer (`rerun` must be on PATH) and stream to it.
    #[arg(long)]
    spawn: bool,
    /// Follow a log as it grows (`reentry-fit watch --log`, which `watch
    /// --connect` runs this with): its new messages sent as they are written, until
    /// the log is complete or --idle-timeout passes without growth.
    #[arg(long)]
    follow: bool,
    /// With --follow: stop after this many seconds without growth.
    #[arg(long, value_name = "S", default_value_t = 60.0)]
    idle_timeout: f64,
}

/// Removes a temporary recording unless it was renamed (then it is gone already).
struct RemoveOnDrop(PathBuf);

impl Drop for RemoveOnDrop {
    fn drop(&mut self) {
        let _ = std::fs::remove_file(&self.0);
    }
}

fn rerun_err(e: impl std::fmt::Display) -> Error {
    Error::Replay(format!("rerun: {e}"))
}

pub fn run(a: &ReplayArgs) -> Result<i32, Error> {
    if a.follow {
        return follow(a);
    }
    let buf = std::fs::read(&a.log)
        .map_err(|e| InputError::whole_file(&a.log, format!("cannot read: {e}")))?;
    let (topics, damage) = read_all(&buf);
    if topics.is_empty() {
        let why = damage.map_or("the whole file: no messages".to_string(), |d| {
            format!("byte {}: {}", d.offset, d.what)
        });
        return Err(InputError::file(&a.log, why).into());
    }
    let live = topics.contains_key(reentry_fit::live::log::UPDATES.topic());
    let (rec, sink) = recording(a, live)?;
    let unread = replay(&rec, &topics).map_err(rerun_err)?;
    sink.close(rec)?;
    let n = report_unread(a, &topics, &unread);
    if let Some(d) = reentry_fit::io::mcap_track::find_index_damage(&buf) {
        eprintln!(
            "warning: {}: byte {}: {}; the messages were read from the data section, whose CRC holds",
            a.log.display(),
            d.offset,
            d.what
        );
    }
    match damage {
        Some(d) => eprintln!(
            "warning: {} is damaged at byte {}: {}; converted the {n} messages before it",
            a.log.display(),
            d.offset,
            d.what
        ),
        None => eprintln!(
            "converted {n} messages on {} topics",
            topics.len() - unread.len()
        ),
    }
    Ok(EXIT_OK)
}

/// Where a replay's recording goes, and how it is finished: saved under a
/// temporary name and renamed when complete (removed if the replay fails), or a
/// stream to a viewer.
struct Sink {
    tmp: Option<PathBuf>,
    save: Option<PathBuf>,
    _cleanup: Option<RemoveOnDrop>,
}

/// The recording `a` asks for (with the live view when `live`): a file (`--save`,
/// or beside the log when no sink is given), a viewer (`--connect`) or a new viewer
/// (`--spawn`).
fn recording(a: &ReplayArgs, live: bool) -> Result<(rerun::RecordingStream, Sink), Error> {
    let builder = rerun::RecordingStreamBuilder::new("reentry-fit").with_blueprint(layout(live));
    let save = a
        .save
        .clone()
        .or_else(|| (a.connect.is_none() && !a.spawn).then(|| a.log.with_extension("rrd")));
    if let Some(p) = &save {
        use reentry_fit::io::atomic::{target, Target};
        match target(p) {
            Target::Directory => {
                return Err(Error::Usage(format!(
                    "--save {}: is a directory; give the recording's file name (e.g. {})",
                    p.display(),
                    p.join("run.rrd").display()
                )))
            }
            Target::Special => {
                return Err(Error::Usage(format!(
                    "--save {}: not a regular file (a device or a FIFO); Rerun writes recordings to files",
                    p.display()
                )))
            }
            Target::Regular => {}
        }
    }
    let tmp = save.as_ref().map(|p| p.with_extension("rrd.tmp"));
    let cleanup = tmp.as_ref().map(|t| RemoveOnDrop(t.clone()));
    let rec = if let Some(t) = &tmp {
        builder.save(t).map_err(rerun_err)?
    } else if let Some(url) = &a.connect {
        builder.connect_grpc_opts(url.as_str()).map_err(rerun_err)?
    } else {
        builder.spawn().map_err(rerun_err)?
    };
    if save.is_some() {
        if let Some(url) = &a.connect {
            eprintln!("note: --save and --connect: saving only ({url} ignored)");
        }
    }
    Ok((
        rec,
        Sink {
            tmp,
            save,
            _cleanup: cleanup,
        },
    ))
}

impl Sink {
    /// Flushes `rec` and, for a file, renames it to its name.
    fn close(self, rec: rerun::RecordingStream) -> Result<(), Error> {
        rec.flush_blocking().map_err(rerun_err)?;
        drop(rec);
        if let (Some(t), Some(p)) = (&self.tmp, &self.save) {
            std::fs::rename(t, p).map_err(|source| Error::Output {
                path: p.clone(),
                source,
            })?;
            eprintln!(
                "{} written: view it with the Rerun viewer 0.36 (`pip install rerun-sdk==0.36.3`, then `rerun {}`), or stream a replay to a running viewer with --connect",
                p.display(),
                p.display()
            );
        }
        Ok(())
    }
}

/// Warns of the topics not converted; returns the count of messages converted.
fn report_unread(
    a: &ReplayArgs,
    topics: &reentry_fit::io::mcap_track::TopicMessages,
    unread: &[reentry_fit::messages::BadMessage],
) -> usize {
    for e in unread {
        eprintln!(
            "warning: {}: {e}; {} not converted",
            a.log.display(),
            e.topic
        );
    }
    topics
        .iter()
        .filter(|(topic, _)| !unread.iter().any(|e| &e.topic == *topic))
        .map(|(_, msgs)| msgs.len())
        .sum()
}

/// How often a followed log is read again.
const POLL: std::time::Duration = std::time::Duration::from_millis(200);

/// `--follow`: the log read again whole each time it grows (`read_all`: every
/// record before a partly written one), its new messages (past those sent, topic
/// by topic, in file order) sent, in the local frame of its first point, until the
/// log ends with MCAP's closing magic (complete) or --idle-timeout passes without
/// growth.
fn follow(a: &ReplayArgs) -> Result<i32, Error> {
    if !(a.idle_timeout.is_finite() && a.idle_timeout > 0.0) {
        return Err(Error::Usage(format!(
            "--idle-timeout {}: give a number of seconds above 0",
            a.idle_timeout
        )));
    }
    let idle = std::time::Duration::from_secs_f64(a.idle_timeout);
    let (rec, sink) = recording(a, true)?;
    let mut sent: std::collections::BTreeMap<String, usize> = Default::default();
    let mut origin = None;
    let (mut size, mut grew, mut n) = (0, std::time::Instant::now(), 0);
    loop {
        let buf = match std::fs::read(&a.log) {
            Ok(b) => b,
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Vec::new(),
            Err(e) => {
                return Err(InputError::whole_file(&a.log, format!("cannot read: {e}")).into())
            }
        };
        if buf.len() != size {
            size = buf.len();
            grew = std::time::Instant::now();
            let (topics, _) = read_all(&buf);
            let new: reentry_fit::io::mcap_track::TopicMessages = topics
                .iter()
                .filter_map(|(topic, msgs)| {
                    let from = sent.get(topic).copied().unwrap_or(0).min(msgs.len());
                    (from < msgs.len()).then(|| (topic.clone(), msgs[from..].to_vec()))
                })
                .collect();
            for (topic, msgs) in &topics {
                sent.insert(topic.clone(), msgs.len());
            }
            if !new.is_empty() {
                let (unread, o) = replay_part(&rec, &new, origin).map_err(rerun_err)?;
                origin = origin.or(o);
                n += report_unread(a, &new, &unread);
                rec.flush_blocking().map_err(rerun_err)?;
            }
            if buf.len() > 16 && buf.ends_with(mcap::MAGIC) {
                break;
            }
        } else if grew.elapsed() >= idle {
            eprintln!(
                "note: {}: no growth for {} s: stopped before the log was complete",
                a.log.display(),
                a.idle_timeout
            );
            break;
        }
        std::thread::sleep(POLL);
    }
    sink.close(rec)?;
    eprintln!("converted {n} messages as the log grew");
    Ok(EXIT_OK)
}
