//! Lane-graph consistency beyond what `soe_scenario::validate_map` checks: symmetric links,
//! connected ends that meet, neighbours that share their boundary, roadblock membership.
//! Run on every generated map; the tests run it too.

use soe_scenario::geometry::Point;
use soe_scenario::{LaneId, LaneRef, Map};
use std::collections::BTreeMap;

/// How far apart the end of a lane and the start of its successor may be, m.
pub const JOIN_TOLERANCE: f64 = 0.05;

struct Seg<'a> {
    roadblock: u32,
    center: &'a [Point],
    left: &'a [Point],
    right: &'a [Point],
    succ: &'a [LaneId],
    pred: &'a [LaneId],
    left_n: Option<LaneId>,
    right_n: Option<LaneId>,
}

/// Every inconsistency found, as readable messages (empty when the graph is consistent).
pub fn check_lane_graph(map: &Map) -> Vec<String> {
    let mut segs: BTreeMap<LaneId, Seg<'_>> = BTreeMap::new();
    for (_, l) in map.lanes_and_connectors() {
        let (left_n, right_n) = match l {
            LaneRef::Lane(l) => (l.left_neighbor, l.right_neighbor),
            LaneRef::Connector(_) => (None, None),
        };
        segs.insert(
            l.id(),
            Seg {
                roadblock: l.roadblock(),
                center: l.centerline(),
                left: l.left_boundary(),
                right: l.right_boundary(),
                succ: l.successors(),
                pred: l.predecessors(),
                left_n,
                right_n,
            },
        );
    }
    let mut out = Vec::new();
    for (id, s) in &segs {
        for n in s.succ {
            match segs.get(n) {
                None => out.push(format!("lane {id}: successor {n} does not exist")),
                Some(t) => {
                    if !t.pred.contains(id) {
                        out.push(format!(
                            "lane {id} -> {n}: {n} does not list {id} as predecessor"
                        ));
                    }
                    if let (Some(a), Some(b)) = (s.center.last(), t.center.first()) {
                        let d = a.distance(*b);
                        if d > JOIN_TOLERANCE {
                            out.push(format!("lane {id} -> {n}: ends {d:.3} m apart"));
                        }
                    }
                }
            }
        }
        for p in s.pred {
            match segs.get(p) {
                None => out.push(format!("lane {id}: predecessor {p} does not exist")),
                Some(t) if !t.succ.contains(id) => {
                    out.push(format!("lane {id}: predecessor {p} does not list it as successor"))
                }
                _ => {}
            }
        }
        if let Some(l) = s.left_n {
            match segs.get(&l) {
                Some(t) if t.right_n == Some(*id) => {
                    if !same_line(s.left, t.right) {
                        out.push(format!("lane {id}: left boundary differs from {l}'s right"));
                    }
                    if t.roadblock != s.roadblock {
                        out.push(format!("lane {id}: neighbour {l} is in another roadblock"));
                    }
                }
                _ => out.push(format!("lane {id}: left neighbour {l} does not point back")),
            }
        }
        if let Some(r) = s.right_n {
            if segs.get(&r).is_none_or(|t| t.left_n != Some(*id)) {
                out.push(format!("lane {id}: right neighbour {r} does not point back"));
            }
        }
    }
    for rb in &map.roadblocks {
        for l in &rb.lanes {
            if segs.get(l).is_none_or(|s| s.roadblock != rb.id) {
                out.push(format!("roadblock {}: member {l} does not belong to it", rb.id));
            }
        }
    }
    for (id, s) in &segs {
        let listed = map.roadblocks.iter().any(|r| r.id == s.roadblock && r.lanes.contains(id));
        if !listed {
            out.push(format!("lane {id}: not listed by its roadblock {}", s.roadblock));
        }
    }
    out
}

fn same_line(a: &[Point], b: &[Point]) -> bool {
    a.len() == b.len() && a.iter().zip(b).all(|(p, q)| p.distance(*q) < 1e-6)
}
