//! Progress of a long step that a person can follow on a terminal and in a log.
//!
//! On a terminal (stdout is a tty) it is indicatif's bar. Anywhere else (`cargo xtask pipeline >
//! log.txt`, CI) indicatif draws nothing, so [`Progress`] prints plain lines to stdout instead:
//! one at the start, one at least every [`log_period`] (items done of total, elapsed, estimated
//! remaining) from a ticker thread, so that a stage whose items each take minutes still shows
//! that it is alive, and one at the end with the stage's wall time.

use indicatif::{ProgressBar, ProgressStyle};
use std::io::{IsTerminal, Write};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Condvar, Mutex};
use std::time::{Duration, Instant};

/// Seconds between two log lines: `SOE_PROGRESS_SECS`, else 20 (so never more than 30 s apart).
pub fn log_period() -> Duration {
    let secs = std::env::var("SOE_PROGRESS_SECS").ok().and_then(|s| s.parse::<f64>().ok());
    Duration::from_secs_f64(secs.filter(|s| *s > 0.0).unwrap_or(20.0))
}

/// `95` -> `1m35s`, `3725` -> `1h02m05s`.
pub fn hms(d: Duration) -> String {
    let s = d.as_secs();
    match (s / 3600, (s / 60) % 60, s % 60) {
        (0, 0, sec) => format!("{sec}s"),
        (0, m, sec) => format!("{m}m{sec:02}s"),
        (h, m, sec) => format!("{h}h{m:02}m{sec:02}s"),
    }
}

type Sink = Box<dyn Write + Send>;

/// What the log lines and the ticker share.
struct Log {
    name: String,
    unit: &'static str,
    total: Option<u64>,
    done: AtomicU64,
    start: Instant,
    out: Mutex<Sink>,
    stopped: Mutex<bool>,
    wake: Condvar,
}

impl Log {
    fn line(&self, text: &str) {
        if let Ok(mut o) = self.out.lock() {
            let _ = writeln!(o, "[{}] {text}", self.name);
            let _ = o.flush();
        }
    }

    /// `3/16 items, 1m20s elapsed, about 5m10s left`.
    fn status(&self) -> String {
        let done = self.done.load(Ordering::Relaxed);
        let el = self.start.elapsed();
        match self.total {
            Some(total) => {
                let eta = if done == 0 {
                    "remaining time not known yet".to_string()
                } else {
                    let left = el.mul_f64(total.saturating_sub(done) as f64 / done as f64);
                    format!("about {} left", hms(left))
                };
                format!("{done}/{total} {}, {} elapsed, {eta}", self.unit, hms(el))
            }
            None => format!("running, {} elapsed", hms(el)),
        }
    }
}

enum Inner {
    Bar(ProgressBar),
    Log { log: Arc<Log>, ticker: Option<std::thread::JoinHandle<()>> },
}

/// A stage's progress: a bar on a terminal, lines in a log (see the module docs).
pub struct Progress {
    inner: Inner,
    start: Instant,
}

impl Progress {
    /// `total` items of `unit` (e.g. "evaluations"); `None` when the count is not known.
    pub fn new(name: &str, total: Option<u64>, unit: &'static str) -> Self {
        if std::io::stdout().is_terminal() {
            let b = ProgressBar::new(total.unwrap_or(0));
            let template = if total.is_some() {
                "{prefix:>28} [{bar:30}] {pos}/{len} {elapsed} (eta {eta})"
            } else {
                "{prefix:>28} {spinner} {elapsed}"
            };
            b.set_style(
                ProgressStyle::with_template(template)
                    .unwrap_or_else(|_| ProgressStyle::default_bar()),
            );
            b.set_prefix(name.to_string());
            if total.is_none() {
                b.enable_steady_tick(Duration::from_millis(200));
            }
            Self { inner: Inner::Bar(b), start: Instant::now() }
        } else {
            Self::logging(name, total, unit, Box::new(std::io::stdout()), log_period())
        }
    }

    /// Log lines to `out`, one at least every `period`.
    fn logging(
        name: &str,
        total: Option<u64>,
        unit: &'static str,
        out: Sink,
        period: Duration,
    ) -> Self {
        let log = Arc::new(Log {
            name: name.to_string(),
            unit,
            total,
            done: AtomicU64::new(0),
            start: Instant::now(),
            out: Mutex::new(out),
            stopped: Mutex::new(false),
            wake: Condvar::new(),
        });
        log.line(&match total {
            Some(t) => format!("start: {t} {unit}"),
            None => "start".to_string(),
        });
        let l = Arc::clone(&log);
        let ticker = std::thread::spawn(move || {
            let Ok(mut stopped) = l.stopped.lock() else { return };
            loop {
                // A stop before this thread first took the lock sent its wake-up to nobody:
                // look before waiting, or the join waits a whole period.
                if *stopped {
                    return;
                }
                let Ok((s, timeout)) = l.wake.wait_timeout(stopped, period) else { return };
                stopped = s;
                if *stopped {
                    return;
                }
                if timeout.timed_out() {
                    l.line(&l.status());
                }
            }
        });
        Self { inner: Inner::Log { log, ticker: Some(ticker) }, start: Instant::now() }
    }

