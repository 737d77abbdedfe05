//! Model shapes, parameter counts, that training reduces the loss, and global-norm clipping.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use burn::module::Module;
use burn::optim::GradientsParams;
use burn::prelude::*;
use soe_features::scene::LogObservations;
use soe_features::{RasterConfig, VectorConfig, build_raster, build_vector};
use soe_models::batch::{raster_batch, vector_batch};
use soe_models::loss::{plantf_loss, raster_loss};
use soe_models::optim::{OptimConfig, clip_global_norm, optimizer};
use soe_models::{PlanTf, PlanTfConfig, RasterCnnConfig};
use soe_scenario::{MapIndex, builder};

#[test]
fn raster_cnn_shapes_and_overfit() {
    let device = soe_models::cpu_device().autodiff();
    device.seed(3);
    let s = builder::straight_road_scenario();
    let map = MapIndex::new(&s.map);
    let obs = LogObservations::new(&s);
    let rcfg = RasterConfig {
        size_px: 64,
        m_per_px: 1.0,
        history_frames: 1,
        ahead_m: 0.0,
        agent_speed_mps: 0.0,
    };
    let rasters: Vec<_> = [30usize, 40]
        .iter()
        .map(|&k| build_raster(&obs.scene(&s, &map, k, 20), &rcfg).unwrap())
        .collect();
    let items: Vec<_> = rasters.iter().map(|r| (r, [8.0f32, 0.0])).collect();
    let (x, e) = raster_batch(&items, &device);
    let cfg = RasterCnnConfig {
        in_channels: rcfg.channels(),
        widths: [8, 16, 16, 32],
        head_hidden: 64,
        future_steps: 16,
        pool_side: 1,
        ego_dropout: 0.0,
        decoder: Default::default(),
    };
    let mut model = cfg.init(&device);
    let target = Tensor::<3>::from_data(
        burn::tensor::TensorData::new(
            (0..2 * 16 * 3).map(|i| (i % 7) as f32 * 0.5).collect::<Vec<f32>>(),
            [2, 16, 3],
        ),
        &device,
    );
    let mut optim = optimizer(&model, &OptimConfig::default());
    let first =
        raster_loss(model.forward(x.clone(), e.clone()), target.clone()).into_scalar::<f32>();
    assert_eq!(model.forward(x.clone(), e.clone()).dims(), [2, 16, 3]);
    eprintln!("RasterCnn (test size) parameters: {}", model.num_params());
    let mut last = first;
    for _ in 0..40 {
        let loss = raster_loss(model.forward(x.clone(), e.clone()), target.clone());
        last = loss.clone().into_scalar::<f32>();
        let mut grads = GradientsParams::from_grads(loss.backward(), &model);
        clip_global_norm(&mut grads, &model, 5.0);
        model = optim.step(3e-3, model, grads);
    }
    assert!(last < 0.5 * first, "loss {first} -> {last}");
}

/// State dropout hides the ego from the head only: a kinematic RasterCnn whose ego is hidden
/// ignores its acceleration but still integrates its plan from its true speed.
#[test]
fn raster_state_dropout_hides_the_ego_from_the_head_not_from_the_decoder() {
    let device = soe_models::cpu_device();
    let s = builder::straight_road_scenario();
    let map = MapIndex::new(&s.map);
    let obs = LogObservations::new(&s);
    let rcfg = RasterConfig::default();
    let r = build_raster(&obs.scene(&s, &map, 30, 20), &rcfg).unwrap();
    let cfg = RasterCnnConfig {
        in_channels: rcfg.channels(),
        widths: [8; 4],
        head_hidden: 16,
        ego_dropout: 0.75,
        decoder: soe_models::kinematic::Decoder::Kinematic { step_s: 0.5 },
        ..RasterCnnConfig::default()
    };
    let model = cfg.init(&device);
    let run = |ego: [f32; 2], shown: Option<f32>| {
        let (x, e) = raster_batch(&[(&r, ego)], &device);
        let shown = shown.map(|v| {
            Tensor::<2>::from_data(burn::tensor::TensorData::new(vec![v; 2], [1, 2]), &device)
        });
        model.forward_shown(x, e, shown).into_data().try_into_vec::<f32>().unwrap()
    };
    let seen = run([8.0, -1.5], None);
    assert_eq!(run([8.0, -1.5], Some(1.0)), seen);
    let hidden = run([8.0, -1.5], Some(0.0));
    assert_ne!(hidden, seen);
    assert_eq!(run([8.0, 2.0], Some(0.0)), hidden, "a hidden acceleration changes the plan");
    // Integrated from 8 m/s, not from the zeros the head sees.
    assert_ne!(run([0.0, 0.0], None), hidden);
    assert!(hidden[0] > 2.0, "first pose x {} after 0.5 s at about 8 m/s", hidden[0]);
}

