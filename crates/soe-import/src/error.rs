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
    /// A reference (a token, a map fid) that names no row of the table it points into.
    #[error("{}: {place}: {what} {id} names no row", file.display())]
    Dangling {
        /// The file.
        file: PathBuf,
        /// The table or layer, column and row holding the reference.
        place: String,
        /// What is referenced (`ego_pose token`, `track token`, `boundaries fid`).
        what: &'static str,
        /// The reference (hex token or fid).
        id: String,
    },
    /// A NaN or infinite number where a coordinate, angle, size or time is expected.
    #[error("{}: {place}: {value} is not a finite number", file.display())]
    NonFinite {
        /// The file.
        file: PathBuf,
        /// Column and row, or element path.
        place: String,
        /// The value read.
        value: f64,
    },
    /// Time stamps (or time steps) of one track that repeat or go backwards.
    #[error("{}: {place}: time {time} does not follow {previous}", file.display())]
    NonMonotonicTime {
        /// The file.
        file: PathBuf,
        /// The track and row or element.
        place: String,
        /// The earlier time (step or stamp, as in the file).
        previous: i64,
        /// The time that does not follow it.
        time: i64,
    },
    /// Two elements (obstacles, lanes, lane segments) with one id.
    #[error("{}: {place}: id {id} is used twice", file.display())]
    DuplicateId {
        /// The file.
        file: PathBuf,
        /// Where the second one is.
        place: String,
        /// The id.
        id: String,
    },
    /// The file is, or declares, more than the importer reads: refused before allocating.
    #[error("{}: {place}: {what} {count} exceeds the limit of {limit}", file.display())]
    TooLarge {
        /// The file.
        file: PathBuf,
        /// Where the count is declared (footer, row group, element).
        place: String,
        /// What is counted (`bytes`, `rows`, `track x time cells`).
        what: &'static str,
        /// The count found or declared.
        count: u64,
        /// The limit.
        limit: u64,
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
        /// The first validation problem's kind.
        kind: soe_scenario::InvalidKind,
        /// The first validation problem (element path and reason).
        first: String,
        /// How many problems.
        count: usize,
    },
}

/// Largest source file read, bytes (the real AV2 and CommonRoad files are under 1 MB).
pub const MAX_FILE_BYTES: u64 = 256 * 1024 * 1024;

/// Largest (tracks x time steps) grid an importer builds: 5 million cells, under 500 MB of
/// track states; an AV2 scenario has about 110 x 100 (a fuzzed 3.7 KB parquet reached 3.4 GB
/// with the 20 million first chosen).
pub const MAX_TRACK_CELLS: u64 = 5_000_000;

/// Largest number of table rows read from a parquet or Arrow IPC file (an AV2 scenario has
/// about 10 000; a dictionary-encoded parquet can declare millions in a few KB).
pub const MAX_ROWS: u64 = 1_000_000;

impl ImportError {
    /// Refuses a file larger than [`MAX_FILE_BYTES`] before reading it.
    pub(crate) fn check_size(file: &std::path::Path) -> Result<u64, Self> {
        let size = std::fs::metadata(file)
            .map_err(|source| Self::Io { file: file.to_path_buf(), source })?
            .len();
        if size > MAX_FILE_BYTES {
            return Err(Self::TooLarge {
                file: file.to_path_buf(),
                place: "file".into(),
                what: "bytes",
                count: size,
                limit: MAX_FILE_BYTES,
            });
        }
        Ok(size)
    }

    /// Reads a text file after [`Self::check_size`].
    pub(crate) fn read_text(file: &std::path::Path) -> Result<String, Self> {
        Self::check_size(file)?;
        std::fs::read_to_string(file)
            .map_err(|source| Self::Io { file: file.to_path_buf(), source })
    }

    /// Refuses a (tracks x steps) grid larger than [`MAX_TRACK_CELLS`].
    pub(crate) fn check_cells(
        file: &std::path::Path,
        place: &str,
        tracks: usize,
        steps: usize,
    ) -> Result<(), Self> {
        let cells = (tracks as u64).saturating_mul(steps as u64);
        if cells > MAX_TRACK_CELLS {
            return Err(Self::TooLarge {
                file: file.to_path_buf(),
                place: place.to_string(),
                what: "track x time-step cells",
                count: cells,
                limit: MAX_TRACK_CELLS,
            });
        }
        Ok(())
    }

    /// A non-finite number is an error naming its place.
    pub(crate) fn finite(
        file: &std::path::Path,
        place: impl Fn() -> String,
        v: f64,
    ) -> Result<f64, Self> {
        if v.is_finite() {
            Ok(v)
        } else {
            Err(Self::NonFinite { file: file.to_path_buf(), place: place(), value: v })
        }
    }

    pub(crate) fn content(
        file: &std::path::Path,
        place: impl Into<String>,
        reason: impl Into<String>,
    ) -> Self {
        Self::Content { file: file.to_path_buf(), place: place.into(), reason: reason.into() }
    }
}
