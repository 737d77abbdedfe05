//! The pipeline's outputs as the report reads them: `results.json` (schema v1, see
//! docs/results.md), `scores.csv` and `timings.json`. Fields the page does not show are not
//! parsed, so that the pipeline can add some without breaking the report; the schema name
//! and version are checked.

use crate::ReportError;
use serde::Deserialize;
use std::collections::BTreeMap;
use std::path::Path;

/// A bootstrap interval.
#[derive(Debug, Clone, Copy, PartialEq, Deserialize)]
pub struct Interval {
    /// Lower end.
    pub lo: f64,
    /// Upper end.
    pub hi: f64,
    /// Confidence level, e.g. 0.95.
    pub level: f64,
}

/// One epoch of a training run.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct Epoch {
    /// Epoch number from 1.
    pub epoch: u32,
    /// Open-loop score on train-val samples.
    pub val_ols: Option<f64>,
    /// Closed-loop score on the selection split and mode.
    pub cl_select: Option<f64>,
    /// Closed-loop score in the other mode (curves stage only).
    pub cl_other: Option<f64>,
    /// CL-NR on `val` (val-curves stage only).
    #[serde(default)]
    pub val_nr: Option<f64>,
    /// CL-R on `val` (val-curves stage only).
    #[serde(default)]
    pub val_r: Option<f64>,
}

/// One training run (seed).
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct Run {
    /// The seed.
    pub seed: u64,
    /// The selected model's name.
    pub best: String,
    /// Every epoch.
    pub epochs: Vec<Epoch>,
}

/// One ordered pair of the matrix.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct Pair {
    /// Row model (index into `models`).
    pub a: usize,
    /// Column model.
    pub b: usize,
    /// SoE score.
    pub score: f64,
    /// theta(a, b).
    pub theta: f64,
    /// theta's interval.
    pub theta_ci: Option<Interval>,
}

/// The chosen pair against its better expert.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct PairedTest {
    /// Scenarios.
    pub n: usize,
    /// Mean per-scenario difference SoE - better expert.
    pub mean_diff: f64,
    /// Its interval.
    pub ci: Option<Interval>,
    /// Two-sided sign-flip p value.
    pub p_value: f64,
    /// Scenarios SoE wins.
    pub wins: usize,
    /// Scenarios SoE loses.
    pub losses: usize,
    /// Ties.
    pub ties: usize,
}

/// lambda, theta and the best pair.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct Stats {
    /// lambda.
    pub lambda: f64,
    /// lambda's interval.
    pub lambda_ci: Option<Interval>,
    /// Every ordered pair.
    pub pairs: Vec<Pair>,
    /// Index of the best pair in `pairs`.
    pub best: usize,
    /// Index (into `models`) of the better expert of the best pair.
    pub better_expert: Option<usize>,
    /// The paired test of the best pair against its better expert.
    pub best_vs_better_expert: Option<PairedTest>,
}

/// One row of a Table-1-shaped table.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct TableRow {
    /// "soe", "expert a", "expert b", "single best" or "rule-based".
    pub kind: String,
    /// The policy name.
    pub planner: String,
    /// "<split>-<mode>" -> mean score in [0, 1].
    pub scores: BTreeMap<String, f64>,
}

/// One failure set.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct FailureRow {
    /// "both", "only_a", "only_b" or "neither".
    pub set: String,
    /// Scenarios in the set.
    pub scenarios: usize,
    /// How many of them SoE fails.
    pub soe_fails: usize,
    /// Mean score of a.
    pub mean_a: Option<f64>,
    /// Mean score of b.
    pub mean_b: Option<f64>,
    /// Mean score of SoE.
    pub mean_soe: Option<f64>,
}

/// The failure sets of one split and mode.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct FailureSets {
    /// Split.
    pub split: String,
    /// Mode ("nr" or "r").
    pub mode: String,
    /// The table.
    pub table: FailureTable,
}

/// Rows of [`FailureSets`].
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct FailureTable {
    /// The sets.
    pub rows: Vec<FailureRow>,
}

