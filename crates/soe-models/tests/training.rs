//! Training runs end to end on tiny data: checkpoints per epoch, bitwise determinism for a
//! seed, exact resume, closed-loop use, and clear errors for broken checkpoints.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use soe_features::{RasterConfig, SampleConfig, VectorConfig};
use soe_models::data::LogData;
use soe_models::planner::LearnedPlanner;
use soe_models::train::{epoch_dir, last_epoch};
use soe_models::{ModelError, PlanTfConfig, PlannerKind, RasterCnnConfig, TrainConfig, train};
use soe_scenario::{AgentMode, builder};
use soe_sim::{SimConfig, simulate};
use std::path::PathBuf;

fn tiny(planner: PlannerKind, seed: u64) -> TrainConfig {
    let raster = RasterConfig {
        size_px: 32,
        m_per_px: 2.0,
        history_frames: 0,
        ahead_m: 0.0,
        agent_speed_mps: 0.0,
    };
    TrainConfig {
        planner,
        seed,
        epochs: 2,
        batch_size: 8,
        sample: SampleConfig { stride: 10, ..SampleConfig::default() },
        raster_cnn: RasterCnnConfig {
            in_channels: raster.channels(),
            widths: [4, 8, 8, 8],
            head_hidden: 16,
            future_steps: 16,
            pool_side: 1,
            ego_dropout: 0.0,
            decoder: Default::default(),
        },
        raster,
        vector: VectorConfig { max_agents: 4, max_polylines: 6, ..VectorConfig::default() },
        plantf: PlanTfConfig { dim: 16, layers: 1, heads: 2, modes: 2, ..PlanTfConfig::default() },
        ..TrainConfig::default_for(planner, seed)
    }
}

fn dir(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("soe-train-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn data(cfg: &TrainConfig) -> (LogData, LogData) {
    let set = builder::example_set();
    (LogData::new(set[..3].to_vec(), &cfg.sample), LogData::new(set[3..].to_vec(), &cfg.sample))
}

/// A digest of the checkpoint files (so that a failure does not print megabytes). The
/// optimiser file is left out: burn-optim 0.22.1 writes its per-parameter states in the order of
/// a `HashMap`, so its bytes vary from process to process even when its content is equal; the
/// resume check below shows that content is equal (a resumed run reproduces the model bytes).
fn bytes(run: &std::path::Path, epoch: usize) -> Vec<(String, usize, u64)> {
    ["model.bpk", "sched.bpk"]
        .iter()
        .map(|f| {
            let b = std::fs::read(epoch_dir(run, epoch).join(f)).unwrap();
            let h = soe_scenario::hash::fnv1a(&b);
            (f.to_string(), b.len(), h)
        })
        .collect()
}

/// Burn's RNG is process-global: trainings in one process must not overlap.
static SERIAL: std::sync::Mutex<()> = std::sync::Mutex::new(());

#[test]
fn same_seed_same_bytes_resume_is_exact_and_the_planner_drives() {
    let _guard = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    for planner in [PlannerKind::Raster, PlannerKind::Plantf] {
        let cfg = tiny(planner, 11);
        let (tr, va) = data(&cfg);
        let a = dir(&format!("{}-a", planner.name()));
        let reports = train(&cfg, &tr, &va, &a, |_| {}).unwrap();
        assert_eq!(reports.len(), 2);
        assert!(reports.iter().all(|r| r.train_loss.is_finite()
            && r.val_ade.is_finite()
            && (0.0..=1.0).contains(&r.val_ols)
            && r.num_params > 0));
        assert_eq!(last_epoch(&a), Some(2));
        // Same seed, same bytes.
        let b = dir(&format!("{}-b", planner.name()));
        train(&cfg, &tr, &va, &b, |_| {}).unwrap();
        assert_eq!(bytes(&a, 2), bytes(&b, 2), "{planner:?}: same seed gave different checkpoints");
        // Resume: emulate an interruption after epoch 1 by deleting epoch 2 of a full run; the
        // rerun trains only epoch 2 and must reproduce it exactly.
        let c2 = dir(&format!("{}-c2", planner.name()));
        train(&cfg, &tr, &va, &c2, |_| {}).unwrap();
        std::fs::remove_dir_all(epoch_dir(&c2, 2)).unwrap();
        let resumed = train(&cfg, &tr, &va, &c2, |_| {}).unwrap();
        assert_eq!(resumed.len(), 1, "only epoch 2 is retrained");
        assert_eq!(bytes(&a, 2), bytes(&c2, 2), "{planner:?}: resumed run differs");
        // Another seed gives another model.
        let d = dir(&format!("{}-d", planner.name()));
        train(&tiny(planner, 12), &tr, &va, &d, |_| {}).unwrap();
        assert_ne!(bytes(&a, 1), bytes(&d, 1));
        // Closed loop.
        let mut p = LearnedPlanner::load(&epoch_dir(&a, 2), planner.name()).unwrap();
        let s = builder::straight_road_scenario();
        let log = simulate(&s, &mut p, &SimConfig::nuplan(AgentMode::NonReactive));
        assert!(log.failure.is_none(), "{planner:?}: {:?}", log.failure);
        assert_eq!(log.steps.len(), s.num_iterations() - 1);
        if std::env::var("SOE_KEEP").is_ok() {
            return;
        }
        for x in [a, b, c2, d] {
            let _ = std::fs::remove_dir_all(x);
        }
    }
}

#[test]
fn broken_checkpoints_are_errors_that_name_the_file() {
    let _guard = SERIAL.lock().unwrap_or_else(|e| e.into_inner());
    let cfg = tiny(PlannerKind::Raster, 1);
    let (tr, va) = data(&cfg);
    let run = dir("broken");
    train(&TrainConfig { epochs: 1, ..cfg.clone() }, &tr, &va, &run, |_| {}).unwrap();
    let ep = epoch_dir(&run, 1);
    // Truncated model file.
    let model = ep.join("model.bpk");
    let full = std::fs::read(&model).unwrap();
    std::fs::write(&model, &full[..full.len() / 2]).unwrap();
    let err = LearnedPlanner::load(&ep, "x").unwrap_err();
    assert!(
        matches!(err, ModelError::CheckpointCorrupt { .. })
            && err.to_string().contains("model.bpk"),
        "{err}"
    );
    // A model of another size.
    std::fs::write(&model, &full).unwrap();
    let meta_path = ep.join("meta.json");
    let meta = std::fs::read_to_string(&meta_path).unwrap();
    std::fs::write(&meta_path, meta.replace("\"head_hidden\": 16", "\"head_hidden\": 32")).unwrap();
    let err = LearnedPlanner::load(&ep, "x").unwrap_err();
    assert!(
        matches!(err, ModelError::CheckpointMismatch { .. })
            && err.to_string().contains("model.bpk"),
        "{err}"
    );
    // Missing metadata.
    std::fs::remove_file(&meta_path).unwrap();
    let err = LearnedPlanner::load(&ep, "x").unwrap_err();
    assert!(err.to_string().contains("meta.json"), "{err}");
    let _ = std::fs::remove_dir_all(run);
}
