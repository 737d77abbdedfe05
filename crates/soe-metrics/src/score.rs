//! The scenario score and its aggregation (`weighted_average_metric_aggregator.py`):
//! `prod(multipliers) * (5 progress + 5 TTC + 4 speed + 2 comfort) / 16`, then plain means per
//! scenario type and overall.
//!
//! A [`ScenarioScore`] keeps every metric value and the intermediates that explain it, plus
//! failure flags. Deviation: nuPlan silently drops scenarios whose simulation failed (they
//! produce no metric files); we score them 0 with `sim_failed` set, so that a failing planner
//! cannot raise its mean by failing.

use crate::collision::{CollisionRecord, no_ego_at_fault_collisions};
use crate::comfort::{ComfortCheck, ego_is_comfortable};
use crate::compliance::{
    baseline_progress, drivable_area_compliance, driving_direction_compliance,
    speed_limit_compliance, speed_limits,
};
use crate::config::MetricConfig;
use crate::mapq::MapQuery;
use crate::progress::{ego_is_making_progress, ego_progress_along_expert_route};
use crate::route::{corner_lanes, corners_route, find_lane_changes, get_route, in_lane_flags};
use crate::ttc::{TtcContext, time_to_collision};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use soe_scenario::{AgentMode, EgoState, Layer, MapIndex, Point, Scenario, ScenarioType, SimLog};
use std::collections::BTreeMap;

/// Why a scenario scored what it did.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct FailureFlags {
    /// An at-fault collision (collision multiplier below 1).
    pub collision: bool,
    /// A corner left the drivable area by more than 0.3 m.
    pub off_road: bool,
    /// Driving against the lane direction (direction multiplier below 1).
    pub wrong_direction: bool,
    /// Progress ratio below 0.2.
    pub no_progress: bool,
    /// A comfort bound was left.
    pub uncomfortable: bool,
    /// A TTC at or below 0.95 s.
    pub ttc_violation: bool,
    /// Above a speed limit at some sample.
    pub speeding: bool,
    /// The simulation failed (or was too short to score): the score is 0.
    pub sim_failed: bool,
    /// Why it failed.
    pub sim_failure_reason: Option<String>,
}

/// The intermediates behind the metric values.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct ScoreDetails {
    /// Every collision (at fault or not).
    pub collisions: Vec<CollisionRecord>,
    /// At-fault collisions: all, VRU, vehicle, object.
    pub at_fault_collisions: [usize; 4],
    /// Samples with a corner outside the drivable area (whether or not far).
    pub samples_with_corner_outside: usize,
    /// First sample with a corner farther than 0.3 m.
    pub first_off_road_sample: Option<usize>,
    /// Smallest backward progress over a 1 s window, m (<= 0).
    pub min_direction_progress: f64,
    /// Ego progress along the expert route, m.
    pub ego_progress: f64,
    /// Expert progress along its route, m.
    pub expert_progress: f64,
    /// The progress ratio (the `ego_progress_along_expert_route` score).
    pub progress_ratio: f64,
    /// Roadblocks in the expert route (0: none could be assigned, ratio 1).
    pub expert_route_roadblocks: usize,
    /// Smallest TTC, s (`None` when no finite TTC).
    pub min_ttc: Option<f64>,
    /// First sample with TTC at or below the bound.
    pub first_ttc_violation_sample: Option<usize>,
    /// Largest overspeed, m/s.
    pub max_overspeed: f64,
    /// Speeding runs.
    pub speed_violations: usize,
    /// The comfort sub-metrics that failed.
    pub comfort_failed: Vec<ComfortCheck>,
    /// Largest |value| of each comfort sub-metric: jerk, lat acc, lon acc (signed extremes are
    /// in `lon_acceleration_range`), lon jerk, yaw acc, yaw rate.
    pub comfort_max_abs: [f64; 6],
    /// (min, max) of the smoothed centre longitudinal acceleration, m/s^2.
    pub lon_acceleration_range: (f64, f64),
    /// Samples with the corners in one lane or connected lanes.
    pub samples_in_lane: usize,
    /// Lane changes (informational).
    pub lane_changes: usize,
}

