//! `RasterCnn::infer` (the trunk on plain buffers) against `forward` (Burn's modules): same
//! poses up to rounding on random and real rasters, odd sizes, after a checkpoint round trip,
//! and bit-identical outputs in 1- and 2-thread pools.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use burn::module::Module;
use burn::prelude::*;
use burn::tensor::Distribution;
use soe_features::scene::LogObservations;
use soe_features::{RasterConfig, build_raster};
use soe_models::RasterCnnConfig;
use soe_models::batch::raster_batch;
use soe_models::kinematic::Decoder;
use soe_scenario::{MapIndex, builder};

/// Max |a - b| relative to max |b|.
fn rel_diff(a: Tensor<3>, b: Tensor<3>) -> f32 {
    let scale = b.clone().abs().max().into_scalar::<f32>().max(1e-12);
    (a - b).abs().max().into_scalar::<f32>() / scale
}

fn random(b: usize, c: usize, s: usize, dev: &Device) -> (Tensor<4>, Tensor<2>) {
    (
        Tensor::random([b, c, s, s], Distribution::Uniform(0.0, 1.0), dev),
        Tensor::random([b, 2], Distribution::Normal(0.0, 3.0), dev),
    )
}

#[test]
fn infer_matches_forward_on_random_inputs() {
    let dev = soe_models::cpu_device();
    dev.seed(21);
    // Default sizes at the bench's 96 px, then a narrow model at odd sizes (padding edges,
    // stride 2 on odd widths).
    let cases = [
        (RasterCnnConfig::default(), 96usize, 3usize),
        (RasterCnnConfig { in_channels: 5, widths: [8, 12, 16, 24], ..Default::default() }, 37, 2),
        (RasterCnnConfig { in_channels: 3, widths: [4, 8, 8, 8], ..Default::default() }, 9, 1),
        // Spatial pooling: 64 px ends at 4 x 4 (2 x 2 cells of 2 x 2), 37 px at 3 x 3 (2 x 2
        // overlapping cells, as PyTorch's adaptive pool), 9 px at 1 x 1 (every cell the same).
        (RasterCnnConfig { pool_side: 2, ..Default::default() }, 64, 2),
        (
            RasterCnnConfig {
                in_channels: 5,
                widths: [8, 12, 16, 24],
                pool_side: 2,
                ..Default::default()
            },
            37,
            2,
        ),
        (
            RasterCnnConfig {
                in_channels: 3,
                widths: [4, 8, 8, 8],
                pool_side: 3,
                ..Default::default()
            },
            9,
            1,
        ),
        (RasterCnnConfig { pool_side: 4, ..Default::default() }, 64, 1),
        // The kinematic decoder after the same head.
        (
            RasterCnnConfig {
                pool_side: 2,
                decoder: Decoder::Kinematic { step_s: 0.5 },
                ..Default::default()
            },
            64,
            2,
        ),
    ];
    for (cfg, s, b) in cases {
        let model = cfg.init(&dev);
        let (x, e) = random(b, cfg.in_channels, s, &dev);
        let d = rel_diff(model.infer(x.clone(), e.clone()), model.forward(x, e));
        eprintln!("{cfg:?} {s}px b={b}: rel diff {d:e}");
        assert!(d < 1e-4, "{s}px: rel diff {d:e}");
    }
}

#[test]
fn infer_matches_forward_on_rasters_and_after_checkpoint() {
    let dev = soe_models::cpu_device();
    dev.seed(5);
    let s = builder::straight_road_scenario();
    let map = MapIndex::new(&s.map);
    let obs = LogObservations::new(&s);
    let rcfg = RasterConfig::default();
    let rasters: Vec<_> = [20usize, 30, 40]
        .iter()
        .map(|&k| build_raster(&obs.scene(&s, &map, k, 20), &rcfg).unwrap())
        .collect();
    let items: Vec<_> = rasters.iter().map(|r| (r, [8.0f32, 0.3])).collect();
    let (x, e) = raster_batch(&items, &dev);
    let cfg = RasterCnnConfig { in_channels: rcfg.channels(), ..Default::default() };
    let model = cfg.init(&dev);
    let before = model.infer(x.clone(), e.clone());
    let d = rel_diff(before.clone(), model.forward(x.clone(), e.clone()));
    assert!(d < 1e-4, "rasters: rel diff {d:e}");

    let file = std::env::temp_dir().join(format!("soe-raster-infer-{}.bpk", std::process::id()));
    model.save_file(&file).unwrap();
    let loaded = cfg.init(&dev).load_file(&file);
    let after = loaded.infer(x.clone(), e.clone());
    let same: Vec<f32> = after.clone().into_data().try_into_vec().unwrap();
    assert_eq!(same, before.into_data().try_into_vec::<f32>().unwrap(), "reloaded model differs");
    let d = rel_diff(after, loaded.forward(x, e));
    assert!(d < 1e-4, "reloaded: rel diff {d:e}");
    // Burnpack loads lazily from the file: remove it only after use.
    let _ = std::fs::remove_file(&file);
}

#[test]
fn infer_is_bit_identical_with_one_and_two_threads() {
    let dev = soe_models::cpu_device();
    dev.seed(8);
    let cfg = RasterCnnConfig::default();
    let model = cfg.init(&dev);
    let (x, e) = random(9, cfg.in_channels, 96, &dev);
    let out = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| model.infer(x.clone(), e.clone()))
            .into_data()
            .try_into_vec::<f32>()
            .unwrap()
    };
    assert_eq!(out(1), out(2));
}
