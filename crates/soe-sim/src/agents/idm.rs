//! Reactive agents as nuPlan's `IDMAgents` (`idm_agents_builder.py`, `idm_agent_manager.py`,
//! `idm_policy.py`): vehicles present at iteration 0 are put on map rails and driven by IDM,
//! agents are updated one after another in track order (Gauss-Seidel), red lights become
//! stop-line obstacles, and open-loop objects (pedestrians, cones, ...) are replayed from the log.
//! Bicycles are dropped in reactive mode, as in the devkit.

use crate::vehicle::VehicleParameters;
use soe_scenario::geometry::{Point, Polyline, Pose};
use soe_scenario::shapes::{CompoundShape, ConvexShape, Corridor, buffered_polyline};
use soe_scenario::{
    AgentType, EgoState, Layer, LightStatus, MapIndex, ObservedAgent, Scenario, SegIdx,
};
use std::collections::{HashMap, VecDeque};

/// The devkit's `idm_agents_observation.yaml` constants.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IdmParameters {
    /// Fallback target speed, m/s.
    pub target_velocity: f64,
    /// Minimum gap to the lead, m.
    pub min_gap_to_lead_agent: f64,
    /// Desired time headway, s.
    pub headway_time: f64,
    /// Maximum acceleration, m/s^2.
    pub accel_max: f64,
    /// Maximum deceleration, m/s^2.
    pub decel_max: f64,
    /// Route is extended while less than this plus `target * headway` is left, m.
    pub minimum_path_length: f64,
    /// Agents farther than this from the ego centre are removed for good, m.
    pub radius: f64,
    /// IDM exponent delta.
    pub exponent: f64,
}

impl IdmParameters {
    /// nuPlan's values.
    pub const fn nuplan() -> Self {
        Self {
            target_velocity: 10.0,
            min_gap_to_lead_agent: 1.0,
            headway_time: 1.5,
            accel_max: 1.0,
            decel_max: 2.0,
            minimum_path_length: 20.0,
            radius: 100.0,
            exponent: 4.0,
        }
    }

    /// IDM acceleration for speed `v`, target `v0`, lead at `gap` (already net of the lead's
    /// rear length) moving at `v_lead`, clipped to [-decel_max, accel_max].
    pub fn acceleration(&self, v: f64, v0: f64, gap: f64, v_lead: f64) -> f64 {
        let s = gap.max(self.min_gap_to_lead_agent);
        let s_star = self.min_gap_to_lead_agent
            + v * self.headway_time
            + v * (v - v_lead) / (2.0 * (self.accel_max * self.decel_max).sqrt());
        let free = if v0 > 0.0 { pow_exponent(v / v0, self.exponent) } else { 1.0 };
        (self.accel_max * (1.0 - free - (s_star / s).powi(2)))
            .clamp(-self.decel_max, self.accel_max)
    }
}

/// The types replayed from the log in reactive mode (`open_loop_detections_types`).
pub fn is_open_loop_type(t: AgentType) -> bool {
    matches!(
        t,
        AgentType::Pedestrian
            | AgentType::Barrier
            | AgentType::CzoneSign
            | AgentType::TrafficCone
            | AgentType::GenericObject
    )
}

/// A rail: a lane centreline with near-duplicate vertices dropped.
fn rail(mut pts: Vec<Point>) -> Polyline {
    pts.dedup_by(|a, b| a.distance(*b) < 1e-9);
    Polyline::new(pts)
}

/// One IDM vehicle on map rails.
#[derive(Debug, Clone)]
pub struct IdmAgent {
    /// Track token.
    pub track_id: u32,
    /// Box length.
    pub length: f64,
    /// Box width.
    pub width: f64,
    route: VecDeque<SegIdx>,
    path: Polyline,
    /// Arc length along the current path, m.
    pub progress: f64,
    /// Speed, m/s.
    pub velocity: f64,
    target_velocity: f64,
    geometry: CompoundShape,
}

impl IdmAgent {
    /// Box centre pose at the (clamped) progress.
    pub fn pose(&self) -> Pose {
        self.path.pose_at(self.progress)
    }
    fn progress_to_go(&self) -> f64 {
        self.path.length() - self.progress
    }
    fn box_shape(&self) -> Option<ConvexShape> {
        ConvexShape::oriented_box(self.pose(), self.length, self.width)
    }
}

