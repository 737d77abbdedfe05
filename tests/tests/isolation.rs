//! Planner isolation: a planner that panics, returns NaN, returns a plan shorter than the
//! horizon or is too slow at one step fails only that scenario, with the reason in its SimLog;
//! the batch completes, the failed scenarios score 0 with `sim_failed`, and the summary counts
//! them.
#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic on broken fixtures

use soe_e2e::indexed;
use soe_planners::LogReplayPlanner;
use soe_scenario::{AgentMode, Scenario, SimLog, Trajectory, builder};
use soe_sim::{
    Episode, Planner, PlannerError, PlannerInitialization, PlannerInput, SimConfig, simulate_batch,
};
use std::time::Duration;

fn run(scenarios: &[Scenario], planner: &mut dyn Planner, cfg: &SimConfig) -> Vec<SimLog> {
    let maps = indexed(scenarios);
    let eps: Vec<Episode<'_>> =
        scenarios.iter().zip(&maps).map(|(scenario, map)| Episode { scenario, map }).collect();
    simulate_batch(&eps, planner, cfg)
}

/// Log replay, except: slot 1 panics at iteration 3, slot 2 returns a NaN pose at 4, slot 3
/// a 1 s plan at 5, slot 4 sleeps `slow` at 6. Slots 0 and 5 are healthy.
struct Faulty {
    inner: LogReplayPlanner,
    slow: Duration,
}

impl Planner for Faulty {
    fn name(&self) -> String {
        "faulty".into()
    }
    fn initialize(&mut self, inits: &[PlannerInitialization<'_>]) -> Vec<Result<(), PlannerError>> {
        self.inner.initialize(inits)
    }
    fn plan(&mut self, inputs: &[PlannerInput<'_>]) -> Vec<Result<Trajectory, PlannerError>> {
        if inputs.iter().any(|i| i.slot == 1 && i.iteration == 3) {
            panic!("kaboom in slot 1");
        }
        if inputs.iter().any(|i| i.slot == 4 && i.iteration == 6) {
            std::thread::sleep(self.slow);
        }
        let mut out = self.inner.plan(inputs);
        for (inp, res) in inputs.iter().zip(out.iter_mut()) {
            let Ok(t) = res else { continue };
            match (inp.slot, inp.iteration) {
                (2, 4) => t.points[7].pose.y = f64::NAN,
                (3, 5) => t.points.truncate(11),
                _ => {}
            }
        }
        out
    }
}

fn scenarios() -> Vec<Scenario> {
    let base = builder::example_set();
    (0..6).map(|i| base[i % base.len()].clone()).collect()
}

#[test]
fn each_misbehaviour_fails_only_its_scenario_and_is_scored_and_counted() {
    let scenarios = scenarios();
    let cfg = SimConfig {
        step_deadline: Some(Duration::from_millis(100)),
        ..SimConfig::nuplan(AgentMode::NonReactive)
    };
    // 1 s at one step: over 6 x 100 ms for the batch, and over 100 ms alone.
    let mut p = Faulty { inner: LogReplayPlanner, slow: Duration::from_millis(1000) };
    let logs = run(&scenarios, &mut p, &cfg);
    assert_eq!(logs.len(), 6);
    let fail = |i: usize| logs[i].failure.clone().map(|f| (f.iteration, f.reason));
    assert_eq!(fail(0), None);
    assert_eq!(fail(5), None);
    let (it, why) = fail(1).unwrap();
    assert_eq!(it, 3);
    assert!(why.contains("panicked") && why.contains("kaboom in slot 1"), "{why}");
    let (it, why) = fail(2).unwrap();
    assert_eq!(it, 4);
    assert!(why.contains("invalid trajectory") && why.contains("finite"), "{why}");
    let (it, why) = fail(3).unwrap();
    assert_eq!(it, 5);
    assert!(why.contains("at least 8 s"), "{why}");
    let (it, why) = fail(4).unwrap();
    assert_eq!(it, 6);
    assert!(why.contains("over the step deadline of 100.0 ms"), "{why}");
    // Failed scenarios keep the steps before the failure.
    for (i, it) in [(1, 3), (2, 4), (3, 5), (4, 6)] {
        assert_eq!(logs[i].steps.len(), it, "slot {i}");
    }
    // The healthy ones are what they are alone, without a deadline.
    let alone =
        run(&scenarios[..1], &mut LogReplayPlanner, &SimConfig::nuplan(AgentMode::NonReactive));
    assert_eq!(alone[0].steps, logs[0].steps);

    // Metrics: a failed scenario scores 0 with the reason; the summary counts the failures.
    let maps = indexed(&scenarios);
    let scores: Vec<_> = logs
        .iter()
        .zip(&scenarios)
        .zip(&maps)
        .map(|((l, s), m)| soe_metrics::score_scenario(l, s, m))
        .collect();
    for (i, sc) in scores.iter().enumerate() {
        let failed = (1..=4).contains(&i);
        assert_eq!(sc.flags.sim_failed, failed, "slot {i}");
        if failed {
            assert_eq!(sc.score, 0.0, "slot {i}");
            let why = sc.flags.sim_failure_reason.as_deref().unwrap();
            assert!(
                why.starts_with(&format!(
                    "iteration {}",
                    logs[i].failure.as_ref().unwrap().iteration
                )),
                "{why}"
            );
        } else {
            assert!(sc.score > 0.0, "slot {i}: {}", sc.score);
        }
    }
    let summary = soe_metrics::summarize(&scores);
    assert_eq!(summary.overall.count, 6);
    assert_eq!(summary.overall.sim_failed, 4);
}

#[test]
fn no_deadline_by_default_so_results_do_not_depend_on_speed() {
    assert_eq!(SimConfig::nuplan(AgentMode::Reactive).step_deadline, None);
    let scenarios = scenarios();
    let cfg = SimConfig::nuplan(AgentMode::NonReactive);
    let mut p = Faulty { inner: LogReplayPlanner, slow: Duration::from_millis(150) };
    let logs = run(&scenarios, &mut p, &cfg);
    // The slow slot is not failed without a deadline; the others fail as before.
    assert_eq!(logs[4].failure, None);
    assert!(logs[1].failure.is_some() && logs[2].failure.is_some() && logs[3].failure.is_some());
}

#[test]
fn a_slow_batch_within_its_budget_fails_nobody() {
    // 150 ms at one step, deadline 100 ms per scenario: the batch of 6 has 600 ms, so no
    // scenario is planned again or failed.
    let scenarios = scenarios();
    let cfg = SimConfig {
        step_deadline: Some(Duration::from_millis(100)),
        ..SimConfig::nuplan(AgentMode::NonReactive)
    };
    let mut p = Faulty { inner: LogReplayPlanner, slow: Duration::from_millis(150) };
    let logs = run(&scenarios, &mut p, &cfg);
    assert_eq!(logs[4].failure, None);
}
