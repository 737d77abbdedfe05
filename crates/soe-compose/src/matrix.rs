//! The m x m score matrix of the paper (row a, column b: the SoE policy with experts a then b;
//! diagonal: the single expert) and its statistics:
//!
//! - lambda = mean over the SoE policies (off-diagonal) minus mean over the experts (diagonal);
//! - theta(a, b) = f(SoE(a, b)) - max(f(a), f(b));
//! - the best pair: the largest off-diagonal score (ties: first in row-major order).
//!
//! The paper reports these as point values. Here each comes with a percentile bootstrap
//! interval that resamples scenarios with replacement and keeps every policy's score of a
//! scenario together (paired resampling), and the chosen pair with a paired sign-flip
//! permutation test against its better expert. All randomness is a seeded SplitMix64.

use crate::ComposeError;
use crate::rng::SplitMix64;
use serde::{Deserialize, Serialize};
use std::path::Path;

/// Scores of every ordered pair and every single expert.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScoreMatrix {
    /// Model names, index order.
    pub names: Vec<String>,
    /// Scenario ids of the per-scenario scores (empty when only means are known).
    pub scenarios: Vec<String>,
    /// `per_scenario[a][b][s]`: score of policy (a, b) on scenario s (empty when unknown).
    pub per_scenario: Vec<Vec<Vec<f64>>>,
    /// `means[a][b]`: mean over scenarios.
    pub means: Vec<Vec<f64>>,
}

/// A two-sided percentile interval.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Interval {
    /// Lower bound.
    pub lo: f64,
    /// Upper bound.
    pub hi: f64,
    /// Coverage, e.g. 0.95.
    pub level: f64,
}

/// One ordered pair's numbers.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PairStat {
    /// Expert a (runs n-1 of every n calls).
    pub a: usize,
    /// Expert b.
    pub b: usize,
    /// SoE score.
    pub score: f64,
    /// theta = score - max(f(a), f(b)).
    pub theta: f64,
    /// Bootstrap interval of theta (per-scenario scores only).
    pub theta_ci: Option<Interval>,
}

/// A paired comparison of two policies over the same scenarios.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct PairedTest {
    /// Scenarios.
    pub n: usize,
    /// Mean of x - y.
    pub mean_diff: f64,
    /// Bootstrap interval of the mean difference.
    pub ci: Interval,
    /// Two-sided p-value of the sign-flip permutation test (H0: the per-scenario differences
    /// are symmetric about 0).
    pub p_value: f64,
    /// Scenarios where x scores higher.
    pub wins: usize,
    /// Scenarios where y scores higher.
    pub losses: usize,
    /// Equal scores.
    pub ties: usize,
}

/// Everything the paper reports about one matrix, with intervals.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct MatrixStats {
    /// lambda.
    #[serde(deserialize_with = "crate::nan::or_null")]
    pub lambda: f64,
    /// Its bootstrap interval (per-scenario scores only).
    pub lambda_ci: Option<Interval>,
    /// Every ordered pair, row-major.
    pub pairs: Vec<PairStat>,
    /// The best pair (index into `pairs`).
    pub best: usize,
    /// The best pair against its better expert (per-scenario scores only).
    pub best_vs_better_expert: Option<PairedTest>,
    /// The better expert of the best pair.
    pub better_expert: usize,
}

/// Bootstrap and permutation settings.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct StatsConfig {
    /// Bootstrap resamples.
    pub resamples: usize,
    /// Sign-flip permutations.
    pub permutations: usize,
    /// Interval coverage.
    pub level: f64,
    /// Seed of every draw.
    pub seed: u64,
}

impl Default for StatsConfig {
    fn default() -> Self {
        Self { resamples: 2000, permutations: 10_000, level: 0.95, seed: 0x50E }
    }
}

fn mean(v: &[f64]) -> f64 {
    if v.is_empty() { f64::NAN } else { v.iter().sum::<f64>() / v.len() as f64 }
}

