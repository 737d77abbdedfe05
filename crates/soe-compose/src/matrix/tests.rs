use super::*;
use proptest::prelude::*;

/// The paper's Table 3 (Val14 CL-NR of Pluto w/o): (a) four runs, (b) four checkpoints of one run.
const PAPER_A: &str = "model,m1,m2,m3,m4
m1,89.43,90.90,89.84,89.36
m2,90.70,90.26,90.94,91.14
m3,89.87,90.78,89.80,90.63
m4,90.23,90.96,90.59,89.33
";
const PAPER_B: &str = "model,m1,m2,m3,m4
m1,89.24,90.00,89.23,89.04
m2,89.82,89.80,89.89,89.47
m3,89.31,89.50,89.21,89.70
m4,89.25,89.38,89.75,89.07
";

#[test]
fn the_papers_matrices() {
    // Ablation table (b): the paper states lambda = 0.20.
    let b = ScoreMatrix::from_csv(PAPER_B, "paper-b.csv").unwrap();
    assert!((b.lambda() - 0.20).abs() < 0.005, "{}", b.lambda());
    // Table (a): the paper's text says 0.85, but its own printed cells give 0.79
    // (mean off-diagonal 90.495 - mean diagonal 89.705); docs/results.md records this.
    let a = ScoreMatrix::from_csv(PAPER_A, "paper-a.csv").unwrap();
    assert!((a.lambda() - 0.79).abs() < 0.001, "{}", a.lambda());
    // Its best pair is (m2, m4) = 91.14, theta = 91.14 - max(90.26, 89.33) = 0.88.
    assert_eq!(a.best_pair(), Some((1, 3)));
    assert!((a.theta(1, 3) - 0.88).abs() < 1e-9);
    let s = a.stats(&StatsConfig::default()).unwrap();
    assert_eq!((s.pairs[s.best].a, s.pairs[s.best].b), (1, 3));
    assert_eq!(s.better_expert, 1);
    assert!(s.lambda_ci.is_none() && s.best_vs_better_expert.is_none());
    // CSV round trip.
    let again = ScoreMatrix::from_csv(&a.to_csv(), "x").unwrap();
    assert_eq!(again.means, a.means);
}

#[test]
fn malformed_matrix_files_name_the_place() {
    let cases = [
        ("", "empty file"),
        ("model,a\na,1\n", "at least 2"),
        ("model,a,b\na,1,2\n", "square"),
        ("model,a,b\na,1,2\nc,3,4\n", "line 3, column 1"),
        ("model,a,b\na,1,x\nb,3,4\n", "line 2, column 3"),
        ("model,a,b\na,1,NaN\nb,3,4\n", "not finite"),
        ("model,a,b\na,1\nb,3,4\n", "line 2"),
    ];
    for (text, want) in cases {
        let e = ScoreMatrix::from_csv(text, "m.csv").unwrap_err().to_string();
        assert!(e.starts_with("m.csv: ") && e.contains(want), "{text:?}: {e}");
    }
}

fn matrix(cells: Vec<Vec<Vec<f64>>>) -> ScoreMatrix {
    let m = cells.len();
    let n = cells[0][0].len();
    ScoreMatrix::from_per_scenario(
        (0..m).map(|i| format!("m{i}")).collect(),
        (0..n).map(|i| format!("s{i}")).collect(),
        cells,
    )
    .unwrap()
}

#[test]
fn intervals_cover_the_point_and_shrink_to_it_without_noise() {
    // Two experts failing different scenarios, SoE fixing both: every scenario improves.
    let a = vec![1.0, 0.0, 1.0, 1.0, 0.0, 1.0, 1.0, 1.0];
    let b = vec![0.0, 1.0, 1.0, 1.0, 1.0, 0.0, 1.0, 1.0];
    let soe = vec![1.0; 8];
    let m = matrix(vec![vec![a.clone(), soe.clone()], vec![soe.clone(), b.clone()]]);
    let s = m.stats(&StatsConfig::default()).unwrap();
    assert!((s.lambda - 0.25).abs() < 1e-12);
    let ci = s.lambda_ci.unwrap();
    assert!(ci.lo <= s.lambda && s.lambda <= ci.hi, "{ci:?}");
    let t = s.best_vs_better_expert.unwrap();
    assert_eq!((t.wins, t.losses, t.ties), (2, 0, 6));
    assert!(t.p_value > 0.2, "2 wins of 8 is no evidence: {t:?}");
    // Identical columns: zero-width intervals.
    let same = matrix(vec![vec![a.clone(), a.clone()], vec![a.clone(), a.clone()]]);
    let s = same.stats(&StatsConfig::default()).unwrap();
    let ci = s.lambda_ci.unwrap();
    assert_eq!((ci.lo, ci.hi), (0.0, 0.0));
    assert_eq!(s.best_vs_better_expert.unwrap().p_value, 1.0);
}

