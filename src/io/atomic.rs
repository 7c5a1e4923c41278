//! Write-to-temporary-then-rename, for regular files; special files in place.
//!
//! Atomic replacement is for regular files: a rename over `/dev/full`, a FIFO or a
//! terminal would put a regular file where the device was. An output path that
//! names an existing special file (a character or block device, a FIFO, a socket)
//! is therefore written directly, and its write errors reported (`/dev/full` gives
//! "No space left on device"); a FIFO without a reader is refused instead of
//! waiting for one. A directory is refused.

use std::io::{BufWriter, Write};
use std::path::Path;

use crate::error::Error;

/// Gives a finished output the usual permissions (rw-r--r--): temporary files are
/// created private.
pub fn readable(file: &std::fs::File) -> std::io::Result<()> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt;
        file.set_permissions(std::fs::Permissions::from_mode(0o644))?;
    }
    #[cfg(not(unix))]
    let _ = file;
    Ok(())
}

/// A temporary file in the folder of `path`, to be renamed over it.
pub fn temp_beside(path: &Path) -> std::io::Result<tempfile::NamedTempFile> {
    let dir = match path.parent() {
        Some(p) if !p.as_os_str().is_empty() => p,
        _ => Path::new("."),
    };
    tempfile::Builder::new()
        .prefix(".reentry-fit-")
        .suffix(".tmp")
        .tempfile_in(dir)
}

/// What an output path names now.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Target {
    /// Nothing yet, or a regular file: written atomically.
    Regular,
    /// An existing directory: refused.
    Directory,
    /// An existing device, FIFO or socket (after symbolic links): written in place.
    Special,
}

/// What `path` names (following symbolic links).
pub fn target(path: &Path) -> Target {
    match std::fs::metadata(path) {
        Ok(m) if m.is_dir() => Target::Directory,
        Ok(m) if !m.is_file() => Target::Special,
        _ => Target::Regular,
    }
}

/// Opens an existing special file for writing, without truncating it and without
/// waiting for the reader of a FIFO (which is an error when there is none).
pub fn open_special(path: &Path) -> std::io::Result<std::fs::File> {
    #[cfg(unix)]
    {
        use std::os::unix::fs::OpenOptionsExt;
        use std::os::unix::io::AsRawFd;
        let f = std::fs::OpenOptions::new()
            .write(true)
            .custom_flags(libc::O_NONBLOCK)
            .open(path)
            .map_err(|e| {
                if e.raw_os_error() == Some(libc::ENXIO) {
                    std::io::Error::other("a FIFO that nobody reads: start its reader first")
                } else {
                    e
                }
            })?;
        // Back to blocking writes: a slow reader is waited for, not an error.
        // SAFETY: fcntl on a file descriptor this function owns, with flags read
        // from the same descriptor.
        unsafe {
            let fd = f.as_raw_fd();
            let flags = libc::fcntl(fd, libc::F_GETFL);
            if flags < 0 || libc::fcntl(fd, libc::F_SETFL, flags & !libc::O_NONBLOCK) < 0 {
                return Err(std::io::Error::last_os_error());
            }
        }
        Ok(f)
    }
    #[cfg(not(unix))]
    {
        std::fs::OpenOptions::new().write(true).open(path)
    }
}

/// Writes `path` by calling `fill` on a buffered temporary file in the same folder,
/// then renaming it over `path`. On any error the temporary file is removed and
/// `path` is untouched. A special file (see the module) is written in place; a
/// directory is an error.
pub fn write_atomically<F>(path: &Path, fill: F) -> Result<(), Error>
where
    F: FnOnce(&mut dyn Write) -> std::io::Result<()>,
{
    let out_err = |source| Error::Output {
        path: path.to_path_buf(),
        source,
    };
    match target(path) {
        Target::Directory => {
            return Err(out_err(std::io::Error::other(
                "is a directory: give a file name",
            )))
        }
        Target::Special => {
            let f = open_special(path).map_err(out_err)?;
            let mut w = BufWriter::new(f);
            fill(&mut w).map_err(out_err)?;
            let f = w.into_inner().map_err(|e| out_err(e.into_error()))?;
            // A device's own buffer (a disk, /dev/full) reports its errors here.
            return match f.sync_all() {
                Err(e) if e.raw_os_error() == Some(libc_einval()) => Ok(()),
                r => r.map_err(out_err),
            };
        }
        Target::Regular => {}
    }
    let tmp = temp_beside(path).map_err(out_err)?;
    {
        let mut w = BufWriter::new(tmp.as_file());
        fill(&mut w).map_err(out_err)?;
        w.flush().map_err(out_err)?;
    }
    let file = tmp.persist(path).map_err(|e| out_err(e.error))?;
    readable(&file).map_err(out_err)?;
    Ok(())
}

/// EINVAL: what fsync says of a pipe or a terminal, which have nothing to sync.
fn libc_einval() -> i32 {
    #[cfg(unix)]
    {
        libc::EINVAL
    }
    #[cfg(not(unix))]
    {
        22
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[cfg(target_os = "linux")]
    #[test]
    fn write_to_dev_full_fails_and_leaves_the_device() {
        let e =
            write_atomically(Path::new("/dev/full"), |w| w.write_all(&[0u8; 100_000])).unwrap_err();
        assert!(e.to_string().contains("/dev/full"), "{e}");
        assert_eq!(target(Path::new("/dev/full")), Target::Special);
        write_atomically(Path::new("/dev/null"), |w| w.write_all(b"x")).unwrap();
        assert_eq!(target(Path::new("/dev/null")), Target::Special);
    }

    #[test]
    fn write_to_a_directory_is_refused() {
        let d = tempfile::tempdir().unwrap();
        let e = write_atomically(d.path(), |w| w.write_all(b"x")).unwrap_err();
        assert!(e.to_string().contains("directory"), "{e}");
        assert_eq!(std::fs::read_dir(d.path()).unwrap().count(), 0);
    }
}
