//! The open-loop score (`planner_expert_*_within_bound.py`, `planner_miss_rate_within_bound.py`,
//! `utils/expert_comparisons.py`): the planner's trajectories against the expert log at 1 Hz.
//!
//! Frames are taken every `1 / (interval * frequency)` samples (10 at 10 Hz). At frame j the
//! trajectory is interpolated at the expert time stamps of frames j+1 .. j+8 of the devkit's
//! 1 Hz expert list (the log subsampled, then 8 s of log future after the last frame); box
//! centres are compared (L2) and headings (|wrapped difference|). ADE / AHE average the first
//! H points, FDE / FHE take the H-th, for H = 3, 5, 8 s. Each of the four scores
//! `max(0, 1 - mean/threshold)`; the miss rate (max error over H above 6 / 8 / 16 m) gates the
//! whole score at 0.3.
//!
//! Deviation: nuPlan reads the expert's future after the scenario's end from its database; a
//! scenario file ends with its last iteration, so the expert is extended there at its last
//! speed along its last heading (as soe's log-replay planner extends its plans).

use crate::config::OpenLoopConfig;
use crate::stats::{StatType, Statistic, mean};
use serde::{Deserialize, Serialize};
use soe_scenario::{
    LOG_INTERVAL_US, Pose, Scenario, SimLog, Trajectory, VehicleParameters, wrap_angle,
};

/// One expert state of the 1 Hz comparison list: time and rear-axle pose.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ExpertPoint {
    /// Time stamp, microseconds.
    pub timestamp_us: i64,
    /// Rear-axle pose.
    pub pose: Pose,
}

/// `np.unwrap` (discontinuity pi).
pub fn np_unwrap(p: &[f64]) -> Vec<f64> {
    let pi = std::f64::consts::PI;
    let mut out = Vec::with_capacity(p.len());
    let mut corr = 0.0;
    for (i, &v) in p.iter().enumerate() {
        if i > 0 {
            let dd = v - p[i - 1];
            let mut m = (dd + pi).rem_euclid(2.0 * pi) - pi;
            if m == -pi && dd > 0.0 {
                m = pi;
            }
            if dd.abs() >= pi {
                corr += m - dd;
            }
        }
        out.push(v + corr);
    }
    out
}

/// Linear interpolation of `(t, x, y)` with unwrap-interpolate-wrap headings, as
/// `InterpolatedTrajectory.get_state_at_time` does for the rear-axle pose. `t` is clamped to
/// the covered interval.
pub fn interpolate_poses(times: &[i64], poses: &[Pose], t: i64) -> Option<Pose> {
    let n = times.len().min(poses.len());
    if n == 0 {
        return None;
    }
    if n == 1 || t <= times[0] {
        return Some(poses[0]);
    }
    if t >= times[n - 1] {
        return Some(poses[n - 1]);
    }
    let h = np_unwrap(&poses[..n].iter().map(|p| p.heading).collect::<Vec<_>>());
    // First interval with times[k] <= t < times[k+1] and distinct ends.
    let k = (0..n - 1).find(|&k| times[k] <= t && t < times[k + 1] && times[k] < times[k + 1])?;
    let (x0, x1) = (times[k] as f64, times[k + 1] as f64);
    let lerp = |a: f64, b: f64| (b - a) / (x1 - x0) * (t as f64 - x0) + a;
    Some(Pose::new(
        lerp(poses[k].x, poses[k + 1].x),
        lerp(poses[k].y, poses[k + 1].y),
        wrap_angle(lerp(h[k], h[k + 1])),
    ))
}

fn traj_pose(traj: &Trajectory, t: i64) -> Option<Pose> {
    let times: Vec<i64> = traj.points.iter().map(|p| p.timestamp_us).collect();
    let poses: Vec<Pose> = traj.points.iter().map(|p| p.pose).collect();
    interpolate_poses(&times, &poses, t)
}

/// Errors at every frame (rows: horizons, columns: frames).
#[derive(Debug, Clone, PartialEq, Default, Serialize, Deserialize)]
pub struct OpenLoopErrors {
    /// Average displacement errors.
    pub ade: Vec<Vec<f64>>,
    /// Largest displacement errors (for the miss rate).
    pub max_de: Vec<Vec<f64>>,
    /// Final displacement errors.
    pub fde: Vec<Vec<f64>>,
    /// Average heading errors.
    pub ahe: Vec<Vec<f64>>,
    /// Final heading errors.
    pub fhe: Vec<Vec<f64>>,
}

