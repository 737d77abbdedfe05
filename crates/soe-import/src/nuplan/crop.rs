//! Crops a whole city map to a scenario's surroundings (so a scenario file stays small), and
//! repairs the route as tuplan_garage's `route_roadblock_correction` does.

use soe_scenario::geometry::{Point, bounds};
use soe_scenario::{Map, Pose, angle_diff};
use std::collections::{HashMap, HashSet, VecDeque};

/// An axis-aligned region: the scenario's ego positions grown by the crop radius.
#[derive(Debug, Clone, Copy)]
pub struct Region {
    /// Lower-left corner.
    pub min: Point,
    /// Upper-right corner.
    pub max: Point,
}

impl Region {
    /// The bounding box of `pts` grown by `radius` metres.
    pub fn around(pts: &[Point], radius: f64) -> Self {
        let (lo, hi) = bounds(pts);
        Self { min: lo - Point::splat(radius), max: hi + Point::splat(radius) }
    }
    fn touches(&self, pts: &[Point]) -> bool {
        if pts.is_empty() {
            return false;
        }
        let (lo, hi) = bounds(pts);
        lo.x <= self.max.x && hi.x >= self.min.x && lo.y <= self.max.y && hi.y >= self.min.y
    }
}

/// The objects of `map` in `region`: whole roadblocks (lane groups and lane-group connectors)
/// any lane of which touches it, the stop lines and intersections their connectors name or that
/// touch it, the crosswalks and drivable-area polygons that touch it; references to objects
/// left out are dropped.
pub fn crop(map: &Map, region: Region) -> Map {
    let lane_pts: HashMap<u32, Vec<Point>> = map
        .lanes
        .iter()
        .map(|l| (l.id, [l.left_boundary.as_slice(), &l.right_boundary, &l.centerline].concat()))
        .chain(map.lane_connectors.iter().map(|l| {
            (l.id, [l.left_boundary.as_slice(), &l.right_boundary, &l.centerline].concat())
        }))
        .collect();
    let keep_rb: HashSet<u32> = map
        .roadblocks
        .iter()
        .filter(|b| b.lanes.iter().any(|l| lane_pts.get(l).is_some_and(|p| region.touches(p))))
        .map(|b| b.id)
        .collect();
    let mut out = Map { name: map.name.clone(), ..Map::default() };
    out.lanes = map.lanes.iter().filter(|l| keep_rb.contains(&l.roadblock)).cloned().collect();
    out.lane_connectors =
        map.lane_connectors.iter().filter(|l| keep_rb.contains(&l.roadblock)).cloned().collect();
    let kept: HashSet<u32> =
        out.lanes.iter().map(|l| l.id).chain(out.lane_connectors.iter().map(|l| l.id)).collect();
    let used_stops: HashSet<u32> =
        out.lane_connectors.iter().flat_map(|c| c.stop_lines.iter().copied()).collect();
    let used_inters: HashSet<u32> =
        out.lane_connectors.iter().filter_map(|c| c.intersection).collect();
    out.stop_lines = map
        .stop_lines
        .iter()
        .filter(|s| used_stops.contains(&s.id) || region.touches(&s.polygon))
        .cloned()
        .collect();
    out.intersections = map
        .intersections
        .iter()
        .filter(|s| used_inters.contains(&s.id) || region.touches(&s.polygon))
        .cloned()
        .collect();
    out.crosswalks =
        map.crosswalks.iter().filter(|c| region.touches(&c.polygon)).cloned().collect();
    out.drivable_area = map.drivable_area.iter().filter(|p| region.touches(p)).cloned().collect();
    let stops: HashSet<u32> = out.stop_lines.iter().map(|s| s.id).collect();
    let inters: HashSet<u32> = out.intersections.iter().map(|s| s.id).collect();
    let keep = |v: &mut Vec<u32>, set: &HashSet<u32>| v.retain(|x| set.contains(x));
    for l in &mut out.lanes {
        keep(&mut l.successors, &kept);
        keep(&mut l.predecessors, &kept);
        l.left_neighbor = l.left_neighbor.filter(|n| kept.contains(n));
        l.right_neighbor = l.right_neighbor.filter(|n| kept.contains(n));
    }
    for c in &mut out.lane_connectors {
        keep(&mut c.successors, &kept);
        keep(&mut c.predecessors, &kept);
        keep(&mut c.stop_lines, &stops);
        c.intersection = c.intersection.filter(|i| inters.contains(i));
    }
    out.roadblocks = map.roadblocks.iter().filter(|b| keep_rb.contains(&b.id)).cloned().collect();
    for b in &mut out.roadblocks {
        keep(&mut b.lanes, &kept);
        keep(&mut b.successors, &keep_rb);
        keep(&mut b.predecessors, &keep_rb);
    }
    out
}

/// What the route repair did (reported by the importer and `xtask import nuplan`).
#[derive(Debug, Clone, PartialEq, Eq, Default)]
pub struct RouteRepair {
    /// Route ids of the scene that name no roadblock of the (cropped) map, dropped.
    pub dropped: Vec<u32>,
    /// Roadblocks put before the route because the ego starts off it.
    pub prepended: Vec<u32>,
    /// Leading route roadblocks replaced by a forward search from the ego's roadblock.
    pub replaced_start: usize,
    /// Roadblocks inserted to join consecutive route roadblocks that are not linked.
    pub filled: Vec<u32>,
}

