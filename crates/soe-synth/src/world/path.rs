//! A driven path: the centrelines of a route's lanes and connectors joined into one
//! arc-length parameterised polyline, with smooth (vertex-interpolated) headings, the lane
//! under every stretch, and windowed signed projection for corridor queries.

use soe_scenario::geometry::{Point, Pose, angle_diff, closest_on_segment, cumulative_lengths};
use soe_scenario::{MapIndex, SegIdx};

/// A path along lanes and connectors.
#[derive(Debug, Clone, Default)]
pub struct Path {
    /// Vertices.
    pub pts: Vec<Point>,
    /// Arc length at each vertex.
    pub cum: Vec<f64>,
    /// Tangent heading at each vertex (unwrapped).
    pub heading: Vec<f64>,
    /// `(start arc length, segment)` of each stretch, ascending.
    pub segs: Vec<(f64, SegIdx)>,
}

/// A projection on a path: arc length and signed lateral offset (positive = left).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct PathPoint {
    /// Arc length of the closest point.
    pub s: f64,
    /// Signed distance, positive to the left of the path.
    pub lat: f64,
}

impl Path {
    /// A path through `pts` with the given segment stretches.
    pub fn new(mut pts: Vec<Point>, segs: Vec<(f64, SegIdx)>) -> Self {
        pts.dedup_by(|a, b| a.distance(*b) < 1e-6);
        let n = pts.len();
        let cum = cumulative_lengths(&pts);
        let mut heading = Vec::with_capacity(n);
        for i in 0..n {
            let d = match (i.checked_sub(1), (i + 1 < n).then_some(i + 1)) {
                (Some(a), Some(b)) => {
                    (pts[b] - pts[i]).normalize_or_zero() + (pts[i] - pts[a]).normalize_or_zero()
                }
                (None, Some(b)) => pts[b] - pts[i],
                (Some(a), None) => pts[i] - pts[a],
                (None, None) => Point::X,
            };
            heading.push(d.y.atan2(d.x));
        }
        for i in 1..n {
            heading[i] = heading[i - 1] + angle_diff(heading[i], heading[i - 1]);
        }
        Self { pts, cum, heading, segs }
    }

    /// The centrelines of `route` joined, shifted `lateral` metres to the left (cyclists ride
    /// near the kerb with a negative shift).
    pub fn along(map: &MapIndex, route: &[SegIdx], lateral: f64) -> Self {
        let mut pts: Vec<Point> = Vec::new();
        let mut segs = Vec::with_capacity(route.len());
        let mut len = 0.0;
        for &r in route {
            let c = &map.segments[r].centerline;
            segs.push((len, r));
            let shifted = shift_polyline(c, lateral);
            for p in shifted {
                if let Some(q) = pts.last() {
                    let d = q.distance(p);
                    if d < 1e-6 {
                        continue;
                    }
                    len += d;
                }
                pts.push(p);
            }
        }
        Self::new(pts, segs)
    }

    /// Total length.
    pub fn length(&self) -> f64 {
        self.cum.last().copied().unwrap_or(0.0)
    }

    fn locate(&self, s: f64) -> (usize, f64) {
        let n = self.pts.len();
        if n < 2 {
            return (0, 0.0);
        }
        let s = s.clamp(0.0, self.length());
        let i = self.cum.partition_point(|&c| c <= s).clamp(1, n - 1) - 1;
        let ds = self.cum[i + 1] - self.cum[i];
        (i, if ds > 0.0 { (s - self.cum[i]) / ds } else { 0.0 })
    }

    /// Pose at arc length `s` (clamped; beyond the end the path is extended straight).
    pub fn pose_at(&self, s: f64) -> Pose {
        let n = self.pts.len();
        if n < 2 {
            let p = self.pts.first().copied().unwrap_or_default();
            return Pose::new(p.x, p.y, 0.0);
        }
        if s > self.length() {
            let h = self.heading[n - 1];
            let p = self.pts[n - 1] + Point::new(h.cos(), h.sin()) * (s - self.length());
            return Pose::new(p.x, p.y, h);
        }
        let (i, t) = self.locate(s);
        let p = self.pts[i].lerp(self.pts[i + 1], t);
        Pose::new(p.x, p.y, self.heading[i] + t * (self.heading[i + 1] - self.heading[i]))
    }

