//! Closed-loop data aggregation (`--with dagger`, off by default): each selected expert is
//! driven closed loop (non-reactive) on the training split, the states it reaches are labelled
//! by a teacher (the profile's `dagger.teacher`: the logged expert's recovery from there onto
//! its path, which can be asked anywhere near the log, or the PDM-Closed-like planner, which
//! can be asked anywhere), added to the log's samples, and the expert is fine-tuned on the
//! union; each round drives the previous round's last epoch. The resulting runs go through
//! the same selection and composition as the plain ones, as planner `<name>-dagger`.
//!
//! Everything lands under the plain run's folder, `seed-S/dagger-KEY/round-R/` (KEY: the
//! profile's `dagger` settings but the round count, the start checkpoint's bytes and, for a
//! PDM teacher, its labelling version): the visited states (`visited.json`, written
//! atomically before training) and the round's epochs, so an interrupted run resumes where it
//! stopped.

use crate::cache::Checkpoint;
use crate::error::{Context, Result};
use crate::stages::{Ctx, TrainedRun, in_parallel};
use serde::{Deserialize, Serialize};
use soe_eval::{EvalConfig, ScenarioSet};
use soe_features::sample::{arc_lengths, paced_recovery_target};
use soe_models::data::{LogData, VisitedState};
use soe_models::{DaggerConfig, DaggerTeacher, PlannerKind, TrainConfig};
use soe_scenario::geometry::angle_diff;
use soe_scenario::shapes::ConvexShape;
use soe_scenario::{AgentMode, MapIndex, Scenario, SimLog, SimStep};
use soe_sim::controller::TwoStageController;
use soe_sim::{HISTORY_BUFFER_SIZE, HistoryBuffer, Planner, PlannerInitialization, PlannerInput};
use soe_synth::Split;
use std::path::{Path, PathBuf};

/// Format of `visited.json`.
const VISITED_VERSION: u32 = 1;

#[derive(Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct VisitedFile {
    version: u32,
    /// `model_key` of the checkpoint that was driven.
    driven: String,
    states: Vec<VisitedState>,
}

/// Version of the PDM teacher's labelling (which states, which planner settings, how the plan
/// is executed and rounded); raise it when any of these changes, so that stored labels are
/// not reused. 2: colliding states left out.
const TEACHER_LABELS_VERSION: u32 = 2;

/// How far either way of the simulated time the nearest logged pose is searched (log steps).
const SEARCH: usize = 40;

/// The states of `log` (every `d.every`-th iteration) close enough to the expert's path to be
/// labelled by it: the nearest logged pose within [`SEARCH`] steps that has a full future of
/// `future` steps, at most `d.max_offset` away and `d.max_heading` turned, and not beside the
/// ego (more than 1.5 m along the path: the ego is past the part of the log that has a
/// future, or behind its start). With `d.overshoot_m`, a state that far ahead of the expert at
/// the same time is labelled in that time's scene by the expert's path on its clock
/// (`paced_recovery_target`) instead.
pub(crate) fn visited_states(
    scenario: &Scenario,
    log: &SimLog,
    d: &DaggerConfig,
    history: usize,
    future: usize,
) -> Vec<VisitedState> {
    let n = scenario.ego.len();
    let (lo, Some(hi)) = (history.min(scenario.t0_index), n.checked_sub(future + 1)) else {
        return Vec::new();
    };
    let mut out = Vec::new();
    // How far along its path the expert has driven at each log index, when pacing is on.
    let arc = (d.overshoot_m > 0.0).then(|| arc_lengths(scenario));
    for step in log.steps.iter().filter(|s| s.iteration % d.every.max(1) == 0) {
        let t = scenario.t0_index + step.iteration;
        let (a, b) = (t.saturating_sub(SEARCH).max(lo), (t + SEARCH).min(hi));
        if a > b {
            continue;
        }
        let p = step.ego.pose.point();
        let Some(k) = (a..=b).min_by(|&i, &j| {
            let di = (scenario.ego[i].pose.point() - p).length();
            let dj = (scenario.ego[j].pose.point() - p).length();
            di.total_cmp(&dj)
        }) else {
            continue;
        };
        let logged = scenario.ego[k].pose;
        let local = soe_features::EgoFrame::new(logged).point(p);
        let turned = angle_diff(step.ego.pose.heading, logged.heading).abs();
        if local.length() > d.max_offset || turned > d.max_heading || local.x.abs() > 1.5 {
            continue;
        }
        let paced = match &arc {
            Some(arc) if k > t && arc[k] - arc[t] > d.overshoot_m => {
                paced_recovery_target(scenario, arc, k, t, &step.ego, future, d.recovery_steps).ok()
            }
            _ => None,
        };
        // A paced state is shown the scene of the simulated time, as a teacher's plan.
        let (log_index, target) = match paced {
            Some(plan) => (t, Some(plan)),
            None => (k, None),
        };
        out.push(VisitedState {
            scenario_id: scenario.id.clone(),
            log_index,
            ego: step.ego,
            target,
        });
    }
    out
}

