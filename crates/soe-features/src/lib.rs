//! Feature builders for soe's learned planners, independent of any tensor library: a
//! bird's-eye raster (RasterCnn) and PlanTF-like vector tokens (PlanTf), both in the ego
//! rear-axle frame (x forward, y left), plus training samples cut from expert logs with
//! PlanTF's state-perturbation augmentation.
//!
//! Everything here is f32 (tensor data) computed from f64 geometry; buffers are flat `Vec<f32>`
//! in row-major order with their shapes documented, ready for `TensorData::new`.
#![deny(missing_docs)]

pub mod frame;
pub mod raster;
pub mod sample;
pub mod scene;
pub mod vector;

pub use frame::EgoFrame;
pub use raster::{RasterConfig, RasterFeatures, build_raster, build_raster_for};
pub use sample::{SampleConfig, TrainingSample, samples_from_scenario};
pub use scene::SceneView;
pub use vector::{VectorConfig, VectorFeatures, build_vector, build_vector_for};

/// serde's `skip_serializing_if` for the optional f64 settings that are off at 0: left out of
/// the file, and so of the training folder's key, while off (here and in soe-models' profiles).
pub fn is_zero_f64(v: &f64) -> bool {
    *v == 0.0
}

/// Version of what the builders compute for a given configuration: raised whenever the
/// features or targets of an unchanged config change (2: anti-aliased raster, Hermite
/// recovery target with tangent headings), so that training folders keyed by a config are
/// not reused for models that saw other inputs.
pub const FEATURE_VERSION: u32 = 2;

/// Version of the vector (PlanTf) features on top of [`FEATURE_VERSION`], raised when only
/// they change (3: lanes cut into pieces of `piece_m`, and a perturbed or visited current
/// state moves the ego history with it, so the steering estimate is not the offset).
pub const VECTOR_FEATURE_VERSION: u32 = 3;

/// Errors of feature building.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum FeatureError {
    /// The scene has no current ego state.
    #[error("scene has no ego history")]
    NoEgo,
    /// A non-finite value reached the features.
    #[error("non-finite value in {0}")]
    NonFinite(&'static str),
    /// A log index out of range.
    #[error("log index {index} leaves no room for {need} samples in a log of {len}")]
    OutOfRange {
        /// The requested index.
        index: usize,
        /// How many samples around it are needed.
        need: usize,
        /// Log length.
        len: usize,
    },
}
