//! The failure-set table: split the scenarios by which of the two experts fails them (both,
//! only a, only b, neither) and show what the SoE policy does in each set. This is where SoE
//! works or does not: it can only help where the experts' failures differ.

use serde::{Deserialize, Serialize};
use soe_metrics::ScenarioScore;
use std::collections::BTreeMap;

/// A scenario is failed when the simulation failed or a multiplier that zeroes or halves the
/// score fired for an at-fault collision or a drivable-area violation.
pub fn fails(s: &ScenarioScore) -> bool {
    s.details.is_none() || s.no_ego_at_fault_collisions < 1.0 || s.drivable_area_compliance < 1.0
}

/// One set of the table.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FailureRow {
    /// `both`, `only_a`, `only_b` or `neither`.
    pub set: String,
    /// Scenarios in the set.
    pub scenarios: usize,
    /// Of those, failed by SoE.
    pub soe_fails: usize,
    /// Mean score of a, b and SoE on the set (NaN for an empty set).
    #[serde(deserialize_with = "crate::nan::or_null")]
    pub mean_a: f64,
    /// Mean score of b.
    #[serde(deserialize_with = "crate::nan::or_null")]
    pub mean_b: f64,
    /// Mean score of SoE.
    #[serde(deserialize_with = "crate::nan::or_null")]
    pub mean_soe: f64,
    /// The scenario ids.
    pub ids: Vec<String>,
}

/// What the table needs of one scenario's result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Outcome {
    /// Scenario id.
    pub id: String,
    /// See [`fails`].
    pub failed: bool,
    /// Scenario score.
    pub score: f64,
}

impl Outcome {
    /// From a full score.
    pub fn of(s: &ScenarioScore) -> Self {
        Self { id: s.scenario_id.clone(), failed: fails(s), score: s.score }
    }
}

/// The four sets for experts a and b and their SoE, matched by scenario id.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FailureSets {
    /// both, only_a, only_b, neither.
    pub rows: Vec<FailureRow>,
}

impl FailureSets {
    /// Builds the table; scenarios missing from any of the three are skipped.
    pub fn new(a: &[Outcome], b: &[Outcome], soe: &[Outcome]) -> Self {
        let by_id = |v: &[Outcome]| -> BTreeMap<String, (bool, f64)> {
            v.iter().map(|s| (s.id.clone(), (s.failed, s.score))).collect()
        };
        let (ma, mb, ms) = (by_id(a), by_id(b), by_id(soe));
        let names = ["both", "only_a", "only_b", "neither"];
        // (id, score a, score b, SoE failed, SoE score)
        type Member = (String, f64, f64, bool, f64);
        let mut sets: Vec<Vec<Member>> = vec![Vec::new(); 4];
        for (id, (fa, sa)) in &ma {
            let (Some((fb, sb)), Some((fs, ss))) = (mb.get(id), ms.get(id)) else {
                continue;
            };
            let k = match (fa, fb) {
                (true, true) => 0,
                (true, false) => 1,
                (false, true) => 2,
                (false, false) => 3,
            };
            sets[k].push((id.clone(), *sa, *sb, *fs, *ss));
        }
        let mean = |v: &[f64]| {
            if v.is_empty() { f64::NAN } else { v.iter().sum::<f64>() / v.len() as f64 }
        };
        let rows = names
            .iter()
            .zip(sets)
            .map(|(name, set)| FailureRow {
                set: (*name).to_string(),
                scenarios: set.len(),
                soe_fails: set.iter().filter(|r| r.3).count(),
                mean_a: mean(&set.iter().map(|r| r.1).collect::<Vec<_>>()),
                mean_b: mean(&set.iter().map(|r| r.2).collect::<Vec<_>>()),
                mean_soe: mean(&set.iter().map(|r| r.4).collect::<Vec<_>>()),
                ids: set.into_iter().map(|r| r.0).collect(),
            })
            .collect();
        Self { rows }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn o(id: &str, failed: bool, score: f64) -> Outcome {
        Outcome { id: id.into(), failed, score }
    }

    #[test]
    fn sets_partition_the_scenarios() {
        let a = [o("s1", true, 0.0), o("s2", true, 0.0), o("s3", false, 0.9), o("s4", false, 1.0)];
        let b = [o("s1", true, 0.0), o("s2", false, 0.8), o("s3", true, 0.0), o("s4", false, 0.7)];
        let soe =
            [o("s1", true, 0.0), o("s2", false, 0.85), o("s3", false, 0.9), o("s4", true, 0.0)];
        let t = FailureSets::new(&a, &b, &soe);
        let counts: Vec<(usize, usize)> =
            t.rows.iter().map(|r| (r.scenarios, r.soe_fails)).collect();
        assert_eq!(counts, vec![(1, 1), (1, 0), (1, 0), (1, 1)]);
        assert_eq!(t.rows[1].ids, vec!["s2".to_string()]);
        assert!((t.rows[1].mean_soe - 0.85).abs() < 1e-12);
        // A scenario missing from one policy is left out, not guessed.
        let t = FailureSets::new(&a[..3], &b, &soe);
        assert_eq!(t.rows.iter().map(|r| r.scenarios).sum::<usize>(), 3);
    }
}
