//! Checkpoints (soe-models: meta.json + model.bpk).

use super::*;

use soe_models::train::{CheckpointMeta, EpochReport, PlannerKind, TrainConfig};

fn small_config(planner: PlannerKind) -> TrainConfig {
    let mut c = TrainConfig::default_for(planner, 0);
    c.plantf.dim = 16;
    c.plantf.layers = 1;
    c.plantf.heads = 2;
    c.plantf.modes = 2;
    c.raster_cnn.widths = [4, 4, 4, 4];
    c.raster_cnn.head_hidden = 16;
    c
}

fn meta_json(cfg: &TrainConfig) -> serde_json::Value {
    let report = EpochReport {
        epoch: 1,
        train_loss: 1.0,
        val_loss: 1.0,
        val_ade: 1.0,
        val_fde: 1.0,
        val_ols: 0.5,
        samples_per_s: 1.0,
        num_params: 1,
    };
    let m = CheckpointMeta {
        format_version: soe_models::checkpoint::CHECKPOINT_FORMAT_VERSION,
        config: cfg.clone(),
        report,
    };
    serde_json::to_value(&m).unwrap()
}

fn save_model(cfg: &TrainConfig, path: &Path) {
    use burn::module::Module;
    let dev = soe_models::cpu_device();
    match cfg.planner {
        PlannerKind::Raster => cfg.raster_cnn.init(&dev).save_file(path).unwrap(),
        PlannerKind::Plantf => cfg.plantf.init(&dev).save_file(path).unwrap(),
    }
}

/// A checkpoint folder: `meta` as meta.json and a model saved from `weights`' configuration.
fn checkpoint(name: &str, meta: &serde_json::Value, weights: &TrainConfig) -> PathBuf {
    let d = tmp_dir().join(name);
    std::fs::create_dir_all(&d).unwrap();
    std::fs::write(d.join("meta.json"), serde_json::to_string_pretty(meta).unwrap()).unwrap();
    save_model(weights, &d.join("model.bpk"));
    d
}

fn load_err(d: &Path) -> ModelError {
    soe_models::planner::LearnedPlanner::load(d, "t").expect_err("malformed checkpoint loaded")
}

#[test]
fn checkpoint_valid_base_loads() {
    for k in [PlannerKind::Raster, PlannerKind::Plantf] {
        let c = small_config(k);
        let d = checkpoint(&format!("ck-valid-{}", k.name()), &meta_json(&c), &c);
        soe_models::planner::LearnedPlanner::load(&d, "t").unwrap();
    }
}

#[test]
fn checkpoint_truncated_and_not_burnpack() {
    let c = small_config(PlannerKind::Plantf);
    let d = checkpoint("ck-trunc", &meta_json(&c), &c);
    let f = d.join("model.bpk");
    let bytes = std::fs::read(&f).unwrap();
    std::fs::write(&f, &bytes[..bytes.len() / 2]).unwrap();
    let e = load_err(&d);
    assert!(matches!(e, ModelError::CheckpointCorrupt { .. }), "{e:?}");
    names(&e, &f, &["corrupt checkpoint"]);
    std::fs::write(&f, &bytes[..6]).unwrap();
    let e = load_err(&d);
    assert!(matches!(e, ModelError::CheckpointCorrupt { .. }), "{e:?}");
    names(&e, &f, &["truncated: 6 bytes"]);
    std::fs::write(&f, b"{\"not\": \"a burnpack\"}").unwrap();
    let e = load_err(&d);
    assert!(matches!(e, ModelError::CheckpointCorrupt { .. }), "{e:?}");
    names(&e, &f, &["not a burnpack file"]);
}

#[test]
fn checkpoint_header_declaring_huge_metadata_is_refused() {
    let c = small_config(PlannerKind::Raster);
    let d = checkpoint("ck-huge", &meta_json(&c), &c);
    let f = d.join("model.bpk");
    let mut bytes = std::fs::read(&f).unwrap();
    bytes[6..10].copy_from_slice(&0x0600_0000u32.to_le_bytes()); // 96 MiB of metadata
    std::fs::write(&f, &bytes).unwrap();
    let e = load_err(&d);
    assert!(matches!(e, ModelError::CheckpointCorrupt { .. }), "{e:?}");
    names(&e, &f, &["declares 100663296 bytes of metadata"]);
}

#[test]
fn checkpoint_wrong_shapes_and_wrong_model_kind() {
    let c = small_config(PlannerKind::Plantf);
    let mut wider = c.clone();
    wider.plantf.dim = 32;
    let d = checkpoint("ck-shape", &meta_json(&c), &wider);
    let e = load_err(&d);
    assert!(matches!(e, ModelError::CheckpointMismatch { .. }), "{e:?}");
    names(&e, &d.join("model.bpk"), &["does not match", "shape"]);
    // meta.json says PlanTf, the weights are RasterCnn's: tensors are missing.
    let d = checkpoint("ck-kind", &meta_json(&c), &small_config(PlannerKind::Raster));
    let e = load_err(&d);
    assert!(matches!(e, ModelError::CheckpointMismatch { .. }), "{e:?}");
    names(&e, &d.join("model.bpk"), &["does not match"]);
}

