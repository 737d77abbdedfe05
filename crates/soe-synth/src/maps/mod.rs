//! Procedural maps: multi-lane roads (straight or curved, with bays, merges and mid-block
//! crosswalks) and signalised four-way and T intersections, built from a seed-drawn spec.
//!
//! A [`SynthMap`] is the scenario-format [`Map`] plus what the world needs to run traffic on
//! it and what the families need to set situations up (entries, crosswalk walking lines,
//! bays, signal groups, the arms of a junction). Everything is built through [`MapBuilder`],
//! which keeps the lane graph symmetric and derives the roadblock graph from it.

pub mod check;
pub mod geom;
pub mod junction;
pub mod road;

use crate::SynthError;
use crate::config::Shift;
use crate::rng::Rng;
use soe_scenario::geometry::Point;
use soe_scenario::{
    Crosswalk, Intersection, IntersectionType, Lane, LaneConnector, LaneId, Map, ObjectId, Polygon,
    Roadblock, RoadblockId, StopLine, StopLineType, TurnType,
};
use std::collections::BTreeMap;

/// Roadblocks with ids from here on are pickup/drop-off (PUDO) areas: the road section
/// beside a bay, the bay lane included. soe-scenario has no PUDO layer yet, so this id range
/// is the record of it (see docs/synth.md).
pub const PUDO_ROADBLOCK_BASE: RoadblockId = 9000;

/// Whether a roadblock id marks a pickup/drop-off area.
pub fn is_pudo_roadblock(id: RoadblockId) -> bool {
    id >= PUDO_ROADBLOCK_BASE
}

/// A crosswalk with the line pedestrians walk along (from one kerb to the other).
#[derive(Debug, Clone, PartialEq)]
pub struct CrosswalkMeta {
    /// Crosswalk id in the map.
    pub id: ObjectId,
    /// Outline.
    pub polygon: Polygon,
    /// Walking line start (on the sidewalk).
    pub a: Point,
    /// Walking line end (on the opposite sidewalk).
    pub b: Point,
    /// Signal group during whose green pedestrians may start; `None` = unsignalised (zebra).
    pub walk_group: Option<u32>,
    /// Direction along the sidewalk pedestrians come from and leave to (away from a
    /// junction); `None`: either way.
    pub outward: Option<Point>,
}

/// A bay beside the road: parked cars stand in it, pickups and drop-offs happen at it.
#[derive(Debug, Clone, PartialEq)]
pub struct BayMeta {
    /// The bay lane.
    pub lane: LaneId,
    /// The road lane next to it.
    pub curb_lane: LaneId,
    /// Whether it is a pickup/drop-off area (its roadblock is in the PUDO id range).
    pub pudo: bool,
}

/// One arm of a junction.
#[derive(Debug, Clone, PartialEq)]
pub struct ArmMeta {
    /// Direction from the centre outwards, rad.
    pub angle: f64,
    /// Approach lanes (towards the centre), left to right.
    pub approach: Vec<LaneId>,
    /// Exit lanes (away from the centre), left to right.
    pub exit: Vec<LaneId>,
    /// Signal group of the approach.
    pub group: u32,
    /// Speed limit, m/s.
    pub limit: f64,
}

/// One movement through a junction: a connector from an approach lane to an exit lane.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Movement {
    /// Arm index of the approach.
    pub from_arm: usize,
    /// Arm index of the exit.
    pub to_arm: usize,
    /// Turn type.
    pub turn: TurnType,
    /// Approach lane.
    pub from_lane: LaneId,
    /// The connector.
    pub connector: LaneId,
    /// Exit lane.
    pub to_lane: LaneId,
}

/// Layout-specific facts.
#[derive(Debug, Clone, PartialEq)]
pub enum Layout {
    /// A road.
    Road {
        /// Forward lanes of every section, left to right (bay lanes excluded).
        forward: Vec<Vec<LaneId>>,
        /// Oncoming lanes, left to right (in their driving direction).
        oncoming: Vec<LaneId>,
        /// The on-ramp lane, if the road has a merge.
        ramp: Option<LaneId>,
    },
    /// A signalised junction centred at the origin.
    Junction {
        /// Its arms.
        arms: Vec<ArmMeta>,
        /// Its movements.
        movements: Vec<Movement>,
    },
}

/// A generated map with the metadata the world and the families use.
#[derive(Debug, Clone, PartialEq)]
pub struct SynthMap {
    /// The map as it goes into the scenario.
    pub map: Map,
    /// Layout facts.
    pub layout: Layout,
    /// Lanes where traffic enters the map.
    pub entries: Vec<LaneId>,
    /// Crosswalks with walking lines.
    pub crosswalks: Vec<CrosswalkMeta>,
    /// Sidewalk lines (pedestrians stroll along them).
    pub sidewalks: Vec<Vec<Point>>,
    /// Bays.
    pub bays: Vec<BayMeta>,
    /// Explicit yield relations (yielding connector, segment it yields to), e.g. merges.
    pub yields: Vec<(LaneId, LaneId)>,
}

