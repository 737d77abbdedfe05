//! `cargo xtask import av2|av2-sensor|commonroad FILES... --out DIR` and `cargo xtask import
//! nuplan --db FILE_OR_DIR --maps DIR [--types ...] [--tokens FILE] --out DIR`: real recorded
//! logs to soe scenario files (`docs/import.md`).

use anyhow::{Context, Result, bail};
use clap::{Args, ValueEnum};
use soe_scenario::{Scenario, io};
use std::path::{Path, PathBuf};

#[derive(Copy, Clone, Debug, ValueEnum)]
pub enum Format {
    /// Argoverse 2 motion forecasting: `scenario_*.parquet` (its `log_map_archive_*.json` beside it).
    Av2,
    /// Argoverse 2 sensor log: a log folder (annotations.feather, city_SE3_egovehicle.feather, map JSON).
    Av2Sensor,
    /// CommonRoad XML scenario files.
    Commonroad,
    /// nuPlan log databases (`--db`) with their GeoPackage maps (`--maps`).
    Nuplan,
}

#[derive(Args, Debug)]
pub struct ImportArgs {
    /// Source format.
    #[arg(value_enum)]
    pub format: Format,
    /// Files or folders to import (av2, av2-sensor, commonroad).
    pub files: Vec<PathBuf>,
    /// Output folder for the scenario .ron files.
    #[arg(long)]
    pub out: PathBuf,
    #[command(flatten)]
    pub nuplan: crate::import_nuplan::NuplanArgs,
}

/// The files in `dir` whose name matches `pred`, sorted.
fn files_in(dir: &Path, pred: impl Fn(&str) -> bool) -> Result<Vec<PathBuf>> {
    let mut v: Vec<PathBuf> = std::fs::read_dir(dir)
        .with_context(|| format!("{}: cannot read", dir.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.file_name().and_then(|n| n.to_str()).is_some_and(&pred))
        .collect();
    v.sort();
    Ok(v)
}

/// The log map JSON of a log: in `dir` or `dir/map`, preferring one whose name has `key`.
fn log_map(dir: &Path, key: &str) -> Result<PathBuf> {
    let is_map = |n: &str| n.starts_with("log_map_archive_") && n.ends_with(".json");
    let mut maps = files_in(dir, is_map)?;
    if maps.is_empty() && dir.join("map").is_dir() {
        maps = files_in(&dir.join("map"), is_map)?;
    }
    if let Some(m) = maps.iter().find(|m| m.to_string_lossy().contains(key)) {
        return Ok(m.clone());
    }
    match maps.as_slice() {
        [m] => Ok(m.clone()),
        [] => bail!("{}: no log_map_archive_*.json beside the log", dir.display()),
        _ => bail!("{}: several log maps and none names '{key}'", dir.display()),
    }
}

fn import_one(format: Format, path: &Path) -> Result<Vec<Scenario>> {
    match format {
        Format::Av2 => {
            let files = if path.is_dir() {
                files_in(path, |n| n.starts_with("scenario_") && n.ends_with(".parquet"))?
            } else {
                vec![path.to_path_buf()]
            };
            files
                .iter()
                .map(|f| {
                    let dir = f.parent().unwrap_or(Path::new("."));
                    let stem =
                        f.file_stem().map(|s| s.to_string_lossy().into_owned()).unwrap_or_default();
                    let map = log_map(dir, stem.trim_start_matches("scenario_"))?;
                    Ok(soe_import::import_av2_motion(f, &map)?)
                })
                .collect()
        }
        Format::Av2Sensor => {
            let dir = if path.is_dir() { path } else { path.parent().unwrap_or(Path::new(".")) };
            let map = log_map(dir, "")?;
            Ok(vec![soe_import::import_av2_sensor(
                &dir.join("annotations.feather"),
                &dir.join("city_SE3_egovehicle.feather"),
                &map,
            )?])
        }
        Format::Commonroad => {
            let files = if path.is_dir() {
                files_in(path, |n| n.ends_with(".xml"))?
            } else {
                vec![path.to_path_buf()]
            };
            files.iter().map(|f| Ok(soe_import::import_commonroad(f)?)).collect()
        }
        Format::Nuplan => bail!("nuplan imports with --db and --maps (crate::import_nuplan)"),
    }
}

pub fn run(a: &ImportArgs) -> Result<()> {
    if let Format::Nuplan = a.format {
        return crate::import_nuplan::run(&a.nuplan, &a.out);
    }
    if a.files.is_empty() {
        bail!("give the files or folders to import");
    }
    std::fs::create_dir_all(&a.out)
        .with_context(|| format!("{}: cannot create", a.out.display()))?;
    let mut n = 0;
    for p in &a.files {
        for s in import_one(a.format, p)? {
            let file = a.out.join(format!("{}.ron", s.id));
            io::save_scenario(&s, &file)?;
            let secs = (s.timestamps_us.last().copied().unwrap_or(0)
                - s.timestamps_us.first().copied().unwrap_or(0)) as f64
                * 1e-6;
            println!(
                "{}: {} agents, {:.1} s ({} history + {} iterations), {} lanes, {} connectors -> {}",
                s.id,
                s.agents.len(),
                secs,
                s.t0_index,
                s.num_iterations(),
                s.map.lanes.len(),
                s.map.lane_connectors.len(),
                file.display()
            );
            n += 1;
        }
    }
    println!("{n} scenario(s) written to {}", a.out.display());
    Ok(())
}
