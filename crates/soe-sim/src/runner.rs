//! The lockstep batch runner: many scenarios advance together, the planner is called once per
//! iteration for the whole batch, and the per-scenario work (controller, agents) runs on rayon.
//!
//! Each scenario's result depends only on its own inputs and on the planner's answer for it,
//! so results do not depend on the thread count or on the batch composition (for planners
//! whose per-slot output does not depend on other slots, which the trait requires).

use crate::agents::{AgentSim, log_observation};
use crate::controller::TwoStageController;
use crate::history::HistoryBuffer;
use crate::perfect_tracking::perfect_tracking_step;
use crate::planner::{Planner, PlannerError, PlannerInitialization, PlannerInput};
use crate::trajectory::validate_trajectory;
use crate::vehicle::VehicleParameters;
use rayon::prelude::*;
use soe_scenario::{
    AgentMode, EgoState, MapIndex, ObservedAgent, SIMLOG_FORMAT_VERSION, Scenario, SimFailure,
    SimLog, SimStep, Trajectory,
};
use std::panic::{AssertUnwindSafe, catch_unwind};

/// Simulation settings.
#[derive(Debug, Clone)]
pub struct SimConfig {
    /// Agent mode (CLS-NR or CLS-R).
    pub mode: AgentMode,
    /// Shortest accepted planned horizon, s (nuPlan's competition rule: 8 s).
    pub min_horizon_s: f64,
    /// Ego vehicle: the one geometry of a run. The controller tracks and integrates with it
    /// (whatever vehicle `controller` was built with), the reactive agents and the planners
    /// see it, and every SimLog records it for the metrics and the report.
    pub vehicle: VehicleParameters,
    /// The controller that executes the plan (its vehicle is replaced by `vehicle`).
    pub controller: EgoController,
    /// Longest wall-clock time the planner may take for one scenario at one step; a scenario
    /// whose planning takes longer fails with the time in its `SimFailure`. `None` (nuPlan's
    /// default here, and [`SimConfig::nuplan`]'s): no deadline, so that results never depend
    /// on the machine's speed or load. A batch call is allowed `deadline x batch size`; when
    /// it takes longer, each of its scenarios is planned alone and timed, and those over the
    /// deadline fail. The deadline is checked when the planner returns: a planner that never
    /// returns is not interrupted.
    pub step_deadline: Option<std::time::Duration>,
}

/// How the ego executes a plan.
#[derive(Debug, Clone)]
#[allow(clippy::large_enum_variant)] // one per simulation; boxing buys nothing
pub enum EgoController {
    /// LQR tracker + kinematic bicycle (nuPlan's closed-loop default).
    TwoStage(TwoStageController),
    /// Jump to the planned pose (nuPlan's `PerfectTrackingController`).
    PerfectTracking,
}

impl EgoController {
    /// This controller driving `vehicle` (the LQR tracker's and the bicycle model's geometry;
    /// perfect tracking has none).
    pub fn with_vehicle(&self, vehicle: &VehicleParameters) -> Self {
        match self {
            Self::TwoStage(c) => Self::TwoStage(c.with_vehicle(vehicle)),
            Self::PerfectTracking => Self::PerfectTracking,
        }
    }

    /// The next ego state at `next_us`.
    pub fn step(
        &self,
        state: &EgoState,
        traj: &Trajectory,
        next_us: i64,
    ) -> Result<EgoState, String> {
        match self {
            Self::TwoStage(c) => c.step(state, traj, next_us).map_err(|e| e.to_string()),
            Self::PerfectTracking => {
                perfect_tracking_step(state, traj, next_us).map_err(|e| e.to_string())
            }
        }
    }
}

impl SimConfig {
    /// nuPlan's closed-loop settings for `mode`.
    pub fn nuplan(mode: AgentMode) -> Self {
        Self {
            mode,
            min_horizon_s: 8.0,
            vehicle: VehicleParameters::pacifica(),
            controller: EgoController::TwoStage(TwoStageController::nuplan()),
            step_deadline: None,
        }
    }

    /// These settings with another ego vehicle.
    pub fn with_vehicle(self, vehicle: VehicleParameters) -> Self {
        Self { vehicle, ..self }
    }
}

/// A scenario with its map index, ready to simulate.
#[derive(Debug, Clone, Copy)]
pub struct Episode<'a> {
    /// The scenario.
    pub scenario: &'a Scenario,
    /// Its map index.
    pub map: &'a MapIndex,
}

