//! A spatial index over a map: point-in-layer, nearest lane, proximity queries and the
//! drivable area, answered through R-trees (rstar) instead of linear scans.
//!
//! Lanes and lane connectors are unified as [`Segment`]s (nuPlan's `LaneGraphEdgeMapObject`),
//! addressed by a dense index; ids map to indices through a hash map.

use crate::geometry::{
    Point, Pose, Projection, bounds, cumulative_lengths, distance_to_polygon, interpolate_polyline,
    point_in_polygon, project_on_polyline,
};
use crate::map::{LaneId, LaneRef, Map, ObjectId, Polygon, RoadblockId, TurnType};
use rstar::primitives::{GeomWithData, Line, Rectangle};
use rstar::{AABB, RTree};
use std::collections::HashMap;

/// Dense index of a segment in a [`MapIndex`].
pub type SegIdx = usize;

/// A lane or lane connector with everything the simulator and the metrics ask of it.
#[derive(Debug, Clone)]
pub struct Segment {
    /// Map id.
    pub id: LaneId,
    /// `true` for a lane connector.
    pub is_connector: bool,
    /// Roadblock (connector) id.
    pub roadblock: RoadblockId,
    /// Centreline.
    pub centerline: Vec<Point>,
    /// Cumulative arc length of the centreline.
    pub cum: Vec<f64>,
    /// Lane polygon: left boundary then reversed right boundary.
    pub polygon: Polygon,
    /// Speed limit, m/s.
    pub speed_limit: Option<f64>,
    /// Outgoing segments.
    pub successors: Vec<SegIdx>,
    /// Incoming segments.
    pub predecessors: Vec<SegIdx>,
    /// Left neighbour (lanes only).
    pub left_neighbor: Option<SegIdx>,
    /// Right neighbour (lanes only).
    pub right_neighbor: Option<SegIdx>,
    /// Turn type (connectors).
    pub turn_type: TurnType,
    /// Whether a light controls it (connectors).
    pub has_traffic_light: bool,
    /// Stop-line indices into [`MapIndex::stop_lines`].
    pub stop_lines: Vec<usize>,
}

impl Segment {
    /// Centreline length, m.
    pub fn length(&self) -> f64 {
        self.cum.last().copied().unwrap_or(0.0)
    }
    /// Projects a point on the centreline (shapely `project` semantics).
    pub fn project(&self, p: Point) -> Projection {
        project_on_polyline(&self.centerline, &self.cum, p)
    }
    /// The centreline pose at arc length `s` (clamped).
    pub fn pose_at(&self, s: f64) -> Pose {
        interpolate_polyline(&self.centerline, &self.cum, s)
    }
    /// Whether the lane polygon contains `p`.
    pub fn contains(&self, p: Point) -> bool {
        point_in_polygon(&self.polygon, p)
    }
    /// The baseline heading at the point nearest `p`, from a point 0.5 m further along (as
    /// nuPlan's `get_nearest_pose_from_position`).
    pub fn nearest_pose(&self, p: Point) -> Pose {
        let pr = self.project(p);
        let a = self.pose_at(pr.s);
        let total = self.length();
        let (s0, s1) =
            if pr.s + 0.5 <= total { (pr.s, pr.s + 0.5) } else { ((total - 0.5).max(0.0), total) };
        let (p0, p1) = (self.pose_at(s0).point(), self.pose_at(s1).point());
        let d = p1 - p0;
        Pose::new(a.x, a.y, if d.length_squared() > 0.0 { d.y.atan2(d.x) } else { a.heading })
    }
    /// Signed curvature at arc length `s` from three points 2 m apart (nuPlan's estimate).
    pub fn curvature_at(&self, s: f64) -> f64 {
        let total = self.length();
        let (a, b, c) = if total < 4.0 {
            (0.0, total / 2.0, total)
        } else {
            let s = s.clamp(2.0, total - 2.0);
            (s - 2.0, s, s + 2.0)
        };
        let (p0, p1, p2) =
            (self.pose_at(a).point(), self.pose_at(b).point(), self.pose_at(c).point());
        let area2 = (p1 - p0).perp_dot(p2 - p0);
        let denom = p0.distance(p1) * p1.distance(p2) * p2.distance(p0);
        if denom <= 1e-12 { 0.0 } else { 2.0 * area2 / denom }
    }
}

