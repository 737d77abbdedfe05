//! The ego rear-axle frame every feature is expressed in (PlanTF's normalisation).

use soe_scenario::geometry::{Point, Pose, wrap_angle};

/// Global <-> ego-frame transforms around one origin pose.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct EgoFrame {
    origin: Pose,
    sin: f64,
    cos: f64,
}

impl EgoFrame {
    /// The frame with origin at `origin` (the ego rear axle) and x along its heading.
    pub fn new(origin: Pose) -> Self {
        let (sin, cos) = origin.heading.sin_cos();
        Self { origin, sin, cos }
    }
    /// The origin pose.
    pub fn origin(&self) -> Pose {
        self.origin
    }
    /// A global point in the ego frame.
    pub fn point(&self, p: Point) -> Point {
        let d = p - self.origin.point();
        Point::new(self.cos * d.x + self.sin * d.y, -self.sin * d.x + self.cos * d.y)
    }
    /// A global vector (velocity, displacement) in the ego frame.
    pub fn vector(&self, v: Point) -> Point {
        Point::new(self.cos * v.x + self.sin * v.y, -self.sin * v.x + self.cos * v.y)
    }
    /// A global heading relative to the ego heading, wrapped.
    pub fn heading(&self, h: f64) -> f64 {
        wrap_angle(h - self.origin.heading)
    }
    /// A global pose in the ego frame.
    pub fn pose(&self, p: Pose) -> Pose {
        let q = self.point(p.point());
        Pose::new(q.x, q.y, self.heading(p.heading))
    }
    /// An ego-frame pose back in the global frame (model output to the simulator).
    pub fn to_global(&self, local: Pose) -> Pose {
        let g = self.origin.transform_point(Point::new(local.x, local.y));
        Pose::new(g.x, g.y, wrap_angle(local.heading + self.origin.heading))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    proptest! {
        #[test]
        fn to_global_inverts_pose(ox in -1e3f64..1e3, oy in -1e3f64..1e3, oh in -3.1f64..3.1,
                                  x in -100.0f64..100.0, y in -100.0f64..100.0, h in -3.1f64..3.1) {
            let f = EgoFrame::new(Pose::new(ox, oy, oh));
            let g = Pose::new(x, y, h);
            let back = f.to_global(f.pose(g));
            prop_assert!((back.x - x).abs() < 1e-9 && (back.y - y).abs() < 1e-9);
            prop_assert!(soe_scenario::angle_diff(back.heading, h).abs() < 1e-9);
        }
    }

    #[test]
    fn ahead_is_plus_x_and_left_is_plus_y() {
        let f = EgoFrame::new(Pose::new(10.0, 5.0, std::f64::consts::FRAC_PI_2));
        let p = f.point(Point::new(10.0, 8.0)); // 3 m ahead (north)
        assert!((p.x - 3.0).abs() < 1e-12 && p.y.abs() < 1e-12);
        let q = f.point(Point::new(8.0, 5.0)); // 2 m to the west = left
        assert!(q.x.abs() < 1e-12 && (q.y - 2.0).abs() < 1e-12);
    }
}
