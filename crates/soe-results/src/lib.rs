//! The outputs of a `cargo xtask pipeline` run, as one set of types that the pipeline writes
//! and the report (or a researcher's notebook) reads: `results.json` ([`Results`], schema in
//! docs/results.md), `scores.csv` ([`ScoreCsvRow`]) and `timings.json` ([`Timings`]).
//! [`Results::read`] checks the schema name and version and the shapes serde cannot.
//!
//! ```
//! use soe_results::{PipelineConfig, Results};
//!
//! let r = Results::new("tiny", "0123abcd", "builder", PipelineConfig::profile("tiny")?);
//! let text = serde_json::to_string(&r)?;
//! let back = Results::from_json(&text, std::path::Path::new("results.json"))?;
//! assert_eq!(back.config.seeds, 2);
//! # Ok::<(), Box<dyn std::error::Error>>(())
//! ```
#![deny(missing_docs)]

mod config;
mod error;
mod read;

pub use config::PipelineConfig;
pub use error::ResultsError;
pub use read::{read_scores, read_timings};
pub use soe_compose::{
    FailureRow, FailureSets, Interval, MatrixStats, PairStat, PairedTest, SelectionTransfer,
    StatsConfig,
};

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;

/// The `schema` field of every results.json.
pub const RESULTS_SCHEMA: &str = "soe-results";

/// Bump on any change of the results.json layout.
pub const RESULTS_VERSION: u32 = 1;

/// One epoch of a training run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct EpochRow {
    /// Epoch number from 1.
    pub epoch: usize,
    /// Mean training loss (NaN, written `null`, if training diverged).
    #[serde(deserialize_with = "soe_compose::nan::or_null")]
    pub train_loss: f64,
    /// Loss on the train-val samples.
    #[serde(deserialize_with = "soe_compose::nan::or_null")]
    pub val_loss: f64,
    /// Open-loop average displacement error on train-val, metres.
    #[serde(deserialize_with = "soe_compose::nan::or_null")]
    pub val_ade: f64,
    /// nuPlan's open-loop score on train-val.
    #[serde(deserialize_with = "soe_compose::nan::or_null")]
    pub val_ols: f64,
    /// Closed-loop score on the selection split and mode.
    pub cl_select: f64,
    /// Closed-loop score in the other mode (first `curve_seeds` runs only).
    pub cl_other: Option<f64>,
    /// CL-NR on `val` (first `val_curve_seeds` runs only).
    #[serde(default)]
    pub val_nr: Option<f64>,
    /// CL-R on `val` (first `val_curve_seeds` runs only).
    #[serde(default)]
    pub val_r: Option<f64>,
}

/// One training run (seed) and its selected checkpoint.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct RunResult {
    /// The seed.
    pub seed: u64,
    /// The selected model's name (`raster-s0e4`).
    pub best: String,
    /// Every epoch.
    pub epochs: Vec<EpochRow>,
}

/// One row of a Table-1-shaped table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TableRow {
    /// `soe`, `expert a`, `expert b`, `single best` or `rule-based`.
    pub kind: String,
    /// The policy name.
    pub planner: String,
    /// `split-mode` -> mean score in [0, 1].
    pub scores: BTreeMap<String, f64>,
    /// Planner wall time per scenario-step, ms. Wall-clock, so not in results.json (which
    /// holds only what the run computed deterministically) but in timings.json.
    #[serde(skip)]
    pub ms_per_step: Option<f64>,
}

/// One n of the n sweep.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SweepRow {
    /// The period.
    pub n: usize,
    /// The chosen pair under `Period(n)`.
    pub score: f64,
    /// Its theta.
    pub theta: f64,
    /// lambda over all ordered pairs (only with `n_sweep_all_pairs`).
    pub lambda: Option<f64>,
}

/// Three experts under round robin.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TripleRow {
    /// The three experts in schedule order.
    pub experts: Vec<String>,
    /// Its score on the selection split.
    pub score: f64,
    /// Score minus the best of its three experts.
    pub theta: f64,
}

/// The m x m matrix of the m best epochs of the first training run (one seed).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Ablation {
    /// The checkpoints.
    pub names: Vec<String>,
    /// Mean scores, row a, column b.
    pub matrix: Vec<Vec<f64>>,
    /// lambda, theta, the best pair.
    pub stats: MatrixStats,
}

/// The pair chosen on train-val against the pair chosen on val itself, both scored on val.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Robustness {
    /// The pair chosen on train-val.
    pub train_val_choice: (String, String),
    /// Its score on train-val.
    pub train_val_score: f64,
    /// Its score on val.
    pub test_score_train_val_selected: f64,
    /// The pair chosen on val.
    pub val_choice: (String, String),
    /// Its score on val.
    pub test_score_val_selected: f64,
    /// The models selected on train-val.
    pub train_val_names: Vec<String>,
    /// Their matrix on train-val.
    pub train_val_matrix: Vec<Vec<f64>>,
}

/// The failure sets of one split and mode.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FailureTable {
    /// Split.
    pub split: String,
    /// Mode (`nr` or `r`).
    pub mode: String,
    /// both, only_a, only_b, neither.
    pub table: FailureSets,
}

/// The selected models' matrix on a held-out split and its theta against the selection split's.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Transfer {
    /// The held-out split.
    pub split: String,
    /// Means on the held-out split, row a, column b.
    pub matrix: Vec<Vec<f64>>,
    /// theta per pair on both splits, Spearman's rho, the chosen pair on both.
    #[serde(flatten)]
    pub result: SelectionTransfer,
}

