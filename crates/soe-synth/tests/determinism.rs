//! Same config, same bytes: two runs and two thread counts write identical files and
//! manifests, and the in-memory split equals the files.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use soe_scenario::ScenarioType;
use soe_synth::{FamilyCounts, Split, SynthConfig, generate, generate_split};
use std::path::{Path, PathBuf};

fn small() -> SynthConfig {
    let mut cfg = SynthConfig::profile("tiny").unwrap();
    let mut counts = FamilyCounts::uniform(0);
    for t in [
        ScenarioType::ChangingLane,
        ScenarioType::StartingLeftTurn,
        ScenarioType::WaitingForPedestrianToCross,
    ] {
        counts.overrides.insert(t.name().to_string(), 1);
    }
    cfg.splits.train = counts.clone();
    cfg.splits.train_val = FamilyCounts::uniform(0);
    cfg.splits.val = FamilyCounts::uniform(0);
    cfg.splits.test = counts;
    cfg
}

fn temp_dir(tag: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("soe-synth-{tag}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    d
}

fn files(dir: &Path) -> Vec<(String, Vec<u8>)> {
    let mut out = Vec::new();
    for split in Split::ALL {
        let d = dir.join(split.name());
        let mut names: Vec<_> = std::fs::read_dir(&d).unwrap().map(|e| e.unwrap().path()).collect();
        names.sort();
        for p in names {
            out.push((
                p.file_name().unwrap().to_string_lossy().into_owned(),
                std::fs::read(&p).unwrap(),
            ));
        }
    }
    out
}

fn run_in_pool(threads: usize, cfg: &SynthConfig, out: &Path) -> soe_synth::Manifest {
    let pool = rayon::ThreadPoolBuilder::new().num_threads(threads).build().unwrap();
    pool.install(|| generate(cfg, out).unwrap())
}

#[test]
fn bytes_do_not_depend_on_runs_or_threads() {
    let cfg = small();
    let (a, b) = (temp_dir("one"), temp_dir("two"));
    let ma = run_in_pool(1, &cfg, &a);
    let mb = run_in_pool(2, &cfg, &b);
    assert_eq!(ma, mb);
    assert_eq!(ma.files.len(), 6);
    let (fa, fb) = (files(&a), files(&b));
    assert_eq!(fa.len(), 6);
    assert!(fa == fb, "files differ between 1 and 2 threads");
    // A second run into the same folder rewrites the same bytes.
    let mc = run_in_pool(2, &cfg, &a);
    assert_eq!(ma.content_hash, mc.content_hash);
    assert!(files(&a) == fa);
    // The manifest is on disk and parses back.
    let text = std::fs::read_to_string(a.join("manifest.json")).unwrap();
    let back: soe_synth::Manifest = serde_json::from_str(&text).unwrap();
    assert_eq!(back, ma);
    assert_eq!(back.counts["test"]["changing_lane"], 1);
    // The in-memory split is what was written.
    let test = generate_split(&cfg, Split::Test).unwrap();
    for s in &test {
        let text = soe_scenario::io::to_ron_string(s).unwrap();
        let on_disk = std::fs::read(a.join("test").join(format!("{}.ron", s.id))).unwrap();
        assert!(text.as_bytes() == on_disk.as_slice(), "{}", s.id);
        // And it loads back through the validating reader.
        soe_scenario::io::load_scenario(&a.join("test").join(format!("{}.ron", s.id))).unwrap();
    }
    // A different seed changes the content.
    let mut other = cfg.clone();
    other.seed += 1;
    let md = run_in_pool(2, &other, &temp_dir("three"));
    assert_ne!(md.content_hash, ma.content_hash);
    for d in [a, b, temp_dir("three")] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn the_test_split_is_shifted() {
    let cfg = small();
    let train = generate_split(&cfg, Split::Train).unwrap();
    let test = generate_split(&cfg, Split::Test).unwrap();
    // Road limits come from the 30..80 km/h grid; the test shift adds 3 m/s, which moves
    // every limit off that grid.
    let delta = cfg.test_shift.speed_limit_delta;
    let grid = [8.33, 11.11, 13.89, 16.67, 19.44, 22.22];
    let shifted = |v: f64| grid.iter().any(|b| (b + delta - v).abs() < 1e-6);
    let limits = |s: &soe_scenario::Scenario| -> Vec<f64> {
        s.map.lanes.iter().filter_map(|l| l.speed_limit).collect()
    };
    assert!(test.iter().all(|s| limits(s).into_iter().any(shifted)));
    assert!(train.iter().all(|s| !limits(s).into_iter().any(shifted)));
    // Narrower lanes too.
    let widest = |s: &[soe_scenario::Scenario]| {
        s.iter()
            .flat_map(|x| {
                x.map.lanes.iter().map(|l| l.left_boundary[0].distance(l.right_boundary[0]))
            })
            .fold(0.0, f64::max)
    };
    assert!(widest(&test) <= 3.8 + cfg.test_shift.lane_width_delta + 1e-3);
}