/// A polygon object of a layer (crosswalk, stop line, intersection).
#[derive(Debug, Clone)]
pub struct PolygonObject {
    /// Map id.
    pub id: ObjectId,
    /// Outline.
    pub polygon: Polygon,
}

/// Polygon layers that can be queried by point or radius.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum Layer {
    /// Lanes.
    Lane,
    /// Lane connectors.
    LaneConnector,
    /// Crosswalks.
    Crosswalk,
    /// Stop lines.
    StopLine,
    /// Intersections.
    Intersection,
    /// The drivable area.
    DrivableArea,
}

type BoxEntry = GeomWithData<Rectangle<[f64; 2]>, usize>;
type LineEntry = GeomWithData<Line<[f64; 2]>, (usize, usize)>;

fn rect(poly: &[Point], idx: usize) -> BoxEntry {
    let (lo, hi) = bounds(poly);
    GeomWithData::new(Rectangle::from_corners([lo.x, lo.y], [hi.x, hi.y]), idx)
}

fn tree_of(polys: impl Iterator<Item = (usize, Vec<Point>)>) -> RTree<BoxEntry> {
    RTree::bulk_load(polys.filter(|(_, p)| !p.is_empty()).map(|(i, p)| rect(&p, i)).collect())
}

/// The spatial index of one map. Build once per scenario; all queries are read-only.
#[derive(Debug)]
pub struct MapIndex {
    /// Lanes and connectors.
    pub segments: Vec<Segment>,
    /// Crosswalks.
    pub crosswalks: Vec<PolygonObject>,
    /// Stop lines.
    pub stop_lines: Vec<PolygonObject>,
    /// Intersections.
    pub intersections: Vec<PolygonObject>,
    /// Drivable-area polygons.
    pub drivable_area: Vec<Polygon>,
    /// Roadblock id -> member segments.
    pub roadblocks: HashMap<RoadblockId, Vec<SegIdx>>,
    by_id: HashMap<LaneId, SegIdx>,
    lane_tree: RTree<BoxEntry>,
    connector_tree: RTree<BoxEntry>,
    centerline_tree: RTree<LineEntry>,
    crosswalk_tree: RTree<BoxEntry>,
    stop_tree: RTree<BoxEntry>,
    intersection_tree: RTree<BoxEntry>,
    drivable_tree: RTree<BoxEntry>,
}

