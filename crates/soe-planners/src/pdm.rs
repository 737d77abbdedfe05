//! A PDM-Closed-like planner (tuplan_garage's `PDMClosedPlanner`, planners.md section 3.3):
//! 3 lateral paths x 5 IDM speed fractions = 15 proposals, constant-velocity forecasts, each
//! proposal executed with the same LQR tracker and kinematic bicycle the simulator uses, scored
//! with closed-loop metric terms, the best one unrolled to 8 s, and an emergency brake.
//!
//! The scorer: nuPlan's at-fault collision multiplier and comfort check from soe-metrics on
//! each executed proposal; our own drivable-area (nuPlan's 0.3 m tolerance), progress and a
//! 0.3/0.6/0.9 s TTC (as PDM's scorer), no driving-direction term.

use crate::idm_planner::{IdmConfig, OUTPUT_STEPS, lead_for, unroll_idm};
use crate::route_path::RoutePath;
use rayon::prelude::*;
use soe_metrics::{MetricConfig, ego_is_comfortable, no_ego_at_fault_collisions};
use soe_scenario::geometry::Pose;
use soe_scenario::shapes::ConvexShape;
use soe_scenario::{EgoState, MapIndex, ObservedAgent, Trajectory, TrajectoryPoint};
use soe_sim::controller::{KinematicBicycle, LqrTracker};
use soe_sim::vehicle::VehicleParameters;
use soe_sim::{Planner, PlannerError, PlannerInitialization, PlannerInput};

/// PDM-Closed constants.
#[derive(Debug, Clone, PartialEq)]
pub struct PdmConfig {
    /// Lateral offsets of the paths, m (0 = centreline).
    pub lateral_offsets: Vec<f64>,
    /// Fractions of the speed limit used as IDM targets.
    pub speed_fractions: Vec<f64>,
    /// Speed limit assumed where the lane has none, m/s.
    pub fallback_limit: f64,
    /// IDM constants of the proposals.
    pub idm: IdmConfig,
    /// Proposal horizon in 0.1 s steps (4 s).
    pub proposal_steps: usize,
    /// Collision within this time triggers the emergency brake, s.
    pub brake_time_to_infraction: f64,
    /// The emergency brake only acts below this speed, m/s.
    pub brake_max_speed: f64,
}

impl Default for PdmConfig {
    fn default() -> Self {
        Self {
            lateral_offsets: vec![0.0, -1.0, 1.0],
            speed_fractions: vec![0.2, 0.4, 0.6, 0.8, 1.0],
            fallback_limit: 15.0,
            idm: IdmConfig {
                target_velocity: 15.0,
                min_gap: 1.0,
                headway_time: 1.5,
                accel_max: 1.5,
                decel_max: 3.0,
                exponent: 10.0,
            },
            proposal_steps: 40,
            brake_time_to_infraction: 2.0,
            brake_max_speed: 5.0,
        }
    }
}

/// The score of one proposal and why.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct ProposalScore {
    /// Product of the multiplicative terms.
    pub multiplier: f64,
    /// Raw progress along the centreline, m.
    pub progress: f64,
    /// 1 if no projected collision within 0.9 s.
    pub ttc: f64,
    /// 1 if the executed accelerations and yaw rates stay in nuPlan's comfort bounds.
    pub comfort: f64,
    /// Time of the first at-fault collision, s.
    pub collision_time: Option<f64>,
}

struct Forecast {
    boxes: Vec<Vec<ConvexShape>>, // per agent, per step k = 0..=steps
    /// The forecast agents at each step k = 0..=steps, for soe-metrics' collision check.
    per_step: Vec<Vec<ObservedAgent>>,
}

/// Whether `agent`'s box overlaps the ego's (`ego`: the hull of its footprint): PDM ignores
/// such tracks (its object manager), so it plans from inside a collision as if it were free.
pub fn overlaps_ego(ego: &ConvexShape, agent: &ObservedAgent) -> bool {
    ConvexShape::oriented_box(agent.pose, agent.length, agent.width)
        .is_some_and(|b| ego.intersects(&b))
}

fn forecast(agents: &[ObservedAgent], ego_shape: Option<&ConvexShape>, steps: usize) -> Forecast {
    let mut kept = Vec::new();
    let mut boxes = Vec::new();
    for a in agents {
        // Tracks already overlapping the ego are ignored (PDM's object manager).
        if ego_shape.is_some_and(|e| overlaps_ego(e, a)) {
            continue;
        }
        let per: Vec<ConvexShape> = (0..=steps)
            .filter_map(|k| {
                let t = k as f64 * 0.1;
                ConvexShape::oriented_box(
                    Pose::new(a.pose.x + a.vx * t, a.pose.y + a.vy * t, a.pose.heading),
                    a.length,
                    a.width,
                )
            })
            .collect();
        if per.len() == steps + 1 {
            kept.push(*a);
            boxes.push(per);
        }
    }
    let per_step = (0..=steps)
        .map(|k| {
            let t = k as f64 * 0.1;
            kept.iter()
                .map(|a| ObservedAgent {
                    pose: Pose::new(a.pose.x + a.vx * t, a.pose.y + a.vy * t, a.pose.heading),
                    ..*a
                })
                .collect()
        })
        .collect();
    Forecast { boxes, per_step }
}

