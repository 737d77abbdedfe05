//! `cargo xtask ci`: the checks a submission must pass.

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
    step("rustfmt", &["fmt", "--all", "--", "--check"])?;
    step(
        "clippy",
        &["clippy", "--workspace", "--all-targets", "--release", "--", "-D", "warnings"],
    )?;
    step("tests", &["test", "--workspace", "--release"])?;
    eprintln!("ci: all checks passed");
    Ok(())
}
