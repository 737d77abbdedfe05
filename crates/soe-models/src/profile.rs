//! A profile's training settings for both planners, as a RON file (`data/train/*.ron`), so that
//! a researcher changes a schedule, the sample stride or a model size without recompiling.

use crate::{ModelError, PlannerKind, TrainConfig};
use serde::{Deserialize, Serialize};
use std::path::Path;

/// The training configuration of each learned planner; the run seed is set per run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrainProfile {
    /// RasterCnn's runs.
    pub raster: TrainConfig,
    /// PlanTf's runs.
    pub plantf: TrainConfig,
    /// Closed-loop data aggregation (`pipeline --with dagger`): off unless asked for.
    #[serde(default)]
    pub dagger: DaggerConfig,
}

/// Closed-loop data aggregation (DAgger; Ross et al. 2011): drive a trained expert closed loop
/// on the training scenarios, label the states it reaches with a teacher's plan from there,
/// add them to the log's samples and fine-tune; each round drives the last.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct DaggerConfig {
    /// Aggregation rounds (each: drive, label, fine-tune).
    pub rounds: usize,
    /// Fine-tuning epochs per round, over the log's samples and every visited state so far.
    pub epochs: usize,
    /// Peak learning rate of a round's schedule (warm-up and cosine as in the run's optimiser).
    pub lr: f64,
    /// Keep every `every`-th simulated iteration's state.
    pub every: usize,
    /// States farther than this from the nearest logged pose (m) are left out: the log's path
    /// is no teacher for them.
    pub max_offset: f64,
    /// States turned more than this from the nearest logged heading (rad) are left out.
    pub max_heading: f64,
    /// Steps over which a visited state's target returns to the expert's path (Hermite, as
    /// `SampleConfig::recovery_steps`).
    pub recovery_steps: usize,
    /// Who labels the visited states. Left out of the file (and of the `dagger-KEY` folder's
    /// key) when it is the log, so runs made before the field existed keep their folders.
    #[serde(default, skip_serializing_if = "DaggerTeacher::is_log")]
    pub teacher: DaggerTeacher,
    /// When positive, the log teacher labels a state that is more than this far (m, along the
    /// path) ahead of where the expert was at the same time in the scene the learner saw then,
    /// with the expert's path paced by the expert's clock
    /// (`soe_features::sample::paced_recovery_target`): it brakes and waits where the expert's
    /// future from the nearest pose, in that pose's later scene, would drive on. 0: off (left
    /// out of the file and of the key).
    #[serde(default, skip_serializing_if = "soe_features::is_zero_f64")]
    pub overshoot_m: f64,
}

/// The teacher of closed-loop data aggregation.
#[derive(Debug, Clone, Copy, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum DaggerTeacher {
    /// The logged expert's Hermite recovery from the nearest logged pose onto its path: knows
    /// the route the human took but not the agents around the visited state, and has nothing
    /// to say farther than `max_offset` from the log or past the log's last full future.
    #[default]
    Log,
    /// The PDM-Closed-like planner (soe-planners, on the centreline only) asked at the visited
    /// state, its plan over the samples' future as the simulator's tracker drives it: every
    /// `every`-th state is labelled wherever it is (`max_offset` and `max_heading` do not
    /// apply) with a plan that sees the agents there, but for states whose ego box overlaps an
    /// agent's (PDM ignores those agents) and those whose plan fails or cannot be tracked.
    Pdm,
    /// The log's recovery where it has one (as `Log`), the PDM-Closed-like planner's plan (as
    /// `Pdm`, with its exclusions) at the other `every`-th states: off the log, or past its
    /// last full future.
    LogOrPdm,
}

impl DaggerTeacher {
    /// Whether this is the log's recovery (the default, not written).
    pub fn is_log(&self) -> bool {
        *self == Self::Log
    }
}

impl Default for DaggerConfig {
    fn default() -> Self {
        Self {
            rounds: 1,
            epochs: 2,
            lr: 5e-4,
            every: 3,
            max_offset: 4.0,
            max_heading: 0.8,
            recovery_steps: 20,
            teacher: DaggerTeacher::Log,
            overshoot_m: 0.0,
        }
    }
}

impl TrainProfile {
    /// Parses and checks a profile; errors name `origin` (the file) and the line and column.
    pub fn from_ron(text: &str, origin: &Path) -> Result<Self, ModelError> {
        let p: TrainProfile = ron::from_str(text).map_err(|e| ModelError::TrainConfigFile {
            path: origin.to_path_buf(),
            line: e.span.start.line,
            column: e.span.start.col,
            reason: e.code.to_string(),
        })?;
        p.check(origin)?;
        Ok(p)
    }

    /// Reads `path`.
    pub fn read(path: &Path) -> Result<Self, ModelError> {
        let text = std::fs::read_to_string(path).map_err(|e| ModelError::TrainConfigFile {
            path: path.to_path_buf(),
            line: 0,
            column: 0,
            reason: format!("cannot read: {e}"),
        })?;
        Self::from_ron(&text, path)
    }

    /// The configuration of `planner`'s run `seed`.
    pub fn config(&self, planner: PlannerKind, seed: u64) -> TrainConfig {
        let mut c = match planner {
            PlannerKind::Raster => self.raster.clone(),
            PlannerKind::Plantf => self.plantf.clone(),
        };
        c.seed = seed;
        c
    }

    /// What serde cannot check: each entry is for its own planner, sizes fit together, and the
    /// model bounds a checkpoint may declare.
    fn check(&self, origin: &Path) -> Result<(), ModelError> {
        let bad = |field: &str, reason: String| ModelError::CheckpointConfig {
            path: origin.to_path_buf(),
            field: field.to_string(),
            reason,
        };
        for (name, want, c) in [
            ("raster", PlannerKind::Raster, &self.raster),
            ("plantf", PlannerKind::Plantf, &self.plantf),
        ] {
            if c.planner != want {
                return Err(bad(
                    &format!("{name}.planner"),
                    format!("is {:?}; this entry trains {want:?}", c.planner),
                ));
            }
            if c.epochs == 0 || c.batch_size == 0 || c.sample.stride == 0 {
                return Err(bad(
                    name,
                    "epochs, batch_size and sample.stride must be positive".into(),
                ));
            }
            if c.raster_cnn.in_channels != c.raster.channels() {
                return Err(bad(
                    &format!("{name}.raster_cnn.in_channels"),
                    format!(
                        "{} but the raster has {} channels",
                        c.raster_cnn.in_channels,
                        c.raster.channels()
                    ),
                ));
            }
            if c.raster.size_px == 0 || c.raster.m_per_px.is_nan() || c.raster.m_per_px <= 0.0 {
                return Err(bad(
                    &format!("{name}.raster"),
                    "size_px and m_per_px must be positive".into(),
                ));
            }
            if !(c.raster.agent_speed_mps.is_finite() && c.raster.agent_speed_mps >= 0.0) {
                return Err(bad(
                    &format!("{name}.raster.agent_speed_mps"),
                    format!(
                        "is {}; it must be 0 (off) or a positive speed",
                        c.raster.agent_speed_mps
                    ),
                ));
            }
            crate::checkpoint::check_model_config(c, origin)?;
        }
        let d = &self.dagger;
        let positive = |v: f64| v.is_finite() && v > 0.0;
        if d.rounds == 0
            || d.epochs == 0
            || d.every == 0
            || !positive(d.lr)
            || !positive(d.max_offset)
            || !positive(d.max_heading)
        {
            return Err(bad(
                "dagger",
                "rounds, epochs, every, lr, max_offset and max_heading must be positive".into(),
            ));
        }
        Ok(())
    }
}
