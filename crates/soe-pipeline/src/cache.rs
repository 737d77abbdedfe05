//! Evaluation work items and their hash-keyed, atomically written records.
//!
//! A work item is (policy, split, mode). Its key hashes everything its result depends on:
//! the policy (checkpoint bytes, schedule), the split's content (the world manifest hash), the
//! mode, the batch size and the evaluation code version. A record on disk under its key is
//! reused; so an interrupted pipeline resumes, and shard outputs merge by copying files.

use crate::error::{Context, Result, bail};
use serde::{Deserialize, Serialize};
use soe_compose::{Schedule, SoePlanner};
use soe_eval::{EvalConfig, ScenarioSet};
use soe_metrics::ScoreRow;
use soe_models::planner::LearnedPlanner;
use soe_scenario::{AgentMode, io};
use soe_sim::{Planner, PlannerError, PlannerInitialization, PlannerInput};
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

/// Bump when anything that changes evaluation results changes (simulator, metrics, features,
/// a planner's inference). 2: PlanTf plans through `PlanTfInference` (`forward`'s function up
/// to float rounding, not its bits).
pub const EVAL_VERSION: u32 = 2;

/// FNV-1a, 64 bit: stable across platforms and releases (std's hashers are not).
pub fn fnv1a(bytes: &[u8], seed: u64) -> u64 {
    let mut h = soe_scenario::hash::Fnv1a::with_seed(seed);
    h.write(bytes);
    h.finish()
}

/// A 128-bit hex key of some bytes (two FNV lanes).
pub fn key_of(bytes: &[u8]) -> String {
    format!("{:016x}{:016x}", fnv1a(bytes, 0), fnv1a(bytes, 0x9e37_79b9_7f4a_7c15))
}

/// `r` is reactive, anything else non-reactive.
pub(crate) fn mode_of(s: &str) -> AgentMode {
    if s == "r" { AgentMode::Reactive } else { AgentMode::NonReactive }
}

/// One trained checkpoint, identified by its model bytes.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Checkpoint {
    /// Display name, e.g. `raster-s1e3` (seed 1, epoch 3).
    pub name: String,
    /// Epoch folder.
    pub dir: PathBuf,
    /// Key of its `model.bpk` bytes.
    pub model_key: String,
}

impl Checkpoint {
    /// Reads the model bytes to key the checkpoint.
    pub fn open(dir: &Path, name: String) -> Result<Self> {
        let f = dir.join("model.bpk");
        let bytes = std::fs::read(&f).with_context(|| format!("{}: cannot read", f.display()))?;
        Ok(Self { name, dir: dir.to_path_buf(), model_key: key_of(&bytes) })
    }
}

/// What is evaluated.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub enum Policy {
    /// A rule-based planner by name (log, idm, pdm).
    Baseline(String),
    /// One checkpoint.
    Single(Checkpoint),
    /// Sequence of Experts.
    Soe {
        /// Experts in schedule index order.
        experts: Vec<Checkpoint>,
        /// Schedule.
        schedule: Schedule,
    },
}

impl Policy {
    /// A readable name: `pdm`, `raster-s1e3`, `soe[raster-s1e3,raster-s2e4]p2`.
    pub fn name(&self) -> String {
        match self {
            Policy::Baseline(n) => n.clone(),
            Policy::Single(c) => c.name.clone(),
            Policy::Soe { experts, schedule } => {
                let e: Vec<&str> = experts.iter().map(|c| c.name.as_str()).collect();
                format!("soe[{}]{}", e.join(","), schedule.tag())
            }
        }
    }

    fn identity(&self) -> String {
        match self {
            Policy::Baseline(n) => format!("baseline:{n}"),
            Policy::Single(c) => format!("model:{}", c.model_key),
            Policy::Soe { experts, schedule } => {
                let e: Vec<&str> = experts.iter().map(|c| c.model_key.as_str()).collect();
                format!("soe:{}:{}", e.join(","), schedule.tag())
            }
        }
    }

    fn build(&self) -> Result<Box<dyn Planner>> {
        let load = |c: &Checkpoint| -> Result<Box<dyn Planner>> {
            Ok(Box::new(LearnedPlanner::load(&c.dir, c.name.clone())?))
        };
        Ok(match self {
            Policy::Baseline(n) => soe_planners::by_name(n)
                .with_context(|| format!("unknown planner '{n}' (log, idm, pdm)"))?,
            Policy::Single(c) => load(c)?,
            Policy::Soe { experts, schedule } => {
                let ps = experts.iter().map(load).collect::<Result<Vec<_>>>()?;
                Box::new(SoePlanner::new(self.name(), ps, schedule.clone())?)
            }
        })
    }
}