const MAX_ROUTE_SEGMENTS: usize = 5;

/// How far along its path an agent looks for a lead, m. nuPlan looks along the whole path to
/// go; the cap is listed among the simplifications in docs/architecture.md.
pub const CORRIDOR_LOOKAHEAD: f64 = 150.0;

/// Keeps at most four vertices of a short polyline (the swept area ahead of an agent), so that
/// its occupancy is a few convex pieces rather than one per map vertex.
fn coarsen(pts: &[Point]) -> Vec<Point> {
    if pts.len() <= 4 {
        return pts.to_vec();
    }
    let n = pts.len() - 1;
    vec![pts[0], pts[n / 3], pts[2 * n / 3], pts[n]]
}

/// The reactive agents of one scenario.
#[derive(Debug, Clone)]
pub struct IdmAgents {
    /// Parameters.
    pub params: IdmParameters,
    /// Active agents, in track order.
    pub agents: Vec<IdmAgent>,
    vehicle: VehicleParameters,
    iteration: usize,
}

enum Occupant {
    Ego,
    Agent(usize),
    Other,
}

type Candidate<'s> = (f64, usize, &'s CompoundShape, Occupant);

fn offer_candidate<'s>(
    corridor: &Corridor,
    geometry: &CompoundShape,
    shape: &'s CompoundShape,
    who: Occupant,
    order: usize,
    cands: &mut Vec<Candidate<'s>>,
) {
    if corridor.meets(shape) {
        cands.push((geometry.distance_lower_bound(shape), order, shape, who));
    }
}

impl IdmAgents {
    /// Builds the agents at iteration 0 (`build_idm_agents_on_map_rails`).
    pub fn build(
        scenario: &Scenario,
        map: &MapIndex,
        vehicle: &VehicleParameters,
        params: IdmParameters,
    ) -> Self {
        let k0 = scenario.t0_index;
        let mut out = Self { params, agents: Vec::new(), vehicle: *vehicle, iteration: 0 };
        let Some(ego0) = scenario.ego.get(k0) else { return out };
        let ego_shape = ConvexShape::hull(&vehicle.footprint(ego0.pose));
        let open_loop: Vec<ConvexShape> = scenario
            .agents
            .iter()
            .filter(|t| is_open_loop_type(t.agent_type))
            .filter_map(|t| {
                let s = t.states.get(k0).copied().flatten()?;
                ConvexShape::oriented_box(s.pose(), t.length, t.width)
            })
            .collect();
        let mut accepted: Vec<ConvexShape> = Vec::new();
        for track in scenario.agents.iter().filter(|t| t.agent_type == AgentType::Vehicle) {
            let Some(st) = track.states.get(k0).copied().flatten() else { continue };
            let p = Point::new(st.x, st.y);
            let mut cands = map.containing(Layer::Lane, p);
            if cands.is_empty() && map.is_in_layer(Layer::Intersection, p) {
                cands = map.containing(Layer::LaneConnector, p);
            }
            let best = cands
                .iter()
                .map(|&i| (i, (map.segments[i].nearest_pose(p).heading - st.heading).abs()))
                .min_by(|a, b| a.1.total_cmp(&b.1));
            let Some((seg_idx, _)) = best else { continue };
            let seg = &map.segments[seg_idx];
            let snapped = seg.nearest_pose(p);
            let Some(shape) = ConvexShape::oriented_box(snapped, track.length, track.width) else {
                continue;
            };
            let overlaps = ego_shape.as_ref().is_some_and(|e| e.intersects(&shape))
                || open_loop.iter().any(|o| o.intersects(&shape))
                || accepted.iter().any(|o| o.intersects(&shape));
            if overlaps {
                continue;
            }
            let speed = st.vx.hypot(st.vy);
            let velocity = if speed.is_nan() { ego0.speed() } else { speed };
            let target_velocity =
                seg.speed_limit.filter(|v| *v > 0.0).unwrap_or(params.target_velocity);
            let path = rail(seg.centerline.clone());
            let progress = seg.project(p).s;
            accepted.push(shape.clone());
            out.agents.push(IdmAgent {
                track_id: track.id,
                length: track.length,
                width: track.width,
                route: VecDeque::from([seg_idx]),
                path,
                progress,
                velocity,
                target_velocity,
                geometry: CompoundShape { parts: vec![shape] },
            });
        }
        out
    }