/// numpy's default (linear) quantile of sorted values.
fn quantile(sorted: &[f64], q: f64) -> f64 {
    if sorted.is_empty() {
        return f64::NAN;
    }
    let pos = q.clamp(0.0, 1.0) * (sorted.len() - 1) as f64;
    let lo = pos.floor() as usize;
    let hi = pos.ceil() as usize;
    sorted[lo] + (sorted[hi] - sorted[lo]) * (pos - lo as f64)
}

fn interval(mut draws: Vec<f64>, level: f64) -> Interval {
    draws.sort_by(f64::total_cmp);
    let a = (1.0 - level) / 2.0;
    Interval { lo: quantile(&draws, a), hi: quantile(&draws, 1.0 - a), level }
}

impl ScoreMatrix {
    /// A matrix from per-scenario scores `cells[a][b][s]`; every cell must hold one finite score
    /// per scenario.
    pub fn from_per_scenario(
        names: Vec<String>,
        scenarios: Vec<String>,
        cells: Vec<Vec<Vec<f64>>>,
    ) -> Result<Self, ComposeError> {
        let m = names.len();
        if cells.len() != m || cells.iter().any(|r| r.len() != m) {
            return Err(ComposeError::Scores(format!("cells are not {m} x {m}")));
        }
        for (a, row) in cells.iter().enumerate() {
            for (b, c) in row.iter().enumerate() {
                if c.len() != scenarios.len() {
                    return Err(ComposeError::Scores(format!(
                        "cell ({}, {}) has {} scores for {} scenarios",
                        names[a],
                        names[b],
                        c.len(),
                        scenarios.len()
                    )));
                }
                if let Some(s) = c.iter().position(|x| !x.is_finite()) {
                    return Err(ComposeError::Scores(format!(
                        "cell ({}, {}), scenario {}: non-finite score",
                        names[a], names[b], scenarios[s]
                    )));
                }
            }
        }
        let means = cells.iter().map(|r| r.iter().map(|c| mean(c)).collect()).collect();
        Ok(Self { names, scenarios, per_scenario: cells, means })
    }

    /// A matrix of means only (intervals and tests are then unavailable).
    pub fn from_means(names: Vec<String>, means: Vec<Vec<f64>>) -> Result<Self, ComposeError> {
        let m = names.len();
        if means.len() != m || means.iter().any(|r| r.len() != m) {
            return Err(ComposeError::Scores(format!("means are not {m} x {m}")));
        }
        Ok(Self { names, scenarios: Vec::new(), per_scenario: Vec::new(), means })
    }

    /// Number of models.
    pub fn len(&self) -> usize {
        self.names.len()
    }

    /// Whether there are no models.
    pub fn is_empty(&self) -> bool {
        self.names.is_empty()
    }

    fn has_scenarios(&self) -> bool {
        !self.per_scenario.is_empty() && !self.scenarios.is_empty()
    }

    /// lambda of a means matrix.
    fn lambda_of(means: &[Vec<f64>]) -> f64 {
        let m = means.len();
        let diag: Vec<f64> = (0..m).map(|i| means[i][i]).collect();
        let off: Vec<f64> = (0..m)
            .flat_map(|a| (0..m).filter(move |&b| b != a).map(move |b| (a, b)))
            .map(|(a, b)| means[a][b])
            .collect();
        mean(&off) - mean(&diag)
    }

    fn theta_of(means: &[Vec<f64>], a: usize, b: usize) -> f64 {
        means[a][b] - means[a][a].max(means[b][b])
    }

    /// lambda (NaN with fewer than two models).
    pub fn lambda(&self) -> f64 {
        Self::lambda_of(&self.means)
    }

    /// theta of the ordered pair (a, b).
    pub fn theta(&self, a: usize, b: usize) -> f64 {
        Self::theta_of(&self.means, a, b)
    }

    /// The best ordered pair (a != b); ties go to the first in row-major order.
    pub fn best_pair(&self) -> Option<(usize, usize)> {
        let m = self.len();
        let mut best: Option<(usize, usize)> = None;
        for a in 0..m {
            for b in (0..m).filter(|&b| b != a) {
                if best.is_none_or(|(i, j)| self.means[a][b] > self.means[i][j]) {
                    best = Some((a, b));
                }
            }
        }
        best
    }

