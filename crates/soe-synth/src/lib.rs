//! soe's synthetic scenario world. nuPlan's logs cannot be shipped, so soe generates its own:
//! seeded procedural maps, IDM traffic with per-driver variation, pedestrians and cyclists,
//! and a privileged rule-based expert whose run is recorded as the log. One family per nuPlan
//! challenge type sets its situation up at t0; four deterministic splits come out of one seed.
//!
//! Entry points: [`generate`] (files and a manifest), [`generate_split`] (in memory),
//! [`families::generate_family`] (one scenario), [`SynthConfig::profile`].
//!
//! Determinism rule: a scenario depends only on (seed, split, family, index) through its own
//! [`rng::Rng`] stream; no hash-map order, clock or thread count enters, so the bytes are the
//! same on every machine and with any rayon pool.
#![deny(missing_docs)]

pub mod config;
pub mod families;
pub mod generate;
pub mod maps;
pub mod record;
pub mod rng;
pub mod world;

pub use config::{FamilyCounts, Shift, Split, SplitSizes, SynthConfig};
pub use families::{FamilyParams, generate_family};
pub use generate::{GENERATOR_VERSION, Manifest, generate, generate_split, scenario_id};
pub use rng::Rng;

/// Whether `SOE_SYNTH_TRACE` is set: families then print one line of world state per
/// second and the reasons of rejected draws (a development aid; read once per process).
pub fn trace_enabled() -> bool {
    static ON: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *ON.get_or_init(|| std::env::var_os("SOE_SYNTH_TRACE").is_some())
}

/// Why generation failed.
#[derive(Debug, thiserror::Error)]
pub enum SynthError {
    /// A configuration value is out of range or unknown.
    #[error("invalid synth config: {0}")]
    Config(String),
    /// A map could not be built from its spec (a bug or an impossible spec).
    #[error("map construction failed: {0}")]
    Map(String),
    /// A family found no acceptable scenario within its attempts.
    #[error("{family}: no acceptable scenario after {attempts} attempts (last: {last})")]
    Exhausted {
        /// The family.
        family: &'static str,
        /// Attempts made.
        attempts: u32,
        /// Why the last attempt was rejected.
        last: String,
    },
    /// A generated scenario failed soe-scenario's validation (a bug).
    #[error("scenario {id} is invalid: {reason}")]
    Invalid {
        /// The scenario id.
        id: String,
        /// The first problem.
        reason: String,
    },
    /// Writing the output failed.
    #[error(transparent)]
    Format(#[from] soe_scenario::FormatError),
    /// Writing the manifest failed.
    #[error("{path}: {reason}")]
    Io {
        /// The file.
        path: String,
        /// What went wrong.
        reason: String,
    },
}
