//! Reference-line geometry: curves integrated from a piecewise-linear curvature (straights,
//! clothoids, arcs), offsets along exact normals, and turn curves for lane connectors.
//!
//! Lanes of one road are offsets of one densely sampled reference line taken at the same
//! arc lengths, so neighbouring lanes share their boundary point for point and consecutive
//! sections meet exactly. Curvature is continuous wherever a clothoid is used, which keeps the
//! expert's yaw acceleration small.

use soe_scenario::geometry::{Point, Pose, angle_diff};
use std::f64::consts::PI;

/// One piece of a reference line: `length` metres along which curvature goes linearly from
/// `k0` to `k1` (1/m, positive = left).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Piece {
    /// Length, m.
    pub length: f64,
    /// Curvature at the start, 1/m.
    pub k0: f64,
    /// Curvature at the end, 1/m.
    pub k1: f64,
}

impl Piece {
    /// A straight piece.
    pub fn straight(length: f64) -> Self {
        Self { length, k0: 0.0, k1: 0.0 }
    }
    /// A circular arc of constant curvature.
    pub fn arc(length: f64, k: f64) -> Self {
        Self { length, k0: k, k1: k }
    }
    /// A clothoid from `k0` to `k1`.
    pub fn clothoid(length: f64, k0: f64, k1: f64) -> Self {
        Self { length, k0, k1 }
    }
}

/// A densely sampled curve: points, headings, arc lengths and curvatures.
#[derive(Debug, Clone, Default, PartialEq)]
pub struct DenseLine {
    /// Points.
    pub pts: Vec<Point>,
    /// Headings (unwrapped along the line).
    pub heading: Vec<f64>,
    /// Arc length at each point.
    pub s: Vec<f64>,
    /// Curvature at each point.
    pub kappa: Vec<f64>,
}

/// Integration step of reference lines, m.
pub const DENSE_STEP: f64 = 0.25;

impl DenseLine {
    /// Integrates `pieces` from `start` with steps of at most `step` metres (midpoint rule on
    /// the exact heading of a linear-curvature piece).
    pub fn integrate(start: Pose, pieces: &[Piece], step: f64) -> Self {
        let mut out = DenseLine {
            pts: vec![start.point()],
            heading: vec![start.heading],
            s: vec![0.0],
            kappa: vec![pieces.first().map_or(0.0, |p| p.k0)],
        };
        let (mut p, mut th, mut s) = (start.point(), start.heading, 0.0);
        for pc in pieces.iter().filter(|pc| pc.length > 1e-9) {
            let n = (pc.length / step).ceil().max(1.0) as usize;
            let h = pc.length / n as f64;
            let th0 = th;
            let dk = (pc.k1 - pc.k0) / pc.length;
            let theta = |u: f64| th0 + pc.k0 * u + 0.5 * dk * u * u;
            for i in 0..n {
                let u0 = i as f64 * h;
                let mid = theta(u0 + 0.5 * h);
                p += Point::new(mid.cos(), mid.sin()) * h;
                th = theta(u0 + h);
                s += h;
                out.pts.push(p);
                out.heading.push(th);
                out.s.push(s);
                out.kappa.push(pc.k0 + dk * (u0 + h));
            }
        }
        out
    }

    /// A line through given points with finite-difference headings and curvatures.
    pub fn from_points(pts: Vec<Point>) -> Self {
        let n = pts.len();
        let mut s = vec![0.0; n];
        for i in 1..n {
            s[i] = s[i - 1] + pts[i].distance(pts[i - 1]);
        }
        let mut heading = Vec::with_capacity(n);
        for i in 0..n {
            let (a, b) = if i + 1 < n { (pts[i], pts[i + 1]) } else { (pts[i - 1], pts[i]) };
            let d = if i > 0 && i + 1 < n { pts[i + 1] - pts[i - 1] } else { b - a };
            heading.push(d.y.atan2(d.x));
        }
        for i in 1..n {
            heading[i] = heading[i - 1] + angle_diff(heading[i], heading[i - 1]);
        }
        let kappa = (0..n)
            .map(|i| {
                let (a, b) = (i.saturating_sub(1), (i + 1).min(n - 1));
                let ds = s[b] - s[a];
                if ds > 1e-9 { (heading[b] - heading[a]) / ds } else { 0.0 }
            })
            .collect();
        Self { pts, heading, s, kappa }
    }

    /// Total length.
    pub fn length(&self) -> f64 {
        self.s.last().copied().unwrap_or(0.0)
    }