/// The CLS of one scenario with everything that produced it.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ScenarioScore {
    /// Scenario id.
    pub scenario_id: String,
    /// Scenario type.
    pub scenario_type: ScenarioType,
    /// Planner.
    pub planner: String,
    /// Agent mode.
    pub mode: AgentMode,
    /// The scenario score in [0, 1].
    pub score: f64,
    /// Multiplier {0, 0.5, 1}.
    pub no_ego_at_fault_collisions: f64,
    /// Multiplier {0, 1}.
    pub drivable_area_compliance: f64,
    /// Multiplier {0, 0.5, 1}.
    pub driving_direction_compliance: f64,
    /// Multiplier {0, 1}.
    pub ego_is_making_progress: f64,
    /// Weight 5, [0, 1].
    pub ego_progress_along_expert_route: f64,
    /// Weight 5, {0, 1}.
    pub time_to_collision_within_bound: f64,
    /// Weight 4, [0, 1].
    pub speed_limit_compliance: f64,
    /// Weight 2, {0, 1}.
    pub ego_is_comfortable: f64,
    /// Failure flags.
    pub flags: FailureFlags,
    /// Intermediates (`None` when the simulation failed).
    pub details: Option<ScoreDetails>,
    /// Samples scored (N-1 for a complete simulation).
    pub samples: usize,
}

impl ScenarioScore {
    fn failed(log: &SimLog, reason: String) -> Self {
        Self {
            scenario_id: log.scenario_id.clone(),
            scenario_type: log.scenario_type,
            planner: log.planner.clone(),
            mode: log.mode,
            score: 0.0,
            no_ego_at_fault_collisions: 0.0,
            drivable_area_compliance: 0.0,
            driving_direction_compliance: 0.0,
            ego_is_making_progress: 0.0,
            ego_progress_along_expert_route: 0.0,
            time_to_collision_within_bound: 0.0,
            speed_limit_compliance: 0.0,
            ego_is_comfortable: 0.0,
            flags: FailureFlags {
                sim_failed: true,
                sim_failure_reason: Some(reason),
                ..FailureFlags::default()
            },
            details: None,
            samples: log.steps.len(),
        }
    }
}

/// The scenario score from the eight metric values.
pub fn combine(
    multipliers: [f64; 4],
    progress: f64,
    ttc: f64,
    speed: f64,
    comfort: f64,
    weights: [f64; 4],
) -> f64 {
    let m: f64 = multipliers.iter().product();
    let w: f64 = weights.iter().sum();
    m * (weights[0] * progress + weights[1] * ttc + weights[2] * speed + weights[3] * comfort) / w
}

/// The CLS of one simulated scenario with nuPlan's settings.
pub fn score_scenario(log: &SimLog, scenario: &Scenario, map: &MapIndex) -> ScenarioScore {
    score_scenario_with(log, scenario, map, &MetricConfig::nuplan())
}

