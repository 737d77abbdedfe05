//! Convex shapes for collision and gap queries (boxes, stop lines, corridor pieces), on parry2d.
//!
//! Each shape carries its axis-aligned bounds so that the many far-apart pairs of a busy scene
//! are rejected before parry is asked.

use crate::geometry::{Point, Pose, bounds, box_corners};
use parry2d_f64::math::Pose as PPose;
use parry2d_f64::query;
use parry2d_f64::shape::ConvexPolygon;

/// A convex polygon with cached bounds.
#[derive(Debug, Clone)]
pub struct ConvexShape {
    poly: ConvexPolygon,
    lo: Point,
    hi: Point,
}

impl ConvexShape {
    /// The convex hull of `pts`; `None` for fewer than three non-collinear points.
    pub fn hull(pts: &[Point]) -> Option<Self> {
        let poly = ConvexPolygon::from_convex_hull(pts)?;
        let (lo, hi) = bounds(poly.points());
        Some(Self { poly, lo, hi })
    }

    /// An oriented box from its centre pose and size (corners FL, RL, RR, FR).
    pub fn oriented_box(center: Pose, length: f64, width: f64) -> Option<Self> {
        let c = box_corners(center, length, width);
        let poly = ConvexPolygon::from_convex_polyline(c.to_vec())?;
        let (lo, hi) = bounds(&c);
        Some(Self { poly, lo, hi })
    }

    /// The vertices, counter-clockwise.
    pub fn points(&self) -> &[Point] {
        self.poly.points()
    }

    /// Axis-aligned bounds `(min, max)`.
    pub fn bounds(&self) -> (Point, Point) {
        (self.lo, self.hi)
    }

    fn bounds_gap(&self, other: &Self) -> f64 {
        let dx = (other.lo.x - self.hi.x).max(self.lo.x - other.hi.x).max(0.0);
        let dy = (other.lo.y - self.hi.y).max(self.lo.y - other.hi.y).max(0.0);
        dx.hypot(dy)
    }

    /// Whether the two shapes overlap or touch.
    pub fn intersects(&self, other: &Self) -> bool {
        if self.bounds_gap(other) > 0.0 {
            return false;
        }
        let id = PPose::IDENTITY;
        query::intersection_test(&id, &self.poly, &id, &other.poly).is_ok_and(|r| r.intersecting)
    }

    /// Separation distance, 0 when they overlap.
    pub fn distance(&self, other: &Self) -> f64 {
        let id = PPose::IDENTITY;
        query::distance(&id, &self.poly, &id, &other.poly).map_or(f64::INFINITY, |d| d.distance)
    }

    /// Lower bound of the distance from bounds alone (cheap pre-filter).
    pub fn distance_lower_bound(&self, other: &Self) -> f64 {
        self.bounds_gap(other)
    }

    /// Distance from the segment `[a, b]` to this shape (0 when they meet).
    pub fn distance_to_segment(&self, a: Point, b: Point) -> f64 {
        if self.intersects_segment(a, b) {
            return 0.0;
        }
        let pts = self.points();
        let n = pts.len();
        let mut best = f64::INFINITY;
        for i in 0..n {
            let (c, d) = (pts[i], pts[(i + 1) % n]);
            best = best
                .min(crate::geometry::distance_to_segment(a, c, d))
                .min(crate::geometry::distance_to_segment(b, c, d))
                .min(crate::geometry::distance_to_segment(c, a, b));
        }
        best
    }

    /// Whether the segment `[a, b]` meets this shape.
    pub fn intersects_segment(&self, a: Point, b: Point) -> bool {
        let pts = self.points();
        if crate::geometry::point_in_polygon(pts, a) {
            return true;
        }
        let n = pts.len();
        (0..n).any(|i| crate::geometry::segments_intersect(a, b, pts[i], pts[(i + 1) % n]))
    }
}

/// A union of convex pieces (e.g. a box plus its buffered path ahead).
#[derive(Debug, Clone, Default)]
pub struct CompoundShape {
    /// The pieces.
    pub parts: Vec<ConvexShape>,
}

impl CompoundShape {
    /// Axis-aligned bounds of all pieces.
    pub fn bounds(&self) -> (Point, Point) {
        let mut lo = Point::splat(f64::INFINITY);
        let mut hi = Point::splat(f64::NEG_INFINITY);
        for p in &self.parts {
            let (a, b) = p.bounds();
            lo = lo.min(a);
            hi = hi.max(b);
        }
        (lo, hi)
    }
    /// A cheap lower bound of [`CompoundShape::distance`] from the bounds alone.
    pub fn distance_lower_bound(&self, other: &CompoundShape) -> f64 {
        let ((alo, ahi), (blo, bhi)) = (self.bounds(), other.bounds());
        let dx = (blo.x - ahi.x).max(alo.x - bhi.x).max(0.0);
        let dy = (blo.y - ahi.y).max(alo.y - bhi.y).max(0.0);
        dx.hypot(dy)
    }
    /// Whether any piece of `self` meets any piece of `other`.
    pub fn intersects(&self, other: &CompoundShape) -> bool {
        self.parts.iter().any(|a| other.parts.iter().any(|b| a.intersects(b)))
    }
    /// Smallest distance between pieces.
    pub fn distance(&self, other: &CompoundShape) -> f64 {
        let mut best = f64::INFINITY;
        for a in &self.parts {
            for b in &other.parts {
                if a.distance_lower_bound(b) < best {
                    best = best.min(a.distance(b));
                }
            }
        }
        best
    }
}

