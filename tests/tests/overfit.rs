//! The overfit check: each learned planner, trained on one scenario until its open-loop error
//! is small, drives that scenario closed loop about as well as log replay. It proves the chain
//! features -> target frame -> model -> trajectory -> tracker: a sign or frame error anywhere
//! in it would leave the open-loop error small and the closed-loop drive off the road.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use soe_eval::{EvalConfig, ScenarioSet, evaluate};
use soe_features::{RasterConfig, SampleConfig, VectorConfig};
use soe_models::data::LogData;
use soe_models::planner::LearnedPlanner;
use soe_models::train::epoch_dir;
use soe_models::{PlanTfConfig, PlannerKind, RasterCnnConfig, TrainConfig, train};
use soe_planners::LogReplayPlanner;
use soe_scenario::{AgentMode, builder};
use soe_sim::Planner;

/// Small models, every log index, the state perturbation with the Hermite recovery target: the
/// point is to fit one log, and to know how to get back onto it from the small offsets the
/// tracker's lag creates (without perturbation the fit never sees an offset and keeps the
/// first one it gets; with PlanTF's re-centred target, whose headings stay parallel to the
/// lane, the LQR never steers back: docs/models.md, Why the experts fail).
fn overfit_config(planner: PlannerKind) -> TrainConfig {
    let raster = RasterConfig { size_px: 48, m_per_px: 1.0, history_frames: 0, ahead_m: 12.0 };
    let mut c = TrainConfig {
        planner,
        seed: 3,
        epochs: 80,
        batch_size: 16,
        sample: SampleConfig {
            stride: 1,
            recovery_steps: 15,
            perturb_bounds: [0.5, 0.5, 0.1, 0.5, 0.25],
            ..SampleConfig::default()
        },
        raster_cnn: RasterCnnConfig {
            in_channels: raster.channels(),
            widths: [8, 16, 16, 32],
            head_hidden: 64,
            future_steps: 16,
            pool_side: 2,
            ego_dropout: 0.0,
        },
        raster,
        vector: VectorConfig { max_agents: 4, max_polylines: 8, ..VectorConfig::default() },
        plantf: PlanTfConfig {
            dim: 32,
            layers: 1,
            heads: 2,
            modes: 2,
            state_dropout: 0.0,
            ..PlanTfConfig::default()
        },
        ..TrainConfig::default_for(planner, 3)
    };
    c.optim.lr = 3e-3;
    if planner == PlannerKind::Plantf {
        c.epochs = 220;
    }
    c.optim.warmup_steps = 10;
    c
}

/// CL-NR of `planner` on the one scenario of `set`; `SOE_OVERFIT_DEBUG=1` prints the
/// multipliers and the ego's distance from the log every second.
fn closed_loop(set: &ScenarioSet, planner: &mut dyn Planner) -> f64 {
    let cfg = EvalConfig { keep_logs: true, ..EvalConfig::nuplan(AgentMode::NonReactive) };
    let eval = evaluate(planner, set, &cfg).unwrap();
    let (log, sc) = (&eval.logs[0], &eval.scores[0]);
    assert!(log.failure.is_none(), "{:?}", log.failure);
    if std::env::var("SOE_OVERFIT_DEBUG").is_ok() {
        let s = &set.resident().unwrap().0[0];
        eprintln!("{} {:?}", planner.name(), sc.flags);
        eprintln!(
            "coll {} driv {} dir {} mprog {} prog {} ttc {} speed {} comf {}",
            sc.no_ego_at_fault_collisions,
            sc.drivable_area_compliance,
            sc.driving_direction_compliance,
            sc.ego_is_making_progress,
            sc.ego_progress_along_expert_route,
            sc.time_to_collision_within_bound,
            sc.speed_limit_compliance,
            sc.ego_is_comfortable
        );
        for st in log.steps.iter().step_by(10) {
            let e = s.ego[s.log_index(st.iteration)];
            eprintln!(
                "it {} d {:.2} m  v {:.2} (log {:.2})  dh {:.3}",
                st.iteration,
                st.ego.pose.point().distance(e.pose.point()),
                st.ego.vx,
                e.vx,
                soe_scenario::angle_diff(st.ego.pose.heading, e.pose.heading)
            );
        }
    }
    sc.score
}

#[test]
fn each_learned_planner_overfits_a_bend_and_drives_it_like_log_replay() {
    // 30 m of straight, then a left bend of radius 80 m at 12 m/s (1.8 m/s^2 lateral), behind a
    // lead 30 m ahead, in a 3.5 m lane: 0.6 m of margin on either side of the ego.
    let s = builder::bend_scenario(30.0, 80.0, 12.0, 30.0);
    let set = ScenarioSet::from_scenarios(vec![s.clone()]);
    let reference = closed_loop(&set, &mut LogReplayPlanner);
    let mut failures = Vec::new();
    for planner in [PlannerKind::Raster, PlannerKind::Plantf] {
        let cfg = overfit_config(planner);
        let data = LogData::new(vec![s.clone()], &cfg.sample);
        let run = std::env::temp_dir().join(format!(
            "soe-overfit-{}-{}",
            planner.name(),
            std::process::id()
        ));
        let _ = std::fs::remove_dir_all(&run);
        let reports = train(&cfg, &data, &data, &run, |_| {}).unwrap();
        let last = reports.last().unwrap();
        let mut learned = LearnedPlanner::load(&epoch_dir(&run, cfg.epochs), "overfit").unwrap();
        let score = closed_loop(&set, &mut learned);
        let _ = std::fs::remove_dir_all(&run);
        eprintln!(
            "{}: open-loop ADE {:.3} m, CL-NR {score:.3}, log replay {reference:.3}",
            planner.name(),
            last.val_ade
        );
        if last.val_ade >= 0.5 || score < reference - 0.05 {
            failures.push(format!(
                "{}: ADE {:.3} m, CL-NR {score:.3} against log replay {reference:.3}",
                planner.name(),
                last.val_ade
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("; "));
}