/// [`score_scenario`] with explicit settings.
pub fn score_scenario_with(
    log: &SimLog,
    scenario: &Scenario,
    map: &MapIndex,
    cfg: &MetricConfig,
) -> ScenarioScore {
    if let Some(f) = &log.failure {
        return ScenarioScore::failed(log, format!("iteration {}: {}", f.iteration, f.reason));
    }
    let ego: Vec<EgoState> = log.steps.iter().map(|s| s.ego).collect();
    let agents: Vec<&[soe_scenario::ObservedAgent]> =
        log.steps.iter().map(|s| s.agents.as_slice()).collect();
    let k0 = scenario.t0_index.min(scenario.ego.len());
    let k1 = (k0 + scenario.num_iterations()).min(scenario.ego.len());
    let expert = &scenario.ego[k0..k1];
    if ego.is_empty() {
        return ScenarioScore::failed(log, "no samples to score".into());
    }
    let vehicle = &log.vehicle;
    let comfort = match ego_is_comfortable(&ego, vehicle, &cfg.comfort) {
        Ok(c) => c,
        Err(e) => {
            return ScenarioScore::failed(
                log,
                format!("too short to score ({} samples): {e}", ego.len()),
            );
        }
    };
    let mq = MapQuery::new(map);
    let centres: Vec<Point> = ego.iter().map(|e| vehicle.center_pose(e.pose).point()).collect();
    let footprints: Vec<[Point; 4]> = ego.iter().map(|e| vehicle.footprint(e.pose)).collect();
    let timestamps: Vec<i64> = ego.iter().map(|e| e.timestamp_us).collect();
    let route = get_route(&mq, &centres, cfg.route_jitter_radius);
    let corners = corners_route(&mq, &footprints);
    let lanes = corner_lanes(&mq, &corners);
    let in_lane = in_lane_flags(&lanes);
    let lane_changes = find_lane_changes(&mq, &timestamps, &lanes);

    let col = no_ego_at_fault_collisions(&ego, vehicle, &agents, &in_lane, &cfg.collision);
    let mut collided_at: Vec<Vec<u32>> = vec![Vec::new(); ego.len()];
    for c in &col.collisions {
        collided_at[c.sample].push(c.track_id);
    }
    let in_intersection: Vec<bool> =
        ego.iter().map(|e| mq.in_layer(Layer::Intersection, e.pose.point())).collect();
    let ttc = time_to_collision(
        &ego,
        vehicle,
        &agents,
        &TtcContext {
            at_fault_at: &col.at_fault_at,
            in_lane: &in_lane,
            in_intersection: &in_intersection,
            collided_at: &collided_at,
        },
        &cfg.ttc,
    );
    let drivable =
        drivable_area_compliance(&mq, &footprints, &corners, &route, cfg.drivable_max_violation);
    let direction = driving_direction_compliance(
        &baseline_progress(&mq, &centres, &route),
        &timestamps,
        cfg.direction_compliance_threshold,
        cfg.direction_violation_threshold,
        cfg.direction_time_horizon,
    );
    // The expert's centres with the vehicle it was recorded with (nuPlan's
    // `scenario.ego_vehicle_parameters`), the ego's with the one simulated.
    let recorded = scenario.ego_vehicle_parameters();
    let expert_centres: Vec<Point> =
        expert.iter().map(|e| recorded.center_pose(e.pose).point()).collect();
    let progress = ego_progress_along_expert_route(
        &mq,
        &centres,
        &expert_centres,
        cfg.score_progress_threshold,
        cfg.route_jitter_radius,
    );
    let making_progress = ego_is_making_progress(progress.ratio, cfg.min_progress_ratio);
    let speed =
        speed_limit_compliance(&ego, &speed_limits(&mq, &route), cfg.max_overspeed_value_threshold);

    let multipliers = [col.score, drivable.score(), direction.score, making_progress];
    let score = combine(
        multipliers,
        progress.ratio,
        ttc.score(),
        speed.score,
        comfort.score(),
        cfg.weights,
    );
    let flags = FailureFlags {
        collision: col.score < 1.0,
        off_road: drivable.score() < 1.0,
        wrong_direction: direction.score < 1.0,
        no_progress: making_progress < 1.0,
        uncomfortable: !comfort.comfortable,
        ttc_violation: !ttc.within_bound,
        speeding: speed.score < 1.0,
        sim_failed: false,
        sim_failure_reason: None,
    };
    let lon = &comfort.lon_acceleration.values;
    let details = ScoreDetails {
        at_fault_collisions: [col.n_at_fault, col.n_vru, col.n_vehicle, col.n_object],
        collisions: col.collisions,
        samples_with_corner_outside: drivable
            .corners_in_drivable_area
            .iter()
            .filter(|b| !**b)
            .count(),
        first_off_road_sample: drivable.first_violation,
        min_direction_progress: direction.min_windowed_progress,
        ego_progress: progress.ego_progress,
        expert_progress: progress.expert_progress,
        progress_ratio: progress.ratio,
        expert_route_roadblocks: progress.route.len(),
        min_ttc: ttc.min.is_finite().then_some(ttc.min),
        first_ttc_violation_sample: ttc.values.iter().position(|&v| v <= cfg.ttc.least_min_ttc),
        max_overspeed: speed.max_overspeed(),
        speed_violations: speed.violations.len(),
        comfort_failed: comfort.failed.clone(),
        comfort_max_abs: [
            comfort.jerk.max_abs(),
            comfort.lat_acceleration.max_abs(),
            comfort.lon_acceleration.max_abs(),
            comfort.lon_jerk.max_abs(),
            comfort.yaw_acceleration.max_abs(),
            comfort.yaw_rate.max_abs(),
        ],
        lon_acceleration_range: (
            lon.iter().copied().fold(f64::INFINITY, f64::min),
            lon.iter().copied().fold(f64::NEG_INFINITY, f64::max),
        ),
        samples_in_lane: in_lane.iter().filter(|b| **b).count(),
        lane_changes: lane_changes.len(),
    };
    ScenarioScore {
        scenario_id: log.scenario_id.clone(),
        scenario_type: log.scenario_type,
        planner: log.planner.clone(),
        mode: log.mode,
        score,
        no_ego_at_fault_collisions: multipliers[0],
        drivable_area_compliance: multipliers[1],
        driving_direction_compliance: multipliers[2],
        ego_is_making_progress: multipliers[3],
        ego_progress_along_expert_route: progress.ratio,
        time_to_collision_within_bound: ttc.score(),
        speed_limit_compliance: speed.score,
        ego_is_comfortable: comfort.score(),
        flags,
        details: Some(details),
        samples: ego.len(),
    }
}

