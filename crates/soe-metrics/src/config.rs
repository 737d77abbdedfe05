//! Every constant of nuPlan's closed-loop and open-loop scores in one place, with the devkit's
//! defaults (`simulation_metric/{low,high}_level/*.yaml` and the metric constructors).
//!
//! The fixture harness builds its own configs (the devkit's tests use other bounds); scoring
//! uses [`MetricConfig::nuplan`].

use serde::{Deserialize, Serialize};

/// An open interval `(lo, hi)`: a value passes when `lo < value < hi` (the devkit's
/// `WithinBoundMetricBase` is strict on both sides).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct Bounds {
    /// Lower bound, exclusive.
    pub lo: f64,
    /// Upper bound, exclusive.
    pub hi: f64,
}

impl Bounds {
    /// `(-a, a)`.
    pub const fn symmetric(a: f64) -> Self {
        Self { lo: -a, hi: a }
    }
    /// Whether `lo < v < hi`.
    pub fn contains(&self, v: f64) -> bool {
        v > self.lo && v < self.hi
    }
}

/// The six comfort sub-metric bounds (`ego_is_comfortable`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct ComfortConfig {
    /// Centre longitudinal acceleration, m/s^2 (-4.05, 2.40).
    pub lon_acceleration: Bounds,
    /// Centre lateral acceleration, m/s^2 (|a| < 4.89).
    pub lat_acceleration: Bounds,
    /// Jerk of |a_ra|, m/s^3 (|j| < 8.37).
    pub jerk: Bounds,
    /// Longitudinal jerk, m/s^3 (|j| < 4.13).
    pub lon_jerk: Bounds,
    /// Yaw rate, rad/s (|w| < 0.95).
    pub yaw_rate: Bounds,
    /// Yaw acceleration, rad/s^2 (|a| < 1.93).
    pub yaw_acceleration: Bounds,
}

impl ComfortConfig {
    /// nuPlan's CLS bounds (`low_level/ego_*_statistics.yaml`).
    pub const fn nuplan() -> Self {
        Self {
            lon_acceleration: Bounds { lo: -4.05, hi: 2.40 },
            lat_acceleration: Bounds::symmetric(4.89),
            jerk: Bounds::symmetric(8.37),
            lon_jerk: Bounds::symmetric(4.13),
            yaw_rate: Bounds::symmetric(0.95),
            yaw_acceleration: Bounds::symmetric(1.93),
        }
    }
}

/// Collision thresholds (`no_ego_at_fault_collisions_statistics.yaml`, `collision_utils.py`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct CollisionConfig {
    /// At-fault collisions with VRUs tolerated before the score drops (0).
    pub max_violation_vru: u32,
    /// At-fault collisions with vehicles tolerated (0).
    pub max_violation_vehicle: u32,
    /// At-fault collisions with static objects tolerated (1: one object gives 0.5).
    pub max_violation_object: u32,
    /// Speed at or below which the ego or a track counts as stopped, m/s (0.05).
    pub stopped_speed: f64,
    /// Angle beyond which a track counts as behind the ego, degrees (150).
    pub behind_angle_deg: f64,
    /// Masses in the collision energy, kg (2000 each).
    pub ego_mass: f64,
    /// Mass of the other party, kg.
    pub agent_mass: f64,
}

impl CollisionConfig {
    /// The devkit's defaults.
    pub const fn nuplan() -> Self {
        Self {
            max_violation_vru: 0,
            max_violation_vehicle: 0,
            max_violation_object: 1,
            stopped_speed: 0.05,
            behind_angle_deg: 150.0,
            ego_mass: 2000.0,
            agent_mass: 2000.0,
        }
    }
}

/// Time-to-collision settings (`time_to_collision_within_bound_statistics.yaml`).
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct TtcConfig {
    /// Projection step, s (0.1).
    pub time_step_size: f64,
    /// Projection horizon, s (3.0).
    pub time_horizon: f64,
    /// The TTC must stay strictly above this at every sample, s (0.95).
    pub least_min_ttc: f64,
    /// Ego speed at or below which no TTC is computed, m/s (0.005).
    pub stopped_speed: f64,
    /// Angle below which a track counts as ahead, degrees (30).
    pub ahead_angle_deg: f64,
    /// Angle beyond which a track counts as behind, degrees (150).
    pub behind_angle_deg: f64,
}