/// One n of the n sweep.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct SweepPoint {
    /// The period.
    pub n: u32,
    /// Score of the chosen pair under `Period(n)`.
    pub score: f64,
    /// Its theta.
    pub theta: f64,
    /// lambda of the whole matrix at this n (all-pairs sweep only).
    pub lambda: Option<f64>,
}

/// Everything about one learned planner.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct PlannerResults {
    /// The m training runs.
    pub runs: Vec<Run>,
    /// The m selected models.
    pub models: Vec<String>,
    /// Selection split.
    pub select_split: String,
    /// Selection mode.
    pub select_mode: String,
    /// The m x m matrix of mean scores; diagonal = single models.
    pub matrix: Vec<Vec<f64>>,
    /// lambda, theta, the best pair.
    pub stats: Stats,
    /// Name of the chosen SoE policy.
    pub chosen: String,
    /// The model with the best diagonal score.
    pub single_best: String,
    /// Table-1 rows.
    pub table: Vec<TableRow>,
    /// model -> family -> mean score on the selection split.
    #[serde(default)]
    pub per_family: BTreeMap<String, BTreeMap<String, f64>>,
    /// Jaccard overlap of failing scenarios of models i and j.
    #[serde(default)]
    pub seed_failure_overlap: Vec<Vec<f64>>,
    /// The failure sets.
    #[serde(default)]
    pub failure_sets: Vec<FailureSets>,
    /// The n sweep.
    #[serde(default)]
    pub n_sweep: Vec<SweepPoint>,
    /// Three experts under round robin, every ordered triple (`--with triples`).
    #[serde(default)]
    pub triples: Option<Vec<Triple>>,
    /// The same-run ablation (`--with ablation`).
    #[serde(default)]
    pub ablation: Option<Ablation>,
    /// Selection robustness (`--with robustness`).
    #[serde(default)]
    pub robustness: Option<Robustness>,
    /// The selected models' matrix on a held-out split against the selection split.
    #[serde(default)]
    pub transfer: Option<Transfer>,
}

/// Selection transfer: theta of every ordered pair on the selection split and a held-out one.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct Transfer {
    /// The held-out split.
    pub split: String,
    /// Ordered pairs (a, b), indices into the models.
    pub pairs: Vec<(usize, usize)>,
    /// theta per pair on the selection split.
    pub theta_select: Vec<f64>,
    /// theta per pair on the held-out split.
    pub theta_heldout: Vec<f64>,
    /// Spearman's rank correlation of the two (null when undefined).
    pub spearman: Option<f64>,
    /// The chosen pair's theta on the selection split.
    pub chosen_theta_select: f64,
    /// Its theta on the held-out split.
    pub chosen_theta_heldout: f64,
}

/// One round-robin triple.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct Triple {
    /// The three experts in schedule order.
    pub experts: Vec<String>,
    /// Its score on the selection split.
    pub score: f64,
    /// Score minus the best of its three experts.
    pub theta: f64,
}

/// The m x m matrix of the m best epochs of the first training run (one seed).
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct Ablation {
    /// The checkpoints.
    pub names: Vec<String>,
    /// Mean scores, row a, column b.
    pub matrix: Vec<Vec<f64>>,
    /// lambda, theta, the best pair.
    pub stats: Stats,
}

/// The pair chosen on train-val against the pair chosen on val itself, both scored on val.
#[derive(Debug, Clone, PartialEq, Deserialize)]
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

/// The pipeline configuration fields the page shows.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct Config {
    /// Training runs per planner.
    pub seeds: usize,
    /// Selection split.
    pub select_split: String,
    /// Selection mode.
    pub select_mode: String,
    /// SoE period.
    pub period: u32,
    /// Runs with curves in the other mode.
    pub curve_seeds: usize,
    /// Reported splits.
    pub test_splits: Vec<String>,
}

/// `results.json`, schema version 1.
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct Results {
    /// "soe-results".
    pub schema: String,
    /// 1.
    pub version: u32,
    /// Profile name.
    pub profile: String,
    /// The world's content hash.
    pub world_hash: String,
    /// The world generator's version.
    pub generator_version: String,
    /// The configuration.
    pub config: Config,
    /// Learned planners by name.
    pub planners: BTreeMap<String, PlannerResults>,
    /// Rule-based baselines.
    #[serde(default)]
    pub baselines: Vec<TableRow>,
}

