//! PlanTF-like vector tokens (planners.md section 1.2): agent histories as per-step
//! differences, the ego's current state for the state-dropout encoder, and map polylines with
//! type / on-route / light / speed-limit attributes, all in the ego rear-axle frame.
//!
//! Deviation from PlanTF (kept small and listed in docs): static objects (cones, barriers,
//! generic objects) are kept as agent category 4 rather than dropped, because collisions with
//! them end a scenario here as in nuPlan; the polyline count is capped (nearest first) so that
//! batches have a fixed shape on the CPU; and lanes are cut into pieces of at most
//! `piece_m` before resampling, because a synthetic road is one lane of up to 950 m where
//! nuPlan's lanes are tens of metres: 20 segments over a whole road are 45 m apart and leave
//! two or three points of the ego's own lane inside the map square.

use crate::FeatureError;
use crate::frame::EgoFrame;
use crate::scene::SceneView;
use serde::{Deserialize, Serialize};
use soe_scenario::geometry::{
    Point, Polyline, distance_to_polygon, distance_to_polyline, resample_polyline,
};
use soe_scenario::{AgentType, Layer, LightStatus, ObservedAgent, VehicleParameters};

/// Sizes of the vector features.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VectorConfig {
    /// Agents kept besides the ego (nearest to the ego centre).
    pub max_agents: usize,
    /// History step pairs (PlanTF: 20, from 21 samples).
    pub history_steps: usize,
    /// Polylines kept (nearest first).
    pub max_polylines: usize,
    /// Segments per polyline (PlanTF: 20).
    pub polyline_points: usize,
    /// Map query radius, m.
    pub map_radius: f64,
    /// Longest lane or connector piece, m: each centreline is cut into equal pieces no longer
    /// than this (anchored at its start, so they do not move with the ego), each a polyline.
    /// 0 keeps whole centrelines (PlanTF on nuPlan's short lanes; the features before v3),
    /// and is what a file or checkpoint without the field means, so that their keys and
    /// meaning stay as they were.
    #[serde(default, skip_serializing_if = "crate::is_zero_f64")]
    pub piece_m: f64,
}

impl Default for VectorConfig {
    fn default() -> Self {
        Self {
            max_agents: 32,
            history_steps: 20,
            max_polylines: 64,
            polyline_points: 20,
            map_radius: 60.0,
            piece_m: 30.0,
        }
    }
}

/// Channels per agent history step.
pub const AGENT_CHANNELS: usize = 9;
/// Channels per polyline point.
pub const MAP_CHANNELS: usize = 6;
/// Agent categories: ego, vehicle, pedestrian, bicycle, static object.
pub const AGENT_TYPES: usize = 5;

/// The tokens of one scene. Shapes use A = 1 + max_agents, T = history_steps, M =
/// max_polylines, P = polyline_points; padding rows are zero with their mask false.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct VectorFeatures {
    /// `[A, T, 9]`: dx, dy, dvx, dvy, cos dpsi, sin dpsi, width, length, valid.
    pub agent_history: Vec<f32>,
    /// `[A]`: row holds an agent (ego always).
    pub agent_valid: Vec<bool>,
    /// `[A]`: category (0 ego, 1 vehicle, 2 pedestrian, 3 bicycle, 4 static).
    pub agent_type: Vec<i64>,
    /// `[A, 4]`: current x, y, cos, sin in the ego frame.
    pub agent_pos: Vec<f32>,
    /// Track ids of rows 1..A (`u32::MAX` for padding).
    pub agent_ids: Vec<u32>,
    /// `[6]`: x, y, yaw (zero by construction), speed, acceleration, steering estimate.
    pub ego_state: Vec<f32>,
    /// `[M, P, 6]`: point - centre (x, y), segment vector (x, y), cos, sin of its orientation.
    pub map_points: Vec<f32>,
    /// `[M, P]`: point inside the map square.
    pub map_point_valid: Vec<bool>,
    /// `[M]`: row holds a polyline with at least one valid point.
    pub map_valid: Vec<bool>,
    /// `[M]`: 0 lane, 1 connector, 2 crosswalk.
    pub map_type: Vec<i64>,
    /// `[M]`: on the route (0/1).
    pub map_on_route: Vec<i64>,
    /// `[M]`: light, nuPlan's enum (green 0, yellow 1, red 2, unknown 3).
    pub map_light: Vec<i64>,
    /// `[M]`: speed limit, m/s (0 when none).
    pub map_speed: Vec<f32>,
    /// `[M]`: has a speed limit.
    pub map_has_speed: Vec<bool>,
    /// `[M, 4]`: polyline centre x, y, cos, sin.
    pub map_pos: Vec<f32>,
}

