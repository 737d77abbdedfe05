//! The map: lanes, lane connectors, roadblocks, crosswalks, stop lines, intersections and the
//! drivable area, with nuPlan's layer semantics (`SemanticMapLayer`).

use crate::geometry::Point;
use serde::{Deserialize, Serialize};

/// Identifier of a lane or lane connector (one id space, as nuPlan's lane/connector ids are
/// distinct strings in one map).
pub type LaneId = u32;
/// Identifier of a roadblock or roadblock connector.
pub type RoadblockId = u32;
/// Identifier of a crosswalk, stop line or intersection (one space per layer).
pub type ObjectId = u32;

/// A polygon ring, counter-clockwise or clockwise, without the closing vertex.
pub type Polygon = Vec<Point>;

/// Turn type of a lane connector (nuPlan `LaneConnector.turn_type`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum TurnType {
    /// Straight through.
    #[default]
    Straight,
    /// Left turn.
    Left,
    /// Right turn.
    Right,
    /// U-turn.
    UTurn,
    /// Not known.
    Unknown,
}

/// Stop line type (nuPlan `StopLineType`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum StopLineType {
    /// Before a pedestrian crossing.
    PedCrossing,
    /// At a stop sign.
    StopSign,
    /// At a traffic light.
    #[default]
    TrafficLight,
    /// Turn stop.
    TurnStop,
    /// Yield line.
    Yield,
    /// Not known.
    Unknown,
}

/// Intersection type (nuPlan `IntersectionType`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize, Default)]
#[serde(rename_all = "snake_case")]
pub enum IntersectionType {
    /// Plain intersection.
    #[default]
    Default,
    /// Signalised.
    TrafficLight,
    /// Stop-sign controlled.
    StopSign,
    /// Lane branch.
    LaneBranch,
    /// Lane merge.
    LaneMerge,
    /// Pass-through.
    PassThrough,
}

/// A lane (nuPlan LANE layer): a centreline (baseline path) between two boundaries.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Lane {
    /// Unique id among lanes and lane connectors.
    pub id: LaneId,
    /// The roadblock (lane group) this lane belongs to.
    pub roadblock: RoadblockId,
    /// Centreline, in driving direction, at least two distinct points.
    pub centerline: Vec<Point>,
    /// Left boundary in driving direction.
    pub left_boundary: Vec<Point>,
    /// Right boundary in driving direction.
    pub right_boundary: Vec<Point>,
    /// Speed limit in m/s; `None` when the map has none (no speed violation is then possible).
    #[serde(default)]
    pub speed_limit: Option<f64>,
    /// Lanes or connectors that continue this lane (outgoing edges).
    #[serde(default)]
    pub successors: Vec<LaneId>,
    /// Lanes or connectors that lead into this lane (incoming edges).
    #[serde(default)]
    pub predecessors: Vec<LaneId>,
    /// Adjacent lane to the left, same direction.
    #[serde(default)]
    pub left_neighbor: Option<LaneId>,
    /// Adjacent lane to the right, same direction.
    #[serde(default)]
    pub right_neighbor: Option<LaneId>,
}

/// A lane connector (nuPlan LANE_CONNECTOR layer): a lane through an intersection.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LaneConnector {
    /// Unique id among lanes and lane connectors; traffic-light states are keyed by it.
    pub id: LaneId,
    /// The roadblock connector this connector belongs to.
    pub roadblock: RoadblockId,
    /// Centreline in driving direction.
    pub centerline: Vec<Point>,
    /// Left boundary in driving direction.
    pub left_boundary: Vec<Point>,
    /// Right boundary in driving direction.
    pub right_boundary: Vec<Point>,
    /// Speed limit in m/s, if any.
    #[serde(default)]
    pub speed_limit: Option<f64>,
    /// Outgoing edges.
    #[serde(default)]
    pub successors: Vec<LaneId>,
    /// Incoming edges.
    #[serde(default)]
    pub predecessors: Vec<LaneId>,
    /// Turn type.
    #[serde(default)]
    pub turn_type: TurnType,
    /// Whether a traffic light controls this connector (nuPlan `has_traffic_lights`).
    #[serde(default)]
    pub has_traffic_light: bool,
    /// Signal group: connectors of one group always show the same light (informational).
    #[serde(default)]
    pub signal_group: Option<u32>,
    /// Stop lines at the connector's entry.
    #[serde(default)]
    pub stop_lines: Vec<ObjectId>,
    /// The intersection the connector crosses.
    #[serde(default)]
    pub intersection: Option<ObjectId>,
}

/// A roadblock (lane group) or roadblock connector: the unit of nuPlan routes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Roadblock {
    /// Unique roadblock id.
    pub id: RoadblockId,
    /// `true` for a roadblock connector (inside an intersection).
    #[serde(default)]
    pub is_connector: bool,
    /// Member lanes (or connectors), ordered left to right where that applies.
    pub lanes: Vec<LaneId>,
    /// Roadblocks that follow this one.
    #[serde(default)]
    pub successors: Vec<RoadblockId>,
    /// Roadblocks that precede this one.
    #[serde(default)]
    pub predecessors: Vec<RoadblockId>,
}

/// A crosswalk polygon.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Crosswalk {
    /// Unique id.
    pub id: ObjectId,
    /// Outline.
    pub polygon: Polygon,
}

/// A stop line polygon.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct StopLine {
    /// Unique id.
    pub id: ObjectId,
    /// Kind of stop line.
    #[serde(default)]
    pub kind: StopLineType,
    /// Outline.
    pub polygon: Polygon,
}

/// An intersection polygon.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Intersection {
    /// Unique id.
    pub id: ObjectId,
    /// Kind.
    #[serde(default)]
    pub kind: IntersectionType,
    /// Outline.
    pub polygon: Polygon,
}

/// A whole map.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize, Default)]
#[serde(deny_unknown_fields)]
pub struct Map {
    /// Map name (e.g. the synthetic layout or the city).
    pub name: String,
    /// LANE layer.
    #[serde(default)]
    pub lanes: Vec<Lane>,
    /// LANE_CONNECTOR layer.
    #[serde(default)]
    pub lane_connectors: Vec<LaneConnector>,
    /// ROADBLOCK and ROADBLOCK_CONNECTOR layers.
    #[serde(default)]
    pub roadblocks: Vec<Roadblock>,
    /// CROSSWALK layer.
    #[serde(default)]
    pub crosswalks: Vec<Crosswalk>,
    /// STOP_LINE layer.
    #[serde(default)]
    pub stop_lines: Vec<StopLine>,
    /// INTERSECTION layer.
    #[serde(default)]
    pub intersections: Vec<Intersection>,
    /// DRIVABLE_AREA layer (roadblocks, roadblock connectors and car parks in nuPlan).
    #[serde(default)]
    pub drivable_area: Vec<Polygon>,
}