impl MapIndex {
    /// Builds the index. Dangling references are skipped (validate first to report them).
    pub fn new(map: &Map) -> Self {
        let mut by_id = HashMap::new();
        for (i, (_, l)) in map.lanes_and_connectors().enumerate() {
            by_id.insert(l.id(), i);
        }
        let stop_idx: HashMap<ObjectId, usize> =
            map.stop_lines.iter().enumerate().map(|(i, s)| (s.id, i)).collect();
        let resolve =
            |ids: &[LaneId]| ids.iter().filter_map(|id| by_id.get(id).copied()).collect::<Vec<_>>();
        let polygon_of = |l: &[Point], r: &[Point]| {
            let mut p: Vec<Point> = l.to_vec();
            p.extend(r.iter().rev());
            p
        };
        let mut segments = Vec::with_capacity(by_id.len());
        for (_, l) in map.lanes_and_connectors() {
            let neighbor = |n: Option<LaneId>| n.and_then(|n| by_id.get(&n).copied());
            let (left_neighbor, right_neighbor, turn_type, has_traffic_light, stop_lines) = match l
            {
                LaneRef::Lane(l) => (
                    neighbor(l.left_neighbor),
                    neighbor(l.right_neighbor),
                    TurnType::Straight,
                    false,
                    Vec::new(),
                ),
                LaneRef::Connector(l) => (
                    None,
                    None,
                    l.turn_type,
                    l.has_traffic_light,
                    l.stop_lines.iter().filter_map(|s| stop_idx.get(s).copied()).collect(),
                ),
            };
            segments.push(Segment {
                id: l.id(),
                is_connector: l.is_connector(),
                roadblock: l.roadblock(),
                cum: cumulative_lengths(l.centerline()),
                centerline: l.centerline().to_vec(),
                polygon: polygon_of(l.left_boundary(), l.right_boundary()),
                speed_limit: l.speed_limit(),
                successors: resolve(l.successors()),
                predecessors: resolve(l.predecessors()),
                left_neighbor,
                right_neighbor,
                turn_type,
                has_traffic_light,
                stop_lines,
            });
        }
        let mut roadblocks: HashMap<RoadblockId, Vec<SegIdx>> = HashMap::new();
        for (i, s) in segments.iter().enumerate() {
            roadblocks.entry(s.roadblock).or_default().push(i);
        }
        let objs = |v: Vec<(ObjectId, Polygon)>| {
            v.into_iter().map(|(id, polygon)| PolygonObject { id, polygon }).collect::<Vec<_>>()
        };
        let crosswalks = objs(map.crosswalks.iter().map(|c| (c.id, c.polygon.clone())).collect());
        let stop_lines = objs(map.stop_lines.iter().map(|c| (c.id, c.polygon.clone())).collect());
        let intersections =
            objs(map.intersections.iter().map(|c| (c.id, c.polygon.clone())).collect());
        let lines: Vec<LineEntry> = segments
            .iter()
            .enumerate()
            .flat_map(|(i, s)| {
                s.centerline.windows(2).enumerate().map(move |(k, w)| {
                    GeomWithData::new(Line::new([w[0].x, w[0].y], [w[1].x, w[1].y]), (i, k))
                })
            })
            .collect();
        Self {
            lane_tree: tree_of(
                segments
                    .iter()
                    .enumerate()
                    .filter(|(_, s)| !s.is_connector)
                    .map(|(i, s)| (i, s.polygon.clone())),
            ),
            connector_tree: tree_of(
                segments
                    .iter()
                    .enumerate()
                    .filter(|(_, s)| s.is_connector)
                    .map(|(i, s)| (i, s.polygon.clone())),
            ),
            centerline_tree: RTree::bulk_load(lines),
            crosswalk_tree: tree_of(
                crosswalks.iter().enumerate().map(|(i, o)| (i, o.polygon.clone())),
            ),
            stop_tree: tree_of(stop_lines.iter().enumerate().map(|(i, o)| (i, o.polygon.clone()))),
            intersection_tree: tree_of(
                intersections.iter().enumerate().map(|(i, o)| (i, o.polygon.clone())),
            ),
            drivable_tree: tree_of(map.drivable_area.iter().cloned().enumerate()),
            drivable_area: map.drivable_area.clone(),
            segments,
            crosswalks,
            stop_lines,
            intersections,
            roadblocks,
            by_id,
        }
    }

    /// The dense index of a lane or connector id.
    pub fn seg_idx(&self, id: LaneId) -> Option<SegIdx> {
        self.by_id.get(&id).copied()
    }

    /// The segment with this id.
    pub fn segment(&self, id: LaneId) -> Option<&Segment> {
        self.seg_idx(id).map(|i| &self.segments[i])
    }

    fn tree(&self, layer: Layer) -> &RTree<BoxEntry> {
        match layer {
            Layer::Lane => &self.lane_tree,
            Layer::LaneConnector => &self.connector_tree,
            Layer::Crosswalk => &self.crosswalk_tree,
            Layer::StopLine => &self.stop_tree,
            Layer::Intersection => &self.intersection_tree,
            Layer::DrivableArea => &self.drivable_tree,
        }
    }

    fn polygon(&self, layer: Layer, i: usize) -> &[Point] {
        match layer {
            Layer::Lane | Layer::LaneConnector => &self.segments[i].polygon,
            Layer::Crosswalk => &self.crosswalks[i].polygon,
            Layer::StopLine => &self.stop_lines[i].polygon,
            Layer::Intersection => &self.intersections[i].polygon,
            Layer::DrivableArea => &self.drivable_area[i],
        }
    }