fn category(t: AgentType) -> i64 {
    match t {
        AgentType::Vehicle => 1,
        AgentType::Pedestrian => 2,
        AgentType::Bicycle => 3,
        _ => 4,
    }
}

fn light_code(s: Option<LightStatus>) -> i64 {
    match s {
        Some(LightStatus::Green) => 0,
        Some(LightStatus::Yellow) => 1,
        Some(LightStatus::Red) => 2,
        _ => 3,
    }
}

/// Resamples a polyline to `n + 1` points equally spaced by arc length.
pub fn resample(pts: &[Point], n: usize) -> Vec<Point> {
    resample_polyline(pts, n)
}

/// Per-step state of one agent row: position, velocity, heading (ego frame), size.
#[derive(Clone, Copy)]
struct RowState {
    p: Point,
    v: Point,
    h: f64,
    w: f64,
    l: f64,
}

/// [`build_vector_for`] a scene cut from a scenario log: its ego is the vehicle the log was
/// recorded with (`Scenario::ego_vehicle_parameters`, the Pacifica). A planner in the
/// simulator passes `PlannerInput::vehicle` to [`build_vector_for`] instead.
pub fn build_vector(
    scene: &SceneView<'_>,
    cfg: &VectorConfig,
) -> Result<VectorFeatures, FeatureError> {
    let recorded_ego = VehicleParameters::pacifica();
    build_vector_for(scene, &recorded_ego, cfg)
}

