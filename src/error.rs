//! The typed error of everything that reads input or writes output.

use std::path::PathBuf;

/// An error with the file (and line where known) it came from.
#[derive(Debug, thiserror::Error)]
pub enum Error {
    /// Anything wrong with an input file: `line` is 1-based where the cause is known.
    #[error("{}{}: {msg}", path.display(), line.map(|l| format!(":{l}")).unwrap_or_default())]
    Input {
        path: PathBuf,
        line: Option<usize>,
        msg: String,
    },
    /// A scene that is well-formed but cannot be rendered (for example no geometry).
    #[error("{0}")]
    Scene(String),
    /// Writing or reading an image failed.
    #[error("{}: {msg}", path.display())]
    Image { path: PathBuf, msg: String },
    /// Invalid command-line usage not caught by the argument parser.
    #[error("{0}")]
    Usage(String),
}

impl Error {
    pub fn input(path: impl Into<PathBuf>, line: Option<usize>, msg: impl Into<String>) -> Error {
        Error::Input {
            path: path.into(),
            line,
            msg: msg.into(),
        }
    }
}

pub type Result<T> = std::result::Result<T, Error>;
