//! How a run tells its caller what it is doing, without printing: the caller (xtask's
//! progress bars, a notebook, a test) decides what to show.

use std::time::{Duration, Instant};

/// Receives the run's stages and messages. Called from worker threads, hence `Sync`.
pub trait Observer: Sync {
    /// A stage starts: `total` items of `unit` (`evaluations`, `epochs`) or an unknown count.
    fn stage(&self, name: &str, total: Option<u64>, unit: &'static str) -> Box<dyn StageProgress>;
    /// A line for the user (the world in use, a training epoch's losses).
    fn message(&self, line: &str);
}

/// One running stage.
pub trait StageProgress: Sync {
    /// `n` more items done.
    fn inc(&self, n: u64);
    /// A line for the user while the stage runs.
    fn message(&self, line: &str);
    /// The stage ends; returns its wall time.
    fn finish(self: Box<Self>) -> Duration;
}

/// Shows nothing; stages still measure their wall time.
#[derive(Debug, Default, Clone, Copy)]
pub struct Quiet;

struct QuietStage(Instant);

impl Observer for Quiet {
    fn stage(&self, _: &str, _: Option<u64>, _: &'static str) -> Box<dyn StageProgress> {
        Box::new(QuietStage(Instant::now()))
    }
    fn message(&self, _: &str) {}
}

impl StageProgress for QuietStage {
    fn inc(&self, _: u64) {}
    fn message(&self, _: &str) {}
    fn finish(self: Box<Self>) -> Duration {
        self.0.elapsed()
    }
}