/// Builds the vector features of `scene` now, the ego row (box centre, size, steering from
/// the wheel base) that of `vehicle`.
pub fn build_vector_for(
    scene: &SceneView<'_>,
    vehicle: &VehicleParameters,
    cfg: &VectorConfig,
) -> Result<VectorFeatures, FeatureError> {
    let ego = *scene.current().ok_or(FeatureError::NoEgo)?;
    if !ego.is_finite() {
        return Err(FeatureError::NonFinite("ego state"));
    }
    let frame = EgoFrame::new(ego.pose);
    let veh = *vehicle;
    let ego_center = veh.center_pose(ego.pose).point();
    let (a_rows, t) = (1 + cfg.max_agents, cfg.history_steps);
    let mut f = VectorFeatures {
        agent_history: vec![0.0; a_rows * t * AGENT_CHANNELS],
        agent_valid: vec![false; a_rows],
        agent_type: vec![0; a_rows],
        agent_pos: vec![0.0; a_rows * 4],
        agent_ids: vec![u32::MAX; cfg.max_agents],
        ..VectorFeatures::default()
    };
    // Rows: ego, then the nearest agents present now.
    let now = scene.current_agents();
    let mut order: Vec<&ObservedAgent> = now.iter().collect();
    order.sort_by(|a, b| {
        a.pose
            .point()
            .distance(ego_center)
            .total_cmp(&b.pose.point().distance(ego_center))
            .then(a.track_id.cmp(&b.track_id))
    });
    order.truncate(cfg.max_agents);
    let n_hist = scene.ego.len();
    // History samples aligned so that the last is now; missing leading samples are invalid.
    let steps = t + 1;
    let sample_at = |row: usize, s: usize| -> Option<RowState> {
        let idx = (n_hist + s).checked_sub(steps)?;
        if row == 0 {
            let e = scene.ego.get(idx)?;
            let (sn, cs) = e.pose.heading.sin_cos();
            let vg = Point::new(cs * e.vx - sn * e.vy, sn * e.vx + cs * e.vy);
            return Some(RowState {
                p: frame.point(e.pose.point()),
                v: frame.vector(vg),
                h: frame.heading(e.pose.heading),
                w: veh.width,
                l: veh.length,
            });
        }
        let id = order[row - 1].track_id;
        let a = scene.agents.get(idx)?.iter().find(|o| o.track_id == id)?;
        Some(RowState {
            p: frame.point(a.pose.point()),
            v: frame.vector(Point::new(a.vx, a.vy)),
            h: frame.heading(a.pose.heading),
            w: a.width,
            l: a.length,
        })
    };
    for row in 0..1 + order.len() {
        let states: Vec<Option<RowState>> = (0..steps).map(|s| sample_at(row, s)).collect();
        for k in 0..t {
            if let (Some(a), Some(b)) = (states[k], states[k + 1]) {
                let dh = soe_scenario::wrap_angle(b.h - a.h);
                let base = (row * t + k) * AGENT_CHANNELS;
                let vals = [
                    b.p.x - a.p.x,
                    b.p.y - a.p.y,
                    b.v.x - a.v.x,
                    b.v.y - a.v.y,
                    dh.cos(),
                    dh.sin(),
                    b.w,
                    b.l,
                    1.0,
                ];
                for (c, v) in vals.iter().enumerate() {
                    f.agent_history[base + c] = *v as f32;
                }
            }
        }
        let cur = states[t];
        f.agent_valid[row] = row == 0 || states.iter().any(|s| s.is_some());
        f.agent_type[row] = if row == 0 { 0 } else { category(order[row - 1].agent_type) };
        if row > 0 {
            f.agent_ids[row - 1] = order[row - 1].track_id;
        }
        if let Some(c) = cur {
            let (h, p) = if row == 0 { (0.0, Point::ZERO) } else { (c.h, c.p) };
            f.agent_pos[row * 4..row * 4 + 4].copy_from_slice(&[
                p.x as f32,
                p.y as f32,
                h.cos() as f32,
                h.sin() as f32,
            ]);
        }
    }
    // Ego state (PlanTF's calculate_additional_ego_states).
    let yaw_rate = if n_hist >= 2 {
        soe_scenario::angle_diff(ego.pose.heading, scene.ego[n_hist - 2].pose.heading) / 0.1
    } else {
        0.0
    };
    let steer = if ego.vx.abs() < 0.2 {
        0.0
    } else {
        (yaw_rate * veh.wheel_base / ego.vx.abs())
            .atan()
            .clamp(-2.0 * std::f64::consts::PI / 3.0, 2.0 * std::f64::consts::PI / 3.0)
    };
    f.ego_state = vec![0.0, 0.0, 0.0, ego.vx as f32, ego.ax as f32, steer as f32];
    build_map(scene, cfg, &frame, ego_center, &mut f);
    if f.agent_history.iter().chain(&f.map_points).any(|v| !v.is_finite()) {
        return Err(FeatureError::NonFinite("vector features"));
    }
    Ok(f)
}

/// `line` cut into the fewest equal pieces no longer than `max_len` (one piece when it is
/// shorter or degenerate).
fn pieces(line: &[Point], max_len: f64) -> Vec<Vec<Point>> {
    let poly = Polyline::new(line.to_vec());
    let total = poly.length();
    let n = (total / max_len).ceil();
    if line.len() < 2 || !n.is_finite() || n <= 1.0 {
        return vec![line.to_vec()];
    }
    let n = n as usize;
    let len = total / n as f64;
    (0..n).map(|i| poly.slice(i as f64 * len, (i + 1) as f64 * len)).collect()
}

