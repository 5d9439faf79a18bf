//! The error type of `orient-io`, shared by every file format.

use std::path::PathBuf;

use thiserror::Error;

/// Why a file could not be read or written.
///
/// Every variant names the file; a syntax or content error in a text file also names the
/// 1-based line and the field (e.g. `observation[12].x`, `camera[3].f`), and its `Display` is
/// a single line that editors and terminals recognise as a location:
///
/// ```text
/// {file}:{line}: field `{field}`: {message}
/// ```
///
/// The I/O variants name the file in their `Display` and return the operating system's error
/// as [`std::error::Error::source`] (the CLI prints the chain: `cannot open `x`: No such file
/// or directory`).
#[derive(Debug, Error)]
pub enum IoError {
    /// The file could not be opened for reading.
    #[error("cannot open `{}`", path.display())]
    Open {
        path: PathBuf,
        source: std::io::Error,
    },
    /// The file was opened but reading it failed.
    #[error("cannot read `{}`", path.display())]
    Read {
        path: PathBuf,
        source: std::io::Error,
    },
    /// Writing the file (its temporary file, or the final rename) failed; the target file, if it
    /// existed, is unchanged.
    #[error("cannot write `{}`", path.display())]
    Write {
        path: PathBuf,
        source: std::io::Error,
    },
    /// A token of a text file is missing, malformed or inconsistent with the rest of the file.
    #[error("{file}:{line}: field `{field}`: {message}")]
    Parse {
        /// The name of the input as given by the caller (usually its path).
        file: String,
        /// 1-based line number of the offending token (for a truncated file: the line where
        /// the file ends).
        line: usize,
        /// Which value, e.g. `num_points`, `observation[0].camera_index`, `point[17].z`.
        field: String,
        message: String,
    },
    /// Data handed to a writer cannot be represented in (or would not read back from) the
    /// format; nothing was written.
    #[error("{file}: field `{field}`: {message}")]
    Invalid {
        file: String,
        field: String,
        message: String,
    },
}