/// Every `every`-th state of `log` (while the scene has a log index) labelled by `teacher`
/// asked there: its plan as the simulator's controller drives it for `future` steps from the
/// state, in the state's frame, rounded to 1 cm and 1 mrad (what `visited.json` keeps). Left
/// out: a state whose ego box overlaps an agent's (PDM ignores the agents it already overlaps,
/// so its plan from inside a collision drives on through them), and one the teacher fails at
/// or whose plan cannot be tracked, and one `skip` says another teacher labels (the teacher
/// is not asked there).
pub(crate) fn teacher_states(
    teacher: &mut dyn Planner,
    scenario: &Scenario,
    map: &MapIndex,
    log: &SimLog,
    every: usize,
    future: usize,
    skip: &dyn Fn(&SimStep) -> bool,
) -> Vec<VisitedState> {
    let init = PlannerInitialization {
        slot: 0,
        scenario,
        map,
        route_roadblocks: &scenario.route.roadblocks,
        mission_goal: scenario.mission_goal,
        vehicle: &log.vehicle,
    };
    if let Some(Err(e)) = teacher.initialize(&[init]).first() {
        tracing::warn!("dagger: the teacher cannot start on {}: {e}; no labels", scenario.id);
        return Vec::new();
    }
    let at: Vec<usize> = (0..log.steps.len())
        .filter(|&i| {
            let it = log.steps[i].iteration;
            it % every.max(1) == 0
                && scenario.t0_index + it < scenario.ego.len()
                && !skip(&log.steps[i])
                && !in_collision(&log.vehicle, &log.steps[i])
        })
        .collect();
    let histories: Vec<HistoryBuffer> = at
        .iter()
        .map(|&i| {
            let mut h = HistoryBuffer::new();
            for st in &log.steps[(i + 1).saturating_sub(HISTORY_BUFFER_SIZE)..=i] {
                h.push(st.ego, st.agents.clone());
            }
            h
        })
        .collect();
    let inputs: Vec<PlannerInput<'_>> = at
        .iter()
        .zip(&histories)
        .map(|(&i, history)| PlannerInput {
            slot: 0,
            iteration: log.steps[i].iteration,
            timestamp_us: log.steps[i].ego.timestamp_us,
            history,
            traffic_lights: &log.steps[i].traffic_lights,
            scenario,
            map,
            vehicle: &log.vehicle,
        })
        .collect();
    let controller = TwoStageController::nuplan().with_vehicle(&log.vehicle);
    let plans = teacher.plan(&inputs);
    at.iter()
        .zip(plans)
        .filter_map(|(&i, plan)| {
            let ego = log.steps[i].ego;
            let reference = controller.tracker.prepare(&plan.ok()?).ok()?;
            let frame = soe_features::EgoFrame::new(ego.pose);
            let mut e = ego;
            let mut target = Vec::with_capacity(3 * future);
            for k in 1..=future {
                e = controller
                    .step_with_reference(&e, &reference, ego.timestamp_us + 100_000 * k as i64)
                    .ok()?;
                let p = frame.pose(e.pose);
                let round = |v: f64, per: f64| ((v * per).round() / per) as f32;
                target.extend([round(p.x, 100.0), round(p.y, 100.0), round(p.heading, 1000.0)]);
            }
            target.iter().all(|v| v.is_finite()).then(|| VisitedState {
                scenario_id: scenario.id.clone(),
                log_index: scenario.t0_index + log.steps[i].iteration,
                ego,
                target: Some(target),
            })
        })
        .collect()
}

