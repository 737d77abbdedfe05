#![allow(clippy::unwrap_used, clippy::expect_used)] // test harness: a failure is a test failure
//! One build of the dependencies for the README's two commands: `cargo xtask pipeline` (cargo
//! resolves the features of xtask's dependencies alone) and `cargo xtask test` (`cargo test
//! --workspace --release`: every member and its dev-dependencies). Cargo compiles a crate once
//! per feature set, so every crate both build must get the same features in both resolutions;
//! otherwise Burn's stack is compiled twice (xtask/Cargo.toml lists the features this needs).

use std::collections::BTreeMap;
use std::path::Path;
use std::process::Command;

/// `cargo tree` of `selection` as `name version` -> features.
fn features(selection: &[&str]) -> BTreeMap<String, String> {
    let root = Path::new(env!("CARGO_MANIFEST_DIR")).join("..");
    let out = Command::new(env!("CARGO"))
        .current_dir(&root)
        .args(["tree", "--locked", "--prefix", "none", "--format", "{p}|{f}"])
        .args(selection)
        .output()
        .expect("cargo tree runs");
    assert!(out.status.success(), "cargo tree failed: {}", String::from_utf8_lossy(&out.stderr));
    let mut map = BTreeMap::new();
    for line in String::from_utf8_lossy(&out.stdout).lines() {
        let Some((pkg, feats)) = line.split_once('|') else { continue };
        // `name vX (path)` of our crates: the path is the same in both.
        let pkg: String = pkg.split_whitespace().take(2).collect::<Vec<_>>().join(" ");
        let feats = feats.trim_end_matches(" (*)").trim().to_string();
        if let Some(old) = map.insert(pkg.clone(), feats.clone()) {
            assert_eq!(old, feats, "{pkg}: two feature sets in one resolution");
        }
    }
    map
}

#[test]
fn pipeline_and_workspace_tests_resolve_the_same_features() {
    let pipeline = features(&["-p", "xtask", "--edges", "normal,build"]);
    let tests = features(&["--workspace", "--edges", "normal,build,dev"]);
    assert!(pipeline.len() > 100, "cargo tree printed too little: {pipeline:?}");
    assert!(pipeline.keys().any(|k| k.starts_with("burn ")), "no burn in {pipeline:?}");
    let differ: Vec<String> = pipeline
        .iter()
        .filter_map(|(pkg, f)| {
            let t = tests.get(pkg)?;
            (t != f).then(|| format!("{pkg}: `cargo xtask` [{f}], `cargo test --workspace` [{t}]"))
        })
        .collect();
    assert!(
        differ.is_empty(),
        "these crates would be compiled twice (add the missing features to xtask/Cargo.toml):\n{}",
        differ.join("\n")
    );
}
