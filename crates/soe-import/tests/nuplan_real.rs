//! Opt-in: the real nuPlan data, when `NUPLAN_DATA_ROOT` and `NUPLAN_MAPS_ROOT` are set (the
//! devkit's variables). `NUPLAN_DB` names one DB or a folder (default
//! `$NUPLAN_DATA_ROOT/nuplan-v1.1/splits/mini`); `NUPLAN_MAX_SCENARIOS` caps the count (200).
//! Imports every scenario found, prints counts, skip reasons and the time, and runs log replay
//! in both modes on the imported ones. Without the variables it says so and passes.
#![cfg(feature = "nuplan")]
#![allow(clippy::unwrap_used, clippy::expect_used)]
mod common;

use soe_import::nuplan::{MapCache, NuplanLog, NuplanOptions};
use soe_scenario::AgentMode;
use std::collections::BTreeMap;
use std::path::PathBuf;

#[test]
fn real_nuplan_logs_import_and_replay() {
    let (Ok(data), Ok(maps)) =
        (std::env::var("NUPLAN_DATA_ROOT"), std::env::var("NUPLAN_MAPS_ROOT"))
    else {
        println!("NUPLAN_DATA_ROOT / NUPLAN_MAPS_ROOT not set: the real-data test is skipped");
        return;
    };
    let db = std::env::var("NUPLAN_DB")
        .map(PathBuf::from)
        .unwrap_or_else(|_| PathBuf::from(&data).join("nuplan-v1.1/splits/mini"));
    let cap: usize =
        std::env::var("NUPLAN_MAX_SCENARIOS").ok().and_then(|v| v.parse().ok()).unwrap_or(200);
    let mut files: Vec<PathBuf> = if db.is_dir() {
        std::fs::read_dir(&db)
            .unwrap()
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| p.extension().is_some_and(|e| e == "db"))
            .collect()
    } else {
        vec![db.clone()]
    };
    files.sort();
    assert!(!files.is_empty(), "no .db under {}", db.display());
    let opts = NuplanOptions::default();
    let mut cache = MapCache::default();
    let t = std::time::Instant::now();
    let (mut found, mut imported) = (0usize, Vec::new());
    let mut skipped: BTreeMap<&'static str, usize> = BTreeMap::new();
    'logs: for f in &files {
        let log = NuplanLog::open(f, &opts).unwrap_or_else(|e| panic!("{e}"));
        found += log.scenarios.len();
        let map = cache
            .get(std::path::Path::new(&maps), &log.map_name, &opts)
            .unwrap_or_else(|e| panic!("{e}"));
        for row in &log.scenarios {
            match log.import(row, &map, &opts) {
                Ok(i) => imported.push(i.scenario),
                Err(e) => {
                    println!("skipped {e}");
                    *skipped.entry(e.class()).or_default() += 1;
                }
            }
            if imported.len() >= cap {
                break 'logs;
            }
        }
    }
    let secs = t.elapsed().as_secs_f64();
    println!(
        "{} DB(s), {found} scenarios found, {} imported in {secs:.1} s, skipped {skipped:?}",
        files.len(),
        imported.len()
    );
    assert!(!imported.is_empty(), "nothing imported");
    for mode in [AgentMode::NonReactive, AgentMode::Reactive] {
        let scores: Vec<f64> = imported.iter().map(|s| common::run(s, "log", mode).score).collect();
        let mean = scores.iter().sum::<f64>() / scores.len() as f64;
        println!("log replay {}: mean CLS {mean:.4} over {}", mode.short(), scores.len());
    }
}
