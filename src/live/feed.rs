//! Where a watched track's points come from: a finished track replayed at a rate
//! of real time, or a file (or standard input) read as it grows.
//!
//! A growing file is read again whole at each poll, its complete lines only (a
//! line still being written waits for its newline), by the one track reader
//! (`track::load`, the format by the content): the same points, times and notes
//! as `reentry-fit fit` gives on the file as it stands. A refusal at a line before
//! the last complete one is final (exit 2 at once); one at the last complete line
//! or of the file as a whole (a header alone, a TDM without its `DATA_STOP` yet)
//! waits for more, and is final at the end of the stream.

use std::io::Read;
use std::path::{Path, PathBuf};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use crate::error::Error;
use crate::track::{load, LoadOptions, Source, Track};

/// How often a growing file is read again.
const POLL: Duration = Duration::from_millis(100);

/// The source of a watch's points.
pub enum Feed {
    /// A finished track fed point by point at `rate` times real time (0: as fast
    /// as the looks go).
    Replay(Replay),
    /// A file or standard input read as it grows.
    Follow(Box<Follow>),
}

/// A finished track replayed.
pub struct Replay {
    track: Track,
    rate: f64,
    start: Instant,
    arrived: usize,
}

/// A growing file or standard input.
pub struct Follow {
    name: PathBuf,
    from: Growing,
    load: LoadOptions,
    idle_timeout: Duration,
    last_growth: Instant,
    bytes_read: usize,
    track: Option<Track>,
    arrived: usize,
    ended: bool,
}

/// The bytes of a growing input.
enum Growing {
    /// A file, read whole at each poll.
    File(PathBuf),
    /// Standard input, read by a thread into a buffer; true once it ended.
    Stdin(Arc<Mutex<(Vec<u8>, bool)>>),
}

impl Feed {
    /// A replay of `track` at `rate` times real time (0: at once, point by point).
    pub fn replay(track: Track, rate: f64) -> Result<Feed, Error> {
        if !(rate.is_finite() && rate >= 0.0) {
            return Err(Error::Usage(format!(
                "--replay-rate {rate}: give a rate of real time, 0 (as fast as the looks go) or more"
            )));
        }
        Ok(Feed::Replay(Replay {
            track,
            rate,
            start: Instant::now(),
            arrived: 0,
        }))
    }

    /// `path` read as it grows (`-`: standard input, which ends at its end), until
    /// `idle_timeout` passes without new data.
    pub fn follow(path: &Path, load: LoadOptions, idle_timeout: Duration) -> Feed {
        let from = if path == Path::new("-") {
            let buffer = Arc::new(Mutex::new((Vec::new(), false)));
            let b = Arc::clone(&buffer);
            std::thread::spawn(move || {
                let mut stdin = std::io::stdin().lock();
                let mut chunk = [0u8; 1 << 16];
                loop {
                    let n = stdin.read(&mut chunk).unwrap_or(0);
                    let mut g = b.lock().unwrap_or_else(|e| e.into_inner());
                    if n == 0 {
                        g.1 = true;
                        return;
                    }
                    g.0.extend_from_slice(&chunk[..n]);
                }
            });
            Growing::Stdin(buffer)
        } else {
            Growing::File(path.to_path_buf())
        };
        Feed::Follow(Box::new(Follow {
            name: if path == Path::new("-") {
                PathBuf::from("<stdin>")
            } else {
                path.to_path_buf()
            },
            from,
            load,
            idle_timeout,
            last_growth: Instant::now(),
            bytes_read: 0,
            track: None,
            arrived: 0,
            ended: false,
        }))
    }

    /// Waits for new points: the count of points arrived so far (more than
    /// before), or None at the end of the stream.
    pub fn wait(&mut self) -> Result<Option<usize>, Error> {
        match self {
            Feed::Replay(r) => Ok(r.wait()),
            Feed::Follow(f) => f.wait(),
        }
    }

    /// The track as it stands (None before anything was read).
    pub fn track(&self) -> Option<&Track> {
        match self {
            Feed::Replay(r) => Some(&r.track),
            Feed::Follow(f) => f.track.as_ref(),
        }
    }

    /// Points arrived so far.
    pub fn arrived(&self) -> usize {
        match self {
            Feed::Replay(r) => r.arrived,
            Feed::Follow(f) => f.arrived,
        }
    }
}