/// Everything about one learned planner.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PlannerResults {
    /// The m training runs.
    pub runs: Vec<RunResult>,
    /// The m selected models.
    pub models: Vec<String>,
    /// Selection split.
    pub select_split: String,
    /// Selection mode.
    pub select_mode: String,
    /// Means, row a, column b; diagonal = single experts.
    pub matrix: Vec<Vec<f64>>,
    /// lambda, theta, the best pair.
    pub stats: MatrixStats,
    /// Name of the chosen SoE policy.
    pub chosen: String,
    /// The model with the best diagonal score.
    pub single_best: String,
    /// Table-1 rows.
    pub table: Vec<TableRow>,
    /// Model -> family -> mean score on the selection split.
    pub per_family: BTreeMap<String, BTreeMap<String, f64>>,
    /// Jaccard overlap of the failing scenarios of the m models, on the selection split.
    pub seed_failure_overlap: Vec<Vec<f64>>,
    /// The failure sets.
    pub failure_sets: Vec<FailureTable>,
    /// The n sweep.
    pub n_sweep: Vec<SweepRow>,
    /// Every ordered triple under round robin (`--with triples`).
    pub triples: Option<Vec<TripleRow>>,
    /// The same-run ablation (`--with ablation`).
    pub ablation: Option<Ablation>,
    /// Selection robustness (`--with robustness`).
    pub robustness: Option<Robustness>,
    /// Whether the pair chosen on the selection split holds on a held-out split.
    pub transfer: Option<Transfer>,
}

impl PlannerResults {
    /// The chosen pair.
    pub fn pairs_best(&self) -> Option<&PairStat> {
        self.stats.pairs.get(self.stats.best)
    }

    /// The policy name of the Table-1 row of `kind` (`soe`, `expert a`, `expert b`).
    pub fn role(&self, kind: &str) -> Option<&str> {
        self.table.iter().find(|r| r.kind == kind).map(|r| r.planner.as_str())
    }
}

/// `results.json`.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Results {
    /// [`RESULTS_SCHEMA`].
    pub schema: String,
    /// [`RESULTS_VERSION`].
    pub version: u32,
    /// Profile name.
    pub profile: String,
    /// The world's content hash.
    pub world_hash: String,
    /// The world generator's version.
    pub generator_version: String,
    /// The pipeline's settings.
    pub config: PipelineConfig,
    /// Learned planners by name.
    pub planners: BTreeMap<String, PlannerResults>,
    /// Rule-based baselines.
    pub baselines: Vec<TableRow>,
}

impl Results {
    /// An empty run of this schema and version.
    pub fn new(profile: &str, world_hash: &str, generator: &str, config: PipelineConfig) -> Self {
        Self {
            schema: RESULTS_SCHEMA.into(),
            version: RESULTS_VERSION,
            profile: profile.into(),
            world_hash: world_hash.into(),
            generator_version: generator.into(),
            config,
            planners: BTreeMap::new(),
            baselines: Vec::new(),
        }
    }
}

/// Planner wall time per scenario-step, ms: table name (`baselines` or a planner) -> policy
/// -> ms; the pipeline adds `stages` (wall seconds per stage, numbered in run order).
pub type Timings = BTreeMap<String, BTreeMap<String, Option<f64>>>;

/// One row of `scores.csv`: one scenario of one evaluation, every CLS term.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScoreCsvRow {
    /// Learned planner (table) name, or `baselines`.
    pub planner: String,
    /// Policy name.
    pub policy: String,
    /// Split.
    pub split: String,
    /// Mode (`nr` or `r`).
    pub mode: String,
    /// Scenario id.
    pub scenario: String,
    /// Scenario family (nuPlan scenario type).
    pub family: String,
    /// CLS scenario score.
    pub score: f64,
    /// Multiplier: no at-fault collision.
    pub no_ego_at_fault_collisions: f64,
    /// Multiplier: drivable area.
    pub drivable_area_compliance: f64,
    /// Multiplier: driving direction.
    pub driving_direction_compliance: f64,
    /// Multiplier: making progress.
    pub ego_is_making_progress: f64,
    /// Weighted: progress along the expert's route.
    pub ego_progress_along_expert_route: f64,
    /// Weighted: time to collision.
    pub time_to_collision_within_bound: f64,
    /// Weighted: speed limit.
    pub speed_limit_compliance: f64,
    /// Weighted: comfort.
    pub ego_is_comfortable: f64,
    /// Whether the simulation failed (the planner errored or returned an invalid plan).
    pub sim_failed: bool,
    /// Why, when it failed.
    pub sim_failure_reason: String,
}

impl ScoreCsvRow {
    /// The row of one scored scenario of policy `policy` (of table `planner`) on `split`.
    pub fn of(
        planner: &str,
        policy: &str,
        split: &str,
        mode: &str,
        row: &soe_metrics::ScoreRow,
    ) -> Self {
        Self {
            planner: planner.into(),
            policy: policy.into(),
            split: split.into(),
            mode: mode.into(),
            scenario: row.scenario_id.clone(),
            family: row.scenario_type.clone(),
            score: row.score,
            no_ego_at_fault_collisions: row.no_ego_at_fault_collisions,
            drivable_area_compliance: row.drivable_area_compliance,
            driving_direction_compliance: row.driving_direction_compliance,
            ego_is_making_progress: row.ego_is_making_progress,
            ego_progress_along_expert_route: row.ego_progress_along_expert_route,
            time_to_collision_within_bound: row.time_to_collision_within_bound,
            speed_limit_compliance: row.speed_limit_compliance,
            ego_is_comfortable: row.ego_is_comfortable,
            sim_failed: row.sim_failed,
            sim_failure_reason: row.sim_failure_reason.clone(),
        }
    }
}