    /// Index into `segs` of the stretch under arc length `s`.
    pub fn stretch_at(&self, s: f64) -> usize {
        self.segs.partition_point(|(s0, _)| *s0 <= s).max(1) - 1
    }

    /// The segment under arc length `s`.
    pub fn seg_at(&self, s: f64) -> Option<SegIdx> {
        self.segs.get(self.stretch_at(s)).map(|x| x.1)
    }

    /// Start and end arc length of stretch `k`.
    pub fn stretch_range(&self, k: usize) -> (f64, f64) {
        let s0 = self.segs.get(k).map_or(0.0, |x| x.0);
        let s1 = self.segs.get(k + 1).map_or(self.length(), |x| x.0);
        (s0, s1)
    }

    /// Projection of `p` on the stretch `[s_lo, s_hi]` of the path.
    pub fn project(&self, p: Point, s_lo: f64, s_hi: f64) -> PathPoint {
        let n = self.pts.len();
        if n < 2 {
            return PathPoint { s: 0.0, lat: f64::INFINITY };
        }
        // Segments i0..i1 (exclusive): from the one holding s_lo to the one holding s_hi.
        let i0 = self.cum.partition_point(|&c| c < s_lo).saturating_sub(1).min(n - 2);
        let i1 = self.cum.partition_point(|&c| c <= s_hi).clamp(i0 + 1, n - 1);
        let mut best = (f64::INFINITY, 0.0, 0.0);
        for i in i0..i1 {
            let (a, b) = (self.pts[i], self.pts[i + 1]);
            let (q, t) = closest_on_segment(p, a, b);
            let d2 = q.distance_squared(p);
            if d2 < best.0 {
                let side = (b - a).perp_dot(p - q).signum();
                best = (d2, self.cum[i] + t * (self.cum[i + 1] - self.cum[i]), side);
            }
        }
        let mut lat = best.0.sqrt() * best.2;
        // Beyond the ends, measure along the extended tangent.
        if best.1 <= 0.0 || best.1 >= self.length() {
            let pose = self.pose_at(best.1);
            let local = pose.inverse_transform_point(p);
            lat = local.y;
            if best.1 >= self.length() && local.x > 0.0 {
                return PathPoint { s: self.length() + local.x, lat };
            }
        }
        PathPoint { s: best.1, lat }
    }

    /// Unsigned curvature every `step` metres, from the heading change over +-1.5 m.
    pub fn curvature_samples(&self, step: f64) -> Vec<f64> {
        let n = (self.length() / step).ceil() as usize + 1;
        (0..n)
            .map(|i| {
                let s = i as f64 * step;
                let (a, b) = ((s - 1.5).max(0.0), (s + 1.5).min(self.length()));
                if b - a < 0.5 {
                    return 0.0;
                }
                (self.pose_at(b).heading - self.pose_at(a).heading).abs() / (b - a)
            })
            .collect()
    }
}

/// A polyline moved `d` metres to its left along per-vertex normals.
pub fn shift_polyline(pts: &[Point], d: f64) -> Vec<Point> {
    if d == 0.0 || pts.len() < 2 {
        return pts.to_vec();
    }
    let n = pts.len();
    (0..n)
        .map(|i| {
            let a = pts[i.saturating_sub(1)];
            let b = pts[(i + 1).min(n - 1)];
            pts[i] + (b - a).normalize_or_zero().perp() * d
        })
        .collect()
}

/// The speed envelope of a driver on a path: every `ENV_STEP` metres the largest speed that
/// respects the limit (times the driver's factor), the curve speed for its lateral-accel
/// comfort, and that can still brake at `b` m/s^2 to every lower value ahead.
#[derive(Debug, Clone, Default)]
pub struct Envelope {
    v: Vec<f64>,
}

/// Resolution of an [`Envelope`], m.
pub const ENV_STEP: f64 = 1.0;

