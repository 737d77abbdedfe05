//! The SoE policy as a planner: at planner call `t` only expert `sigma(t)` runs, for the whole
//! lockstep batch, so latency equals one model's; k experts cost k models of memory.

use crate::{ComposeError, Schedule};
use soe_scenario::Trajectory;
use soe_sim::{Planner, PlannerError, PlannerInitialization, PlannerInput};

/// Experts alternated in time by a [`Schedule`].
pub struct SoePlanner {
    name: String,
    experts: Vec<Box<dyn Planner>>,
    schedule: Schedule,
}

impl std::fmt::Debug for SoePlanner {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let names: Vec<String> = self.experts.iter().map(|e| e.name()).collect();
        f.debug_struct("SoePlanner")
            .field("name", &self.name)
            .field("experts", &names)
            .field("schedule", &self.schedule)
            .finish()
    }
}

impl SoePlanner {
    /// Composes `experts` (index = position) under `schedule`, named `name`. Fails when the
    /// schedule cannot drive that many experts; at most 256 experts (the SimLog stores a u8).
    pub fn new(
        name: impl Into<String>,
        experts: Vec<Box<dyn Planner>>,
        schedule: Schedule,
    ) -> Result<Self, ComposeError> {
        schedule.validate(experts.len())?;
        if experts.len() > 256 {
            return Err(ComposeError::Schedule(format!(
                "{} experts; at most 256 fit the SimLog's expert index",
                experts.len()
            )));
        }
        Ok(Self { name: name.into(), experts, schedule })
    }

    /// The schedule.
    pub fn schedule(&self) -> &Schedule {
        &self.schedule
    }

    /// The experts' names, in index order.
    pub fn expert_names(&self) -> Vec<String> {
        self.experts.iter().map(|e| e.name()).collect()
    }

    fn expert_of(&self, iteration: usize) -> usize {
        self.schedule.expert_at(iteration, self.experts.len())
    }
}

impl Planner for SoePlanner {
    fn name(&self) -> String {
        self.name.clone()
    }

    /// Every expert initialises every scenario (each may be called at any step); a scenario
    /// fails when any expert fails it, with that expert's reason.
    fn initialize(&mut self, inits: &[PlannerInitialization<'_>]) -> Vec<Result<(), PlannerError>> {
        let mut out: Vec<Result<(), PlannerError>> = vec![Ok(()); inits.len()];
        for (k, e) in self.experts.iter_mut().enumerate() {
            let name = e.name();
            let res = e.initialize(inits);
            for (slot, r) in out.iter_mut().zip(res) {
                if let (Ok(()), Err(err)) = (&*slot, r) {
                    *slot = Err(PlannerError::new(format!("expert {k} ({name}): {err}")));
                }
            }
        }
        out
    }

    fn plan(&mut self, inputs: &[PlannerInput<'_>]) -> Vec<Result<Trajectory, PlannerError>> {
        let Some(first) = inputs.first() else {
            return Vec::new();
        };
        // The batch runner calls with one iteration per call; guard against misuse rather than
        // silently planning some scenarios with the wrong expert.
        if inputs.iter().any(|i| i.iteration != first.iteration) {
            return inputs
                .iter()
                .map(|_| Err(PlannerError::new("SoePlanner: inputs of different iterations")))
                .collect();
        }
        let k = self.expert_of(first.iteration);
        match self.experts.get_mut(k) {
            Some(e) => e.plan(inputs),
            None => inputs
                .iter()
                .map(|_| Err(PlannerError::new(format!("SoePlanner: no expert {k}"))))
                .collect(),
        }
    }

    fn expert_index(&self, iteration: usize) -> Option<u8> {
        u8::try_from(self.expert_of(iteration)).ok()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use soe_scenario::{AgentMode, builder};
    use soe_sim::{SimConfig, simulate};

    /// Counts its calls; delegates to log replay so the simulation runs.
    struct Counting {
        inner: soe_planners::LogReplayPlanner,
        calls: std::sync::Arc<std::sync::Mutex<Vec<usize>>>,
        fail_init: bool,
    }

    impl Planner for Counting {
        fn name(&self) -> String {
            "counting".into()
        }
        fn initialize(
            &mut self,
            inits: &[PlannerInitialization<'_>],
        ) -> Vec<Result<(), PlannerError>> {
            if self.fail_init {
                return inits.iter().map(|_| Err(PlannerError::new("no map"))).collect();
            }
            self.inner.initialize(inits)
        }
        fn plan(&mut self, inputs: &[PlannerInput<'_>]) -> Vec<Result<Trajectory, PlannerError>> {
            self.calls.lock().unwrap().push(inputs[0].iteration);
            self.inner.plan(inputs)
        }
    }

    fn counting(
        fail_init: bool,
    ) -> (Box<dyn Planner>, std::sync::Arc<std::sync::Mutex<Vec<usize>>>) {
        let calls = std::sync::Arc::new(std::sync::Mutex::new(Vec::new()));
        let p = Counting { inner: soe_planners::LogReplayPlanner, calls: calls.clone(), fail_init };
        (Box::new(p), calls)
    }

    #[test]
    fn only_the_scheduled_expert_runs_and_the_log_says_which() {
        let (a, calls_a) = counting(false);
        let (b, calls_b) = counting(false);
        let mut soe = SoePlanner::new("soe", vec![a, b], Schedule::period(3)).unwrap();
        let s = builder::straight_road_scenario();
        let log = simulate(&s, &mut soe, &SimConfig::nuplan(AgentMode::NonReactive));
        assert!(log.failure.is_none());
        let (ca, cb) = (calls_a.lock().unwrap().clone(), calls_b.lock().unwrap().clone());
        assert!(!ca.is_empty() && !cb.is_empty());
        assert!(ca.iter().all(|t| t % 3 < 2), "{ca:?}");
        assert!(cb.iter().all(|t| t % 3 == 2), "{cb:?}");
        // One call per planning iteration in total: latency equals one expert's.
        assert_eq!(
            ca.len() + cb.len(),
            log.steps.iter().filter(|s| s.trajectory.is_some()).count()
        );
        for st in log.steps.iter().filter(|s| s.trajectory.is_some()) {
            let want = if st.iteration % 3 < 2 { 0 } else { 1 };
            assert_eq!(st.expert_index, Some(want), "iteration {}", st.iteration);
        }
    }

    #[test]
    fn an_expert_failing_initialisation_fails_the_scenario_with_its_name() {
        let (a, _) = counting(false);
        let (b, _) = counting(true);
        let mut soe = SoePlanner::new("soe", vec![a, b], Schedule::period(2)).unwrap();
        let s = builder::straight_road_scenario();
        let log = simulate(&s, &mut soe, &SimConfig::nuplan(AgentMode::NonReactive));
        let f = log.failure.expect("must fail");
        assert!(f.reason.contains("expert 1") && f.reason.contains("no map"), "{}", f.reason);
    }

    #[test]
    fn a_schedule_that_does_not_fit_is_refused() {
        let (a, _) = counting(false);
        assert!(SoePlanner::new("soe", vec![a], Schedule::period(2)).is_err());
    }
}
