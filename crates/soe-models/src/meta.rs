//! What a training run records in every checkpoint's `meta.json`: the planner, the run's
//! configuration and the epoch's report. Below both `checkpoint` (which reads it back) and
//! `train` (which writes it), so neither depends on the other's types.

use crate::data::FeatureKind;
use crate::optim::OptimConfig;
use crate::{PlanTfConfig, RasterCnnConfig};
use serde::{Deserialize, Serialize};
use soe_features::{RasterConfig, SampleConfig, VectorConfig};

/// Which learned planner.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum PlannerKind {
    /// RasterCnn.
    Raster,
    /// PlanTf.
    Plantf,
}

impl PlannerKind {
    /// Command-line name.
    pub fn name(&self) -> &'static str {
        match self {
            Self::Raster => "raster",
            Self::Plantf => "plantf",
        }
    }

    /// What a model of this planner depends on beyond its configuration and the shared
    /// `soe_features::FEATURE_VERSION`, as text for a training run's key: its own feature
    /// builder's and layers' versions, so that a change to one planner leaves the other's runs.
    pub fn version_key(&self) -> String {
        match self {
            Self::Raster => String::new(),
            Self::Plantf => format!(
                "\nvector features v{}\nplantf v{}",
                soe_features::VECTOR_FEATURE_VERSION,
                crate::plantf::PLANTF_VERSION
            ),
        }
    }
}

/// Everything a training run depends on (stored in every checkpoint's metadata).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainConfig {
    /// Planner.
    pub planner: PlannerKind,
    /// Run seed (absent from profile files: each run sets its own).
    #[serde(default)]
    pub seed: u64,
    /// Epochs.
    pub epochs: usize,
    /// Batch size.
    pub batch_size: usize,
    /// Optimiser and schedule.
    pub optim: OptimConfig,
    /// Sampling and augmentation.
    pub sample: SampleConfig,
    /// Raster features.
    pub raster: RasterConfig,
    /// RasterCnn sizes.
    pub raster_cnn: RasterCnnConfig,
    /// Vector features.
    pub vector: VectorConfig,
    /// PlanTf sizes.
    pub plantf: PlanTfConfig,
    /// Extra loss terms (none by default, so older configurations keep their keys).
    #[serde(default, skip_serializing_if = "LossConfig::is_plain")]
    pub loss: LossConfig,
}

/// Loss terms beyond each planner's own (RasterCnn's pose regression, PlanTF's reg + cls +
/// pred).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LossConfig {
    /// Weight of a smooth L1 term on the plan's per-step speed (m/s) and yaw rate (units of
    /// 0.2 rad/s) against the target's (`loss::rate_loss`): the pose loss is dominated by the
    /// far poses, so the first second's controls, which the tracker follows, are fitted last
    /// (docs/models.md, 4h and 4j). 0 turns it off.
    #[serde(default)]
    pub rates: f64,
    /// Time constant (s) of an exponential decay of the pose loss's weight over the plan's
    /// horizon (the weights' mean is 1). A kinematic head integrates its controls, so an
    /// early control's gradient sums the errors of every later pose and the far, uncertain
    /// poses (when a stopped lead drives off) outvote the near ones the tracker follows. 0:
    /// every step weighs the same (left out of the serialised settings).
    #[serde(default, skip_serializing_if = "soe_features::is_zero_f64")]
    pub decay_s: f64,
}

impl LossConfig {
    /// Whether no extra term is on.
    pub fn is_plain(&self) -> bool {
        *self == Self::default()
    }
}

impl TrainConfig {
    /// CPU-sized defaults for `planner`.
    pub fn default_for(planner: PlannerKind, seed: u64) -> Self {
        let raster = RasterConfig::default();
        Self {
            planner,
            seed,
            epochs: 6,
            batch_size: 32,
            optim: OptimConfig::default(),
            sample: SampleConfig::default(),
            raster_cnn: RasterCnnConfig {
                in_channels: raster.channels(),
                ..RasterCnnConfig::default()
            },
            raster,
            vector: VectorConfig { max_agents: 16, max_polylines: 32, ..VectorConfig::default() },
            plantf: PlanTfConfig::default(),
            loss: LossConfig::default(),
        }
    }

    /// Seconds between `planner`'s output poses under these settings (what a kinematic
    /// decoder's `step_s` must be, and the rate loss's step).
    pub fn output_step_s(&self, planner: PlannerKind) -> f64 {
        let log_step_s = soe_scenario::LOG_INTERVAL_US as f64 / 1e6;
        match planner {
            PlannerKind::Raster => self.raster_stride() as f64 * log_step_s,
            PlannerKind::Plantf => log_step_s,
        }
    }

    /// Log steps between RasterCnn output poses (8 s over its output count).
    pub fn raster_stride(&self) -> usize {
        (self.sample.future_steps / self.raster_cnn.future_steps.max(1)).max(1)
    }

    /// The batch content for this planner.
    pub fn feature_kind(&self) -> FeatureKind<'_> {
        match self.planner {
            PlannerKind::Raster => {
                FeatureKind::Raster(&self.raster, self.raster_stride(), self.raster_cnn.ego_dropout)
            }
            PlannerKind::Plantf => FeatureKind::Vector(
                &self.vector,
                self.plantf.future_steps,
                self.plantf.state_dropout,
            ),
        }
    }
}

/// One epoch's numbers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EpochReport {
    /// Epoch from 1.
    pub epoch: usize,
    /// Mean training loss.
    pub train_loss: f64,
    /// Mean validation loss (no augmentation).
    pub val_loss: f64,
    /// Open-loop average displacement error of the (most likely) plan over its horizon on the
    /// validation samples, m.
    pub val_ade: f64,
    /// Final displacement error, m.
    pub val_fde: f64,
    /// nuPlan's open-loop score of the validation plans (see `openloop`).
    pub val_ols: f64,
    /// Training samples per second (wall clock).
    pub samples_per_s: f64,
    /// Parameters.
    pub num_params: usize,
}

/// Checkpoint metadata (`meta.json`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct CheckpointMeta {
    /// Format version of the checkpoint folder.
    pub format_version: u32,
    /// The run's configuration.
    pub config: TrainConfig,
    /// The epoch's report.
    pub report: EpochReport,
}
