//! Per-step latency of the learned planners (features + forward pass) at batch 1 and 64, and
//! training throughput, at the default (CPU-sized) configurations. (The PyTorch twin for the
//! side-by-side ratio that issue 5 asks for is not written yet.)
#![allow(clippy::unwrap_used)] // a bench on fixed inputs

use burn::module::Module;
use burn::optim::GradientsParams;
use criterion::{Criterion, criterion_group, criterion_main};
use soe_features::scene::LogObservations;
use soe_features::{build_raster, build_vector};
use soe_models::batch::{raster_batch, vector_batch};
use soe_models::data::Batch;
use soe_models::data::{FeatureKind, LogData, make_batch};
use soe_models::loss::{plantf_loss, raster_loss};
use soe_models::optim::optimizer;
use soe_models::{PlannerKind, TrainConfig};
use soe_scenario::{MapIndex, builder};
use std::hint::black_box;

fn bench(c: &mut Criterion) {
    let s = builder::busy_road_scenario(30);
    let map = MapIndex::new(&s.map);
    let obs = LogObservations::new(&s);
    let scene = obs.scene(&s, &map, s.t0_index, 20);
    let plain = soe_models::cpu_device();
    for kind in [PlannerKind::Raster, PlannerKind::Plantf] {
        let cfg = TrainConfig::default_for(kind, 0);
        for batch in [1usize, 64] {
            let name = format!("{}_plan_batch_{batch}", kind.name());
            match kind {
                PlannerKind::Raster => {
                    let model = cfg.raster_cnn.init(&plain);
                    eprintln!("RasterCnn parameters: {}", model.num_params());
                    c.bench_function(&name, |b| {
                        b.iter(|| {
                            let r = build_raster(&scene, &cfg.raster).unwrap();
                            let items: Vec<_> = (0..batch).map(|_| (&r, [10.0f32, 0.0])).collect();
                            let (x, e) = raster_batch(&items, &plain);
                            black_box(model.forward(x, e).into_data())
                        })
                    });
                }
                PlannerKind::Plantf => {
                    let model = cfg.plantf.init(&plain);
                    eprintln!("PlanTf parameters: {}", model.num_params());
                    c.bench_function(&name, |b| {
                        b.iter(|| {
                            let v = build_vector(&scene, &cfg.vector).unwrap();
                            let refs: Vec<_> = (0..batch).map(|_| &v).collect();
                            black_box(
                                model
                                    .forward(vector_batch(&refs, vec![false; 6 * batch], &plain))
                                    .trajectories
                                    .into_data(),
                            )
                        })
                    });
                }
            }
        }
        // Training: one batch-32 step (features, forward, backward, AdamW).
        let data = LogData::new(builder::example_set(), &cfg.sample);
        let dev = soe_models::cpu_device().autodiff();
        dev.seed(0);
        let items: Vec<usize> = (0..32.min(data.len())).collect();
        let mut g = c.benchmark_group("train");
        g.sample_size(10);
        match kind {
            PlannerKind::Raster => {
                let mut model = cfg.raster_cnn.init(&dev);
                let mut optim = optimizer(&model, &cfg.optim);
                g.bench_function(
                    format!("{}_train_step_batch_{}", kind.name(), items.len()),
                    |b| {
                        b.iter(|| {
                            let Batch::Raster { raster, ego, ego_shown, target } = make_batch(
                                &data,
                                &items,
                                cfg.feature_kind(),
                                &cfg.sample,
                                0,
                                1,
                                true,
                                &dev,
                            ) else {
                                unreachable!()
                            };
                            let loss =
                                raster_loss(model.forward_shown(raster, ego, ego_shown), target);
                            let grads = GradientsParams::from_grads(loss.backward(), &model);
                            model = optim.step(1e-4, model.clone(), grads);
                        })
                    },
                );
            }
            PlannerKind::Plantf => {
                let mut model = cfg.plantf.init(&dev);
                let mut optim = optimizer(&model, &cfg.optim);
                let _ = FeatureKind::Vector(&cfg.vector, 0, 0.0);
                g.bench_function(
                    format!("{}_train_step_batch_{}", kind.name(), items.len()),
                    |b| {
                        b.iter(|| {
                            let Batch::PlanTf { input, target, agent_target, agent_mask } =
                                make_batch(
                                    &data,
                                    &items,
                                    cfg.feature_kind(),
                                    &cfg.sample,
                                    0,
                                    1,
                                    true,
                                    &dev,
                                )
                            else {
                                unreachable!()
                            };
                            let l = plantf_loss(
                                model.forward(*input),
                                target,
                                agent_target,
                                agent_mask,
                                None,
                                None,
                            );
                            let grads = GradientsParams::from_grads(l.total.backward(), &model);
                            model = optim.step(1e-4, model.clone(), grads);
                        })
                    },
                );
            }
        }
        g.finish();
    }
}

criterion_group!(benches, bench);
criterion_main!(benches);
