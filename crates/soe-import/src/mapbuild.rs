//! From source lanes (AV2 lane segments, CommonRoad lanelets) to a soe [`Map`]: centrelines
//! from the boundaries where the source has none, roadblocks grouped from same-direction
//! neighbours, intersections from groups of connected connectors, stop lines at connector
//! entries.

use crate::error::ImportError;
use soe_scenario::geometry::{Point, polyline_length, resample_polyline};
use soe_scenario::shapes::ConvexShape;
use soe_scenario::{
    Crosswalk, Intersection, IntersectionType, Lane, LaneConnector, LaneId, LightStatus, Map,
    Polygon, Roadblock, StopLine, StopLineType, TrafficLightSeries, TurnType,
};
use std::collections::{BTreeMap, BTreeSet, HashMap};
use std::path::Path;

/// A lane as the source describes it (ids are the source's own).
#[derive(Debug, Clone, Default)]
pub(crate) struct RawLane {
    pub id: u64,
    pub left: Vec<Point>,
    pub right: Vec<Point>,
    pub centre: Option<Vec<Point>>,
    pub connector: bool,
    pub turn: TurnType,
    pub successors: Vec<u64>,
    pub predecessors: Vec<u64>,
    pub left_neighbor: Option<u64>,
    pub right_neighbor: Option<u64>,
    pub speed_limit: Option<f64>,
    /// A stop line at this lane's end (it then guards the connectors that follow).
    pub stop_line_at_end: Option<StopLineType>,
    /// The light shown to this connector, one status per log step.
    pub light: Option<Vec<LightStatus>>,
}

/// A whole source map.
#[derive(Debug, Clone, Default)]
pub(crate) struct RawMap {
    pub name: String,
    pub lanes: Vec<RawLane>,
    pub crosswalks: Vec<Polygon>,
    pub drivable: Vec<Polygon>,
    /// CommonRoad files are self-contained: an unknown reference is an error. AV2 log maps are
    /// cropped around the log, so references leaving the crop are dropped.
    pub strict_refs: bool,
}

/// Removes repeated consecutive points (a zero-length step breaks headings).
pub(crate) fn dedup(pts: &[Point]) -> Vec<Point> {
    let mut out: Vec<Point> = Vec::with_capacity(pts.len());
    for &p in pts {
        if out.last().is_none_or(|q: &Point| q.distance(p) > 1e-6) {
            out.push(p);
        }
    }
    out
}

/// The midline of two boundaries, each resampled to the same number of points by arc-length
/// fraction (as av2's `compute_midpoint_line`), about one point per metre.
pub(crate) fn midline(left: &[Point], right: &[Point]) -> Vec<Point> {
    let n = ((polyline_length(left).max(polyline_length(right))).ceil() as usize + 1).clamp(2, 400);
    // `n` points: `n - 1` equal stretches.
    let (l, r) = (resample_polyline(left, n - 1), resample_polyline(right, n - 1));
    l.iter().zip(&r).map(|(a, b)| (*a + *b) * 0.5).collect()
}

fn direction(pts: &[Point]) -> Point {
    match (pts.first(), pts.last()) {
        (Some(a), Some(b)) => *b - *a,
        _ => Point::ZERO,
    }
}

struct UnionFind(Vec<usize>);
impl UnionFind {
    fn find(&mut self, i: usize) -> usize {
        let mut r = i;
        while self.0[r] != r {
            r = self.0[r];
        }
        self.0[i] = r;
        r
    }
    fn union(&mut self, a: usize, b: usize) {
        let (ra, rb) = (self.find(a), self.find(b));
        if ra != rb {
            self.0[ra.max(rb)] = ra.min(rb);
        }
    }
}

/// The converted map and the light series of its connectors.
pub(crate) struct BuiltMap {
    pub map: Map,
    pub lights: Vec<TrafficLightSeries>,
}

