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

/// A lane or a lane connector, borrowed: what the two layers share, for code that treats them
/// alike (the index's segments, the validator's checks, the map writers).
#[derive(Debug, Clone, Copy, PartialEq)]
pub enum LaneRef<'a> {
    /// An element of [`Map::lanes`].
    Lane(&'a Lane),
    /// An element of [`Map::lane_connectors`].
    Connector(&'a LaneConnector),
}

impl<'a> LaneRef<'a> {
    /// Whether it is a lane connector.
    pub fn is_connector(self) -> bool {
        matches!(self, Self::Connector(_))
    }
    /// The field of [`Map`] it is in: `lanes` or `lane_connectors`.
    pub fn layer(self) -> &'static str {
        match self {
            Self::Lane(_) => "lanes",
            Self::Connector(_) => "lane_connectors",
        }
    }
    /// Unique id among lanes and lane connectors.
    pub fn id(self) -> LaneId {
        match self {
            Self::Lane(l) => l.id,
            Self::Connector(l) => l.id,
        }
    }
    /// Its roadblock (or roadblock connector).
    pub fn roadblock(self) -> RoadblockId {
        match self {
            Self::Lane(l) => l.roadblock,
            Self::Connector(l) => l.roadblock,
        }
    }
    /// Centreline in driving direction.
    pub fn centerline(self) -> &'a [Point] {
        match self {
            Self::Lane(l) => &l.centerline,
            Self::Connector(l) => &l.centerline,
        }
    }
    /// Left boundary in driving direction.
    pub fn left_boundary(self) -> &'a [Point] {
        match self {
            Self::Lane(l) => &l.left_boundary,
            Self::Connector(l) => &l.left_boundary,
        }
    }
    /// Right boundary in driving direction.
    pub fn right_boundary(self) -> &'a [Point] {
        match self {
            Self::Lane(l) => &l.right_boundary,
            Self::Connector(l) => &l.right_boundary,
        }
    }
    /// Speed limit in m/s, if any.
    pub fn speed_limit(self) -> Option<f64> {
        match self {
            Self::Lane(l) => l.speed_limit,
            Self::Connector(l) => l.speed_limit,
        }
    }
    /// Outgoing edges.
    pub fn successors(self) -> &'a [LaneId] {
        match self {
            Self::Lane(l) => &l.successors,
            Self::Connector(l) => &l.successors,
        }
    }
    /// Incoming edges.
    pub fn predecessors(self) -> &'a [LaneId] {
        match self {
            Self::Lane(l) => &l.predecessors,
            Self::Connector(l) => &l.predecessors,
        }
    }
}

impl Map {
    /// Every lane, then every lane connector (the order of `MapIndex` segments), each with its
    /// index in its own layer.
    pub fn lanes_and_connectors(&self) -> impl Iterator<Item = (usize, LaneRef<'_>)> + '_ {
        let lanes = self.lanes.iter().enumerate().map(|(i, l)| (i, LaneRef::Lane(l)));
        lanes
            .chain(self.lane_connectors.iter().enumerate().map(|(i, l)| (i, LaneRef::Connector(l))))
    }

    /// The geometry and speed limit of every lane, then every lane connector, mutably (to
    /// move, round or rescale a map).
    pub fn lanes_and_connectors_mut(&mut self) -> impl Iterator<Item = LaneMut<'_>> + '_ {
        let lanes = self.lanes.iter_mut().map(|l| LaneMut {
            centerline: &mut l.centerline,
            left_boundary: &mut l.left_boundary,
            right_boundary: &mut l.right_boundary,
            speed_limit: &mut l.speed_limit,
        });
        lanes.chain(self.lane_connectors.iter_mut().map(|l| LaneMut {
            centerline: &mut l.centerline,
            left_boundary: &mut l.left_boundary,
            right_boundary: &mut l.right_boundary,
            speed_limit: &mut l.speed_limit,
        }))
    }
}

/// The fields a lane and a lane connector share that a map transform changes.
#[derive(Debug)]
pub struct LaneMut<'a> {
    /// Centreline.
    pub centerline: &'a mut Vec<Point>,
    /// Left boundary.
    pub left_boundary: &'a mut Vec<Point>,
    /// Right boundary.
    pub right_boundary: &'a mut Vec<Point>,
    /// Speed limit, m/s.
    pub speed_limit: &'a mut Option<f64>,
}
