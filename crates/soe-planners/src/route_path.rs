//! The route centreline a rule-based planner drives along (PDM's `PDMPath`): the on-route
//! lanes from the ego's starting lane, found by a breadth-first search over lane successors
//! restricted to the route's roadblocks in order, then extended past the route's end.

use soe_scenario::geometry::{
    Point, Pose, Projection, cumulative_lengths, interpolate_polyline, polyline_chunks,
    project_on_polyline_chunked, project_on_polyline_range,
};
use soe_scenario::{Layer, MapIndex, RoadblockId, SegIdx, angle_diff};
use std::collections::{HashMap, VecDeque};

/// Length the path is extended to past the route, m.
const MIN_PATH_LENGTH: f64 = 300.0;

/// An arc-length parameterised centreline with the lane under each stretch.
#[derive(Debug, Clone)]
pub struct RoutePath {
    /// Vertices.
    pub pts: Vec<Point>,
    /// Cumulative arc length at each vertex.
    pub cum: Vec<f64>,
    /// `(start arc length, segment)` of each lane along the path, ascending.
    pub lanes: Vec<(f64, SegIdx)>,
    chunks: Vec<(Point, Point)>,
}

impl RoutePath {
    /// Builds the path from lane segments in driving order.
    pub fn from_segments(map: &MapIndex, segs: &[SegIdx]) -> Option<Self> {
        let mut pts: Vec<Point> = Vec::new();
        let mut lanes = Vec::new();
        let mut length = 0.0;
        for &s in segs {
            lanes.push((length, s));
            for p in &map.segments[s].centerline {
                match pts.last() {
                    Some(q) if q.distance(*p) <= 1e-6 => {}
                    Some(q) => {
                        length += q.distance(*p);
                        pts.push(*p);
                    }
                    None => pts.push(*p),
                }
            }
        }
        if pts.len() < 2 {
            return None;
        }
        let cum = cumulative_lengths(&pts);
        let chunks = polyline_chunks(&pts);
        Some(Self { pts, cum, lanes, chunks })
    }

    /// The route path for an ego at `ego` (rear axle) on the given route.
    pub fn for_route(map: &MapIndex, route: &[RoadblockId], ego: Pose) -> Option<Self> {
        let order: HashMap<RoadblockId, usize> =
            route.iter().enumerate().map(|(i, r)| (*r, i)).collect();
        let start = starting_segment(map, &order, ego)?;
        let mut segs = search_route(map, &order, start);
        // Extend past the route with the straightest successors.
        let mut total: f64 = segs.iter().map(|&s| map.segments[s].length()).sum();
        while total < MIN_PATH_LENGTH && segs.len() < 200 {
            let Some(&last) = segs.last() else { break };
            let next =
                map.segments[last].successors.iter().copied().filter(|s| !segs.contains(s)).min_by(
                    |a, b| {
                        map.segments[*a]
                            .curvature_at(0.0)
                            .abs()
                            .total_cmp(&map.segments[*b].curvature_at(0.0).abs())
                    },
                );
            let Some(n) = next else { break };
            total += map.segments[n].length();
            segs.push(n);
        }
        Self::from_segments(map, &segs)
    }

    /// The route path of a scenario's ego at t0, as both rule-based planners build it once
    /// in `initialize`.
    pub fn at_start(
        init: &soe_sim::PlannerInitialization<'_>,
    ) -> Result<Self, soe_sim::PlannerError> {
        let ego = init
            .scenario
            .ego
            .get(init.scenario.t0_index)
            .ok_or_else(|| soe_sim::PlannerError::new("no ego state at t0"))?;
        Self::for_route(init.map, init.route_roadblocks, ego.pose)
            .ok_or_else(|| soe_sim::PlannerError::new("no lane near the ego to follow"))
    }

    /// Total length, m.
    pub fn length(&self) -> f64 {
        self.cum.last().copied().unwrap_or(0.0)
    }
    /// Projection of a point.
    pub fn project(&self, p: Point) -> Projection {
        project_on_polyline_chunked(&self.pts, &self.cum, &self.chunks, p)
    }
    /// Projection restricted to the stretch `[s_lo, s_hi]` of the path (cheap on long paths).
    pub fn project_window(&self, p: Point, s_lo: f64, s_hi: f64) -> Projection {
        let i0 = self.cum.partition_point(|&c| c < s_lo).saturating_sub(1);
        let i1 = self.cum.partition_point(|&c| c <= s_hi).min(self.pts.len() - 1);
        if i1 <= i0 {
            return self.project(p);
        }
        project_on_polyline_range(&self.pts, &self.cum, &self.chunks, p, i0, i1)
    }

