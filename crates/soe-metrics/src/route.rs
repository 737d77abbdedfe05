//! The shared map preprocessing of the devkit (`utils/route_extractor.py`,
//! `ego_lane_change.py`): the lanes and connectors a pose sequence drives through, the
//! corner routes, whether the four corners are in one lane or in connected lanes (the
//! "in lane" time stamps the collision and TTC metrics depend on), lane changes, and the
//! expert route as a roadblock list.
//!
//! Everything follows the devkit's code, including its quirks (the candidate-set fallback to
//! outgoing edges only when exactly one candidate is left, the anti-jitter rule from the third
//! pose on, the backward pass that can empty a multi-connector entry followed by an empty
//! one, the corner candidate set augmented only at the second pose).

use crate::mapq::MapQuery;
use serde::{Deserialize, Serialize};
use soe_scenario::{Layer, Point, RoadblockId, SegIdx};

/// The lanes / connectors one pose lies in (the devkit's list of `GraphEdgeMapObject`s; the
/// first one is the one used for baselines, roadblocks and speed limits).
pub type RouteEntry = Vec<SegIdx>;

/// `get_route_obj_with_candidates`: the candidates containing `p`, else (with exactly one
/// candidate) its outgoing edges containing `p`.
pub fn route_obj_with_candidates(mq: &MapQuery<'_>, p: Point, cands: &[SegIdx]) -> RouteEntry {
    let found: RouteEntry = cands.iter().copied().filter(|&s| mq.seg_contains(s, p)).collect();
    if found.is_empty() && cands.len() == 1 {
        return mq
            .successors(cands[0])
            .iter()
            .copied()
            .filter(|&s| mq.seg_contains(s, p))
            .collect();
    }
    found
}

/// `get_route`: the route entry of every pose, then `remove_extra_lane_connectors`.
pub fn get_route(mq: &MapQuery<'_>, poses: &[Point], jitter_radius: f64) -> Vec<RouteEntry> {
    let mut route: Vec<RouteEntry> = Vec::with_capacity(poses.len());
    let mut curr: RouteEntry = Vec::new();
    for (ind, &p) in poses.iter().enumerate() {
        if !curr.is_empty() {
            curr = route_obj_with_candidates(mq, p, &curr);
        }
        if curr.is_empty() {
            curr = mq.current_route_objects(p);
            // Anti-jitter: stay on the previous connectors while still within 5 m of them.
            if ind > 1
                && let Some(last) = route.last()
                && last.first().is_some_and(|&s| mq.is_connector(s))
                && (curr.first().is_some_and(|&s| mq.is_connector(s))
                    || (curr.is_empty() && mq.in_layer(Layer::Intersection, p)))
            {
                let near: RouteEntry = last
                    .iter()
                    .copied()
                    .filter(|&s| mq.seg_distance(s, p) < jitter_radius)
                    .collect();
                if !near.is_empty() {
                    curr = near;
                }
            }
        }
        route.push(curr.clone());
    }
    remove_extra_lane_connectors(mq, route)
}

/// `remove_extra_lane_connectors`: walking backwards, an entry with several objects becomes
/// the next entry when that is a subset of it, or the objects that are incoming edges of the
/// next entry's lane.
pub fn remove_extra_lane_connectors(
    mq: &MapQuery<'_>,
    mut route: Vec<RouteEntry>,
) -> Vec<RouteEntry> {
    route.reverse();
    for ind in 1..route.len() {
        let curr = route[ind].clone();
        if curr.len() <= 1 {
            continue;
        }
        if curr.len() > route[ind - 1].len() && route[ind - 1].iter().all(|o| curr.contains(o)) {
            route[ind] = route[ind - 1].clone();
        }
        if let Some(&next) = route[ind - 1].first()
            && !mq.is_connector(next)
        {
            let incoming = mq.predecessors(next);
            let keep: RouteEntry = curr.iter().copied().filter(|o| incoming.contains(o)).collect();
            if !keep.is_empty() {
                route[ind] = keep;
            }
        }
    }
    route.reverse();
    route
}

