//! `reentry-fit replay FILE.mcap [--save FILE.rrd] [--connect URL] [--spawn]`.

use std::path::PathBuf;

use clap::Args;
use reentry_fit::error::{Error, InputError, EXIT_OK};
use reentry_fit::io::mcap_track::read_all;
use reentry_fit::replay::{blueprint, replay};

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
    let buf = std::fs::read(&a.log)
        .map_err(|e| InputError::whole_file(&a.log, format!("cannot read: {e}")))?;
    let (topics, damage) = read_all(&buf);
    if topics.is_empty() {
        let why = damage.map_or("the whole file: no messages".to_string(), |d| {
            format!("byte {}: {}", d.offset, d.what)
        });
        return Err(InputError::file(&a.log, why).into());
    }
    let builder = rerun::RecordingStreamBuilder::new("reentry-fit").with_blueprint(blueprint());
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
    // Saved under a temporary name, renamed when complete; removed if the replay
    // fails.
    let tmp = save.as_ref().map(|p| p.with_extension("rrd.tmp"));
    let _cleanup = tmp.as_ref().map(|t| RemoveOnDrop(t.clone()));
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
    let unread = replay(&rec, &topics).map_err(rerun_err)?;
    rec.flush_blocking().map_err(rerun_err)?;
    drop(rec);
    if let (Some(t), Some(p)) = (&tmp, &save) {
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
    for e in &unread {
        eprintln!(
            "warning: {}: {e}; {} not converted",
            a.log.display(),
            e.topic
        );
    }
    let converted: Vec<&Vec<(u64, Vec<u8>)>> = topics
        .iter()
        .filter(|(topic, _)| !unread.iter().any(|e| &e.topic == *topic))
        .map(|(_, msgs)| msgs)
        .collect();
    let n: usize = converted.iter().map(|v| v.len()).sum();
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
        None => eprintln!("converted {n} messages on {} topics", converted.len()),
    }
    Ok(EXIT_OK)
}
