//! `PlanTfInference` (the network on plain buffers, padding left out) against `forward` +
//! `most_likely` (Burn's modules over the padded batch): the same plans up to rounding on real
//! scenes with padded agents, polylines and points, at two model sizes and after a checkpoint
//! round trip; bit-identical in 1- and 2-thread pools; features it cannot take are errors.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use burn::module::Module;
use burn::prelude::*;
use soe_features::scene::LogObservations;
use soe_features::{VectorConfig, VectorFeatures, build_vector};
use soe_models::batch::vector_batch;
use soe_models::kinematic::Decoder;
use soe_models::planner::most_likely;
use soe_models::{PlanTf, PlanTfConfig};
use soe_scenario::{MapIndex, builder};

/// Features of several scenes: few agents (padded rows), a busy road (every row filled), a
/// bend and a signalised junction (polylines cut by the map square: padded points).
fn scenes(cfg: &VectorConfig) -> Vec<VectorFeatures> {
    let cases = [
        (builder::straight_road_scenario(), vec![20usize, 60]),
        (builder::busy_road_scenario(20), vec![25]),
        (builder::curved_road_scenario(40.0, 10.0, 15.0), vec![30]),
        (builder::red_light_scenario(60.0), vec![20, 45]),
    ];
    let mut out = Vec::new();
    for (s, ks) in cases {
        let map = MapIndex::new(&s.map);
        let obs = LogObservations::new(&s);
        for k in ks {
            out.push(build_vector(&obs.scene(&s, &map, k, 20), cfg).unwrap());
        }
    }
    let padded_agents = out.iter().any(|f| f.agent_valid.iter().any(|v| !v));
    let padded_points = out.iter().any(|f| {
        f.map_valid.iter().enumerate().any(|(i, &v)| {
            let p = f.map_point_valid.len() / f.map_valid.len();
            v && f.map_point_valid[i * p..(i + 1) * p].iter().any(|x| !x)
        })
    });
    assert!(padded_agents && padded_points, "the cases must exercise padding");
    out
}

fn reference(model: &PlanTf, items: &[&VectorFeatures], dev: &Device) -> Vec<f32> {
    let out = model.forward(vector_batch(items, vec![false; 6 * items.len()], dev));
    most_likely(&out).into_data().try_into_vec::<f32>().unwrap()
}

/// Max |a - b| over max |b|.
fn rel_diff(a: &[f32], b: &[f32]) -> f32 {
    assert_eq!(a.len(), b.len());
    let scale = b.iter().fold(0.0f32, |m, v| m.max(v.abs())).max(1e-12);
    a.iter().zip(b).fold(0.0f32, |m, (x, y)| m.max((x - y).abs())) / scale
}

fn vector_cfg(p: &PlanTfConfig, max_agents: usize, max_polylines: usize) -> VectorConfig {
    VectorConfig {
        max_agents,
        max_polylines,
        history_steps: p.history_steps,
        polyline_points: p.polyline_points,
        ..Default::default()
    }
}

#[test]
fn inference_matches_forward_on_real_scenes() {
    let dev = soe_models::cpu_device();
    dev.seed(31);
    // The default profile's sizes with regressed poses and four modes, the library default
    // (wider, more modes, more rows), then the two kinematic decoders, the curvature one with
    // the default profile's one mode.
    let small =
        |decoder, modes| (PlanTfConfig { dim: 48, modes, decoder, ..Default::default() }, 12, 24);
    let cases = [
        small(Decoder::Poses, 4),
        (PlanTfConfig::default(), 32, 64),
        small(Decoder::Kinematic { step_s: 0.1 }, 4),
        small(Decoder::Curvature { step_s: 0.1 }, 1),
    ];
    for (cfg, agents, polylines) in cases {
        let feats = scenes(&vector_cfg(&cfg, agents, polylines));
        let items: Vec<_> = feats.iter().collect();
        for seed in 0..3 {
            dev.seed(100 + seed);
            let model = cfg.init(&dev);
            let inf = model.inference().expect("f32 parameters");
            let got = inf.most_likely(&items).unwrap();
            let want = reference(&model, &items, &dev);
            let d = rel_diff(&got, &want);
            eprintln!("dim {} seed {seed}: rel diff {d:e}", cfg.dim);
            assert!(d < 1e-4, "dim {} seed {seed}: rel diff {d:e}", cfg.dim);
        }
    }
}

#[test]
fn inference_matches_forward_after_a_checkpoint_round_trip() {
    let dev = soe_models::cpu_device();
    dev.seed(7);
    let cfg = PlanTfConfig { dim: 48, modes: 4, ..Default::default() };
    let feats = scenes(&vector_cfg(&cfg, 12, 24));
    let items: Vec<_> = feats.iter().collect();
    let model = cfg.init(&dev);
    let before = model.inference().unwrap().most_likely(&items).unwrap();
    let file = std::env::temp_dir().join(format!("soe-plantf-infer-{}.bpk", std::process::id()));
    model.save_file(&file).unwrap();
    let loaded = cfg.init(&dev).load_file(&file);
    let after = loaded.inference().unwrap().most_likely(&items).unwrap();
    assert_eq!(after, before, "reloaded model differs");
    let d = rel_diff(&after, &reference(&loaded, &items, &dev));
    assert!(d < 1e-4, "reloaded: rel diff {d:e}");
    // Burnpack loads lazily from the file: remove it only after use.
    let _ = std::fs::remove_file(&file);
}

#[test]
fn inference_is_bit_identical_with_one_and_two_threads() {
    let dev = soe_models::cpu_device();
    dev.seed(9);
    let cfg = PlanTfConfig { dim: 48, modes: 4, ..Default::default() };
    let feats = scenes(&vector_cfg(&cfg, 12, 24));
    let items: Vec<_> = feats.iter().collect();
    let inf = cfg.init(&dev).inference().unwrap();
    let out = |threads: usize| {
        let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
        pool.install(|| inf.most_likely(&items).unwrap())
    };
    assert_eq!(out(1), out(2));
}

#[test]
fn features_it_cannot_take_are_errors_naming_the_field() {
    let dev = soe_models::cpu_device();
    let cfg = PlanTfConfig { dim: 16, modes: 2, ..Default::default() };
    let mut feats = scenes(&vector_cfg(&cfg, 12, 24));
    feats[0].map_pos.pop();
    feats[2].agent_type[1] = 99;
    let inf = cfg.init(&dev).inference().unwrap();
    let err = inf.most_likely(&[&feats[0]]).unwrap_err();
    assert!(err.contains("map_pos"), "{err}");
    let err = inf.most_likely(&[&feats[2]]).unwrap_err();
    assert!(err.contains("agent type 99"), "{err}");
    // An index whose row offset overflows is the same error, not a wrapped row or a panic.
    feats[2].agent_type[1] = 1 << 60;
    let err = inf.most_likely(&[&feats[2]]).unwrap_err();
    assert!(err.contains("outside its embedding table"), "{err}");
    feats[3].agent_valid[0] = false;
    let err = inf.most_likely(&[&feats[3]]).unwrap_err();
    assert!(err.contains("ego row"), "{err}");
}
