//! The devkit's statistics (`MetricStatisticsType`) and its summary functions: NaN-ignoring
//! max / min / mean and the 90th percentile with numpy 1.23's `closest_observation` rule.
//!
//! Every metric result can list its statistics in the order the devkit emits them, which is
//! what the fixture harness compares.

use serde::{Deserialize, Serialize};

/// The kind of a statistic (devkit `MetricStatisticsType`).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[allow(missing_docs)]
pub enum StatType {
    Max,
    Min,
    P90,
    Mean,
    Value,
    Velocity,
    Boolean,
    Ratio,
    Count,
}

impl StatType {
    /// The devkit's `str(statistic.type)` ("MAX", "BOOLEAN", ...).
    pub fn name(&self) -> &'static str {
        match self {
            Self::Max => "MAX",
            Self::Min => "MIN",
            Self::P90 => "P90",
            Self::Mean => "MEAN",
            Self::Value => "VALUE",
            Self::Velocity => "VELOCITY",
            Self::Boolean => "BOOLEAN",
            Self::Ratio => "RATIO",
            Self::Count => "COUNT",
        }
    }
}

/// One statistic: booleans and counts are carried as 0/1 and integers in `value`.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Statistic {
    /// Kind.
    pub kind: StatType,
    /// Value.
    pub value: f64,
}

impl Statistic {
    /// A statistic of `kind`.
    pub fn new(kind: StatType, value: f64) -> Self {
        Self { kind, value }
    }
    /// A BOOLEAN statistic.
    pub fn boolean(b: bool) -> Self {
        Self::new(StatType::Boolean, if b { 1.0 } else { 0.0 })
    }
    /// A COUNT statistic.
    pub fn count(n: usize) -> Self {
        Self::new(StatType::Count, n as f64)
    }
}

/// A time series as the devkit reports it.
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct TimeSeries {
    /// Time stamps, microseconds.
    pub time_stamps: Vec<i64>,
    /// Values.
    pub values: Vec<f64>,
}

/// Plain mean (`np.mean`); NaN for an empty slice.
pub fn mean(v: &[f64]) -> f64 {
    if v.is_empty() {
        return f64::NAN;
    }
    v.iter().sum::<f64>() / v.len() as f64
}

/// `np.nanmean`.
pub fn nanmean(v: &[f64]) -> f64 {
    let k: Vec<f64> = v.iter().copied().filter(|x| !x.is_nan()).collect();
    mean(&k)
}

/// `np.nanmax` (NaN when every value is NaN or the slice is empty).
pub fn nanmax(v: &[f64]) -> f64 {
    v.iter()
        .copied()
        .filter(|x| !x.is_nan())
        .fold(f64::NAN, |a, b| if a.is_nan() || b > a { b } else { a })
}

/// `np.nanmin`.
pub fn nanmin(v: &[f64]) -> f64 {
    v.iter()
        .copied()
        .filter(|x| !x.is_nan())
        .fold(f64::NAN, |a, b| if a.is_nan() || b < a { b } else { a })
}

/// `np.nanpercentile(v, 90, method='closest_observation')` as numpy 1.23 computes it: the
/// sorted sample at index `floor(n*0.9 - 1.5)` when that index is even and the fraction is
/// exactly zero, else the next one (numpy 1.24 moved the index; the fixtures follow 1.23).
pub fn p90(v: &[f64]) -> f64 {
    percentile_closest_observation(v, 90.0)
}

/// numpy 1.23's `closest_observation` percentile (NaNs ignored).
pub fn percentile_closest_observation(v: &[f64], q: f64) -> f64 {
    let mut s: Vec<f64> = v.iter().copied().filter(|x| !x.is_nan()).collect();
    if s.is_empty() {
        return f64::NAN;
    }
    s.sort_by(f64::total_cmp);
    let n = s.len();
    let index = (n as f64 * (q / 100.0)) - 1.0 - 0.5;
    let prev = index.floor();
    let gamma = index - prev;
    let pick = if gamma == 0.0 && prev.rem_euclid(2.0) == 0.0 { prev } else { prev + 1.0 };
    let k = if pick < 0.0 { 0 } else { (pick as usize).min(n - 1) };
    s[k]
}

/// MAX, MIN, MEAN, P90 of a series, in that order (`_compute_time_series_statistic`).
pub fn series_statistics(values: &[f64]) -> Vec<Statistic> {
    vec![
        Statistic::new(StatType::Max, nanmax(values)),
        Statistic::new(StatType::Min, nanmin(values)),
        Statistic::new(StatType::Mean, nanmean(values)),
        Statistic::new(StatType::P90, p90(values)),
    ]
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn p90_follows_numpy_1_23() {
        // Values printed by numpy 1.23.4 for arange(n).
        let r = |n: usize| p90(&(0..n).map(|k| k as f64).collect::<Vec<_>>());
        assert_eq!(r(15), 12.0);
        assert_eq!(r(25), 22.0);
        assert_eq!(r(5), 4.0);
        assert_eq!(r(12), 10.0);
        assert_eq!(r(1), 0.0);
    }

    #[test]
    fn nan_aware_summaries() {
        let v = [1.0, f64::NAN, 3.0];
        assert_eq!(nanmax(&v), 3.0);
        assert_eq!(nanmin(&v), 1.0);
        assert_eq!(nanmean(&v), 2.0);
        assert_eq!(nanmin(&[f64::INFINITY, 2.0]), 2.0);
    }
}