    /// One more item done.
    pub fn inc(&self, n: u64) {
        match &self.inner {
            Inner::Bar(b) => b.inc(n),
            Inner::Log { log, .. } => {
                log.done.fetch_add(n, Ordering::Relaxed);
            }
        }
    }

    /// Runs `f` (which prints) without the bar drawing over its output.
    pub fn suspend<R>(&self, f: impl FnOnce() -> R) -> R {
        match &self.inner {
            Inner::Bar(b) => b.suspend(f),
            Inner::Log { .. } => f(),
        }
    }

    /// Ends the stage; returns its wall time (the log gets a closing line with it).
    pub fn finish(mut self) -> Duration {
        let took = self.start.elapsed();
        self.stop(true);
        took
    }

    fn stop(&mut self, closing_line: bool) {
        match &mut self.inner {
            Inner::Bar(b) => b.finish_and_clear(),
            Inner::Log { log, ticker } => {
                if let Ok(mut s) = log.stopped.lock() {
                    *s = true;
                }
                log.wake.notify_all();
                if let Some(t) = ticker.take() {
                    let _ = t.join();
                    if closing_line {
                        let done = log.done.load(Ordering::Relaxed);
                        let count = log.total.map_or(String::new(), |t| format!(": {done}/{t}"));
                        log.line(&format!("done{count} in {}", hms(log.start.elapsed())));
                    }
                }
            }
        }
    }
}

impl Drop for Progress {
    /// A stage that failed stops its ticker without a closing line.
    fn drop(&mut self) {
        self.stop(false);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[derive(Clone, Default)]
    struct Shared(Arc<Mutex<Vec<u8>>>);

    impl Write for Shared {
        fn write(&mut self, b: &[u8]) -> std::io::Result<usize> {
            self.0.lock().map_err(|_| std::io::Error::other("poisoned"))?.extend_from_slice(b);
            Ok(b.len())
        }
        fn flush(&mut self) -> std::io::Result<()> {
            Ok(())
        }
    }

    fn text(s: &Shared) -> String {
        String::from_utf8_lossy(&s.0.lock().map(|v| v.clone()).unwrap_or_default()).into_owned()
    }

    #[test]
    fn log_lines_at_start_every_period_and_at_the_end() {
        let sink = Shared::default();
        let p = Progress::logging(
            "test x",
            Some(4),
            "items",
            Box::new(sink.clone()),
            Duration::from_millis(40),
        );
        p.inc(1);
        std::thread::sleep(Duration::from_millis(150));
        p.inc(1);
        let took = p.finish();
        let t = text(&sink);
        let lines: Vec<&str> = t.lines().collect();
        assert_eq!(lines[0], "[test x] start: 4 items");
        let ticks: Vec<&&str> = lines.iter().filter(|l| l.contains("elapsed")).collect();
        assert!(ticks.len() >= 2, "expected ticker lines every 40 ms in 150 ms: {t}");
        assert!(ticks[0].starts_with("[test x] 1/4 items, 0s elapsed, about 0s left"), "{t}");
        assert!(lines.last().is_some_and(|l| l.starts_with("[test x] done: 2/4 in ")), "{t}");
        assert!(took >= Duration::from_millis(150));
    }

    #[test]
    fn unknown_total_and_no_closing_line_on_drop() {
        let sink = Shared::default();
        {
            let _p = Progress::logging(
                "gen",
                None,
                "items",
                Box::new(sink.clone()),
                Duration::from_millis(30),
            );
            std::thread::sleep(Duration::from_millis(80));
        }
        let t = text(&sink);
        assert!(t.starts_with("[gen] start\n"), "{t}");
        assert!(t.contains("[gen] running, 0s elapsed"), "{t}");
        assert!(!t.contains("done"), "a dropped (failed) stage has no closing line: {t}");
    }

    #[test]
    fn eta_from_the_rate_so_far() {
        let log = Log {
            name: "s".into(),
            unit: "evaluations",
            total: Some(10),
            done: AtomicU64::new(0),
            start: Instant::now() - Duration::from_secs(60),
            out: Mutex::new(Box::new(std::io::sink())),
            stopped: Mutex::new(false),
            wake: Condvar::new(),
        };
        assert!(log.status().contains("0/10 evaluations, 1m00s elapsed, remaining time not known"));
        log.done.store(4, Ordering::Relaxed);
        // 4 in 60 s: 6 more take 90 s.
        assert_eq!(log.status(), "4/10 evaluations, 1m00s elapsed, about 1m30s left");
        assert_eq!(hms(Duration::from_secs(3725)), "1h02m05s");
    }
}