/// Builds a [`Map`] with fresh ids, symmetric lane links and derived roadblock links.
#[derive(Debug)]
pub struct MapBuilder {
    map: Map,
    next_lane: LaneId,
    next_rb: RoadblockId,
    next_pudo: RoadblockId,
    next_object: ObjectId,
    where_is: BTreeMap<LaneId, (bool, usize)>,
    rb_index: BTreeMap<RoadblockId, usize>,
}

/// Geometry of one lane: centreline and boundaries in driving direction.
#[derive(Debug, Clone, PartialEq)]
pub struct LaneGeom {
    /// Centreline.
    pub center: Vec<Point>,
    /// Left boundary.
    pub left: Vec<Point>,
    /// Right boundary.
    pub right: Vec<Point>,
}

impl MapBuilder {
    /// An empty map called `name`.
    pub fn new(name: &str) -> Self {
        Self {
            map: Map { name: name.to_string(), ..Map::default() },
            next_lane: 1,
            next_rb: 100,
            next_pudo: PUDO_ROADBLOCK_BASE,
            next_object: 1,
            where_is: BTreeMap::new(),
            rb_index: BTreeMap::new(),
        }
    }

    fn push_roadblock(&mut self, id: RoadblockId, is_connector: bool) -> RoadblockId {
        self.rb_index.insert(id, self.map.roadblocks.len());
        self.map.roadblocks.push(Roadblock {
            id,
            is_connector,
            lanes: vec![],
            successors: vec![],
            predecessors: vec![],
        });
        id
    }

    /// A new roadblock (`is_connector` for a roadblock connector).
    pub fn roadblock(&mut self, is_connector: bool) -> RoadblockId {
        let id = self.next_rb;
        self.next_rb += 1;
        self.push_roadblock(id, is_connector)
    }

    /// A new roadblock in the pickup/drop-off id range.
    pub fn pudo_roadblock(&mut self) -> RoadblockId {
        let id = self.next_pudo;
        self.next_pudo += 1;
        self.push_roadblock(id, false)
    }

    fn add_to_roadblock(&mut self, rb: RoadblockId, id: LaneId) -> Result<(), SynthError> {
        let i = *self
            .rb_index
            .get(&rb)
            .ok_or_else(|| SynthError::Map(format!("roadblock {rb} does not exist")))?;
        self.map.roadblocks[i].lanes.push(id);
        Ok(())
    }

    /// Adds a lane to roadblock `rb`.
    pub fn lane(
        &mut self,
        rb: RoadblockId,
        g: LaneGeom,
        speed_limit: Option<f64>,
    ) -> Result<LaneId, SynthError> {
        let id = self.next_lane;
        self.next_lane += 1;
        self.add_to_roadblock(rb, id)?;
        self.where_is.insert(id, (false, self.map.lanes.len()));
        self.map.lanes.push(Lane {
            id,
            roadblock: rb,
            centerline: g.center,
            left_boundary: g.left,
            right_boundary: g.right,
            speed_limit,
            successors: vec![],
            predecessors: vec![],
            left_neighbor: None,
            right_neighbor: None,
        });
        Ok(id)
    }

    /// Adds a lane connector to roadblock connector `rb`.
    #[allow(clippy::too_many_arguments)]
    pub fn connector(
        &mut self,
        rb: RoadblockId,
        g: LaneGeom,
        speed_limit: Option<f64>,
        turn_type: TurnType,
        signal_group: Option<u32>,
        stop_lines: Vec<ObjectId>,
        intersection: Option<ObjectId>,
    ) -> Result<LaneId, SynthError> {
        let id = self.next_lane;
        self.next_lane += 1;
        self.add_to_roadblock(rb, id)?;
        self.where_is.insert(id, (true, self.map.lane_connectors.len()));
        self.map.lane_connectors.push(LaneConnector {
            id,
            roadblock: rb,
            centerline: g.center,
            left_boundary: g.left,
            right_boundary: g.right,
            speed_limit,
            successors: vec![],
            predecessors: vec![],
            turn_type,
            has_traffic_light: signal_group.is_some(),
            signal_group,
            stop_lines,
            intersection,
        });
        Ok(id)
    }

    fn links_mut(
        &mut self,
        id: LaneId,
    ) -> Result<(&mut Vec<LaneId>, &mut Vec<LaneId>), SynthError> {
        let (is_conn, i) = *self
            .where_is
            .get(&id)
            .ok_or_else(|| SynthError::Map(format!("lane {id} does not exist")))?;
        Ok(if is_conn {
            let c = &mut self.map.lane_connectors[i];
            (&mut c.successors, &mut c.predecessors)
        } else {
            let l = &mut self.map.lanes[i];
            (&mut l.successors, &mut l.predecessors)
        })
    }

    /// Links `from` to `to` both ways (successor and predecessor).
    pub fn link(&mut self, from: LaneId, to: LaneId) -> Result<(), SynthError> {
        let (succ, _) = self.links_mut(from)?;
        if !succ.contains(&to) {
            succ.push(to);
        }
        let (_, pred) = self.links_mut(to)?;
        if !pred.contains(&from) {
            pred.push(from);
        }
        Ok(())
    }