    fn locate(&self, s: f64) -> (usize, f64) {
        let n = self.s.len();
        if n < 2 {
            return (0, 0.0);
        }
        let s = s.clamp(0.0, self.length());
        let i = self.s.partition_point(|&v| v <= s).clamp(1, n - 1) - 1;
        let ds = self.s[i + 1] - self.s[i];
        (i, if ds > 0.0 { (s - self.s[i]) / ds } else { 0.0 })
    }

    /// Point and heading at arc length `s` (clamped).
    pub fn pose_at(&self, s: f64) -> Pose {
        if self.pts.len() < 2 {
            let p = self.pts.first().copied().unwrap_or_default();
            return Pose::new(p.x, p.y, self.heading.first().copied().unwrap_or(0.0));
        }
        let (i, t) = self.locate(s);
        let p = self.pts[i].lerp(self.pts[i + 1], t);
        let h = self.heading[i] + t * (self.heading[i + 1] - self.heading[i]);
        Pose::new(p.x, p.y, h)
    }

    /// Curvature at arc length `s`.
    pub fn kappa_at(&self, s: f64) -> f64 {
        if self.pts.len() < 2 {
            return 0.0;
        }
        let (i, t) = self.locate(s);
        self.kappa[i] + t * (self.kappa[i + 1] - self.kappa[i])
    }

    /// The point `d` metres to the left (negative: right) of the line at arc length `s`.
    pub fn offset_at(&self, s: f64, d: f64) -> Point {
        let p = self.pose_at(s);
        p.point() + Point::new(-p.heading.sin(), p.heading.cos()) * d
    }

    /// Sparse arc lengths over `[s0, s1]` for polylines: both ends, plus a vertex wherever
    /// the heading has turned `max_turn` radians since the last one or `max_spacing` metres
    /// have passed. Straight stretches thus cost two vertices, curves stay within ~1 cm.
    pub fn sample_s(&self, s0: f64, s1: f64, max_turn: f64, max_spacing: f64) -> Vec<f64> {
        let mut out = vec![s0];
        let mut last_h = self.pose_at(s0).heading;
        let mut last_s = s0;
        for (i, &s) in self.s.iter().enumerate() {
            if s <= s0 + 0.2 || s >= s1 - 0.2 {
                continue;
            }
            if (self.heading[i] - last_h).abs() >= max_turn || s - last_s >= max_spacing {
                out.push(s);
                last_h = self.heading[i];
                last_s = s;
            }
        }
        out.push(s1);
        out
    }

    /// The polyline at lateral offset `d` through the given arc lengths.
    pub fn offset_polyline(&self, s_values: &[f64], d: f64) -> Vec<Point> {
        s_values.iter().map(|&s| self.offset_at(s, d)).collect()
    }
}

/// The symmetric clothoid-arc-clothoid curve of unit arc radius turning by `|delta|`, with
/// `share` of the turn in the two clothoids; returns its pieces and the distance from its
/// start to the intersection of its end tangents (the "tangent length").
fn unit_turn(delta: f64, share: f64) -> (Vec<Piece>, f64) {
    let a = delta.abs();
    let sign = delta.signum();
    // A clothoid from 0 to 1/R over Lc turns by Lc / (2R); two of them turn by share * a.
    let lc = share * a;
    let arc = (1.0 - share) * a;
    let pieces =
        vec![Piece::clothoid(lc, 0.0, sign), Piece::arc(arc, sign), Piece::clothoid(lc, sign, 0.0)];
    let line = DenseLine::integrate(Pose::new(0.0, 0.0, 0.0), &pieces, 0.002);
    let end = line.pts.last().copied().unwrap_or_default();
    let (x, y) = (end.x, end.y * sign);
    (pieces, x - y * a.cos() / a.sin())
}

/// A turn from pose `p0` to pose `p1` (both on the curve, headings along it): a straight to
/// the start of a symmetric clothoid-arc-clothoid, the curve, a straight to `p1`. `None` when
/// the two tangents do not meet ahead of `p0` and behind `p1` (no sensible turn).
pub fn turn_curve(p0: Pose, p1: Pose, share: f64) -> Option<DenseLine> {
    turn_curve_with_lead_in(p0, p1, share, 0.0)
}

