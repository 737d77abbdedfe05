#![allow(clippy::unwrap_used, clippy::zombie_processes)] // test harness: a failed spawn or kill is a test failure
//! End to end: `cargo xtask pipeline --profile tiny` from nothing, killed and resumed, and
//! sharded over two "machines" then merged: all three give the same results.json bytes.

use std::path::{Path, PathBuf};
use std::process::{Command, Stdio};
use std::time::{Duration, Instant};

fn xtask() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_xtask"));
    c.env("RAYON_NUM_THREADS", "2");
    c
}

fn fresh(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("soe-pipeline-{name}-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn pipeline(out: &Path, extra: &[&str]) -> String {
    let o = xtask()
        .args(["pipeline", "--profile", "tiny", "--out"])
        .arg(out)
        .args(extra)
        .output()
        .unwrap();
    let text = String::from_utf8_lossy(&o.stdout).into_owned();
    assert!(o.status.success(), "{text}\n{}", String::from_utf8_lossy(&o.stderr));
    text
}

fn count_files(dir: &Path, pred: &dyn Fn(&Path) -> bool) -> usize {
    let Ok(rd) = std::fs::read_dir(dir) else { return 0 };
    rd.filter_map(|e| e.ok())
        .map(|e| {
            let p = e.path();
            if p.is_dir() { count_files(&p, pred) } else { usize::from(pred(&p)) }
        })
        .sum()
}

fn collect(dir: &Path, out: &mut Vec<PathBuf>, pred: &dyn Fn(&Path) -> bool) {
    let Ok(rd) = std::fs::read_dir(dir) else { return };
    for e in rd.filter_map(|e| e.ok()) {
        let p = e.path();
        if p.is_dir() {
            collect(&p, out, pred);
        } else if pred(&p) {
            out.push(p);
        }
    }
}

/// After a kill, every artefact under its final name is complete: each JSON file parses (a
/// write goes to a hidden temporary name first and is renamed when whole).
fn every_visible_file_is_whole(root: &Path) {
    let mut files = Vec::new();
    collect(root, &mut files, &|p| {
        p.extension().is_some_and(|e| e == "json")
            && !p.file_name().unwrap().to_string_lossy().starts_with('.')
    });
    assert!(!files.is_empty());
    for f in files {
        let text = std::fs::read_to_string(&f).unwrap();
        assert!(
            serde_json::from_str::<serde_json::Value>(&text).is_ok(),
            "{}: half-written after a kill",
            f.display()
        );
    }
}

/// Starts the pipeline and SIGKILLs it once `ready` holds (or it ends by itself).
fn kill_when(out: &Path, ready: &dyn Fn() -> bool) {
    let mut child = xtask()
        .args(["pipeline", "--profile", "tiny", "--out"])
        .arg(out)
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let t0 = Instant::now();
    while t0.elapsed() < Duration::from_secs(600) {
        if child.try_wait().unwrap().is_some() {
            return;
        }
        if ready() {
            child.kill().unwrap(); // SIGKILL on Unix: no destructor, no flush
            child.wait().unwrap();
            return;
        }
        std::thread::sleep(Duration::from_millis(20));
    }
    panic!("pipeline did not reach the kill point");
}

/// The text of the first element carrying `data-cell="key"` on the report's page.
fn page_cell<'a>(html: &'a str, key: &str) -> &'a str {
    let pat = format!("data-cell=\"{}\">", soe_report::page::esc(key));
    let start = html.find(&pat).unwrap_or_else(|| panic!("no cell {key}")) + pat.len();
    let end = start + html[start..].find('<').unwrap();
    &html[start..end]
}

