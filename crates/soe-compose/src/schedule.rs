//! Which expert plans planner call `t` (from 0). Schedules are data: they live in RON files
//! and results, so an experiment is described, not coded.
//!
//! ```ron
//! Period(n: 2)              // the paper: a for n-1 calls, then b once
//! RoundRobin                // k experts in turn: 0, 1, .., k-1, 0, ..
//! Sequence([0, 0, 1])       // any repeating sequence of expert indices
//! ```

use crate::ComposeError;
use serde::{Deserialize, Serialize};

/// A repeating assignment of planner calls to experts.
#[derive(Debug, Clone, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum Schedule {
    /// The paper's two-expert schedule, `sigma(t) = a if t mod n < n-1 else b` (a = expert 0,
    /// b = expert 1). n = 2 alternates every call.
    Period {
        /// Period, at least 2.
        n: usize,
    },
    /// Every expert in turn, one call each.
    RoundRobin,
    /// An explicit repeating sequence of expert indices.
    Sequence(Vec<usize>),
}

impl Schedule {
    /// The paper's schedule with period `n`.
    pub fn period(n: usize) -> Self {
        Schedule::Period { n }
    }

    /// Checks that the schedule can drive `experts` experts and uses every one of them (an
    /// unused expert would cost memory and silently change the experiment).
    pub fn validate(&self, experts: usize) -> Result<(), ComposeError> {
        let bad = |m: String| Err(ComposeError::Schedule(m));
        match self {
            Schedule::Period { n } => {
                if *n < 2 {
                    return bad(format!("Period(n: {n}): n must be at least 2"));
                }
                if experts != 2 {
                    return bad(format!("Period needs exactly 2 experts, got {experts}"));
                }
            }
            Schedule::RoundRobin => {
                if experts == 0 {
                    return bad("RoundRobin needs at least one expert".into());
                }
            }
            Schedule::Sequence(seq) => {
                if seq.is_empty() {
                    return bad("Sequence is empty".into());
                }
                if let Some((i, &e)) = seq.iter().enumerate().find(|(_, e)| **e >= experts) {
                    return bad(format!(
                        "Sequence[{i}] = {e} but there are only {experts} experts"
                    ));
                }
                if let Some(unused) = (0..experts).find(|e| !seq.contains(e)) {
                    return bad(format!("Sequence never uses expert {unused}"));
                }
            }
        }
        Ok(())
    }

    /// The expert of planner call `t` among `experts` experts (assumes [`Self::validate`]).
    pub fn expert_at(&self, t: usize, experts: usize) -> usize {
        match self {
            Schedule::Period { n } => {
                if t % n.max(&1) < n.saturating_sub(1) {
                    0
                } else {
                    1
                }
            }
            Schedule::RoundRobin => t % experts.max(1),
            Schedule::Sequence(seq) => seq.get(t % seq.len().max(1)).copied().unwrap_or(0),
        }
    }

    /// One period as an explicit sequence (for logs and reports).
    pub fn cycle(&self, experts: usize) -> Vec<usize> {
        let len = match self {
            Schedule::Period { n } => *n,
            Schedule::RoundRobin => experts,
            Schedule::Sequence(seq) => seq.len(),
        };
        (0..len).map(|t| self.expert_at(t, experts)).collect()
    }

    /// A short tag for names and file keys (`p2`, `rr`, `s0-0-1`).
    pub fn tag(&self) -> String {
        match self {
            Schedule::Period { n } => format!("p{n}"),
            Schedule::RoundRobin => "rr".into(),
            Schedule::Sequence(seq) => {
                let s: Vec<String> = seq.iter().map(|e| e.to_string()).collect();
                format!("s{}", s.join("-"))
            }
        }
    }

    /// Parses a RON schedule, e.g. `Period(n: 3)`.
    pub fn from_ron(text: &str) -> Result<Self, ComposeError> {
        ron::from_str(text).map_err(|e| ComposeError::Schedule(format!("RON: {e}")))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn paper_schedule() {
        // n = 2: a, b, a, b; n = 3: a, a, b.
        assert_eq!(Schedule::period(2).cycle(2), vec![0, 1]);
        assert_eq!(Schedule::period(3).cycle(2), vec![0, 0, 1]);
        assert_eq!(Schedule::period(5).cycle(2), vec![0, 0, 0, 0, 1]);
        assert_eq!(Schedule::RoundRobin.cycle(3), vec![0, 1, 2]);
        assert_eq!(Schedule::Sequence(vec![1, 1, 0]).cycle(2), vec![1, 1, 0]);
    }

    #[test]
    fn invalid_schedules_say_why() {
        let e = Schedule::period(1).validate(2).unwrap_err().to_string();
        assert!(e.contains("at least 2"), "{e}");
        let e = Schedule::period(2).validate(3).unwrap_err().to_string();
        assert!(e.contains("exactly 2"), "{e}");
        let e = Schedule::Sequence(vec![0, 2]).validate(2).unwrap_err().to_string();
        assert!(e.contains("Sequence[1] = 2"), "{e}");
        let e = Schedule::Sequence(vec![0, 0]).validate(2).unwrap_err().to_string();
        assert!(e.contains("never uses expert 1"), "{e}");
        assert!(Schedule::Sequence(vec![]).validate(1).is_err());
        assert!(Schedule::RoundRobin.validate(0).is_err());
    }

    #[test]
    fn ron_round_trip() {
        for s in [Schedule::period(3), Schedule::RoundRobin, Schedule::Sequence(vec![0, 0, 1])] {
            let text = ron::to_string(&s).unwrap();
            assert_eq!(Schedule::from_ron(&text).unwrap(), s);
        }
        assert_eq!(Schedule::from_ron("Period(n: 4)").unwrap(), Schedule::period(4));
        assert!(Schedule::from_ron("Period(m: 4)").is_err());
    }

    proptest! {
        /// The paper's formula, literally, and the share of calls each expert gets.
        #[test]
        fn period_matches_formula(n in 2usize..10, t in 0usize..10_000) {
            let s = Schedule::period(n);
            let expect = if t % n < n - 1 { 0 } else { 1 };
            prop_assert_eq!(s.expert_at(t, 2), expect);
            let b_calls = (0..n * 7).filter(|&t| s.expert_at(t, 2) == 1).count();
            prop_assert_eq!(b_calls, 7);
        }

        /// Every valid sequence repeats with its own length.
        #[test]
        fn sequences_repeat(seq in proptest::collection::vec(0usize..3, 1..8), t in 0usize..1000) {
            let k = seq.iter().max().unwrap() + 1;
            let s = Schedule::Sequence(seq.clone());
            prop_assert_eq!(s.expert_at(t, k), seq[t % seq.len()]);
            prop_assert_eq!(s.expert_at(t + seq.len(), k), s.expert_at(t, k));
        }
    }
}