#[test]
fn a_consistent_improvement_is_significant() {
    let n = 60;
    let x: Vec<f64> = (0..n).map(|i| 0.5 + 0.004 * (i % 7) as f64 + 0.05).collect();
    let y: Vec<f64> = (0..n).map(|i| 0.5 + 0.004 * (i % 7) as f64).collect();
    let t = paired_test(&x, &y, &StatsConfig::default());
    assert!(t.p_value < 0.001, "{t:?}");
    assert!((t.mean_diff - 0.05).abs() < 1e-12);
    assert!(t.ci.lo > 0.04 && t.ci.hi < 0.06, "{:?}", t.ci);
}

#[test]
fn stats_are_the_same_bytes_every_time() {
    let a: Vec<f64> = (0..30).map(|i| ((i * 37) % 11) as f64 / 10.0).collect();
    let b: Vec<f64> = (0..30).map(|i| ((i * 13) % 7) as f64 / 7.0).collect();
    let m = matrix(vec![vec![a.clone(), b.clone()], vec![b.clone(), a.clone()]]);
    let s1 = serde_json::to_string(&m.stats(&StatsConfig::default()).unwrap()).unwrap();
    let s2 = serde_json::to_string(&m.stats(&StatsConfig::default()).unwrap()).unwrap();
    assert_eq!(s1, s2);
}

#[test]
fn ragged_or_nan_scores_are_refused() {
    let e = ScoreMatrix::from_per_scenario(
        vec!["a".into(), "b".into()],
        vec!["s0".into()],
        vec![vec![vec![1.0], vec![1.0]], vec![vec![1.0], vec![f64::NAN]]],
    )
    .unwrap_err()
    .to_string();
    assert!(e.contains("(b, b)") && e.contains("s0"), "{e}");
    assert!(
        ScoreMatrix::from_per_scenario(
            vec!["a".into(), "b".into()],
            vec!["s0".into()],
            vec![vec![vec![1.0], vec![]], vec![vec![1.0], vec![1.0]]],
        )
        .is_err()
    );
}

proptest! {
    /// lambda is the mean over pairs of (SoE - mean of its two experts), and the best pair's
    /// theta is at least every other pair's score minus the best single expert.
    #[test]
    fn lambda_and_theta_identities(vals in proptest::collection::vec(0.0f64..1.0, 9)) {
        let means: Vec<Vec<f64>> = vals.chunks(3).map(|r| r.to_vec()).collect();
        let m = ScoreMatrix::from_means(vec!["a".into(), "b".into(), "c".into()], means.clone()).unwrap();
        let mut acc = 0.0;
        for a in 0..3 {
            for b in (0..3).filter(|&b| b != a) {
                acc += means[a][b] - (means[a][a] + means[b][b]) / 2.0;
                prop_assert!(m.theta(a, b) <= means[a][b] - means[a][a] + 1e-12);
            }
        }
        prop_assert!((m.lambda() - acc / 6.0).abs() < 1e-12);
        let (ba, bb) = m.best_pair().unwrap();
        for a in 0..3 {
            for b in (0..3).filter(|&b| b != a) {
                prop_assert!(means[ba][bb] >= means[a][b]);
            }
        }
    }

    /// Intervals are ordered, p-values are probabilities and the win/loss/tie counts add up.
    #[test]
    fn lambda_interval_is_ordered(bits in proptest::collection::vec(proptest::bool::ANY, 4 * 12)) {
        let col = |k: usize| -> Vec<f64> { (0..12).map(|s| f64::from(u8::from(bits[k * 12 + s]))).collect() };
        let m = matrix(vec![vec![col(0), col(1)], vec![col(2), col(3)]]);
        let cfg = StatsConfig { resamples: 300, permutations: 300, ..StatsConfig::default() };
        let s = m.stats(&cfg).unwrap();
        let ci = s.lambda_ci.unwrap();
        prop_assert!(ci.lo <= ci.hi);
        let t = s.best_vs_better_expert.unwrap();
        prop_assert!(t.p_value > 0.0 && t.p_value <= 1.0);
        prop_assert_eq!(t.wins + t.losses + t.ties, 12);
    }
}