/// The report of a pipeline run reads the results.json that run wrote, through the one schema
/// type (soe-results): every Table-1 cell, lambda and each pair's theta on the page are that
/// file's numbers, and scores.csv reads back into the same row type it was written from.
fn report_shows_what_the_run_wrote(root: &Path) {
    let r = soe_results::Results::read(&root.join("results.json")).unwrap();
    let html = std::fs::read_to_string(root.join("report/index.html")).unwrap();
    let pct = soe_report::page::pct;
    for (name, p) in &r.planners {
        for row in &p.table {
            for (k, v) in &row.scores {
                assert_eq!(page_cell(&html, &format!("t1/{name}/{}/{k}", row.kind)), pct(*v));
            }
        }
        assert_eq!(page_cell(&html, &format!("lambda/{name}")), pct(p.stats.lambda));
        for q in &p.stats.pairs {
            let key = format!("theta/{name}/{}/{}", q.a, q.b);
            assert_eq!(page_cell(&html, &key), format!("{:+.1}", q.theta * 100.0), "{key}");
        }
    }
    let rows = soe_results::read_scores(&root.join("scores.csv")).unwrap();
    assert!(!rows.is_empty() && rows.iter().all(|x| (0.0..=1.0).contains(&x.score)));
}

#[test]
fn tiny_pipeline_resumes_after_sigkill_and_shards_merge_to_the_same_bytes() {
    // 1. Uninterrupted.
    let full = fresh("full");
    let text = pipeline(&full, &[]);
    let results = std::fs::read(full.join("tiny/results.json")).unwrap();
    let r: serde_json::Value = serde_json::from_slice(&results).unwrap();
    assert_eq!(r["schema"], "soe-results");
    assert_eq!(r["version"], 1);
    for p in ["raster", "plantf"] {
        let pr = &r["planners"][p];
        assert_eq!(pr["models"].as_array().unwrap().len(), 2, "{p}");
        let m = pr["matrix"].as_array().unwrap();
        let lambda = pr["stats"]["lambda"].as_f64().unwrap();
        // lambda recomputed from the stored matrix
        let cell = |a: usize, b: usize| m[a][b].as_f64().unwrap();
        let want = (cell(0, 1) + cell(1, 0)) / 2.0 - (cell(0, 0) + cell(1, 1)) / 2.0;
        assert!((lambda - want).abs() < 1e-12, "{p}: {lambda} vs {want}");
        assert!(pr["table"].as_array().unwrap().len() >= 3);
        assert_eq!(pr["runs"][0]["epochs"].as_array().unwrap().len(), 2);
        assert!(text.contains(pr["chosen"].as_str().unwrap()), "table prints the chosen SoE");
    }
    assert_eq!(r["baselines"].as_array().unwrap().len(), 3);
    assert!(text.contains("Table 1") && text.contains("lambda = "));
    report_shows_what_the_run_wrote(&full.join("tiny"));

    // 1b. One thread, one job: the same checkpoints and results, byte for byte.
    let one = fresh("one-thread");
    let o = Command::new(env!("CARGO_BIN_EXE_xtask"))
        .env("RAYON_NUM_THREADS", "1")
        .args(["pipeline", "--profile", "tiny", "--jobs", "1", "--out"])
        .arg(&one)
        .output()
        .unwrap();
    assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
    assert!(
        std::fs::read(one.join("tiny/results.json")).unwrap() == results,
        "results.json differs between 1 and 2 threads"
    );
    let models = |r: &Path| {
        let mut v = Vec::new();
        collect(&r.join("train"), &mut v, &|p| p.ends_with("model.bpk"));
        v.sort();
        v.iter()
            .map(|p| (p.strip_prefix(r).unwrap().to_path_buf(), std::fs::read(p).unwrap()))
            .collect::<Vec<_>>()
    };
    let (m1, m2) = (models(&one.join("tiny")), models(&full.join("tiny")));
    assert!(!m1.is_empty() && m1.len() == m2.len());
    for ((p1, b1), (p2, b2)) in m1.iter().zip(&m2) {
        assert_eq!(p1, p2);
        assert!(b1 == b2, "{}: checkpoint differs between 1 and 2 threads", p1.display());
    }

    // 2. Killed during training, then during evaluation, then resumed to the end.
    let res = fresh("resume");
    let root = res.join("tiny");
    let epochs = |r: &Path| count_files(&r.join("train"), &|p| p.ends_with("meta.json"));
    let records = |r: &Path| {
        count_files(&r.join("eval"), &|p| {
            p.extension().is_some_and(|e| e == "json") && !p.to_string_lossy().contains("timings")
        })
    };
    kill_when(&res, &|| epochs(&root) >= 1);
    every_visible_file_is_whole(&root);
    let after_first = epochs(&root);
    kill_when(&res, &|| records(&root) >= 5);
    every_visible_file_is_whole(&root);
    assert!(epochs(&root) >= after_first, "finished epochs are kept");
    // A half-written temporary file as a kill inside a write leaves one: never read.
    std::fs::write(root.join("eval/.deadbeef.json.tmp1.0"), b"{\"version\": 1, \"ke").unwrap();
    // Killed while writing the results: results.json is there, scores.csv not yet.
    let o = xtask()
        .env("SOE_CRASH_AT", "results")
        .args(["pipeline", "--profile", "tiny", "--out"])
        .arg(&res)
        .output()
        .unwrap();
    assert!(!o.status.success(), "the crash point was not reached");
    assert!(root.join("results.json").is_file() && !root.join("scores.csv").exists());
    every_visible_file_is_whole(&root);
    pipeline(&res, &[]);
    let resumed = std::fs::read(root.join("results.json")).unwrap();
    assert!(resumed == results, "resumed results.json differs from the uninterrupted run's");
    assert_eq!(
        std::fs::read(root.join("scores.csv")).unwrap(),
        std::fs::read(full.join("tiny/scores.csv")).unwrap()
    );

    // 3. Two shards, merged after every round.
    let a = fresh("shard0");
    let b = fresh("shard1");
    let merged = fresh("merged");
    for round in 0..20 {
        pipeline(&a, &["--shard", "0/2"]);
        pipeline(&b, &["--shard", "1/2"]);
        let o = xtask()
            .args(["merge", "--into"])
            .arg(merged.join("tiny"))
            .arg(a.join("tiny"))
            .arg(b.join("tiny"))
            .output()
            .unwrap();
        assert!(o.status.success(), "{}", String::from_utf8_lossy(&o.stderr));
        for s in [&a, &b] {
            let o = xtask()
                .args(["merge", "--into"])
                .arg(s.join("tiny"))
                .arg(merged.join("tiny"))
                .output()
                .unwrap();
            assert!(o.status.success());
        }
        if a.join("tiny/results.json").is_file() {
            assert!(round > 0, "a shard cannot finish alone in the first round");
            break;
        }
    }
    let sharded = std::fs::read(a.join("tiny/results.json")).expect("sharded run finished");
    assert!(sharded == results, "sharded results.json differs from the unsharded run's");
    for d in [full, one, res, a, b, merged] {
        let _ = std::fs::remove_dir_all(d);
    }
}

