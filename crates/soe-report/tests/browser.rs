#![allow(clippy::unwrap_used, clippy::zombie_processes)] // test harness: a failed spawn or kill is a test failure
//! End to end: the report of a small run opened in headless Chromium (Debian's `chromium`;
//! `cargo xtask test`, the README's test command, installs it). The page's script must have run
//! (it marks `<body>`), every figure must have loaded, the console must stay silent, and the
//! screenshot must show something. A missing browser fails the test: a skipped check proves nothing.

mod common;

use soe_report::{AnimOptions, write_report};
use std::path::{Path, PathBuf};
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn chromium() -> PathBuf {
    let p = std::env::var_os("SOE_CHROMIUM")
        .map_or_else(|| PathBuf::from("/usr/bin/chromium"), PathBuf::from);
    assert!(
        p.is_file(),
        "{} not found: run the tests with `cargo xtask test` (it installs Debian's chromium) or \
         `sudo apt-get install -y chromium`, or set SOE_CHROMIUM",
        p.display()
    );
    p
}

/// Runs Chromium headless on `page` with a fresh profile; kills it after 90 s.
fn run(page: &Path, profile: &Path, extra: &[String]) -> Output {
    let child = Command::new(chromium())
        .args([
            "--headless",
            "--no-sandbox",
            "--disable-gpu",
            "--disable-background-networking",
            "--no-first-run",
            "--disable-component-update",
            "--disable-sync",
            "--disable-quic",
            "--disable-dev-shm-usage",
            "--enable-logging=stderr",
            "--v=0",
        ])
        .arg(format!("--user-data-dir={}", profile.display()))
        .args(extra)
        .arg(format!("file://{}", page.display()))
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .spawn()
        .unwrap();
    let id = child.id();
    let t0 = Instant::now();
    let watchdog = std::thread::spawn(move || {
        while t0.elapsed() < Duration::from_secs(90) {
            std::thread::sleep(Duration::from_millis(200));
            if !Path::new(&format!("/proc/{id}")).exists() {
                return;
            }
        }
        let _ = Command::new("kill").arg("-9").arg(id.to_string()).status();
    });
    let out = child.wait_with_output().unwrap();
    let _ = watchdog.join();
    out
}

/// Console messages and uncaught errors in Chromium's log.
fn console_errors(stderr: &str) -> Vec<&str> {
    stderr
        .lines()
        .filter(|l| l.contains(":CONSOLE") || l.contains("Uncaught") || l.contains("Refused to"))
        .collect()
}

#[test]
fn the_report_renders_in_headless_chromium_without_console_errors() {
    let dir = common::fresh("browser");
    let scen = common::write_run(&dir, true);
    let index = write_report(&dir, &AnimOptions::default()).unwrap().index;
    let index = index.canonicalize().unwrap();

    let dom = run(
        &index,
        &dir.join("profile-dom"),
        &["--dump-dom".into(), "--virtual-time-budget=5000".into()],
    );
    let html = String::from_utf8_lossy(&dom.stdout);
    let log = String::from_utf8_lossy(&dom.stderr);
    assert!(dom.status.success(), "chromium failed: {log}");
    assert!(html.contains("data-report-ready=\"1\""), "the page's script did not finish:\n{log}");
    assert!(!html.contains("data-report-error=\"1\""), "a script error:\n{log}");
    // The filters ran on the per-scenario table and show every row.
    assert!(html.contains(&format!("data-shown=\"{}\"", scen.len() * 2)), "{log}");
    // Every figure decoded (the page counts them on load).
    let figs = html.matches("class=\"fig\"").count();
    assert!(figs >= 4);
    assert!(
        html.contains(&format!("data-figures-loaded=\"{figs}\"")),
        "not every figure loaded:\n{log}"
    );
    let errors = console_errors(&log);
    assert!(errors.is_empty(), "console errors:\n{}", errors.join("\n"));

    let shot = dir.join("shot.png");
    let out = run(
        &index,
        &dir.join("profile-shot"),
        &[
            format!("--screenshot={}", shot.display()),
            "--window-size=1280,2000".into(),
            "--hide-scrollbars".into(),
        ],
    );
    let log = String::from_utf8_lossy(&out.stderr);
    assert!(shot.is_file(), "no screenshot: {log}");
    let errors = console_errors(&log);
    assert!(errors.is_empty(), "console errors:\n{}", errors.join("\n"));
    // A rendered page has text, tables and coloured figures: many distinct colours.
    let decoder = png::Decoder::new(std::io::BufReader::new(std::fs::File::open(&shot).unwrap()));
    let mut reader = decoder.read_info().unwrap();
    let mut buf = vec![0; reader.output_buffer_size()];
    let info = reader.next_frame(&mut buf).unwrap();
    assert_eq!((info.width, info.height), (1280, 2000));
    let px = info.color_type.samples();
    let colours: std::collections::HashSet<&[u8]> = buf[..info.buffer_size()].chunks(px).collect();
    assert!(colours.len() > 200, "only {} colours: a blank page?", colours.len());
    std::fs::remove_dir_all(&dir).unwrap();
}