    /// The observation at the current iteration: IDM vehicles, then open-loop objects.
    pub fn observe(&self, scenario: &Scenario) -> Vec<ObservedAgent> {
        let mut obs: Vec<ObservedAgent> = self
            .agents
            .iter()
            .map(|a| {
                let pose = a.pose();
                ObservedAgent {
                    track_id: a.track_id,
                    agent_type: AgentType::Vehicle,
                    pose,
                    length: a.length,
                    width: a.width,
                    vx: a.velocity * pose.heading.cos(),
                    vy: a.velocity * pose.heading.sin(),
                }
            })
            .collect();
        obs.extend(self.open_loop_at(scenario, scenario.log_index(self.iteration)));
        obs
    }

    fn open_loop_at(&self, scenario: &Scenario, k: usize) -> Vec<ObservedAgent> {
        crate::agents::log_observation(scenario, k)
            .into_iter()
            .filter(|o| is_open_loop_type(o.agent_type))
            .collect()
    }

    fn light(lights: &HashMap<u32, LightStatus>, id: u32) -> LightStatus {
        lights.get(&id).copied().unwrap_or(LightStatus::Unknown)
    }

    fn plan_route(&self, a: &mut IdmAgent, map: &MapIndex, lights: &HashMap<u32, LightStatus>) {
        let p = self.params;
        while a.progress_to_go() < p.minimum_path_length + a.target_velocity * p.headway_time {
            let Some(&last) = a.route.back() else { return };
            let next = map.segments[last]
                .successors
                .iter()
                .copied()
                .filter(|&s| {
                    let seg = &map.segments[s];
                    let st = Self::light(lights, seg.id);
                    if seg.has_traffic_light {
                        st == LightStatus::Green
                    } else {
                        st != LightStatus::Red
                    }
                })
                .map(|s| (s, map.segments[s].curvature_at(0.0).abs()))
                .min_by(|x, y| x.1.total_cmp(&y.1));
            let Some((s, _)) = next else { return };
            let mut pts = a.path.slice(a.progress, a.path.length());
            pts.extend_from_slice(&map.segments[s].centerline);
            a.path = rail(pts);
            a.progress = 0.0;
            a.route.push_back(s);
            while a.route.len() > MAX_ROUTE_SEGMENTS {
                a.route.pop_front();
            }
        }
    }

