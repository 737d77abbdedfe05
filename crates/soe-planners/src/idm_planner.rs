//! An IDM planner along the route centreline (nuPlan's `IDMPlanner`, `idm_planner.yaml`):
//! speed from the intelligent driver model behind the nearest obstacle in the corridor or the
//! stop line of a red light, positions on the centreline.

use crate::lead::{Lead, find_lead};
use crate::route_path::RoutePath;
use rayon::prelude::*;
use soe_scenario::{
    EgoState, LaneId, LightStatus, MapIndex, ObservedAgent, Trajectory, TrajectoryPoint,
};
use soe_sim::vehicle::VehicleParameters;
use soe_sim::{Planner, PlannerError, PlannerInitialization, PlannerInput};

/// IDM constants and horizon.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct IdmConfig {
    /// Target speed when the lane has no limit, m/s.
    pub target_velocity: f64,
    /// Minimum gap, m.
    pub min_gap: f64,
    /// Time headway, s.
    pub headway_time: f64,
    /// Maximum acceleration, m/s^2.
    pub accel_max: f64,
    /// Comfortable deceleration (and clip), m/s^2.
    pub decel_max: f64,
    /// IDM exponent.
    pub exponent: f64,
}

impl IdmConfig {
    /// nuPlan's `idm_planner.yaml` values.
    pub const fn nuplan() -> Self {
        Self {
            target_velocity: 10.0,
            min_gap: 1.0,
            headway_time: 1.5,
            accel_max: 1.0,
            decel_max: 3.0,
            exponent: 4.0,
        }
    }
    /// IDM acceleration, clipped to [-decel_max, accel_max].
    pub fn acceleration(&self, v: f64, v0: f64, lead: Option<Lead>) -> f64 {
        let free = if v0 > 0.0 { pow_exponent((v / v0).max(0.0), self.exponent) } else { 1.0 };
        let interaction = match lead {
            Some(l) => {
                let s_star = self.min_gap
                    + v * self.headway_time
                    + v * (v - l.speed) / (2.0 * (self.accel_max * self.decel_max).sqrt());
                (s_star.max(0.0) / l.gap.max(0.1)).powi(2)
            }
            None => 0.0,
        };
        (self.accel_max * (1.0 - free - interaction)).clamp(-self.decel_max, self.accel_max)
    }
}

/// Steps of 0.1 s in an 8 s output trajectory.
pub const OUTPUT_STEPS: usize = 80;

/// Unrolls IDM along `path` from the ego state for `steps` steps of 0.1 s, the lead moving at
/// constant speed; returns the trajectory (the current pose first) and the speeds.
#[allow(clippy::too_many_arguments)]
pub fn unroll_idm(
    cfg: &IdmConfig,
    path: &RoutePath,
    map: &MapIndex,
    ego: &EgoState,
    lead: Option<Lead>,
    speed_scale: f64,
    fallback_limit: f64,
    steps: usize,
) -> (Trajectory, Vec<f64>) {
    let dt = 0.1;
    let mut s = path.project(ego.pose.point()).s;
    let mut v = ego.vx.max(0.0);
    let mut lead = lead;
    let mut points = Vec::with_capacity(steps + 1);
    let mut speeds = Vec::with_capacity(steps + 1);
    // The plan starts on the path at the ego's progress (as PDM's proposals do), not at the
    // ego itself: the tracker then sees the lateral error and steers it out, where starting
    // at the ego would hide it and let a curve push the ego outwards for good.
    points.push(TrajectoryPoint { timestamp_us: ego.timestamp_us, pose: path.pose_at(s) });
    speeds.push(v);
    let mut cursor = path.cursor();
    for k in 1..=steps {
        let limit = map.segments[path.segment_at(s)].speed_limit.unwrap_or(fallback_limit);
        let a = cfg.acceleration(v, limit * speed_scale, lead);
        let ds = v * dt;
        s += ds;
        if let Some(l) = lead.as_mut() {
            l.gap = (l.gap + l.speed * dt - ds).max(0.0);
        }
        v = (v + a * dt).max(0.0);
        points.push(TrajectoryPoint {
            timestamp_us: ego.timestamp_us + k as i64 * 100_000,
            pose: cursor.pose_at(s),
        });
        speeds.push(v);
    }
    (Trajectory { points }, speeds)
}

/// Looks for the lead over the distance the ego can cover in 8 s, plus a margin.
pub fn lead_for(
    path: &RoutePath,
    map: &MapIndex,
    agents: &[ObservedAgent],
    lights: &[(LaneId, LightStatus)],
    ego: &EgoState,
    vehicle: &VehicleParameters,
    horizon: f64,
) -> Option<Lead> {
    let s = path.project(ego.pose.point()).s;
    find_lead(path, map, agents, lights, s, vehicle.front_length, vehicle.width / 2.0, horizon)
}

/// The IDM planner.
#[derive(Debug, Clone)]
pub struct IdmPlanner {
    /// Constants.
    pub config: IdmConfig,
    paths: Vec<Option<RoutePath>>,
}

impl Default for IdmPlanner {
    fn default() -> Self {
        Self { config: IdmConfig::nuplan(), paths: Vec::new() }
    }
}

impl Planner for IdmPlanner {
    fn name(&self) -> String {
        "idm".into()
    }

    fn initialize(&mut self, inits: &[PlannerInitialization<'_>]) -> Vec<Result<(), PlannerError>> {
        let n = inits.iter().map(|i| i.slot + 1).max().unwrap_or(0);
        self.paths = vec![None; n];
        inits
            .iter()
            .map(|init| {
                let path = RoutePath::at_start(init)?;
                self.paths[init.slot] = Some(path);
                Ok(())
            })
            .collect()
    }

    fn plan(&mut self, inputs: &[PlannerInput<'_>]) -> Vec<Result<Trajectory, PlannerError>> {
        let cfg = self.config;
        let paths = &self.paths;
        inputs
            .par_iter()
            .map(|inp| {
                let path = paths
                    .get(inp.slot)
                    .and_then(|p| p.as_ref())
                    .ok_or_else(|| PlannerError::new("slot not initialised"))?;
                let cur =
                    inp.history.current().ok_or_else(|| PlannerError::new("empty history"))?;
                let horizon = 40.0 + cur.ego.vx.max(0.0) * 8.0;
                let lead = lead_for(
                    path,
                    inp.map,
                    &cur.agents,
                    inp.traffic_lights,
                    &cur.ego,
                    inp.vehicle,
                    horizon,
                );
                Ok(unroll_idm(
                    &cfg,
                    path,
                    inp.map,
                    &cur.ego,
                    lead,
                    1.0,
                    cfg.target_velocity,
                    OUTPUT_STEPS,
                )
                .0)
            })
            .collect()
    }
}

/// `x^e`, through `powi` for the integer exponents IDM uses (4 and 10): several times faster.
fn pow_exponent(x: f64, e: f64) -> f64 {
    if e.fract() == 0.0 && e.abs() < 64.0 { x.powi(e as i32) } else { x.powf(e) }
}
