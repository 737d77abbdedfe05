//! Semantic validation: what the type system and the RON parser cannot check.
//!
//! Every problem names the element by its path in the document (`map.lanes[12].centerline[3]`)
//! so that a user can find it in a file of thousands of lines.

use crate::geometry::{Point, polyline_length, signed_area2};
use crate::map::{LaneId, LaneRef, Map};
use crate::scenario::{FORMAT_VERSION, LOG_INTERVAL_US, Scenario};
use std::collections::{HashMap, HashSet};
use std::fmt;

/// What kind of problem a validation error reports (stable, for tests and tooling).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash)]
pub enum InvalidKind {
    /// `format_version` is not the one this build reads.
    UnsupportedVersion,
    /// A NaN or infinite number.
    NonFinite,
    /// Time stamps that do not strictly increase.
    NonMonotonicTime,
    /// A time step far from the nominal 0.1 s.
    IrregularTime,
    /// A polyline or polygon with too few points.
    EmptyPolyline,
    /// A polyline of zero length or a polygon of zero area.
    DegeneratePolyline,
    /// A reference to an id that does not exist.
    DanglingId,
    /// Two elements with one id.
    DuplicateId,
    /// A non-positive box size or speed limit.
    NonPositiveSize,
    /// A per-step series whose length differs from the time stamps'.
    LengthMismatch,
    /// An index or count out of range.
    OutOfRange,
    /// A polygon whose boundary crosses itself (a bow tie): its area and containment are
    /// meaningless.
    SelfIntersecting,
}

/// One validation problem.
#[derive(Debug, Clone, PartialEq, Eq)]
pub struct ValidationError {
    /// The kind of problem.
    pub kind: InvalidKind,
    /// Element path in the document, e.g. `map.lanes[12].centerline[3]`.
    pub location: String,
    /// What is wrong.
    pub reason: String,
}

impl fmt::Display for ValidationError {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}: {}", self.location, self.reason)
    }
}

/// Largest allowed deviation of one log step from 0.1 s (real 10 Hz logs jitter by a few ms).
pub const MAX_STEP_JITTER_US: i64 = 20_000;

struct Checker {
    errors: Vec<ValidationError>,
}

impl Checker {
    fn push(&mut self, kind: InvalidKind, location: impl Into<String>, reason: impl Into<String>) {
        self.errors.push(ValidationError {
            kind,
            location: location.into(),
            reason: reason.into(),
        });
    }

    fn finite(&mut self, loc: impl Fn() -> String, values: &[(&str, f64)]) {
        for (name, v) in values {
            if !v.is_finite() {
                self.push(
                    InvalidKind::NonFinite,
                    format!("{}.{name}", loc()),
                    format!("{v} is not finite"),
                );
            }
        }
    }

    fn polyline(&mut self, loc: &str, pts: &[Point]) {
        if pts.len() < 2 {
            self.push(
                InvalidKind::EmptyPolyline,
                loc,
                format!("needs at least 2 points, has {}", pts.len()),
            );
            return;
        }
        let mut ok = true;
        for (k, p) in pts.iter().enumerate() {
            if !p.is_finite() {
                self.push(
                    InvalidKind::NonFinite,
                    format!("{loc}[{k}]"),
                    format!("point ({}, {}) is not finite", p.x, p.y),
                );
                ok = false;
            }
        }
        if ok {
            let len = polyline_length(pts);
            if len <= 1e-6 {
                self.push(
                    InvalidKind::DegeneratePolyline,
                    loc,
                    format!("has zero length ({len} m)"),
                );
            }
        }
    }

    fn polygon(&mut self, loc: &str, pts: &[Point]) {
        if pts.len() < 3 {
            self.push(
                InvalidKind::EmptyPolyline,
                loc,
                format!("a polygon needs at least 3 points, has {}", pts.len()),
            );
            return;
        }
        let mut ok = true;
        for (k, p) in pts.iter().enumerate() {
            if !p.is_finite() {
                self.push(
                    InvalidKind::NonFinite,
                    format!("{loc}[{k}]"),
                    format!("point ({}, {}) is not finite", p.x, p.y),
                );
                ok = false;
            }
        }
        if !ok {
            return;
        }
        // Crossing first: a symmetric bow tie also has zero signed area.
        if let Some((i, j)) = first_self_crossing(pts) {
            self.push(
                InvalidKind::SelfIntersecting,
                loc,
                format!(
                    "edge {i} ({i}->{}) crosses edge {j} ({j}->{})",
                    i + 1,
                    (j + 1) % pts.len()
                ),
            );
        } else if signed_area2(pts).abs() <= 1e-9 {
            self.push(InvalidKind::DegeneratePolyline, loc, "polygon has zero area");
        }
    }
}

