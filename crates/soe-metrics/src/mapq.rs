//! The map queries the metrics make, over a [`MapIndex`], with per-segment acceleration built
//! lazily for the segments a scenario touches.
//!
//! The metrics ask the same few lanes thousands of times per scenario whether they contain a
//! point and where a point projects on their baseline; a lane of a long road has hundreds of
//! vertices, so the plain linear tests would dominate the scoring time. The accelerated tests
//! return exactly what the plain ones return:
//! - containment: the even-odd rule of `soe_scenario::geometry::point_in_polygon`, evaluated
//!   only on the edges of the horizontal band holding the point (an edge can flip the parity
//!   only when the point's y lies within its y range, and every such edge is in the band);
//! - projection: shapely's `project` (first segment wins on ties), skipping blocks of
//!   segments whose bounding box is farther than the best distance found.

use soe_scenario::geometry::{closest_on_segment, distance_to_polygon};
use soe_scenario::{Layer, MapIndex, Point, RoadblockId, SegIdx};
use std::cell::OnceCell;

/// A polygon with its edges bucketed by horizontal bands.
#[derive(Debug)]
struct BandedPolygon {
    ylo: f64,
    yhi: f64,
    inv_h: f64,
    bands: usize,
    /// CSR layout: edges of band k are `edges[start[k]..start[k+1]]`, each the vertex index i
    /// of the edge (poly[i], poly[i-1 mod n]) as in `point_in_polygon`.
    start: Vec<u32>,
    edges: Vec<u32>,
}

impl BandedPolygon {
    fn new(poly: &[Point]) -> Self {
        let n = poly.len();
        let (mut ylo, mut yhi) = (f64::INFINITY, f64::NEG_INFINITY);
        for p in poly {
            ylo = ylo.min(p.y);
            yhi = yhi.max(p.y);
        }
        let bands = (n / 2).clamp(1, 4096);
        let span = yhi - ylo;
        let inv_h = if span > 0.0 { bands as f64 / span } else { 0.0 };
        let mut me = Self { ylo, yhi, inv_h, bands, start: vec![0; bands + 1], edges: Vec::new() };
        if n < 3 {
            return me;
        }
        let ranges: Vec<(usize, usize)> = (0..n)
            .map(|i| {
                let (a, b) = (poly[i], poly[(i + n - 1) % n]);
                (me.band(a.y.min(b.y)), me.band(a.y.max(b.y)))
            })
            .collect();
        let mut counts = vec![0u32; bands];
        for &(k0, k1) in &ranges {
            for c in &mut counts[k0..=k1] {
                *c += 1;
            }
        }
        let mut acc = 0u32;
        for (st, c) in me.start.iter_mut().zip(&counts) {
            *st = acc;
            acc += c;
        }
        me.start[bands] = acc;
        me.edges = vec![0; acc as usize];
        let mut fill: Vec<u32> = me.start[..bands].to_vec();
        for (i, &(k0, k1)) in ranges.iter().enumerate() {
            for f in &mut fill[k0..=k1] {
                me.edges[*f as usize] = i as u32;
                *f += 1;
            }
        }
        me
    }

    /// Band of a y value, monotone in y (so an edge's band range covers every y it spans).
    fn band(&self, y: f64) -> usize {
        let k = ((y - self.ylo) * self.inv_h).floor();
        if k <= 0.0 { 0 } else { (k as usize).min(self.bands - 1) }
    }

    fn contains(&self, poly: &[Point], p: Point) -> bool {
        let n = poly.len();
        if n < 3 || !(p.y >= self.ylo && p.y <= self.yhi) {
            return false;
        }
        let k = self.band(p.y);
        let mut inside = false;
        for &i in &self.edges[self.start[k] as usize..self.start[k + 1] as usize] {
            let i = i as usize;
            let (a, b) = (poly[i], poly[(i + n - 1) % n]);
            if (a.y > p.y) != (b.y > p.y) {
                let x = a.x + (p.y - a.y) * (b.x - a.x) / (b.y - a.y);
                if p.x < x {
                    inside = !inside;
                }
            }
        }
        inside
    }
}

const BLOCK: usize = 8;
const GROUP: usize = 8;

type Aabb = (Point, Point);

fn aabb_union(boxes: &[Aabb]) -> Aabb {
    boxes
        .iter()
        .fold((Point::splat(f64::INFINITY), Point::splat(f64::NEG_INFINITY)), |(lo, hi), (a, b)| {
            (lo.min(*a), hi.max(*b))
        })
}

