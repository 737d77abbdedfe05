//! Plane geometry in f64: poses, polylines with arc length, polygons.
//!
//! Kept here (not in soe-sim) because the map index, the validator and the metrics all need
//! the same projection and containment rules; one implementation keeps them consistent.

use glam::DVec2;
use serde::{Deserialize, Serialize};
use std::f64::consts::PI;

/// A point in the map frame, metres.
pub type Point = DVec2;

/// A planar pose: position in metres, heading in radians (counter-clockwise from +x).
#[derive(Debug, Clone, Copy, PartialEq, Default, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Pose {
    /// x in metres.
    pub x: f64,
    /// y in metres.
    pub y: f64,
    /// Heading in radians.
    pub heading: f64,
}

impl Pose {
    /// A pose from its parts.
    pub const fn new(x: f64, y: f64, heading: f64) -> Self {
        Self { x, y, heading }
    }
    /// The position as a point.
    pub fn point(&self) -> Point {
        DVec2::new(self.x, self.y)
    }
    /// The unit vector along the heading.
    pub fn direction(&self) -> DVec2 {
        DVec2::new(self.heading.cos(), self.heading.sin())
    }
    /// The pose moved `d` metres along its own heading (e.g. rear axle to box centre).
    pub fn forward(&self, d: f64) -> Pose {
        let (s, c) = self.heading.sin_cos();
        Pose::new(self.x + d * c, self.y + d * s, self.heading)
    }
    /// Whether every component is finite.
    pub fn is_finite(&self) -> bool {
        self.x.is_finite() && self.y.is_finite() && self.heading.is_finite()
    }
    /// A point given in this pose's local frame, expressed in the global frame.
    pub fn transform_point(&self, local: Point) -> Point {
        let (s, c) = self.heading.sin_cos();
        DVec2::new(self.x + c * local.x - s * local.y, self.y + s * local.x + c * local.y)
    }
    /// A global point expressed in this pose's local frame.
    pub fn inverse_transform_point(&self, global: Point) -> Point {
        let (s, c) = self.heading.sin_cos();
        let d = global - self.point();
        DVec2::new(c * d.x + s * d.y, -s * d.x + c * d.y)
    }
}

/// Wraps an angle into [-pi, pi), as nuPlan's `principal_value`.
pub fn wrap_angle(a: f64) -> f64 {
    let w = (a + PI).rem_euclid(2.0 * PI) - PI;
    // rem_euclid can return 2*pi for tiny negative inputs through rounding.
    if w >= PI { w - 2.0 * PI } else { w }
}

/// Smallest signed difference `a - b`, wrapped into [-pi, pi).
pub fn angle_diff(a: f64, b: f64) -> f64 {
    wrap_angle(a - b)
}

/// Unwraps a heading sequence so that successive values differ by less than pi.
pub fn unwrap_angles(h: &[f64]) -> Vec<f64> {
    let mut out = Vec::with_capacity(h.len());
    let mut offset = 0.0;
    for (i, &a) in h.iter().enumerate() {
        if i > 0 {
            let d = a - h[i - 1];
            if d > PI {
                offset -= 2.0 * PI * ((d + PI) / (2.0 * PI)).floor();
            } else if d < -PI {
                offset += 2.0 * PI * ((-d + PI) / (2.0 * PI)).floor();
            }
        }
        out.push(a + offset);
    }
    out
}

/// Cumulative arc length at each vertex of a polyline (first entry 0).
pub fn cumulative_lengths(pts: &[Point]) -> Vec<f64> {
    let mut s = Vec::with_capacity(pts.len());
    let mut acc = 0.0;
    for (i, p) in pts.iter().enumerate() {
        if i > 0 {
            acc += p.distance(pts[i - 1]);
        }
        s.push(acc);
    }
    s
}

/// Closest point on segment `[a, b]` to `p`, with the segment parameter in [0, 1].
pub fn closest_on_segment(p: Point, a: Point, b: Point) -> (Point, f64) {
    let ab = b - a;
    let len2 = ab.length_squared();
    if len2 <= 0.0 {
        return (a, 0.0);
    }
    let t = ((p - a).dot(ab) / len2).clamp(0.0, 1.0);
    (a + ab * t, t)
}

