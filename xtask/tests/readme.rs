#![allow(clippy::unwrap_used, clippy::expect_used)] // test harness: a failure is a test failure
//! Every command in the README's `sh` blocks runs as written, so that the README cannot drift.
//!
//! They run in order in a scratch folder that sees the repository's `crates/` (for the
//! committed input files), with two substitutions that keep the test short: the default
//! profile becomes the tiny one (`cargo xtask pipeline` gets `--profile tiny`, `runs/default/`
//! becomes `runs/tiny/`), and commands that would run this test again or take minutes
//! (`cargo xtask test`, `cargo xtask ci`, `cargo test`, `cargo xtask bench --torch`, `cargo
//! bench`) are checked without running: `--help` for xtask's, `cargo metadata` for cargo's
//! own (the package and bench target must exist). `.ci/run` must call the README's test
//! command.

use std::path::{Path, PathBuf};
use std::process::Command;

fn repo() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("..").canonicalize().unwrap()
}

/// The lines of the README's `sh` blocks, comments cut, split at `;`.
fn readme_commands() -> Vec<String> {
    let text = std::fs::read_to_string(repo().join("README.md")).unwrap();
    let mut out = Vec::new();
    let mut in_sh = false;
    for line in text.lines() {
        let t = line.trim();
        if t.starts_with("```") {
            in_sh = !in_sh && t == "```sh";
            continue;
        }
        if !in_sh {
            continue;
        }
        let code = t.split(" #").next().unwrap_or("").trim();
        if code.starts_with('#') {
            continue;
        }
        out.extend(code.split(';').map(str::trim).filter(|c| !c.is_empty()).map(String::from));
    }
    out
}

/// `A=1 prog args` -> (env, words).
fn words(cmd: &str) -> (Vec<(String, String)>, Vec<String>) {
    let mut env = Vec::new();
    let mut w: Vec<String> = Vec::new();
    for tok in cmd.split_whitespace() {
        match tok.split_once('=') {
            Some((k, v))
                if w.is_empty() && k.chars().all(|c| c.is_ascii_uppercase() || c == '_') =>
            {
                env.push((k.to_string(), v.to_string()))
            }
            _ => w.push(tok.to_string()),
        }
    }
    (env, w)
}

/// The tiny-profile form of an xtask command line (see the module docs).
fn on_tiny(args: &[String]) -> Vec<String> {
    let mut a: Vec<String> = args
        .iter()
        .map(|s| s.replace("runs/default/", "runs/tiny/"))
        .map(|s| if s == "default" { "tiny".into() } else { s })
        .collect();
    if a.first().is_some_and(|s| s == "pipeline") && !a.iter().any(|s| s == "--profile") {
        a.extend(["--profile".into(), "tiny".into()]);
    }
    a
}

fn run(dir: &Path, program: &Path, args: &[String], env: &[(String, String)], shown: &str) {
    let o = Command::new(program)
        .current_dir(dir)
        .args(args)
        .envs(env.iter().map(|(k, v)| (k, v)))
        .env("RAYON_NUM_THREADS", "2")
        .output()
        .unwrap();
    assert!(
        o.status.success(),
        "README command `{shown}` (run as `{} {}`) failed:\n{}\n{}",
        program.display(),
        args.join(" "),
        String::from_utf8_lossy(&o.stdout),
        String::from_utf8_lossy(&o.stderr)
    );
}

/// `cargo bench -p P [--bench B]` and `cargo test ...`: the packages and bench targets exist.
fn check_cargo(args: &[String], meta: &serde_json::Value, shown: &str) {
    let packages = meta["packages"].as_array().unwrap();
    let mut it = args.iter();
    while let Some(a) = it.next() {
        match a.as_str() {
            "-p" => {
                let name = it.next().unwrap();
                assert!(
                    packages.iter().any(|p| p["name"] == name.as_str()),
                    "`{shown}`: no workspace package {name}"
                );
            }
            "--bench" => {
                let name = it.next().unwrap();
                let found = packages
                    .iter()
                    .flat_map(|p| p["targets"].as_array().unwrap())
                    .any(|t| t["name"] == name.as_str() && t["kind"][0] == "bench");
                assert!(found, "`{shown}`: no bench target {name}");
            }
            "--workspace" | "--release" => {}
            other => panic!("`{shown}`: teach xtask/tests/readme.rs the cargo option {other}"),
        }
    }
}

