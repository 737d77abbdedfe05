//! `cargo xtask test`: the workspace tests as CI runs them, on a fresh machine.
//!
//! The report's browser test (`crates/soe-report/tests/browser.rs`) is a hard requirement and
//! needs Debian's `chromium`. When it is missing this command installs it with apt-get (as root,
//! or through `sudo -n` when that needs no password); otherwise it stops before building
//! anything and prints the exact command to run. Then `cargo test --workspace --release`.

use anyhow::{Result, bail};
use clap::Args;
use std::path::{Path, PathBuf};
use std::process::Command;

#[derive(Args, Debug)]
pub struct TestArgs {
    /// Do not install chromium; stop with the command to run instead.
    #[arg(long)]
    pub no_install: bool,
    /// Passed on to `cargo test --workspace --release` (e.g. `-- --nocapture`).
    #[arg(trailing_var_arg = true, allow_hyphen_values = true)]
    pub cargo_args: Vec<String>,
}

/// The browser the report's test starts: `SOE_CHROMIUM`, else Debian's `/usr/bin/chromium`.
pub fn chromium_path() -> PathBuf {
    std::env::var_os("SOE_CHROMIUM")
        .map_or_else(|| PathBuf::from("/usr/bin/chromium"), PathBuf::from)
}

/// The command that installs the browser, as a person would type it.
pub const INSTALL: &str = "sudo apt-get update && sudo apt-get install -y chromium";

fn is_root() -> bool {
    Command::new("id").arg("-u").output().is_ok_and(|o| o.stdout.trim_ascii() == b"0")
}

fn have(program: &str) -> bool {
    Command::new(program).arg("--version").output().is_ok()
}

/// Runs apt-get (through `sudo -n` unless root); false when it cannot or fails.
fn apt_get(args: &[&str]) -> bool {
    let mut c = if is_root() {
        Command::new("apt-get")
    } else {
        let mut c = Command::new("sudo");
        c.args(["-n", "apt-get"]);
        c
    };
    c.args(args).env("DEBIAN_FRONTEND", "noninteractive");
    eprintln!("xtask test: apt-get {}", args.join(" "));
    c.status().is_ok_and(|s| s.success())
}

/// Makes sure the browser is there: installs Debian's chromium when it is missing and this
/// process may (root or password-less sudo, `--no-install` not given); otherwise an error
/// naming the command to run.
pub fn ensure_chromium(may_install: bool) -> Result<()> {
    let path = chromium_path();
    if path.is_file() {
        return Ok(());
    }
    let why = format!(
        "{} is missing: the report's browser test (crates/soe-report/tests/browser.rs) needs \
         Debian's chromium",
        path.display()
    );
    if std::env::var_os("SOE_CHROMIUM").is_some() {
        bail!("{why}; SOE_CHROMIUM names a file that does not exist");
    }
    if !Path::new("/usr/bin/apt-get").is_file() {
        bail!(
            "{why}, and this is not a Debian-like system (no apt-get): install Chromium and set \
             SOE_CHROMIUM=/path/to/chromium, then run `cargo xtask test` again"
        );
    }
    let may_sudo = || {
        have("sudo")
            && Command::new("sudo").args(["-n", "true"]).status().is_ok_and(|s| s.success())
    };
    if !may_install || !(is_root() || may_sudo()) {
        bail!("{why}. Install it with\n\n    {INSTALL}\n\nthen run `cargo xtask test` again");
    }
    eprintln!("xtask test: {why}; installing it");
    if !(apt_get(&["update", "-qq"]) && apt_get(&["install", "-y", "-qq", "chromium"])) {
        bail!(
            "{why}, and apt-get could not install it. Run\n\n    {INSTALL}\n\nand look at its output"
        );
    }
    if !path.is_file() {
        bail!("apt-get installed chromium but {} is still missing", path.display());
    }
    Ok(())
}

/// `cargo test --workspace --release ARGS` with this process's cargo, output passed through
/// (its closing lines are `test result: ...`).
pub fn cargo_test(extra: &[String]) -> Result<()> {
    let cargo = std::env::var("CARGO").unwrap_or_else(|_| "cargo".into());
    eprintln!("== tests: cargo test --workspace --release {}", extra.join(" "));
    let status =
        Command::new(cargo).args(["test", "--workspace", "--release"]).args(extra).status()?;
    if !status.success() {
        bail!("cargo test --workspace --release failed ({status})");
    }
    Ok(())
}

pub fn run(a: &TestArgs) -> Result<()> {
    ensure_chromium(!a.no_install)?;
    cargo_test(&a.cargo_args)
}