    /// Propagates every agent from iteration `i` to `i + 1` against the ego at `i`.
    pub fn step(&mut self, scenario: &Scenario, map: &MapIndex, i: usize, ego: &EgoState) {
        let k = scenario.log_index(i + 1);
        let (Some(t1), Some(t0)) =
            (scenario.timestamps_us.get(k), scenario.timestamps_us.get(k - 1))
        else {
            return;
        };
        let dt = (t1 - t0) as f64 * 1e-6;
        let lights: HashMap<u32, LightStatus> = scenario.lights_at(k).into_iter().collect();
        let p = self.params;
        let ego_center = self.vehicle.center_pose(ego.pose);
        // Occupancy: ego footprint at i, open-loop objects at i + 1, agents' stored geometry.
        let ego_shape = CompoundShape {
            parts: ConvexShape::hull(&self.vehicle.footprint(ego.pose)).into_iter().collect(),
        };
        let open_loop: Vec<CompoundShape> = self
            .open_loop_at(scenario, k)
            .into_iter()
            .filter_map(|o| ConvexShape::oriented_box(o.pose, o.length, o.width))
            .map(|s| CompoundShape { parts: vec![s] })
            .collect();
        let radius = p.radius;
        self.agents.retain(|a| a.pose().point().distance(ego_center.point()) <= radius);
        let ego_speed = ego.speed();
        for idx in 0..self.agents.len() {
            // Taken out (not cloned: its path can hold hundreds of points) and put back below.
            let placeholder = IdmAgent {
                track_id: u32::MAX,
                length: 0.0,
                width: 0.0,
                route: VecDeque::new(),
                path: Polyline::default(),
                progress: 0.0,
                velocity: 0.0,
                target_velocity: 0.0,
                geometry: CompoundShape::default(),
            };
            let mut a = std::mem::replace(&mut self.agents[idx], placeholder);
            self.plan_route(&mut a, map, &lights);
            let stop_lines: Vec<CompoundShape> = a
                .route
                .iter()
                .filter(|&&s| Self::light(&lights, map.segments[s].id) == LightStatus::Red)
                .flat_map(|&s| map.segments[s].stop_lines.iter())
                .filter_map(|&sl| ConvexShape::hull(&map.stop_lines[sl].polygon))
                .map(|s| CompoundShape { parts: vec![s] })
                .collect();
            let corridor_end = a.path.length().min(a.progress + CORRIDOR_LOOKAHEAD);
            let corridor = Corridor::new(a.path.slice(a.progress, corridor_end), a.width / 2.0);
            let heading = a.pose().heading;
            // Occupants meeting the corridor, nearest (by a bounds lower bound) first; exact
            // distances only until the bound exceeds the best found. Ties go to the earlier
            // occupant in the fixed order ego, agents, open-loop objects, stop lines.
            let mut cands: Vec<Candidate<'_>> = Vec::new();
            let offer = |shape, who, order, cands: &mut Vec<_>| {
                offer_candidate(&corridor, &a.geometry, shape, who, order, cands)
            };
            offer(&ego_shape, Occupant::Ego, 0, &mut cands);
            for (j, other) in self.agents.iter().enumerate() {
                if j != idx {
                    offer(&other.geometry, Occupant::Agent(j), 1 + j, &mut cands);
                }
            }
            let base = 1 + self.agents.len();
            for (k, s) in open_loop.iter().chain(stop_lines.iter()).enumerate() {
                offer(s, Occupant::Other, base + k, &mut cands);
            }
            cands.sort_by(|x, y| x.0.total_cmp(&y.0).then(x.1.cmp(&y.1)));
            let mut best: Option<(f64, usize, f64)> = None;
            for (lb, order, shape, who) in cands {
                if best.is_some_and(|(d, _, _)| lb > d) {
                    break;
                }
                let d = a.geometry.distance(shape);
                if best.is_some_and(|(bd, bo, _)| (bd, bo) <= (d, order)) {
                    continue;
                }
                let v = match who {
                    Occupant::Ego => ego_speed * (ego.pose.heading - heading).cos(),
                    Occupant::Agent(j) => {
                        self.agents[j].velocity * (self.agents[j].pose().heading - heading).cos()
                    }
                    Occupant::Other => 0.0,
                };
                best = Some((d, order, v));
            }
            let lead = best.map(|(d, _, v)| (d, v));
            let end_limit =
                a.route.back().and_then(|&s| map.segments[s].speed_limit).filter(|v| *v > 0.0);
            if let Some(v) = end_limit {
                a.target_velocity = v;
            }
            let (gap, v_lead) = match lead {
                Some((d, v)) => (d, v),
                None => (a.progress_to_go() - a.length / 2.0, 0.0),
            };
            let acc = p.acceleration(a.velocity, a.target_velocity, gap, v_lead);
            a.progress += dt * a.velocity;
            a.velocity = (a.velocity + dt * acc).max(0.0);
            // Stored geometry: the box plus the path it will sweep over the next headway.
            let mut parts: Vec<ConvexShape> = a.box_shape().into_iter().collect();
            let ahead = coarsen(&a.path.slice(
                a.progress - a.length / 2.0,
                a.progress + a.length / 2.0 + a.velocity * p.headway_time,
            ));
            parts.extend(buffered_polyline(&ahead, a.width / 2.0).parts);
            a.geometry = CompoundShape { parts };
            self.agents[idx] = a;
        }
        self.iteration = i + 1;
    }
}

#[cfg(test)]
mod tests;

/// `x^e`, through `powi` for the integer exponents IDM uses (4 and 10): several times faster.
fn pow_exponent(x: f64, e: f64) -> f64 {
    if e.fract() == 0.0 && e.abs() < 64.0 { x.powi(e as i32) } else { x.powf(e) }
}