impl Replay {
    fn wait(&mut self) -> Option<usize> {
        let p = &self.track.points;
        if self.arrived >= p.len() {
            return None;
        }
        if self.rate == 0.0 {
            self.arrived += 1;
            return Some(self.arrived);
        }
        let t0 = p[0].t_s;
        let due = |i: usize| Duration::from_secs_f64(((p[i].t_s - t0) / self.rate).max(0.0));
        let wait = due(self.arrived).saturating_sub(self.start.elapsed());
        std::thread::sleep(wait);
        let now = self.start.elapsed();
        while self.arrived < p.len() && due(self.arrived) <= now {
            self.arrived += 1;
        }
        Some(self.arrived)
    }
}

impl Follow {
    fn wait(&mut self) -> Result<Option<usize>, Error> {
        loop {
            let (bytes, source_ended) = self.read()?;
            let grew = bytes.len() > self.bytes_read;
            if grew {
                self.bytes_read = bytes.len();
                self.last_growth = Instant::now();
            } else if bytes.len() < self.bytes_read {
                return Err(Error::Input(crate::error::InputError::whole_file(
                    &self.name,
                    format!(
                        "the file shrank from {} to {} bytes while it was followed: a followed file may only grow",
                        self.bytes_read,
                        bytes.len()
                    ),
                )));
            }
            let ended = source_ended || self.last_growth.elapsed() >= self.idle_timeout;
            let complete = bytes.iter().rposition(|&b| b == b'\n').map_or(0, |i| i + 1);
            let lines = bytes[..complete].iter().filter(|&&b| b == b'\n').count();
            if ended && !self.ended {
                self.ended = true;
                let t = self.last_track(&bytes, complete, lines)?;
                let more = t.points.len() > self.arrived;
                self.arrived = t.points.len();
                self.track = Some(t);
                return Ok(more.then_some(self.arrived));
            }
            if self.ended {
                return Ok(None);
            }
            if grew && complete > 0 {
                match load(Source::bytes(&self.name, &bytes[..complete]), &self.load) {
                    Ok(l) if l.track.points.len() > self.arrived => {
                        self.arrived = l.track.points.len();
                        self.track = Some(l.track);
                        return Ok(Some(self.arrived));
                    }
                    Ok(_) => {}
                    Err(Error::Input(e)) if e.line.is_some_and(|l| l < lines) && !e.is_row => {
                        return Err(Error::Input(e))
                    }
                    Err(Error::Input(_)) => {}
                    Err(e) => return Err(e),
                }
            }
            std::thread::sleep(POLL);
        }
    }

    /// The track at the end of the stream: every byte, a last line without its
    /// newline too; a last line cut in the middle (refused where the complete lines
    /// are not) is dropped, with a note.
    fn last_track(&self, bytes: &[u8], complete: usize, lines: usize) -> Result<Track, Error> {
        match load(Source::bytes(&self.name, bytes), &self.load) {
            Ok(l) => Ok(l.track),
            Err(Error::Input(e)) if complete < bytes.len() && e.line == Some(lines + 1) => {
                let mut t = load(Source::bytes(&self.name, &bytes[..complete]), &self.load)
                    .map_err(|_| Error::Input(e.clone()))?
                    .track;
                t.notes.push(format!(
                    "The stream ended in the middle of line {}, which was dropped ({}).",
                    lines + 1,
                    e.message
                ));
                Ok(t)
            }
            Err(e) => Err(e),
        }
    }

    /// The bytes so far, and whether the source has ended (standard input's end).
    fn read(&self) -> Result<(Vec<u8>, bool), Error> {
        match &self.from {
            Growing::File(path) => match std::fs::read(path) {
                Ok(b) => Ok((b, false)),
                // Not there yet: wait for it (the idle timeout ends the wait).
                Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok((Vec::new(), false)),
                Err(e) => Err(Error::Input(crate::error::InputError::whole_file(
                    path,
                    format!("cannot be read: {e}"),
                ))),
            },
            Growing::Stdin(b) => {
                let g = b.lock().unwrap_or_else(|e| e.into_inner());
                Ok((g.0.clone(), g.1))
            }
        }
    }
}