impl RouteRepair {
    /// Whether the route was changed at all.
    pub fn changed(&self) -> bool {
        *self != Self::default()
    }
}

/// BFS over the roadblock graph from `start` (forward along successors or backward along
/// predecessors) to any of `targets`, at most `max_depth` roadblocks deep (the start is depth
/// 1); the path in driving order, start and target included.
fn bfs(
    map: &Map,
    start: u32,
    targets: &[u32],
    forward: bool,
    max_depth: usize,
) -> Option<Vec<u32>> {
    let rb: HashMap<u32, &soe_scenario::Roadblock> =
        map.roadblocks.iter().map(|b| (b.id, b)).collect();
    let mut parent: HashMap<u32, u32> = HashMap::new();
    let mut seen: HashSet<u32> = HashSet::from([start]);
    let mut queue = VecDeque::from([(start, 1usize)]);
    while let Some((cur, depth)) = queue.pop_front() {
        if targets.contains(&cur) {
            let mut path = vec![cur];
            let mut c = cur;
            while let Some(&p) = parent.get(&c) {
                path.push(p);
                c = p;
            }
            if forward {
                path.reverse();
            }
            return Some(path);
        }
        if depth >= max_depth {
            continue;
        }
        let Some(b) = rb.get(&cur) else { continue };
        for &n in if forward { &b.successors } else { &b.predecessors } {
            if seen.insert(n) {
                parent.insert(n, cur);
                queue.push_back((n, depth + 1));
            }
        }
    }
    None
}

/// The roadblocks whose lanes pass within 3 m of the ego at less than 45 degrees of heading
/// error (tuplan_garage's `get_current_roadblock_candidates`), nearest first.
fn start_candidates(map: &Map, ego: Pose) -> Vec<u32> {
    let p = ego.point();
    let mut best: HashMap<u32, f64> = HashMap::new();
    let lanes = map
        .lanes
        .iter()
        .map(|l| (l.roadblock, &l.centerline))
        .chain(map.lane_connectors.iter().map(|l| (l.roadblock, &l.centerline)));
    for (rb, c) in lanes {
        for w in c.windows(2) {
            let (q, _) = soe_scenario::geometry::closest_on_segment(p, w[0], w[1]);
            let d = q.distance(p);
            let h = (w[1] - w[0]).y.atan2((w[1] - w[0]).x);
            if d < 3.0 && angle_diff(h, ego.heading).abs() < std::f64::consts::FRAC_PI_4 {
                let e = best.entry(rb).or_insert(f64::INFINITY);
                *e = e.min(d);
            }
        }
    }
    let mut v: Vec<(u32, f64)> = best.into_iter().collect();
    v.sort_by(|a, b| a.1.total_cmp(&b.1).then(a.0.cmp(&b.0)));
    v.into_iter().map(|x| x.0).collect()
}

/// tuplan_garage's `route_roadblock_correction` on a cropped map: drops ids the map lacks;
/// when the ego starts off the route, a backward BFS (depth 15) from the first route roadblock
/// to the ego's roadblock, else a forward BFS (depth 30) from it to one of the first three;
/// then a forward BFS (depth 30) joins consecutive roadblocks that are not linked. (Its third
/// fix, cutting loops at overlapping roadblock connectors, is not done.)
pub fn repair_route(map: &Map, route: &[u32], ego: Pose) -> (Vec<u32>, RouteRepair) {
    let ids: HashSet<u32> = map.roadblocks.iter().map(|b| b.id).collect();
    let mut rep = RouteRepair::default();
    let mut r: Vec<u32> = Vec::new();
    for &id in route {
        if !ids.contains(&id) {
            rep.dropped.push(id);
        } else if r.last() != Some(&id) {
            r.push(id);
        }
    }
    let cands = start_candidates(map, ego);
    if let Some(&start) = cands.first() {
        let on_route = cands.iter().any(|c| r.contains(c));
        if r.is_empty() {
            r.push(start);
            rep.prepended.push(start);
        } else if !on_route {
            if let Some(path) = bfs(map, r[0], &cands, false, 15) {
                rep.prepended = path[..path.len() - 1].to_vec();
                r.splice(0..0, rep.prepended.iter().copied());
            } else {
                let head: Vec<u32> = r.iter().take(3).copied().collect();
                if let Some(path) = bfs(map, start, &head, true, 30) {
                    let end = path.last().and_then(|e| r.iter().position(|x| x == e)).unwrap_or(0);
                    rep.replaced_start = end + 1;
                    r.splice(0..=end, path.iter().copied());
                    rep.prepended = path;
                }
            }
        }
    }
    let succ: HashMap<u32, &Vec<u32>> =
        map.roadblocks.iter().map(|b| (b.id, &b.successors)).collect();
    let mut out: Vec<u32> = Vec::with_capacity(r.len());
    for (i, &id) in r.iter().enumerate() {
        out.push(id);
        let Some(&next) = r.get(i + 1) else { break };
        if succ.get(&id).is_some_and(|s| s.contains(&next)) {
            continue;
        }
        if let Some(path) = bfs(map, id, &[next], true, 30).filter(|p| p.len() >= 3) {
            let mid = &path[1..path.len() - 1];
            rep.filled.extend_from_slice(mid);
            out.extend_from_slice(mid);
        }
    }
    (out, rep)
}
