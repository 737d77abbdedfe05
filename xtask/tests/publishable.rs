//! Every library crate can be published on its own: its internal dependencies carry a version,
//! nothing it compiles in is read from outside its own folder, and `cargo package --list` is
//! clean and leaves the repository's test data out. Each checker also runs on a planted
//! violation.
#![allow(clippy::unwrap_used, clippy::expect_used)]

use std::path::{Component, Path, PathBuf};
use std::process::Command;

fn workspace_root() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).parent().unwrap().to_path_buf()
}

fn cargo() -> Command {
    let mut c = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()));
    c.current_dir(workspace_root());
    c
}

/// `cargo metadata --no-deps` of the workspace.
fn metadata() -> serde_json::Value {
    let out = cargo()
        .args(["metadata", "--format-version", "1", "--no-deps", "--offline"])
        .output()
        .expect("cargo metadata");
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

/// The library crates: workspace packages under `crates/`.
fn library_crates(meta: &serde_json::Value) -> Vec<(String, PathBuf)> {
    let root = workspace_root().join("crates");
    meta["packages"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|p| {
            let dir = Path::new(p["manifest_path"].as_str()?).parent()?.to_path_buf();
            dir.starts_with(&root).then(|| (p["name"].as_str().unwrap().to_string(), dir))
        })
        .collect()
}

/// Internal (path) dependencies without a version requirement: `crate -> dependency`.
fn unversioned_path_deps(meta: &serde_json::Value) -> Vec<String> {
    let mut bad = Vec::new();
    for p in meta["packages"].as_array().unwrap() {
        let name = p["name"].as_str().unwrap();
        if name == "xtask" || name == "soe-e2e" {
            continue; // never published
        }
        for d in p["dependencies"].as_array().unwrap() {
            let kind = d["kind"].as_str().unwrap_or("normal");
            if d.get("path").is_some_and(|v| !v.is_null()) && kind != "dev" && d["req"] == "*" {
                bad.push(format!("{name} -> {}", d["name"].as_str().unwrap()));
            }
        }
    }
    bad
}

/// `include_str!`/`include_bytes!` paths of `text` (a file in `file_dir`) that leave `crate_dir`.
fn includes_outside(text: &str, file_dir: &Path, crate_dir: &Path) -> Vec<String> {
    let mut bad = Vec::new();
    for mac in ["include_str!(\"", "include_bytes!(\""] {
        for (at, _) in text.match_indices(mac) {
            let rest = &text[at + mac.len()..];
            let Some(end) = rest.find('"') else { continue };
            let rel = &rest[..end];
            let mut p = file_dir.to_path_buf();
            for c in Path::new(rel).components() {
                match c {
                    Component::ParentDir => {
                        p.pop();
                    }
                    Component::Normal(n) => p.push(n),
                    _ => {}
                }
            }
            if !p.starts_with(crate_dir) {
                bad.push(rel.to_string());
            }
        }
    }
    bad
}

fn rust_files(dir: &Path, out: &mut Vec<PathBuf>) {
    let Ok(entries) = std::fs::read_dir(dir) else { return };
    for e in entries.flatten() {
        let p = e.path();
        if p.is_dir() {
            rust_files(&p, out);
        } else if p.extension().is_some_and(|x| x == "rs") {
            out.push(p);
        }
    }
}

#[test]
fn internal_dependencies_carry_versions() {
    let meta = metadata();
    let bad = unversioned_path_deps(&meta);
    assert!(bad.is_empty(), "path dependencies without a version (add version = ...): {bad:?}");
    let planted = serde_json::json!({"packages": [{"name": "soe-x", "dependencies": [
        {"name": "soe-y", "path": "/w/crates/soe-y", "req": "*", "kind": null},
        {"name": "soe-z", "path": "/w/crates/soe-z", "req": "^0.1.0", "kind": null}]}]});
    assert_eq!(unversioned_path_deps(&planted), vec!["soe-x -> soe-y"]);
}

#[test]
fn nothing_compiled_in_comes_from_outside_the_crate() {
    let meta = metadata();
    let mut bad = Vec::new();
    for (name, dir) in library_crates(&meta) {
        let mut files = Vec::new();
        rust_files(&dir.join("src"), &mut files);
        for f in files {
            let text = std::fs::read_to_string(&f).unwrap();
            for rel in includes_outside(&text, f.parent().unwrap(), &dir) {
                bad.push(format!("{name}: {} includes {rel}", f.display()));
            }
        }
    }
    assert!(bad.is_empty(), "{bad:#?}");
    let c = Path::new("/w/crates/soe-x");
    let planted = r#"include_str!("../profiles/a.ron"); include_bytes!("../../../data/b.ron")"#;
    assert_eq!(includes_outside(planted, &c.join("src"), c), vec!["../../../data/b.ron"]);
}

#[test]
fn every_library_crate_packages_cleanly_without_test_data() {
    let meta = metadata();
    let crates = library_crates(&meta);
    assert!(crates.len() >= 10, "{crates:?}");
    for (name, _) in crates {
        let out = cargo()
            .args(["package", "--list", "--allow-dirty", "--offline", "-p", &name])
            .output()
            .unwrap();
        let (stdout, stderr) =
            (String::from_utf8_lossy(&out.stdout), String::from_utf8_lossy(&out.stderr));
        assert!(out.status.success(), "{name}: {stderr}");
        assert!(!stderr.contains("warning"), "{name}: {stderr}");
        assert!(stdout.lines().any(|l| l == "src/lib.rs"), "{name}: {stdout}");
        let data: Vec<&str> = stdout.lines().filter(|l| l.starts_with("tests/data/")).collect();
        assert!(data.is_empty(), "{name} would publish test data: {data:?}");
    }
}