/// One evaluation work item.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
pub struct Item {
    /// Policy.
    pub policy: Policy,
    /// Split name.
    pub split: String,
    /// `nr` or `r`.
    pub mode: String,
    /// Also keep the runs' traces (for the report's animations). Not part of the key: traces
    /// are a by-product of the same simulation.
    #[serde(default)]
    pub traces: bool,
}

impl Item {
    /// A new item.
    pub fn new(policy: Policy, split: &str, mode: AgentMode) -> Self {
        Self { policy, split: split.to_string(), mode: mode.short().to_string(), traces: false }
    }

    /// The same item, keeping its traces.
    pub fn with_traces(mut self) -> Self {
        self.traces = true;
        self
    }

    /// The agent mode.
    pub fn agent_mode(&self) -> AgentMode {
        mode_of(&self.mode)
    }

    /// The key, given the world's content hash and the batch size.
    pub fn key(&self, world_hash: &str, batch: usize) -> String {
        key_of(
            format!(
                "eval v{EVAL_VERSION}|{}|{}|{}|{world_hash}|batch {batch}",
                self.policy.identity(),
                self.split,
                self.mode
            )
            .as_bytes(),
        )
    }
}

/// The stored result of one item (deterministic: no timings).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Record {
    /// [`EVAL_VERSION`].
    pub version: u32,
    /// The item's key.
    pub key: String,
    /// Policy name.
    pub policy: String,
    /// Split.
    pub split: String,
    /// Mode.
    pub mode: String,
    /// Per-scenario scores, in scenario file order.
    pub rows: Vec<ScoreRow>,
}

impl Record {
    /// Mean scenario score.
    pub fn mean(&self) -> f64 {
        if self.rows.is_empty() {
            return f64::NAN;
        }
        self.rows.iter().map(|r| r.score).sum::<f64>() / self.rows.len() as f64
    }

    /// Failure-set outcomes.
    pub fn outcomes(&self) -> Vec<soe_compose::Outcome> {
        self.rows
            .iter()
            .map(|r| soe_compose::Outcome {
                id: r.scenario_id.clone(),
                failed: r.sim_failed
                    || r.no_ego_at_fault_collisions < 1.0
                    || r.drivable_area_compliance < 1.0,
                score: r.score,
            })
            .collect()
    }
}

/// Timing of one item's evaluation (kept apart from the record: it is not deterministic).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Timing {
    /// Planner wall time per scenario and step, ms (batched calls divided by the batch size).
    pub ms_per_step: f64,
    /// Wall time of the whole evaluation, s.
    pub seconds: f64,
}

/// Measures the wrapped planner's `plan` calls.
struct Timed {
    inner: Box<dyn Planner>,
    spent: Duration,
    scenario_steps: usize,
}

