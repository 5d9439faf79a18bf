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
    /// A file named inside another file (e.g. a CSV file named by a `<file>` element of a DBAT
    /// XML script) cannot be opened. Names the naming file, the line of the naming element, the
    /// element's path (e.g. `input/ctrl_pts/file`) and the resolved path that failed:
    ///
    /// ```text
    /// camcaldemo.xml:62: element `input/ctrl_pts/file` names `/data/reference/camcal-fixed.txt`, which cannot be opened
    /// ```
    #[error("{file}:{line}: element `{element}` names `{}`, which cannot be opened", path.display())]
    MissingFile {
        /// The naming file (as given by the caller).
        file: String,
        /// 1-based line of the naming element.
        line: usize,
        element: String,
        /// The resolved path that could not be opened.
        path: PathBuf,
        source: std::io::Error,
    },
    /// An XML document is not well-formed (or not UTF-8); `line` and `column` are 1-based.
    #[error("{file}:{line}:{column}: malformed XML: {message}")]
    Xml {
        file: String,
        line: usize,
        column: usize,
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
    /// An output folder exists and is not empty, and overwriting it was not asked for
    /// ([`crate::output_folder::OutputFolder::create`]); nothing was written.
    #[error("output folder `{}` exists and is not empty ({entries} entries)", path.display())]
    OutputFolderNotEmpty { path: PathBuf, entries: usize },
    /// A well-formed file that does not fit the project it is read for (e.g. an image of the
    /// project without an entry); `file` names the file or project where the mismatch is seen.
    #[error("{file}: {message}")]
    Inconsistent { file: String, message: String },
    /// A figure of an HTML report could not be drawn (its id and the drawing's message).
    #[error("figure `{figure}`: {message}")]
    Plot { figure: String, message: String },
}
