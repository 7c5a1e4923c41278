//! Errors with the context a user needs, and the exit code each maps to.

use std::fmt;
use std::path::{Path, PathBuf};

/// Exit code of a successful run.
pub const EXIT_OK: i32 = 0;
/// Exit code of a run that failed for a reason other than its input (I/O, numerics).
pub const EXIT_FAILURE: i32 = 1;
/// Exit code of a run refused because of bad input (file, value, command line).
pub const EXIT_BAD_INPUT: i32 = 2;
/// Exit code of a fit that did not converge (its report is still written).
pub const EXIT_NOT_CONVERGED: i32 = 3;

/// A problem with an input file, located as precisely as it can be.
#[derive(Clone, Debug, PartialEq)]
pub struct InputError {
    /// The file.
    pub file: PathBuf,
    /// 1-based line, where known.
    pub line: Option<usize>,
    /// 1-based column, where known.
    pub column: Option<usize>,
    /// What is wrong, naming the key or column.
    pub message: String,
    /// Whether `line` counts the rows of an in-memory table (a DataFrame's, from
    /// 1) rather than the lines of a file.
    pub is_row: bool,
}

impl InputError {
    /// An error about the file as a whole.
    pub fn file(file: &Path, message: impl Into<String>) -> Self {
        InputError {
            file: file.to_path_buf(),
            line: None,
            column: None,
            message: message.into(),
            is_row: false,
        }
    }

    /// An error at row `row` (1-based) of an in-memory table named `source`
    /// (`<memory>`), column `column` (1-based) if known; the message names the
    /// column.
    pub fn at_row(
        source: &Path,
        row: usize,
        column: Option<usize>,
        message: impl Into<String>,
    ) -> Self {
        InputError {
            is_row: true,
            ..InputError::at_line(source, row, column, message)
        }
    }

    /// An error about the file as a whole, which says so ("the whole file: ..."):
    /// an empty file, one too short, one that cannot be read. An error without a
    /// line is either this, or names its own place in the message (a byte offset,
    /// a message number).
    pub fn whole_file(file: &Path, message: impl Into<String>) -> Self {
        InputError::file(file, format!("the whole file: {}", message.into()))
    }

    /// Whether the error names where it is: a line, or in its message the whole
    /// file, a byte offset or a message of a log.
    pub fn is_located(&self) -> bool {
        self.line.is_some()
            || self.message.starts_with("the whole file")
            || self.message.starts_with("byte ")
            || self.message.starts_with("the columns")
            || self.message.contains(" message ")
    }

    /// An error at a byte offset of the file's text.
    pub fn at_offset(file: &Path, text: &str, offset: usize, message: impl Into<String>) -> Self {
        let (line, column) = line_column(text, offset);
        InputError {
            file: file.to_path_buf(),
            line: Some(line),
            column: Some(column),
            message: message.into(),
            is_row: false,
        }
    }

    /// An error on a 1-based line (and optionally column).
    pub fn at_line(
        file: &Path,
        line: usize,
        column: Option<usize>,
        message: impl Into<String>,
    ) -> Self {
        InputError {
            file: file.to_path_buf(),
            line: Some(line),
            column,
            message: message.into(),
            is_row: false,
        }
    }
}

impl fmt::Display for InputError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}", self.file.display())?;
        if let (true, Some(r)) = (self.is_row, self.line) {
            return write!(f, ": row {r}: {}", self.message);
        }
        if let Some(l) = self.line {
            write!(f, ":{l}")?;
            if let Some(c) = self.column {
                write!(f, ":{c}")?;
            }
        }
        write!(f, ": {}", self.message)
    }
}

impl std::error::Error for InputError {}

/// 1-based (line, column in characters) of a byte offset.
pub fn line_column(text: &str, offset: usize) -> (usize, usize) {
    let mut offset = offset.min(text.len());
    while !text.is_char_boundary(offset) {
        offset -= 1;
    }
    let before = &text[..offset];
    let line = before.matches('\n').count() + 1;
    let start = before.rfind('\n').map_or(0, |i| i + 1);
    (line, before[start..].chars().count() + 1)
}

/// Every way a command can fail.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Bad input: exit code 2.
    #[error("{0}")]
    Input(#[from] InputError),
    /// A bad combination of command-line options: exit code 2.
    #[error("{0}")]
    Usage(String),
    /// An output could not be written: exit code 1.
    #[error("cannot write {}: {source}", path.display())]
    Output {
        /// The file.
        path: PathBuf,
        /// Why.
        source: std::io::Error,
    },
    /// A fit could not be carried out: exit code 1.
    #[error("fit failed: {0}")]
    Fit(String),
    /// No impact could be predicted: exit code 2 for options that cannot be used
    /// (the draws), 1 otherwise.
    #[error("{0}")]
    Impact(#[from] ImpactError),
    /// A replay could not be recorded: exit code 1.
    #[error("replay failed: {0}")]
    Replay(String),
    /// The integrator gave up: exit code 1.
    #[error("integration failed: {0}")]
    Integration(#[from] crate::integrate::IntegrateError),
}

impl Error {
    /// The process exit code for this error.
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::Input(_) | Error::Usage(_) => EXIT_BAD_INPUT,
            Error::Impact(ImpactError::Options(_)) => EXIT_BAD_INPUT,
            Error::Impact(_) => EXIT_FAILURE,
            Error::Output { .. } | Error::Integration(_) | Error::Fit(_) | Error::Replay(_) => {
                EXIT_FAILURE
            }
        }
    }
}

/// Why no impact could be predicted.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum ImpactError {
    /// The integration of the fitted flight failed.
    #[error(transparent)]
    Integrate(#[from] crate::integrate::IntegrateError),
    /// The options are not usable (bad input, exit code 2).
    #[error("{0}")]
    Options(String),
    /// The fit cannot be flown to the ground (what, and from when).
    #[error("no impact predicted: {what} (t = {t_s} s)")]
    Unusable {
        /// Time it refers to (s).
        t_s: f64,
        /// What is wrong.
        what: String,
    },
}
