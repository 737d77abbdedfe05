//! The map-compliance multipliers and the speed limit: `drivable_area_compliance`,
//! `driving_direction_compliance` and `speed_limit_compliance` (the devkit files of the same
//! names). The map-free cores (direction over a progress series, speed over a limit series)
//! are separate functions so that they can be checked without a map.

use crate::mapq::MapQuery;
use crate::route::{CornerEntries, RouteEntry};
use crate::savgol::mean_diff;
use crate::stats::{StatType, Statistic};
use serde::{Deserialize, Serialize};
use soe_scenario::{EgoState, Layer, Point};

/// `drivable_area_compliance`'s result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DrivableResult {
    /// Per sample: every corner is in a lane, a connector or the drivable area.
    pub corners_in_drivable_area: Vec<bool>,
    /// Some corner was once farther than the threshold from the drivable area (sticky).
    pub far_from_drivable_area: bool,
    /// The first sample with a far corner.
    pub first_violation: Option<usize>,
}

impl DrivableResult {
    /// The score: 0 if any corner was ever far, else 1.
    pub fn score(&self) -> f64 {
        if self.far_from_drivable_area { 0.0 } else { 1.0 }
    }
    /// The devkit's two results: `[BOOLEAN not far]`, `[BOOLEAN all corners in]`.
    pub fn statistics(&self) -> Vec<Vec<Statistic>> {
        vec![
            vec![Statistic::boolean(!self.far_from_drivable_area)],
            vec![Statistic::boolean(self.corners_in_drivable_area.iter().all(|&b| b))],
        ]
    }
}

/// `drivable_area_compliance`: a corner outside every lane, connector and drivable-area
/// polygon is a violation unless it is within `thr` of one of the centre's route objects or
/// of the drivable area.
pub fn drivable_area_compliance(
    mq: &MapQuery<'_>,
    footprints: &[[Point; 4]],
    corner_routes: &[CornerEntries],
    centre_route: &[RouteEntry],
    thr: f64,
) -> DrivableResult {
    let mut far = false;
    let mut first_violation = None;
    let mut corners_in = Vec::with_capacity(footprints.len());
    for (i, ((corners, croute), centre)) in
        footprints.iter().zip(corner_routes).zip(centre_route).enumerate()
    {
        let mut all_in = true;
        let mut far_here = false;
        for (c, r) in corners.iter().zip(croute) {
            if !r.is_empty() || mq.in_layer(Layer::DrivableArea, *c) {
                continue;
            }
            all_in = false;
            let near_route = !centre.is_empty()
                && centre.iter().map(|&s| mq.seg_distance(s, *c)).fold(f64::INFINITY, f64::min)
                    < thr;
            if !near_route && mq.far_from_drivable_area(*c, thr) {
                far_here = true;
            }
        }
        if far_here && first_violation.is_none() {
            first_violation = Some(i);
        }
        far |= far_here;
        corners_in.push(all_in);
    }
    DrivableResult {
        corners_in_drivable_area: corners_in,
        far_from_drivable_area: far,
        first_violation,
    }
}

/// Per-sample progress along the baseline of the centre's first route object
/// (`DrivingDirectionComplianceStatistics._extract_metric`): the change of the projected arc
/// length while the object stays the same; 0 on entering an object (and at the sample after,
/// which only sets the reference), 0 off the lanes, and 0 when the projection is exactly 0.
pub fn baseline_progress(mq: &MapQuery<'_>, centres: &[Point], route: &[RouteEntry]) -> Vec<f64> {
    let mut out = Vec::with_capacity(centres.len());
    let mut prev_obj = route.first().and_then(|r| r.first().copied());
    let mut prev_s: Option<f64> = None;
    for (p, r) in centres.iter().zip(route) {
        let Some(&obj) = r.first() else {
            out.push(0.0);
            continue;
        };
        if prev_obj == Some(obj) {
            let s = mq.project(obj, *p);
            out.push(match prev_s {
                Some(ps) if s != 0.0 => s - ps,
                _ => 0.0,
            });
            prev_s = Some(s);
        } else {
            prev_s = None;
            out.push(0.0);
            prev_obj = Some(obj);
        }
    }
    out
}

/// `driving_direction_compliance`'s result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct DirectionResult {
    /// Per sample: progress summed over the window ending there (n+1 terms).
    pub windowed_progress: Vec<f64>,
    /// The smallest windowed progress, m (<= 0).
    pub min_windowed_progress: f64,
    /// 1, 0.5 or 0.
    pub score: f64,
}

impl DirectionResult {
    /// VALUE score, MIN progress (devkit order).
    pub fn statistics(&self) -> Vec<Statistic> {
        vec![
            Statistic::new(StatType::Value, self.score),
            Statistic::new(StatType::Min, self.min_windowed_progress),
        ]
    }
}

/// `driving_direction_compliance` from a per-sample progress series: windows of
/// `n = int(horizon / mean dt)` samples back (n+1 terms), score by |min window|.
pub fn driving_direction_compliance(
    progress: &[f64],
    timestamps_us: &[i64],
    compliance_threshold: f64,
    violation_threshold: f64,
    time_horizon_s: f64,
) -> DirectionResult {
    let ts: Vec<f64> = timestamps_us.iter().map(|&t| t as f64).collect();
    let n = mean_diff(&ts).map_or(0, |dt| (time_horizon_s * 1e6 / dt) as usize);
    let windowed: Vec<f64> = (0..progress.len())
        .map(|i| progress[i.saturating_sub(n)..=i].iter().sum::<f64>())
        .collect();
    let min = windowed.iter().copied().fold(f64::INFINITY, f64::min);
    let m = if min.is_finite() { min.abs() } else { 0.0 };
    let score = if m < compliance_threshold {
        1.0
    } else if m < violation_threshold {
        0.5
    } else {
        0.0
    };
    DirectionResult { windowed_progress: windowed, min_windowed_progress: -m, score }
}

