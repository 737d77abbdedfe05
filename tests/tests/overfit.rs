//! The overfit check: each learned planner, trained on one scenario until its open-loop error
//! is small, drives that scenario closed loop about as well as log replay. It proves the chain
//! features -> target frame -> model -> trajectory -> tracker: a sign or frame error anywhere
//! in it would leave the open-loop error small and the closed-loop drive off the road.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use soe_eval::{EvalConfig, ScenarioSet, evaluate};
use soe_features::{RasterConfig, SampleConfig, VectorConfig};
use soe_models::data::LogData;
use soe_models::kinematic::Decoder;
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
fn overfit_config(planner: PlannerKind, decoder: Decoder) -> TrainConfig {
    let raster = RasterConfig {
        size_px: 48,
        m_per_px: 1.0,
        history_frames: 0,
        ahead_m: 12.0,
        agent_speed_mps: 0.0,
    };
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
            decoder: if planner == PlannerKind::Raster { decoder } else { Decoder::Poses },
        },
        raster,
        vector: VectorConfig { max_agents: 4, max_polylines: 8, ..VectorConfig::default() },
        plantf: PlanTfConfig {
            dim: 32,
            layers: 1,
            heads: 2,
            modes: 2,
            state_dropout: 0.0,
            decoder: if planner == PlannerKind::Plantf { decoder } else { Decoder::Poses },
            ..PlanTfConfig::default()
        },
        ..TrainConfig::default_for(planner, 3)
    };
    c.optim.lr = 3e-3;
    // PlanTf fits slower: 220 epochs with the pose head (150 gave 0.669 m ADE after the fixes of
    // docs/models.md 4g); the kinematic one needs 500 (220 gave 0.339 m and drifted off the
    // bend: its first second's yaw rates are the last thing the fit gets right).
    if planner == PlannerKind::Plantf {
        c.epochs = if decoder.is_poses() { 220 } else { 500 };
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
            // The plan's heading change over its first 0.5 s and 1 s against the log's.
            let turn = |k: usize| {
                let planned = st.trajectory.as_ref().and_then(|t| t.points.get(k));
                let logged = s.ego.get(s.log_index(st.iteration) + k);
                match (planned, logged) {
                    (Some(p), Some(l)) => format!(
                        "{:+.3}/{:+.3}",
                        soe_scenario::angle_diff(p.pose.heading, st.ego.pose.heading),
                        soe_scenario::angle_diff(l.pose.heading, e.pose.heading)
                    ),
                    _ => "-".into(),
                }
            };
            eprintln!(
                "it {} d {:.2} m  v {:.2} (log {:.2})  dh {:.3}  plan/log turn 0.5 s {} 1 s {}",
                st.iteration,
                st.ego.pose.point().distance(e.pose.point()),
                st.ego.vx,
                e.vx,
                soe_scenario::angle_diff(st.ego.pose.heading, e.pose.heading),
                turn(5),
                turn(10)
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
    // Each planner with the kinematic decoder of the pipeline's profiles, and RasterCnn also
    // with nuPlan's pose head (the paper profile's; PlanTf's pose head drove this bend at
    // 0.997 when it was the default, docs/models.md section 1, and is left out for time).
    let cases = [
        (PlannerKind::Raster, Decoder::Poses),
        (PlannerKind::Raster, Decoder::Kinematic { step_s: 0.5 }),
        (PlannerKind::Plantf, Decoder::Kinematic { step_s: 0.1 }),
    ];
    for (planner, decoder) in cases {
        let cfg = overfit_config(planner, decoder);
        let name = format!("{} {decoder:?}", planner.name());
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
            "{name}: open-loop ADE {:.3} m, CL-NR {score:.3}, log replay {reference:.3}",
            last.val_ade
        );
        if last.val_ade >= 0.5 || score < reference - 0.05 {
            failures.push(format!(
                "{name}: ADE {:.3} m, CL-NR {score:.3} against log replay {reference:.3}",
                last.val_ade
            ));
        }
    }
    assert!(failures.is_empty(), "{}", failures.join("; "));
}
