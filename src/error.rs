//! Typed errors that say what went wrong and where (file, line, key, frame).
//!
//! Library code returns [`Error`]; the binary prints it once and maps it to an
//! exit code with [`Error::exit_code`]: 2 for bad input or configuration,
//! 1 for everything that is our fault or the machine's.

use std::fmt;
use std::path::{Path, PathBuf};

/// Every error the library reports.
#[derive(Debug)]
pub enum Error {
    /// A data file (calibration, detections, ground truth) is malformed.
    Input {
        /// The offending file (or folder).
        path: PathBuf,
        /// 1-based line number, when the format has lines.
        line: Option<usize>,
        /// What is wrong, in words a user can act on.
        message: String,
    },
    /// A configuration key is missing, unknown or out of range.
    Config {
        /// The configuration file.
        path: PathBuf,
        /// Dotted key, e.g. `tracker.tau_c`.
        key: String,
        /// What is wrong and what is allowed.
        message: String,
    },
    /// Reading or writing a file failed at the operating-system level.
    Io {
        /// The file involved.
        path: PathBuf,
        /// The underlying error.
        source: std::io::Error,
    },
    /// A bug or an impossible state: never caused by the user's data.
    Internal(String),
}

/// Shorthand for results carrying [`Error`].
pub type Result<T> = std::result::Result<T, Error>;

impl Error {
    /// An input error at `path` (and `line`, if known).
    pub fn input(path: impl AsRef<Path>, line: Option<usize>, message: impl Into<String>) -> Self {
        Error::Input {
            path: path.as_ref().to_path_buf(),
            line,
            message: message.into(),
        }
    }

    /// A configuration error for `key` in `path`.
    pub fn config(
        path: impl AsRef<Path>,
        key: impl Into<String>,
        message: impl Into<String>,
    ) -> Self {
        Error::Config {
            path: path.as_ref().to_path_buf(),
            key: key.into(),
            message: message.into(),
        }
    }

    /// An I/O error on `path`.
    pub fn io(path: impl AsRef<Path>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.as_ref().to_path_buf(),
            source,
        }
    }

    /// Process exit code for this error: 2 for the user's input, 1 otherwise.
    pub fn exit_code(&self) -> i32 {
        match self {
            Error::Input { .. } | Error::Config { .. } => 2,
            // A file that does not exist is the user's input too.
            Error::Io { source, .. } if source.kind() == std::io::ErrorKind::NotFound => 2,
            Error::Io { .. } | Error::Internal(_) => 1,
        }
    }
}

impl fmt::Display for Error {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Error::Input {
                path,
                line: Some(line),
                message,
            } => write!(f, "{}:{}: {}", path.display(), line, message),
            Error::Input {
                path,
                line: None,
                message,
            } => write!(f, "{}: {}", path.display(), message),
            Error::Config { path, key, message } => {
                write!(f, "{}: key `{}`: {}", path.display(), key, message)
            }
            Error::Io { path, source } => write!(f, "{}: {}", path.display(), source),
            Error::Internal(message) => write!(f, "internal error: {}", message),
        }
    }
}

impl std::error::Error for Error {
    fn source(&self) -> Option<&(dyn std::error::Error + 'static)> {
        match self {
            Error::Io { source, .. } => Some(source),
            _ => None,
        }
    }
}
