//! Splits and files: every scenario's random stream comes from (seed, split, family, index),
//! scenarios are generated in parallel and collected in order, so the bytes never depend on
//! the thread count. `generate` writes `out/<split>/<id>.ron` atomically and a manifest with
//! the counts and a content hash of all scenario bytes.

use crate::SynthError;
use crate::config::{Split, SynthConfig};
use crate::families::{FamilyParams, generate_family};
use crate::rng::{Rng, str_word};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use soe_scenario::{Scenario, ScenarioType, io};
use std::collections::BTreeMap;
use std::path::Path;

/// Changes whenever the same config would produce different bytes.
pub const GENERATOR_VERSION: &str = "soe-synth 0.1.0 (world 2)";

/// The id of a scenario: `<split>-<type>-<index>`.
pub fn scenario_id(split: Split, family: ScenarioType, index: usize) -> String {
    format!("{}-{}-{index:04}", split.name(), family.name())
}

/// The random stream of one scenario.
pub fn scenario_rng(seed: u64, split: Split, family: ScenarioType, index: usize) -> Rng {
    Rng::from_words(&[seed, str_word(split.name()), str_word(family.name()), index as u64])
}

/// The scenario jobs of a split in their fixed order: families in nuPlan's order, then index.
pub fn split_jobs(cfg: &SynthConfig, split: Split) -> Vec<(ScenarioType, usize)> {
    let counts = cfg.splits.of(split);
    ScenarioType::CHALLENGE
        .iter()
        .flat_map(|&f| (0..counts.count(f)).map(move |i| (f, i)))
        .collect()
}

/// One scenario of a split.
pub fn generate_one(
    cfg: &SynthConfig,
    split: Split,
    family: ScenarioType,
    index: usize,
) -> Result<Scenario, SynthError> {
    let p = FamilyParams { shift: cfg.shift_of(split), max_attempts: cfg.max_attempts };
    let mut rng = scenario_rng(cfg.seed, split, family, index);
    let mut s = generate_family(family, &mut rng, &p)?;
    s.id = scenario_id(split, family, index);
    s.map.name = format!("{} [{}]", s.map.name, s.id);
    if let Some(e) = soe_scenario::validate_scenario(&s).first() {
        return Err(SynthError::Invalid { id: s.id.clone(), reason: e.to_string() });
    }
    Ok(s)
}

/// Every scenario of a split, in memory, in job order.
pub fn generate_split(cfg: &SynthConfig, split: Split) -> Result<Vec<Scenario>, SynthError> {
    cfg.validate()?;
    split_jobs(cfg, split).par_iter().map(|&(f, i)| generate_one(cfg, split, f, i)).collect()
}

/// One written file.
#[derive(Debug, Clone, PartialEq, Eq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ManifestEntry {
    /// Split name.
    pub split: String,
    /// Scenario id (file stem).
    pub id: String,
    /// nuPlan type name.
    pub scenario_type: String,
    /// Size in bytes.
    pub bytes: u64,
    /// FNV-1a 64 of the file, hex.
    pub hash: String,
}

/// What `generate` wrote.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Manifest {
    /// [`GENERATOR_VERSION`].
    pub generator_version: String,
    /// Profile name.
    pub profile: String,
    /// Master seed.
    pub seed: u64,
    /// The config it was generated from.
    pub config: SynthConfig,
    /// Counts per split and type.
    pub counts: BTreeMap<String, BTreeMap<String, usize>>,
    /// Total bytes of scenario files.
    pub bytes: u64,
    /// FNV-1a 64 over every file's relative path and bytes, in manifest order, hex.
    pub content_hash: String,
    /// Every file, in generation order.
    pub files: Vec<ManifestEntry>,
}

/// FNV-1a 64 accumulator (stable across platforms and Rust versions).
pub use soe_scenario::hash::Fnv1a as Fnv;

/// Generates every split into `out` (`out/<split>/<id>.ron`, `out/manifest.json`). Stale
/// `.ron` files of an earlier run in the split folders are removed.
pub fn generate(cfg: &SynthConfig, out: &Path) -> Result<Manifest, SynthError> {
    cfg.validate()?;
    let io_err = |path: &Path, e: std::io::Error| SynthError::Io {
        path: path.display().to_string(),
        reason: e.to_string(),
    };
    for split in Split::ALL {
        let dir = out.join(split.name());
        std::fs::create_dir_all(&dir).map_err(|e| io_err(&dir, e))?;
    }
    // One parallel pass over every split's jobs (better balance than split by split); the
    // results come back in job order.
    let jobs: Vec<(Split, ScenarioType, usize)> = Split::ALL
        .iter()
        .flat_map(|&sp| split_jobs(cfg, sp).into_iter().map(move |(f, i)| (sp, f, i)))
        .collect();
    let files: Vec<ManifestEntry> = jobs
        .par_iter()
        .map(|&(split, f, i)| {
            let s = generate_one(cfg, split, f, i)?;
            let text = io::to_ron_string(&s).map_err(|e| SynthError::Invalid {
                id: s.id.clone(),
                reason: format!("cannot serialise: {e}"),
            })?;
            let path = out.join(split.name()).join(format!("{}.ron", s.id));
            // Exactly what `io::save_scenario` writes, kept as text to hash it.
            io::write_atomic(&path, text.as_bytes()).map_err(|e| io_err(&path, e))?;
            let mut h = Fnv::default();
            h.write(text.as_bytes());
            Ok(ManifestEntry {
                split: split.name().to_string(),
                id: s.id,
                scenario_type: f.name().to_string(),
                bytes: text.len() as u64,
                hash: h.hex(),
            })
        })
        .collect::<Result<_, SynthError>>()?;
    let mut counts: BTreeMap<String, BTreeMap<String, usize>> = BTreeMap::new();
    for split in Split::ALL {
        let dir = out.join(split.name());
        let keep: Vec<String> = files
            .iter()
            .filter(|e| e.split == split.name())
            .map(|e| format!("{}.ron", e.id))
            .collect();
        let listing = std::fs::read_dir(&dir).map_err(|e| io_err(&dir, e))?;
        for entry in listing.flatten() {
            let name = entry.file_name().to_string_lossy().into_owned();
            if name.ends_with(".ron") && !keep.contains(&name) {
                std::fs::remove_file(entry.path()).map_err(|e| io_err(&entry.path(), e))?;
            }
        }
        let c = counts.entry(split.name().to_string()).or_default();
        for e in files.iter().filter(|e| e.split == split.name()) {
            *c.entry(e.scenario_type.clone()).or_default() += 1;
        }
    }
    let mut h = Fnv::default();
    let mut bytes = 0;
    for e in &files {
        let path = out.join(&e.split).join(format!("{}.ron", e.id));
        let data = std::fs::read(&path).map_err(|err| io_err(&path, err))?;
        h.write(format!("{}/{}.ron", e.split, e.id).as_bytes());
        h.write(&[0]);
        h.write(&data);
        bytes += data.len() as u64;
    }
    let manifest = Manifest {
        generator_version: GENERATOR_VERSION.to_string(),
        profile: cfg.name.clone(),
        seed: cfg.seed,
        config: cfg.clone(),
        counts,
        bytes,
        content_hash: h.hex(),
        files,
    };
    let path = out.join("manifest.json");
    let mut text = serde_json::to_string_pretty(&manifest)
        .map_err(|e| SynthError::Io { path: path.display().to_string(), reason: e.to_string() })?;
    text.push('\n');
    io::write_atomic(&path, text.as_bytes()).map_err(|e| io_err(&path, e))?;
    Ok(manifest)
}
