//! Reading text files with located errors: invalid UTF-8 is refused at the line and
//! column of its first bad byte, an unreadable file names the whole file.

use std::path::Path;

use crate::error::InputError;

/// `bytes` as UTF-8, or an error at the line and (character) column of the first
/// byte that is not UTF-8.
pub fn utf8<'a>(path: &Path, bytes: &'a [u8]) -> Result<&'a str, InputError> {
    std::str::from_utf8(bytes).map_err(|e| {
        let good = e.valid_up_to();
        // The prefix is valid by construction.
        let before = std::str::from_utf8(&bytes[..good]).unwrap_or_default();
        let (line, column) = crate::error::line_column(before, good);
        InputError::at_line(
            path,
            line,
            Some(column),
            format!(
                "not UTF-8 text: byte {:#04x} at file offset {good} is not valid UTF-8",
                bytes[good]
            ),
        )
    })
}

/// Reads `path` as UTF-8 text; `what` names the file's kind in the message when it
/// cannot be read ("scenario", "trajectory").
pub fn read_utf8(path: &Path, what: &str) -> Result<String, InputError> {
    let bytes = std::fs::read(path)
        .map_err(|e| InputError::whole_file(path, format!("cannot read {what}: {e}")))?;
    utf8(path, &bytes)?;
    Ok(String::from_utf8(bytes).expect("checked above"))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn invalid_utf8_is_located_at_its_line_and_column() {
        let e = utf8(Path::new("x.toml"), b"a = 1\nbc = \"\xff\"\n").unwrap_err();
        assert_eq!((e.line, e.column), (Some(2), Some(7)), "{e}");
        assert!(e.to_string().starts_with("x.toml:2:7: not UTF-8"), "{e}");
    }
}
