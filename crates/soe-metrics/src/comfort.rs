//! `ego_is_comfortable` and its six sub-metrics, computed as the devkit's `state_extractors.py`
//! does: Savitzky-Golay smoothing of the acceleration (window min(8, n), order 2), a
//! Savitzky-Golay derivative for jerk (min(15, n), order 2), the yaw rate and yaw acceleration
//! from the unwrapped rear-axle heading (window min(5, n): the yaw extractor's declared 15 is
//! never passed on), rounding to 8 decimals after each stage, strict bounds at every sample.
//!
//! The centre acceleration is the devkit's component-wise formula (`VehicleParameters::
//! center_acceleration`), not rigid-body kinematics: that is what the devkit's comfort check
//! sees.

use crate::config::{Bounds, ComfortConfig};
use crate::error::MetricError;
use crate::savgol::{approximate_derivatives, phase_unwrap, round_all, savgol_filter};
use crate::stats::{Statistic, series_statistics};
use serde::{Deserialize, Serialize};
use soe_scenario::{EgoState, VehicleParameters};
const DECIMALS: i32 = 8;

/// Which acceleration signal (`acceleration_coordinate` in the devkit).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
pub enum AccelCoordinate {
    /// Centre longitudinal acceleration (body x).
    Lon,
    /// Centre lateral acceleration (body y).
    Lat,
    /// |rear-axle acceleration| (`dynamic_car_state.acceleration`).
    Magnitude,
}

/// Time stamps in seconds, as `time_us / 1e6`.
pub fn times_s(ego: &[EgoState]) -> Vec<f64> {
    ego.iter().map(|e| e.timestamp_us as f64 / 1e6).collect()
}

fn raw_acceleration(ego: &[EgoState], vehicle: &VehicleParameters, c: AccelCoordinate) -> Vec<f64> {
    ego.iter()
        .map(|e| match c {
            AccelCoordinate::Lon => vehicle.center_acceleration(e).0,
            AccelCoordinate::Lat => vehicle.center_acceleration(e).1,
            AccelCoordinate::Magnitude => e.ax.hypot(e.ay),
        })
        .collect()
}

/// `extract_ego_acceleration` of the box centre of `vehicle`: SG(min(8, n), 2) smoothing,
/// rounded to 8 decimals.
pub fn extract_acceleration(
    ego: &[EgoState],
    vehicle: &VehicleParameters,
    c: AccelCoordinate,
) -> Result<Vec<f64>, MetricError> {
    let a = raw_acceleration(ego, vehicle, c);
    let mut s = savgol_filter(&a, 8.min(a.len()), 2, 0, 1.0)?;
    round_all(&mut s, DECIMALS);
    Ok(s)
}

/// `extract_ego_jerk`: the SG(min(15, n), 2) first derivative of the smoothed acceleration,
/// with the mean time step as delta, rounded to 8 decimals.
pub fn extract_jerk(
    ego: &[EgoState],
    vehicle: &VehicleParameters,
    c: AccelCoordinate,
) -> Result<Vec<f64>, MetricError> {
    let a = extract_acceleration(ego, vehicle, c)?;
    let t = times_s(ego);
    let mut j = approximate_derivatives(&a, &t, 15.min(a.len()), 2, 1)?;
    round_all(&mut j, DECIMALS);
    Ok(j)
}

/// `extract_ego_yaw_rate`: the SG(min(5, n), `poly_order`) `deriv_order`-th derivative of the
/// unwrapped rear-axle heading, rounded to 8 decimals (yaw rate: 1, 2; yaw acceleration: 2, 3).
pub fn extract_yaw_derivative(
    ego: &[EgoState],
    deriv_order: usize,
    poly_order: usize,
) -> Result<Vec<f64>, MetricError> {
    let h: Vec<f64> = ego.iter().map(|e| e.pose.heading).collect();
    let t = times_s(ego);
    let mut r = approximate_derivatives(&phase_unwrap(&h), &t, 5, poly_order, deriv_order)?;
    round_all(&mut r, DECIMALS);
    Ok(r)
}