    /// Means of a resample of scenarios.
    fn resampled_means(&self, idx: &[usize]) -> Vec<Vec<f64>> {
        self.per_scenario
            .iter()
            .map(|row| {
                row.iter()
                    .map(|c| idx.iter().map(|&s| c[s]).sum::<f64>() / idx.len() as f64)
                    .collect()
            })
            .collect()
    }

    /// Draws `resamples` bootstrap index sets and maps each to a statistic.
    fn bootstrap(&self, cfg: &StatsConfig, stat: impl Fn(&[Vec<f64>]) -> f64) -> Option<Interval> {
        if !self.has_scenarios() || cfg.resamples == 0 {
            return None;
        }
        let n = self.scenarios.len();
        let mut rng = SplitMix64::new(cfg.seed);
        let mut idx = vec![0usize; n];
        let draws: Vec<f64> = (0..cfg.resamples)
            .map(|_| {
                for i in idx.iter_mut() {
                    *i = rng.below(n);
                }
                stat(&self.resampled_means(&idx))
            })
            .collect();
        Some(interval(draws, cfg.level))
    }

    /// All statistics of the matrix. Needs at least two models.
    pub fn stats(&self, cfg: &StatsConfig) -> Result<MatrixStats, ComposeError> {
        let Some((ba, bb)) = self.best_pair() else {
            return Err(ComposeError::Scores("a score matrix needs at least two models".into()));
        };
        let m = self.len();
        let pairs: Vec<PairStat> = (0..m)
            .flat_map(|a| (0..m).filter(move |&b| b != a).map(move |b| (a, b)))
            .map(|(a, b)| PairStat {
                a,
                b,
                score: self.means[a][b],
                theta: self.theta(a, b),
                theta_ci: bootstrap_theta(self, a, b, cfg),
            })
            .collect();
        let best = pairs.iter().position(|p| p.a == ba && p.b == bb).unwrap_or(0);
        let better = if self.means[ba][ba] >= self.means[bb][bb] { ba } else { bb };
        let test = if self.has_scenarios() {
            Some(paired_test(&self.per_scenario[ba][bb], &self.per_scenario[better][better], cfg))
        } else {
            None
        };
        Ok(MatrixStats {
            lambda: self.lambda(),
            lambda_ci: bootstrap_lambda(self, cfg),
            pairs,
            best,
            best_vs_better_expert: test,
            better_expert: better,
        })
    }

    /// Writes the means as CSV: names in the first row and column.
    pub fn to_csv(&self) -> String {
        let mut out = String::from("model");
        for n in &self.names {
            out.push(',');
            out.push_str(n);
        }
        out.push('\n');
        for (n, row) in self.names.iter().zip(&self.means) {
            out.push_str(n);
            for v in row {
                out.push_str(&format!(",{v}"));
            }
            out.push('\n');
        }
        out
    }

    /// Reads a square matrix of means from CSV (names in the first row and column, in the same
    /// order; diagonal = single experts). Errors name the file, line and column.
    pub fn from_csv_file(path: &Path) -> Result<Self, ComposeError> {
        let file = path.display().to_string();
        let text = std::fs::read_to_string(path).map_err(|e| ComposeError::Matrix {
            file: file.clone(),
            place: "file".into(),
            reason: e.to_string(),
        })?;
        Self::from_csv(&text, &file)
    }