struct Run<'a> {
    ep: Episode<'a>,
    iterations: usize,
    ego: EgoState,
    agents: AgentSim,
    observation: Vec<ObservedAgent>,
    history: HistoryBuffer,
    steps: Vec<SimStep>,
    failure: Option<SimFailure>,
    done: bool,
}

/// The log ego at a log index as nuPlan's DB hands it over: steering, yaw rate and yaw
/// acceleration zeroed (`get_ego_state_for_lidarpc_token_from_db`).
pub fn log_ego_state(scenario: &Scenario, log_index: usize) -> Option<EgoState> {
    scenario.ego.get(log_index).map(|e| EgoState {
        steering_angle: 0.0,
        steering_rate: 0.0,
        angular_velocity: 0.0,
        angular_acceleration: 0.0,
        ..*e
    })
}

impl<'a> Run<'a> {
    fn new(ep: Episode<'a>, cfg: &SimConfig) -> Self {
        let s = ep.scenario;
        let k0 = s.t0_index;
        let mut history = HistoryBuffer::new();
        for k in k0.saturating_sub(crate::history::HISTORY_BUFFER_SIZE - 1)..k0 {
            if let Some(e) = log_ego_state(s, k) {
                history.push(e, log_observation(s, k));
            }
        }
        let agents = AgentSim::new(cfg.mode, s, ep.map, &cfg.vehicle);
        let observation = agents.observe(s);
        let mut run = Self {
            ep,
            iterations: s.num_iterations(),
            ego: EgoState::default(),
            agents,
            observation: observation.clone(),
            history,
            steps: Vec::with_capacity(s.num_iterations()),
            failure: None,
            done: false,
        };
        match log_ego_state(s, k0) {
            Some(e) => {
                run.ego = e;
                run.history.push(e, observation);
            }
            None => run.fail(0, "scenario has no ego state at t0".into()),
        }
        if run.iterations < 2 {
            run.fail(
                0,
                format!("scenario has {} iterations; at least 2 are needed", run.iterations),
            );
        }
        run
    }

    fn fail(&mut self, iteration: usize, reason: String) {
        tracing::warn!(scenario = %self.ep.scenario.id, iteration, %reason, "scenario failed");
        self.failure = Some(SimFailure { iteration, reason });
        self.done = true;
    }

    fn active_at(&self, it: usize) -> bool {
        !self.done && it + 1 < self.iterations
    }

    fn advance(
        &mut self,
        it: usize,
        result: Result<Trajectory, PlannerError>,
        expert: Option<u8>,
        cfg: &SimConfig,
        controller: &EgoController,
    ) {
        let s = self.ep.scenario;
        let k = s.log_index(it);
        let traj = match result {
            Ok(t) => t,
            Err(e) => return self.fail(it, format!("planner error: {e}")),
        };
        if let Err(e) = validate_trajectory(&traj, self.ego.timestamp_us, cfg.min_horizon_s) {
            return self.fail(it, format!("invalid trajectory: {e}"));
        }
        let next_exists = it + 2 < self.iterations;
        let next_ego = if next_exists {
            match controller.step(&self.ego, &traj, s.timestamps_us[k + 1]) {
                Ok(e) if e.is_finite() => Some(e),
                Ok(_) => return self.fail(it, "controller produced a non-finite ego state".into()),
                Err(e) => return self.fail(it, format!("controller: {e}")),
            }
        } else {
            None
        };
        self.steps.push(SimStep {
            iteration: it,
            ego: self.ego,
            agents: std::mem::take(&mut self.observation),
            traffic_lights: s.lights_at(k),
            trajectory: Some(traj),
            expert_index: expert,
        });
        match next_ego {
            Some(e) => {
                self.agents.step(s, self.ep.map, it, &self.ego);
                self.ego = e;
                self.observation = self.agents.observe(s);
                self.history.push(e, self.observation.clone());
            }
            None => self.done = true,
        }
    }

    fn into_log(self, planner: &str, cfg: &SimConfig) -> SimLog {
        SimLog {
            format_version: SIMLOG_FORMAT_VERSION,
            scenario_id: self.ep.scenario.id.clone(),
            scenario_type: self.ep.scenario.scenario_type,
            planner: planner.to_string(),
            mode: cfg.mode,
            vehicle: cfg.vehicle,
            steps: self.steps,
            failure: self.failure,
        }
    }
}

fn panic_message(p: &(dyn std::any::Any + Send)) -> String {
    soe_scenario::panic_message(p).unwrap_or_else(|| "unknown panic payload".to_string())
}