#[test]
fn stats_reads_any_square_matrix_and_names_the_bad_place() {
    let d = fresh("stats");
    // The paper's Table 3(b): four checkpoints of one run; its text says lambda = 0.20.
    let f = d.join("m.csv");
    std::fs::write(
        &f,
        "model,m1,m2,m3,m4\nm1,89.24,90.00,89.23,89.04\nm2,89.82,89.80,89.89,89.47\n\
         m3,89.31,89.50,89.21,89.70\nm4,89.25,89.38,89.75,89.07\n",
    )
    .unwrap();
    let o = xtask().args(["stats", "--matrix"]).arg(&f).output().unwrap();
    let text = String::from_utf8_lossy(&o.stdout);
    assert!(o.status.success(), "{text}");
    assert!(text.contains("lambda = +0.1983"), "{text}");
    assert!(text.contains("best pair: (m1, m2) = 90.0000"), "{text}");
    std::fs::write(&f, "model,a,b\na,1,2\nb,3,oops\n").unwrap();
    let o = xtask().args(["stats", "--matrix"]).arg(&f).output().unwrap();
    let err = String::from_utf8_lossy(&o.stderr);
    assert!(!o.status.success());
    assert!(err.contains("m.csv") && err.contains("line 3, column 3"), "{err}");
    let _ = std::fs::remove_dir_all(d);
}