/// Squared distance from `p` to a box (0 inside).
fn aabb_dist2(b: &Aabb, p: Point) -> f64 {
    let dx = (b.0.x - p.x).max(p.x - b.1.x).max(0.0);
    let dy = (b.0.y - p.y).max(p.y - b.1.y).max(0.0);
    dx * dx + dy * dy
}

/// A polyline's segments in blocks of 8, blocks in groups of 8, each with a bounding box.
#[derive(Debug)]
struct BlockedLine {
    blocks: Vec<Aabb>,
    groups: Vec<Aabb>,
}

impl BlockedLine {
    fn new(pts: &[Point]) -> Self {
        let segs = pts.len().saturating_sub(1);
        let blocks: Vec<Aabb> = (0..segs.div_ceil(BLOCK))
            .map(|b| {
                let (s, e) = (b * BLOCK, ((b + 1) * BLOCK).min(segs));
                let mut lo = Point::splat(f64::INFINITY);
                let mut hi = Point::splat(f64::NEG_INFINITY);
                for p in &pts[s..=e] {
                    lo = lo.min(*p);
                    hi = hi.max(*p);
                }
                (lo, hi)
            })
            .collect();
        let groups = blocks.chunks(GROUP).map(aabb_union).collect();
        Self { blocks, groups }
    }

    /// shapely `project`: arc length of the nearest point, the first segment winning ties.
    fn project(&self, pts: &[Point], cum: &[f64], p: Point) -> f64 {
        if pts.len() < 2 {
            return 0.0;
        }
        // The linear scan starts from the first vertex (segment 0 at t = 0).
        let d0 = pts[0].distance(p);
        let (mut best_d, mut best_seg, mut best_s) = (d0, 0usize, 0.0);
        let segs = pts.len() - 1;
        let mut visit = |b: usize, best_d: &mut f64| {
            for i in b * BLOCK..((b + 1) * BLOCK).min(segs) {
                let (q, t) = closest_on_segment(p, pts[i], pts[i + 1]);
                let d = q.distance(p);
                if d < *best_d || (d == *best_d && i < best_seg) {
                    *best_d = d;
                    best_seg = i;
                    best_s = cum[i] + t * (cum[i + 1] - cum[i]);
                }
            }
        };
        let blocks_of = |g: usize| g * GROUP..((g + 1) * GROUP).min(self.blocks.len());
        let nearest = |r: std::ops::Range<usize>, boxes: &[Aabb]| {
            r.min_by(|&a, &b| aabb_dist2(&boxes[a], p).total_cmp(&aabb_dist2(&boxes[b], p)))
        };
        // Seed with the nearest block of the nearest group, to prune the rest early.
        let seed = nearest(0..self.groups.len(), &self.groups)
            .and_then(|g| nearest(blocks_of(g), &self.blocks));
        if let Some(b) = seed {
            visit(b, &mut best_d);
        }
        // Skip only boxes surely farther than the best (a relative margin for rounding).
        let far = |b: &Aabb, d: f64| aabb_dist2(b, p) > d * d * (1.0 + 1e-9);
        for g in 0..self.groups.len() {
            if far(&self.groups[g], best_d) {
                continue;
            }
            for b in blocks_of(g) {
                if Some(b) == seed || far(&self.blocks[b], best_d) {
                    continue;
                }
                visit(b, &mut best_d);
            }
        }
        // Segment 0 at t = 0 equals the initial vertex: keep s = 0 on that tie, as the scan does.
        if best_seg == 0 && best_d == d0 {
            return 0.0;
        }
        best_s
    }
}

/// Map queries for one scoring call.
#[derive(Debug)]
pub struct MapQuery<'a> {
    map: &'a MapIndex,
    polys: Vec<OnceCell<BandedPolygon>>,
    lines: Vec<OnceCell<BlockedLine>>,
}

impl<'a> MapQuery<'a> {
    /// Wraps a map index (nothing is built until asked).
    pub fn new(map: &'a MapIndex) -> Self {
        let n = map.segments.len();
        Self {
            map,
            polys: (0..n).map(|_| OnceCell::new()).collect(),
            lines: (0..n).map(|_| OnceCell::new()).collect(),
        }
    }

