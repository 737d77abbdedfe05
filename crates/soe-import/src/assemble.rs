//! From a decoded log (ego poses, tracks, map) to a [`Scenario`]: the history split, the
//! expert's body-frame rates, the route along the lanes the expert drives and the mission goal.

use crate::error::ImportError;
use soe_scenario::geometry::unwrap_angles;
use soe_scenario::{
    AgentTrack, EgoState, FORMAT_VERSION, Layer, MapIndex, Point, Pose, Route, Scenario,
    ScenarioType, TrafficLightSeries, VehicleParameters, angle_diff,
};
use std::path::Path;

/// History kept before iteration 0: the first 2 s of the log (20 samples at 10 Hz).
pub const HISTORY_STEPS: usize = 20;
/// Fewest simulated iterations an imported scenario keeps (2 s).
pub const MIN_ITERATIONS: usize = 20;
/// How far the route is extended along successors past the expert's last lane, m: planners
/// need a path beyond the end of the log.
const ROUTE_EXTENSION_M: f64 = 150.0;

/// The decoded log, before the scenario is assembled.
#[derive(Debug, Clone)]
pub(crate) struct RawLog {
    pub id: String,
    pub timestamps_us: Vec<i64>,
    /// Expert rear-axle poses, one per time stamp.
    pub ego: Vec<Pose>,
    /// Expert rear-axle velocity in the map frame where the source gives it.
    pub ego_velocity: Option<Vec<Point>>,
    pub agents: Vec<AgentTrack>,
    pub lights: Vec<TrafficLightSeries>,
}

/// The vehicle an imported expert is taken to be (nuPlan's Pacifica): the scenario format has
/// no field for it, so every scenario's recorded ego is this one
/// (`Scenario::ego_vehicle_parameters`). The importers pass it explicitly to the
/// centre-to-rear-axle conversion, which takes any vehicle.
pub const EGO: VehicleParameters = VehicleParameters::pacifica();

/// Central differences (one-sided at the ends) of a series against time, per second.
fn derivative(v: &[f64], t_us: &[i64]) -> Vec<f64> {
    let n = v.len();
    (0..n)
        .map(|k| {
            let (a, b) = (k.saturating_sub(1), (k + 1).min(n - 1));
            let dt = (t_us[b] - t_us[a]) as f64 * 1e-6;
            if b > a && dt > 0.0 { (v[b] - v[a]) / dt } else { 0.0 }
        })
        .collect()
}

/// Map-frame velocities of a position series by central differences.
#[cfg_attr(not(feature = "av2"), allow(dead_code))]
pub(crate) fn velocities(p: &[Point], t_us: &[i64]) -> Vec<Point> {
    let xs: Vec<f64> = p.iter().map(|q| q.x).collect();
    let ys: Vec<f64> = p.iter().map(|q| q.y).collect();
    derivative(&xs, t_us)
        .into_iter()
        .zip(derivative(&ys, t_us))
        .map(|(x, y)| Point::new(x, y))
        .collect()
}

/// Rear-axle poses and map-frame velocities of an ego `vehicle` recorded at its box centre:
/// the axle is `rear_axle_to_center` behind the centre along the heading, and its velocity is
/// the centre velocity less `omega x d` (the yaw rate's lateral part at the centre).
pub(crate) fn ego_from_centre(
    centre: &[Pose],
    vel: &[Point],
    t_us: &[i64],
    vehicle: &VehicleParameters,
) -> (Vec<Pose>, Vec<Point>) {
    let d = vehicle.rear_axle_to_center();
    let h = unwrap_angles(&centre.iter().map(|p| p.heading).collect::<Vec<_>>());
    let w = derivative(&h, t_us);
    let poses = centre.iter().map(|c| vehicle.rear_axle_pose(*c)).collect();
    let v = vel
        .iter()
        .zip(h.iter().zip(&w))
        .map(|(v, (h, w))| *v - Point::new(-h.sin(), h.cos()) * (w * d))
        .collect();
    (poses, v)
}

/// Body-frame ego states: velocity from the source (or differences of the rear-axle
/// positions), yaw rate and accelerations from differences.
fn ego_states(raw: &RawLog) -> Vec<EgoState> {
    let t = &raw.timestamps_us;
    let headings = unwrap_angles(&raw.ego.iter().map(|p| p.heading).collect::<Vec<_>>());
    let yaw_rate = derivative(&headings, t);
    let pts: Vec<Point> = raw.ego.iter().map(|p| p.point()).collect();
    let vel = raw.ego_velocity.clone().unwrap_or_else(|| velocities(&pts, t));
    let body: Vec<(f64, f64)> = raw
        .ego
        .iter()
        .zip(&vel)
        .map(|(p, v)| {
            let (s, c) = p.heading.sin_cos();
            (c * v.x + s * v.y, -s * v.x + c * v.y)
        })
        .collect();
    let vx: Vec<f64> = body.iter().map(|b| b.0).collect();
    let ax = derivative(&vx, t);
    let yaw_acc = derivative(&yaw_rate, t);
    (0..raw.ego.len())
        .map(|k| EgoState {
            timestamp_us: t[k],
            pose: raw.ego[k],
            vx: body[k].0,
            vy: body[k].1,
            ax: ax[k],
            ay: body[k].0 * yaw_rate[k],
            steering_angle: 0.0,
            steering_rate: 0.0,
            angular_velocity: yaw_rate[k],
            angular_acceleration: yaw_acc[k],
        })
        .collect()
}