impl Envelope {
    /// Builds it; `limit_of(seg)` gives the speed to respect on a segment.
    pub fn new(path: &Path, limit_of: impl Fn(SegIdx) -> f64, a_lat: f64, b: f64) -> Self {
        let kappa = path.curvature_samples(ENV_STEP);
        let mut v: Vec<f64> = kappa
            .iter()
            .enumerate()
            .map(|(i, k)| {
                let s = i as f64 * ENV_STEP;
                let lim = path.seg_at(s).map_or(10.0, &limit_of);
                // Tight turns (radius under 25 m) are taken a little more gently.
                let a = if *k > 0.04 { 0.6 * a_lat } else { a_lat };
                lim.min((a / k.max(1e-4)).sqrt())
            })
            .collect();
        // Hold a tight turn's speed until the vehicle has straightened out (a few metres
        // past the curve): accelerating while unwinding the steering makes the tracker drift
        // out of the exit lane.
        let hold = (6.0 / ENV_STEP) as usize;
        let turn_cap: Vec<f64> = kappa
            .iter()
            .map(|k| if *k > 0.04 { (0.6 * a_lat / k).sqrt() } else { f64::INFINITY })
            .collect();
        for i in 0..v.len() {
            let lo = i.saturating_sub(hold);
            let cap = turn_cap[lo..=i].iter().copied().fold(f64::INFINITY, f64::min);
            v[i] = v[i].min(cap);
        }
        for i in (0..v.len().saturating_sub(1)).rev() {
            v[i] = v[i].min((v[i + 1] * v[i + 1] + 2.0 * b * ENV_STEP).sqrt());
        }
        Self { v }
    }

    /// The envelope at arc length `s` (the last value beyond the end).
    pub fn at(&self, s: f64) -> f64 {
        if self.v.is_empty() {
            return 0.0;
        }
        let i = (s.max(0.0) / ENV_STEP) as usize;
        // The lower of the two samples around s, so a limit is never exceeded in between.
        let a = self.v[i.min(self.v.len() - 1)];
        let b = self.v[(i + 1).min(self.v.len() - 1)];
        a.min(b)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn projection_is_signed_and_windowed() {
        let p = Path::new(
            vec![Point::new(0.0, 0.0), Point::new(10.0, 0.0), Point::new(20.0, 0.0)],
            vec![(0.0, 0)],
        );
        let pr = p.project(Point::new(15.0, 2.0), 0.0, 20.0);
        assert!((pr.s - 15.0).abs() < 1e-9 && (pr.lat - 2.0).abs() < 1e-9);
        let pr = p.project(Point::new(15.0, -1.0), 12.0, 20.0);
        assert!((pr.lat + 1.0).abs() < 1e-9);
        // A window ending inside the second segment reaches into it.
        let pr = p.project(Point::new(12.0, 0.5), 8.0, 13.0);
        assert!((pr.s - 12.0).abs() < 1e-9, "{pr:?}");
        let beyond = p.project(Point::new(25.0, 1.0), 0.0, 30.0);
        assert!((beyond.s - 25.0).abs() < 1e-9 && (beyond.lat - 1.0).abs() < 1e-9);
    }

    #[test]
    fn envelope_brakes_ahead_of_a_curve() {
        // 100 m straight then a tight 90 degree corner.
        let mut pts: Vec<Point> = (0..=100).map(|i| Point::new(i as f64, 0.0)).collect();
        for k in 1..=30 {
            let a = k as f64 / 30.0 * std::f64::consts::FRAC_PI_2;
            pts.push(Point::new(100.0 + 20.0 * a.sin(), 20.0 - 20.0 * a.cos()));
        }
        let p = Path::new(pts, vec![(0.0, 0)]);
        let e = Envelope::new(&p, |_| 15.0, 2.0, 1.5);
        assert!((e.at(5.0) - 15.0).abs() < 1e-9);
        let corner = (2.0f64 * 20.0).sqrt();
        assert!(e.at(110.0) <= corner + 0.3, "{}", e.at(110.0));
        // 30 m before the corner the envelope already asks for less than the limit.
        assert!(e.at(70.0) < 15.0);
    }
}
