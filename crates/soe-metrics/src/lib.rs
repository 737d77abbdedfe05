//! nuPlan's closed-loop score (CLS) and open-loop score as pure functions of a [`SimLog`], its
//! [`Scenario`] and the map index, ported from the devkit's metric code (not its docs) and
//! checked against the devkit's own metric test fixtures (`tests/conformance.rs`).
//!
//! - [`score_scenario`]: the eight CLS metrics, the scenario score and every intermediate;
//!   [`summarize`]: means per scenario type and overall; [`ScoreRow`]: one CSV row.
//! - [`open_loop_score`]: ADE / FDE / AHE / FHE at 3 / 5 / 8 s and the miss-rate gate.
//! - One `pub fn` per metric over plain slices (ego states, agents per sample, per-sample map
//!   facts), so each can be checked on its own with its own thresholds.
//!
//! Every constant lives in [`config`]; `docs/metrics.md` lists each metric, its constants and
//! where we deviate from the devkit, and why.
//!
//! [`SimLog`]: soe_scenario::SimLog
//! [`Scenario`]: soe_scenario::Scenario
#![deny(missing_docs)]

pub mod collision;
pub mod comfort;
pub mod compliance;
pub mod config;
pub mod error;
pub mod mapq;
pub mod openloop;
pub mod progress;
pub mod route;
pub mod savgol;
pub mod score;
pub mod stats;
pub mod ttc;

pub use collision::{CollisionResult, CollisionType, no_ego_at_fault_collisions};
pub use comfort::{ComfortResult, ego_is_comfortable};
pub use compliance::{
    DirectionResult, DrivableResult, SpeedResult, drivable_area_compliance,
    driving_direction_compliance, speed_limit_compliance,
};
pub use config::{MetricConfig, OpenLoopConfig};
pub use error::MetricError;
pub use mapq::MapQuery;
pub use openloop::{OpenLoopScore, OpenLoopVehicles, open_loop_score, open_loop_score_with};
pub use progress::{ProgressResult, ego_progress_along_expert_route};
pub use score::{
    FailureFlags, GroupSummary, ScenarioScore, ScoreDetails, ScoreRow, Summary, score_batch,
    score_scenario, score_scenario_with, summarize,
};
pub use stats::{StatType, Statistic};
pub use ttc::{TtcContext, TtcResult, time_to_collision};