/// `compute_traj_errors`: per point L2 distance of centres plus weighted |heading error|
/// (weight 0 for the planner metrics). Pairs up to the shorter list.
pub fn traj_errors(ego: &[Pose], expert: &[Pose], heading_weight: f64) -> Vec<f64> {
    ego.iter()
        .zip(expert)
        .map(|(a, b)| {
            let d = (a.x - b.x).hypot(a.y - b.y);
            if heading_weight != 0.0 {
                d + heading_weight * wrap_angle(a.heading - b.heading).abs()
            } else {
                d
            }
        })
        .collect()
}

/// `compute_traj_heading_errors`.
pub fn heading_errors(ego: &[Pose], expert: &[Pose]) -> Vec<f64> {
    ego.iter().zip(expert).map(|(a, b)| wrap_angle(a.heading - b.heading).abs()).collect()
}

/// Which vehicle's box centres the open-loop errors compare.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct OpenLoopVehicles {
    /// The planned ego's (the SimLog's vehicle).
    pub planned: VehicleParameters,
    /// The expert's (the vehicle its log was recorded with).
    pub expert: VehicleParameters,
}

/// The per-frame errors of `PlannerExpertAverageL2ErrorStatistics.compute`: frame j, planned
/// `trajectory`, is compared with the expert list entries j+1 ..= j+max(H), each rear-axle
/// pose moved to its own vehicle's box centre.
pub fn open_loop_errors(
    frames: &[(usize, &Trajectory)],
    expert: &[ExpertPoint],
    vehicles: &OpenLoopVehicles,
    cfg: &OpenLoopConfig,
) -> OpenLoopErrors {
    let nh = cfg.comparison_horizon.len();
    let max_h = cfg.comparison_horizon.iter().copied().max().unwrap_or(0);
    let freq = cfg.comparison_frequency.max(1);
    let mut out = OpenLoopErrors {
        ade: vec![Vec::new(); nh],
        max_de: vec![Vec::new(); nh],
        fde: vec![Vec::new(); nh],
        ahe: vec![Vec::new(); nh],
        fhe: vec![Vec::new(); nh],
    };
    let times: Vec<i64> = expert.iter().map(|e| e.timestamp_us).collect();
    let poses: Vec<Pose> = expert.iter().map(|e| e.pose).collect();
    for &(j, traj) in frames {
        let (Some(first), Some(last)) = (traj.points.first(), traj.points.last()) else {
            continue;
        };
        let future = j + max_h;
        let stamps = &times[j.min(times.len())..(future + 1).min(times.len())];
        let mut planned: Vec<Pose> = stamps
            .iter()
            .filter(|&&t| t <= last.timestamp_us)
            .filter_map(|&t| traj_pose(traj, t.max(first.timestamp_us)))
            .collect();
        let expert_traj: Vec<Pose> = if planned.len() < max_h + 1 {
            planned.push(last.pose);
            let mut v: Vec<Pose> =
                poses[(j + 1).min(poses.len())..future.min(poses.len())].to_vec();
            if let Some(p) = interpolate_poses(&times, &poses, last.timestamp_us) {
                v.push(p);
            }
            v
        } else {
            poses[(j + 1).min(poses.len())..(future + 1).min(poses.len())].to_vec()
        };
        let planned: Vec<Pose> =
            planned.iter().skip(1).map(|p| vehicles.planned.center_pose(*p)).collect();
        let expert_traj: Vec<Pose> =
            expert_traj.iter().map(|p| vehicles.expert.center_pose(*p)).collect();
        let de = traj_errors(&planned, &expert_traj, 0.0);
        let he = heading_errors(&planned, &expert_traj);
        if de.is_empty() {
            continue;
        }
        for (k, &h) in cfg.comparison_horizon.iter().enumerate() {
            // The devkit indexes [h - 1]; a shorter comparison (which it cannot score) uses
            // what there is.
            let hi = (h / freq).clamp(1, de.len());
            out.ade[k].push(mean(&de[..hi]));
            out.max_de[k].push(de[..hi].iter().copied().fold(f64::NEG_INFINITY, f64::max));
            out.fde[k].push(de[hi - 1]);
            out.ahe[k].push(mean(&he[..hi]));
            out.fhe[k].push(he[hi - 1]);
        }
    }
    out
}

/// One of ADE / FDE / AHE / FHE over all frames.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OpenLoopMetric {
    /// Mean over frames, per horizon.
    pub per_horizon: Vec<f64>,
    /// Mean over horizons and frames.
    pub mean: f64,
    /// The threshold.
    pub threshold: f64,
    /// `max(0, 1 - mean / threshold)`.
    pub score: f64,
}

