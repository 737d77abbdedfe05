//! Closed-loop behaviour of the simulator with the rule-based planners.
#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic on broken fixtures

use rayon::ThreadPoolBuilder;
use soe_e2e::indexed;
use soe_planners::{IdmPlanner, LogReplayPlanner, PdmClosedPlanner};
use soe_scenario::{AgentMode, Scenario, SimLog, Trajectory, builder, io};
use soe_sim::{
    EgoController, Episode, Planner, PlannerError, PlannerInitialization, PlannerInput, SimConfig,
    simulate_batch,
};

fn run(scenarios: &[Scenario], planner: &mut dyn Planner, cfg: &SimConfig) -> Vec<SimLog> {
    let maps = indexed(scenarios);
    let eps: Vec<Episode<'_>> =
        scenarios.iter().zip(&maps).map(|(scenario, map)| Episode { scenario, map }).collect();
    simulate_batch(&eps, planner, cfg)
}

#[test]
fn log_replay_with_perfect_tracking_reproduces_the_expert_log() {
    let scenarios = builder::example_set();
    for mode in [AgentMode::NonReactive, AgentMode::Reactive] {
        let cfg =
            SimConfig { controller: EgoController::PerfectTracking, ..SimConfig::nuplan(mode) };
        let logs = run(&scenarios, &mut LogReplayPlanner, &cfg);
        for (s, log) in scenarios.iter().zip(&logs) {
            assert!(log.failure.is_none(), "{}: {:?}", s.id, log.failure);
            // nuPlan's history has N - 1 samples.
            assert_eq!(log.steps.len(), s.num_iterations() - 1);
            for st in &log.steps {
                let e = s.ego[s.log_index(st.iteration)].pose;
                let d = st.ego.pose.point().distance(e.point());
                assert!(d < 1e-6, "{} iteration {}: {d} m from the log", s.id, st.iteration);
                assert!(soe_scenario::angle_diff(st.ego.pose.heading, e.heading).abs() < 1e-9);
            }
        }
    }
}

#[test]
fn log_replay_with_the_lqr_tracker_stays_near_the_log() {
    // The two-stage controller lags the plan: on these logs the worst case is the red-light
    // stop and restart (about 1 m while braking and pulling away); 1.5 m is the bound we hold
    // it to. This is why nuPlan's log replay does not score 100 either.
    let scenarios = builder::example_set();
    let logs = run(&scenarios, &mut LogReplayPlanner, &SimConfig::nuplan(AgentMode::NonReactive));
    for (s, log) in scenarios.iter().zip(&logs) {
        assert!(log.failure.is_none());
        let worst = log
            .steps
            .iter()
            .map(|st| st.ego.pose.point().distance(s.ego[s.log_index(st.iteration)].pose.point()))
            .fold(0.0, f64::max);
        assert!(worst < 1.5, "{}: {worst} m from the log", s.id);
    }
}

/// A planner that misbehaves on chosen slots and replays the log elsewhere.
struct Misbehaving {
    inner: LogReplayPlanner,
}