/// The first pair of non-adjacent edges `(i, j)`, `i < j`, of a closed polygon that cross
/// properly (each edge has the other's end points strictly on opposite sides). Touching and
/// collinear overlaps are not reported: real map polygons have them where rings are stitched.
/// A sweep over the edges sorted by their smallest x, so a polygon of thousands of points
/// costs about n log n plus the pairs whose x ranges overlap.
pub fn first_self_crossing(pts: &[Point]) -> Option<(usize, usize)> {
    let n = pts.len();
    if n < 4 {
        return None;
    }
    let edge = |i: usize| (pts[i], pts[(i + 1) % n]);
    let mut order: Vec<usize> = (0..n).collect();
    let min_x = |i: usize| {
        let (a, b) = edge(i);
        a.x.min(b.x)
    };
    order.sort_by(|&a, &b| min_x(a).total_cmp(&min_x(b)).then(a.cmp(&b)));
    let orient = |p: Point, q: Point, r: Point| (q - p).perp_dot(r - p);
    let mut best: Option<(usize, usize)> = None;
    for (k, &i) in order.iter().enumerate() {
        let (a, b) = edge(i);
        let max_x = a.x.max(b.x);
        for &j in &order[k + 1..] {
            let (c, d) = edge(j);
            if c.x.min(d.x) > max_x {
                break;
            }
            let adjacent = i.abs_diff(j) == 1 || i.abs_diff(j) == n - 1;
            if adjacent {
                continue;
            }
            let (d1, d2) = (orient(c, d, a), orient(c, d, b));
            let (d3, d4) = (orient(a, b, c), orient(a, b, d));
            if d1 * d2 < 0.0 && d3 * d4 < 0.0 {
                let pair = (i.min(j), i.max(j));
                if best.is_none_or(|b| pair < b) {
                    best = Some(pair);
                }
            }
        }
    }
    best
}

/// Validates a map on its own.
pub fn validate_map(map: &Map) -> Vec<ValidationError> {
    let mut c = Checker { errors: Vec::new() };
    check_map(&mut c, map);
    c.errors
}

fn check_map(c: &mut Checker, map: &Map) {
    let mut lane_ids: HashMap<LaneId, String> = HashMap::new();
    for (i, l) in map.lanes_and_connectors() {
        let base = format!("map.{}[{i}]", l.layer());
        if let Some(prev) = lane_ids.insert(l.id(), base.clone()) {
            c.push(
                InvalidKind::DuplicateId,
                format!("{base}.id"),
                format!("lane id {} is also used by {prev}", l.id()),
            );
        }
    }
    let mut rb_ids = HashSet::new();
    for (i, r) in map.roadblocks.iter().enumerate() {
        if !rb_ids.insert(r.id) {
            c.push(
                InvalidKind::DuplicateId,
                format!("map.roadblocks[{i}].id"),
                format!("roadblock id {} is used twice", r.id),
            );
        }
    }
    let stop_ids: HashSet<u32> = map.stop_lines.iter().map(|s| s.id).collect();
    let inter_ids: HashSet<u32> = map.intersections.iter().map(|s| s.id).collect();
    let lane_ref = |c: &mut Checker, loc: String, id: LaneId| {
        if !lane_ids.contains_key(&id) {
            c.push(InvalidKind::DanglingId, loc, format!("lane id {id} does not exist"));
        }
    };
    for (i, l) in map.lanes_and_connectors() {
        let base = format!("map.{}[{i}]", l.layer());
        c.polyline(&format!("{base}.centerline"), l.centerline());
        c.polyline(&format!("{base}.left_boundary"), l.left_boundary());
        c.polyline(&format!("{base}.right_boundary"), l.right_boundary());
        check_speed(c, &base, l.speed_limit());
        for (k, s) in l.successors().iter().enumerate() {
            lane_ref(c, format!("{base}.successors[{k}]"), *s);
        }
        for (k, s) in l.predecessors().iter().enumerate() {
            lane_ref(c, format!("{base}.predecessors[{k}]"), *s);
        }
        match l {
            LaneRef::Lane(l) => {
                if let Some(n) = l.left_neighbor {
                    lane_ref(c, format!("{base}.left_neighbor"), n);
                }
                if let Some(n) = l.right_neighbor {
                    lane_ref(c, format!("{base}.right_neighbor"), n);
                }
            }
            LaneRef::Connector(l) => {
                for (k, s) in l.stop_lines.iter().enumerate() {
                    if !stop_ids.contains(s) {
                        c.push(
                            InvalidKind::DanglingId,
                            format!("{base}.stop_lines[{k}]"),
                            format!("stop line id {s} does not exist"),
                        );
                    }
                }
                if let Some(x) = l.intersection {
                    if !inter_ids.contains(&x) {
                        c.push(
                            InvalidKind::DanglingId,
                            format!("{base}.intersection"),
                            format!("intersection id {x} does not exist"),
                        );
                    }
                }
            }
        }
        if !rb_ids.contains(&l.roadblock()) {
            c.push(
                InvalidKind::DanglingId,
                format!("{base}.roadblock"),
                format!("roadblock id {} does not exist", l.roadblock()),
            );
        }
    }
    for (i, r) in map.roadblocks.iter().enumerate() {
        for (k, l) in r.lanes.iter().enumerate() {
            lane_ref(c, format!("map.roadblocks[{i}].lanes[{k}]"), *l);
        }
        // Each list on its own, so that the location is a real element path.
        for (field, ids) in [("successors", &r.successors), ("predecessors", &r.predecessors)] {
            for (k, s) in ids.iter().enumerate() {
                if !rb_ids.contains(s) {
                    c.push(
                        InvalidKind::DanglingId,
                        format!("map.roadblocks[{i}].{field}[{k}]"),
                        format!("roadblock id {s} does not exist"),
                    );
                }
            }
        }
    }
    for (i, x) in map.crosswalks.iter().enumerate() {
        c.polygon(&format!("map.crosswalks[{i}].polygon"), &x.polygon);
    }
    for (i, x) in map.stop_lines.iter().enumerate() {
        c.polygon(&format!("map.stop_lines[{i}].polygon"), &x.polygon);
    }
    for (i, x) in map.intersections.iter().enumerate() {
        c.polygon(&format!("map.intersections[{i}].polygon"), &x.polygon);
    }
    for (i, x) in map.drivable_area.iter().enumerate() {
        c.polygon(&format!("map.drivable_area[{i}]"), x);
    }
}

