//! soe's learned planners on Burn 0.22 (no backend type parameter; modules take a `&Device`):
//! [`RasterCnn`] and [`PlanTf`], their batching, losses, training with per-epoch checkpoints,
//! and the closed-loop `LearnedPlanner`.
//!
//! Backends: Flex on the CPU by default; `ndarray` (the design card's backend), `cuda` and
//! `wgpu` behind cargo features.
#![deny(missing_docs)]

pub mod batch;
pub mod loss;
pub mod optim;
pub mod plantf;
pub mod raster_cnn;

pub use plantf::{PlanTf, PlanTfConfig, PlanTfInput, PlanTfOutput};
pub use raster_cnn::{RasterCnn, RasterCnnConfig};
