//! Does choosing a pair on the selection split predict held-out scenarios? The theta of every
//! ordered pair on both splits, their Spearman rank correlation, and the chosen pair on both.

use crate::{ComposeError, ScoreMatrix};
use serde::{Deserialize, Serialize};

/// Selection-split theta against held-out theta over the ordered pairs of the same models.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SelectionTransfer {
    /// The ordered pairs `(a, b)`, a != b, row-major.
    pub pairs: Vec<(usize, usize)>,
    /// theta of each pair on the selection split.
    pub theta_select: Vec<f64>,
    /// theta of each pair on the held-out split.
    pub theta_heldout: Vec<f64>,
    /// Spearman's rank correlation of the two (average ranks for ties; NaN when either side
    /// is constant).
    #[serde(deserialize_with = "crate::nan::or_null")]
    pub spearman: f64,
    /// The chosen pair (best on the selection split).
    pub chosen: (usize, usize),
    /// Its theta on the selection split.
    pub chosen_theta_select: f64,
    /// Its theta on the held-out split.
    pub chosen_theta_heldout: f64,
}

impl SelectionTransfer {
    /// Compares `select` and `heldout`, two matrices of the same models in the same order.
    pub fn new(select: &ScoreMatrix, heldout: &ScoreMatrix) -> Result<Self, ComposeError> {
        if select.names != heldout.names {
            return Err(ComposeError::Scores(format!(
                "transfer: the matrices hold other models ({:?} against {:?})",
                select.names, heldout.names
            )));
        }
        let chosen = select
            .best_pair()
            .ok_or_else(|| ComposeError::Scores("transfer: fewer than two models".into()))?;
        let m = select.len();
        let pairs: Vec<(usize, usize)> =
            (0..m).flat_map(|a| (0..m).filter(move |&b| b != a).map(move |b| (a, b))).collect();
        let theta_select: Vec<f64> = pairs.iter().map(|&(a, b)| select.theta(a, b)).collect();
        let theta_heldout: Vec<f64> = pairs.iter().map(|&(a, b)| heldout.theta(a, b)).collect();
        Ok(Self {
            spearman: spearman(&theta_select, &theta_heldout),
            chosen,
            chosen_theta_select: select.theta(chosen.0, chosen.1),
            chosen_theta_heldout: heldout.theta(chosen.0, chosen.1),
            pairs,
            theta_select,
            theta_heldout,
        })
    }
}

/// Ranks from 1, ties sharing their average rank.
fn ranks(x: &[f64]) -> Vec<f64> {
    let mut idx: Vec<usize> = (0..x.len()).collect();
    idx.sort_by(|&i, &j| x[i].total_cmp(&x[j]));
    let mut r = vec![0.0; x.len()];
    let mut i = 0;
    while i < idx.len() {
        let mut j = i;
        while j + 1 < idx.len() && x[idx[j + 1]] == x[idx[i]] {
            j += 1;
        }
        let avg = (i + j) as f64 / 2.0 + 1.0;
        for &k in &idx[i..=j] {
            r[k] = avg;
        }
        i = j + 1;
    }
    r
}

/// Spearman's rho: the Pearson correlation of the ranks.
pub fn spearman(x: &[f64], y: &[f64]) -> f64 {
    let n = x.len().min(y.len());
    if n < 2 {
        return f64::NAN;
    }
    let (rx, ry) = (ranks(&x[..n]), ranks(&y[..n]));
    let mean = (n as f64 + 1.0) / 2.0;
    let (mut sxy, mut sxx, mut syy) = (0.0, 0.0, 0.0);
    for (a, b) in rx.iter().zip(&ry) {
        sxy += (a - mean) * (b - mean);
        sxx += (a - mean) * (a - mean);
        syy += (b - mean) * (b - mean);
    }
    if sxx == 0.0 || syy == 0.0 { f64::NAN } else { sxy / (sxx * syy).sqrt() }
}

#[cfg(test)]
#[allow(clippy::unwrap_used)]
mod tests {
    use super::*;
    use proptest::prelude::*;

    #[test]
    fn spearman_of_known_rankings() {
        assert!((spearman(&[1.0, 2.0, 3.0, 4.0], &[10.0, 20.0, 30.0, 40.0]) - 1.0).abs() < 1e-12);
        assert!((spearman(&[1.0, 2.0, 3.0, 4.0], &[4.0, 3.0, 2.0, 1.0]) + 1.0).abs() < 1e-12);
        // d = (0, -1, 1, 0): rho = 1 - 6 * 2 / (4 * 15) = 0.8.
        assert!((spearman(&[1.0, 2.0, 3.0, 4.0], &[1.0, 3.0, 2.0, 4.0]) - 0.8).abs() < 1e-12);
        assert!(spearman(&[1.0, 1.0, 1.0], &[1.0, 2.0, 3.0]).is_nan());
        // Ties share ranks: x ranks (1.5, 1.5, 3), y ranks (1, 2, 3) -> rho = sqrt(3) / 2.
        let r = spearman(&[5.0, 5.0, 7.0], &[1.0, 2.0, 3.0]);
        assert!((r - 3f64.sqrt() / 2.0).abs() < 1e-12, "{r}");
    }

    proptest! {
        #[test]
        fn spearman_is_bounded_and_invariant_under_monotone_maps(
            xs in proptest::collection::vec(-100.0f64..100.0, 3..20)
        ) {
            let ys: Vec<f64> = xs.iter().map(|x| x.powi(3) + 2.0).collect();
            let r = spearman(&xs, &ys);
            let distinct = xs.iter().any(|x| *x != xs[0]);
            if distinct {
                prop_assert!((r - 1.0).abs() < 1e-9);
            }
            let zs: Vec<f64> = xs.iter().rev().copied().collect();
            let q = spearman(&xs, &zs);
            prop_assert!(q.is_nan() || (-1.0 - 1e-12..=1.0 + 1e-12).contains(&q));
        }
    }

    #[test]
    fn the_chosen_pair_and_thetas_come_from_the_two_matrices() {
        let names = vec!["a".to_string(), "b".to_string(), "c".to_string()];
        let sel = ScoreMatrix::from_means(
            names.clone(),
            vec![vec![0.5, 0.7, 0.4], vec![0.5, 0.6, 0.6], vec![0.3, 0.2, 0.4]],
        )
        .unwrap();
        let held = ScoreMatrix::from_means(
            names,
            vec![vec![0.5, 0.55, 0.5], vec![0.6, 0.5, 0.4], vec![0.3, 0.45, 0.4]],
        )
        .unwrap();
        let t = SelectionTransfer::new(&sel, &held).unwrap();
        assert_eq!(t.pairs.len(), 6);
        assert_eq!(t.chosen, (0, 1));
        assert!((t.chosen_theta_select - 0.1).abs() < 1e-12);
        assert!((t.chosen_theta_heldout - 0.05).abs() < 1e-12);
        assert!(t.spearman.is_finite());
    }
}