#[test]
fn the_papers_experiments_run_and_agree_with_their_matrices() {
    // Three seeds, so that ordered triples exist; every experiment switched on.
    let d = fresh("experiments");
    let cfg = d.join("three.ron");
    std::fs::write(
        &cfg,
        r#"(seeds: 3, select_split: "train-val", select_mode: "nr", period: 2, curve_seeds: 1,
            test_splits: ["val", "test"], baselines: ["log"], n_sweep: [2, 3],
            n_sweep_all_pairs: true, triples: true, same_run_ablation: true,
            selection_robustness: true, batch: 128,
            stats: (resamples: 200, permutations: 500, level: 0.95, seed: 7))"#,
    )
    .unwrap();
    let cfg_arg = cfg.to_string_lossy().into_owned();
    pipeline(&d, &["--planner", "raster", "--config", &cfg_arg]);
    let r: serde_json::Value =
        serde_json::from_slice(&std::fs::read(d.join("tiny/results.json")).unwrap()).unwrap();
    let p = &r["planners"]["raster"];
    let names: Vec<&str> =
        p["models"].as_array().unwrap().iter().map(|v| v.as_str().unwrap()).collect();
    let m = |a: usize, b: usize| p["matrix"][a][b].as_f64().unwrap();
    let idx = |n: &str| names.iter().position(|x| *x == n).unwrap();
    // Triples: all 3 * 2 * 1 orders, theta against the best of the three single models.
    let triples = p["triples"].as_array().unwrap();
    assert_eq!(triples.len(), 6);
    for t in triples {
        let e: Vec<usize> =
            t["experts"].as_array().unwrap().iter().map(|v| idx(v.as_str().unwrap())).collect();
        assert_eq!(e.len(), 3);
        assert!(e[0] != e[1] && e[1] != e[2] && e[0] != e[2]);
        let best = e.iter().map(|&i| m(i, i)).fold(f64::MIN, f64::max);
        let theta = t["theta"].as_f64().unwrap();
        assert!((theta - (t["score"].as_f64().unwrap() - best)).abs() < 1e-12);
    }
    // The sweep's n = 2 row is the matrix's chosen cell; its lambda is the matrix's lambda.
    let s2 = &p["n_sweep"][0];
    assert_eq!(s2["n"], 2);
    assert!(
        (s2["lambda"].as_f64().unwrap() - p["stats"]["lambda"].as_f64().unwrap()).abs() < 1e-12
    );
    // Robustness: the train-val choice is the best off-diagonal cell of its matrix.
    let rb = &p["robustness"];
    let tv = rb["train_val_matrix"].as_array().unwrap();
    let tvn: Vec<&str> =
        rb["train_val_names"].as_array().unwrap().iter().map(|v| v.as_str().unwrap()).collect();
    let (mut best, mut at) = (f64::MIN, (0, 0));
    for (a, row) in tv.iter().enumerate() {
        for (b, v) in row.as_array().unwrap().iter().enumerate() {
            if a != b && v.as_f64().unwrap() > best {
                (best, at) = (v.as_f64().unwrap(), (a, b));
            }
        }
    }
    assert_eq!(rb["train_val_choice"][0].as_str().unwrap(), tvn[at.0]);
    assert_eq!(rb["train_val_choice"][1].as_str().unwrap(), tvn[at.1]);
    assert!((rb["train_val_score"].as_f64().unwrap() - best).abs() < 1e-12);
    assert!(rb["val_choice"][0].is_string() && rb["test_score_val_selected"].is_f64());
    // Ablation: a square matrix over the best epochs of run 0.
    let ab = &p["ablation"];
    let k = ab["names"].as_array().unwrap().len();
    assert!(k >= 2 && ab["matrix"].as_array().unwrap().len() == k);
    assert!(
        ab["names"]
            .as_array()
            .unwrap()
            .iter()
            .all(|n| n.as_str().unwrap().starts_with("raster-s0e"))
    );
    let _ = std::fs::remove_dir_all(d);
}