/// Distance from `p` to segment `[a, b]`.
pub fn distance_to_segment(p: Point, a: Point, b: Point) -> f64 {
    closest_on_segment(p, a, b).0.distance(p)
}

/// Whether segments `[a, b]` and `[c, d]` intersect (touching counts).
pub fn segments_intersect(a: Point, b: Point, c: Point, d: Point) -> bool {
    fn orient(p: Point, q: Point, r: Point) -> f64 {
        (q - p).perp_dot(r - p)
    }
    fn on_seg(p: Point, q: Point, r: Point) -> bool {
        r.x >= p.x.min(q.x) && r.x <= p.x.max(q.x) && r.y >= p.y.min(q.y) && r.y <= p.y.max(q.y)
    }
    let d1 = orient(c, d, a);
    let d2 = orient(c, d, b);
    let d3 = orient(a, b, c);
    let d4 = orient(a, b, d);
    if ((d1 > 0.0 && d2 < 0.0) || (d1 < 0.0 && d2 > 0.0))
        && ((d3 > 0.0 && d4 < 0.0) || (d3 < 0.0 && d4 > 0.0))
    {
        return true;
    }
    (d1 == 0.0 && on_seg(c, d, a))
        || (d2 == 0.0 && on_seg(c, d, b))
        || (d3 == 0.0 && on_seg(a, b, c))
        || (d4 == 0.0 && on_seg(a, b, d))
}

/// A polyline's projection result: arc length of the closest point, the point, the distance.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Projection {
    /// Arc length from the polyline start to the closest point.
    pub s: f64,
    /// The closest point.
    pub point: Point,
    /// Euclidean distance from the query to `point`.
    pub distance: f64,
    /// Index of the segment holding the closest point.
    pub segment: usize,
}

/// Projects `p` on a polyline with precomputed cumulative lengths (as shapely's `project`:
/// the nearest point, the earliest segment on ties).
pub fn project_on_polyline(pts: &[Point], cum: &[f64], p: Point) -> Projection {
    let mut best = (f64::INFINITY, usize::MAX, pts[0], 0.0);
    scan_segments(pts, p, 0, pts.len().saturating_sub(1), &mut best);
    finish_projection(pts, cum, p, best)
}

/// Segments per chunk in [`polyline_chunks`].
pub const PROJECTION_CHUNK: usize = 16;

/// Bounds of runs of [`PROJECTION_CHUNK`] segments, for [`project_on_polyline_chunked`].
pub fn polyline_chunks(pts: &[Point]) -> Vec<(Point, Point)> {
    let nseg = pts.len().saturating_sub(1);
    (0..nseg)
        .step_by(PROJECTION_CHUNK)
        .map(|a| bounds(&pts[a..=(a + PROJECTION_CHUNK).min(nseg)]))
        .collect()
}

/// Same result as [`project_on_polyline`], visiting only the chunks whose bounds can hold a
/// nearer point: O(chunks + chunk size) instead of O(vertices) on long paths.
pub fn project_on_polyline_chunked(
    pts: &[Point],
    cum: &[f64],
    chunks: &[(Point, Point)],
    p: Point,
) -> Projection {
    project_on_polyline_range(pts, cum, chunks, p, 0, pts.len().saturating_sub(1))
}