impl OpenLoopMetric {
    fn new(rows: &[Vec<f64>], threshold: f64) -> Self {
        let per_horizon: Vec<f64> = rows.iter().map(|r| mean(r)).collect();
        let all: Vec<f64> = rows.iter().flatten().copied().collect();
        let m = mean(&all);
        Self { per_horizon, mean: m, threshold, score: (1.0 - m / threshold).max(0.0) }
    }
    /// MEAN per horizon, BOOLEAN (mean <= threshold), MEAN over all (devkit order).
    pub fn statistics(&self) -> Vec<Statistic> {
        let mut s: Vec<Statistic> =
            self.per_horizon.iter().map(|&v| Statistic::new(StatType::Mean, v)).collect();
        s.push(Statistic::boolean(self.mean <= self.threshold));
        s.push(Statistic::new(StatType::Mean, self.mean));
        s
    }
}

/// The open-loop score of one scenario.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OpenLoopScore {
    /// Scenario id.
    pub scenario_id: String,
    /// Average displacement error.
    pub ade: OpenLoopMetric,
    /// Final displacement error.
    pub fde: OpenLoopMetric,
    /// Average heading error.
    pub ahe: OpenLoopMetric,
    /// Final heading error.
    pub fhe: OpenLoopMetric,
    /// Miss rate per horizon.
    pub miss_rate: Vec<f64>,
    /// 1 when every miss rate is at most the threshold.
    pub miss_score: f64,
    /// `miss * (1 ADE + 1 FDE + 2 AHE + 2 FHE) / 6`.
    pub score: f64,
    /// Frames compared.
    pub frames: usize,
    /// Frames without a trajectory (skipped).
    pub frames_without_trajectory: usize,
    /// Set when the simulation failed (score 0).
    pub sim_failed: bool,
}

impl OpenLoopScore {
    /// The miss-rate statistics: RATIO per horizon, BOOLEAN.
    pub fn miss_statistics(&self) -> Vec<Statistic> {
        let mut s: Vec<Statistic> =
            self.miss_rate.iter().map(|&v| Statistic::new(StatType::Ratio, v)).collect();
        s.push(Statistic::boolean(self.miss_score > 0.0));
        s
    }
}

/// Scores precomputed errors.
pub fn open_loop_from_errors(
    scenario_id: &str,
    e: &OpenLoopErrors,
    cfg: &OpenLoopConfig,
) -> OpenLoopScore {
    let ade = OpenLoopMetric::new(&e.ade, cfg.max_average_l2_error);
    let fde = OpenLoopMetric::new(&e.fde, cfg.max_final_l2_error);
    let ahe = OpenLoopMetric::new(&e.ahe, cfg.max_average_heading_error);
    let fhe = OpenLoopMetric::new(&e.fhe, cfg.max_final_heading_error);
    let miss_rate: Vec<f64> = e
        .max_de
        .iter()
        .zip(&cfg.max_displacement_threshold)
        .map(|(r, &thr)| {
            mean(&r.iter().map(|&v| if v > thr { 1.0 } else { 0.0 }).collect::<Vec<_>>())
        })
        .collect();
    let miss_ok = miss_rate.iter().all(|&m| m <= cfg.max_miss_rate);
    let miss_score = if miss_ok { 1.0 } else { 0.0 };
    let w = cfg.weights;
    let weighted = (w[0] * ade.score + w[1] * fde.score + w[2] * ahe.score + w[3] * fhe.score)
        / w.iter().sum::<f64>();
    let frames = e.ade.first().map_or(0, Vec::len);
    let score = if frames == 0 { 0.0 } else { miss_score * weighted };
    OpenLoopScore {
        scenario_id: scenario_id.to_string(),
        ade,
        fde,
        ahe,
        fhe,
        miss_rate,
        miss_score,
        score,
        frames,
        frames_without_trajectory: 0,
        sim_failed: false,
    }
}

