//! A scenario: the map, the expert ego log with its history, agent tracks, traffic lights,
//! route and mission goal, as nuPlan hands them to the simulator.

use crate::geometry::Pose;
use crate::map::{LaneId, Map, RoadblockId};
use serde::{Deserialize, Serialize};

/// The current version of the scenario format (the SimLog has its own,
/// [`crate::SIMLOG_FORMAT_VERSION`]).
pub const FORMAT_VERSION: u32 = 1;

/// The nuPlan log interval (10 Hz) in microseconds.
pub const LOG_INTERVAL_US: i64 = 100_000;

/// The 14 nuPlan challenge scenario types (plus `Other` for imported logs without a tag).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[allow(missing_docs)]
pub enum ScenarioType {
    StartingStraightTrafficLightIntersectionTraversal,
    HighLateralAcceleration,
    ChangingLane,
    HighMagnitudeSpeed,
    LowMagnitudeSpeed,
    StartingLeftTurn,
    StartingRightTurn,
    StoppingWithLead,
    FollowingLaneWithLead,
    NearMultipleVehicles,
    TraversingPickupDropoff,
    BehindLongVehicle,
    WaitingForPedestrianToCross,
    StationaryInTraffic,
    /// Untagged (e.g. an imported real log).
    Other,
}

impl ScenarioType {
    /// All 14 challenge types, in nuPlan's listing order.
    pub const CHALLENGE: [ScenarioType; 14] = [
        Self::StartingStraightTrafficLightIntersectionTraversal,
        Self::HighLateralAcceleration,
        Self::ChangingLane,
        Self::HighMagnitudeSpeed,
        Self::LowMagnitudeSpeed,
        Self::StartingLeftTurn,
        Self::StartingRightTurn,
        Self::StoppingWithLead,
        Self::FollowingLaneWithLead,
        Self::NearMultipleVehicles,
        Self::TraversingPickupDropoff,
        Self::BehindLongVehicle,
        Self::WaitingForPedestrianToCross,
        Self::StationaryInTraffic,
    ];

    /// nuPlan's snake_case name.
    pub fn name(&self) -> &'static str {
        match self {
            Self::StartingStraightTrafficLightIntersectionTraversal => {
                "starting_straight_traffic_light_intersection_traversal"
            }
            Self::HighLateralAcceleration => "high_lateral_acceleration",
            Self::ChangingLane => "changing_lane",
            Self::HighMagnitudeSpeed => "high_magnitude_speed",
            Self::LowMagnitudeSpeed => "low_magnitude_speed",
            Self::StartingLeftTurn => "starting_left_turn",
            Self::StartingRightTurn => "starting_right_turn",
            Self::StoppingWithLead => "stopping_with_lead",
            Self::FollowingLaneWithLead => "following_lane_with_lead",
            Self::NearMultipleVehicles => "near_multiple_vehicles",
            Self::TraversingPickupDropoff => "traversing_pickup_dropoff",
            Self::BehindLongVehicle => "behind_long_vehicle",
            Self::WaitingForPedestrianToCross => "waiting_for_pedestrian_to_cross",
            Self::StationaryInTraffic => "stationary_in_traffic",
            Self::Other => "other",
        }
    }
}

/// Tracked object types (nuPlan `TrackedObjectType`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[allow(missing_docs)]
pub enum AgentType {
    Vehicle,
    Pedestrian,
    Bicycle,
    TrafficCone,
    Barrier,
    CzoneSign,
    GenericObject,
}

impl AgentType {
    /// Whether nuPlan treats it as an `Agent` (moving kind) rather than a static object.
    pub fn is_agent(&self) -> bool {
        matches!(self, Self::Vehicle | Self::Pedestrian | Self::Bicycle)
    }
}

/// Ego state, referenced at the rear axle as in nuPlan's `EgoState`.
///
/// Velocity and acceleration are in the ego body frame (x forward, y left), like nuPlan's
/// `rear_axle_velocity_2d` and `rear_axle_acceleration_2d`.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct EgoState {
    /// Time stamp, microseconds.
    pub timestamp_us: i64,
    /// Rear-axle pose in the map frame.
    pub pose: Pose,
    /// Rear-axle longitudinal velocity, m/s.
    pub vx: f64,
    /// Rear-axle lateral velocity, m/s.
    #[serde(default)]
    pub vy: f64,
    /// Rear-axle longitudinal acceleration, m/s^2.
    #[serde(default)]
    pub ax: f64,
    /// Rear-axle lateral acceleration, m/s^2.
    #[serde(default)]
    pub ay: f64,
    /// Front-wheel steering angle, rad.
    #[serde(default)]
    pub steering_angle: f64,
    /// Steering angle rate, rad/s.
    #[serde(default)]
    pub steering_rate: f64,
    /// Yaw rate, rad/s.
    #[serde(default)]
    pub angular_velocity: f64,
    /// Yaw acceleration, rad/s^2.
    #[serde(default)]
    pub angular_acceleration: f64,
}

