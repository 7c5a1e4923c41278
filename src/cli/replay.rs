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

fn rerun_err(e: impl std::fmt::Display) -> Error {
    Error::Replay(format!("rerun: {e}"))
}

pub fn run(a: &ReplayArgs) -> Result<i32, Error> {
    let buf =
        std::fs::read(&a.log).map_err(|e| InputError::file(&a.log, format!("cannot read: {e}")))?;
    let (topics, damage) = read_all(&buf);
    if topics.is_empty() {
        let why = damage.map_or("no messages".to_string(), |d| {
            format!("byte {}: {}", d.offset, d.what)
        });
        return Err(InputError::file(&a.log, why).into());
    }
    let builder = rerun::RecordingStreamBuilder::new("reentry-fit").with_blueprint(blueprint());
    let save = a
        .save
        .clone()
        .or_else(|| (a.connect.is_none() && !a.spawn).then(|| a.log.with_extension("rrd")));
    // Saved under a temporary name, renamed when complete.
    let tmp = save.as_ref().map(|p| p.with_extension("rrd.tmp"));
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
        eprintln!("{} written", p.display());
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