/// The projection restricted to segments `seg_lo..seg_hi`, with the chunk pruning of
/// [`project_on_polyline_chunked`].
pub fn project_on_polyline_range(
    pts: &[Point],
    cum: &[f64],
    chunks: &[(Point, Point)],
    p: Point,
    seg_lo: usize,
    seg_hi: usize,
) -> Projection {
    let nseg = pts.len().saturating_sub(1);
    let seg_hi = seg_hi.min(nseg);
    if chunks.is_empty() || seg_lo >= seg_hi {
        return project_on_polyline(pts, cum, p);
    }
    let lb2 = |(lo, hi): &(Point, Point)| {
        let dx = (lo.x - p.x).max(p.x - hi.x).max(0.0);
        let dy = (lo.y - p.y).max(p.y - hi.y).max(0.0);
        dx * dx + dy * dy
    };
    let (c_lo, c_hi) = (seg_lo / PROJECTION_CHUNK, (seg_hi - 1) / PROJECTION_CHUNK + 1);
    let range =
        |c: usize| ((c * PROJECTION_CHUNK).max(seg_lo), ((c + 1) * PROJECTION_CHUNK).min(seg_hi));
    let first = (c_lo..c_hi.min(chunks.len()))
        .min_by(|a, b| lb2(&chunks[*a]).total_cmp(&lb2(&chunks[*b])))
        .unwrap_or(c_lo);
    let mut best = (f64::INFINITY, usize::MAX, pts[0], 0.0);
    let (a, b) = range(first);
    scan_segments(pts, p, a, b, &mut best);
    for (c, chunk) in chunks.iter().enumerate().take(c_hi).skip(c_lo) {
        if c != first && lb2(chunk) <= best.0 {
            let (a, b) = range(c);
            scan_segments(pts, p, a, b, &mut best);
        }
    }
    finish_projection(pts, cum, p, best)
}

/// Scans segments `a..b`, keeping (squared distance, segment, point, t) of the nearest; ties
/// go to the lower segment index.
fn scan_segments(pts: &[Point], p: Point, a: usize, b: usize, best: &mut (f64, usize, Point, f64)) {
    for i in a..b {
        let (q, t) = closest_on_segment(p, pts[i], pts[i + 1]);
        let d2 = q.distance_squared(p);
        if d2 < best.0 || (d2 == best.0 && i < best.1) {
            *best = (d2, i, q, t);
        }
    }
}

fn finish_projection(
    pts: &[Point],
    cum: &[f64],
    p: Point,
    best: (f64, usize, Point, f64),
) -> Projection {
    let (d2, i, q, t) = best;
    if i == usize::MAX {
        return Projection { s: 0.0, point: pts[0], distance: pts[0].distance(p), segment: 0 };
    }
    Projection { s: cum[i] + t * (cum[i + 1] - cum[i]), point: q, distance: d2.sqrt(), segment: i }
}

/// Point at arc length `s` (clamped to the polyline) and the heading of the segment there.
pub fn interpolate_polyline(pts: &[Point], cum: &[f64], s: f64) -> Pose {
    let n = pts.len();
    if n == 1 {
        return Pose::new(pts[0].x, pts[0].y, 0.0);
    }
    let total = cum[n - 1];
    let s = s.clamp(0.0, total);
    // First vertex whose arc length is >= s.
    let mut i = cum.partition_point(|&c| c < s).max(1).min(n - 1);
    // Skip zero-length segments.
    while i < n - 1 && cum[i] - cum[i - 1] <= 0.0 {
        i += 1;
    }
    let (a, b) = (pts[i - 1], pts[i]);
    let seg = cum[i] - cum[i - 1];
    let t = if seg > 0.0 { (s - cum[i - 1]) / seg } else { 0.0 };
    let p = a + (b - a) * t;
    let d = b - a;
    Pose::new(p.x, p.y, d.y.atan2(d.x))
}

/// Total arc length of a polyline (0 for fewer than two vertices).
pub fn polyline_length(pts: &[Point]) -> f64 {
    cumulative_lengths(pts).last().copied().unwrap_or(0.0)
}

/// Resamples a polyline to `segments + 1` points equally spaced by arc length (both ends
/// included): point `k` at `total * k / segments`.
pub fn resample_polyline(pts: &[Point], segments: usize) -> Vec<Point> {
    let cum = cumulative_lengths(pts);
    let total = cum.last().copied().unwrap_or(0.0);
    (0..=segments)
        .map(|k| interpolate_polyline(pts, &cum, total * k as f64 / segments as f64).point())
        .collect()
}

/// An arc-length parameterised polyline: its vertices and the cumulative arc length at each.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct Polyline {
    /// Vertices.
    pub pts: Vec<Point>,
    /// Cumulative arc length at each vertex ([`cumulative_lengths`]).
    pub cum: Vec<f64>,
}

