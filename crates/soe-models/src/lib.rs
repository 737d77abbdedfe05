//! soe's learned planners on Burn 0.22 (no backend type parameter; modules take a `&Device`):
//! [`RasterCnn`] and [`PlanTf`], their batching, losses, training with per-epoch checkpoints,
//! and the closed-loop `LearnedPlanner`.
//!
//! Backends: Flex on the CPU by default; `ndarray` (the design card's backend), `cuda` and
//! `wgpu` behind cargo features.
#![deny(missing_docs)]

pub mod batch;
pub mod checkpoint;
pub mod data;
pub mod kinematic;
pub mod loss;
pub mod meta;
pub mod openloop;
pub mod optim;
pub mod perf;
pub mod plantf;
mod plantf_infer;
pub mod raster_cnn;
pub mod raster_conv;
mod raster_infer;

pub use plantf::{PlanTf, PlanTfConfig, PlanTfInput, PlanTfOutput};
pub use plantf_infer::PlanTfInference;
pub use raster_cnn::{RasterCnn, RasterCnnConfig};

pub mod planner;
pub mod profile;
pub mod train;

pub use profile::{DaggerConfig, DaggerTeacher, TrainProfile};
pub use train::{EpochReport, PlannerKind, TrainConfig, train, train_from};

/// Errors of training and loading models.
#[derive(Debug, thiserror::Error)]
pub enum ModelError {
    /// A checkpoint file is missing, truncated or does not match the model.
    #[error("{}: {reason}", path.display())]
    Checkpoint {
        /// The file or folder.
        path: std::path::PathBuf,
        /// What did not match.
        reason: String,
    },
    /// A checkpoint file is truncated, not a burnpack file, or declares more than it holds.
    #[error("{}: corrupt checkpoint: {reason}", path.display())]
    CheckpointCorrupt {
        /// The file.
        path: std::path::PathBuf,
        /// What is wrong.
        reason: String,
    },
    /// A checkpoint does not match the model its `meta.json` describes: a tensor of another
    /// shape, a missing tensor, or the other planner's weights.
    #[error("{}: checkpoint does not match the model: {reason}", path.display())]
    CheckpointMismatch {
        /// The file.
        path: std::path::PathBuf,
        /// Burn's message (it names the tensor).
        reason: String,
    },
    /// A checkpoint folder of another format version.
    #[error("{}: checkpoint format version {found}, this build reads {expected}", path.display())]
    CheckpointVersion {
        /// The `meta.json`.
        path: std::path::PathBuf,
        /// The version in the file.
        found: u32,
        /// The version this build reads.
        expected: u32,
    },
    /// `meta.json` is not valid JSON for a checkpoint's metadata.
    #[error("{}:{line}:{column}: {reason}", path.display())]
    CheckpointMeta {
        /// The `meta.json`.
        path: std::path::PathBuf,
        /// 1-based line.
        line: usize,
        /// 1-based column.
        column: usize,
        /// The parser's message.
        reason: String,
    },
    /// A model size in `meta.json` out of the bounds a checkpoint may declare.
    #[error("{}: {field}: {reason}", path.display())]
    CheckpointConfig {
        /// The `meta.json`.
        path: std::path::PathBuf,
        /// The field, e.g. `config.plantf.dim`.
        field: String,
        /// What is wrong.
        reason: String,
    },
    /// A training profile file (`data/train/*.ron`, `--train-config`) does not parse.
    #[error("{}:{line}:{column}: {reason}", path.display())]
    TrainConfigFile {
        /// The file.
        path: std::path::PathBuf,
        /// 1-based line (0: the file could not be read).
        line: usize,
        /// 1-based column.
        column: usize,
        /// The parser's message.
        reason: String,
    },
    /// A configuration cannot be used.
    #[error("invalid configuration: {0}")]
    Config(String),
    /// The loss became NaN or infinite.
    #[error("training diverged in epoch {epoch} (loss {loss})")]
    Diverged {
        /// Epoch.
        epoch: usize,
        /// The loss.
        loss: f64,
    },
}

/// The CPU device models run on: Flex, or burn-ndarray (the design card's backend) when the
/// `ndarray` feature is on. GPU devices come from `burn::prelude::Device` constructors behind
/// the `cuda` / `wgpu` features.
pub fn cpu_device() -> burn::prelude::Device {
    #[cfg(feature = "ndarray")]
    {
        #[allow(deprecated)]
        burn::prelude::Device::ndarray()
    }
    #[cfg(not(feature = "ndarray"))]
    {
        burn::prelude::Device::flex()
    }
}
