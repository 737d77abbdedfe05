//! Everything that occupies space at one step, as oriented boxes, and the corridor query
//! every driver (traffic and expert) uses to find what is ahead on its path.

use super::path::Path;
use soe_scenario::AgentType;
use soe_scenario::geometry::{Point, Pose, box_corners};
use soe_scenario::shapes::ConvexShape;

/// Who a body is.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Who {
    /// The expert ego.
    Ego,
    /// A vehicle or cyclist (index into the world's vehicles).
    Vehicle(usize),
    /// A pedestrian (index into the world's pedestrians).
    Ped(usize),
}

/// One occupant at one step.
#[derive(Debug, Clone)]
pub struct Body {
    /// Track id (0 for the ego).
    pub id: u32,
    /// Who.
    pub who: Who,
    /// Type as recorded.
    pub agent_type: AgentType,
    /// Box centre pose.
    pub pose: Pose,
    /// Box length.
    pub length: f64,
    /// Box width.
    pub width: f64,
    /// Box height.
    pub height: f64,
    /// Global velocity.
    pub vel: Point,
    /// Corners FL, RL, RR, FR.
    pub corners: [Point; 4],
    /// Half diagonal (bounding radius).
    pub reach: f64,
}

impl Body {
    /// A body from its box.
    #[allow(clippy::too_many_arguments)]
    pub fn new(
        id: u32,
        who: Who,
        agent_type: AgentType,
        pose: Pose,
        length: f64,
        width: f64,
        height: f64,
        vel: Point,
    ) -> Self {
        Self {
            id,
            who,
            agent_type,
            pose,
            length,
            width,
            height,
            vel,
            corners: box_corners(pose, length, width),
            reach: 0.5 * length.hypot(width),
        }
    }

    /// Speed.
    pub fn speed(&self) -> f64 {
        self.vel.length()
    }

    /// Whether two bodies overlap (oriented boxes).
    pub fn overlaps(&self, other: &Body) -> bool {
        if self.pose.point().distance(other.pose.point()) > self.reach + other.reach {
            return false;
        }
        match (ConvexShape::hull(&self.corners), ConvexShape::hull(&other.corners)) {
            (Some(a), Some(b)) => a.intersects(&b),
            _ => false,
        }
    }
}

/// Something ahead in a corridor.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lead {
    /// Free distance from the driver's front to the body's nearest point along the path, m.
    pub gap: f64,
    /// The body's speed along the path, m/s (>= 0).
    pub speed: f64,
    /// Who it is.
    pub who: Who,
    /// Arc length of the body's nearest point on the path.
    pub s: f64,
}

/// The bodies in the corridor of half width `half_w` along `path` ahead of a driver whose
/// box centre is at arc length `s_center` and front at `s_front`, up to `look` metres past
/// the front. A body counts when a corner lies within the corridor or the box straddles the
/// path, and its centre is ahead of the driver's centre.
#[allow(clippy::too_many_arguments)]
pub fn find_leads(
    path: &Path,
    center: Point,
    s_center: f64,
    s_front: f64,
    half_w: f64,
    look: f64,
    bodies: &[Body],
    skip: Who,
    out: &mut Vec<Lead>,
) {
    out.clear();
    let reach = s_front - s_center + look;
    let (lo, hi) = (s_center - 2.0, s_front + look + 2.0);
    for b in bodies {
        if b.who == skip || b.pose.point().distance(center) > reach + b.reach + 2.0 {
            continue;
        }
        let c = path.project(b.pose.point(), lo, hi);
        if c.s <= s_center || c.lat.abs() > half_w + b.reach + 0.5 {
            continue;
        }
        let mut min_s = f64::INFINITY;
        let (mut left, mut right, mut inside) = (false, false, false);
        for k in b.corners {
            let q = path.project(k, lo, hi);
            min_s = min_s.min(q.s);
            if q.lat.abs() <= half_w {
                inside = true;
            }
            if q.lat > 0.0 {
                left = true;
            } else {
                right = true;
            }
        }
        if !(inside || (left && right && c.lat.abs() < b.reach + half_w)) {
            continue;
        }
        let gap = min_s - s_front;
        if gap > look {
            continue;
        }
        let dir = path.pose_at(c.s).direction();
        let speed = b.vel.dot(dir).max(0.0);
        out.push(Lead { gap, speed, who: b.who, s: min_s });
    }
}

/// IDM interaction: the desired gap `s*` for speed `v` behind a lead at `v_lead`.
pub fn idm_desired_gap(v: f64, v_lead: f64, s0: f64, headway: f64, a: f64, b: f64) -> f64 {
    (s0 + v * headway + v * (v - v_lead) / (2.0 * (a * b).sqrt())).max(s0)
}

/// IDM acceleration with free-road target `v0` and the interaction term `(s*/s)^2`.
pub fn idm_accel(v: f64, v0: f64, a_max: f64, interaction: f64) -> f64 {
    let free = if v0 > 0.05 { (v / v0).powi(4) } else { 1.0 + v };
    a_max * (1.0 - free - interaction)
}

/// Time to travel `d` metres from speed `v` accelerating at `a` up to `vmax`.
pub fn travel_time(d: f64, v: f64, a: f64, vmax: f64) -> f64 {
    if d <= 0.0 {
        return 0.0;
    }
    let v = v.max(0.0);
    let vmax = vmax.max(v).max(0.5);
    let t_acc = (vmax - v) / a.max(0.1);
    let d_acc = v * t_acc + 0.5 * a * t_acc * t_acc;
    if d <= d_acc {
        let disc = v * v + 2.0 * a * d;
        (disc.sqrt() - v) / a.max(0.1)
    } else {
        t_acc + (d - d_acc) / vmax
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn car(who: Who, x: f64, y: f64, h: f64, v: f64) -> Body {
        Body::new(
            1,
            who,
            AgentType::Vehicle,
            Pose::new(x, y, h),
            4.8,
            2.0,
            1.6,
            Point::new(v * h.cos(), v * h.sin()),
        )
    }

    #[test]
    fn leads_in_the_corridor_only() {
        let path = Path::new(vec![Point::new(0.0, 0.0), Point::new(200.0, 0.0)], vec![(0.0, 0)]);
        let bodies = vec![
            car(Who::Vehicle(0), 30.0, 0.3, 0.0, 5.0), // ahead, in lane
            car(Who::Vehicle(1), 40.0, 3.5, 0.0, 5.0), // next lane
            car(Who::Vehicle(2), 50.0, 0.0, 1.57, 2.0), // crossing
            car(Who::Vehicle(3), -10.0, 0.0, 0.0, 9.0), // behind
        ];
        let mut out = Vec::new();
        find_leads(
            &path,
            Point::new(10.0, 0.0),
            10.0,
            12.4,
            1.3,
            80.0,
            &bodies,
            Who::Ego,
            &mut out,
        );
        let who: Vec<Who> = out.iter().map(|l| l.who).collect();
        assert_eq!(who, vec![Who::Vehicle(0), Who::Vehicle(2)]);
        assert!((out[0].gap - (30.0 - 2.4 - 12.4)).abs() < 1e-6);
        assert!((out[0].speed - 5.0).abs() < 1e-9);
        assert!(out[1].speed < 0.1);
    }

    #[test]
    fn travel_times() {
        assert!((travel_time(10.0, 10.0, 1.0, 10.0) - 1.0).abs() < 1e-9);
        assert!((travel_time(8.0, 0.0, 1.0, 20.0) - 4.0).abs() < 1e-9);
    }
}