/// Scores many (log, scenario, map) triples in parallel (rayon); results in input order.
pub fn score_batch(
    items: &[(&SimLog, &Scenario, &MapIndex)],
    cfg: &MetricConfig,
) -> Vec<ScenarioScore> {
    items.par_iter().map(|(l, s, m)| score_scenario_with(l, s, m, cfg)).collect()
}

/// Means over a group of scenarios.
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct GroupSummary {
    /// Scenarios in the group.
    pub count: usize,
    /// Of which the simulation failed.
    pub sim_failed: usize,
    /// Mean scenario score.
    pub score: f64,
    /// Mean of each metric: collisions, drivable, direction, making progress, progress,
    /// TTC, speed, comfort.
    pub metrics: [f64; 8],
}

impl GroupSummary {
    fn of(scores: &[&ScenarioScore]) -> Self {
        let n = scores.len();
        if n == 0 {
            return Self::default();
        }
        let mean =
            |f: &dyn Fn(&ScenarioScore) -> f64| scores.iter().map(|s| f(s)).sum::<f64>() / n as f64;
        Self {
            count: n,
            sim_failed: scores.iter().filter(|s| s.flags.sim_failed).count(),
            score: mean(&|s| s.score),
            metrics: [
                mean(&|s| s.no_ego_at_fault_collisions),
                mean(&|s| s.drivable_area_compliance),
                mean(&|s| s.driving_direction_compliance),
                mean(&|s| s.ego_is_making_progress),
                mean(&|s| s.ego_progress_along_expert_route),
                mean(&|s| s.time_to_collision_within_bound),
                mean(&|s| s.speed_limit_compliance),
                mean(&|s| s.ego_is_comfortable),
            ],
        }
    }
}

/// The aggregated CLS: per scenario type and overall (the plain mean over all scenarios,
/// which is what nuPlan's count-weighted mean of type means amounts to).
#[derive(Debug, Clone, Default, PartialEq, Serialize, Deserialize)]
pub struct Summary {
    /// All scenarios.
    pub overall: GroupSummary,
    /// Per scenario type.
    pub per_type: BTreeMap<ScenarioType, GroupSummary>,
}

/// Aggregates scenario scores.
pub fn summarize(scores: &[ScenarioScore]) -> Summary {
    let all: Vec<&ScenarioScore> = scores.iter().collect();
    let mut by: BTreeMap<ScenarioType, Vec<&ScenarioScore>> = BTreeMap::new();
    for s in scores {
        by.entry(s.scenario_type).or_default().push(s);
    }
    Summary {
        overall: GroupSummary::of(&all),
        per_type: by.into_iter().map(|(k, v)| (k, GroupSummary::of(&v))).collect(),
    }
}

/// One CSV row: every metric, the main intermediates and the flags (`cargo xtask metrics`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
#[allow(missing_docs)]
pub struct ScoreRow {
    pub scenario_id: String,
    pub scenario_type: String,
    pub planner: String,
    pub mode: String,
    pub score: f64,
    pub no_ego_at_fault_collisions: f64,
    pub drivable_area_compliance: f64,
    pub driving_direction_compliance: f64,
    pub ego_is_making_progress: f64,
    pub ego_progress_along_expert_route: f64,
    pub time_to_collision_within_bound: f64,
    pub speed_limit_compliance: f64,
    pub ego_is_comfortable: f64,
    pub progress_ratio: f64,
    pub ego_progress_m: f64,
    pub expert_progress_m: f64,
    /// Empty when no finite TTC.
    pub min_ttc_s: Option<f64>,
    pub at_fault_collisions: usize,
    pub at_fault_vru: usize,
    pub at_fault_vehicle: usize,
    pub at_fault_object: usize,
    pub max_overspeed_mps: f64,
    pub min_direction_progress_m: f64,
    /// Failed comfort sub-metrics, `;`-separated.
    pub comfort_failed: String,
    pub collision: bool,
    pub off_road: bool,
    pub wrong_direction: bool,
    pub no_progress: bool,
    pub uncomfortable: bool,
    pub ttc_violation: bool,
    pub speeding: bool,
    pub sim_failed: bool,
    pub sim_failure_reason: String,
    pub samples: usize,
}