/// The lane or connector under a box-centre pose, preferring the current lane, then its
/// successors, then the best-aligned one; `None` off the lanes or against their direction.
fn lane_at(map: &MapIndex, pose: Pose, current: Option<usize>) -> Option<usize> {
    let p = pose.point();
    let mut cands: Vec<usize> = map.containing(Layer::Lane, p);
    cands.extend(map.containing(Layer::LaneConnector, p));
    let misalign =
        |i: usize| angle_diff(map.segments[i].nearest_pose(p).heading, pose.heading).abs();
    cands.retain(|&i| misalign(i) < std::f64::consts::FRAC_PI_2);
    if let Some(c) = current {
        if cands.contains(&c) {
            return Some(c);
        }
        if let Some(&s) = map.segments[c].successors.iter().find(|s| cands.contains(s)) {
            return Some(s);
        }
    }
    cands.into_iter().min_by(|a, b| misalign(*a).total_cmp(&misalign(*b)))
}

/// The expert's route: the lanes its box centre visits from t0 on, extended along the
/// best-aligned successors for [`ROUTE_EXTENSION_M`].
fn expert_route(map: &MapIndex, ego: &[EgoState], vehicle: &VehicleParameters) -> Route {
    let mut lanes: Vec<usize> = Vec::new();
    for e in ego {
        if let Some(l) = lane_at(map, vehicle.center_pose(e.pose), lanes.last().copied())
            && lanes.last() != Some(&l)
        {
            lanes.push(l);
        }
    }
    let mut added = 0.0;
    while let Some(&last) = lanes.last() {
        let seg = &map.segments[last];
        let end = seg.pose_at(seg.length());
        let next = seg.successors.iter().copied().filter(|s| !lanes.contains(s)).min_by(|a, b| {
            let d = |i: usize| angle_diff(map.segments[i].pose_at(1.0).heading, end.heading).abs();
            d(*a).total_cmp(&d(*b))
        });
        match next {
            Some(n) if added < ROUTE_EXTENSION_M => {
                added += map.segments[n].length();
                lanes.push(n);
            }
            _ => break,
        }
    }
    let mut roadblocks = Vec::new();
    for &l in &lanes {
        let rb = map.segments[l].roadblock;
        if roadblocks.last() != Some(&rb) {
            roadblocks.push(rb);
        }
    }
    Route { roadblocks, lanes: lanes.iter().map(|&l| map.segments[l].id).collect() }
}

/// Assembles and validates the scenario. Validation problems of the map are reported in
/// `map_file`, the others in `file`.
pub(crate) fn assemble(
    file: &Path,
    map_file: &Path,
    raw: RawLog,
    map: soe_scenario::Map,
) -> Result<Scenario, ImportError> {
    let n = raw.timestamps_us.len();
    if n < MIN_ITERATIONS + 2 || raw.ego.len() != n {
        return Err(ImportError::content(
            file,
            "log",
            format!(
                "{n} time stamps ({} ego poses): at least {} needed",
                raw.ego.len(),
                MIN_ITERATIONS + 2
            ),
        ));
    }
    let t0_index = HISTORY_STEPS.min(n - MIN_ITERATIONS);
    let ego = ego_states(&raw);
    let mut scenario = Scenario {
        format_version: FORMAT_VERSION,
        id: raw.id,
        scenario_type: ScenarioType::Other,
        map,
        timestamps_us: raw.timestamps_us,
        t0_index,
        mission_goal: ego.last().map(|e| e.pose),
        ego,
        agents: raw.agents,
        traffic_lights: raw.lights,
        route: Route::default(),
    };
    // Validated before the map is indexed and the route searched: the index and the route
    // search assume finite, well-formed geometry (the route itself is checked again below).
    let invalid = |errors: Vec<soe_scenario::ValidationError>| match errors.first() {
        Some(first) => Err(ImportError::Invalid {
            file: if first.location.starts_with("map.") { map_file } else { file }.to_path_buf(),
            kind: first.kind,
            first: first.to_string(),
            count: errors.len(),
        }),
        None => Ok(()),
    };
    invalid(soe_scenario::validate_scenario(&scenario))?;
    let index = MapIndex::new(&scenario.map);
    let route = expert_route(&index, &scenario.ego[t0_index..], &scenario.ego_vehicle_parameters());
    if route.roadblocks.is_empty() {
        return Err(ImportError::content(file, "ego", "the expert is never on a lane of the map"));
    }
    scenario.route = route;
    invalid(soe_scenario::validate_scenario(&scenario))?;
    Ok(scenario)
}
