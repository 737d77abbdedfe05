//! Where a run's settings come from: the built-in profiles (pipeline settings in
//! soe-results, training settings embedded from `data/train/P.ron`), `--config` and
//! `--train-config` files, and the folders that the settings key (the training run, the world).

use crate::error::{Context, Result, bail};
use soe_models::{TrainConfig, TrainProfile};
use soe_results::PipelineConfig;
use soe_synth::{SynthConfig, generate};
use std::path::{Path, PathBuf};

/// Reads a `--config` RON file (unknown keys are errors naming the line) and checks it.
pub fn config_from_file(path: &Path) -> Result<PipelineConfig> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("{}: cannot read", path.display()))?;
    let c: PipelineConfig = ron::from_str(&text)
        .map_err(|e| crate::PipelineError::Invalid(format!("{}: {e}", path.display())))?;
    validate(&c).with_context(|| path.display().to_string())?;
    Ok(c)
}

/// The values serde cannot check.
pub fn validate(c: &PipelineConfig) -> Result<()> {
    let split_ok = |s: &str| soe_synth::Split::from_name(s).is_some();
    if c.seeds < 2 {
        bail!("seeds = {}: SoE needs at least 2 runs", c.seeds);
    }
    if !split_ok(&c.select_split) {
        bail!("select_split `{}` is not a split", c.select_split);
    }
    if let Some(s) = c.transfer_split.as_deref().filter(|s| !split_ok(s)) {
        bail!("transfer_split `{s}` is not a split");
    }
    if let Some(s) = c.test_splits.iter().find(|s| !split_ok(s)) {
        bail!("test_splits: `{s}` is not a split");
    }
    if !["nr", "r"].contains(&c.select_mode.as_str()) {
        bail!("select_mode `{}` must be nr or r", c.select_mode);
    }
    if c.period < 2 || c.n_sweep.iter().any(|n| *n < 2) {
        bail!("periods must be at least 2");
    }
    if c.batch == 0 {
        bail!("batch must be positive");
    }
    Ok(())
}

/// A profile's embedded training settings (`data/train/P.ron`), or the file `--train-config`
/// names instead.
pub fn train_profile(profile: &str, file: Option<&Path>) -> Result<TrainProfile> {
    if let Some(f) = file {
        return Ok(TrainProfile::read(f)?);
    }
    let text = match profile {
        "tiny" => include_str!("../profiles/train/tiny.ron"),
        "default" => include_str!("../profiles/train/default.ron"),
        "research" => include_str!("../profiles/train/research.ron"),
        "paper" => include_str!("../profiles/train/paper.ron"),
        other => bail!("unknown profile '{other}' (tiny, default, research, paper)"),
    };
    Ok(TrainProfile::from_ron(text, &Path::new("data/train").join(format!("{profile}.ron")))?)
}

/// The folder of a training run under a profile root: keyed by its configuration (seed
/// aside), so that a changed setting trains anew instead of resuming another run.
pub fn run_dir(root: &Path, cfg: &TrainConfig) -> Result<PathBuf> {
    let mut keyed = cfg.clone();
    keyed.seed = 0;
    // The feature versions too: a model trained on other features is another model.
    let text = format!(
        "{}\nfeatures v{}{}",
        serde_json::to_string(&keyed)?,
        soe_features::FEATURE_VERSION,
        cfg.planner.version_key()
    );
    let key = crate::cache::key_of(text.as_bytes());
    Ok(root
        .join("train")
        .join(format!("{}-{}", cfg.planner.name(), &key[..12]))
        .join(format!("seed-{}", cfg.seed)))
}

/// The profile's generated world under `runs/P/data` (generated when missing).
pub fn world(profile: &str, root: &Path) -> Result<PathBuf> {
    let data = root.join("data");
    if !data.join("manifest.json").is_file() {
        let cfg = SynthConfig::profile(profile)?;
        generate(&cfg, &data)
            .with_context(|| format!("generating the {profile} world into {}", data.display()))?;
    }
    Ok(data)
}

/// The manifest of scenario folders given by `data` in the config (imported logs): their own
/// `manifest.json` if there is one, else a content hash over every split's file names and sizes.
pub(crate) fn folder_manifest(data: &Path) -> Result<serde_json::Value> {
    if let Ok(text) = std::fs::read_to_string(data.join("manifest.json")) {
        return serde_json::from_str(&text).context("manifest.json");
    }
    let mut h = soe_synth::generate::Fnv::default();
    for split in ["train", "train-val", "val", "test"] {
        let dir = data.join(split);
        let Ok(entries) = std::fs::read_dir(&dir) else { continue }; // a split the run may not use
        let mut files: Vec<(String, u64)> = entries
            .filter_map(|e| e.ok())
            .filter_map(|e| {
                Some((e.file_name().to_string_lossy().into_owned(), e.metadata().ok()?.len()))
            })
            .collect();
        files.sort();
        for (name, len) in files {
            h.write(format!("{split}/{name}:{len};").as_bytes());
        }
    }
    Ok(serde_json::json!({ "content_hash": h.hex(), "source": data.display().to_string() }))
}
