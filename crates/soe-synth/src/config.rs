//! What to generate: the seed, the four splits with their per-family counts, and the
//! distribution shift of the test split. Serde with `deny_unknown_fields`, so a typo in a
//! profile file is an error rather than a silently ignored knob.

use crate::SynthError;
use serde::{Deserialize, Serialize};
use soe_scenario::ScenarioType;
use std::collections::BTreeMap;

/// The four splits (DESIGN.md section 3).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, PartialOrd, Ord, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Split {
    /// Demonstrations to train on.
    Train,
    /// Held-out scenarios of the training distribution (like Train14).
    TrainVal,
    /// Fresh scenarios of the same distribution (like Val14); checkpoint selection.
    Val,
    /// Fresh scenarios with the configured distribution shift (like Test14).
    Test,
}

impl Split {
    /// All splits in generation order.
    pub const ALL: [Split; 4] = [Split::Train, Split::TrainVal, Split::Val, Split::Test];

    /// The folder and id name.
    pub fn name(&self) -> &'static str {
        match self {
            Split::Train => "train",
            Split::TrainVal => "train-val",
            Split::Val => "val",
            Split::Test => "test",
        }
    }

    /// Parses a split name.
    pub fn from_name(name: &str) -> Option<Split> {
        Split::ALL.into_iter().find(|s| s.name() == name)
    }
}

/// How the world of a split departs from the training distribution. [`Shift::none`] is the
/// training distribution itself.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Shift {
    /// Multiplies every traffic inflow and initial density (1 = training density).
    pub density_scale: f64,
    /// Added to every speed limit, m/s (the expert and traffic drive faster accordingly).
    pub speed_limit_delta: f64,
    /// Multiplies pedestrian and cyclist rates.
    pub pedestrian_scale: f64,
    /// Added to every lane width, m (negative: narrower lanes than in training).
    pub lane_width_delta: f64,
}

impl Shift {
    /// No shift: the training distribution.
    pub const fn none() -> Self {
        Self {
            density_scale: 1.0,
            speed_limit_delta: 0.0,
            pedestrian_scale: 1.0,
            lane_width_delta: 0.0,
        }
    }

    /// The test shift of the built-in profiles: 35 % denser traffic, speed limits 3 m/s
    /// (about 11 km/h) higher, 50 % more pedestrians and cyclists, lanes 0.2 m narrower.
    /// The limit shift moves the 30..80 km/h grid off itself, so no test limit occurs in
    /// training.
    pub const fn test_default() -> Self {
        Self {
            density_scale: 1.35,
            speed_limit_delta: 3.0,
            pedestrian_scale: 1.5,
            lane_width_delta: -0.2,
        }
    }

    fn check(&self) -> Result<(), SynthError> {
        let ok = self.density_scale.is_finite()
            && (0.1..=4.0).contains(&self.density_scale)
            && self.speed_limit_delta.is_finite()
            && (-3.0..=8.0).contains(&self.speed_limit_delta)
            && self.pedestrian_scale.is_finite()
            && (0.0..=5.0).contains(&self.pedestrian_scale)
            && self.lane_width_delta.is_finite()
            && (-0.4..=0.6).contains(&self.lane_width_delta);
        if ok {
            Ok(())
        } else {
            Err(SynthError::Config(format!(
                "shift {self:?} is out of range (density 0.1..4, speed -3..8 m/s, \
                 pedestrians 0..5, lane width -0.4..0.6 m)"
            )))
        }
    }
}

impl Default for Shift {
    fn default() -> Self {
        Self::none()
    }
}

/// Scenario counts of one split: a default per family and optional per-family overrides
/// keyed by nuPlan's type name (e.g. `"changing_lane"`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct FamilyCounts {
    /// Scenarios per family unless overridden.
    pub per_family: usize,
    /// Overrides by type name.
    #[serde(default)]
    pub overrides: BTreeMap<String, usize>,
}

impl FamilyCounts {
    /// The same count for every family.
    pub fn uniform(per_family: usize) -> Self {
        Self { per_family, overrides: BTreeMap::new() }
    }

    /// The count for one family.
    pub fn count(&self, family: ScenarioType) -> usize {
        self.overrides.get(family.name()).copied().unwrap_or(self.per_family)
    }
}

/// Counts of every split.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SplitSizes {
    /// `train`.
    pub train: FamilyCounts,
    /// `train-val`.
    pub train_val: FamilyCounts,
    /// `val`.
    pub val: FamilyCounts,
    /// `test`.
    pub test: FamilyCounts,
}

impl SplitSizes {
    /// The counts of one split.
    pub fn of(&self, split: Split) -> &FamilyCounts {
        match split {
            Split::Train => &self.train,
            Split::TrainVal => &self.train_val,
            Split::Val => &self.val,
            Split::Test => &self.test,
        }
    }
}

