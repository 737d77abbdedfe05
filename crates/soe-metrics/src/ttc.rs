//! `time_to_collision_within_bound` (`time_to_collision_within_bound.py`).
//!
//! Per sample: the tracks ahead of the ego rear axle (or not behind it, when the ego is not
//! inside its lane(s) or its rear axle is in an intersection), minus those collided up to
//! that sample, are projected at constant speed along their box heading, the ego along its
//! heading from its centre; the first 0.1 s step at which a relevant box meets the ego box is
//! the TTC (infinity when none within the horizon; 0 at an at-fault collision; infinity when
//! the ego is stopped or no track remains). The boxes are tested with an exact separating-axis
//! test (the hot loop of the whole score); `obb_agrees_with_parry` checks it against
//! soe_scenario::shapes.

use crate::collision::{RelativeDirection, radius_check, track_speed};
use crate::config::TtcConfig;
use crate::stats::{StatType, Statistic, TimeSeries};
use serde::{Deserialize, Serialize};
use soe_scenario::{EgoState, ObservedAgent, Point, Pose, VehicleParameters};

/// An oriented box for the separating-axis test.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct Obb {
    /// Centre.
    pub c: Point,
    /// Unit heading vector.
    pub u: Point,
    /// Half length.
    pub hl: f64,
    /// Half width.
    pub hw: f64,
}

impl Obb {
    /// A box from its centre pose and size.
    pub fn new(center: Pose, length: f64, width: f64) -> Self {
        Self { c: center.point(), u: center.direction(), hl: length / 2.0, hw: width / 2.0 }
    }

    /// Whether the boxes overlap or touch (shapely `intersects`): no separating axis among
    /// the four edge normals.
    pub fn intersects(&self, o: &Obb) -> bool {
        let d = o.c - self.c;
        let (v, w) = (self.u.perp(), o.u.perp());
        for a in [self.u, v, o.u, w] {
            let r1 = self.hl * self.u.dot(a).abs() + self.hw * v.dot(a).abs();
            let r2 = o.hl * o.u.dot(a).abs() + o.hw * w.dot(a).abs();
            if d.dot(a).abs() > r1 + r2 {
                return false;
            }
        }
        true
    }

    /// The devkit's `in_collision`: the circle pre-check, then the exact test.
    pub fn in_collision(&self, o: &Obb) -> bool {
        radius_check(self.c, 2.0 * self.hl, 2.0 * self.hw, o.c, 2.0 * o.hl, 2.0 * o.hw)
            && self.intersects(o)
    }
}

/// Per-sample facts the TTC needs beyond the boxes.
#[derive(Debug, Clone, Copy, Default)]
pub struct TtcContext<'a> {
    /// Per sample: an at-fault collision happened there.
    pub at_fault_at: &'a [bool],
    /// Per sample: the corners are in one lane or connected lanes.
    pub in_lane: &'a [bool],
    /// Per sample: the rear axle is in the INTERSECTION layer.
    pub in_intersection: &'a [bool],
    /// Per sample: track ids whose first collision is at this sample (excluded from then on).
    pub collided_at: &'a [Vec<u32>],
}

/// The metric's result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct TtcResult {
    /// TTC per sample, s (infinity where none); the devkit's time series.
    pub values: Vec<f64>,
    /// Smallest TTC, s (infinity when none).
    pub min: f64,
    /// Every TTC strictly above the bound.
    pub within_bound: bool,
}

impl TtcResult {
    /// MIN then BOOLEAN (devkit order).
    pub fn statistics(&self) -> Vec<Statistic> {
        vec![Statistic::new(StatType::Min, self.min), Statistic::boolean(self.within_bound)]
    }
    /// The devkit's time series.
    pub fn time_series(&self, ego: &[EgoState]) -> TimeSeries {
        TimeSeries {
            time_stamps: ego.iter().map(|e| e.timestamp_us).collect(),
            values: self.values.clone(),
        }
    }
    /// The score: 1 within bound, else 0.
    pub fn score(&self) -> f64 {
        if self.within_bound { 1.0 } else { 0.0 }
    }
}

