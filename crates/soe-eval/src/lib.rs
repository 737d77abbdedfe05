//! Scoring a planner closed loop in one call: [`ScenarioSet`] loads scenarios once with their
//! map indexes (or streams a large folder a batch at a time), and [`evaluate`] simulates them
//! in lockstep batches with soe-sim and scores them with soe-metrics (nuPlan's CLS), returning
//! each scenario's [`ScenarioScore`] and the per-type [`Summary`]. The pipeline, `cargo xtask
//! sim` and `eval` go through it, and so can a planner of someone else's.
//!
//! ```
//! use soe_eval::{EvalConfig, ScenarioSet, evaluate};
//! use soe_scenario::{AgentMode, builder};
//!
//! let set = ScenarioSet::from_scenarios(builder::example_set());
//! let mut planner = soe_planners::LogReplayPlanner;
//! let eval = evaluate(&mut planner, &set, &EvalConfig::nuplan(AgentMode::NonReactive))?;
//! assert_eq!(eval.scores.len(), set.len());
//! println!("CLS-NR {:.3}", eval.summary.overall.score);
//! # Ok::<(), soe_eval::EvalError>(())
//! ```
#![deny(missing_docs)]

mod evaluate;
mod set;

pub use evaluate::{Batch, EvalConfig, Evaluation, evaluate, evaluate_batches};
pub use set::{ScenarioSet, load_scenarios};
pub use soe_metrics::{ScenarioScore, Summary};

/// Errors of loading or evaluating a scenario set.
#[derive(Debug, thiserror::Error)]
pub enum EvalError {
    /// A scenario file that does not parse or validate (the error names the file and place).
    #[error(transparent)]
    Format(#[from] soe_scenario::FormatError),
    /// A folder without scenario files.
    #[error("{0}: no .ron scenario files")]
    NoScenarios(std::path::PathBuf),
    /// A file whose size cannot be read.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: std::path::PathBuf,
        /// What failed.
        source: std::io::Error,
    },
}
