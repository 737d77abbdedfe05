//! Checkpoint selection: the paper keeps, per training run, the epoch with the best closed-loop
//! score on the selection split ("early-stage CL superiority": it is often not the last epoch,
//! nor the one with the best open-loop loss).

use serde::{Deserialize, Serialize};

/// One epoch's closed-loop score on the selection split.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct EpochScore {
    /// Epoch from 1.
    pub epoch: usize,
    /// Mean scenario score in [0, 1].
    pub score: f64,
}

/// The best epoch; ties go to the earliest epoch (the cheaper model to have trained, and a
/// rule that does not depend on evaluation order). Non-finite scores never win. `None` when
/// no epoch has a finite score.
pub fn best_epoch(scores: &[EpochScore]) -> Option<EpochScore> {
    let mut best: Option<EpochScore> = None;
    for s in scores.iter().filter(|s| s.score.is_finite()) {
        best = match best {
            Some(b) if b.score > s.score || (b.score == s.score && b.epoch <= s.epoch) => Some(b),
            _ => Some(*s),
        };
    }
    best
}

#[cfg(test)]
mod tests {
    use super::*;

    fn e(epoch: usize, score: f64) -> EpochScore {
        EpochScore { epoch, score }
    }

    #[test]
    fn best_then_earliest() {
        let s = [e(1, 0.5), e(2, 0.7), e(3, 0.7), e(4, f64::NAN), e(5, 0.6)];
        assert_eq!(best_epoch(&s).unwrap().epoch, 2);
        let s = [e(3, 0.7), e(2, 0.7)];
        assert_eq!(best_epoch(&s).unwrap().epoch, 2);
        assert!(best_epoch(&[e(1, f64::NAN)]).is_none());
        assert!(best_epoch(&[]).is_none());
    }
}