impl From<&ScenarioScore> for ScoreRow {
    fn from(s: &ScenarioScore) -> Self {
        let d = s.details.clone().unwrap_or_default();
        let names: Vec<&str> = d
            .comfort_failed
            .iter()
            .map(|c| match c {
                ComfortCheck::Jerk => "jerk",
                ComfortCheck::LatAcceleration => "lat_acceleration",
                ComfortCheck::LonAcceleration => "lon_acceleration",
                ComfortCheck::LonJerk => "lon_jerk",
                ComfortCheck::YawAcceleration => "yaw_acceleration",
                ComfortCheck::YawRate => "yaw_rate",
            })
            .collect();
        Self {
            scenario_id: s.scenario_id.clone(),
            scenario_type: s.scenario_type.name().to_string(),
            planner: s.planner.clone(),
            mode: s.mode.short().to_string(),
            score: s.score,
            no_ego_at_fault_collisions: s.no_ego_at_fault_collisions,
            drivable_area_compliance: s.drivable_area_compliance,
            driving_direction_compliance: s.driving_direction_compliance,
            ego_is_making_progress: s.ego_is_making_progress,
            ego_progress_along_expert_route: s.ego_progress_along_expert_route,
            time_to_collision_within_bound: s.time_to_collision_within_bound,
            speed_limit_compliance: s.speed_limit_compliance,
            ego_is_comfortable: s.ego_is_comfortable,
            progress_ratio: d.progress_ratio,
            ego_progress_m: d.ego_progress,
            expert_progress_m: d.expert_progress,
            min_ttc_s: d.min_ttc,
            at_fault_collisions: d.at_fault_collisions[0],
            at_fault_vru: d.at_fault_collisions[1],
            at_fault_vehicle: d.at_fault_collisions[2],
            at_fault_object: d.at_fault_collisions[3],
            max_overspeed_mps: d.max_overspeed,
            min_direction_progress_m: d.min_direction_progress,
            comfort_failed: names.join(";"),
            collision: s.flags.collision,
            off_road: s.flags.off_road,
            wrong_direction: s.flags.wrong_direction,
            no_progress: s.flags.no_progress,
            uncomfortable: s.flags.uncomfortable,
            ttc_violation: s.flags.ttc_violation,
            speeding: s.flags.speeding,
            sim_failed: s.flags.sim_failed,
            sim_failure_reason: s.flags.sim_failure_reason.clone().unwrap_or_default(),
            samples: s.samples,
        }
    }
}

#[cfg(test)]
#[allow(clippy::unwrap_used, clippy::expect_used)]
mod tests {
    use super::*;
    use soe_scenario::{SIMLOG_FORMAT_VERSION, SimStep, VehicleParameters, builder};

    /// The expert of `s` driven by `vehicle`: its states and the log's agents, as a SimLog.
    fn expert_log(s: &Scenario, vehicle: VehicleParameters) -> SimLog {
        let steps = (0..s.num_iterations() - 1)
            .map(|i| SimStep {
                iteration: i,
                ego: s.ego[s.log_index(i)],
                agents: s.observed_at(s.log_index(i)),
                traffic_lights: vec![],
                trajectory: None,
                expert_index: None,
            })
            .collect();
        SimLog {
            format_version: SIMLOG_FORMAT_VERSION,
            scenario_id: s.id.clone(),
            scenario_type: s.scenario_type,
            planner: "expert".into(),
            mode: AgentMode::NonReactive,
            vehicle,
            steps,
            failure: None,
        }
    }

    /// The same states scored as another vehicle score differently: a box reaching the lead
    /// 30 m ahead collides with it (at fault, front), one 10 m wide leaves the road. A metric
    /// that measured a Pacifica whatever the log says would score all three alike.
    #[test]
    fn every_metric_measures_the_logs_vehicle() {
        let s = builder::straight_road_scenario();
        let map = MapIndex::new(&s.map);
        let p = VehicleParameters::pacifica();
        let long = VehicleParameters { front_length: 31.0, length: 31.0 + p.rear_length, ..p };
        let wide = VehicleParameters { width: 10.0, ..p };
        let score = |v| score_scenario(&expert_log(&s, v), &s, &map);
        let (base, long, wide) = (score(p), score(long), score(wide));
        assert!(!base.flags.sim_failed, "{base:?}");
        assert_eq!(base.no_ego_at_fault_collisions, 1.0);
        assert_eq!(base.drivable_area_compliance, 1.0);
        assert_eq!(base.time_to_collision_within_bound, 1.0);
        let d = long.details.as_ref().unwrap();
        assert!(d.at_fault_collisions[2] > 0, "{d:?}");
        assert!(
            d.collisions
                .iter()
                .any(|c| c.track_id == 1 && c.collision_type == crate::CollisionType::ActiveFront)
        );
        assert_eq!(long.no_ego_at_fault_collisions, 0.0);
        assert_eq!(long.time_to_collision_within_bound, 0.0);
        assert_eq!(wide.drivable_area_compliance, 0.0);
        assert!(wide.details.as_ref().unwrap().first_off_road_sample == Some(0));
    }
}