    /// Indices (into the layer's own list; segment indices for lanes/connectors) of the
    /// objects of `layer` whose polygon contains `p`, in ascending order.
    pub fn containing(&self, layer: Layer, p: Point) -> Vec<usize> {
        let mut v: Vec<usize> = self
            .tree(layer)
            .locate_all_at_point(&[p.x, p.y])
            .map(|e| e.data)
            .filter(|&i| point_in_polygon(self.polygon(layer, i), p))
            .collect();
        v.sort_unstable();
        v
    }

    /// Whether any object of `layer` contains `p`.
    pub fn is_in_layer(&self, layer: Layer, p: Point) -> bool {
        self.tree(layer)
            .locate_all_at_point(&[p.x, p.y])
            .any(|e| point_in_polygon(self.polygon(layer, e.data), p))
    }

    /// Objects of `layer` whose bounding box meets the square of half-side `radius` around `p`
    /// and whose polygon is within `radius` of `p` (nuPlan `get_proximal_map_objects` narrowed
    /// to a disc).
    pub fn within_radius(&self, layer: Layer, p: Point, radius: f64) -> Vec<usize> {
        let env = AABB::from_corners([p.x - radius, p.y - radius], [p.x + radius, p.y + radius]);
        let mut v: Vec<usize> = self
            .tree(layer)
            .locate_in_envelope_intersecting(&env)
            .map(|e| e.data)
            .filter(|&i| distance_to_polygon(self.polygon(layer, i), p) <= radius)
            .collect();
        v.sort_unstable();
        v
    }

    /// Distance to the nearest object of `layer` (0 inside), searching up to `max_radius`:
    /// `None` when no object is within `max_radius`.
    pub fn distance_to_layer(&self, layer: Layer, p: Point, max_radius: f64) -> Option<f64> {
        let env = AABB::from_corners(
            [p.x - max_radius, p.y - max_radius],
            [p.x + max_radius, p.y + max_radius],
        );
        // Objects whose box meets the search square but that lie beyond `max_radius` are
        // dropped: a nearer object outside the square could otherwise be missed.
        self.tree(layer)
            .locate_in_envelope_intersecting(&env)
            .map(|e| distance_to_polygon(self.polygon(layer, e.data), p))
            .filter(|&d| d <= max_radius)
            .fold(None, |acc: Option<f64>, d| Some(acc.map_or(d, |a| a.min(d))))
    }

    /// The segment whose centreline is nearest `p`, with the projection on it.
    pub fn nearest_segment(&self, p: Point) -> Option<(SegIdx, Projection)> {
        let e = self.centerline_tree.nearest_neighbor(&[p.x, p.y])?;
        let (i, _) = e.data;
        Some((i, self.segments[i].project(p)))
    }

    /// Up to `k` nearest segments by centreline distance (distinct, nearest first).
    pub fn nearest_segments(&self, p: Point, k: usize) -> Vec<(SegIdx, Projection)> {
        let mut out: Vec<(SegIdx, Projection)> = Vec::new();
        for e in self.centerline_tree.nearest_neighbor_iter(&[p.x, p.y]) {
            let (i, _) = e.data;
            if out.iter().any(|(j, _)| *j == i) {
                continue;
            }
            out.push((i, self.segments[i].project(p)));
            if out.len() >= k {
                break;
            }
        }
        out
    }

    /// Whether `p` lies in a lane or connector of roadblock `rb`.
    pub fn roadblock_contains(&self, rb: RoadblockId, p: Point) -> bool {
        self.roadblocks.get(&rb).is_some_and(|v| v.iter().any(|&i| self.segments[i].contains(p)))
    }

    /// Whether `p` is on the drivable area: in a lane, a connector or a drivable-area polygon.
    pub fn is_drivable(&self, p: Point) -> bool {
        self.is_in_layer(Layer::Lane, p)
            || self.is_in_layer(Layer::LaneConnector, p)
            || self.is_in_layer(Layer::DrivableArea, p)
    }
}