fn is_behind(ego: Pose, p: soe_scenario::Point) -> bool {
    let d = p - ego.point();
    let ang =
        (d.y.atan2(d.x) - ego.heading).sin().atan2((d.y.atan2(d.x) - ego.heading).cos()).abs();
    ang > 150f64.to_radians()
}

/// nuPlan's drivable-area tolerance: a corner counts as off-road only when it is farther than
/// this from every lane, connector and drivable-area polygon, m.
pub const DRIVABLE_TOLERANCE: f64 = 0.3;

fn off_road(map: &MapIndex, c: soe_scenario::Point) -> bool {
    use soe_scenario::Layer;
    if map.is_drivable(c) {
        return false;
    }
    let near = |l: Layer| {
        map.distance_to_layer(l, c, DRIVABLE_TOLERANCE).is_some_and(|d| d < DRIVABLE_TOLERANCE)
    };
    !(near(Layer::Lane) || near(Layer::LaneConnector) || near(Layer::DrivableArea))
}

/// The PDM-Closed-like planner.
#[derive(Debug, Clone)]
pub struct PdmClosedPlanner {
    /// Constants.
    pub config: PdmConfig,
    /// Tracker and motion model of the proposals' rollout; both drive the input's vehicle.
    tracker: LqrTracker,
    model: KinematicBicycle,
    metric: MetricConfig,
    paths: Vec<Vec<RoutePath>>,
}

impl Default for PdmClosedPlanner {
    fn default() -> Self {
        Self {
            config: PdmConfig::default(),
            tracker: LqrTracker::nuplan(),
            model: KinematicBicycle::nuplan(),
            metric: MetricConfig::nuplan(),
            paths: Vec::new(),
        }
    }
}

impl PdmClosedPlanner {
    fn score(
        &self,
        v: &VehicleParameters,
        map: &MapIndex,
        centre: &RoutePath,
        states: &[EgoState],
        fc: &Forecast,
    ) -> ProposalScore {
        // Collisions and comfort as nuPlan's metrics compute them (soe-metrics), on the
        // executed proposal; lateral contacts count as in-lane (no map query per proposal).
        let collisions = no_ego_at_fault_collisions(
            states,
            v,
            &fc.per_step,
            &vec![true; states.len()],
            &self.metric.collision,
        );
        let collision_mult = collisions.score;
        let collision_time =
            collisions.collisions.iter().find(|c| c.at_fault).map(|c| c.sample as f64 * 0.1);
        let comfort =
            ego_is_comfortable(states, v, &self.metric.comfort).map_or(0.0, |c| c.score());
        let mut drivable = 1.0;
        let mut ttc = 1.0;
        for (k, e) in states.iter().enumerate().skip(1) {
            let center = v.center_pose(e.pose);
            if k % 2 == 0 && drivable > 0.0 && v.footprint(e.pose).iter().any(|c| off_road(map, *c))
            {
                drivable = 0.0;
            }
            // TTC: the box pushed ahead at constant velocity for 0.3, 0.6, 0.9 s.
            if ttc > 0.0 && k <= 20 && e.vx > 0.005 {
                for dt in [0.3, 0.6, 0.9] {
                    let kk = ((k as f64 * 0.1 + dt) / 0.1).round() as usize;
                    let moved = center.forward(e.vx * dt);
                    let Some(b) = ConvexShape::oriented_box(moved, v.length, v.width) else {
                        continue;
                    };
                    if fc.boxes.iter().any(|bx| {
                        bx.get(kk).is_some_and(|o| o.intersects(&b))
                            && !is_behind(e.pose, bx[kk.min(bx.len() - 1)].points()[0])
                    }) {
                        ttc = 0.0;
                    }
                }
            }
        }
        let s0 = centre.project(states[0].pose.point()).s;
        let s1 = centre.project(states[states.len() - 1].pose.point()).s;
        ProposalScore {
            multiplier: collision_mult * drivable,
            progress: s1 - s0,
            ttc,
            comfort,
            collision_time,
        }
    }

    fn execute(
        &self,
        v: &VehicleParameters,
        ego: &EgoState,
        traj: &Trajectory,
        steps: usize,
    ) -> Option<Vec<EgoState>> {
        let tracker = LqrTracker { vehicle: *v, ..self.tracker };
        let model = KinematicBicycle { vehicle: *v, ..self.model };
        let reference = tracker.prepare(traj).ok()?;
        let mut states = Vec::with_capacity(steps + 1);
        let mut e = *ego;
        states.push(e);
        for _ in 0..steps {
            let cmd = tracker.command(&e, &reference);
            e = model.propagate(&e, cmd, 0.1);
            if !e.is_finite() {
                return None;
            }
            states.push(e);
        }
        Some(states)
    }