impl EgoState {
    /// Speed |v_ra| (nuPlan `dynamic_car_state.speed`).
    pub fn speed(&self) -> f64 {
        self.vx.hypot(self.vy)
    }
    /// Whether every field is finite.
    pub fn is_finite(&self) -> bool {
        self.pose.is_finite()
            && [
                self.vx,
                self.vy,
                self.ax,
                self.ay,
                self.steering_angle,
                self.steering_rate,
                self.angular_velocity,
                self.angular_acceleration,
            ]
            .iter()
            .all(|v| v.is_finite())
    }
}

/// One agent's state at one log step: box centre pose and global velocity.
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AgentState {
    /// Box centre x.
    pub x: f64,
    /// Box centre y.
    pub y: f64,
    /// Box heading.
    pub heading: f64,
    /// Global velocity x.
    #[serde(default)]
    pub vx: f64,
    /// Global velocity y.
    #[serde(default)]
    pub vy: f64,
}

impl AgentState {
    /// Box centre pose.
    pub fn pose(&self) -> Pose {
        Pose::new(self.x, self.y, self.heading)
    }
    /// Speed magnitude.
    pub fn speed(&self) -> f64 {
        self.vx.hypot(self.vy)
    }
    /// Whether every field is finite.
    pub fn is_finite(&self) -> bool {
        [self.x, self.y, self.heading, self.vx, self.vy].iter().all(|v| v.is_finite())
    }
}

/// A tracked object over the whole log; `states[k]` is `None` where it is not observed.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct AgentTrack {
    /// Track token (unique within the scenario).
    pub id: u32,
    /// Object type.
    pub agent_type: AgentType,
    /// Box length, m.
    pub length: f64,
    /// Box width, m.
    pub width: f64,
    /// Box height, m.
    #[serde(default = "default_height")]
    pub height: f64,
    /// One entry per log time stamp.
    pub states: Vec<Option<AgentState>>,
}

fn default_height() -> f64 {
    1.5
}

/// Traffic-light status (nuPlan `TrafficLightStatusType`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
#[allow(missing_docs)]
pub enum LightStatus {
    Green,
    Yellow,
    Red,
    #[default]
    Unknown,
}

/// The light shown to one lane connector over the whole log.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct TrafficLightSeries {
    /// The lane connector the status applies to (nuPlan's `lane_connector_id`).
    pub lane_connector: LaneId,
    /// One status per log time stamp.
    pub states: Vec<LightStatus>,
}

/// The mission route: roadblocks in order (nuPlan's `route_roadblock_ids`) and, where known,
/// the expert's lanes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct Route {
    /// Ordered roadblock (and roadblock-connector) ids.
    pub roadblocks: Vec<RoadblockId>,
    /// Ordered lane or connector ids the expert drives (optional detail).
    #[serde(default)]
    pub lanes: Vec<LaneId>,
}

/// A whole scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Scenario {
    /// Must equal [`FORMAT_VERSION`].
    pub format_version: u32,
    /// Unique scenario token.
    pub id: String,
    /// Scenario type tag.
    pub scenario_type: ScenarioType,
    /// The map.
    pub map: Map,
    /// Log time stamps in microseconds, strictly increasing, nominally 0.1 s apart. Indices
    /// `0..t0_index` are history; `t0_index` is simulation iteration 0.
    pub timestamps_us: Vec<i64>,
    /// Index of iteration 0 in the log (number of history samples).
    pub t0_index: usize,
    /// The expert ego, one state per time stamp.
    pub ego: Vec<EgoState>,
    /// Tracked objects.
    #[serde(default)]
    pub agents: Vec<AgentTrack>,
    /// Traffic lights, per lane connector.
    #[serde(default)]
    pub traffic_lights: Vec<TrafficLightSeries>,
    /// Mission route.
    pub route: Route,
    /// Mission goal (rear-axle pose); may lie beyond the scenario.
    pub mission_goal: Option<Pose>,
}

impl Scenario {
    /// Number of simulation iterations N (log samples from t0 on).
    pub fn num_iterations(&self) -> usize {
        self.timestamps_us.len().saturating_sub(self.t0_index)
    }
    /// The vehicle the expert log was recorded with (nuPlan's `ego_vehicle_parameters`):
    /// the Pacifica for every scenario, as the format has no field for it. What the expert's
    /// rear-axle poses are converted to box centres and footprints with.
    pub fn ego_vehicle_parameters(&self) -> crate::VehicleParameters {
        crate::VehicleParameters::pacifica()
    }
    /// Log index of simulation iteration `i`.
    pub fn log_index(&self, iteration: usize) -> usize {
        self.t0_index + iteration
    }
    /// The light statuses at a log index, as (connector, status) pairs.
    pub fn lights_at(&self, log_index: usize) -> Vec<(LaneId, LightStatus)> {
        self.traffic_lights
            .iter()
            .filter_map(|s| s.states.get(log_index).map(|st| (s.lane_connector, *st)))
            .collect()
    }
}