/// Everything generation depends on. Same config, same bytes.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SynthConfig {
    /// Profile name (recorded in the manifest).
    pub name: String,
    /// Master seed of all splits.
    pub seed: u64,
    /// Scenario counts.
    pub splits: SplitSizes,
    /// Distribution shift of the `test` split (the other splits use [`Shift::none`]).
    pub test_shift: Shift,
    /// Attempts per scenario before a family gives up (each attempt is a fresh layout and
    /// traffic draw; a failed attempt is one whose expert run broke a quality check).
    #[serde(default = "default_attempts")]
    pub max_attempts: u32,
}

fn default_attempts() -> u32 {
    40
}

impl SynthConfig {
    /// A built-in profile: `tiny` (1 per family per split; CI), `default` (16 per family to
    /// train on, 8 in val and test), `research` (the default world with 8 per family in
    /// train_val) or `paper` (100 per family in val and test).
    pub fn profile(name: &str) -> Result<Self, SynthError> {
        // The profiles are the files in `data/world/`, compiled in, so that a fresh clone and
        // an installed binary agree and the files stay the documentation of the profiles.
        let text = match name {
            "tiny" => include_str!("../profiles/world/tiny.ron"),
            "default" => include_str!("../profiles/world/default.ron"),
            "research" => include_str!("../profiles/world/research.ron"),
            "paper" => include_str!("../profiles/world/paper.ron"),
            other => {
                return Err(SynthError::Config(format!(
                    "unknown profile `{other}` (expected tiny, default, research or paper)"
                )));
            }
        };
        Self::from_ron(text).map_err(|e| SynthError::Config(format!("data/world/{name}.ron: {e}")))
    }

    /// The shift a split is generated with.
    pub fn shift_of(&self, split: Split) -> Shift {
        if split == Split::Test { self.test_shift } else { Shift::none() }
    }

    /// Checks the values serde cannot: known family names, sane shift and attempt counts.
    pub fn validate(&self) -> Result<(), SynthError> {
        self.test_shift.check()?;
        if self.max_attempts == 0 || self.max_attempts > 1000 {
            return Err(SynthError::Config(format!(
                "max_attempts {} must be in 1..=1000",
                self.max_attempts
            )));
        }
        for split in Split::ALL {
            for name in self.splits.of(split).overrides.keys() {
                if !ScenarioType::CHALLENGE.iter().any(|t| t.name() == name) {
                    return Err(SynthError::Config(format!(
                        "splits.{}: `{name}` is not one of the 14 challenge types",
                        split.name()
                    )));
                }
            }
        }
        Ok(())
    }

    /// Parses a RON config and validates it.
    pub fn from_ron(text: &str) -> Result<Self, SynthError> {
        let cfg: SynthConfig =
            ron::from_str(text).map_err(|e| SynthError::Config(format!("config: {e}")))?;
        cfg.validate()?;
        Ok(cfg)
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;

    #[test]
    fn profiles_have_the_promised_sizes() {
        let tiny = SynthConfig::profile("tiny").unwrap();
        for s in Split::ALL {
            assert_eq!(tiny.splits.of(s).count(ScenarioType::ChangingLane), 1);
        }
        let d = SynthConfig::profile("default").unwrap();
        assert!(d.splits.val.per_family >= 8 && d.splits.test.per_family >= 8);
        let p = SynthConfig::profile("paper").unwrap();
        assert_eq!(p.splits.val.per_family, 100);
        // The research world is the default one with a larger selection split, so that its
        // val and test scores compare with the default run's.
        let r = SynthConfig::profile("research").unwrap();
        assert_eq!(r.name, "research");
        assert_eq!(
            (r.splits.train.clone(), r.splits.val.clone(), r.splits.test.clone()),
            (d.splits.train.clone(), d.splits.val.clone(), d.splits.test.clone())
        );
        assert_eq!(r.splits.train_val.per_family, 2 * d.splits.train_val.per_family);
        for cfg in [&tiny, &d, &r, &p] {
            assert_eq!(cfg.seed, 0x50E_5E17, "{}", cfg.name);
            assert_eq!(cfg.test_shift, Shift::test_default(), "{}", cfg.name);
            assert_eq!(cfg.max_attempts, 40, "{}", cfg.name);
        }
        assert_eq!(
            (tiny.name.as_str(), d.name.as_str(), p.name.as_str()),
            ("tiny", "default", "paper")
        );
        assert!(SynthConfig::profile("huge").is_err());
    }

    #[test]
    fn unknown_fields_and_families_are_rejected() {
        let cfg = SynthConfig::profile("tiny").unwrap();
        let text = ron::to_string(&cfg).unwrap();
        assert_eq!(SynthConfig::from_ron(&text).unwrap(), cfg);
        let typo = text.replacen("seed", "sead", 1);
        assert!(SynthConfig::from_ron(&typo).is_err());
        let mut bad = cfg.clone();
        bad.splits.val.overrides.insert("flying".into(), 3);
        assert!(bad.validate().is_err());
    }
}