/// The devkit's 1 Hz expert list for a scenario: the log from t0 every `stride` iterations,
/// then `max(H) / frequency` states after the last sampled frame (extrapolated past the log).
pub fn expert_list(
    scenario: &Scenario,
    history_len: usize,
    cfg: &OpenLoopConfig,
) -> Vec<ExpertPoint> {
    let stride = frame_stride(cfg);
    let k0 = scenario.t0_index;
    let n = scenario.num_iterations().min(scenario.ego.len().saturating_sub(k0));
    let at = |i: usize| -> Option<ExpertPoint> {
        let k = k0 + i;
        if let (Some(e), Some(&t)) = (scenario.ego.get(k), scenario.timestamps_us.get(k)) {
            return Some(ExpertPoint { timestamp_us: t, pose: e.pose });
        }
        let last = scenario.ego.len().checked_sub(1)?;
        let (e, t_last) = (scenario.ego[last], *scenario.timestamps_us.get(last)?);
        let t = t_last + (k - last) as i64 * LOG_INTERVAL_US;
        let d = e.vx * (t - t_last) as f64 * 1e-6;
        Some(ExpertPoint { timestamp_us: t, pose: e.pose.forward(d) })
    };
    let mut out: Vec<ExpertPoint> = (0..n).step_by(stride).filter_map(at).collect();
    let max_h = cfg.comparison_horizon.iter().copied().max().unwrap_or(0);
    let samples = max_h / cfg.comparison_frequency.max(1);
    if let Some(last_frame) = (0..history_len).step_by(stride).next_back() {
        let per_s = (1_000_000 / LOG_INTERVAL_US) as usize;
        let gap = (max_h * per_s).checked_div(samples).map_or(stride, |g| g.max(1));
        out.extend((1..=samples).filter_map(|k| at(last_frame + k * gap)));
    }
    out
}

/// Samples between compared frames: `int(expert_frequency / comparison_frequency)`.
pub fn frame_stride(cfg: &OpenLoopConfig) -> usize {
    ((1_000_000 / LOG_INTERVAL_US) as usize / cfg.comparison_frequency.max(1)).max(1)
}

/// The open-loop score of a SimLog against its scenario's expert log: the planned poses are
/// the SimLog's vehicle's, the expert's the scenario's recorded vehicle's.
pub fn open_loop_score(log: &SimLog, scenario: &Scenario) -> OpenLoopScore {
    open_loop_score_with(log, scenario, &OpenLoopConfig::nuplan())
}

/// [`open_loop_score`] with explicit settings.
pub fn open_loop_score_with(
    log: &SimLog,
    scenario: &Scenario,
    cfg: &OpenLoopConfig,
) -> OpenLoopScore {
    let empty = || open_loop_from_errors(&log.scenario_id, &OpenLoopErrors::default(), cfg);
    if log.failure.is_some() {
        return OpenLoopScore { sim_failed: true, ..empty() };
    }
    let stride = frame_stride(cfg);
    let expert = expert_list(scenario, log.steps.len(), cfg);
    let mut missing = 0;
    let mut frames: Vec<(usize, &Trajectory)> = Vec::new();
    for (f, idx) in (0..log.steps.len()).step_by(stride).enumerate() {
        match &log.steps[idx].trajectory {
            Some(t) => frames.push((f, t)),
            None => missing += 1,
        }
    }
    let vehicles =
        OpenLoopVehicles { planned: log.vehicle, expert: scenario.ego_vehicle_parameters() };
    let errors = open_loop_errors(&frames, &expert, &vehicles, cfg);
    let mut s = open_loop_from_errors(&log.scenario_id, &errors, cfg);
    s.frames_without_trajectory = missing;
    s
}

/// `ego_expert_l2_error(_with_yaw)` (not in the scores): per sample the centre distance to
/// the expert, plus `heading_weight * |heading error|`.
pub fn ego_expert_l2_error(
    ego: &[soe_scenario::EgoState],
    expert: &[soe_scenario::EgoState],
    vehicles: &OpenLoopVehicles,
    heading_weight: f64,
) -> Vec<f64> {
    let c = |v: &[soe_scenario::EgoState], veh: &VehicleParameters| {
        v.iter().map(|e| veh.center_pose(e.pose)).collect::<Vec<_>>()
    };
    traj_errors(&c(ego, &vehicles.planned), &c(expert, &vehicles.expert), heading_weight)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn unwrap_matches_numpy() {
        let pi = std::f64::consts::PI;
        let u = np_unwrap(&[3.0, -3.0, 3.0]);
        assert!((u[1] - (-3.0 + 2.0 * pi)).abs() < 1e-12);
        assert!((u[2] - 3.0).abs() < 1e-12);
    }

    #[test]
    fn interpolation_crosses_the_branch_cut() {
        let p =
            interpolate_poses(&[0, 10], &[Pose::new(0.0, 0.0, 3.1), Pose::new(10.0, 2.0, -3.1)], 5)
                .unwrap();
        assert!((p.x - 5.0).abs() < 1e-12 && (p.y - 1.0).abs() < 1e-12);
        assert!((p.heading.abs() - std::f64::consts::PI).abs() < 1e-9);
    }
}
