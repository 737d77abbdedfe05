//! RON load/save with errors that name the file and the place, and atomic writes.

use crate::scenario::Scenario;
use crate::simlog::SimLog;
use crate::validate::{InvalidKind, ValidationError, validate_scenario};
use serde::Serialize;
use serde::de::DeserializeOwned;
use std::path::{Path, PathBuf};

/// Errors of loading and saving scenario-format files.
#[derive(Debug, thiserror::Error)]
pub enum FormatError {
    /// The file could not be read.
    #[error("{}: cannot read: {source}", path.display())]
    Read {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file could not be written.
    #[error("{}: cannot write: {source}", path.display())]
    Write {
        /// The file.
        path: PathBuf,
        /// The I/O error.
        source: std::io::Error,
    },
    /// The file is larger than any scenario this build reads; refused before it is read.
    #[error("{}: {size} bytes is more than the {limit}-byte limit for {what}", path.display())]
    TooLarge {
        /// The file.
        path: PathBuf,
        /// What the file was to be read as.
        what: &'static str,
        /// Its size in bytes.
        size: u64,
        /// The limit in bytes.
        limit: u64,
    },
    /// The text is not valid RON for this type (syntax, wrong type, unknown or missing field).
    #[error("{}:{line}:{col}: {reason}", path.display())]
    Parse {
        /// The file.
        path: PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        col: usize,
        /// The parser's message.
        reason: String,
    },
    /// The document parsed but is not a valid scenario.
    #[error("{}: {} ({} problem{} in all)", path.display(), errors[0], errors.len(), if errors.len() == 1 { "" } else { "s" })]
    Invalid {
        /// The file.
        path: PathBuf,
        /// Every problem found, at least one.
        errors: Vec<ValidationError>,
    },
    /// A SimLog of a format version this build does not read (checked when the log does not
    /// parse, so that a newer log's new fields are not reported as unknown).
    #[error("{}: {reason}", path.display())]
    UnsupportedVersion {
        /// The file.
        path: PathBuf,
        /// The version found.
        found: u32,
        /// What this build reads instead.
        reason: String,
    },
    /// Serialisation failed (should not happen for well-formed values).
    #[error("{}: cannot serialise: {reason}", path.display())]
    Serialize {
        /// The file.
        path: PathBuf,
        /// The serialiser's message.
        reason: String,
    },
}

impl FormatError {
    /// The first validation problem's kind, if this is a validation error.
    pub fn invalid_kind(&self) -> Option<InvalidKind> {
        match self {
            Self::Invalid { errors, .. } => errors.first().map(|e| e.kind),
            _ => None,
        }
    }
}

/// The RON style every soe file is written in: pretty, with short sequences kept on a line.
pub fn pretty_config() -> ron::ser::PrettyConfig {
    ron::ser::PrettyConfig::new()
        .depth_limit(4)
        .indentor("  ".to_string())
        .new_line("\n".to_string())
}

/// Serialises a value to RON text in soe's style.
pub fn to_ron_string<T: Serialize>(value: &T) -> Result<String, ron::Error> {
    let mut s = ron::ser::to_string_pretty(value, pretty_config())?;
    s.push('\n');
    Ok(s)
}

/// Parses RON text, naming `path` and the line:column in errors.
pub fn from_ron_str<T: DeserializeOwned>(text: &str, path: &Path) -> Result<T, FormatError> {
    ron::from_str(text).map_err(|e| FormatError::Parse {
        path: path.to_path_buf(),
        line: e.span.start.line,
        col: e.span.start.col,
        reason: e.code.to_string(),
    })
}

/// Writes bytes to `path` through a temporary file in the same folder and a rename, so that a
/// crash never leaves a half-written file under the final name.
pub fn write_atomic(path: &Path, bytes: &[u8]) -> std::io::Result<()> {
    use std::io::Write;
    let dir = path.parent().filter(|p| !p.as_os_str().is_empty()).unwrap_or(Path::new("."));
    std::fs::create_dir_all(dir)?;
    let name = path.file_name().map(|n| n.to_string_lossy().into_owned()).unwrap_or_default();
    static COUNTER: std::sync::atomic::AtomicU64 = std::sync::atomic::AtomicU64::new(0);
    let n = COUNTER.fetch_add(1, std::sync::atomic::Ordering::Relaxed);
    let tmp = dir.join(format!(".{name}.tmp{}.{n}", std::process::id()));
    {
        let mut f = std::fs::File::create(&tmp)?;
        f.write_all(bytes)?;
        f.sync_all()?;
    }
    std::fs::rename(&tmp, path)
}

/// Largest scenario or SimLog file read, bytes (the largest real scenarios are a few MB; a
/// 150-step log with hundreds of agents stays under 100 MB). Memory for a load is a small
/// multiple of the file size, so this bounds it; RON has no declared counts to check.
pub const MAX_FILE_BYTES: u64 = 512 * 1024 * 1024;

fn read(path: &Path) -> Result<String, FormatError> {
    let io = |source| FormatError::Read { path: path.to_path_buf(), source };
    let size = std::fs::metadata(path).map_err(io)?.len();
    if size > MAX_FILE_BYTES {
        return Err(FormatError::TooLarge {
            path: path.to_path_buf(),
            what: "a scenario-format file",
            size,
            limit: MAX_FILE_BYTES,
        });
    }
    std::fs::read_to_string(path).map_err(io)
}

fn save<T: Serialize>(value: &T, path: &Path) -> Result<(), FormatError> {
    let text = to_ron_string(value)
        .map_err(|e| FormatError::Serialize { path: path.to_path_buf(), reason: e.to_string() })?;
    write_atomic(path, text.as_bytes())
        .map_err(|source| FormatError::Write { path: path.to_path_buf(), source })
}

/// Parses and validates a scenario from RON text; `path` is used in messages.
pub fn parse_scenario(text: &str, path: &Path) -> Result<Scenario, FormatError> {
    let s: Scenario = from_ron_str(text, path)?;
    let errors = validate_scenario(&s);
    if errors.is_empty() {
        Ok(s)
    } else {
        Err(FormatError::Invalid { path: path.to_path_buf(), errors })
    }
}

/// Loads and validates a scenario file.
pub fn load_scenario(path: &Path) -> Result<Scenario, FormatError> {
    parse_scenario(&read(path)?, path)
}

/// Saves a scenario atomically.
pub fn save_scenario(s: &Scenario, path: &Path) -> Result<(), FormatError> {
    save(s, path)
}

/// Just the version of a SimLog, every other field skipped.
#[derive(serde::Deserialize)]
#[serde(rename = "SimLog")]
struct SimLogHeader {
    format_version: u32,
}

/// Parses a SimLog from RON text (any version in [`crate::SIMLOG_VERSIONS_READ`]; a version-1
/// log gets the Pacifica); `path` is used in messages. When the text does not parse and its
/// `format_version` is one this build does not read, the error says so instead.
pub fn parse_simlog(text: &str, path: &Path) -> Result<SimLog, FormatError> {
    from_ron_str(text, path).map_err(|e| {
        match ron::from_str::<SimLogHeader>(text).map(|h| h.format_version) {
            Ok(found) if !crate::SIMLOG_VERSIONS_READ.contains(&found) => {
                FormatError::UnsupportedVersion {
                    path: path.to_path_buf(),
                    found,
                    reason: crate::simlog::unsupported_version(found),
                }
            }
            _ => e,
        }
    })
}

/// Loads a SimLog file (see [`parse_simlog`]).
pub fn load_simlog(path: &Path) -> Result<SimLog, FormatError> {
    parse_simlog(&read(path)?, path)
}

/// Saves a SimLog atomically.
pub fn save_simlog(log: &SimLog, path: &Path) -> Result<(), FormatError> {
    save(log, path)
}

/// Lists the `.ron` scenario files of a folder (sorted), or the file itself.
pub fn scenario_files(path: &Path) -> Result<Vec<PathBuf>, FormatError> {
    if path.is_file() {
        return Ok(vec![path.to_path_buf()]);
    }
    let rd = std::fs::read_dir(path)
        .map_err(|source| FormatError::Read { path: path.to_path_buf(), source })?;
    let mut out: Vec<PathBuf> = rd
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "ron"))
        .collect();
    out.sort();
    Ok(out)
}
