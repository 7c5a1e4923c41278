//! Write-to-temporary-then-rename.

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

/// Writes `path` by calling `fill` on a buffered temporary file in the same folder,
/// then renaming it over `path`. On any error the temporary file is removed and
/// `path` is untouched.
pub fn write_atomically<F>(path: &Path, fill: F) -> Result<(), Error>
where
    F: FnOnce(&mut dyn Write) -> std::io::Result<()>,
{
    let out_err = |source| Error::Output {
        path: path.to_path_buf(),
        source,
    };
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