    fn brake(&self, ego: &EgoState) -> Trajectory {
        let mut points = Vec::with_capacity(OUTPUT_STEPS + 1);
        let mut p = ego.pose;
        let mut v = ego.vx.max(0.0);
        points.push(TrajectoryPoint { timestamp_us: ego.timestamp_us, pose: p });
        for k in 1..=OUTPUT_STEPS {
            let a = (10.0 * (0.0 - v)).clamp(-4.05, 2.40);
            p = p.forward(v * 0.1);
            v = (v + a * 0.1).max(0.0);
            points.push(TrajectoryPoint {
                timestamp_us: ego.timestamp_us + k as i64 * 100_000,
                pose: p,
            });
        }
        Trajectory { points }
    }

    fn plan_one(&self, inp: &PlannerInput<'_>) -> Result<Trajectory, PlannerError> {
        let paths = self
            .paths
            .get(inp.slot)
            .filter(|p| !p.is_empty())
            .ok_or_else(|| PlannerError::new("slot not initialised"))?;
        let cur = inp.history.current().ok_or_else(|| PlannerError::new("empty history"))?;
        let ego = cur.ego;
        let cfg = &self.config;
        let v = inp.vehicle;
        let ego_shape = ConvexShape::hull(&v.footprint(ego.pose));
        let fc = forecast(&cur.agents, ego_shape.as_ref(), cfg.proposal_steps);
        let centre = &paths[0];
        let max_frac = cfg.speed_fractions.iter().copied().fold(0.0, f64::max);
        let mut best: Option<(f64, usize, f64, ProposalScore)> = None;
        let mut scored = Vec::new();
        for (pi, path) in paths.iter().enumerate() {
            let s_now = path.project(ego.pose.point()).s;
            let limit =
                inp.map.segments[path.segment_at(s_now)].speed_limit.unwrap_or(cfg.fallback_limit);
            let horizon = 20.0 + limit * max_frac * 8.0;
            let lead = lead_for(path, inp.map, &cur.agents, inp.traffic_lights, &ego, v, horizon);
            for &frac in &cfg.speed_fractions {
                let (traj, _) = unroll_idm(
                    &cfg.idm,
                    path,
                    inp.map,
                    &ego,
                    lead,
                    frac,
                    cfg.fallback_limit,
                    cfg.proposal_steps,
                );
                let Some(states) = self.execute(v, &ego, &traj, cfg.proposal_steps) else {
                    continue;
                };
                scored.push((pi, frac, lead, self.score(v, inp.map, centre, &states, &fc)));
            }
        }
        let max_progress = scored
            .iter()
            .filter(|s| s.3.multiplier > 0.0)
            .map(|s| s.3.progress)
            .fold(0.0, f64::max);
        for (pi, frac, _, sc) in &scored {
            let progress =
                if max_progress < 0.1 { 1.0 } else { (sc.progress / max_progress).clamp(0.0, 1.0) };
            let total = sc.multiplier * (5.0 * progress + 5.0 * sc.ttc + 2.0 * sc.comfort) / 12.0;
            if best.as_ref().is_none_or(|b| total > b.0) {
                best = Some((total, *pi, *frac, *sc));
            }
        }
        let Some((_, pi, frac, sc)) = best else { return Ok(self.brake(&ego)) };
        if sc.collision_time.is_some_and(|t| t <= cfg.brake_time_to_infraction)
            && ego.vx <= cfg.brake_max_speed
        {
            return Ok(self.brake(&ego));
        }
        let lead = scored.iter().find(|s| s.0 == pi).and_then(|s| s.2);
        Ok(unroll_idm(
            &cfg.idm,
            &paths[pi],
            inp.map,
            &ego,
            lead,
            frac,
            cfg.fallback_limit,
            OUTPUT_STEPS,
        )
        .0)
    }
}

impl Planner for PdmClosedPlanner {
    fn name(&self) -> String {
        "pdm".into()
    }

    fn initialize(&mut self, inits: &[PlannerInitialization<'_>]) -> Vec<Result<(), PlannerError>> {
        let n = inits.iter().map(|i| i.slot + 1).max().unwrap_or(0);
        self.paths = vec![Vec::new(); n];
        inits
            .iter()
            .map(|init| {
                let centre = RoutePath::at_start(init)?;
                let paths = self
                    .config
                    .lateral_offsets
                    .iter()
                    .map(|&d| if d == 0.0 { centre.clone() } else { centre.offset(d) })
                    .collect();
                self.paths[init.slot] = paths;
                Ok(())
            })
            .collect()
    }

    fn plan(&mut self, inputs: &[PlannerInput<'_>]) -> Vec<Result<Trajectory, PlannerError>> {
        let this = &*self;
        inputs.par_iter().map(|inp| this.plan_one(inp)).collect()
    }
}
