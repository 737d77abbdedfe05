//! The architecture's rules as tests (rust-analyzer's `tidy`): which workspace crate may depend
//! on which (docs/architecture.md, checked against `cargo metadata`), that every library crate
//! documents itself and denies missing docs, and that no source file grows past 600 lines
//! without a comment saying why. Each checker is also run on a planted violation, so a rule
//! that stopped looking would fail here.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};

/// The workspace crates each library may depend on (normal dependencies; tests may use more),
/// and the crates allowed a direct Burn dependency.
const ALLOWED: &[(&str, &[&str])] = &[
    ("soe-scenario", &[]),
    ("soe-sim", &["soe-scenario"]),
    ("soe-metrics", &["soe-scenario"]),
    ("soe-planners", &["soe-scenario", "soe-sim", "soe-metrics"]),
    ("soe-features", &["soe-scenario"]),
    ("soe-models", &["soe-scenario", "soe-sim", "soe-features"]),
    ("soe-synth", &["soe-scenario", "soe-sim", "soe-planners"]),
    ("soe-compose", &["soe-scenario", "soe-sim", "soe-metrics"]),
    ("soe-eval", &["soe-scenario", "soe-sim", "soe-metrics"]),
    ("soe-import", &["soe-scenario"]),
    ("soe-report", &["soe-scenario"]),
];
const BURN_ALLOWED: &[&str] = &["soe-models"];
const LONG_FILE_LINES: usize = 600;
/// What a file over the limit must carry, followed by its reason.
const LONG_FILE_MARK: &str = "// tidy: long file:";

fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

/// Normal (non-dev) dependencies of each workspace package, from `cargo metadata`.
fn dependency_edges() -> BTreeMap<String, BTreeSet<String>> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    let out = std::process::Command::new(cargo)
        .args(["metadata", "--format-version", "1", "--no-deps", "--offline"])
        .current_dir(workspace_root())
        .output()
        .expect("cargo metadata");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let m: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let mut edges = BTreeMap::new();
    for p in m["packages"].as_array().unwrap() {
        let deps = p["dependencies"]
            .as_array()
            .unwrap()
            .iter()
            .filter(|d| d["kind"].is_null() || d["kind"] == "build")
            .map(|d| d["name"].as_str().unwrap().to_string())
            .collect();
        edges.insert(p["name"].as_str().unwrap().to_string(), deps);
    }
    edges
}

/// Every edge the rules forbid, as "crate -> dependency (why)".
fn edge_violations(edges: &BTreeMap<String, BTreeSet<String>>) -> Vec<String> {
    let allowed: BTreeMap<&str, &[&str]> = ALLOWED.iter().copied().collect();
    let mut bad = Vec::new();
    for (krate, deps) in edges {
        for dep in deps {
            if dep == "xtask" {
                bad.push(format!("{krate} -> xtask (nothing depends on the binary)"));
            }
            if dep == "burn" && !BURN_ALLOWED.contains(&krate.as_str()) {
                bad.push(format!("{krate} -> burn (only soe-models depends on Burn)"));
            }
            if let Some(ok) = allowed.get(krate.as_str())
                && dep.starts_with("soe-")
                && !ok.contains(&dep.as_str())
            {
                bad.push(format!("{krate} -> {dep} (not an edge of docs/architecture.md)"));
            }
        }
        if krate.starts_with("soe-") && krate != "soe-e2e" && !allowed.contains_key(krate.as_str())
        {
            bad.push(format!("{krate}: a library crate without rules here"));
        }
    }
    bad
}

#[test]
fn crates_depend_only_along_the_architecture_edges() {
    let edges = dependency_edges();
    assert!(edges.contains_key("soe-metrics") && edges.contains_key("xtask"));
    let bad = edge_violations(&edges);
    assert!(bad.is_empty(), "{}", bad.join("\n"));
    // A planted violation of each rule is caught.
    let mut planted = edges.clone();
    planted.get_mut("soe-metrics").unwrap().insert("soe-sim".into());
    planted.get_mut("soe-report").unwrap().insert("burn".into());
    planted.get_mut("soe-eval").unwrap().insert("xtask".into());
    let caught = edge_violations(&planted);
    assert_eq!(
        caught,
        [
            "soe-eval -> xtask (nothing depends on the binary)",
            "soe-metrics -> soe-sim (not an edge of docs/architecture.md)",
            "soe-report -> burn (only soe-models depends on Burn)",
        ]
    );
}

/// Library crates whose lib.rs lacks a crate doc or `#![deny(missing_docs)]`.
fn undocumented(libs: &[(String, String)]) -> Vec<String> {
    libs.iter()
        .filter(|(_, src)| {
            let first = src.lines().find(|l| !l.trim().is_empty()).unwrap_or("");
            !first.starts_with("//!") || !src.contains("#![deny(missing_docs)]")
        })
        .map(|(name, _)| name.clone())
        .collect()
}

#[test]
fn every_library_crate_documents_itself() {
    let root = workspace_root();
    let mut libs = Vec::new();
    for entry in std::fs::read_dir(root.join("crates")).unwrap() {
        let lib = entry.unwrap().path().join("src").join("lib.rs");
        if lib.is_file() {
            libs.push((lib.display().to_string(), std::fs::read_to_string(&lib).unwrap()));
        }
    }
    assert!(libs.len() >= 10, "{} library crates", libs.len());
    let bad = undocumented(&libs);
    assert!(bad.is_empty(), "no crate doc or no #![deny(missing_docs)]: {bad:?}");
    let planted = vec![("planted".to_string(), "#![deny(missing_docs)]\npub fn f() {}".into())];
    assert_eq!(undocumented(&planted), ["planted"]);
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    for entry in std::fs::read_dir(dir).unwrap() {
        let p = entry.unwrap().path();
        let name = p.file_name().unwrap().to_string_lossy().into_owned();
        if p.is_dir() && name != "target" && !name.starts_with('.') {
            rust_files(&p, out);
        } else if name.ends_with(".rs") {
            out.push(p);
        }
    }
}

/// Files over the limit without the mark and a reason after it.
fn long_files(files: &[(String, String)]) -> Vec<String> {
    files
        .iter()
        .filter(|(_, src)| {
            src.lines().count() > LONG_FILE_LINES
                && !src.lines().any(|l| {
                    l.trim_start()
                        .strip_prefix(LONG_FILE_MARK)
                        .is_some_and(|why| why.trim().len() > 10)
                })
        })
        .map(|(name, src)| format!("{name}: {} lines", src.lines().count()))
        .collect()
}

#[test]
fn no_source_file_is_over_600_lines_without_saying_why() {
    let root = workspace_root();
    let mut paths = Vec::new();
    for dir in ["crates", "xtask", "tests"] {
        rust_files(&root.join(dir), &mut paths);
    }
    assert!(paths.len() > 100, "{} files", paths.len());
    let files: Vec<_> = paths
        .iter()
        .map(|p| (p.display().to_string(), std::fs::read_to_string(p).unwrap()))
        .collect();
    let bad = long_files(&files);
    assert!(bad.is_empty(), "split these or say why ({LONG_FILE_MARK} ...): {bad:?}");
    let long = "fn f() {}\n".repeat(LONG_FILE_LINES + 1);
    let excused =
        format!("{LONG_FILE_MARK} one table of 700 constants, read top to bottom\n{long}");
    let planted = vec![("planted.rs".to_string(), long), ("excused.rs".to_string(), excused)];
    assert_eq!(long_files(&planted), ["planted.rs: 601 lines"]);
}