impl Planner for Timed {
    fn name(&self) -> String {
        self.inner.name()
    }
    fn initialize(&mut self, inits: &[PlannerInitialization<'_>]) -> Vec<Result<(), PlannerError>> {
        self.inner.initialize(inits)
    }
    fn plan(
        &mut self,
        inputs: &[PlannerInput<'_>],
    ) -> Vec<Result<soe_scenario::Trajectory, PlannerError>> {
        let t = Instant::now();
        let out = self.inner.plan(inputs);
        self.spent += t.elapsed();
        self.scenario_steps += inputs.len();
        out
    }
    fn expert_index(&self, iteration: usize) -> Option<u8> {
        self.inner.expert_index(iteration)
    }
}

/// Splits whose files add up to at most this many bytes stay in memory between evaluations
/// (parsing them again for every item would cost more than simulating the smaller ones);
/// larger splits are read from disk a lockstep batch at a time, so that memory stays flat.
pub const RESIDENT_SPLIT_BYTES: u64 = 512 << 20;

/// The store of records and timings under `runs/P/eval`.
#[derive(Debug)]
pub struct Store {
    /// Folder.
    pub dir: PathBuf,
    /// World content hash.
    pub world_hash: String,
    /// Lockstep batch size.
    pub batch: usize,
}

impl Store {
    fn record_path(&self, key: &str) -> PathBuf {
        self.dir.join(format!("{key}.json"))
    }

    /// The traces of an item evaluated with [`Item::traces`].
    pub fn trace_path(&self, item: &Item) -> PathBuf {
        self.dir.join("traces").join(format!("{}.json", item.key(&self.world_hash, self.batch)))
    }

    fn timing_path(&self, key: &str) -> PathBuf {
        self.dir.join("timings").join(format!("{key}.json"))
    }

    /// The stored record of `item`, if any. A record that does not parse or belongs to another
    /// key is an error naming the file (never silently recomputed over).
    pub fn get(&self, item: &Item) -> Result<Option<Record>> {
        let key = item.key(&self.world_hash, self.batch);
        let p = self.record_path(&key);
        if !p.is_file() || (item.traces && !self.trace_path(item).is_file()) {
            return Ok(None);
        }
        let text =
            std::fs::read_to_string(&p).with_context(|| format!("{}: cannot read", p.display()))?;
        let r: Record = serde_json::from_str(&text)
            .with_context(|| format!("{}: not an evaluation record", p.display()))?;
        if r.key != key || r.version != EVAL_VERSION {
            bail!(
                "{}: holds key {} v{}, expected {key} v{EVAL_VERSION}",
                p.display(),
                r.key,
                r.version
            );
        }
        Ok(Some(r))
    }

    /// The stored timing of `item`, if any.
    pub fn timing(&self, item: &Item) -> Option<Timing> {
        let p = self.timing_path(&item.key(&self.world_hash, self.batch));
        serde_json::from_str(&std::fs::read_to_string(p).ok()?).ok()
    }

    /// Evaluates `item` on `data` and stores the record and timing (each written atomically).
    pub fn evaluate(&self, item: &Item, data: &ScenarioSet) -> Result<Record> {
        let key = item.key(&self.world_hash, self.batch);
        let t0 = Instant::now();
        let mut planner =
            Timed { inner: item.policy.build()?, spent: Duration::ZERO, scenario_steps: 0 };
        let cfg = EvalConfig { batch: self.batch, ..EvalConfig::nuplan(item.agent_mode()) };
        let name = item.policy.name();
        // Each lockstep batch is simulated, scored and reduced to its rows (and traces) before
        // the next, so an evaluation holds one batch of logs, whatever the split's size.
        let mut rows = Vec::with_capacity(data.len());
        let mut traces = Vec::new();
        soe_eval::evaluate_batches(&mut planner, data, &cfg, |b| -> Result<()> {
            rows.extend(b.scores.iter().map(ScoreRow::from));
            if item.traces {
                traces.extend(b.logs.iter().map(|l| soe_report::trace::Trace::from_log(l, &name)));
            }
            Ok(())
        })?;
        if item.traces {
            // Written before the record, so that a record on disk implies its traces.
            let set = soe_report::trace::TraceSet {
                version: soe_report::trace::TRACE_VERSION,
                policy: name.clone(),
                split: item.split.clone(),
                traces,
            };
            let tp = self.trace_path(item);
            io::write_atomic(&tp, serde_json::to_string(&set)?.as_bytes())
                .with_context(|| format!("{}: cannot write", tp.display()))?;
        }
        let record = Record {
            version: EVAL_VERSION,
            key: key.clone(),
            policy: name,
            split: item.split.clone(),
            mode: item.mode.clone(),
            rows,
        };
        let timing = Timing {
            ms_per_step: 1e3 * planner.spent.as_secs_f64() / planner.scenario_steps.max(1) as f64,
            seconds: t0.elapsed().as_secs_f64(),
        };
        let p = self.record_path(&key);
        let json = serde_json::to_string(&record)?;
        io::write_atomic(&p, json.as_bytes())
            .with_context(|| format!("{}: cannot write", p.display()))?;
        // Use what a resumed run would read: serde_json's default float parser can land one
        // ulp away from the printed value, and results must not depend on which run computed.
        let record: Record = serde_json::from_str(&json)?;
        let tp = self.timing_path(&key);
        io::write_atomic(&tp, serde_json::to_string(&timing)?.as_bytes())
            .with_context(|| format!("{}: cannot write", tp.display()))?;
        Ok(record)
    }
}