#[test]
fn checkpoint_missing_model_file() {
    let c = small_config(PlannerKind::Plantf);
    let d = checkpoint("ck-missing", &meta_json(&c), &c);
    std::fs::remove_file(d.join("model.bpk")).unwrap();
    let e = load_err(&d);
    assert!(matches!(e, ModelError::Checkpoint { .. }), "{e:?}");
    names(&e, &d.join("model.bpk"), &[]);
}

#[test]
fn checkpoint_meta_version_types_and_sizes() {
    let c = small_config(PlannerKind::Plantf);
    let mut m = meta_json(&c);
    m["format_version"] = 2.into();
    let d = checkpoint("ck-version", &m, &c);
    let e = load_err(&d);
    assert!(matches!(e, ModelError::CheckpointVersion { found: 2, expected: 1, .. }), "{e:?}");
    names(&e, &d.join("meta.json"), &["version 2"]);

    let mut m = meta_json(&c);
    m["config"]["seed"] = "zero".into();
    let d = checkpoint("ck-type", &m, &c);
    let e = load_err(&d);
    assert!(matches!(e, ModelError::CheckpointMeta { line, .. } if line > 1), "{e:?}");
    names(&e, &d.join("meta.json"), &["invalid type"]);

    let mut m = meta_json(&c);
    m["config"]["colour"] = "red".into();
    let d = checkpoint("ck-unknown", &m, &c);
    let e = load_err(&d);
    assert!(matches!(e, ModelError::CheckpointMeta { .. }), "{e:?}");
    names(&e, &d.join("meta.json"), &["unknown field `colour`"]);

    // A billion-wide model would be allocated before its weights are read: refused.
    let mut m = meta_json(&c);
    m["config"]["plantf"]["dim"] = 1_000_000_000u64.into();
    let d = checkpoint("ck-dim", &m, &c);
    let e = load_err(&d);
    assert!(
        matches!(&e, ModelError::CheckpointConfig { field, .. } if field == "config.plantf.dim"),
        "{e:?}"
    );
    names(&e, &d.join("meta.json"), &["config.plantf.dim", "1000000000"]);

    let mut m = meta_json(&c);
    m["config"]["plantf"]["heads"] = 3.into();
    let d = checkpoint("ck-heads", &m, &c);
    let e = load_err(&d);
    assert!(
        matches!(&e, ModelError::CheckpointConfig { field, .. } if field == "config.plantf.heads"),
        "{e:?}"
    );
    names(&e, &d.join("meta.json"), &["3 heads do not divide dim 16"]);
}

/// Writes the fuzz seed corpora (`fuzz/corpus/<target>/`) and the fixed checkpoint of the
/// checkpoint target (`fuzz/seeds/checkpoint/`) from the valid fixtures and this corpus.
/// Not a test: `cargo test --release -p soe-e2e --test malformed -- --ignored write_fuzz_seeds`.
#[test]
#[ignore = "writes fuzz seeds; run by hand (docs/hardening.md)"]
fn write_fuzz_seeds() {
    let fuzz = Path::new(env!("CARGO_MANIFEST_DIR")).join("../fuzz");
    let put = |target: &str, name: &str, bytes: &[u8]| {
        let d = fuzz.join("corpus").join(target);
        std::fs::create_dir_all(&d).unwrap();
        std::fs::write(d.join(name), bytes).unwrap();
    };
    let copy_dir = |target: &str, dir: &str| {
        for e in std::fs::read_dir(corpus(dir)).unwrap() {
            let p = e.unwrap().path();
            put(target, &p.file_name().unwrap().to_string_lossy(), &std::fs::read(&p).unwrap());
        }
    };
    put("scenario_ron", "valid.ron", fixtures::SCENARIO_RON.as_bytes());
    copy_dir("scenario_ron", "scenario");
    put("av2_map", "valid.json", fixtures::AV2_MAP_JSON.as_bytes());
    copy_dir("av2_map", "av2_map");
    put("commonroad", "valid.xml", fixtures::COMMONROAD_XML.as_bytes());
    copy_dir("commonroad", "commonroad");
    put(
        "av2_motion",
        "valid.parquet",
        &fixtures::parquet_bytes(&fixtures::av2_motion_table()).unwrap(),
    );
    put(
        "av2_sensor",
        "valid.feather",
        &fixtures::feather_bytes(&fixtures::av2_annotations_table()).unwrap(),
    );
    let c = small_config(PlannerKind::Plantf);
    let d = checkpoint("ck-seed", &meta_json(&c), &c);
    let seeds = fuzz.join("seeds/checkpoint");
    std::fs::create_dir_all(&seeds).unwrap();
    let meta = std::fs::read(d.join("meta.json")).unwrap();
    let model = std::fs::read(d.join("model.bpk")).unwrap();
    std::fs::write(seeds.join("meta.json"), &meta).unwrap();
    std::fs::write(seeds.join("model.bpk"), &model).unwrap();
    put("checkpoint", "model.bin", &[&[0u8][..], &model].concat());
    put("checkpoint", "meta.bin", &[&[1u8][..], &meta].concat());
}