/// [`turn_curve`] keeping at least `lead_in` metres straight after `p0` (a vehicle entering
/// the connector has not started to steer yet).
pub fn turn_curve_with_lead_in(p0: Pose, p1: Pose, share: f64, lead_in: f64) -> Option<DenseLine> {
    let delta = angle_diff(p1.heading, p0.heading);
    let d0 = p0.direction();
    let d1 = p1.direction();
    if delta.abs() < 0.05 || delta.abs() > PI - 0.05 {
        return None;
    }
    // Corner c = p0 + t0 d0 = p1 - t1 d1, i.e. t0 d0 + t1 d1 = p1 - p0 (Cramer's rule).
    let r = p1.point() - p0.point();
    let det = d0.perp_dot(d1);
    if det.abs() < 1e-9 {
        return None;
    }
    let t0 = r.perp_dot(d1) / det;
    let t1 = d0.perp_dot(r) / det;
    if t0 <= 0.5 || t1 <= 0.5 {
        return None;
    }
    let tangent = (t0 - lead_in).min(t1);
    if tangent < 1.0 {
        return None;
    }
    let (unit, t_unit) = unit_turn(delta, share);
    let scale = tangent / t_unit;
    let mut pieces = vec![Piece::straight(t0 - tangent)];
    pieces.extend(unit.iter().map(|pc| Piece {
        length: pc.length * scale,
        k0: pc.k0 / scale,
        k1: pc.k1 / scale,
    }));
    pieces.push(Piece::straight(t1 - tangent));
    let mut line = DenseLine::integrate(p0, &pieces, 0.1);
    // Snap the end onto the exit lane (integration error is micrometres).
    if let Some(last) = line.pts.last_mut() {
        *last = p1.point();
    }
    Some(line)
}

/// Quintic smoothstep 6u^5 - 15u^4 + 10u^3 on [0, 1] (zero first and second derivatives at
/// the ends, so a lateral shift made with it has continuous curvature).
pub fn smooth5(u: f64) -> f64 {
    let u = u.clamp(0.0, 1.0);
    u * u * u * (10.0 + u * (-15.0 + 6.0 * u))
}

/// A line that follows `base` from `s0` to `s1` while its lateral offset moves smoothly from
/// `d0` to `d1` (lane shifts, merges, lane changes).
pub fn shifted_line(base: &DenseLine, s0: f64, s1: f64, d0: f64, d1: f64, step: f64) -> DenseLine {
    let n = ((s1 - s0) / step).ceil().max(2.0) as usize;
    let pts = (0..=n)
        .map(|i| {
            let s = s0 + (s1 - s0) * i as f64 / n as f64;
            base.offset_at(s, d0 + (d1 - d0) * smooth5((s - s0) / (s1 - s0)))
        })
        .collect();
    DenseLine::from_points(pts)
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn arc_closes_a_circle() {
        let r = 20.0;
        let line = DenseLine::integrate(
            Pose::new(0.0, 0.0, 0.0),
            &[Piece::arc(2.0 * PI * r, 1.0 / r)],
            DENSE_STEP,
        );
        let end = *line.pts.last().unwrap();
        assert!(end.length() < 1e-3, "{end:?}");
        let top = line.pose_at(PI * r);
        assert!((top.y - 2.0 * r).abs() < 1e-3);
    }

    #[test]
    fn turn_curve_reaches_its_target_tangentially() {
        let p0 = Pose::new(0.0, -1.75, 0.0);
        let p1 = Pose::new(14.0, 12.0, PI / 2.0);
        let line = turn_curve(p0, p1, 0.4).unwrap();
        let n = line.pts.len();
        // The second-to-last point approaches along the target heading.
        let d = line.pts[n - 1] - line.pts[n - 2];
        assert!(angle_diff(d.y.atan2(d.x), PI / 2.0).abs() < 1e-3);
        // Curvature starts and ends at zero (clothoids).
        assert!(line.kappa[0].abs() < 1e-9 && line.kappa[n - 1].abs() < 1e-6);
        let kmax = line.kappa.iter().fold(0.0f64, |a, k| a.max(k.abs()));
        assert!(kmax > 0.05 && kmax < 0.2, "{kmax}");
    }

    #[test]
    fn sparse_sampling_keeps_straights_short() {
        let line = DenseLine::integrate(
            Pose::new(0.0, 0.0, 0.0),
            &[Piece::straight(100.0), Piece::arc(50.0, 0.02), Piece::straight(100.0)],
            DENSE_STEP,
        );
        let s = line.sample_s(0.0, line.length(), 0.04, 60.0);
        assert!(s.len() < 40, "{}", s.len());
        let pts = line.offset_polyline(&s, 0.0);
        for w in pts.windows(2) {
            // Chord error of each segment stays small: the midpoint lies near the curve.
            let mid = (w[0] + w[1]) * 0.5;
            let best = line.pts.iter().map(|p| p.distance(mid)).fold(f64::INFINITY, f64::min);
            assert!(best < 0.3);
        }
    }
}
