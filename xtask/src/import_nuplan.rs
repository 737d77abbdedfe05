//! `cargo xtask import nuplan --db FILE_OR_DIR --maps DIR [--types ...] [--tokens FILE] --out
//! DIR`: every scenario the devkit would find in the log DBs (optionally filtered by types and by
//! a scenario-filter YAML such as tuplan_garage's `val14_split.yaml`), one scenario file each,
//! with a progress bar and the counts imported and skipped (and why).

use anyhow::{Context, Result, bail};
use clap::Args;
use indicatif::{ProgressBar, ProgressStyle};
use soe_import::nuplan::{MapCache, NuplanLog, NuplanOptions, Skip, read_scenario_filter};
use std::collections::BTreeMap;
use std::path::{Path, PathBuf};

#[derive(Args, Debug, Default)]
pub struct NuplanArgs {
    /// nuPlan: a log DB (`<log>.db`) or a folder of them (e.g. nuplan-v1.1/splits/mini).
    #[arg(long)]
    pub db: Option<PathBuf>,
    /// nuPlan: the maps root (`nuplan-maps-v1.0.json` and `<location>/<version>/map.gpkg`).
    #[arg(long)]
    pub maps: Option<PathBuf>,
    /// nuPlan: scenario types to keep (comma-separated; the devkit's tag names).
    #[arg(long, value_delimiter = ',')]
    pub types: Vec<String>,
    /// nuPlan: a scenario-filter YAML (devkit layout: `scenario_tokens`, `scenario_types`,
    /// `log_names`, `map_names`, `remove_invalid_goals`).
    #[arg(long)]
    pub tokens: Option<PathBuf>,
    /// nuPlan: crop radius around the expert's positions, m.
    #[arg(long, default_value_t = soe_import::nuplan::CROP_RADIUS_M)]
    pub radius: f64,
    /// nuPlan: keep the city's UTM coordinates instead of a whole-kilometre local origin.
    #[arg(long)]
    pub utm: bool,
    /// nuPlan: keep scenes whose goal is NULL (the devkit's remove_invalid_goals = false).
    #[arg(long)]
    pub invalid_goals: bool,
}

/// The `.db` files of a file or folder, sorted.
fn dbs(path: &Path) -> Result<Vec<PathBuf>> {
    if !path.is_dir() {
        return Ok(vec![path.to_path_buf()]);
    }
    let mut v: Vec<PathBuf> = std::fs::read_dir(path)
        .with_context(|| format!("{}: cannot read", path.display()))?
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|e| e == "db"))
        .collect();
    v.sort();
    Ok(v)
}

pub fn run(a: &NuplanArgs, out: &Path) -> Result<()> {
    let (Some(db), Some(maps)) = (&a.db, &a.maps) else {
        bail!("import nuplan needs --db FILE_OR_DIR and --maps DIR");
    };
    let t = std::time::Instant::now();
    let mut opts =
        NuplanOptions { crop_radius_m: a.radius, keep_utm: a.utm, ..NuplanOptions::default() };
    opts.filter.include_invalid_goals = a.invalid_goals;
    let mut files = dbs(db)?;
    if let Some(f) = &a.tokens {
        let filter = read_scenario_filter(f)?;
        opts.filter.tokens = filter.scenario_tokens;
        opts.filter.types = filter.scenario_types;
        opts.filter.map_names = filter.map_names;
        if let Some(rig) = filter.remove_invalid_goals {
            opts.filter.include_invalid_goals = !rig;
        }
        if let Some(names) = filter.log_names {
            files.retain(|p| p.file_stem().is_some_and(|s| names.iter().any(|n| s == n.as_str())));
        }
    }
    if !a.types.is_empty() {
        opts.filter.types = Some(a.types.clone());
    }
    std::fs::create_dir_all(out).with_context(|| format!("{}: cannot create", out.display()))?;
    // Discovery first, so that the bar knows the total.
    let mut logs = Vec::new();
    let mut skipped: BTreeMap<String, usize> = BTreeMap::new();
    let mut first_reason: BTreeMap<String, String> = BTreeMap::new();
    let mut skip = |class: &str, why: String, n: usize| {
        *skipped.entry(class.to_string()).or_default() += n;
        first_reason.entry(class.to_string()).or_insert(why);
    };
    for f in &files {
        match NuplanLog::open(f, &opts) {
            Ok(l) => logs.push(l),
            Err(e) => skip("log DB unreadable", e.to_string(), 1),
        }
    }
    let total: usize = logs.iter().map(|l| l.scenarios.len()).sum();
    println!("{} log DB(s), {total} scenario(s) found", logs.len());
    let bar = ProgressBar::new(total as u64);
    bar.set_style(
        ProgressStyle::with_template("{prefix} [{bar:30}] {pos}/{len} {elapsed} {msg}")
            .unwrap_or_else(|_| ProgressStyle::default_bar()),
    );
    bar.set_prefix("import nuplan");
    let mut cache = MapCache::default();
    let (mut imported, mut repaired) = (0usize, 0usize);
    for log in &logs {
        bar.set_message(log.name.clone());
        let map = match cache.get(maps, &log.map_name, &opts) {
            Ok(m) => m,
            Err(e) => {
                skip("map unreadable", e.to_string(), log.scenarios.len());
                bar.inc(log.scenarios.len() as u64);
                continue;
            }
        };
        for row in &log.scenarios {
            match log.import(row, &map, &opts) {
                Ok(imp) => {
                    let file = out.join(format!("{}.ron", imp.scenario.id));
                    soe_scenario::io::save_scenario(&imp.scenario, &file)?;
                    if imp.route_repair.changed() {
                        repaired += 1;
                        bar.println(format!(
                            "{}: route repaired: {:?}",
                            imp.scenario.id, imp.route_repair
                        ));
                    }
                    imported += 1;
                }
                Err(e) => {
                    let class = e.class();
                    if !matches!(e, Skip::TooShort { .. }) {
                        bar.println(format!("skipped {e}"));
                    }
                    skip(class, e.to_string(), 1);
                }
            }
            bar.inc(1);
        }
    }
    bar.finish_and_clear();
    println!(
        "imported {imported} scenario(s) to {} in {:.1} s ({repaired} with a repaired route); skipped {}",
        out.display(),
        t.elapsed().as_secs_f64(),
        skipped.values().sum::<usize>()
    );
    for (class, n) in &skipped {
        println!(
            "  skipped {n}: {class} (first: {})",
            first_reason.get(class).map_or("", |s| s.as_str())
        );
    }
    Ok(())
}