/// Whether the ego's box at `step` overlaps an agent's.
fn in_collision(vehicle: &soe_scenario::VehicleParameters, step: &SimStep) -> bool {
    let Some(ego) = ConvexShape::hull(&vehicle.footprint(step.ego.pose)) else { return false };
    step.agents.iter().any(|a| soe_planners::pdm::overlaps_ego(&ego, a))
}

/// The states of one drive in time order: those of `from_log`, and those `ask_pdm` labels
/// when told to skip the steps `from_log` has (a state's time stamp is its iteration's), so
/// that PDM plans only where the log's recovery has no answer.
fn log_or_pdm(
    from_log: Vec<VisitedState>,
    ask_pdm: impl FnOnce(&dyn Fn(&SimStep) -> bool) -> Vec<VisitedState>,
) -> Vec<VisitedState> {
    let labelled: std::collections::HashSet<i64> =
        from_log.iter().map(|v| v.ego.timestamp_us).collect();
    let from_pdm = ask_pdm(&|st| labelled.contains(&st.ego.timestamp_us));
    let mut all: Vec<VisitedState> = from_log.into_iter().chain(from_pdm).collect();
    all.sort_by_key(|v| v.ego.timestamp_us);
    all
}

/// The PDM-Closed-like planner as a teacher: the centreline only, since with its +-1 m
/// paths it keeps a state that is 1.5 m off the lane 1 m off it (the unit test below), and
/// the labels would teach driving off-centre.
fn pdm_teacher() -> soe_planners::PdmClosedPlanner {
    let mut pdm = soe_planners::PdmClosedPlanner::default();
    pdm.config.lateral_offsets = vec![0.0];
    pdm
}

/// Drives `ck` closed loop on `set` and keeps the labelled states of every scenario.
fn drive(
    ck: &Checkpoint,
    set: &ScenarioSet,
    batch: usize,
    d: &DaggerConfig,
    cfg: &TrainConfig,
) -> Result<Vec<VisitedState>> {
    let mut planner = soe_models::planner::LearnedPlanner::load(&ck.dir, ck.name.clone())
        .with_context(|| format!("loading {}", ck.dir.display()))?;
    let eval = EvalConfig { batch, ..EvalConfig::nuplan(AgentMode::NonReactive) };
    let mut states = Vec::new();
    let mut pdm = pdm_teacher();
    let (history, future) = (cfg.sample.history, cfg.sample.future_steps);
    soe_eval::evaluate_batches(&mut planner, set, &eval, |b| -> Result<()> {
        for ((s, map), log) in b.scenarios.iter().zip(b.maps).zip(b.logs) {
            let mut ask_pdm = |skip: &dyn Fn(&SimStep) -> bool| {
                teacher_states(&mut pdm, s, map, log, d.every, future, skip)
            };
            states.extend(match d.teacher {
                DaggerTeacher::Log => visited_states(s, log, d, history, future),
                DaggerTeacher::Pdm => ask_pdm(&|_| false),
                DaggerTeacher::LogOrPdm => {
                    log_or_pdm(visited_states(s, log, d, history, future), ask_pdm)
                }
            });
        }
        Ok(())
    })?;
    Ok(states)
}

