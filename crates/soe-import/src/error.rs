//! Import errors: each names the file and the place in it (column and row, element path or
//! JSON key), so that a bad input is found without a debugger.

use std::path::PathBuf;

/// Why a file could not be converted.
#[derive(Debug, thiserror::Error)]
pub enum ImportError {
    /// The file could not be read at all.
    #[error("{}: cannot read: {source}", file.display())]
    Io {
        /// The file.
        file: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The container could not be decoded: truncated, not this format, bad syntax.
    #[error("{}: {place}: not a readable {format} file (truncated or corrupt?): {reason}", file.display())]
    Malformed {
        /// The file.
        file: PathBuf,
        /// The format expected (`parquet`, `Arrow IPC`, `JSON`, `XML`).
        format: &'static str,
        /// Where decoding stopped (a byte offset, a line:column, a row group).
        place: String,
        /// The decoder's message.
        reason: String,
    },
    /// A required column (or XML element, or JSON key) is absent.
    #[error("{}: missing {what} `{name}`", file.display())]
    Missing {
        /// The file.
        file: PathBuf,
        /// `column`, `element`, `key`.
        what: &'static str,
        /// Its name or path.
        name: String,
    },
    /// A value has the wrong type or cannot be parsed as the type the format prescribes.
    #[error("{}: {place}: expected {expected}, found {found}", file.display())]
    WrongType {
        /// The file.
        file: PathBuf,
        /// Column and row, or element path.
        place: String,
        /// The type expected.
        expected: &'static str,
        /// What was there.
        found: String,
    },
    /// A lane (lanelet, lane segment) reference that names no lane of the file.
    #[error("{}: {place}: unknown lane reference {id}", file.display())]
    UnknownLane {
        /// The file.
        file: PathBuf,
        /// Where the reference is.
        place: String,
        /// The id referenced.
        id: String,
    },
    /// The content decodes but cannot make a scenario (no ego, too short, no lane, ...).
    #[error("{}: {place}: {reason}", file.display())]
    Content {
        /// The file.
        file: PathBuf,
        /// Where the problem is.
        place: String,
        /// What is wrong.
        reason: String,
    },
    /// The converted scenario does not pass `soe_scenario::validate_scenario` (an importer bug
    /// or an input the importer does not handle): the first problem and the count.
    #[error("{}: the converted scenario is invalid: {first} ({count} problem(s))", file.display())]
    Invalid {
        /// The source file.
        file: PathBuf,
        /// The first validation problem.
        first: String,
        /// How many problems.
        count: usize,
    },
}

impl ImportError {
    pub(crate) fn content(
        file: &std::path::Path,
        place: impl Into<String>,
        reason: impl Into<String>,
    ) -> Self {
        Self::Content { file: file.to_path_buf(), place: place.into(), reason: reason.into() }
    }
}