/// Converts a source map. Lane ids are kept (they must fit in 32 bits).
pub(crate) fn build_map(file: &Path, raw: RawMap) -> Result<BuiltMap, ImportError> {
    let mut lanes = raw.lanes;
    lanes.sort_by_key(|l| l.id);
    let mut id32: HashMap<u64, LaneId> = HashMap::new();
    for l in &lanes {
        let id = LaneId::try_from(l.id).map_err(|_| {
            ImportError::content(file, format!("lane {}", l.id), "lane id does not fit in 32 bits")
        })?;
        if id32.insert(l.id, id).is_some() {
            return Err(ImportError::DuplicateId {
                file: file.to_path_buf(),
                place: format!("lane {}", l.id),
                id: l.id.to_string(),
            });
        }
    }
    let resolve = |place: String, r: u64| -> Result<Option<LaneId>, ImportError> {
        match id32.get(&r) {
            Some(&i) => Ok(Some(i)),
            None if raw.strict_refs => {
                Err(ImportError::UnknownLane { file: file.to_path_buf(), place, id: r.to_string() })
            }
            None => Ok(None),
        }
    };
    let idx: HashMap<u64, usize> = lanes.iter().enumerate().map(|(i, l)| (l.id, i)).collect();
    // Geometry first: centrelines, and which neighbours really run the same way.
    let mut centres = Vec::with_capacity(lanes.len());
    for l in &mut lanes {
        l.left = dedup(&l.left);
        l.right = dedup(&l.right);
        if l.left.len() < 2 || l.right.len() < 2 {
            return Err(ImportError::content(
                file,
                format!("lane {}", l.id),
                "a boundary has fewer than 2 distinct points",
            ));
        }
        let c = dedup(&l.centre.clone().unwrap_or_else(|| midline(&l.left, &l.right)));
        if c.len() < 2 {
            return Err(ImportError::content(
                file,
                format!("lane {}", l.id),
                "degenerate centreline",
            ));
        }
        centres.push(c);
    }
    let same_dir = |a: usize, b: usize| direction(&centres[a]).dot(direction(&centres[b])) > 0.0;
    let mut uf = UnionFind((0..lanes.len()).collect());
    let mut neighbours: Vec<(Option<LaneId>, Option<LaneId>)> = Vec::with_capacity(lanes.len());
    for (i, l) in lanes.iter().enumerate() {
        let mut side = |n: Option<u64>, what: &str| -> Result<Option<LaneId>, ImportError> {
            let Some(n) = n else { return Ok(None) };
            let Some(r) = resolve(format!("lane {} {what}", l.id), n)? else { return Ok(None) };
            let j = idx[&n];
            if same_dir(i, j) && lanes[j].connector == l.connector {
                uf.union(i, j);
                Ok((!l.connector).then_some(r))
            } else {
                Ok(None)
            }
        };
        let left = side(l.left_neighbor, "left neighbour")?;
        let right = side(l.right_neighbor, "right neighbour")?;
        neighbours.push((left, right));
    }
    let mut edges: Vec<(Vec<LaneId>, Vec<LaneId>)> = Vec::with_capacity(lanes.len());
    for l in &lanes {
        let mut s = Vec::new();
        for (k, &r) in l.successors.iter().enumerate() {
            s.extend(resolve(format!("lane {} successors[{k}]", l.id), r)?);
        }
        let mut p = Vec::new();
        for (k, &r) in l.predecessors.iter().enumerate() {
            p.extend(resolve(format!("lane {} predecessors[{k}]", l.id), r)?);
        }
        edges.push((s, p));
    }
    // Successor lists are often one-sided in the sources: make them symmetric.
    let pos: HashMap<LaneId, usize> =
        lanes.iter().enumerate().map(|(i, l)| (id32[&l.id], i)).collect();
    for i in 0..lanes.len() {
        let me = id32[&lanes[i].id];
        for s in edges[i].0.clone() {
            let j = pos[&s];
            if !edges[j].1.contains(&me) {
                edges[j].1.push(me);
            }
        }
        for p in edges[i].1.clone() {
            let j = pos[&p];
            if !edges[j].0.contains(&me) {
                edges[j].0.push(me);
            }
        }
    }
    // Roadblocks: one per group of same-direction neighbours, numbered from 1.
    let mut group_of: BTreeMap<usize, u32> = BTreeMap::new();
    let rb_of: Vec<u32> = (0..lanes.len())
        .map(|i| {
            let r = uf.find(i);
            let next = group_of.len() as u32 + 1;
            *group_of.entry(r).or_insert(next)
        })
        .collect();
    let mut roadblocks: BTreeMap<u32, Roadblock> = BTreeMap::new();
    for (i, l) in lanes.iter().enumerate() {
        let rb = roadblocks.entry(rb_of[i]).or_insert_with(|| Roadblock {
            id: rb_of[i],
            is_connector: l.connector,
            lanes: Vec::new(),
            successors: Vec::new(),
            predecessors: Vec::new(),
        });
        rb.lanes.push(id32[&l.id]);
    }
    for (i, (s, p)) in edges.iter().enumerate() {
        let rb = rb_of[i];
        let succ: BTreeSet<u32> = s.iter().map(|x| rb_of[pos[x]]).filter(|&r| r != rb).collect();
        let pred: BTreeSet<u32> = p.iter().map(|x| rb_of[pos[x]]).filter(|&r| r != rb).collect();
        if let Some(r) = roadblocks.get_mut(&rb) {
            for x in succ {
                if !r.successors.contains(&x) {
                    r.successors.push(x);
                }
            }
            for x in pred {
                if !r.predecessors.contains(&x) {
                    r.predecessors.push(x);
                }
            }
        }
    }
    // Intersections: connectors chained by shared entries or exits, as one convex hull.
    let mut cuf = UnionFind((0..lanes.len()).collect());
    for i in 0..lanes.len() {
        if !lanes[i].connector {
            continue;
        }
        for j in (i + 1)..lanes.len() {
            let share = |a: &[LaneId], b: &[LaneId]| a.iter().any(|x| b.contains(x));
            if lanes[j].connector
                && (share(&edges[i].0, &edges[j].0)
                    || share(&edges[i].1, &edges[j].1)
                    || edges[i].0.contains(&id32[&lanes[j].id])
                    || edges[j].0.contains(&id32[&lanes[i].id]))
            {
                cuf.union(i, j);
            }
        }
    }
    let mut inter_of: BTreeMap<usize, (u32, Vec<Point>, bool)> = BTreeMap::new();
    let mut connector_inter = vec![None; lanes.len()];
    for (i, l) in lanes.iter().enumerate().filter(|(_, l)| l.connector) {
        let root = cuf.find(i);
        let next = inter_of.len() as u32 + 1;
        let e = inter_of.entry(root).or_insert((next, Vec::new(), false));
        e.1.extend(l.left.iter().chain(&l.right));
        e.2 |= l.light.is_some();
        connector_inter[i] = Some(e.0);
    }
    let mut intersections = Vec::new();
    let mut hull_ok = BTreeSet::new();
    for (id, pts, light) in inter_of.values() {
        if let Some(h) = ConvexShape::hull(pts) {
            hull_ok.insert(*id);
            intersections.push(Intersection {
                id: *id,
                kind: if *light {
                    IntersectionType::TrafficLight
                } else {
                    IntersectionType::Default
                },
                polygon: h.points().to_vec(),
            });
        }
    }
    // Stop lines: a 0.5 m deep strip across the end of a lane that has one.
    let mut stop_lines = Vec::new();
    let mut stop_of: HashMap<LaneId, u32> = HashMap::new();
    for l in &lanes {
        let (Some(kind), Some(a), Some(b)) = (l.stop_line_at_end, l.left.last(), l.right.last())
        else {
            continue;
        };
        let d = direction(&centres[idx[&l.id]]).normalize_or_zero() * 0.5;
        let id = stop_lines.len() as u32 + 1;
        stop_lines.push(StopLine { id, kind, polygon: vec![*a - d, *b - d, *b, *a] });
        stop_of.insert(id32[&l.id], id);
    }
    let mut map = Map { name: raw.name, ..Map::default() };
    let mut lights = Vec::new();
    for (i, l) in lanes.into_iter().enumerate() {
        let id = id32[&l.id];
        let (successors, predecessors) = std::mem::take(&mut edges[i]);
        let centerline = std::mem::take(&mut centres[i]);
        if l.connector {
            let stops: Vec<u32> =
                predecessors.iter().filter_map(|p| stop_of.get(p).copied()).collect();
            if let Some(states) = l.light.clone() {
                lights.push(TrafficLightSeries { lane_connector: id, states });
            }
            map.lane_connectors.push(LaneConnector {
                id,
                roadblock: rb_of[i],
                centerline,
                left_boundary: l.left,
                right_boundary: l.right,
                speed_limit: l.speed_limit,
                successors,
                predecessors,
                turn_type: l.turn,
                has_traffic_light: l.light.is_some(),
                signal_group: None,
                stop_lines: stops,
                intersection: connector_inter[i].filter(|x| hull_ok.contains(x)),
            });
        } else {
            map.lanes.push(Lane {
                id,
                roadblock: rb_of[i],
                centerline,
                left_boundary: l.left,
                right_boundary: l.right,
                speed_limit: l.speed_limit,
                successors,
                predecessors,
                left_neighbor: neighbours[i].0,
                right_neighbor: neighbours[i].1,
            });
        }
    }
    map.roadblocks = roadblocks.into_values().collect();
    map.intersections = intersections;
    map.stop_lines = stop_lines;
    map.crosswalks = raw
        .crosswalks
        .into_iter()
        .map(|p| dedup(&p))
        .filter(|p| p.len() >= 3)
        .enumerate()
        .map(|(i, polygon)| Crosswalk { id: i as u32 + 1, polygon })
        .collect();
    map.drivable_area = raw
        .drivable
        .into_iter()
        .map(|p| {
            let mut p = dedup(&p);
            if p.len() > 3 && p.first().zip(p.last()).is_some_and(|(a, b)| a.distance(*b) < 1e-6) {
                p.pop();
            }
            p
        })
        .filter(|p| p.len() >= 3)
        .collect();
    Ok(BuiltMap { map, lights })
}