/// Calls the planner for a batch under the step deadline (see [`SimConfig::step_deadline`]):
/// a batch over `deadline x inputs` is planned again input by input, and the inputs whose
/// own call is over the deadline fail.
fn call_planner_timed(
    planner: &mut dyn Planner,
    inputs: &[PlannerInput<'_>],
    deadline: Option<std::time::Duration>,
) -> Vec<Result<Trajectory, PlannerError>> {
    let Some(limit) = deadline else { return call_planner(planner, inputs) };
    let t0 = std::time::Instant::now();
    let out = call_planner(planner, inputs);
    let took = t0.elapsed();
    let n = u32::try_from(inputs.len()).unwrap_or(u32::MAX);
    if took <= limit.saturating_mul(n) {
        return out;
    }
    let over = |took: std::time::Duration| {
        PlannerError::new(format!(
            "planner took {:.1} ms for one step, over the step deadline of {:.1} ms",
            took.as_secs_f64() * 1e3,
            limit.as_secs_f64() * 1e3
        ))
    };
    if inputs.len() == 1 {
        return vec![Err(over(took))];
    }
    inputs
        .iter()
        .map(|inp| {
            let t0 = std::time::Instant::now();
            let r = call_planner(planner, std::slice::from_ref(inp)).pop();
            let took = t0.elapsed();
            match r {
                _ if took > limit => Err(over(took)),
                Some(r) => r,
                None => Err(PlannerError::new("planner returned no result")),
            }
        })
        .collect()
}

/// Calls the planner for a batch; a panic is retried input by input so that only the
/// scenarios whose planning panics fail.
fn call_planner(
    planner: &mut dyn Planner,
    inputs: &[PlannerInput<'_>],
) -> Vec<Result<Trajectory, PlannerError>> {
    match catch_unwind(AssertUnwindSafe(|| planner.plan(inputs))) {
        Ok(v) if v.len() == inputs.len() => v,
        Ok(v) => {
            let msg = format!("planner returned {} results for {} inputs", v.len(), inputs.len());
            inputs.iter().map(|_| Err(PlannerError::new(msg.clone()))).collect()
        }
        Err(p) if inputs.len() == 1 => {
            vec![Err(PlannerError::new(format!("planner panicked: {}", panic_message(&*p))))]
        }
        Err(_) => inputs
            .iter()
            .map(|inp| {
                match catch_unwind(AssertUnwindSafe(|| planner.plan(std::slice::from_ref(inp)))) {
                    Ok(mut v) if v.len() == 1 => v.remove(0),
                    Ok(_) => Err(PlannerError::new("planner returned a wrong number of results")),
                    Err(p) => {
                        Err(PlannerError::new(format!("planner panicked: {}", panic_message(&*p))))
                    }
                }
            })
            .collect(),
    }
}

/// Simulates every episode closed loop with one planner, in lockstep. Returns one SimLog per
/// episode, in order. Never fails as a whole: a failing scenario carries its `failure`.
pub fn simulate_batch(
    episodes: &[Episode<'_>],
    planner: &mut dyn Planner,
    cfg: &SimConfig,
) -> Vec<SimLog> {
    let controller = cfg.controller.with_vehicle(&cfg.vehicle);
    let mut runs: Vec<Run<'_>> = episodes.par_iter().map(|ep| Run::new(*ep, cfg)).collect();
    let inits: Vec<PlannerInitialization<'_>> = runs
        .iter()
        .enumerate()
        .map(|(slot, r)| PlannerInitialization {
            slot,
            scenario: r.ep.scenario,
            map: r.ep.map,
            route_roadblocks: &r.ep.scenario.route.roadblocks,
            mission_goal: r.ep.scenario.mission_goal,
            vehicle: &cfg.vehicle,
        })
        .collect();
    let init_results = match catch_unwind(AssertUnwindSafe(|| planner.initialize(&inits))) {
        Ok(v) if v.len() == inits.len() => v,
        Ok(_) => inits
            .iter()
            .map(|_| Err(PlannerError::new("initialize returned a wrong number of results")))
            .collect(),
        Err(p) => inits
            .iter()
            .map(|_| Err(PlannerError::new(format!("initialize panicked: {}", panic_message(&*p)))))
            .collect(),
    };
    drop(inits);
    for (run, res) in runs.iter_mut().zip(init_results) {
        if let Err(e) = res {
            run.fail(0, format!("planner initialisation: {e}"));
        }
    }
    let mut it = 0;
    loop {
        let active: Vec<usize> = (0..runs.len()).filter(|&i| runs[i].active_at(it)).collect();
        if active.is_empty() {
            break;
        }
        let mut results: Vec<Option<Result<Trajectory, PlannerError>>> =
            (0..runs.len()).map(|_| None).collect();
        {
            let lights: Vec<_> = active
                .iter()
                .map(|&i| runs[i].ep.scenario.lights_at(runs[i].ep.scenario.log_index(it)))
                .collect();
            let inputs: Vec<PlannerInput<'_>> = active
                .iter()
                .zip(&lights)
                .map(|(&slot, l)| {
                    let r = &runs[slot];
                    PlannerInput {
                        slot,
                        iteration: it,
                        timestamp_us: r.ego.timestamp_us,
                        history: &r.history,
                        traffic_lights: l,
                        scenario: r.ep.scenario,
                        map: r.ep.map,
                        vehicle: &cfg.vehicle,
                    }
                })
                .collect();
            for (slot, res) in
                active.iter().zip(call_planner_timed(planner, &inputs, cfg.step_deadline))
            {
                results[*slot] = Some(res);
            }
        }
        let expert = planner.expert_index(it);
        runs.par_iter_mut().zip(results.par_iter_mut()).for_each(|(run, res)| {
            if let Some(r) = res.take() {
                run.advance(it, r, expert, cfg, &controller);
            }
        });
        it += 1;
    }
    let name = planner.name();
    runs.into_iter().map(|r| r.into_log(&name, cfg)).collect()
}

/// Simulates one scenario (builds its map index).
pub fn simulate(scenario: &Scenario, planner: &mut dyn Planner, cfg: &SimConfig) -> SimLog {
    let map = MapIndex::new(&scenario.map);
    simulate_batch(&[Episode { scenario, map: &map }], planner, cfg).remove(0)
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use crate::planner::planner_fn;
    use soe_scenario::builder::curved_road_scenario;
    use soe_scenario::{Pose, TrajectoryPoint};

    const RADIUS: f64 = 30.0;

    /// Plans 8 s at 8 m/s along the road's circle (centre (0, R)) from the ego's angle on it.
    fn on_circle(inp: &PlannerInput<'_>) -> Result<Trajectory, PlannerError> {
        let ego = inp.history.current_ego().ok_or_else(|| PlannerError::new("no ego"))?;
        let phi0 = ego.pose.x.atan2(RADIUS - ego.pose.y);
        let points = (0..=80)
            .map(|k| {
                let phi = phi0 + 8.0 * k as f64 * 0.1 / RADIUS;
                TrajectoryPoint {
                    timestamp_us: inp.timestamp_us + k * 100_000,
                    pose: Pose::new(RADIUS * phi.sin(), RADIUS - RADIUS * phi.cos(), phi),
                }
            })
            .collect();
        Ok(Trajectory { points })
    }

    /// A vehicle unlike the Pacifica: twice the wheel base, 3 m longer.
    fn long_vehicle() -> VehicleParameters {
        let p = VehicleParameters::pacifica();
        let front_length = p.front_length + 3.0;
        VehicleParameters {
            front_length,
            length: front_length + p.rear_length,
            wheel_base: 2.0 * p.wheel_base,
            ..p
        }
    }

    #[test]
    fn the_configured_vehicle_is_driven_seen_and_recorded() {
        let s = curved_road_scenario(RADIUS, 8.0, 40.0);
        let cfg = SimConfig::nuplan(AgentMode::NonReactive);
        let base = simulate(&s, &mut planner_fn("circle", on_circle), &cfg);
        let long = long_vehicle();
        let mut seen = Vec::new();
        let mut planner = planner_fn("circle", |inp: &PlannerInput<'_>| {
            seen.push(*inp.vehicle);
            on_circle(inp)
        });
        let other = simulate(&s, &mut planner, &cfg.clone().with_vehicle(long));
        assert_eq!(base.format_version, SIMLOG_FORMAT_VERSION);
        assert_eq!(base.vehicle, VehicleParameters::pacifica());
        assert_eq!(other.vehicle, long);
        assert!(!seen.is_empty() && seen.iter().all(|v| *v == long));
        assert_eq!((base.failure.as_ref(), other.failure.as_ref()), (None, None));
        // The bicycle turns with the configured wheel base: the same curve needs about twice
        // the steering angle (the controller in `cfg` was built for the Pacifica).
        let (a, b) = (base.steps.last().unwrap(), other.steps.last().unwrap());
        let ratio = b.ego.steering_angle / a.ego.steering_angle;
        assert!((1.8..2.2).contains(&ratio), "steering ratio {ratio}");
    }
}
