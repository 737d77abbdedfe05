//! The evaluation loop: lockstep batches through the simulator, each scored and reduced before
//! the next, so an evaluation holds one batch of SimLogs whatever the set's size.

use crate::{EvalError, ScenarioSet};
use soe_metrics::{MetricConfig, ScenarioScore, Summary, score_batch, summarize};
use soe_scenario::{AgentMode, MapIndex, Scenario, SimLog};
use soe_sim::{Episode, Planner, SimConfig, simulate_batch};

/// How to simulate and score.
#[derive(Debug, Clone)]
pub struct EvalConfig {
    /// Simulator settings (agent mode, controller, horizon).
    pub sim: SimConfig,
    /// Metric settings.
    pub metrics: MetricConfig,
    /// Scenarios simulated together in lockstep (one planner call per step for all of them).
    pub batch: usize,
    /// Keep every SimLog in the [`Evaluation`] (memory grows with the set).
    pub keep_logs: bool,
}

impl EvalConfig {
    /// nuPlan's simulator and metrics in `mode`, batches of 64, no logs kept.
    pub fn nuplan(mode: AgentMode) -> Self {
        Self {
            sim: SimConfig::nuplan(mode),
            metrics: MetricConfig::nuplan(),
            batch: 64,
            keep_logs: false,
        }
    }
}

/// What [`evaluate`] returns.
#[derive(Debug, Clone)]
pub struct Evaluation {
    /// One score per scenario, in the set's order; a scenario whose planner failed or
    /// returned an invalid plan is scored 0 with its failure recorded, never dropped.
    pub scores: Vec<ScenarioScore>,
    /// nuPlan's summary: overall and per scenario type.
    pub summary: Summary,
    /// The SimLogs, when [`EvalConfig::keep_logs`] is set.
    pub logs: Vec<SimLog>,
}

/// One simulated and scored batch, as [`evaluate_batches`] hands it over.
#[derive(Debug, Clone, Copy)]
pub struct Batch<'a> {
    /// The scenarios.
    pub scenarios: &'a [Scenario],
    /// Their map indexes.
    pub maps: &'a [MapIndex],
    /// Their SimLogs.
    pub logs: &'a [SimLog],
    /// Their scores.
    pub scores: &'a [ScenarioScore],
}

/// Simulates and scores `set` batch by batch, calling `on_batch` after each (to write logs or
/// keep traces) before the next batch is simulated.
pub fn evaluate_batches<E: From<EvalError>>(
    planner: &mut dyn Planner,
    set: &ScenarioSet,
    cfg: &EvalConfig,
    mut on_batch: impl FnMut(Batch<'_>) -> Result<(), E>,
) -> Result<(), E> {
    set.for_batches(cfg.batch, |scenarios, maps| {
        let eps: Vec<Episode<'_>> =
            scenarios.iter().zip(maps).map(|(scenario, map)| Episode { scenario, map }).collect();
        let logs = simulate_batch(&eps, planner, &cfg.sim);
        let items: Vec<_> =
            logs.iter().zip(scenarios).zip(maps).map(|((l, s), m)| (l, s, m)).collect();
        let scores = score_batch(&items, &cfg.metrics);
        on_batch(Batch { scenarios, maps, logs: &logs, scores: &scores })
    })
}

/// Simulates `set` with `planner` and scores it.
pub fn evaluate(
    planner: &mut dyn Planner,
    set: &ScenarioSet,
    cfg: &EvalConfig,
) -> Result<Evaluation, EvalError> {
    let mut scores = Vec::with_capacity(set.len());
    let mut logs = Vec::new();
    evaluate_batches(planner, set, cfg, |b| -> Result<(), EvalError> {
        scores.extend_from_slice(b.scores);
        if cfg.keep_logs {
            logs.extend_from_slice(b.logs);
        }
        Ok(())
    })?;
    let summary = summarize(&scores);
    Ok(Evaluation { scores, summary, logs })
}
