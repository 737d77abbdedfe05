//! What the simulator writes and the metrics read: one record per simulated iteration.

use crate::geometry::Pose;
use crate::map::LaneId;
use crate::scenario::{AgentType, EgoState, LightStatus, ScenarioType};
use crate::vehicle::VehicleParameters;
use serde::{Deserialize, Serialize};

/// The current SimLog format version. Version 2 records the ego's [`VehicleParameters`];
/// version 1 logs (no `vehicle` field) are still read, as nuPlan's Pacifica, which was the
/// only ego they could have been simulated with.
pub const SIMLOG_FORMAT_VERSION: u32 = 2;

/// The SimLog format versions this build reads.
pub const SIMLOG_VERSIONS_READ: [u32; 2] = [1, 2];

/// One pose of a planned trajectory (rear axle) at an absolute time.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrajectoryPoint {
    /// Time stamp, microseconds.
    pub timestamp_us: i64,
    /// Rear-axle pose.
    pub pose: Pose,
}

/// A planned trajectory: rear-axle poses with strictly increasing time stamps.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct Trajectory {
    /// The poses, the first at the planning time.
    pub points: Vec<TrajectoryPoint>,
}

impl Trajectory {
    /// Duration covered, seconds.
    pub fn duration_s(&self) -> f64 {
        match (self.points.first(), self.points.last()) {
            (Some(a), Some(b)) => (b.timestamp_us - a.timestamp_us) as f64 * 1e-6,
            _ => 0.0,
        }
    }
}

/// An object as observed by the ego at one iteration (log replay or reactive agent).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ObservedAgent {
    /// Track token.
    pub track_id: u32,
    /// Object type.
    pub agent_type: AgentType,
    /// Box centre pose.
    pub pose: Pose,
    /// Box length.
    pub length: f64,
    /// Box width.
    pub width: f64,
    /// Global velocity x.
    pub vx: f64,
    /// Global velocity y.
    pub vy: f64,
}

impl ObservedAgent {
    /// Speed magnitude.
    pub fn speed(&self) -> f64 {
        self.vx.hypot(self.vy)
    }
}

/// Observation mode of the agents.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum AgentMode {
    /// Log replay of every tracked object (CLS-NR).
    NonReactive,
    /// IDM vehicles plus log-replayed open-loop objects (CLS-R).
    Reactive,
}

impl AgentMode {
    /// Short name used on the command line and in file names.
    pub fn short(&self) -> &'static str {
        match self {
            Self::NonReactive => "nr",
            Self::Reactive => "r",
        }
    }
}

/// One simulated iteration.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimStep {
    /// Iteration index from 0.
    pub iteration: usize,
    /// Ego state at this iteration.
    pub ego: EgoState,
    /// Agents observed at this iteration.
    pub agents: Vec<ObservedAgent>,
    /// Traffic-light statuses at this iteration.
    pub traffic_lights: Vec<(LaneId, LightStatus)>,
    /// The trajectory the planner returned at this iteration.
    pub trajectory: Option<Trajectory>,
    /// Which expert planned this step (SoE); `None` for single planners.
    #[serde(default)]
    pub expert_index: Option<u8>,
}

/// Why a simulation stopped early.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SimFailure {
    /// Iteration at which it happened.
    pub iteration: usize,
    /// Human-readable reason (planner error, panic message, non-finite output...).
    pub reason: String,
}

/// The record of one closed-loop simulation (nuPlan's `SimulationHistory`, N-1 samples).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, try_from = "SimLogRepr")]
pub struct SimLog {
    /// Format version: [`SIMLOG_FORMAT_VERSION`] when written by this build (1 for a loaded
    /// version-1 log).
    pub format_version: u32,
    /// Scenario id.
    pub scenario_id: String,
    /// Scenario type.
    pub scenario_type: ScenarioType,
    /// Planner name.
    pub planner: String,
    /// Agent mode.
    pub mode: AgentMode,
    /// The ego vehicle simulated (`SimConfig`'s); every metric, the report and the features
    /// measure the ego with it. The Pacifica for a version-1 log.
    pub vehicle: VehicleParameters,
    /// One entry per simulated iteration 0..N-2.
    pub steps: Vec<SimStep>,
    /// Set when the planner failed and the scenario ended early.
    pub failure: Option<SimFailure>,
}

/// The SimLog as read, before the version decides what `vehicle` may be.
#[derive(Deserialize)]
#[serde(deny_unknown_fields, rename = "SimLog")]
struct SimLogRepr {
    format_version: u32,
    scenario_id: String,
    scenario_type: ScenarioType,
    planner: String,
    mode: AgentMode,
    #[serde(default, deserialize_with = "present")]
    vehicle: Option<VehicleParameters>,
    steps: Vec<SimStep>,
    failure: Option<SimFailure>,
}

/// A `vehicle` written as a plain struct (not `Some(..)`), `None` only when absent.
fn present<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Option<VehicleParameters>, D::Error> {
    VehicleParameters::deserialize(d).map(Some)
}

impl TryFrom<SimLogRepr> for SimLog {
    type Error = String;

    fn try_from(r: SimLogRepr) -> Result<Self, String> {
        let vehicle = match (r.format_version, r.vehicle) {
            (1, None) => VehicleParameters::pacifica(),
            (1, Some(_)) => {
                return Err("a version-1 SimLog has no `vehicle` field (version 2 has)".into());
            }
            (2, Some(v)) => v,
            (2, None) => return Err("missing field `vehicle` (required from version 2)".into()),
            (v, _) => return Err(unsupported_version(v)),
        };
        if let Some(p) = vehicle.problem() {
            return Err(p);
        }
        Ok(Self {
            format_version: r.format_version,
            scenario_id: r.scenario_id,
            scenario_type: r.scenario_type,
            planner: r.planner,
            mode: r.mode,
            vehicle,
            steps: r.steps,
            failure: r.failure,
        })
    }
}

/// The message for a SimLog version this build does not read.
pub(crate) fn unsupported_version(v: u32) -> String {
    format!(
        "SimLog format_version {v} is not supported (this build reads {})",
        SIMLOG_VERSIONS_READ.map(|v| v.to_string()).join(" and ")
    )
}

impl crate::scenario::Scenario {
    /// Every object observed in the log at `log_index`, in track order (what non-reactive
    /// replay shows the ego; nuPlan's `TracksObservation` has no radius filter).
    pub fn observed_at(&self, log_index: usize) -> Vec<ObservedAgent> {
        self.agents
            .iter()
            .filter_map(|t| {
                let s = t.states.get(log_index).copied().flatten()?;
                Some(ObservedAgent {
                    track_id: t.id,
                    agent_type: t.agent_type,
                    pose: s.pose(),
                    length: t.length,
                    width: t.width,
                    vx: s.vx,
                    vy: s.vy,
                })
            })
            .collect()
    }
}