#[test]
fn plantf_shapes_and_overfit() {
    let device = soe_models::cpu_device().autodiff();
    device.seed(4);
    let s = builder::straight_road_scenario();
    let map = MapIndex::new(&s.map);
    let obs = LogObservations::new(&s);
    let vcfg = VectorConfig {
        max_agents: 4,
        history_steps: 20,
        max_polylines: 8,
        polyline_points: 20,
        map_radius: 60.0,
        piece_m: 30.0,
    };
    let feats: Vec<_> = [30usize, 40]
        .iter()
        .map(|&k| build_vector(&obs.scene(&s, &map, k, 20), &vcfg).unwrap())
        .collect();
    let refs: Vec<_> = feats.iter().collect();
    let cfg = PlanTfConfig {
        dim: 32,
        layers: 1,
        heads: 2,
        modes: 3,
        future_steps: 20,
        ..PlanTfConfig::default()
    };
    let mut model = cfg.init(&device);
    let input = vector_batch(&refs, vec![false; 12], &device);
    let out = model.forward(input.clone());
    assert_eq!(out.trajectories.dims(), [2, 3, 20, 4]);
    assert_eq!(out.logits.dims(), [2, 3]);
    assert_eq!(out.predictions.dims(), [2, 4, 20, 2]);
    eprintln!("PlanTf (test size) parameters: {}", model.num_params());
    let target: Vec<f32> =
        (0..2 * 20).flat_map(|i| [0.8 * (i % 20 + 1) as f32, 0.0, 1.0, 0.0]).collect();
    let target = Tensor::<3>::from_data(burn::tensor::TensorData::new(target, [2, 20, 4]), &device);
    let at = Tensor::<4>::zeros([2, 4, 20, 2], &device);
    let am = Tensor::<4>::ones([2, 4, 20, 1], &device);
    let mut optim = optimizer(&model, &OptimConfig::default());
    let loss = |model: &PlanTf| {
        plantf_loss(
            model.forward(input.clone()),
            target.clone(),
            at.clone(),
            am.clone(),
            None,
            None,
        )
    };
    let first = loss(&model).reg.into_scalar::<f32>();
    let mut last = first;
    for _ in 0..40 {
        let l = loss(&model);
        last = l.reg.clone().into_scalar::<f32>();
        let grads = GradientsParams::from_grads(l.total.backward(), &model);
        model = optim.step(3e-3, model, grads);
    }
    assert!(last < 0.5 * first, "regression loss {first} -> {last}");
}

#[test]
fn global_norm_clipping_bounds_the_norm() {
    let device = soe_models::cpu_device().autodiff();
    device.seed(5);
    let model = RasterCnnConfig {
        in_channels: 2,
        widths: [4, 4, 4, 4],
        head_hidden: 8,
        future_steps: 2,
        pool_side: 1,
        ego_dropout: 0.0,
        decoder: Default::default(),
    }
    .init(&device);
    let x = Tensor::<4>::ones([1, 2, 16, 16], &device) * 10.0;
    let e = Tensor::<2>::ones([1, 2], &device) * 10.0;
    let loss = model.forward(x, e).square().sum().reshape([1]) * 1000.0;
    let mut grads = GradientsParams::from_grads(loss.backward(), &model);
    let before = clip_global_norm(&mut grads, &model, 1.0);
    assert!(before > 1.0, "test needs a large gradient, got {before}");
    let after = clip_global_norm(&mut grads, &model, f64::INFINITY);
    assert!((after - 1.0).abs() < 1e-3, "norm after clipping {after}");
}