impl Planner for Misbehaving {
    fn name(&self) -> String {
        "misbehaving".into()
    }
    fn initialize(&mut self, inits: &[PlannerInitialization<'_>]) -> Vec<Result<(), PlannerError>> {
        self.inner.initialize(inits)
    }
    fn plan(&mut self, inputs: &[PlannerInput<'_>]) -> Vec<Result<Trajectory, PlannerError>> {
        if inputs.iter().any(|i| i.slot == 2 && i.iteration == 5) {
            panic!("boom at slot 2");
        }
        let mut out = self.inner.plan(inputs);
        for (inp, res) in inputs.iter().zip(out.iter_mut()) {
            match (inp.slot, inp.iteration) {
                (1, 3) => *res = Err(PlannerError::new("model refused")),
                (3, 7) => {
                    if let Ok(t) = res {
                        t.points[4].pose.x = f64::NAN;
                    }
                }
                (4, 2) => {
                    if let Ok(t) = res {
                        t.points.truncate(10);
                    }
                }
                _ => {}
            }
        }
        out
    }
}

#[test]
fn a_failing_planner_fails_only_its_scenarios() {
    let base = builder::example_set();
    let scenarios: Vec<Scenario> = (0..6).map(|i| base[i % base.len()].clone()).collect();
    let cfg = SimConfig::nuplan(AgentMode::NonReactive);
    let logs = run(&scenarios, &mut Misbehaving { inner: LogReplayPlanner }, &cfg);
    let fail = |i: usize| logs[i].failure.as_ref().map(|f| (f.iteration, f.reason.clone()));
    assert_eq!(fail(0), None);
    assert_eq!(fail(5), None);
    let (it, why) = fail(1).unwrap();
    assert_eq!(it, 3);
    assert!(why.contains("model refused"), "{why}");
    let (it, why) = fail(2).unwrap();
    assert_eq!(it, 5);
    assert!(why.contains("panicked") && why.contains("boom"), "{why}");
    let (it, why) = fail(3).unwrap();
    assert_eq!(it, 7);
    assert!(why.contains("non-finite") || why.contains("NaN") || why.contains("finite"), "{why}");
    let (it, why) = fail(4).unwrap();
    assert_eq!(it, 2);
    assert!(why.contains("at least 8 s"), "{why}");
    // The healthy scenarios are what they would be alone.
    let alone = run(&scenarios[..1], &mut LogReplayPlanner, &cfg);
    assert_eq!(alone[0].steps, logs[0].steps);
    // The failed ones keep the steps simulated before the failure.
    assert_eq!(logs[1].steps.len(), 3);
}

fn simlog_bytes(logs: &[SimLog]) -> Vec<String> {
    logs.iter().map(|l| io::to_ron_string(l).unwrap()).collect()
}

#[test]
fn results_do_not_depend_on_the_thread_count() {
    let mut scenarios = builder::example_set();
    scenarios.push(builder::busy_road_scenario(30));
    for mode in [AgentMode::NonReactive, AgentMode::Reactive] {
        let cfg = SimConfig::nuplan(mode);
        let mut outputs = Vec::new();
        for threads in [1, 2, 3] {
            let pool = ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
            let (idm, pdm) = pool.install(|| {
                (
                    run(&scenarios, &mut IdmPlanner::default(), &cfg),
                    run(&scenarios, &mut PdmClosedPlanner::default(), &cfg),
                )
            });
            outputs.push((simlog_bytes(&idm), simlog_bytes(&pdm)));
        }
        assert!(
            outputs.windows(2).all(|w| w[0] == w[1]),
            "{mode:?}: results differ across thread counts"
        );
    }
}

#[test]
fn batch_results_equal_single_scenario_results() {
    let scenarios = builder::example_set();
    let cfg = SimConfig::nuplan(AgentMode::Reactive);
    let batch = run(&scenarios, &mut PdmClosedPlanner::default(), &cfg);
    for (i, s) in scenarios.iter().enumerate() {
        let one = run(std::slice::from_ref(s), &mut PdmClosedPlanner::default(), &cfg);
        assert_eq!(one[0], batch[i], "{} differs in a batch", s.id);
    }
}

#[test]
fn idm_planner_follows_and_stops() {
    let scenarios = builder::example_set();
    let logs =
        run(&scenarios, &mut IdmPlanner::default(), &SimConfig::nuplan(AgentMode::NonReactive));
    for log in &logs {
        assert!(log.failure.is_none(), "{}: {:?}", log.scenario_id, log.failure);
    }
    // Red light for 6 s: the front bumper stays behind the line at 60 m while it is red, and
    // the ego slows to a crawl (IDM approaches a stop line asymptotically: about 0.8 m/s left
    // after 6 s here).
    let red = logs.iter().find(|l| l.scenario_id.starts_with("red_light")).unwrap();
    for st in &red.steps[..60] {
        let front = st.ego.pose.x + 4.049;
        assert!(front <= 60.0 + 1e-6, "front bumper at {front} m, past the stop line at 60 m");
    }
    let slowest = red.steps[..60].iter().map(|st| st.ego.vx).fold(f64::INFINITY, f64::min);
    assert!(slowest < 1.0, "never slowed below {slowest} m/s at the red light");
    // And moving again at the end.
    assert!(red.steps.last().unwrap().ego.vx > 1.0);
}

#[test]
fn rule_based_planners_keep_a_curved_lane() {
    // Regression: plans that started at the ego (not on the path) hid the lateral error from
    // the LQR tracker, and on an 80 m curve the ego settled ~1 m outside its 3.5 m lane.
    let s = builder::curved_road_scenario(80.0, 9.0, 25.0);
    let map = soe_scenario::MapIndex::new(&s.map);
    for mode in [AgentMode::NonReactive, AgentMode::Reactive] {
        let cfg = SimConfig::nuplan(mode);
        for (name, log) in [
            ("idm", run(std::slice::from_ref(&s), &mut IdmPlanner::default(), &cfg).remove(0)),
            (
                "pdm",
                run(std::slice::from_ref(&s), &mut PdmClosedPlanner::default(), &cfg).remove(0),
            ),
        ] {
            let sc = soe_metrics::score_scenario(&log, &s, &map);
            assert_eq!(sc.drivable_area_compliance, 1.0, "{name} {mode:?} left the road");
            assert_eq!(sc.no_ego_at_fault_collisions, 1.0, "{name} {mode:?} collided");
            assert!(
                sc.ego_progress_along_expert_route > 0.9,
                "{name} {mode:?}: progress {}",
                sc.ego_progress_along_expert_route
            );
        }
    }
}