impl Polyline {
    /// The polyline through `pts` (kept as given).
    pub fn new(pts: Vec<Point>) -> Self {
        let cum = cumulative_lengths(&pts);
        Self { pts, cum }
    }
    /// Total length, m (0 when empty).
    pub fn length(&self) -> f64 {
        self.cum.last().copied().unwrap_or(0.0)
    }
    /// Pose at arc length `s` ([`interpolate_polyline`]: clamped, segment heading).
    pub fn pose_at(&self, s: f64) -> Pose {
        interpolate_polyline(&self.pts, &self.cum, s)
    }
    /// The sub-polyline between arc lengths `s0 <= s1` (clamped): the two end points and the
    /// vertices strictly between them.
    pub fn slice(&self, s0: f64, s1: f64) -> Vec<Point> {
        let total = self.length();
        let (s0, s1) = (s0.clamp(0.0, total), s1.clamp(0.0, total));
        let a = self.cum.partition_point(|&c| c <= s0);
        let b = self.cum.partition_point(|&c| c < s1).max(a);
        let mut out = Vec::with_capacity(b - a + 2);
        out.push(self.pose_at(s0).point());
        out.extend_from_slice(&self.pts[a..b]);
        out.push(self.pose_at(s1).point());
        out
    }
}

/// Even-odd point-in-polygon test (ring given without the closing vertex).
pub fn point_in_polygon(poly: &[Point], p: Point) -> bool {
    let n = poly.len();
    if n < 3 {
        return false;
    }
    let mut inside = false;
    let mut j = n - 1;
    for i in 0..n {
        let (a, b) = (poly[i], poly[j]);
        if (a.y > p.y) != (b.y > p.y) {
            let x = a.x + (p.y - a.y) * (b.x - a.x) / (b.y - a.y);
            if p.x < x {
                inside = !inside;
            }
        }
        j = i;
    }
    inside
}

/// Distance from `p` to a polygon's boundary, 0 when `p` is inside.
pub fn distance_to_polygon(poly: &[Point], p: Point) -> f64 {
    if point_in_polygon(poly, p) {
        return 0.0;
    }
    distance_to_ring(poly, p)
}

/// Distance from `p` to a closed ring's edges.
pub fn distance_to_ring(poly: &[Point], p: Point) -> f64 {
    let n = poly.len();
    let mut best = f64::INFINITY;
    for i in 0..n {
        best = best.min(distance_to_segment(p, poly[i], poly[(i + 1) % n]));
    }
    best
}

/// Distance from `p` to an open polyline's segments (to its point when it has one; infinite
/// when empty).
pub fn distance_to_polyline(pts: &[Point], p: Point) -> f64 {
    match pts {
        [a] => a.distance(p),
        _ => {
            pts.windows(2).map(|w| distance_to_segment(p, w[0], w[1])).fold(f64::INFINITY, f64::min)
        }
    }
}

/// Twice the signed area of a ring (positive when counter-clockwise).
pub fn signed_area2(poly: &[Point]) -> f64 {
    let n = poly.len();
    (0..n).map(|i| poly[i].perp_dot(poly[(i + 1) % n])).sum()
}

/// Axis-aligned bounds `(min, max)` of a point set.
pub fn bounds(pts: &[Point]) -> (Point, Point) {
    let mut lo = DVec2::splat(f64::INFINITY);
    let mut hi = DVec2::splat(f64::NEG_INFINITY);
    for p in pts {
        lo = lo.min(*p);
        hi = hi.max(*p);
    }
    (lo, hi)
}

