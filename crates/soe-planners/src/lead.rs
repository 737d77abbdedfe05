//! Obstacles ahead along a path: agents whose box meets the ego corridor, and stop lines of
//! red-light connectors on the path, reduced to (gap, speed along the path).

use crate::route_path::RoutePath;
use soe_scenario::{LaneId, LightStatus, MapIndex, ObservedAgent};

/// The nearest obstacle ahead: gap from the ego's front bumper to its rear, and its speed
/// along the path.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Lead {
    /// Free distance, m.
    pub gap: f64,
    /// Speed along the path, m/s (0 for stop lines and static objects).
    pub speed: f64,
}

/// Looks ahead `horizon` metres from the ego at arc length `s_ego` (rear axle) with front
/// overhang `front` and half width `half_width`.
#[allow(clippy::too_many_arguments)]
pub fn find_lead(
    path: &RoutePath,
    map: &MapIndex,
    agents: &[ObservedAgent],
    lights: &[(LaneId, LightStatus)],
    s_ego: f64,
    front: f64,
    half_width: f64,
    horizon: f64,
) -> Option<Lead> {
    let s_front = s_ego + front;
    let mut best: Option<Lead> = None;
    let mut offer = |gap: f64, speed: f64| {
        if best.is_none_or(|b| gap < b.gap) {
            best = Some(Lead { gap, speed });
        }
    };
    let (s_lo, s_hi) = (s_ego - 10.0, s_front + horizon + 10.0);
    let ego_point = path.pose_at(s_ego).point();
    for a in agents {
        // Nothing farther (in a straight line) than the look-ahead can be within it on the path.
        let d = a.pose.point().distance(ego_point);
        if d > horizon + front + a.length {
            continue;
        }
        // Arc length is at least the chord, so an agent that can reach the corridor (within
        // REACH of the path) projects no earlier than s_ego + d - REACH.
        let reach = half_width + 0.5 * a.length.hypot(a.width) + 1.0;
        let pr = path.project_window(a.pose.point(), (s_ego + d - reach).max(s_lo), s_hi);
        if pr.s <= s_ego || pr.s > s_front + horizon {
            continue;
        }
        // No corner can reach the corridor when the centre is farther than half the diagonal.
        if pr.distance - 0.5 * a.length.hypot(a.width) > half_width {
            continue;
        }
        // Extent of the box along and across the path at the projection (exact on straight
        // stretches): long or turning boxes count when they reach into the corridor.
        let along = path.pose_at(pr.s);
        let rel = soe_scenario::angle_diff(a.pose.heading, along.heading);
        let (sin, cos) = (rel.sin().abs(), rel.cos().abs());
        let min_s = pr.s - (cos * a.length + sin * a.width) / 2.0;
        let min_lat = pr.distance - (sin * a.length + cos * a.width) / 2.0;
        if min_lat > half_width {
            continue;
        }
        let dir = along.direction();
        let speed = (a.vx * dir.x + a.vy * dir.y).max(0.0);
        offer((min_s - s_front).max(0.0), speed);
    }
    for (s0, seg) in &path.lanes {
        let sg = &map.segments[*seg];
        if !sg.is_connector || !sg.has_traffic_light {
            continue;
        }
        let red = lights.iter().any(|(id, st)| *id == sg.id && *st == LightStatus::Red);
        if red && *s0 >= s_front - 0.5 && *s0 <= s_front + horizon {
            offer((*s0 - s_front).max(0.0), 0.0);
        }
    }
    best
}