    /// Makes `left` the left neighbour of `right` and `right` the right neighbour of `left`.
    pub fn neighbours(&mut self, left: LaneId, right: LaneId) -> Result<(), SynthError> {
        let get = |b: &Self, id: LaneId| match b.where_is.get(&id) {
            Some((false, i)) => Ok(*i),
            _ => Err(SynthError::Map(format!("neighbour {id} is not a lane"))),
        };
        let (li, ri) = (get(self, left)?, get(self, right)?);
        self.map.lanes[li].right_neighbor = Some(right);
        self.map.lanes[ri].left_neighbor = Some(left);
        Ok(())
    }

    fn object_id(&mut self) -> ObjectId {
        let id = self.next_object;
        self.next_object += 1;
        id
    }

    /// Adds a crosswalk.
    pub fn crosswalk(&mut self, polygon: Polygon) -> ObjectId {
        let id = self.object_id();
        self.map.crosswalks.push(Crosswalk { id, polygon });
        id
    }

    /// Adds a stop line.
    pub fn stop_line(&mut self, kind: StopLineType, polygon: Polygon) -> ObjectId {
        let id = self.object_id();
        self.map.stop_lines.push(StopLine { id, kind, polygon });
        id
    }

    /// Adds an intersection polygon.
    pub fn intersection(&mut self, kind: IntersectionType, polygon: Polygon) -> ObjectId {
        let id = self.object_id();
        self.map.intersections.push(Intersection { id, kind, polygon });
        id
    }

    /// Adds a drivable-area polygon.
    pub fn drivable(&mut self, polygon: Polygon) {
        self.map.drivable_area.push(polygon);
    }

    /// The finished map: roadblock successors and predecessors derived from the lane links.
    pub fn finish(mut self) -> Map {
        let rb_of: BTreeMap<LaneId, RoadblockId> =
            self.map.lanes_and_connectors().map(|(_, l)| (l.id(), l.roadblock())).collect();
        let mut edges: Vec<(RoadblockId, RoadblockId)> = Vec::new();
        for (id, succ) in self.map.lanes_and_connectors().map(|(_, l)| (l.id(), l.successors())) {
            for s in succ {
                if let (Some(a), Some(b)) = (rb_of.get(&id), rb_of.get(s)) {
                    if a != b {
                        edges.push((*a, *b));
                    }
                }
            }
        }
        edges.sort_unstable();
        edges.dedup();
        for (a, b) in edges {
            if let Some(&i) = self.rb_index.get(&a) {
                self.map.roadblocks[i].successors.push(b);
            }
            if let Some(&j) = self.rb_index.get(&b) {
                self.map.roadblocks[j].predecessors.push(a);
            }
        }
        self.map
    }
}

/// A standard speed limit (30..80 km/h steps) in `[lo, hi]` m/s, plus the shift.
pub fn speed_limit(rng: &mut Rng, shift: &Shift, lo: f64, hi: f64) -> f64 {
    let steps = [8.33, 11.11, 13.89, 16.67, 19.44, 22.22];
    let ok: Vec<f64> =
        steps.iter().copied().filter(|v| *v >= lo - 0.01 && *v <= hi + 0.01).collect();
    let base = rng.choose(&ok).copied().unwrap_or(lo);
    base + shift.speed_limit_delta
}

/// A lane width (3.4-3.8 m) plus the shift.
pub fn lane_width(rng: &mut Rng, shift: &Shift) -> f64 {
    rng.range(3.4, 3.8) + shift.lane_width_delta
}

/// A random map: a road with random features or a junction, as the families draw them.
pub fn random_map(rng: &mut Rng, shift: &Shift) -> Result<SynthMap, SynthError> {
    if rng.chance(0.5) {
        let o = road::RoadOpts {
            fwd: (1, 4),
            bwd: (0, 3),
            length: rng.range(600.0, 950.0),
            curvy: *rng
                .choose(&[
                    road::Curvy::Straight,
                    road::Curvy::Gentle,
                    road::Curvy::Sharp { r_lo: 45.0, r_hi: 100.0 },
                ])
                .unwrap_or(&road::Curvy::Gentle),
            limit: (8.3, 22.2),
            slow_zone: None,
            bay: rng.chance(0.4).then(|| rng.chance(0.5)),
            crosswalk: rng.chance(0.4),
            merge: rng.chance(0.4),
        };
        road::build_road(&road::random_road_spec(rng, shift, &o, "synth_road"))
    } else {
        let o = junction::JunctionOpts {
            four_way: rng.chance(0.6),
            lanes: (1, 3),
            ego_lanes: None,
            crosswalk_p: 0.6,
        };
        junction::build_junction(&junction::random_junction_spec(rng, shift, &o, "synth_junction"))
    }
}

/// A closed ring from a left edge and a right edge given in the same direction.
pub fn ring(left: &[Point], right: &[Point]) -> Polygon {
    let mut p: Polygon = left.to_vec();
    p.extend(right.iter().rev());
    p
}