/// The four corners of an oriented box in nuPlan's order: front-left, rear-left, rear-right,
/// front-right (`OrientedBox.all_corners`).
pub fn box_corners(center: Pose, length: f64, width: f64) -> [Point; 4] {
    let (hl, hw) = (length / 2.0, width / 2.0);
    [
        center.transform_point(DVec2::new(hl, hw)),
        center.transform_point(DVec2::new(-hl, hw)),
        center.transform_point(DVec2::new(-hl, -hw)),
        center.transform_point(DVec2::new(hl, -hw)),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn square_containment_and_distance() {
        let sq = [
            DVec2::new(0.0, 0.0),
            DVec2::new(2.0, 0.0),
            DVec2::new(2.0, 2.0),
            DVec2::new(0.0, 2.0),
        ];
        assert!(point_in_polygon(&sq, DVec2::new(1.0, 1.0)));
        assert!(!point_in_polygon(&sq, DVec2::new(3.0, 1.0)));
        assert!((distance_to_polygon(&sq, DVec2::new(3.0, 1.0)) - 1.0).abs() < 1e-12);
        assert!(signed_area2(&sq) > 0.0);
    }

    #[test]
    fn projection_on_l_shape() {
        let pts = [DVec2::new(0.0, 0.0), DVec2::new(10.0, 0.0), DVec2::new(10.0, 10.0)];
        let cum = cumulative_lengths(&pts);
        let pr = project_on_polyline(&pts, &cum, DVec2::new(11.0, 4.0));
        assert!((pr.s - 14.0).abs() < 1e-12);
        assert!((pr.distance - 1.0).abs() < 1e-12);
        let pose = interpolate_polyline(&pts, &cum, 14.0);
        assert!((pose.y - 4.0).abs() < 1e-12 && (pose.heading - PI / 2.0).abs() < 1e-12);
    }

    #[test]
    fn crossing_segments() {
        let o = DVec2::ZERO;
        assert!(segments_intersect(
            o,
            DVec2::new(2.0, 2.0),
            DVec2::new(0.0, 2.0),
            DVec2::new(2.0, 0.0)
        ));
        assert!(!segments_intersect(
            o,
            DVec2::new(1.0, 0.0),
            DVec2::new(0.0, 1.0),
            DVec2::new(1.0, 1.0)
        ));
    }

    proptest! {
        #[test]
        fn chunked_projection_equals_the_linear_scan(
            steps in proptest::collection::vec((-3.0f64..3.0, -3.0f64..3.0), 1..120),
            px in -60.0f64..60.0, py in -60.0f64..60.0,
        ) {
            let mut pts = vec![DVec2::ZERO];
            for (dx, dy) in steps {
                let last = *pts.last().unwrap();
                pts.push(last + DVec2::new(dx + 0.5, dy));
            }
            let cum = cumulative_lengths(&pts);
            let chunks = polyline_chunks(&pts);
            let p = DVec2::new(px, py);
            // Independent brute force over every segment.
            let mut best = (f64::INFINITY, 0usize);
            for i in 0..pts.len() - 1 {
                let d = distance_to_segment(p, pts[i], pts[i + 1]);
                if d < best.0 { best = (d, i); }
            }
            let a = project_on_polyline(&pts, &cum, p);
            let b = project_on_polyline_chunked(&pts, &cum, &chunks, p);
            prop_assert!((a.distance - best.0).abs() < 1e-9);
            prop_assert_eq!(a, b);
        }

        #[test]
        fn wrap_is_in_range(a in -1e4f64..1e4) {
            let w = wrap_angle(a);
            prop_assert!((-PI..PI).contains(&w));
            prop_assert!((((a - w) / (2.0 * PI)).round() * 2.0 * PI - (a - w)).abs() < 1e-6);
        }

        #[test]
        fn unwrap_removes_jumps(h in proptest::collection::vec(-PI..PI, 2..50)) {
            let u = unwrap_angles(&h);
            for i in 1..u.len() {
                prop_assert!((u[i] - u[i - 1]).abs() <= PI + 1e-9);
                prop_assert!(angle_diff(u[i], h[i]).abs() < 1e-9);
            }
        }

        #[test]
        fn box_corners_are_on_the_box(x in -100.0f64..100.0, y in -100.0f64..100.0, h in -PI..PI,
                                      l in 0.5f64..20.0, w in 0.5f64..5.0) {
            let c = Pose::new(x, y, h);
            let k = box_corners(c, l, w);
            prop_assert!((k[0].distance(k[3]) - w).abs() < 1e-9);
            prop_assert!((k[0].distance(k[1]) - l).abs() < 1e-9);
            let mid = (k[0] + k[2]) / 2.0;
            prop_assert!(mid.distance(c.point()) < 1e-9);
            // FL is ahead and to the left of the centre.
            let fl = c.inverse_transform_point(k[0]);
            prop_assert!(fl.x > 0.0 && fl.y > 0.0);
        }
    }
}