/// A per-sample series with optional bounds (`WithinBoundMetricBase`).
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct BoundedSeries {
    /// The values, one per sample.
    pub values: Vec<f64>,
    /// The bounds, if the metric has any.
    pub bounds: Option<Bounds>,
    /// Whether every value is strictly inside the bounds (`None` without bounds).
    pub within_bounds: Option<bool>,
}

impl BoundedSeries {
    /// Wraps values and checks them against `bounds`.
    pub fn new(values: Vec<f64>, bounds: Option<Bounds>) -> Self {
        let within_bounds = bounds.map(|b| values.iter().all(|&v| b.contains(v)));
        Self { values, bounds, within_bounds }
    }
    /// MAX, MIN, MEAN, P90 and, with bounds, the BOOLEAN (devkit emission order).
    pub fn statistics(&self) -> Vec<Statistic> {
        let mut s = series_statistics(&self.values);
        if let Some(b) = self.within_bounds {
            s.push(Statistic::boolean(b));
        }
        s
    }
    /// The largest |value| (0 for an empty series).
    pub fn max_abs(&self) -> f64 {
        self.values.iter().fold(0.0, |m: f64, v| m.max(v.abs()))
    }
}

/// The comfort sub-metrics, in the devkit's order.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
#[allow(missing_docs)]
pub enum ComfortCheck {
    Jerk,
    LatAcceleration,
    LonAcceleration,
    LonJerk,
    YawAcceleration,
    YawRate,
}

/// The six sub-metrics and the overall flag.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct ComfortResult {
    /// |a| jerk.
    pub jerk: BoundedSeries,
    /// Centre lateral acceleration.
    pub lat_acceleration: BoundedSeries,
    /// Centre longitudinal acceleration.
    pub lon_acceleration: BoundedSeries,
    /// Longitudinal jerk.
    pub lon_jerk: BoundedSeries,
    /// Yaw acceleration.
    pub yaw_acceleration: BoundedSeries,
    /// Yaw rate.
    pub yaw_rate: BoundedSeries,
    /// All six within their bounds.
    pub comfortable: bool,
    /// The sub-metrics that left their bounds.
    pub failed: Vec<ComfortCheck>,
}

impl ComfortResult {
    /// `ego_is_comfortable` statistics: one BOOLEAN.
    pub fn statistics(&self) -> Vec<Statistic> {
        vec![Statistic::boolean(self.comfortable)]
    }
    /// The score: 1 if comfortable, else 0.
    pub fn score(&self) -> f64 {
        if self.comfortable { 1.0 } else { 0.0 }
    }
}

/// `ego_is_comfortable` over ego states (rear-axle states with time stamps) of `vehicle`
/// (the SimLog's; the accelerations are its box centre's).
pub fn ego_is_comfortable(
    ego: &[EgoState],
    vehicle: &VehicleParameters,
    cfg: &ComfortConfig,
) -> Result<ComfortResult, MetricError> {
    let jerk =
        BoundedSeries::new(extract_jerk(ego, vehicle, AccelCoordinate::Magnitude)?, Some(cfg.jerk));
    let lat_acceleration = BoundedSeries::new(
        extract_acceleration(ego, vehicle, AccelCoordinate::Lat)?,
        Some(cfg.lat_acceleration),
    );
    let lon_acceleration = BoundedSeries::new(
        extract_acceleration(ego, vehicle, AccelCoordinate::Lon)?,
        Some(cfg.lon_acceleration),
    );
    let lon_jerk =
        BoundedSeries::new(extract_jerk(ego, vehicle, AccelCoordinate::Lon)?, Some(cfg.lon_jerk));
    let yaw_acceleration =
        BoundedSeries::new(extract_yaw_derivative(ego, 2, 3)?, Some(cfg.yaw_acceleration));
    let yaw_rate = BoundedSeries::new(extract_yaw_derivative(ego, 1, 2)?, Some(cfg.yaw_rate));
    let checks = [
        (ComfortCheck::Jerk, &jerk),
        (ComfortCheck::LatAcceleration, &lat_acceleration),
        (ComfortCheck::LonAcceleration, &lon_acceleration),
        (ComfortCheck::LonJerk, &lon_jerk),
        (ComfortCheck::YawAcceleration, &yaw_acceleration),
        (ComfortCheck::YawRate, &yaw_rate),
    ];
    let failed: Vec<ComfortCheck> =
        checks.iter().filter(|(_, s)| s.within_bounds == Some(false)).map(|(c, _)| *c).collect();
    Ok(ComfortResult {
        comfortable: failed.is_empty(),
        failed,
        jerk,
        lat_acceleration,
        lon_acceleration,
        lon_jerk,
        yaw_acceleration,
        yaw_rate,
    })
}