    /// [`Self::from_csv_file`] on text; `file` names it in errors.
    pub fn from_csv(text: &str, file: &str) -> Result<Self, ComposeError> {
        let err = |place: String, reason: String| ComposeError::Matrix {
            file: file.to_string(),
            place,
            reason,
        };
        let mut rd = csv::ReaderBuilder::new()
            .has_headers(false)
            .flexible(true)
            .trim(csv::Trim::All)
            .from_reader(text.as_bytes());
        let mut rows = Vec::new();
        for (i, r) in rd.records().enumerate() {
            let r = r.map_err(|e| err(format!("line {}", i + 1), e.to_string()))?;
            rows.push(r.iter().map(str::to_string).collect::<Vec<_>>());
        }
        let Some(header) = rows.first() else {
            return Err(err("line 1".into(), "empty file".into()));
        };
        let names: Vec<String> = header.iter().skip(1).cloned().collect();
        let m = names.len();
        if m < 2 {
            return Err(err("line 1".into(), format!("{m} model names; at least 2 needed")));
        }
        if rows.len() != m + 1 {
            return Err(err(
                format!("line {}", rows.len().min(m + 1) + usize::from(rows.len() > m + 1)),
                format!("{} data rows for {m} models: the matrix must be square", rows.len() - 1),
            ));
        }
        let mut means = vec![vec![0.0; m]; m];
        for (a, row) in rows.iter().skip(1).enumerate() {
            let line = a + 2;
            if row.len() != m + 1 {
                return Err(err(
                    format!("line {line}"),
                    format!("{} values, expected {m}", row.len().saturating_sub(1)),
                ));
            }
            if row[0] != names[a] {
                return Err(err(
                    format!("line {line}, column 1"),
                    format!("row name `{}` must equal column name `{}`", row[0], names[a]),
                ));
            }
            for b in 0..m {
                let cell = &row[b + 1];
                let v: f64 = cell.parse().map_err(|_| {
                    err(
                        format!("line {line}, column {}", b + 2),
                        format!("`{cell}` is not a number"),
                    )
                })?;
                if !v.is_finite() {
                    return Err(err(
                        format!("line {line}, column {}", b + 2),
                        format!("`{cell}` is not finite"),
                    ));
                }
                means[a][b] = v;
            }
        }
        Self::from_means(names, means)
    }
}

/// Bootstrap interval of lambda.
pub fn bootstrap_lambda(m: &ScoreMatrix, cfg: &StatsConfig) -> Option<Interval> {
    m.bootstrap(cfg, ScoreMatrix::lambda_of)
}

/// Bootstrap interval of theta(a, b); the max inside theta is taken on each resample, as the
/// statistic is defined.
pub fn bootstrap_theta(m: &ScoreMatrix, a: usize, b: usize, cfg: &StatsConfig) -> Option<Interval> {
    m.bootstrap(cfg, |means| ScoreMatrix::theta_of(means, a, b))
}

/// Paired comparison of `x` against `y` (same scenarios, same order).
pub fn paired_test(x: &[f64], y: &[f64], cfg: &StatsConfig) -> PairedTest {
    let d: Vec<f64> = x.iter().zip(y).map(|(a, b)| a - b).collect();
    let n = d.len();
    let observed = mean(&d);
    let mut rng = SplitMix64::new(cfg.seed ^ 0xF11F);
    let boot: Vec<f64> = (0..cfg.resamples.max(1))
        .map(|_| (0..n).map(|_| d[rng.below(n.max(1))]).sum::<f64>() / n.max(1) as f64)
        .collect();
    let ci = if n == 0 {
        Interval { lo: f64::NAN, hi: f64::NAN, level: cfg.level }
    } else {
        interval(boot, cfg.level)
    };
    // Sign flips; the observed assignment counts once (p never 0).
    let mut extreme = 1usize;
    let tol = 1e-12;
    for _ in 0..cfg.permutations {
        let s: f64 = d.iter().map(|v| if rng.coin() { *v } else { -*v }).sum::<f64>();
        if (s / n.max(1) as f64).abs() >= observed.abs() - tol {
            extreme += 1;
        }
    }
    let p_value = if n == 0 { 1.0 } else { extreme as f64 / (cfg.permutations + 1) as f64 };
    PairedTest {
        n,
        mean_diff: observed,
        ci,
        p_value,
        wins: d.iter().filter(|v| **v > 0.0).count(),
        losses: d.iter().filter(|v| **v < 0.0).count(),
        ties: d.iter().filter(|v| **v == 0.0).count(),
    }
}

#[cfg(test)]
mod tests;