fn check_speed(c: &mut Checker, base: &str, v: Option<f64>) {
    if let Some(v) = v {
        if !v.is_finite() {
            c.push(
                InvalidKind::NonFinite,
                format!("{base}.speed_limit"),
                format!("{v} is not finite"),
            );
        } else if v <= 0.0 {
            c.push(
                InvalidKind::NonPositiveSize,
                format!("{base}.speed_limit"),
                format!("speed limit {v} m/s must be positive (omit it for none)"),
            );
        }
    }
}

/// Validates a whole scenario; returns every problem found.
pub fn validate_scenario(s: &Scenario) -> Vec<ValidationError> {
    let mut c = Checker { errors: Vec::new() };
    if s.format_version != FORMAT_VERSION {
        c.push(
            InvalidKind::UnsupportedVersion,
            "format_version",
            format!(
                "version {} is not supported (this build reads {FORMAT_VERSION})",
                s.format_version
            ),
        );
        return c.errors;
    }
    check_map(&mut c, &s.map);
    let n = s.timestamps_us.len();
    if n < 2 {
        c.push(
            InvalidKind::OutOfRange,
            "timestamps_us",
            format!("needs at least 2 time stamps, has {n}"),
        );
    }
    for k in 1..n {
        // Saturating: a crafted file may hold i64::MIN and i64::MAX side by side.
        let d = s.timestamps_us[k].saturating_sub(s.timestamps_us[k - 1]);
        if d <= 0 {
            c.push(
                InvalidKind::NonMonotonicTime,
                format!("timestamps_us[{k}]"),
                format!("{} does not follow {}", s.timestamps_us[k], s.timestamps_us[k - 1]),
            );
        } else if (d - LOG_INTERVAL_US).abs() > MAX_STEP_JITTER_US {
            c.push(
                InvalidKind::IrregularTime,
                format!("timestamps_us[{k}]"),
                format!("step of {d} us is not 0.1 s +- {} us", MAX_STEP_JITTER_US),
            );
        }
    }
    // `t0_index + 1 >= n` without overflowing for a huge t0_index.
    if s.t0_index >= n.saturating_sub(1) {
        c.push(
            InvalidKind::OutOfRange,
            "t0_index",
            format!("t0_index {} leaves no iteration to simulate in {n} time stamps", s.t0_index),
        );
    }
    if s.ego.len() != n {
        c.push(
            InvalidKind::LengthMismatch,
            "ego",
            format!("has {} states for {n} time stamps", s.ego.len()),
        );
    }
    for (k, e) in s.ego.iter().enumerate() {
        if !e.is_finite() {
            c.push(InvalidKind::NonFinite, format!("ego[{k}]"), "has a non-finite field");
        }
        if s.timestamps_us.get(k).is_some_and(|t| *t != e.timestamp_us) {
            c.push(
                InvalidKind::LengthMismatch,
                format!("ego[{k}].timestamp_us"),
                format!(
                    "{} differs from timestamps_us[{k}] = {}",
                    e.timestamp_us, s.timestamps_us[k]
                ),
            );
        }
    }
    let mut agent_ids = HashSet::new();
    for (i, a) in s.agents.iter().enumerate() {
        let base = format!("agents[{i}]");
        if !agent_ids.insert(a.id) {
            c.push(
                InvalidKind::DuplicateId,
                format!("{base}.id"),
                format!("track id {} is used twice", a.id),
            );
        }
        c.finite(
            || base.clone(),
            &[("length", a.length), ("width", a.width), ("height", a.height)],
        );
        if a.length <= 0.0 || a.width <= 0.0 || a.height <= 0.0 {
            c.push(
                InvalidKind::NonPositiveSize,
                base.clone(),
                format!("box {} x {} x {} m must be positive", a.length, a.width, a.height),
            );
        }
        if a.states.len() != n {
            c.push(
                InvalidKind::LengthMismatch,
                format!("{base}.states"),
                format!("has {} entries for {n} time stamps", a.states.len()),
            );
        }
        for (k, st) in a.states.iter().enumerate() {
            if let Some(st) = st {
                if !st.is_finite() {
                    c.push(
                        InvalidKind::NonFinite,
                        format!("{base}.states[{k}]"),
                        "has a non-finite field",
                    );
                }
            }
        }
    }
    let connectors: HashSet<LaneId> = s.map.lane_connectors.iter().map(|l| l.id).collect();
    for (i, t) in s.traffic_lights.iter().enumerate() {
        if !connectors.contains(&t.lane_connector) {
            c.push(
                InvalidKind::DanglingId,
                format!("traffic_lights[{i}].lane_connector"),
                format!("lane connector id {} does not exist", t.lane_connector),
            );
        }
        if t.states.len() != n {
            c.push(
                InvalidKind::LengthMismatch,
                format!("traffic_lights[{i}].states"),
                format!("has {} entries for {n} time stamps", t.states.len()),
            );
        }
    }
    let rbs: HashSet<u32> = s.map.roadblocks.iter().map(|r| r.id).collect();
    let lanes: HashSet<LaneId> =
        s.map.lanes.iter().map(|l| l.id).chain(connectors.iter().copied()).collect();
    for (k, r) in s.route.roadblocks.iter().enumerate() {
        if !rbs.contains(r) {
            c.push(
                InvalidKind::DanglingId,
                format!("route.roadblocks[{k}]"),
                format!("roadblock id {r} does not exist"),
            );
        }
    }
    for (k, l) in s.route.lanes.iter().enumerate() {
        if !lanes.contains(l) {
            c.push(
                InvalidKind::DanglingId,
                format!("route.lanes[{k}]"),
                format!("lane id {l} does not exist"),
            );
        }
    }
    if let Some(g) = s.mission_goal {
        c.finite(|| "mission_goal".to_string(), &[("x", g.x), ("y", g.y), ("heading", g.heading)]);
    }
    c.errors
}

