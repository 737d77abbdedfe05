//! Sequence of Experts (SoE): alternate trained models in time so that only one runs per step.
//!
//! - [`schedule`]: which expert plans planner call `t` (the paper's period-n schedule, round
//!   robin, explicit sequences), as RON data;
//! - [`planner`]: [`SoePlanner`], a [`soe_sim::Planner`] that runs only the scheduled expert for
//!   the whole lockstep batch and reports its index to the SimLog;
//! - [`select`]: the best epoch of a run by closed-loop score;
//! - [`matrix`]: the m x m score matrix (diagonal = single experts), lambda, theta and the best
//!   pair, with paired bootstrap intervals and a paired permutation test;
//! - [`failure`]: the failure-set table (scenarios both, one or neither expert fails);
//! - [`transfer`]: whether the pair chosen on the selection split holds on held-out scenarios.
#![deny(missing_docs)]

pub mod failure;
pub mod matrix;
pub mod nan;
pub mod planner;
pub mod rng;
pub mod schedule;
pub mod select;
pub mod transfer;

pub use failure::{FailureRow, FailureSets, Outcome, fails};
pub use matrix::{
    Interval, MatrixStats, PairStat, PairedTest, ScoreMatrix, StatsConfig, bootstrap_lambda,
    bootstrap_theta, paired_test,
};
pub use planner::SoePlanner;
pub use schedule::Schedule;
pub use select::{EpochScore, best_epoch};
pub use transfer::{SelectionTransfer, spearman};

/// Errors of this crate: a bad schedule, matrix file or score set, with where and why.
#[derive(Debug, thiserror::Error)]
pub enum ComposeError {
    /// A schedule that cannot be run.
    #[error("schedule: {0}")]
    Schedule(String),
    /// A score matrix file that cannot be used.
    #[error("{file}: {place}: {reason}")]
    Matrix {
        /// The file.
        file: String,
        /// Row/column or element.
        place: String,
        /// What is wrong.
        reason: String,
    },
    /// Per-scenario scores that do not line up.
    #[error("scores: {0}")]
    Scores(String),
}