fn build_map(
    scene: &SceneView<'_>,
    cfg: &VectorConfig,
    frame: &EgoFrame,
    ego_center: Point,
    f: &mut VectorFeatures,
) {
    let map = scene.map;
    let (m, p) = (cfg.max_polylines, cfg.polyline_points);
    // (distance, type, centreline, on_route, light, speed limit)
    type Poly = (f64, i64, Vec<Point>, bool, i64, Option<f64>);
    let mut polys: Vec<Poly> = Vec::new();
    for (layer, ty) in [(Layer::Lane, 0), (Layer::LaneConnector, 1)] {
        for i in map.within_radius(layer, ego_center, cfg.map_radius) {
            let s = &map.segments[i];
            let light = if s.is_connector {
                light_code(scene.lights.iter().find(|(id, _)| *id == s.id).map(|(_, st)| *st))
            } else {
                3
            };
            let on_route = scene.route.contains(&s.roadblock);
            if cfg.piece_m > 0.0 {
                for piece in pieces(&s.centerline, cfg.piece_m) {
                    let d = distance_to_polyline(&piece, ego_center);
                    if d <= cfg.map_radius {
                        polys.push((d, ty, piece, on_route, light, s.speed_limit));
                    }
                }
            } else {
                let d = distance_to_polygon(&s.polygon, ego_center);
                polys.push((d, ty, s.centerline.clone(), on_route, light, s.speed_limit));
            }
        }
    }
    for i in map.within_radius(Layer::Crosswalk, ego_center, cfg.map_radius) {
        let poly = &map.crosswalks[i].polygon;
        if poly.len() >= 4 {
            let mid = vec![(poly[0] + poly[3]) / 2.0, (poly[1] + poly[2]) / 2.0];
            polys.push((distance_to_polygon(poly, ego_center), 2, mid, false, 3, None));
        }
    }
    polys.sort_by(|a, b| a.0.total_cmp(&b.0).then(a.1.cmp(&b.1)));
    polys.truncate(m);
    f.map_points = vec![0.0; m * p * MAP_CHANNELS];
    f.map_point_valid = vec![false; m * p];
    f.map_valid = vec![false; m];
    f.map_type = vec![0; m];
    f.map_on_route = vec![0; m];
    f.map_light = vec![3; m];
    f.map_speed = vec![0.0; m];
    f.map_has_speed = vec![false; m];
    f.map_pos = vec![0.0; m * 4];
    for (row, (_, ty, line, on_route, light, speed)) in polys.iter().enumerate() {
        let pts: Vec<Point> = resample(line, p).into_iter().map(|q| frame.point(q)).collect();
        let center = pts[p / 2];
        let cdir = pts[(p / 2 + 1).min(p)] - pts[p / 2];
        let co = cdir.y.atan2(cdir.x);
        f.map_pos[row * 4..row * 4 + 4].copy_from_slice(&[
            center.x as f32,
            center.y as f32,
            co.cos() as f32,
            co.sin() as f32,
        ]);
        for k in 0..p {
            let (a, b) = (pts[k], pts[k + 1]);
            let v = b - a;
            let o = v.y.atan2(v.x);
            let base = (row * p + k) * MAP_CHANNELS;
            let vals = [a.x - center.x, a.y - center.y, v.x, v.y, o.cos(), o.sin()];
            for (c, x) in vals.iter().enumerate() {
                f.map_points[base + c] = *x as f32;
            }
            f.map_point_valid[row * p + k] =
                a.x.abs() < cfg.map_radius && a.y.abs() < cfg.map_radius;
        }
        f.map_valid[row] = f.map_point_valid[row * p..(row + 1) * p].iter().any(|v| *v);
        f.map_type[row] = *ty;
        f.map_on_route[row] = i64::from(*on_route);
        f.map_light[row] = *light;
        f.map_speed[row] = speed.unwrap_or(0.0) as f32;
        f.map_has_speed[row] = speed.is_some();
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::scene::LogObservations;
    use soe_scenario::{MapIndex, builder};

    #[test]
    fn straight_road_tokens() {
        let s = builder::straight_road_scenario();
        let map = MapIndex::new(&s.map);
        let obs = LogObservations::new(&s);
        let scene = obs.scene(&s, &map, s.t0_index, 20);
        let cfg = VectorConfig::default();
        let f = build_vector(&scene, &cfg).unwrap();
        let a = 1 + cfg.max_agents;
        assert_eq!(f.agent_history.len(), a * 20 * AGENT_CHANNELS);
        // Ego row: 8 m/s straight -> dx = 0.8 m per step, dy 0, cos 1, valid.
        let ego0 = &f.agent_history[0..AGENT_CHANNELS];
        assert!(
            (ego0[0] - 0.8).abs() < 1e-5
                && ego0[1].abs() < 1e-6
                && (ego0[4] - 1.0).abs() < 1e-6
                && ego0[8] == 1.0
        );
        assert_eq!(f.ego_state[3], 8.0);
        // Two agents, nearest first: the lane-2 car (11 m/s) is nearer the ego centre than the lead.
        assert_eq!(&f.agent_ids[..2], &[2, 1]);
        assert_eq!(f.agent_ids[2], u32::MAX);
        assert!(f.agent_valid[1] && f.agent_valid[2] && !f.agent_valid[3]);
        // Lead at +30 m (rear axle to its centre) in the ego frame.
        let lead_x = f.agent_pos[2 * 4];
        assert!((lead_x - 30.0).abs() < 1e-4, "lead at {lead_x}");
        // Map: the two lanes, cut into pieces of at most 30 m, each on the route with the
        // speed limit; whole centrelines (piece_m 0) give the two lanes as two polylines.
        let p = cfg.polyline_points;
        let rows: Vec<usize> = (0..cfg.max_polylines).filter(|&r| f.map_valid[r]).collect();
        assert!(rows.len() >= 4, "{} pieces", rows.len());
        for &r in &rows {
            let seg = |k: usize| {
                let b = (r * p + k) * MAP_CHANNELS;
                f64::from(f.map_points[b + 2]).hypot(f64::from(f.map_points[b + 3]))
            };
            let len: f64 = (0..p).map(seg).sum();
            assert!(len <= 30.0 + 1e-3 && (0..p).all(|k| seg(k) <= 1.5 + 1e-4), "row {r}: {len} m");
            assert!(f.map_on_route[r] == 1 && f.map_has_speed[r]);
            assert!((f.map_speed[r] - 15.0).abs() < 1e-6);
        }
        let whole = build_vector(&scene, &VectorConfig { piece_m: 0.0, ..cfg }).unwrap();
        assert_eq!(whole.map_valid.iter().filter(|v| **v).count(), 2);
    }

    #[test]
    fn pieces_cover_the_line_in_equal_parts() {
        let line = [Point::new(0.0, 0.0), Point::new(50.0, 0.0), Point::new(50.0, 25.0)];
        let ps = pieces(&line, 30.0);
        assert_eq!(ps.len(), 3);
        for (i, piece) in ps.iter().enumerate() {
            let len = Polyline::new(piece.clone()).length();
            assert!((len - 25.0).abs() < 1e-9, "piece {i}: {len}");
        }
        assert_eq!(ps[0][0], line[0]);
        assert!(ps[1].contains(&line[1]));
        assert!(ps[2].last().is_some_and(|q| q.distance(line[2]) < 1e-9));
        assert_eq!(pieces(&line[..2], 60.0).len(), 1);
        assert!((distance_to_polyline(&line, Point::new(60.0, 10.0)) - 10.0).abs() < 1e-12);
    }
}