#[cfg(test)]
mod tests {
    use super::first_self_crossing;
    use crate::geometry::Point;

    fn pts(v: &[(f64, f64)]) -> Vec<Point> {
        v.iter().map(|&(x, y)| Point::new(x, y)).collect()
    }

    #[test]
    fn crossings_are_found_and_simple_rings_pass() {
        // Bow tie: edges 0 and 2 cross.
        assert_eq!(
            first_self_crossing(&pts(&[(0., 0.), (2., 2.), (2., 0.), (0., 2.)])),
            Some((0, 2))
        );
        // Square, also with its first point repeated at the end (a closed ring).
        let sq = [(0., 0.), (1., 0.), (1., 1.), (0., 1.)];
        assert_eq!(first_self_crossing(&pts(&sq)), None);
        let mut closed = sq.to_vec();
        closed.push((0., 0.));
        assert_eq!(first_self_crossing(&pts(&closed)), None);
        // A concave L and a ring touching itself at a vertex are not crossings.
        let l = [(0., 0.), (2., 0.), (2., 1.), (1., 1.), (1., 2.), (0., 2.)];
        assert_eq!(first_self_crossing(&pts(&l)), None);
        let touch = [(0., 0.), (2., 0.), (1., 1.), (2., 2.), (0., 2.), (1., 1.)];
        assert_eq!(first_self_crossing(&pts(&touch)), None);
        // A figure eight far along a long ring: found past the sweep's x pruning.
        let mut long: Vec<(f64, f64)> = (0..200).map(|i| (i as f64, 0.0)).collect();
        long.extend([(200., 0.), (210., 10.), (210., 0.), (200., 10.), (0., 10.)]);
        assert!(first_self_crossing(&pts(&long)).is_some());
    }
}
