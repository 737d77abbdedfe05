//! What the pipeline does on a profile: m, the selection split and mode, the experiments.
//! It is part of results.json, so it lives with the schema; reading a `--config` file and the
//! checks that need the world's split names are soe-pipeline's.

use crate::ResultsError;
use serde::{Deserialize, Serialize};
use soe_compose::StatsConfig;

/// The pipeline's settings (everything but training, which soe-models' `TrainProfile` holds).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PipelineConfig {
    /// Training runs (seeds 0..m) per planner.
    pub seeds: usize,
    /// Split on which checkpoints and the SoE pair are selected (`val` as in the paper, or
    /// `train-val`).
    pub select_split: String,
    /// Mode of selection (`nr` or `r`).
    pub select_mode: String,
    /// The schedule's period n for the main result (the paper: 2).
    pub period: usize,
    /// Runs whose every epoch is also scored in the other mode (the OL/CL curves).
    pub curve_seeds: usize,
    /// Runs whose every epoch is also scored on `val` in both modes (the learned planners'
    /// per-epoch closed-loop curves on the paper's Val14 stand-in; `--with val-curves`).
    #[serde(default)]
    pub val_curve_seeds: usize,
    /// Splits of the Table-1 results.
    pub test_splits: Vec<String>,
    /// Rule-based baselines in the table.
    pub baselines: Vec<String>,
    /// Periods of the n sweep (on the selection split; empty: no sweep).
    pub n_sweep: Vec<usize>,
    /// Sweep every ordered pair (lambda per n) rather than only the chosen one.
    pub n_sweep_all_pairs: bool,
    /// Three experts: every ordered triple under round robin.
    pub triples: bool,
    /// The ablation: the m best checkpoints of one run instead of m runs.
    pub same_run_ablation: bool,
    /// Select on `train-val`, test on `val`, against selecting on `val`.
    pub selection_robustness: bool,
    /// Closed-loop data aggregation: each selected expert driven on `train`, the states it
    /// reaches labelled and added, fine-tuned (the training profile's `dagger`), and the
    /// whole selection and composition repeated on those experts as planner `<name>-dagger`.
    /// Left out of results.json when off, so that runs without it write the same bytes.
    #[serde(default, skip_serializing_if = "std::ops::Not::not")]
    pub dagger: bool,
    /// A held-out split on which the selected models' whole matrix is also scored, to report
    /// how well theta on the selection split predicts theta there (none: not measured).
    #[serde(default)]
    pub transfer_split: Option<String>,
    /// Scenarios simulated together in lockstep.
    pub batch: usize,
    /// Bootstrap and permutation settings.
    pub stats: StatsConfig,
    /// Scenario folders to run on instead of the synthetic world: `DATA/<split>/*.ron` for
    /// `train`, `train-val`, `val` and `test` (e.g. `cargo xtask import nuplan` output, with
    /// Val14 as `val`; `docs/import.md`). `None`: the profile's synthetic world.
    #[serde(default)]
    pub data: Option<std::path::PathBuf>,
}

impl PipelineConfig {
    /// A built-in profile.
    pub fn profile(name: &str) -> Result<Self, ResultsError> {
        let base = Self {
            seeds: 4,
            select_split: "train-val".into(),
            select_mode: "nr".into(),
            period: 2,
            // The OL/CL curves in both modes cost 8 evaluations per planner; `--with curves`
            // (and the paper profile) switch them on.
            curve_seeds: 0,
            val_curve_seeds: 0,
            test_splits: vec!["val".into(), "test".into()],
            baselines: vec!["log".into(), "idm".into(), "pdm".into()],
            n_sweep: vec![2, 3, 4, 5, 6],
            n_sweep_all_pairs: false,
            triples: false,
            same_run_ablation: false,
            selection_robustness: false,
            dagger: false,
            transfer_split: Some("val".into()),
            batch: 128,
            stats: StatsConfig::default(),
            data: None,
        };
        Ok(match name {
            "tiny" => Self {
                seeds: 2,
                curve_seeds: 1,
                n_sweep: vec![2, 3],
                stats: StatsConfig { resamples: 500, permutations: 2000, ..StatsConfig::default() },
                ..base
            },
            "default" => base,
            // The 2-hour research run: the default experiments with closed-loop data
            // aggregation on (its rows beside the plain planners'); the paper's extra
            // experiments stay behind `--with`, they would double its evaluations.
            "research" => Self { dagger: true, ..base },
            "paper" => Self {
                n_sweep_all_pairs: true,
                triples: true,
                same_run_ablation: true,
                selection_robustness: true,
                curve_seeds: 4,
                val_curve_seeds: 2,
                ..base
            },
            other => return Err(ResultsError::UnknownProfile(other.to_string())),
        })
    }
}
