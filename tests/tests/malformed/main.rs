//! The malformed-input corpus (`tests/malformed/`, README there): every loader refuses every
//! case with the exact error kind, and the message names the file and the place. Text cases
//! are committed files; binary cases (parquet, feather, burnpack) are the valid fixtures of
//! `soe_e2e::fixtures` with one edit, written to a temporary folder; "huge" cases are sparse
//! files or footers that declare more than they hold, refused before anything is allocated.
#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic on broken fixtures

use soe_e2e::fixtures::{self, Column, Table};
use soe_import::ImportError;
use soe_models::ModelError;
use soe_scenario::InvalidKind;
use soe_scenario::io::FormatError;
use std::path::{Path, PathBuf};

fn corpus(rel: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("malformed").join(rel)
}

fn tmp_dir() -> PathBuf {
    let d = std::env::temp_dir().join(format!("soe-malformed-{}", std::process::id()));
    std::fs::create_dir_all(&d).unwrap();
    d
}

fn tmp(name: &str, bytes: &[u8]) -> PathBuf {
    let p = tmp_dir().join(name);
    std::fs::write(&p, bytes).unwrap();
    p
}

/// A sparse file of `len` bytes: no disk, no memory, but a size the loaders must refuse.
fn sparse(name: &str, len: u64) -> PathBuf {
    let p = tmp_dir().join(name);
    std::fs::File::create(&p).unwrap().set_len(len).unwrap();
    p
}

/// The message names the file and every given piece of the place.
fn names(err: &dyn std::fmt::Display, file: &Path, place: &[&str]) {
    let msg = err.to_string();
    assert!(
        msg.contains(&file.display().to_string()),
        "message does not name {}: {msg}",
        file.display()
    );
    for p in place {
        assert!(msg.contains(p), "message does not name the place {p:?}: {msg}");
    }
}

fn valid_map() -> PathBuf {
    corpus("valid/av2_map.json")
}

fn set_f64(t: &mut Table, col: &str, row: usize, v: f64) {
    let Some(Column::F64(c)) = fixtures::column(t, col) else { panic!("{col}") };
    c[row] = v;
}

fn set_i64(t: &mut Table, col: &str, row: usize, v: i64) {
    let Some(Column::I64(c)) = fixtures::column(t, col) else { panic!("{col}") };
    c[row] = v;
}

mod av2_map;
mod av2_motion;
mod av2_sensor;
mod checkpoint;
mod commonroad;
mod nuplan;
mod regression;
mod scenario;