#[test]
fn every_readme_command_runs() {
    let cmds = readme_commands();
    assert!(cmds.len() >= 10, "too few README commands found: {cmds:?}");
    let test_cmd = "cargo xtask test";
    assert_eq!(cmds.get(1).map(String::as_str), Some(test_cmd), "the README's second command");
    let ci = std::fs::read_to_string(repo().join(".ci/run")).unwrap();
    assert!(ci.lines().any(|l| l.trim() == test_cmd), ".ci/run must call `{test_cmd}`:\n{ci}");
    let alias = std::fs::read_to_string(repo().join(".cargo/config.toml")).unwrap();
    assert!(alias.contains("xtask = \"run -p xtask --release --\""), "the xtask alias: {alias}");

    let dir = std::env::temp_dir().join(format!("soe-readme-{}", std::process::id()));
    let _ = std::fs::remove_dir_all(&dir);
    std::fs::create_dir_all(&dir).unwrap();
    std::os::unix::fs::symlink(repo().join("crates"), dir.join("crates")).unwrap();
    // `--train-config data/train/tiny.ron` reads the repository's profile files.
    std::os::unix::fs::symlink(repo().join("data"), dir.join("data")).unwrap();
    let meta = Command::new(env!("CARGO"))
        .current_dir(repo())
        .args(["metadata", "--no-deps", "--format-version", "1"])
        .output()
        .unwrap();
    assert!(meta.status.success(), "{}", String::from_utf8_lossy(&meta.stderr));
    let meta: serde_json::Value = serde_json::from_slice(&meta.stdout).unwrap();
    let xtask = PathBuf::from(env!("CARGO_BIN_EXE_xtask"));
    let mut ran = 0;
    for cmd in &cmds {
        let (env, w) = words(cmd);
        assert_eq!(w.first().map(String::as_str), Some("cargo"), "`{cmd}`: not a cargo command");
        match w.get(1).map(String::as_str) {
            Some("xtask") => {
                let args = &w[2..];
                let sub = args.first().map(String::as_str);
                let long = matches!(sub, Some("test" | "ci"))
                    || (sub == Some("bench") && args.iter().any(|a| a == "--torch"));
                let args =
                    if long { vec![args[0].clone(), "--help".into()] } else { on_tiny(args) };
                eprintln!("readme: {cmd}  ->  xtask {}", args.join(" "));
                run(&dir, &xtask, &args, &env, cmd);
                ran += 1;
            }
            Some("bench" | "test") => check_cargo(&w[2..], &meta, cmd),
            _ => panic!("`{cmd}`: teach xtask/tests/readme.rs how to run it"),
        }
    }
    assert!(ran >= 10, "only {ran} README commands ran");
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn commands_are_read_and_rewritten_as_documented() {
    let (env, w) = words("RAYON_NUM_THREADS=1 cargo bench -p soe-planners --bench closed_loop");
    assert_eq!(env, vec![("RAYON_NUM_THREADS".to_string(), "1".to_string())]);
    assert_eq!(w[..2], ["cargo".to_string(), "bench".to_string()]);
    let s = |v: &[&str]| v.iter().map(|x| x.to_string()).collect::<Vec<_>>();
    assert_eq!(on_tiny(&s(&["pipeline"])), s(&["pipeline", "--profile", "tiny"]));
    assert_eq!(
        on_tiny(&s(&["sim", "--scenarios", "runs/default/data/val"])),
        s(&["sim", "--scenarios", "runs/tiny/data/val"])
    );
    assert_eq!(on_tiny(&s(&["gen", "--profile", "tiny"])), s(&["gen", "--profile", "tiny"]));
}
