//! `cargo xtask pipeline --config F.ron` refuses every malformed config of the corpus
//! (`tests/malformed/config/`) before any work starts, naming the file and the place: the
//! line:column of a syntax or type error, the key that is unknown, missing or out of range.
//! `PipelineConfig` lives in the xtask binary and reports through anyhow, so the error kind is
//! asserted by its message (the parser's category) rather than an enum variant.
#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic on broken fixtures

use std::path::{Path, PathBuf};
use std::process::Command;

fn corpus(case: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/malformed/config").join(case)
}

/// Runs `xtask ARGS FILE --out DIR` on a corpus file; returns stderr after checking that it
/// failed before writing anything under `DIR` (so `written`'s stage never ran) and named the
/// file.
fn refused_by(args: &[&str], file: &Path, tag: &str, written: &str) -> String {
    let out_dir = std::env::temp_dir().join(format!("soe-{tag}-{}", std::process::id()));
    // A folder left by an earlier run whose process had the same id is not this run's output.
    let _ = std::fs::remove_dir_all(&out_dir);
    let out = Command::new(env!("CARGO_BIN_EXE_xtask"))
        .args(args)
        .arg(file)
        .arg("--out")
        .arg(&out_dir)
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr).into_owned();
    assert!(!out.status.success(), "{tag} was accepted: {stderr}");
    // Refused before any work: nothing at all under the output folder (not even the world).
    // Checked by what was written, not by a wall-clock bound, which a loaded machine breaks.
    let wrote: Vec<_> = walk(&out_dir);
    let _ = std::fs::remove_dir_all(&out_dir);
    assert!(wrote.is_empty(), "{tag}: wrote {wrote:?} (and so {written}'s stage may have run)");
    let cfg_text = file.display().to_string();
    assert!(stderr.contains(&cfg_text), "{tag}: stderr does not name {cfg_text}: {stderr}");
    stderr
}

/// Every file under `dir` (none when it does not exist).
fn walk(dir: &Path) -> Vec<PathBuf> {
    let mut files = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).into_iter().flatten().flatten() {
            let p = e.path();
            if p.is_dir() { stack.push(p) } else { files.push(p) }
        }
    }
    files
}

/// Runs the pipeline on `case`.
fn refused(case: &str) -> String {
    let args = ["pipeline", "--profile", "tiny", "--config"];
    refused_by(&args, &corpus(case), &format!("config-{case}"), "results.json")
}

/// 1-based line of the first line holding `needle` in the case file.
fn line_of(case: &str, needle: &str) -> usize {
    let text = std::fs::read_to_string(corpus(case)).unwrap();
    text.lines().position(|l| l.contains(needle)).unwrap() + 1
}

#[test]
fn unknown_key_is_named_with_its_line() {
    let e = refused("unknown_key.ron");
    assert!(e.contains("Unexpected field named `btach`") || e.contains("btach"), "{e}");
    assert!(e.contains(&format!("{}:", line_of("unknown_key.ron", "btach"))), "{e}");
}

#[test]
fn a_config_for_another_version_is_refused() {
    // PipelineConfig has no version field: a `format_version` key (a config written for a
    // later, versioned layout) is an unknown key at its line.
    let e = refused("other_version.ron");
    assert!(e.contains("format_version"), "{e}");
    assert!(e.contains(&format!("{}:", line_of("other_version.ron", "format_version"))), "{e}");
}

#[test]
fn wrong_type_is_named_with_its_line() {
    let e = refused("wrong_type.ron");
    assert!(e.contains(&format!("{}:", line_of("wrong_type.ron", "seeds"))), "{e}");
    assert!(e.to_lowercase().contains("expected"), "{e}");
}

#[test]
fn truncated_and_missing_fields_are_refused() {
    let e = refused("truncated.ron");
    assert!(e.to_lowercase().contains("unexpected end") || e.contains("Expected"), "{e}");
    let e = refused("missing_field.ron");
    assert!(e.contains("select_mode"), "{e}");
}

#[test]
fn values_serde_cannot_check_are_named() {
    let e = refused("bad_split.ron");
    assert!(e.contains("select_split") && e.contains("trian"), "{e}");
    let e = refused("zero_batch.ron");
    assert!(e.contains("batch must be positive"), "{e}");
}

/// `cargo xtask train --train-config F` on a case of `tests/malformed/train/`: refused before
/// any training.
fn train_refused(case: &str) -> String {
    let cfg = Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/malformed/train").join(case);
    let args = ["train", "--planner", "raster", "--profile", "tiny", "--train-config"];
    refused_by(&args, &cfg, &format!("train-config-{case}"), "train")
}

#[test]
fn a_training_config_with_an_unknown_key_is_named_with_its_line() {
    let e = train_refused("unknown_key.ron");
    let text = std::fs::read_to_string(
        Path::new(env!("CARGO_MANIFEST_DIR")).join("../tests/malformed/train/unknown_key.ron"),
    )
    .unwrap();
    let line = text.lines().position(|l| l.contains("strde")).unwrap() + 1;
    assert!(e.contains("strde"), "{e}");
    assert!(e.contains(&format!(".ron:{line}:")), "{e}");
}

#[test]
fn a_training_config_for_the_wrong_planner_or_raster_is_refused() {
    let e = train_refused("wrong_planner.ron");
    assert!(e.contains("raster.planner"), "{e}");
    let e = train_refused("channel_mismatch.ron");
    assert!(e.contains("raster.raster_cnn.in_channels") && e.contains("7 channels"), "{e}");
    let e = train_refused("kinematic_step.ron");
    assert!(e.contains("raster_cnn.decoder.step_s") && e.contains("0.5 s apart"), "{e}");
    let e = train_refused("negative_agent_speed.ron");
    assert!(e.contains("raster.raster.agent_speed_mps") && e.contains("is -2"), "{e}");
}