/// `np.arange(step, horizon, step)`: `ceil((horizon - step) / step)` values `step + k*step`.
pub fn ttc_steps(step: f64, horizon: f64) -> Vec<f64> {
    let n = ((horizon - step) / step).ceil().max(0.0) as usize;
    (0..n).map(|k| step + k as f64 * step).collect()
}

struct Track {
    b: Obb,
    d: Point,
}

fn ttc_at_sample(
    e: &EgoState,
    vehicle: &VehicleParameters,
    tracks: &[Track],
    cfg: &TtcConfig,
    steps: &[f64],
    relevant: &mut Vec<usize>,
    pos: &mut Vec<Point>,
) -> f64 {
    let speed = e.speed();
    let dt = cfg.time_step_size;
    let centre = vehicle.center_pose(e.pose);
    let ego_d = Point::new(centre.heading.cos() * speed * dt, centre.heading.sin() * speed * dt);
    let (h, k) = (cfg.time_horizon, cfg.time_horizon / dt);
    // `_get_relevant_tracks`: boxes stretched over the horizon, centred half way.
    let elongated = |b: &Obb, d: Point| Obb {
        c: Point::new(k / 2.0 * d.x + b.c.x, k / 2.0 * d.y + b.c.y),
        u: b.u,
        hl: (2.0 * b.hl + (d.x * h / dt).hypot(d.y * h / dt)) / 2.0,
        hw: b.hw,
    };
    let ego_box = Obb::new(centre, vehicle.length, vehicle.width);
    let ego_long = elongated(&ego_box, ego_d);
    relevant.clear();
    relevant.extend(
        (0..tracks.len()).filter(|&k| ego_long.in_collision(&elongated(&tracks[k].b, tracks[k].d))),
    );
    if relevant.is_empty() {
        return f64::INFINITY;
    }
    // Accumulated positions, as the devkit updates them in place step after step.
    pos.clear();
    pos.extend(relevant.iter().map(|&k| tracks[k].b.c));
    let mut ec = ego_box.c;
    for &tau in steps {
        ec += ego_d;
        let eb = Obb { c: ec, ..ego_box };
        for (p, &k) in pos.iter_mut().zip(relevant.iter()) {
            let t = &tracks[k];
            *p += t.d;
            if eb.in_collision(&Obb { c: *p, ..t.b }) {
                return tau;
            }
        }
    }
    f64::INFINITY
}