/// The speed limit in force for each sample (`_get_speed_limit_violation`): a lane's own
/// limit; for connectors the largest limit of all their incoming and outgoing lanes; `None`
/// (no check) off the lanes or where any limit is missing or 0.
pub fn speed_limits(mq: &MapQuery<'_>, route: &[RouteEntry]) -> Vec<Option<f64>> {
    let segs = &mq.map().segments;
    route
        .iter()
        .map(|r| {
            let &first = r.first()?;
            let limits: Vec<Option<f64>> = if !mq.is_connector(first) {
                vec![segs[first].speed_limit]
            } else {
                r.iter()
                    .flat_map(|&o| mq.successors(o).iter().chain(mq.predecessors(o)))
                    .map(|&e| segs[e].speed_limit)
                    .collect()
            };
            // Python's `all(speed_limits)`: None and 0 are falsy. An empty list would make
            // the devkit's `max` raise; we treat it as no limit.
            if limits.is_empty() || limits.iter().any(|l| l.is_none_or(|v| v == 0.0)) {
                return None;
            }
            limits.into_iter().flatten().reduce(f64::max)
        })
        .collect()
}

/// One speeding run.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpeedViolation {
    /// First violating sample's time stamp, microseconds.
    pub start_us: i64,
    /// Until the first non-violating sample (or the last sample), microseconds.
    pub duration_us: i64,
    /// Largest overspeed of the run, m/s.
    pub extremum: f64,
    /// Mean overspeed of the run, m/s.
    pub mean: f64,
}

/// `speed_limit_compliance`'s result.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SpeedResult {
    /// Overspeed per sample, m/s (0 when compliant or unchecked).
    pub overspeed: Vec<f64>,
    /// The runs.
    pub violations: Vec<SpeedViolation>,
    /// The score.
    pub score: f64,
}

impl SpeedResult {
    /// BOOLEAN true without violations; else COUNT, MAX, MIN of the runs' peaks, the
    /// duration-weighted MEAN, BOOLEAN false (`ViolationMetricBase`).
    pub fn statistics(&self) -> Vec<Statistic> {
        if self.violations.is_empty() {
            return vec![Statistic::boolean(true)];
        }
        let ext: Vec<f64> = self.violations.iter().map(|v| v.extremum).collect();
        let num: f64 = self.violations.iter().map(|v| v.mean * v.duration_us as f64).sum();
        let den: i64 = self.violations.iter().map(|v| v.duration_us).sum();
        vec![
            Statistic::count(self.violations.len()),
            Statistic::new(StatType::Max, ext.iter().copied().fold(f64::NAN, f64::max)),
            Statistic::new(StatType::Min, ext.iter().copied().fold(f64::NAN, f64::min)),
            Statistic::new(StatType::Mean, num / den as f64),
            Statistic::boolean(false),
        ]
    }
    /// The largest overspeed, m/s.
    pub fn max_overspeed(&self) -> f64 {
        self.overspeed.iter().copied().fold(0.0, f64::max)
    }
}

/// `speed_limit_compliance` from a per-sample limit series: score
/// `max(0, 1 - sum(overspeed) * mean dt / (max(thr, 1e-3) * duration))`.
pub fn speed_limit_compliance(
    ego: &[EgoState],
    limits: &[Option<f64>],
    max_overspeed_value_threshold: f64,
) -> SpeedResult {
    let mut overspeed = Vec::with_capacity(ego.len());
    let mut violations = Vec::new();
    let mut open: Option<(i64, Vec<f64>)> = None;
    let close = |start: i64, depths: &[f64], t: i64, v: &mut Vec<SpeedViolation>| {
        v.push(SpeedViolation {
            start_us: start,
            duration_us: t - start,
            extremum: depths.iter().copied().fold(f64::NEG_INFINITY, f64::max),
            mean: depths.iter().sum::<f64>() / depths.len() as f64,
        });
    };
    for (e, lim) in ego.iter().zip(limits) {
        let t = e.timestamp_us;
        let excess = lim.map(|l| e.speed() - l).filter(|&x| x > 0.0);
        match excess {
            Some(x) => {
                match &mut open {
                    None => open = Some((t, vec![x])),
                    Some((_, d)) => d.push(x),
                }
                overspeed.push(x);
            }
            None => {
                overspeed.push(0.0);
                if let Some((start, d)) = open.take() {
                    close(start, &d, t, &mut violations);
                }
            }
        }
    }
    if let (Some((start, d)), Some(last)) = (open.take(), ego.last()) {
        close(start, &d, last.timestamp_us, &mut violations);
    }
    let score = if violations.is_empty() {
        1.0
    } else {
        let ts: Vec<f64> = ego.iter().map(|e| e.timestamp_us as f64).collect();
        let dt = mean_diff(&ts).unwrap_or(0.0) * 1e-6;
        let duration = (ts[ts.len() - 1] - ts[0]) * 1e-6;
        if duration <= 0.0 {
            1.0
        } else {
            let loss = overspeed.iter().sum::<f64>() * dt
                / (max_overspeed_value_threshold.max(1e-3) * duration);
            (1.0 - loss).max(0.0)
        }
    };
    SpeedResult { overspeed, violations, score }
}
