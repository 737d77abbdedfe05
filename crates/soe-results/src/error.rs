//! The one error of reading a run's outputs.

/// A file of a run that cannot be read or does not hold what the schema says.
#[derive(Debug, thiserror::Error)]
pub enum ResultsError {
    /// The file cannot be read.
    #[error("{path}: cannot read: {reason}")]
    Io {
        /// The file.
        path: String,
        /// The OS error.
        reason: String,
    },
    /// The file does not parse, or parses to something the schema forbids.
    #[error("{path}: cannot parse: {reason}")]
    Parse {
        /// The file.
        path: String,
        /// Where and why.
        reason: String,
    },
    /// A profile name that is not built in.
    #[error("unknown profile '{0}' (tiny, default, research, paper)")]
    UnknownProfile(String),
}