/// The visited states of one round, driven by `ck`: read from `dir/visited.json`, or got from
/// `drive` and written.
fn visited_of_round(
    dir: &Path,
    ck: &Checkpoint,
    drive: impl FnOnce() -> Result<Vec<VisitedState>>,
) -> Result<Vec<VisitedState>> {
    let p = dir.join("visited.json");
    if p.is_file() {
        let text = std::fs::read_to_string(&p).with_context(|| format!("{}", p.display()))?;
        let f: VisitedFile = serde_json::from_str(&text)
            .with_context(|| format!("{}: not a visited-states file", p.display()))?;
        if f.version == VISITED_VERSION && f.driven == ck.model_key {
            return Ok(f.states);
        }
    }
    let states = drive()?;
    std::fs::create_dir_all(dir).with_context(|| format!("{}", dir.display()))?;
    let file = VisitedFile { version: VISITED_VERSION, driven: ck.model_key.clone(), states };
    soe_scenario::io::write_atomic(&p, serde_json::to_string(&file)?.as_bytes())
        .with_context(|| format!("{}: cannot write", p.display()))?;
    Ok(file.states)
}

/// A round's fine-tuning settings: the run's, with the round's epochs and peak rate.
fn round_config(base: &TrainConfig, d: &DaggerConfig) -> TrainConfig {
    let mut c = base.clone();
    c.epochs = d.epochs;
    c.optim.lr = d.lr;
    c
}

/// `seed-S/dagger-KEY`: keyed by the settings and the checkpoint it starts from, but not by
/// the number of rounds, so that asking for more rounds resumes after the ones done.
fn dagger_dir(run: &Path, d: &DaggerConfig, start: &Checkpoint) -> Result<PathBuf> {
    let keyed = DaggerConfig { rounds: 0, ..d.clone() };
    // The states come from driving the checkpoint: the evaluation code's version is part of
    // the key as it is of every stored evaluation's.
    let mut text = format!(
        "{}\n{}\neval v{}",
        serde_json::to_string(&keyed)?,
        start.model_key,
        crate::cache::EVAL_VERSION
    );
    // A teacher's labels are stored, not recomputed: its code's version is part of the key.
    if !d.teacher.is_log() || d.overshoot_m > 0.0 {
        text.push_str(&format!("\nteacher labels v{TEACHER_LABELS_VERSION}"));
    }
    Ok(run.join(format!("dagger-{}", &crate::cache::key_of(text.as_bytes())[..12])))
}

/// The name under which `kind`'s fine-tuned runs are reported.
pub(crate) fn planner_name(kind: PlannerKind) -> String {
    format!("{}-dagger", kind.name())
}