impl TtcConfig {
    /// The devkit's CLS settings.
    pub const fn nuplan() -> Self {
        Self {
            time_step_size: 0.1,
            time_horizon: 3.0,
            least_min_ttc: 0.95,
            stopped_speed: 5e-3,
            ahead_angle_deg: 30.0,
            behind_angle_deg: 150.0,
        }
    }
}

/// Every CLS constant, with nuPlan's defaults from [`MetricConfig::nuplan`].
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MetricConfig {
    /// Collision thresholds.
    pub collision: CollisionConfig,
    /// TTC settings.
    pub ttc: TtcConfig,
    /// Comfort bounds.
    pub comfort: ComfortConfig,
    /// Distance beyond which an off-area corner is a violation, m (0.3).
    pub drivable_max_violation: f64,
    /// Backward progress over the window below which direction compliance is 1, m (2).
    pub direction_compliance_threshold: f64,
    /// Backward progress at or beyond which it is 0 (between: 0.5), m (6).
    pub direction_violation_threshold: f64,
    /// Window of the direction check, s (1).
    pub direction_time_horizon: f64,
    /// Floor on both progress totals in the ratio, m (2).
    pub score_progress_threshold: f64,
    /// Ratio below which `ego_is_making_progress` is 0 (0.2).
    pub min_progress_ratio: f64,
    /// Overspeed normaliser, m/s (2.23).
    pub max_overspeed_value_threshold: f64,
    /// Anti-jitter radius of the route extraction, m (5).
    pub route_jitter_radius: f64,
    /// Metric weights in the scenario score: progress, TTC, speed limit, comfort (5, 5, 4, 2).
    pub weights: [f64; 4],
}

impl MetricConfig {
    /// nuPlan's closed-loop (CLS-NR / CLS-R) configuration.
    pub const fn nuplan() -> Self {
        Self {
            collision: CollisionConfig::nuplan(),
            ttc: TtcConfig::nuplan(),
            comfort: ComfortConfig::nuplan(),
            drivable_max_violation: 0.3,
            direction_compliance_threshold: 2.0,
            direction_violation_threshold: 6.0,
            direction_time_horizon: 1.0,
            score_progress_threshold: 2.0,
            min_progress_ratio: 0.2,
            max_overspeed_value_threshold: 2.23,
            route_jitter_radius: 5.0,
            weights: [5.0, 5.0, 4.0, 2.0],
        }
    }
}

impl Default for MetricConfig {
    fn default() -> Self {
        Self::nuplan()
    }
}

/// Open-loop score settings (`planner_*` YAMLs and `open_loop_boxes_weighted_average.yaml`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct OpenLoopConfig {
    /// Comparison horizons, s ([3, 5, 8]).
    pub comparison_horizon: Vec<usize>,
    /// Comparison frequency, Hz (1).
    pub comparison_frequency: usize,
    /// ADE threshold, m (8).
    pub max_average_l2_error: f64,
    /// FDE threshold, m (8).
    pub max_final_l2_error: f64,
    /// AHE threshold, rad (0.8).
    pub max_average_heading_error: f64,
    /// FHE threshold, rad (0.8).
    pub max_final_heading_error: f64,
    /// Miss thresholds per horizon, m ([6, 8, 16]).
    pub max_displacement_threshold: Vec<f64>,
    /// Largest tolerated miss rate (0.3).
    pub max_miss_rate: f64,
    /// Weights of ADE, FDE, AHE, FHE in the score (1, 1, 2, 2).
    pub weights: [f64; 4],
}

impl OpenLoopConfig {
    /// nuPlan's open-loop challenge configuration.
    pub fn nuplan() -> Self {
        Self {
            comparison_horizon: vec![3, 5, 8],
            comparison_frequency: 1,
            max_average_l2_error: 8.0,
            max_final_l2_error: 8.0,
            max_average_heading_error: 0.8,
            max_final_heading_error: 0.8,
            max_displacement_threshold: vec![6.0, 8.0, 16.0],
            max_miss_rate: 0.3,
            weights: [1.0, 1.0, 2.0, 2.0],
        }
    }
}

impl Default for OpenLoopConfig {
    fn default() -> Self {
        Self::nuplan()
    }
}
