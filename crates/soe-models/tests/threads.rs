//! Training with 1 and with 2 compute threads (scoped rayon pools: Flex's ops and its gemm run
//! on the current rayon pool) at the default model sizes, so that Flex's parallel paths are
//! taken. Same seed and thread count giving equal checkpoint bytes is in `training.rs`.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use burn::module::{Module, ModuleVisitor, Param};
use burn::prelude::*;
use soe_features::SampleConfig;
use soe_models::data::LogData;
use soe_models::train::epoch_dir;
use soe_models::{PlannerKind, TrainConfig, train};
use soe_scenario::builder;
use std::path::{Path, PathBuf};

#[derive(Default)]
struct Values(Vec<f32>);

impl ModuleVisitor for Values {
    fn visit_float<const D: usize>(&mut self, param: &Param<Tensor<D>>) {
        self.0.extend(param.val().into_data().try_into_vec::<f32>().unwrap());
    }
}

fn params(cfg: &TrainConfig, file: &Path) -> Vec<f32> {
    let d = soe_models::cpu_device();
    let mut v = Values::default();
    match cfg.planner {
        PlannerKind::Raster => cfg.raster_cnn.init(&d).load_file(file).visit(&mut v),
        PlannerKind::Plantf => cfg.plantf.init(&d).load_file(file).visit(&mut v),
    }
    v.0
}

fn run(cfg: &TrainConfig, threads: usize, data: &(LogData, LogData)) -> PathBuf {
    let dir = std::env::temp_dir().join(format!(
        "soe-threads-{}-{}-{threads}",
        std::process::id(),
        cfg.planner.name()
    ));
    let _ = std::fs::remove_dir_all(&dir);
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| train(cfg, &data.0, &data.1, &dir, |_| {})).unwrap();
    dir
}

#[test]
fn one_and_two_threads_train_the_same_model() {
    for planner in [PlannerKind::Raster, PlannerKind::Plantf] {
        // Default sizes, 2 epochs of at least 2 batches of 16 (4+ AdamW steps).
        let cfg = TrainConfig {
            epochs: 2,
            batch_size: 16,
            sample: SampleConfig { stride: 10, ..SampleConfig::default() },
            ..TrainConfig::default_for(planner, 5)
        };
        let set = builder::example_set();
        let data = (
            LogData::new(set[..3].to_vec(), &cfg.sample),
            LogData::new(set[3..4].to_vec(), &cfg.sample),
        );
        assert!(data.0.len() > 16, "{} samples", data.0.len());
        let (a, b) = (run(&cfg, 1, &data), run(&cfg, 2, &data));
        let file = |d: &Path| epoch_dir(d, 2).join("model.bpk");
        let (pa, pb) = (params(&cfg, &file(&a)), params(&cfg, &file(&b)));
        assert_eq!(pa.len(), pb.len());
        let max_diff = pa.iter().zip(&pb).map(|(x, y)| (x - y).abs()).fold(0.0f32, f32::max);
        let same_bytes = std::fs::read(file(&a)).unwrap() == std::fs::read(file(&b)).unwrap();
        eprintln!(
            "{planner:?}: 1 vs 2 threads: bit-exact checkpoint {same_bytes}, max |param diff| {max_diff:e}"
        );
        assert!(same_bytes, "{planner:?}: 1 and 2 threads differ (max |diff| {max_diff:e})");
        for d in [a, b] {
            let _ = std::fs::remove_dir_all(d);
        }
    }
}
