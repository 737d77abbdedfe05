//! The disk check before a run: estimate what the run will write, refuse to start when the
//! output file system cannot hold it (a pipeline that dies of a full disk at hour three loses
//! the night; one that refuses at second one loses nothing).
//!
//! The per-item sizes are measured on the default profile (`du` of `runs/default`) and rounded
//! up; the estimate counts only what is still missing (a resumed run needs less).

use crate::error::{Context, Result, bail};
use soe_models::TrainProfile;
use soe_results::PipelineConfig;
use soe_scenario::ScenarioType;
use soe_synth::{Split, SynthConfig};
use std::path::Path;

/// A synthetic scenario file (default profile: 148 MB for 504 files).
const SCENARIO_FILE: u64 = 400 << 10;
/// One epoch's model, optimiser and scheduler state, an upper bound for the built-in model
/// sizes (default: 0.5 MB RasterCnn, 2.4 MB PlanTf; crate defaults up to about 4 MB).
const EPOCH_CHECKPOINT: u64 = 8 << 20;
/// One scenario's row in an evaluation record (default: 7.2 MB for 101 records).
const RECORD_ROW: u64 = 1 << 10;
/// One scenario's CL-NR trace (ego, every 5th plan point, expert; default: about 70 KB).
const TRACE: u64 = 100 << 10;
/// One scenario's CL-R trace: the same and every observed agent's box per iteration.
const TRACE_R: u64 = 256 << 10;
/// One scenario's animation and its share of the report.
const REPORT_SCENARIO: u64 = 300 << 10;

/// Bytes the run under `root` is estimated to still write.
pub fn estimate(
    profile: &str,
    cfg: &PipelineConfig,
    train: &TrainProfile,
    planners: usize,
    root: &Path,
) -> Result<u64> {
    let world = SynthConfig::profile(profile)?;
    let count = |split: Split| -> Result<u64> {
        Ok(ScenarioType::CHALLENGE.iter().map(|t| world.splits.of(split).count(*t) as u64).sum())
    };
    let mut bytes = 0u64;
    if !root.join("data/manifest.json").is_file() {
        let all: u64 = Split::ALL.iter().map(|s| count(*s)).sum::<Result<u64>>()?;
        bytes += all * SCENARIO_FILE;
    }
    let epochs = train.raster.epochs.max(train.plantf.epochs) as u64;
    let seeds = cfg.seeds as u64;
    let select = count(Split::from_name(&cfg.select_split).context("select split")?)?;
    let test: u64 = cfg
        .test_splits
        .iter()
        .filter_map(|s| Split::from_name(s))
        .map(count)
        .sum::<Result<u64>>()?;
    let largest_test = cfg
        .test_splits
        .iter()
        .filter_map(|s| Split::from_name(s))
        .map(count)
        .collect::<Result<Vec<u64>>>()?
        .into_iter()
        .max()
        .unwrap_or(0);
    let on_select = seeds * epochs * (1 + u64::from(cfg.curve_seeds > 0))
        + seeds * seeds
        + cfg.n_sweep.len() as u64 * if cfg.n_sweep_all_pairs { seeds * seeds } else { 1 }
        + if cfg.triples { seeds.pow(3) } else { 0 }
        + if cfg.same_run_ablation { seeds * seeds } else { 0 };
    let per_planner = seeds * epochs * EPOCH_CHECKPOINT
        + on_select * select * RECORD_ROW
        + 4 * 2 * test * RECORD_ROW
        + cfg.val_curve_seeds as u64 * epochs * 2 * count(Split::Val)? * RECORD_ROW
        + 3 * largest_test * (TRACE + TRACE_R + 2 * REPORT_SCENARIO);
    bytes += planners as u64 * per_planner + cfg.baselines.len() as u64 * 2 * test * RECORD_ROW;
    Ok(bytes)
}

/// Refuses to start when the file system holding `root` has less room than the estimate
/// with a 50% margin.
pub fn check(
    profile: &str,
    cfg: &PipelineConfig,
    train: &TrainProfile,
    planners: usize,
    root: &Path,
) -> Result<()> {
    let need = estimate(profile, cfg, train, planners, root)?;
    let mut probe = root;
    while !probe.exists() {
        match probe.parent() {
            Some(p) if !p.as_os_str().is_empty() => probe = p,
            _ => {
                probe = Path::new(".");
                break;
            }
        }
    }
    let free = fs4::available_space(probe)
        .with_context(|| format!("{}: cannot read the free space", probe.display()))?;
    tracing::info!("disk: the run needs about {} MB, {} MB free", need >> 20, free >> 20);
    room_for(probe, need, free)
}

fn room_for(probe: &Path, need: u64, free: u64) -> Result<()> {
    let mb = |b: u64| b as f64 / (1 << 20) as f64;
    if free < need.saturating_add(need / 2) {
        bail!(
            "{}: {:.0} MB free, but this run is estimated to write {:.0} MB (and wants 50% \
             spare): free some space or choose another --out",
            probe.display(),
            mb(free),
            mb(need)
        );
    }
    Ok(())
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    fn tp(profile: &str) -> TrainProfile {
        crate::settings::train_profile(profile, None).unwrap()
    }

    #[test]
    fn the_estimate_grows_with_the_profile_and_shrinks_when_the_world_exists() {
        let root = std::env::temp_dir().join(format!("soe-disk-{}", std::process::id()));
        let d = PipelineConfig::profile("default").unwrap();
        let p = PipelineConfig::profile("paper").unwrap();
        let t = PipelineConfig::profile("tiny").unwrap();
        let (et, ed, ep) = (
            estimate("tiny", &t, &tp("tiny"), 2, &root).unwrap(),
            estimate("default", &d, &tp("default"), 2, &root).unwrap(),
            estimate("paper", &p, &tp("paper"), 2, &root).unwrap(),
        );
        assert!(et < ed && ed < ep, "{et} {ed} {ep}");
        // The default run measured 250 MB on disk (world 148, train 46, eval 7, traces 46)
        // before CL-R traces and animations were kept too.
        assert!(ed > 250 << 20 && ed < 3 << 29, "{ed}");
        std::fs::create_dir_all(root.join("data")).unwrap();
        std::fs::write(root.join("data/manifest.json"), "{}").unwrap();
        assert!(estimate("default", &d, &tp("default"), 2, &root).unwrap() < ed);
        let e = room_for(&root, ed, ed).unwrap_err().to_string();
        assert!(e.contains("soe-disk-") && e.contains("MB free"), "{e}");
        room_for(&root, ed, 2 * ed).unwrap();
        let _ = std::fs::remove_dir_all(root);
    }
}