/// `time_to_collision_within_bound` over a history of `vehicle` (the SimLog's).
pub fn time_to_collision<A: AsRef<[ObservedAgent]>>(
    ego: &[EgoState],
    vehicle: &VehicleParameters,
    agents: &[A],
    ctx: &TtcContext<'_>,
    cfg: &TtcConfig,
) -> TtcResult {
    let steps = ttc_steps(cfg.time_step_size, cfg.time_horizon);
    let flag = |v: &[bool], i: usize| v.get(i).copied().unwrap_or(false);
    let mut collided: Vec<u32> = Vec::new();
    let mut values = Vec::with_capacity(ego.len());
    let mut tracks: Vec<Track> = Vec::new();
    let (mut relevant, mut pos) = (Vec::new(), Vec::new());
    for (i, (e, obs)) in ego.iter().zip(agents).enumerate() {
        if let Some(ids) = ctx.collided_at.get(i) {
            collided.extend_from_slice(ids);
        }
        if flag(ctx.at_fault_at, i) {
            values.push(0.0);
            continue;
        }
        let lateral_ok = !flag(ctx.in_lane, i) || flag(ctx.in_intersection, i);
        tracks.clear();
        let dir = e.pose.direction();
        for a in obs.as_ref() {
            if collided.contains(&a.track_id) {
                continue;
            }
            let rel = RelativeDirection::new(e.pose, dir, a.pose.point());
            if !(rel.below(cfg.ahead_angle_deg) || (lateral_ok && !rel.above(cfg.behind_angle_deg)))
            {
                continue;
            }
            let s = track_speed(a) * cfg.time_step_size;
            let b = Obb::new(a.pose, a.length, a.width);
            tracks.push(Track { d: Point::new(b.u.x * s, b.u.y * s), b });
        }
        if tracks.is_empty() || e.speed() <= cfg.stopped_speed {
            values.push(f64::INFINITY);
            continue;
        }
        values.push(ttc_at_sample(e, vehicle, &tracks, cfg, &steps, &mut relevant, &mut pos));
    }
    let min = values.iter().copied().fold(f64::INFINITY, f64::min);
    let within_bound = values.iter().all(|&v| cfg.least_min_ttc < v);
    TtcResult { values, min, within_bound }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use soe_scenario::shapes::ConvexShape;

    #[test]
    fn arange_lengths_follow_numpy() {
        assert_eq!(ttc_steps(0.1, 3.0).len(), 29);
        assert_eq!(ttc_steps(0.1, 5.0).len(), 49);
        assert_eq!(ttc_steps(0.1, 3.0)[16], 1.7000000000000002);
    }

    #[test]
    fn side_tracks_count_only_off_lane_or_in_an_intersection() {
        // Ego at 10 m/s along +x; a vehicle 10 m ahead and 8 m to the left crossing at 8 m/s:
        // 38.7 degrees off the heading (not "ahead", not "behind"). The boxes meet at 0.6 s.
        let ego = [EgoState { pose: Pose::new(0.0, 0.0, 0.0), vx: 10.0, ..EgoState::default() }];
        let track = ObservedAgent {
            track_id: 1,
            agent_type: soe_scenario::AgentType::Vehicle,
            pose: Pose::new(10.0, 8.0, -std::f64::consts::FRAC_PI_2),
            length: 4.8,
            width: 2.0,
            vx: 0.0,
            vy: -8.0,
        };
        let agents = [vec![track]];
        let run = |in_lane: bool, in_intersection: bool| {
            let ctx = TtcContext {
                at_fault_at: &[false],
                in_lane: &[in_lane],
                in_intersection: &[in_intersection],
                collided_at: &[vec![]],
            };
            time_to_collision(
                &ego,
                &VehicleParameters::pacifica(),
                &agents,
                &ctx,
                &TtcConfig::nuplan(),
            )
        };
        assert_eq!(run(true, false).min, f64::INFINITY);
        let off_lane = run(false, false);
        assert!((off_lane.min - 0.6).abs() < 1e-9, "{}", off_lane.min);
        assert!(!off_lane.within_bound);
        assert!((run(true, true).min - 0.6).abs() < 1e-9);
        // A stopped ego has no TTC; an at-fault collision sample has TTC 0.
        let stopped = [EgoState { vx: 0.004, ..ego[0] }];
        let ctx = TtcContext {
            at_fault_at: &[false],
            in_lane: &[false],
            in_intersection: &[false],
            collided_at: &[vec![]],
        };
        assert_eq!(
            time_to_collision(
                &stopped,
                &VehicleParameters::pacifica(),
                &agents,
                &ctx,
                &TtcConfig::nuplan()
            )
            .min,
            f64::INFINITY
        );
        let ctx = TtcContext { at_fault_at: &[true], ..ctx };
        assert_eq!(
            time_to_collision(
                &ego,
                &VehicleParameters::pacifica(),
                &agents,
                &ctx,
                &TtcConfig::nuplan()
            )
            .min,
            0.0
        );
    }

    proptest! {
        #[test]
        fn obb_agrees_with_parry(
            x in -6.0f64..6.0, y in -6.0f64..6.0, h1 in -3.2f64..3.2, h2 in -3.2f64..3.2,
            l1 in 0.5f64..8.0, w1 in 0.5f64..3.0, l2 in 0.5f64..8.0, w2 in 0.5f64..3.0,
        ) {
            let a = Obb::new(Pose::new(0.0, 0.0, h1), l1, w1);
            let b = Obb::new(Pose::new(x, y, h2), l2, w2);
            let pa = ConvexShape::oriented_box(Pose::new(0.0, 0.0, h1), l1, w1).unwrap();
            let pb = ConvexShape::oriented_box(Pose::new(x, y, h2), l2, w2).unwrap();
            // Apart: both say no; overlapping (parry distance 0): both say yes.
            let d = pa.distance(&pb);
            if d > 1e-9 {
                prop_assert!(!a.intersects(&b) && !pa.intersects(&pb));
            } else if d == 0.0 {
                prop_assert!(a.intersects(&b));
                prop_assert_eq!(a.intersects(&b), pa.intersects(&pb));
            }
        }
    }
}