/// Planner wall time per scenario-step, ms: table name ("baselines" or a planner) -> policy -> ms.
pub type Timings = BTreeMap<String, BTreeMap<String, Option<f64>>>;

/// One row of `scores.csv` (the columns the page shows).
#[derive(Debug, Clone, PartialEq, Deserialize)]
pub struct ScoreRow {
    /// Learned planner (table) name.
    pub planner: String,
    /// Policy name.
    pub policy: String,
    /// Split.
    pub split: String,
    /// Mode ("nr" or "r").
    pub mode: String,
    /// Scenario id.
    pub scenario: String,
    /// Scenario family.
    pub family: String,
    /// CLS scenario score.
    pub score: f64,
    /// Whether the simulation failed.
    pub sim_failed: bool,
}

fn read(path: &Path) -> Result<String, ReportError> {
    std::fs::read_to_string(path)
        .map_err(|e| ReportError::Io { path: path.display().to_string(), reason: e.to_string() })
}

fn parse_err(path: &Path, reason: impl std::fmt::Display) -> ReportError {
    ReportError::Parse { path: path.display().to_string(), reason: reason.to_string() }
}

impl Results {
    /// Reads and checks `results.json`.
    pub fn read(path: &Path) -> Result<Results, ReportError> {
        #[derive(Deserialize)]
        struct Header {
            schema: Option<String>,
            version: Option<u32>,
        }
        let text = read(path)?;
        let h: Header = serde_json::from_str(&text).map_err(|e| parse_err(path, e))?;
        if h.schema.as_deref() != Some("soe-results") || h.version != Some(1) {
            return Err(parse_err(
                path,
                format!(
                    "schema {:?} version {:?}; the report reads soe-results version 1",
                    h.schema, h.version
                ),
            ));
        }
        let r: Results = serde_json::from_str(&text).map_err(|e| parse_err(path, e))?;
        let square = |field: String, names: &[String], matrix: &[Vec<f64>]| {
            let m = names.len();
            if matrix.len() != m || matrix.iter().any(|row| row.len() != m) {
                return Err(parse_err(path, format!("{field} is not {m} x {m}")));
            }
            Ok(())
        };
        for (name, p) in &r.planners {
            let m = p.models.len();
            square(format!("planners.{name}.matrix"), &p.models, &p.matrix)?;
            if let Some(a) = &p.ablation {
                square(format!("planners.{name}.ablation.matrix"), &a.names, &a.matrix)?;
            }
            if let Some(x) = &p.robustness {
                let field = format!("planners.{name}.robustness.train_val_matrix");
                square(field, &x.train_val_names, &x.train_val_matrix)?;
            }
            if p.pairs_best().is_none() && !p.stats.pairs.is_empty() {
                return Err(parse_err(path, format!("planners.{name}.stats.best is out of range")));
            }
            if p.stats.pairs.iter().any(|q| q.a >= m || q.b >= m) {
                return Err(parse_err(
                    path,
                    format!("planners.{name}.stats.pairs names a model beyond {m}"),
                ));
            }
        }
        Ok(r)
    }
}

impl PlannerResults {
    /// The chosen pair.
    pub fn pairs_best(&self) -> Option<&Pair> {
        self.stats.pairs.get(self.stats.best)
    }

    /// The policy name of the Table-1 row of `kind` ("soe", "expert a", "expert b").
    pub fn role(&self, kind: &str) -> Option<&str> {
        self.table.iter().find(|r| r.kind == kind).map(|r| r.planner.as_str())
    }
}

/// Reads `timings.json`.
pub fn read_timings(path: &Path) -> Result<Timings, ReportError> {
    serde_json::from_str(&read(path)?).map_err(|e| parse_err(path, e))
}

/// Reads `scores.csv`.
pub fn read_scores(path: &Path) -> Result<Vec<ScoreRow>, ReportError> {
    let mut r = csv::Reader::from_path(path).map_err(|e| parse_err(path, e))?;
    r.deserialize().map(|row| row.map_err(|e| parse_err(path, e))).collect()
}