/// Aggregates and fine-tunes each selected checkpoint (`(seed, checkpoint)`); returns the
/// runs, their epochs numbered on across rounds, named `<planner_name>-s<seed>e<epoch>`.
pub(crate) fn dagger_stage(
    ctx: &Ctx<'_>,
    kind: PlannerKind,
    selected: &[(u64, Checkpoint)],
) -> Result<Vec<TrainedRun>> {
    let d = &ctx.train.dagger;
    let name = planner_name(kind);
    let base: Vec<TrainConfig> = selected.iter().map(|(s, _)| ctx.train.config(kind, *s)).collect();
    let dirs: Vec<PathBuf> = selected
        .iter()
        .zip(&base)
        .map(|((_, ck), cfg)| dagger_dir(&crate::settings::run_dir(&ctx.root, cfg)?, d, ck))
        .collect::<Result<_>>()?;
    // The training split is read once: driven as a set, and copied into each run's samples.
    let train = soe_eval::load_scenarios(&ctx.data.join(Split::Train.name()))?;
    let set = ScenarioSet::from_scenarios(train.clone());
    let rc: Vec<TrainConfig> = base.iter().map(|c| round_config(c, d)).collect();
    let sample = &base[0].sample;
    let val =
        LogData::new(soe_eval::load_scenarios(&ctx.data.join(Split::TrainVal.name()))?, sample);
    let mut starts: Vec<Checkpoint> = selected.iter().map(|(_, c)| c.clone()).collect();
    let mut visited: Vec<Vec<VisitedState>> = vec![Vec::new(); selected.len()];
    let mut epochs: Vec<Vec<(Checkpoint, soe_models::EpochReport)>> =
        vec![Vec::new(); selected.len()];
    let all: Vec<usize> = (0..selected.len()).collect();
    for round in 1..=d.rounds {
        let round_dir = |i: usize| dirs[i].join(format!("round-{round}"));
        let b = ctx.observer.stage(&format!("dagger {name} round {round}: drive"), None, "runs");
        let driven = in_parallel(ctx.jobs, &all, |i| {
            visited_of_round(&round_dir(i), &starts[i], || {
                drive(&starts[i], &set, ctx.cfg.batch, d, &base[i])
            })
        })?;
        b.finish();
        for (i, states) in driven {
            visited[i].extend(states?);
        }
        let total: usize = rc.iter().map(|c| c.epochs).sum();
        let b = ctx.observer.stage(
            &format!("dagger {name} round {round}: fine-tune"),
            Some(total as u64),
            "epochs",
        );
        let trained = in_parallel(ctx.jobs, &all, |i| -> Result<()> {
            let mut data = LogData::new(train.clone(), sample);
            data.add_visited(&visited[i], d.recovery_steps)
                .with_context(|| format!("{}", round_dir(i).display()))?;
            b.inc(soe_models::train::last_epoch(&round_dir(i)).unwrap_or(0) as u64);
            soe_models::train_from(&rc[i], Some(&starts[i].dir), &data, &val, &round_dir(i), |r| {
                b.inc(1);
                b.message(&format!(
                    "  {name} seed {} round {round} epoch {}: loss {:.3} val ADE {:.2} m, {} visited states",
                    selected[i].0,
                    r.epoch,
                    r.train_loss,
                    r.val_ade,
                    visited[i].len()
                ));
            })
            .with_context(|| format!("fine-tuning in {}", round_dir(i).display()))?;
            Ok(())
        })?;
        b.finish();
        for (_, r) in trained {
            r?;
        }
        for (i, (seed, _)) in selected.iter().enumerate() {
            for e in 1..=rc[i].epochs {
                let dir = soe_models::train::epoch_dir(&round_dir(i), e);
                let mut report = soe_models::train::read_meta(&dir)?.report;
                report.epoch = epochs[i].len() + 1;
                let ck = Checkpoint::open(&dir, format!("{name}-s{seed}e{}", report.epoch))?;
                if e == rc[i].epochs {
                    starts[i] = ck.clone();
                }
                epochs[i].push((ck, report));
            }
        }
    }
    Ok(selected
        .iter()
        .zip(epochs)
        .map(|((seed, _), epochs)| TrainedRun { seed: *seed, epochs })
        .collect())
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use soe_planners::PdmClosedPlanner;
    use soe_scenario::{
        AgentType, ObservedAgent, Point, Pose, SIMLOG_FORMAT_VERSION, SimStep, VehicleParameters,
        builder,
    };

    /// A SimLog whose ego is the log's, moved `lateral(i)` metres to the left at iteration i.
    fn drifting_log(s: &Scenario, lateral: impl Fn(usize) -> f64) -> SimLog {
        let steps = (0..s.num_iterations())
            .map(|i| {
                let mut ego = s.ego[s.t0_index + i];
                let g = ego.pose.transform_point(Point::new(0.0, lateral(i)));
                ego.pose = Pose::new(g.x, g.y, ego.pose.heading);
                SimStep {
                    iteration: i,
                    ego,
                    agents: Vec::new(),
                    traffic_lights: Vec::new(),
                    trajectory: None,
                    expert_index: None,
                }
            })
            .collect();
        SimLog {
            format_version: SIMLOG_FORMAT_VERSION,
            scenario_id: s.id.clone(),
            scenario_type: s.scenario_type,
            planner: "drift".into(),
            mode: AgentMode::NonReactive,
            vehicle: VehicleParameters::pacifica(),
            steps,
            failure: None,
        }
    }

    #[test]
    fn states_ahead_of_the_experts_clock_are_paced_in_their_own_scene() {
        let s = builder::straight_road_scenario();
        // The ego runs 1 s (8 m) ahead of the expert, on its path.
        let mut log = drifting_log(&s, |_| 0.0);
        for st in &mut log.steps {
            st.ego = s.ego[(s.t0_index + st.iteration + 10).min(s.ego.len() - 1)];
        }
        let plain = DaggerConfig { every: 5, ..DaggerConfig::default() };
        let paced = DaggerConfig { overshoot_m: 4.0, ..plain.clone() };
        let (a, b) =
            (visited_states(&s, &log, &plain, 20, 80), visited_states(&s, &log, &paced, 20, 80));
        assert!(!a.is_empty());
        assert_eq!(a.len(), b.len());
        for (a, b) in a.iter().zip(&b) {
            let t = s.t0_index + log.steps.iter().find(|st| st.ego == a.ego).unwrap().iteration;
            if t + 10 + 80 >= s.ego.len() {
                continue; // the nearest pose with a full future is the last one, not t + 10
            }
            // Without pacing: the nearest pose's scene and future; with it, the simulated
            // time's scene and a plan that, at the expert's constant 8 m/s, keeps its 8 m lead
            // (the lead shrinks to 0 over 2 s, so it covers 8 m less in 8 s than the pose's).
            assert_eq!((a.log_index, a.target.is_none()), (t + 10, true));
            assert_eq!(b.log_index, t);
            let target = b.target.as_ref().unwrap();
            let end = f64::from(target[3 * 79]);
            assert!((end - (64.0 - 8.0)).abs() < 0.05, "at {t}: {end}");
        }
        // On the expert's clock, nothing changes.
        let behind = drifting_log(&s, |_| 0.0);
        assert_eq!(
            visited_states(&s, &behind, &paced, 20, 80),
            visited_states(&s, &behind, &plain, 20, 80)
        );
        // The setting is part of the folder's key only when on.
        let ck = Checkpoint { dir: "x".into(), name: "x".into(), model_key: "m".into() };
        let base = dagger_dir(Path::new("r"), &plain, &ck).unwrap();
        assert_ne!(base, dagger_dir(Path::new("r"), &paced, &ck).unwrap());
    }

    #[test]
    fn visited_states_are_labelled_by_the_nearest_logged_pose_with_a_future() {
        let s = builder::straight_road_scenario();
        let d = DaggerConfig { every: 5, max_offset: 3.0, ..DaggerConfig::default() };
        // 0.05 m further left every iteration: 3 m (the limit) after 60 iterations.
        let log = drifting_log(&s, |i| 0.05 * i as f64);
        let got = visited_states(&s, &log, &d, 20, 80);
        assert!(!got.is_empty());
        for v in &got {
            let it = log.steps.iter().find(|st| st.ego == v.ego).unwrap().iteration;
            assert_eq!(it % 5, 0);
            // On the straight road the nearest logged pose is the same time's.
            assert_eq!(v.log_index, s.t0_index + it, "iteration {it}");
            assert!(v.log_index + 80 < s.ego.len());
            assert!(0.05 * it as f64 <= 3.0 + 1e-9, "iteration {it} is 3 m or more off");
        }
        // Every labelable iteration within the offset is kept.
        let want = (0..s.num_iterations())
            .filter(|i| i % 5 == 0 && 0.05 * *i as f64 <= 3.0 && s.t0_index + i + 80 < s.ego.len())
            .count();
        assert_eq!(got.len(), want);
        // Far off the road: nothing to learn from the log.
        assert!(visited_states(&s, &drifting_log(&s, |_| 6.0), &d, 20, 80).is_empty());
    }

    #[test]
    fn the_pdm_teacher_labels_every_state_with_a_plan_from_it_back_to_the_lane() {
        let s = builder::straight_road_scenario();
        let map = MapIndex::new(&s.map);
        // 1.5 m left of the log all along, past where the log's recovery has a future.
        let log = drifting_log(&s, |_| 1.5);
        let got = teacher_states(&mut pdm_teacher(), &s, &map, &log, 5, 80, &|_| false);
        let want = (0..s.num_iterations()).filter(|i| i % 5 == 0).count();
        assert_eq!(got.len(), want, "every 5th state, to the end of the log");
        assert!(got.iter().any(|v| v.log_index + 80 >= s.ego.len()));
        for v in &got {
            let it = v.log_index - s.t0_index;
            assert_eq!(log.steps[it].ego, v.ego, "iteration {it}");
            let t = v.target.as_ref().unwrap();
            assert_eq!(t.len(), 240);
            // The plan starts at the state (one step of travel) and is back near the lane's
            // centre (1.5 m to the right), parallel to it, by 8 s.
            assert!(
                t[0] > 0.0 && t[0] < (0.1 * v.ego.vx + 0.3) as f32 && t[1].abs() < 0.2,
                "{:?}",
                &t[..3]
            );
            let (y, h) = (t[3 * 79 + 1], t[3 * 79 + 2]);
            assert!((-1.8..=-1.2).contains(&y) && h.abs() < 0.05, "iteration {it}: y {y} h {h}");
        }
        // A state inside an agent's box is not labelled: PDM would drive on through it.
        let mut hit = log.clone();
        for st in &mut hit.steps[10..=20] {
            let centre = hit.vehicle.center_pose(st.ego.pose);
            st.agents.push(ObservedAgent {
                track_id: 7,
                agent_type: AgentType::Vehicle,
                pose: centre,
                length: 4.0,
                width: 2.0,
                vx: 0.0,
                vy: 0.0,
            });
        }
        let kept = teacher_states(&mut pdm_teacher(), &s, &map, &hit, 5, 80, &|_| false);
        let its: Vec<usize> = kept.iter().map(|v| v.log_index - s.t0_index).collect();
        assert_eq!(kept.len(), want - 3, "{its:?}");
        assert!(its.iter().all(|i| !(10..=20).contains(i)), "{its:?}");
        // Mixed: the log's recovery where it has one, PDM's plan past the log's full future.
        let near = drifting_log(&s, |i| 0.05 * i as f64);
        let d = DaggerConfig { every: 5, max_offset: 3.0, ..DaggerConfig::default() };
        let from_log = visited_states(&s, &near, &d, 20, 80);
        let mixed = log_or_pdm(from_log.clone(), |skip| {
            teacher_states(&mut pdm_teacher(), &s, &map, &near, 5, 80, skip)
        });
        assert_eq!(mixed.len(), want);
        assert_eq!(mixed.iter().filter(|v| v.target.is_none()).count(), from_log.len());
        assert!(mixed.windows(2).all(|w| w[0].ego.timestamp_us < w[1].ego.timestamp_us));
        // With PDM's +-1 m paths the same state is kept 1 m off the lane's centre.
        let off =
            teacher_states(&mut PdmClosedPlanner::default(), &s, &map, &log, 5, 80, &|_| false);
        let y = off[0].target.as_ref().unwrap()[3 * 79 + 1];
        assert!((-0.7..=-0.3).contains(&y), "with the offset paths: y {y}");
        // The labels round-trip through visited.json's format.
        let text = serde_json::to_string(&got).unwrap();
        let back: Vec<VisitedState> = serde_json::from_str(&text).unwrap();
        let targets = |v: &[VisitedState]| -> Vec<(usize, Vec<f32>)> {
            v.iter().map(|v| (v.log_index, v.target.clone().unwrap_or_default())).collect()
        };
        assert!(targets(&back) == targets(&got), "the targets change through JSON");
    }
}