/// The route entries of the four footprint corners, in nuPlan's order FL, RL, RR, FR.
pub type CornerEntries = [RouteEntry; 4];

fn push_unique(v: &mut RouteEntry, from: &[SegIdx]) {
    for &s in from {
        if !v.contains(&s) {
            v.push(s);
        }
    }
}

/// `extract_corners_route`: per corner, the candidates (every object the corners were in at
/// the previous pose) containing it, else a map query.
pub fn corners_route(mq: &MapQuery<'_>, footprints: &[[Point; 4]]) -> Vec<CornerEntries> {
    let mut out = Vec::with_capacity(footprints.len());
    let mut cand: RouteEntry = Vec::new();
    for (ind, corners) in footprints.iter().enumerate() {
        let mut entry: CornerEntries = Default::default();
        let mut next: RouteEntry = Vec::new();
        for (k, &c) in corners.iter().enumerate() {
            let mut obj =
                if cand.is_empty() { Vec::new() } else { route_obj_with_candidates(mq, c, &cand) };
            if obj.is_empty() {
                obj = mq.current_route_objects(c);
                // The devkit grows the candidate set here only at the second pose.
                if ind == 1 {
                    push_unique(&mut cand, &obj);
                }
            }
            push_unique(&mut next, &obj);
            entry[k] = obj;
        }
        out.push(entry);
        cand = next;
    }
    out
}

/// Where the four corners are: `Some(empty)` when all four are outside every lane and
/// connector ("non-drivable"), `None` when they are in different, unconnected objects (or
/// only some are outside), `Some(objects)` for the common or connected objects.
pub type CornerLanes = Option<Vec<SegIdx>>;

fn edges_of(mq: &MapQuery<'_>, objs: &[SegIdx], outgoing: bool) -> Vec<SegIdx> {
    let mut v = Vec::new();
    for &o in objs {
        push_unique(&mut v, if outgoing { mq.successors(o) } else { mq.predecessors(o) });
    }
    v
}

fn union(a: &[SegIdx], b: &[SegIdx]) -> Vec<SegIdx> {
    let mut v = a.to_vec();
    push_unique(&mut v, b);
    v
}

fn inter(a: &[SegIdx], b: &[SegIdx]) -> Vec<SegIdx> {
    a.iter().copied().filter(|x| b.contains(x)).collect()
}

/// `extract_common_or_connecting_route_objs` for one pose.
pub fn common_or_connected(mq: &MapQuery<'_>, c: &CornerEntries) -> CornerLanes {
    let empty = c.iter().filter(|e| e.is_empty()).count();
    if empty == 4 {
        return Some(Vec::new());
    }
    if empty > 0 {
        return None;
    }
    let [fl, rl, rr, fr] = c;
    let mut common = inter(fl, rl);
    common = inter(&common, rr);
    common = inter(&common, fr);
    if !common.is_empty() {
        common.sort_unstable();
        return Some(common);
    }
    let rr_or_out = union(rr, &edges_of(mq, rr, true));
    let rl_or_out = union(rl, &edges_of(mq, rl, true));
    let rear = union(&inter(rl, &rr_or_out), &inter(rr, &rl_or_out));
    if rear.is_empty() {
        return None;
    }
    let fl_or_in = union(fl, &edges_of(mq, fl, false));
    let fr_or_in = union(fr, &edges_of(mq, fr, false));
    let mut all = inter(&inter(&fl_or_in, &rr_or_out), &inter(&fr_or_in, &rl_or_out));
    if all.is_empty() {
        return None;
    }
    all.sort_unstable();
    all.dedup();
    Some(all)
}