#[test]
fn dagger_fine_tunes_the_selected_experts_and_reports_them_on_their_own_rows() {
    let d = fresh("dagger");
    let cfg = d.join("two.ron");
    std::fs::write(
        &cfg,
        r#"(seeds: 2, select_split: "train-val", select_mode: "nr", period: 2, curve_seeds: 0,
            test_splits: ["val"], baselines: ["log"], n_sweep: [2],
            n_sweep_all_pairs: false, triples: false, same_run_ablation: false,
            selection_robustness: false, batch: 128,
            stats: (resamples: 200, permutations: 500, level: 0.95, seed: 7))"#,
    )
    .unwrap();
    let cfg_arg = cfg.to_string_lossy().into_owned();
    let args = ["--planner", "raster", "--config", &cfg_arg, "--with", "dagger"];
    pipeline(&d, &args);
    let results = d.join("tiny/results.json");
    let first = std::fs::read(&results).unwrap();
    let r: serde_json::Value = serde_json::from_slice(&first).unwrap();
    assert_eq!(r["config"]["dagger"], true);
    let plain = &r["planners"]["raster"];
    let agg = &r["planners"]["raster-dagger"];
    // One round of two fine-tuning epochs (the tiny profile's defaults) per selected expert.
    let runs = agg["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 2);
    for (run, base) in runs.iter().zip(plain["runs"].as_array().unwrap()) {
        assert_eq!(run["seed"], base["seed"]);
        assert_eq!(run["epochs"].as_array().unwrap().len(), 2);
        assert!(run["best"].as_str().unwrap().starts_with("raster-dagger-s"));
    }
    assert!(agg["stats"]["lambda"].is_f64() && agg["chosen"].is_string());
    // The driven states were labelled and kept, and the fine-tuned weights are new.
    let mut visited = Vec::new();
    collect(&d.join("tiny/train"), &mut visited, &|p| p.ends_with("round-1/visited.json"));
    assert_eq!(visited.len(), 2, "{visited:?}");
    for v in &visited {
        let f: serde_json::Value = serde_json::from_slice(&std::fs::read(v).unwrap()).unwrap();
        assert!(!f["states"].as_array().unwrap().is_empty(), "{}", v.display());
        let round = v.parent().unwrap();
        let seed_dir = round.parent().unwrap().parent().unwrap();
        let tuned = std::fs::read(round.join("epoch-001/model.bpk")).unwrap();
        let mut starts = Vec::new();
        collect(seed_dir, &mut starts, &|p| {
            let inside = p.strip_prefix(seed_dir).unwrap().to_string_lossy().into_owned();
            p.ends_with("model.bpk") && !inside.contains("dagger-")
        });
        assert!(!starts.is_empty());
        assert!(starts.iter().all(|s| std::fs::read(s).unwrap() != tuned));
    }
    // A second run finds everything done and writes the same bytes.
    pipeline(&d, &args);
    assert_eq!(std::fs::read(&results).unwrap(), first);
    // The PDM teacher (`teacher: pdm` in the profile's `dagger` entry): the plain runs are
    // reused, the aggregation is new (its own key), and every state carries the teacher's
    // 8 s plan.
    let tiny =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../data/train/tiny.ron"))
            .unwrap();
    let end = tiny.rfind(')').unwrap();
    let pdm = d.join("pdm.ron");
    let entry = "dagger: (rounds: 1, epochs: 2, lr: 0.0005, every: 3, max_offset: 4.0, \
                 max_heading: 0.8, recovery_steps: 20, teacher: pdm)";
    std::fs::write(&pdm, format!("{}    {entry},\n)\n", &tiny[..end])).unwrap();
    let pdm_arg = pdm.to_string_lossy().into_owned();
    pipeline(&d, &[&args[..], &["--train-config", &pdm_arg]].concat());
    let r2: serde_json::Value = serde_json::from_slice(&std::fs::read(&results).unwrap()).unwrap();
    assert_eq!(r2["planners"]["raster"], r["planners"]["raster"], "the plain runs moved");
    let mut all = Vec::new();
    collect(&d.join("tiny/train"), &mut all, &|p| p.ends_with("round-1/visited.json"));
    let taught: Vec<_> = all.iter().filter(|p| !visited.contains(p)).collect();
    assert_eq!(taught.len(), 2, "{all:?}");
    for v in taught {
        let f: serde_json::Value = serde_json::from_slice(&std::fs::read(v).unwrap()).unwrap();
        let states = f["states"].as_array().unwrap();
        assert!(!states.is_empty(), "{}", v.display());
        assert!(states.iter().all(|s| s["target"].as_array().is_some_and(|t| t.len() == 240)));
    }
    let _ = std::fs::remove_dir_all(d);
}
