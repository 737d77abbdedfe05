//! nuPlan's simulation history buffer: the last 22 (ego state, observation) pairs.

use soe_scenario::{EgoState, ObservedAgent};
use std::collections::VecDeque;

/// nuPlan's buffer size: int(2.1 / 0.1) + 1 = 22 samples (t-2.1 s .. t).
pub const HISTORY_BUFFER_SIZE: usize = 22;

/// One buffered sample.
#[derive(Debug, Clone, PartialEq)]
pub struct HistorySample {
    /// Ego state.
    pub ego: EgoState,
    /// Observed objects.
    pub agents: Vec<ObservedAgent>,
}

/// A bounded FIFO of samples, oldest first.
#[derive(Debug, Clone, Default)]
pub struct HistoryBuffer {
    samples: VecDeque<HistorySample>,
}

impl HistoryBuffer {
    /// An empty buffer.
    pub fn new() -> Self {
        Self { samples: VecDeque::with_capacity(HISTORY_BUFFER_SIZE + 1) }
    }
    /// Appends a sample, evicting the oldest beyond 22.
    pub fn push(&mut self, ego: EgoState, agents: Vec<ObservedAgent>) {
        self.samples.push_back(HistorySample { ego, agents });
        while self.samples.len() > HISTORY_BUFFER_SIZE {
            self.samples.pop_front();
        }
    }
    /// Number of samples held.
    pub fn len(&self) -> usize {
        self.samples.len()
    }
    /// Whether empty.
    pub fn is_empty(&self) -> bool {
        self.samples.is_empty()
    }
    /// Samples, oldest first.
    pub fn samples(&self) -> impl DoubleEndedIterator<Item = &HistorySample> + ExactSizeIterator {
        self.samples.iter()
    }
    /// The current (last) sample.
    pub fn current(&self) -> Option<&HistorySample> {
        self.samples.back()
    }
    /// The current ego state.
    pub fn current_ego(&self) -> Option<&EgoState> {
        self.samples.back().map(|s| &s.ego)
    }
}