/// `get_common_or_connected_route_objs_of_corners` (recomputed only when the corner entries
/// change, as the devkit does; the result is the same either way).
pub fn corner_lanes(mq: &MapQuery<'_>, corners: &[CornerEntries]) -> Vec<CornerLanes> {
    let mut out: Vec<CornerLanes> = Vec::with_capacity(corners.len());
    for (i, c) in corners.iter().enumerate() {
        if i > 0 && corners[i - 1] == *c {
            let prev = out[i - 1].clone();
            out.push(prev);
        } else {
            out.push(common_or_connected(mq, c));
        }
    }
    out
}

/// `T_in_lane` as a flag per pose: the corners are in one lane or in connected lanes.
pub fn in_lane_flags(lanes: &[CornerLanes]) -> Vec<bool> {
    lanes.iter().map(|l| l.as_ref().is_some_and(|v| !v.is_empty())).collect()
}

/// One lane change (`LaneChangeData`; informational, not scored).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct LaneChange {
    /// When the corners left the initial lane, microseconds.
    pub start_us: i64,
    /// Until the corners were in common or connected objects again, microseconds.
    pub duration_us: i64,
    /// Whether they ended in a lane other than the initial one (or its outgoing edges).
    pub success: bool,
}

/// `find_lane_changes`: a change opens when the corner lanes go from a set to `None` and
/// closes at the next non-`None` pose.
pub fn find_lane_changes(
    mq: &MapQuery<'_>,
    timestamps: &[i64],
    lanes: &[CornerLanes],
) -> Vec<LaneChange> {
    let mut out = Vec::new();
    let mut open: Option<(i64, Vec<SegIdx>)> = None;
    for i in 1..lanes.len() {
        match (&open, &lanes[i]) {
            (None, None) => {
                if let Some(initial) = lanes[i - 1].as_ref().filter(|v| !v.is_empty()) {
                    open = Some((timestamps[i], initial.clone()));
                }
            }
            (Some((start, initial)), Some(fin)) => {
                let success = if fin.is_empty() {
                    false
                } else {
                    let init_or_out = union(initial, &edges_of(mq, initial, true));
                    inter(&init_or_out, fin).is_empty()
                };
                out.push(LaneChange {
                    start_us: *start,
                    duration_us: timestamps[i] - start,
                    success,
                });
                open = None;
            }
            _ => {}
        }
    }
    if let (Some((start, _)), Some(last)) = (open, timestamps.last()) {
        out.push(LaneChange { start_us: start, duration_us: last - start, success: false });
    }
    out
}

/// `get_route_simplified`: drop empty entries and entries sharing an object with the last kept.
pub fn route_simplified(route: &[RouteEntry]) -> Vec<RouteEntry> {
    let mut out: Vec<RouteEntry> = Vec::new();
    for e in route {
        if e.is_empty() {
            continue;
        }
        match out.last() {
            None => out.push(e.clone()),
            Some(last) => {
                if !e.iter().any(|o| last.contains(o)) {
                    out.push(e.clone());
                }
            }
        }
    }
    out
}

/// One node of the expert route: a roadblock (or roadblock connector) and the baseline of the
/// first lane of the entry that entered it (`RouteBaselineRoadBlockPair`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub struct RouteNode {
    /// Roadblock id.
    pub roadblock: RoadblockId,
    /// The lane / connector whose baseline measures progress in it.
    pub baseline: SegIdx,
}

/// `get_route_baseline_roadblock_linkedlist`: one node per change of roadblock.
pub fn roadblock_route(mq: &MapQuery<'_>, simplified: &[RouteEntry]) -> Vec<RouteNode> {
    let mut out: Vec<RouteNode> = Vec::new();
    let mut prev: Option<RoadblockId> = None;
    for e in simplified {
        if let Some(&s) = e.first() {
            let rb = mq.map().segments[s].roadblock;
            if prev != Some(rb) {
                prev = Some(rb);
                out.push(RouteNode { roadblock: rb, baseline: s });
            }
        }
    }
    out
}