/// `ego_mean_speed`: the plain mean of |v_ra| (not in the CLS).
pub fn ego_mean_speed(ego: &[EgoState]) -> f64 {
    crate::stats::mean(&ego.iter().map(|e| e.speed()).collect::<Vec<_>>())
}

#[cfg(test)]
mod tests {
    use super::*;
    use soe_scenario::Pose;

    fn straight(n: usize, v: f64, a: f64) -> Vec<EgoState> {
        (0..n)
            .map(|k| {
                let t = k as f64 * 0.1;
                EgoState {
                    timestamp_us: k as i64 * 100_000,
                    pose: Pose::new(v * t + 0.5 * a * t * t, 0.0, 0.0),
                    vx: v + a * t,
                    ax: a,
                    ..EgoState::default()
                }
            })
            .collect()
    }

    #[test]
    fn constant_acceleration_is_comfortable() {
        let r = ego_is_comfortable(
            &straight(149, 5.0, 1.0),
            &VehicleParameters::pacifica(),
            &ComfortConfig::nuplan(),
        )
        .unwrap();
        assert!(r.comfortable, "{:?}", r.failed);
        assert!(r.lon_acceleration.values.iter().all(|v| (v - 1.0).abs() < 1e-8));
        assert!(r.jerk.values.iter().all(|v| v.abs() < 1e-6));
    }

    #[test]
    fn hard_braking_fails_lon_acceleration_only() {
        let r = ego_is_comfortable(
            &straight(149, 15.0, -5.0),
            &VehicleParameters::pacifica(),
            &ComfortConfig::nuplan(),
        )
        .unwrap();
        assert_eq!(r.failed, vec![ComfortCheck::LonAcceleration]);
    }

    #[test]
    fn a_step_in_acceleration_is_a_lon_jerk() {
        // -3.5 -> +1.5 m/s^2 at sample 70: scipy 1.9.3 smooths it into [-3.96875, 1.96875]
        // (inside the bounds; the even window overshoots), with a peak lon jerk of 5.02232143 at
        // sample 69 (above 4.13) and a |a| jerk of at most 2.00892857 (below 8.37).
        let mut e = straight(149, 10.0, 0.0);
        for (k, s) in e.iter_mut().enumerate() {
            s.ax = if k < 70 { -3.5 } else { 1.5 };
        }
        let r = ego_is_comfortable(&e, &VehicleParameters::pacifica(), &ComfortConfig::nuplan())
            .unwrap();
        assert_eq!(r.failed, vec![ComfortCheck::LonJerk]);
        let (k, m) = r
            .lon_jerk
            .values
            .iter()
            .enumerate()
            .fold((0, f64::MIN), |a, (i, &v)| if v > a.1 { (i, v) } else { a });
        assert_eq!(k, 69);
        assert!((m - 5.02232143).abs() < 1e-8, "{m}");
        assert!((r.jerk.max_abs() - 2.00892857).abs() < 1e-8);
        let lon = &r.lon_acceleration.values;
        assert_eq!(lon.iter().copied().fold(f64::MAX, f64::min), -3.96875);
        assert_eq!(lon.iter().copied().fold(f64::MIN, f64::max), 1.96875);
    }

    #[test]
    fn too_short_to_score() {
        assert!(
            ego_is_comfortable(
                &straight(3, 5.0, 0.0),
                &VehicleParameters::pacifica(),
                &ComfortConfig::nuplan()
            )
            .is_err()
        );
    }
}