    /// A cursor for poses at non-decreasing arc lengths (a trajectory unroll), O(1) amortised.
    pub fn cursor(&self) -> PathCursor<'_> {
        PathCursor { path: self, i: 1 }
    }

    /// Pose at arc length `s` (clamped).
    pub fn pose_at(&self, s: f64) -> Pose {
        interpolate_polyline(&self.pts, &self.cum, s)
    }
    /// The lane under arc length `s`.
    pub fn segment_at(&self, s: f64) -> SegIdx {
        let i = self.lanes.partition_point(|(s0, _)| *s0 <= s).max(1) - 1;
        self.lanes[i].1
    }
    /// Start arc length of each lane.
    pub fn lane_start(&self, seg: SegIdx) -> Option<f64> {
        self.lanes.iter().find(|(_, s)| *s == seg).map(|(s0, _)| *s0)
    }
    /// A copy shifted laterally by `d` metres (left positive).
    pub fn offset(&self, d: f64) -> Self {
        let n = self.pts.len();
        let pts: Vec<Point> = (0..n)
            .map(|i| {
                let dir = if i + 1 < n {
                    self.pts[i + 1] - self.pts[i]
                } else {
                    self.pts[i] - self.pts[i - 1]
                };
                self.pts[i] + dir.normalize_or_zero().perp() * d
            })
            .collect();
        let cum = cumulative_lengths(&pts);
        let scale = if self.length() > 0.0 {
            cum.last().copied().unwrap_or(0.0) / self.length()
        } else {
            1.0
        };
        let chunks = polyline_chunks(&pts);
        Self { pts, cum, lanes: self.lanes.iter().map(|(s, l)| (s * scale, *l)).collect(), chunks }
    }
}

/// Walks a [`RoutePath`] forward; gives the same poses as [`RoutePath::pose_at`].
#[derive(Debug)]
pub struct PathCursor<'a> {
    path: &'a RoutePath,
    i: usize,
}

impl PathCursor<'_> {
    /// Pose at arc length `s`; falls back to a binary search when `s` moves backwards.
    pub fn pose_at(&mut self, s: f64) -> Pose {
        let cum = &self.path.cum;
        let n = cum.len();
        if n < 2 || self.i >= n || s < cum[self.i - 1] {
            return self.path.pose_at(s);
        }
        while self.i < n - 1 && cum[self.i] < s {
            self.i += 1;
        }
        // Same vertex choice as interpolate_polyline: the first vertex with cum >= s.
        if cum[self.i] - cum[self.i - 1] <= 0.0 {
            return self.path.pose_at(s);
        }
        let s = s.clamp(0.0, cum[n - 1]);
        let (a, b) = (self.path.pts[self.i - 1], self.path.pts[self.i]);
        let t = (s - cum[self.i - 1]) / (cum[self.i] - cum[self.i - 1]);
        let p = a + (b - a) * t;
        let d = b - a;
        Pose::new(p.x, p.y, d.y.atan2(d.x))
    }
}

/// The on-route lane containing the rear axle with the smallest heading error; else any lane
/// containing it; else the nearest on-route lane; else the nearest lane.
fn starting_segment(
    map: &MapIndex,
    order: &HashMap<RoadblockId, usize>,
    ego: Pose,
) -> Option<SegIdx> {
    let p = ego.point();
    let heading_err =
        |s: SegIdx| angle_diff(map.segments[s].nearest_pose(p).heading, ego.heading).abs();
    let mut containing = map.containing(Layer::Lane, p);
    containing.extend(map.containing(Layer::LaneConnector, p));
    let best = |cands: &mut dyn Iterator<Item = SegIdx>| {
        cands.min_by(|a, b| heading_err(*a).total_cmp(&heading_err(*b)))
    };
    let on_route = |s: &SegIdx| order.contains_key(&map.segments[*s].roadblock);
    best(&mut containing.iter().copied().filter(on_route))
        .or_else(|| best(&mut containing.iter().copied().filter(|s| heading_err(*s) < 1.0)))
        .or_else(|| {
            let near = map.nearest_segments(p, 16);
            near.iter()
                .map(|(s, _)| *s)
                .find(|s| on_route(s) && heading_err(*s) < 1.5)
                .or(near.first().map(|(s, _)| *s))
        })
}

/// Breadth-first search over successors that stay on the route without going back in it;
/// returns the chain reaching the furthest route roadblock (fewest lanes on ties).
fn search_route(map: &MapIndex, order: &HashMap<RoadblockId, usize>, start: SegIdx) -> Vec<SegIdx> {
    let rank = |s: SegIdx| order.get(&map.segments[s].roadblock).copied();
    let mut parent: HashMap<SegIdx, Option<SegIdx>> = HashMap::from([(start, None)]);
    let mut queue = VecDeque::from([start]);
    let mut best = (rank(start).unwrap_or(0), start);
    while let Some(s) = queue.pop_front() {
        let r = rank(s).unwrap_or(0);
        if r > best.0 {
            best = (r, s);
        }
        for &n in &map.segments[s].successors {
            if parent.contains_key(&n) {
                continue;
            }
            if rank(n).is_some_and(|rn| rn >= r) {
                parent.insert(n, Some(s));
                queue.push_back(n);
            }
        }
    }
    let mut chain = vec![best.1];
    while let Some(Some(p)) = parent.get(chain.last().unwrap_or(&start)) {
        chain.push(*p);
    }
    chain.reverse();
    chain
}

#[cfg(test)]
mod tests {
    use super::*;
    use soe_scenario::builder;

    #[test]
    fn cursor_matches_pose_at() {
        let s = builder::curved_road_scenario(60.0, 8.0, 20.0);
        let map = MapIndex::new(&s.map);
        let path = RoutePath::for_route(&map, &s.route.roadblocks, s.ego[s.t0_index].pose).unwrap();
        let mut c = path.cursor();
        let mut x = -1.0;
        while x < path.length() + 5.0 {
            assert_eq!(c.pose_at(x), path.pose_at(x), "at s = {x}");
            x += 0.37;
        }
        // Going back is allowed too.
        assert_eq!(c.pose_at(3.0), path.pose_at(3.0));
    }
}
