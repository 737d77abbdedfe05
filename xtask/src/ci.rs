//! `cargo xtask ci`: the checks a submission must pass: rustfmt, clippy, then `cargo xtask test`.

use anyhow::{Result, bail};
use std::process::Command;

fn step(name: &str, args: &[&str]) -> Result<()> {
    eprintln!("== {name}: cargo {}", args.join(" "));
    let status = Command::new(std::env::var("CARGO").unwrap_or_else(|_| "cargo".into()))
        .args(args)
        .status()?;
    if !status.success() {
        bail!("{name} failed ({status})");
    }
    Ok(())
}

pub fn run() -> Result<()> {
    // Before anything is built: a missing browser stops here, not after the clippy build.
    crate::test_cmd::ensure_chromium(true)?;
    step("rustfmt", &["fmt", "--all", "--", "--check"])?;
    step(
        "clippy",
        &["clippy", "--workspace", "--all-targets", "--release", "--", "-D", "warnings"],
    )?;
    crate::test_cmd::cargo_test(&[])?;
    eprintln!("ci: all checks passed");
    Ok(())
}