/// A polyline buffered by a half width, kept as segments (no polygons are built): the corridor
/// an agent or planner looks along. Joins and caps are round, so it reaches at most
/// `half_width` past each end beyond a flat-capped buffer.
#[derive(Debug, Clone)]
pub struct Corridor {
    pts: Vec<Point>,
    half_width: f64,
    lo: Point,
    hi: Point,
    /// Padded bounds of runs of `CHUNK` segments, to skip most segments of a long corridor.
    chunks: Vec<(Point, Point, usize, usize)>,
}

const CHUNK: usize = 8;

impl Corridor {
    /// A corridor along `pts`.
    pub fn new(pts: Vec<Point>, half_width: f64) -> Self {
        let (lo, hi) = bounds(&pts);
        let pad = Point::splat(half_width);
        let nseg = pts.len().saturating_sub(1);
        let chunks = (0..nseg)
            .step_by(CHUNK)
            .map(|start| {
                let end = (start + CHUNK).min(nseg);
                let (clo, chi) = bounds(&pts[start..=end]);
                (clo - pad, chi + pad, start, end)
            })
            .collect();
        Self { pts, half_width, lo: lo - pad, hi: hi + pad, chunks }
    }

    /// Whether any piece of `shape` comes within the half width of the centre polyline.
    pub fn meets(&self, shape: &CompoundShape) -> bool {
        let apart = |plo: Point, phi: Point, lo: Point, hi: Point| {
            phi.x < lo.x || plo.x > hi.x || phi.y < lo.y || plo.y > hi.y
        };
        shape.parts.iter().any(|part| {
            let (plo, phi) = part.bounds();
            if apart(plo, phi, self.lo, self.hi) {
                return false;
            }
            self.chunks.iter().any(|&(clo, chi, start, end)| {
                if apart(plo, phi, clo, chi) {
                    return false;
                }
                (start..end).any(|i| {
                    let (a, b) = (self.pts[i], self.pts[i + 1]);
                    let pad = Point::splat(self.half_width);
                    if apart(plo, phi, a.min(b) - pad, a.max(b) + pad) {
                        return false;
                    }
                    part.distance_to_segment(a, b) <= self.half_width
                })
            })
        })
    }
}

/// Buffers a polyline by `half_width` on each side with flat caps, as convex quads per segment.
pub fn buffered_polyline(pts: &[Point], half_width: f64) -> CompoundShape {
    let mut parts = Vec::with_capacity(pts.len().saturating_sub(1));
    for w in pts.windows(2) {
        let d = w[1] - w[0];
        let len = d.length();
        if len <= 1e-9 {
            continue;
        }
        let n = d.perp() / len * half_width;
        if let Some(s) = ConvexShape::hull(&[w[0] + n, w[0] - n, w[1] - n, w[1] + n]) {
            parts.push(s);
        }
    }
    CompoundShape { parts }
}

#[cfg(test)]
mod tests {
    use super::*;
    use glam::DVec2;

    #[test]
    fn boxes_touch_and_separate() {
        let a = ConvexShape::oriented_box(Pose::new(0.0, 0.0, 0.0), 4.0, 2.0).unwrap();
        let b = ConvexShape::oriented_box(Pose::new(4.5, 0.0, 0.0), 4.0, 2.0).unwrap();
        let c = ConvexShape::oriented_box(Pose::new(3.5, 0.0, 0.3), 4.0, 2.0).unwrap();
        assert!(!a.intersects(&b));
        assert!((a.distance(&b) - 0.5).abs() < 1e-9);
        assert!(a.intersects(&c));
        assert_eq!(a.distance(&c), 0.0);
    }

    #[test]
    fn corridor_meets_box_ahead() {
        let path = [DVec2::new(0.0, 0.0), DVec2::new(10.0, 0.0), DVec2::new(20.0, 0.0)];
        let cor = buffered_polyline(&path, 1.0);
        let ahead = CompoundShape {
            parts: vec![ConvexShape::oriented_box(Pose::new(15.0, 1.5, 0.0), 4.0, 2.0).unwrap()],
        };
        let aside = CompoundShape {
            parts: vec![ConvexShape::oriented_box(Pose::new(15.0, 3.5, 0.0), 4.0, 2.0).unwrap()],
        };
        assert!(cor.intersects(&ahead));
        assert!(!cor.intersects(&aside));
        assert!((cor.distance(&aside) - 1.5).abs() < 1e-9);
    }
}
