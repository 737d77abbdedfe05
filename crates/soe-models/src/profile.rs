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
            crate::checkpoint::check_model_config(c, origin)?;
        }
        Ok(())
    }
}