    /// The underlying index.
    pub fn map(&self) -> &'a MapIndex {
        self.map
    }

    /// Whether segment `s`'s polygon contains `p` (same answer as `Segment::contains`).
    pub fn seg_contains(&self, s: SegIdx, p: Point) -> bool {
        let poly = &self.map.segments[s].polygon;
        self.polys[s].get_or_init(|| BandedPolygon::new(poly)).contains(poly, p)
    }

    /// shapely `linestring.project(p)` on segment `s`'s baseline.
    pub fn project(&self, s: SegIdx, p: Point) -> f64 {
        let seg = &self.map.segments[s];
        self.lines[s].get_or_init(|| BlockedLine::new(&seg.centerline)).project(
            &seg.centerline,
            &seg.cum,
            p,
        )
    }

    /// Baseline length of segment `s`.
    pub fn length(&self, s: SegIdx) -> f64 {
        self.map.segments[s].length()
    }

    /// Whether `s` is a lane connector.
    pub fn is_connector(&self, s: SegIdx) -> bool {
        self.map.segments[s].is_connector
    }

    /// Outgoing edges of `s`.
    pub fn successors(&self, s: SegIdx) -> &'a [SegIdx] {
        &self.map.segments[s].successors
    }

    /// Incoming edges of `s`.
    pub fn predecessors(&self, s: SegIdx) -> &'a [SegIdx] {
        &self.map.segments[s].predecessors
    }

    /// shapely `polygon.distance(point)` for segment `s` (0 inside).
    pub fn seg_distance(&self, s: SegIdx, p: Point) -> f64 {
        distance_to_polygon(&self.map.segments[s].polygon, p)
    }

    /// The devkit's `get_current_route_objects`: the lane containing `p`, else every lane
    /// connector containing it. Where lanes overlap the devkit raises ("expected only one");
    /// we take the first (lowest index), a documented deviation.
    pub fn current_route_objects(&self, p: Point) -> Vec<SegIdx> {
        let lanes = self.map.containing(Layer::Lane, p);
        if let Some(&l) = lanes.first() {
            return vec![l];
        }
        self.map.containing(Layer::LaneConnector, p)
    }

    /// Whether `p` lies in an object of `layer`.
    pub fn in_layer(&self, layer: Layer, p: Point) -> bool {
        self.map.is_in_layer(layer, p)
    }

    /// Whether the roadblock (connector) `rb` contains `p`: the union of its lanes' polygons
    /// (our maps carry no separate roadblock polygon).
    pub fn roadblock_contains(&self, rb: RoadblockId, p: Point) -> bool {
        self.map.roadblocks.get(&rb).is_some_and(|v| v.iter().any(|&s| self.seg_contains(s, p)))
    }

    /// Whether the nearest drivable-area polygon is at least `thr` away (or there is none).
    pub fn far_from_drivable_area(&self, p: Point, thr: f64) -> bool {
        self.map.distance_to_layer(Layer::DrivableArea, p, thr).is_none_or(|d| d >= thr)
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use soe_scenario::builder;
    use soe_scenario::geometry::point_in_polygon;

    fn maps() -> Vec<MapIndex> {
        builder::example_set().iter().map(|s| MapIndex::new(&s.map)).collect()
    }

    proptest! {
        #[test]
        fn banded_containment_equals_the_plain_test(x in -20.0f64..420.0, y in -20.0f64..90.0) {
            for m in maps() {
                let q = MapQuery::new(&m);
                let p = Point::new(x, y);
                for (i, s) in m.segments.iter().enumerate() {
                    prop_assert_eq!(q.seg_contains(i, p), point_in_polygon(&s.polygon, p));
                }
            }
        }

        #[test]
        fn blocked_projection_equals_the_plain_scan(x in -50.0f64..450.0, y in -50.0f64..120.0) {
            for m in maps() {
                let q = MapQuery::new(&m);
                let p = Point::new(x, y);
                for (i, s) in m.segments.iter().enumerate() {
                    prop_assert_eq!(q.project(i, p), s.project(p).s);
                }
            }
        }

        #[test]
        fn banded_containment_on_random_rings(
            pts in proptest::collection::vec((-10.0f64..10.0, -10.0f64..10.0), 3..40),
            x in -11.0f64..11.0, y in -11.0f64..11.0,
        ) {
            let poly: Vec<Point> = pts.iter().map(|&(a, b)| Point::new(a, b)).collect();
            let bp = BandedPolygon::new(&poly);
            let p = Point::new(x, y);
            prop_assert_eq!(bp.contains(&poly, p), point_in_polygon(&poly, p));
            // Vertices themselves (boundary cases) agree too.
            for v in &poly {
                prop_assert_eq!(bp.contains(&poly, *v), point_in_polygon(&poly, *v));
            }
        }
    }
}
