//! Conformance with the nuPlan devkit's own metric test fixtures
//! (`tests/data/nuplan-metric-fixtures`, 45 JSON cases, Apache-2.0, see its NOTICE.md).
//!
//! The harness reproduces `nuplan/planning/metrics/utils/testing_utils.py`:
//! - history = `[ego] + ego_future_states`, rear-axle states built with yaw rate and yaw
//!   acceleration 0; observations = `[world] + world_future_states` (vehicles, bicycles and
//!   pedestrians only, box size `[width, length]`, velocity `(speed, 0)`);
//! - each history sample carries the trajectory of the devkit's `SimplePlanner` (10 s at 1 s,
//!   acceleration 0, max velocity 5 m/s, kinematic bicycle);
//! - each metric is built with the bounds its devkit test file uses;
//! - statistics are compared in emission order with `np.isclose(expected, actual, atol=1e-2)`,
//!   time series after rounding to 2 decimals.
//!
//! Cases whose metric needs the (non-public) Las Vegas map are reported as skipped-map; where
//! the missing fact is a single map property (the in-lane flag, a lane's speed limit), the
//! case is also run with that fact injected and must then match. Run with
//! `cargo test -p soe-metrics --release --test conformance -- --nocapture` to see the table.
#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic on broken fixtures

use serde_json::Value;
use soe_metrics::collision::{CollisionType, no_ego_at_fault_collisions};
use soe_metrics::comfort::{
    AccelCoordinate, BoundedSeries, ego_is_comfortable, ego_mean_speed, extract_acceleration,
    extract_jerk, extract_yaw_derivative,
};
use soe_metrics::compliance::speed_limit_compliance;
use soe_metrics::config::{Bounds, CollisionConfig, ComfortConfig, OpenLoopConfig, TtcConfig};
use soe_metrics::openloop::{
    ExpertPoint, OpenLoopMetric, OpenLoopVehicles, ego_expert_l2_error, open_loop_errors,
    open_loop_from_errors,
};
use soe_metrics::stats::{StatType, Statistic, TimeSeries, series_statistics};
use soe_metrics::ttc::{TtcContext, time_to_collision};
use soe_scenario::{
    AgentType, EgoState, ObservedAgent, Pose, Trajectory, TrajectoryPoint, VehicleParameters,
    wrap_angle,
};
use std::path::{Path, PathBuf};

/// The fixtures' ego: the devkit's tests build every state with `get_pacifica_parameters()`.
const EGO: VehicleParameters = VehicleParameters::pacifica();

fn fixtures_dir() -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data/nuplan-metric-fixtures")
}

fn all_cases(dir: &Path) -> Vec<PathBuf> {
    let mut out = Vec::new();
    let mut stack = vec![dir.to_path_buf()];
    while let Some(d) = stack.pop() {
        for e in std::fs::read_dir(&d).unwrap() {
            let p = e.unwrap().path();
            if p.is_dir() {
                stack.push(p);
            } else if p.extension().is_some_and(|x| x == "json") {
                out.push(p);
            }
        }
    }
    out.sort();
    out
}

/// The fixtures are Python `json.dump` output: `Infinity` / `NaN` are not JSON.
fn load(p: &Path) -> Value {
    let text = std::fs::read_to_string(p).unwrap();
    let text = text
        .replace("-Infinity", "\"-inf\"")
        .replace("Infinity", "\"inf\"")
        .replace("NaN", "\"nan\"");
    serde_json::from_str(&text).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

fn num(v: &Value) -> f64 {
    match v {
        Value::Number(n) => n.as_f64().unwrap(),
        Value::Bool(b) => f64::from(u8::from(*b)),
        Value::String(s) => s.parse().unwrap(),
        other => panic!("not a number: {other}"),
    }
}

fn ego_state(v: &Value) -> EgoState {
    let p = &v["pose"];
    EgoState {
        timestamp_us: v["time_us"].as_i64().unwrap(),
        pose: Pose::new(num(&p[0]), num(&p[1]), num(&p[2])),
        vx: num(&v["velocity"][0]),
        vy: num(&v["velocity"][1]),
        ax: num(&v["acceleration"][0]),
        ay: num(&v["acceleration"][1]),
        ..EgoState::default()
    }
}

/// `from_scene_to_tracked_objects`: vehicles, bicycles, pedestrians (generic objects are not
/// read by the devkit either); `size` is `[width, length]`, velocity `(speed, 0)`.
fn world(v: &Value) -> Vec<ObservedAgent> {
    let mut out = Vec::new();
    for (key, t) in [
        ("vehicles", AgentType::Vehicle),
        ("bicycles", AgentType::Bicycle),
        ("pedestrians", AgentType::Pedestrian),
    ] {
        for o in v[key].as_array().into_iter().flatten() {
            let b = &o["box"];
            let (w, l) = match b.get("size") {
                Some(s) => (num(&s[0]), num(&s[1])),
                None => (0.5, 0.5),
            };
            let p = &b["pose"];
            out.push(ObservedAgent {
                track_id: o["id"].as_u64().unwrap() as u32,
                agent_type: t,
                pose: Pose::new(num(&p[0]), num(&p[1]), num(&p[2])),
                length: l,
                width: w,
                vx: num(&o["speed"]),
                vy: 0.0,
            });
        }
    }
    out
}

struct History {
    ego: Vec<EgoState>,
    agents: Vec<Vec<ObservedAgent>>,
    expert: Vec<EgoState>,
}

fn history(j: &Value) -> History {
    let mut ego = vec![ego_state(&j["ego"])];
    let mut agents = vec![world(&j["world"])];
    for (e, w) in j["ego_future_states"]
        .as_array()
        .into_iter()
        .flatten()
        .zip(j["world_future_states"].as_array().into_iter().flatten())
    {
        ego.push(ego_state(e));
        agents.push(world(w));
    }
    let expert = j["expert_ego_states"].as_array().into_iter().flatten().map(ego_state).collect();
    History { ego, agents, expert }
}

/// The devkit's `SimplePlanner(horizon 10 s, sampling 1 s, acceleration 0, max velocity 5)`
/// propagated with its kinematic bicycle (zero steering).
fn simple_planner(e: &EgoState) -> Trajectory {
    let dt = 1.0;
    let (mut x, mut y, mut h) = (e.pose.x, e.pose.y, e.pose.heading);
    let (mut vx, mut vy, mut ax) = (e.vx, e.vy, 0.0);
    let mut t = e.timestamp_us;
    let mut points = vec![TrajectoryPoint { timestamp_us: t, pose: Pose::new(x, y, h) }];
    for _ in 0..10 {
        let speed = vx.hypot(vy);
        if speed > 5.0 {
            ax = 5.0 - speed;
        }
        // `_update_commands` keeps the acceleration (ideal == current); Euler step with the
        // old longitudinal velocity; lateral velocity 0 afterwards.
        let ideal = ax;
        let accel = dt / (dt + 0.2) * (ideal - ax) + ax;
        x += vx * h.cos() * dt;
        y += vx * h.sin() * dt;
        h = wrap_angle(h);
        vx += accel * dt;
        vy = 0.0;
        ax = accel;
        t += 1_000_000;
        points.push(TrajectoryPoint { timestamp_us: t, pose: Pose::new(x, y, h) });
    }
    Trajectory { points }
}

#[derive(Debug, Clone)]
enum Status {
    Pass,
    SkippedMap(String),
    KnownArtefact(String),
    Fail(String),
}

struct Expected {
    stats: Vec<(String, f64)>,
    series: Option<(Vec<i64>, Vec<f64>)>,
}

fn expected(j: &Value) -> Vec<Expected> {
    let e = &j["expected"];
    // The stop-line case carries no expectation at all.
    let list: Vec<&Value> = match e {
        Value::Array(a) => a.iter().collect(),
        Value::Null => Vec::new(),
        v => vec![v],
    };
    list.into_iter()
        .map(|r| Expected {
            stats: r["statistics"]
                .as_array()
                .unwrap()
                .iter()
                .map(|s| (s[0].as_str().unwrap().to_string(), num(&s[1])))
                .collect(),
            series: r.get("time_series").and_then(|t| {
                let ts = t.get("time_stamps")?.as_array()?;
                let vs = t.get("values")?.as_array()?;
                Some((
                    ts.iter().map(|v| v.as_i64().unwrap()).collect(),
                    vs.iter().map(num).collect(),
                ))
            }),
        })
        .collect()
}

/// `np.isclose(expected, actual, atol=1e-2)` (rtol 1e-5 relative to the actual value).
fn isclose(expected: f64, actual: f64) -> bool {
    if expected.is_infinite() || actual.is_infinite() {
        return expected == actual;
    }
    (expected - actual).abs() <= 1e-2 + 1e-5 * actual.abs()
}

/// One metric result: statistics and an optional time series.
struct Ours {
    stats: Vec<Statistic>,
    series: Option<TimeSeries>,
}

fn compare(exp: &[Expected], ours: &[Ours]) -> Result<(), String> {
    for (i, o) in ours.iter().enumerate() {
        let e = exp.get(i).ok_or(format!("no expected result {i}"))?;
        if e.stats.len() != o.stats.len() {
            return Err(format!(
                "result {i}: {} statistics, expected {}: {:?}",
                o.stats.len(),
                e.stats.len(),
                o.stats
            ));
        }
        for (k, ((et, ev), s)) in e.stats.iter().zip(&o.stats).enumerate() {
            if et != s.kind.name() {
                return Err(format!(
                    "result {i} stat {k}: type {} vs expected {et}",
                    s.kind.name()
                ));
            }
            if !isclose(*ev, s.value) {
                return Err(format!("result {i} stat {k} ({et}): {} vs expected {ev}", s.value));
            }
        }
        if let (Some((ets, evs)), Some(ts)) = (&e.series, &o.series) {
            if !ets.is_empty() {
                if *ets != ts.time_stamps {
                    return Err(format!("result {i}: time stamps differ"));
                }
                let rounded: Vec<f64> =
                    ts.values.iter().map(|v| soe_metrics::savgol::round_decimals(*v, 2)).collect();
                if rounded.len() != evs.len()
                    || rounded.iter().zip(evs).any(|(a, b)| !(a == b || (a.is_nan() && b.is_nan())))
                {
                    return Err(format!("result {i}: series {rounded:?} vs expected {evs:?}"));
                }
            }
        }
    }
    Ok(())
}

fn series_result(h: &History, b: BoundedSeries) -> Ours {
    Ours {
        stats: b.statistics(),
        series: Some(TimeSeries {
            time_stamps: h.ego.iter().map(|e| e.timestamp_us).collect(),
            values: b.values,
        }),
    }
}

fn check(exp: &[Expected], ours: Vec<Ours>) -> Status {
    match compare(exp, &ours) {
        Ok(()) => Status::Pass,
        Err(e) => Status::Fail(e),
    }
}

/// The collision types the devkit test file asserts for each case.
fn asserted_types(case: &str) -> Vec<CollisionType> {
    use CollisionType::*;
    match case {
        "no_collision" => vec![],
        "active_front_collision" => vec![ActiveFront],
        "active_lateral_collision" => vec![ActiveLateral],
        "active_rear_collision" => vec![ActiveRear],
        "stopped_track_collision" => vec![StoppedTrack],
        "stopped_ego_collision" => vec![StoppedEgo],
        "multiple_collisions" => vec![ActiveLateral, ActiveFront, ActiveFront],
        _ => vec![],
    }
}

fn collision_case(case: &str, h: &History, exp: &[Expected]) -> Status {
    let n = h.ego.len();
    let run = |in_lane: bool| {
        no_ego_at_fault_collisions(
            &h.ego,
            &EGO,
            &h.agents,
            &vec![in_lane; n],
            &CollisionConfig::nuplan(),
        )
    };
    let types: Vec<CollisionType> = run(true).collisions.iter().map(|c| c.collision_type).collect();
    if types != asserted_types(case) {
        return Status::Fail(format!(
            "collision types {types:?}, devkit test asserts {:?}",
            asserted_types(case)
        ));
    }
    let ok =
        |in_lane: bool| compare(exp, &[Ours { stats: run(in_lane).statistics(), series: None }]);
    match (ok(true), ok(false)) {
        (Ok(()), Ok(())) => Status::Pass,
        (a, b) => {
            // Map-dependent: the in-lane fact at the lateral contact decides.
            let fact = match case {
                "active_lateral_collision" => Some((false, b)),
                "multiple_collisions" => Some((true, a)),
                _ => None,
            };
            match fact {
                Some((lane, Ok(()))) => Status::SkippedMap(format!(
                    "at-fault needs the in-lane fact at the lateral contact; matches with in_lane={lane} injected; \
                     covered by maps::lateral_contact_at_fault_only_off_lane"
                )),
                Some((_, Err(e))) => Status::Fail(format!("with the in-lane fact injected: {e}")),
                None => Status::Fail(format!("{:?} / {:?}", ok(true), ok(false))),
            }
        }
    }
}

fn ttc_case(j: &Value, h: &History, exp: &[Expected]) -> Status {
    let mp = &j["metric_parameters"];
    let cfg = TtcConfig {
        time_step_size: num(&mp["time_step_size"]),
        time_horizon: num(&mp["time_horizon"]),
        least_min_ttc: num(&mp["least_min_ttc"]),
        ..TtcConfig::nuplan()
    };
    let n = h.ego.len();
    // The result must not depend on the map facts the fixture cannot supply.
    for in_lane in [true, false] {
        for in_intersection in [true, false] {
            let lane = vec![in_lane; n];
            let inter = vec![in_intersection; n];
            let col = no_ego_at_fault_collisions(
                &h.ego,
                &EGO,
                &h.agents,
                &lane,
                &CollisionConfig::nuplan(),
            );
            let mut collided_at = vec![Vec::new(); n];
            for c in &col.collisions {
                collided_at[c.sample].push(c.track_id);
            }
            let ctx = TtcContext {
                at_fault_at: &col.at_fault_at,
                in_lane: &lane,
                in_intersection: &inter,
                collided_at: &collided_at,
            };
            let r = time_to_collision(&h.ego, &EGO, &h.agents, &ctx, &cfg);
            let ours = Ours { stats: r.statistics(), series: Some(r.time_series(&h.ego)) };
            if let Err(e) = compare(exp, &[ours]) {
                return Status::Fail(format!(
                    "in_lane={in_lane} in_intersection={in_intersection}: {e}"
                ));
            }
        }
    }
    Status::Pass
}

fn open_loop_case(metric: &str, h: &History, exp: &[Expected]) -> Status {
    let cfg = OpenLoopConfig::nuplan();
    let trajs: Vec<Trajectory> = h.ego.iter().map(simple_planner).collect();
    let frames: Vec<(usize, &Trajectory)> = trajs.iter().enumerate().collect();
    // `get_expert_ego_trajectory()[0::1]` then the mock's `get_ego_future_trajectory(last, 8,
    // 8)`: the expert states after the last frame.
    let mut expert: Vec<ExpertPoint> = h
        .expert
        .iter()
        .map(|e| ExpertPoint { timestamp_us: e.timestamp_us, pose: e.pose })
        .collect();
    let last = h.ego.len() - 1;
    let future: Vec<ExpertPoint> = expert.iter().skip(last + 1).take(8).copied().collect();
    expert.extend(future);
    let errors =
        open_loop_errors(&frames, &expert, &OpenLoopVehicles { planned: EGO, expert: EGO }, &cfg);
    let s = open_loop_from_errors("fixture", &errors, &cfg);
    let pick = |m: &OpenLoopMetric| m.statistics();
    let stats = match metric {
        "planner_expert_average_l2_error_within_bound" => pick(&s.ade),
        "planner_expert_final_l2_error_within_bound" => pick(&s.fde),
        "planner_expert_average_heading_error_within_bound" => pick(&s.ahe),
        "planner_expert_final_heading_error_within_bound" => pick(&s.fhe),
        "planner_miss_rate_within_bound" => s.miss_statistics(),
        _ => unreachable!(),
    };
    check(exp, vec![Ours { stats, series: None }])
}

fn map_skip(metric: &str) -> Option<&'static str> {
    Some(match metric {
        "drivable_area_compliance" => {
            "needs the lanes and drivable area of us-nv-las-vegas-strip; covered by \
             maps::drivable_area_small_and_large_excursions"
        }
        "driving_direction_compliance" => {
            "needs the lane baselines; covered by maps::driving_backwards_is_penalised_by_distance"
        }
        "ego_is_making_progress" => {
            "needs the expert route on the map; covered by maps::progress_ratio_and_making_progress"
        }
        "ego_lane_change" => {
            "needs the lanes the corners are in; covered by maps::lane_change_detected_on_two_lane_road"
        }
        "ego_progress_along_expert_route" => {
            "needs the expert route on the map; covered by maps::progress_ratio_and_making_progress, \
             maps::progress_without_expert_route_is_one, maps::progress_backwards_is_zero"
        }
        "ego_stop_at_stop_line" => {
            "needs stop lines; not part of the CLS (not configured), not ported"
        }
        _ => return None,
    })
}

fn run_case(path: &Path) -> (String, Status) {
    let metric = path.parent().unwrap().file_name().unwrap().to_str().unwrap().to_string();
    let case = path.file_stem().unwrap().to_str().unwrap().to_string();
    let name = format!("{metric}/{case}");
    let j = load(path);
    let exp = expected(&j);
    let h = history(&j);
    let bounded = |v: Result<Vec<f64>, soe_metrics::MetricError>, b: Option<Bounds>| match v {
        Ok(v) => check(&exp, vec![series_result(&h, BoundedSeries::new(v, b))]),
        Err(e) => Status::Fail(e.to_string()),
    };
    let status = match metric.as_str() {
        "ego_acceleration" => {
            bounded(extract_acceleration(&h.ego, &EGO, AccelCoordinate::Magnitude), None)
        }
        "ego_jerk" => bounded(
            extract_jerk(&h.ego, &EGO, AccelCoordinate::Magnitude),
            Some(Bounds::symmetric(7.0)),
        ),
        "ego_lat_acceleration" => bounded(
            extract_acceleration(&h.ego, &EGO, AccelCoordinate::Lat),
            Some(Bounds::symmetric(10.0)),
        ),
        "ego_lat_jerk" => bounded(extract_jerk(&h.ego, &EGO, AccelCoordinate::Lat), None),
        "ego_lon_acceleration" => bounded(
            extract_acceleration(&h.ego, &EGO, AccelCoordinate::Lon),
            Some(Bounds { lo: 0.0, hi: 10.0 }),
        ),
        "ego_lon_jerk" => {
            bounded(extract_jerk(&h.ego, &EGO, AccelCoordinate::Lon), Some(Bounds::symmetric(8.0)))
        }
        "ego_yaw_rate" => {
            bounded(extract_yaw_derivative(&h.ego, 1, 2), Some(Bounds::symmetric(5.0)))
        }
        "ego_yaw_acceleration" => {
            bounded(extract_yaw_derivative(&h.ego, 2, 3), Some(Bounds::symmetric(3.0)))
        }
        "ego_mean_speed" => check(
            &exp,
            vec![Ours {
                stats: vec![Statistic::new(StatType::Value, ego_mean_speed(&h.ego))],
                series: None,
            }],
        ),
        "ego_expert_l2_error" | "ego_expert_l2_error_with_yaw" => {
            let w = if metric == "ego_expert_l2_error" { 0.0 } else { 2.5 };
            let e = ego_expert_l2_error(
                &h.ego,
                &h.expert,
                &OpenLoopVehicles { planned: EGO, expert: EGO },
                w,
            );
            let s = series_statistics(&e);
            let stats = vec![s[0], s[2], s[3]];
            check(&exp, vec![Ours { stats, series: None }])
        }
        "ego_is_comfortable" => {
            // The devkit test never computes the sub-metrics, so every flag keeps its default
            // False; the data itself passes all six CLS bounds, which we check instead.
            match ego_is_comfortable(&h.ego, &EGO, &ComfortConfig::nuplan()) {
                Ok(r) if r.comfortable => Status::KnownArtefact(
                    "devkit test never runs the sub-metrics (expects False); our check passes its data on all six bounds"
                        .into(),
                ),
                Ok(r) => Status::Fail(format!("comfort fails on {:?}", r.failed)),
                Err(e) => Status::Fail(e.to_string()),
            }
        }
        "no_ego_at_fault_collision" => collision_case(&case, &h, &exp),
        "time_to_collision_within_bound" => ttc_case(&j, &h, &exp),
        m if m.starts_with("planner_") => open_loop_case(m, &h, &exp),
        "speed_limit_compliance" => {
            // The lane's limit (30 mph) is a map fact; with it injected the core must match.
            let limits = vec![Some(13.4112); h.ego.len()];
            let r = speed_limit_compliance(&h.ego, &limits, 2.23);
            let ours = Ours {
                stats: r.statistics(),
                series: Some(TimeSeries {
                    time_stamps: h.ego.iter().map(|e| e.timestamp_us).collect(),
                    values: r.overspeed.clone(),
                }),
            };
            match compare(&exp, &[ours]) {
                Ok(()) => Status::SkippedMap(
                    "needs the lane speed limit; matches with a 13.41 m/s (30 mph) limit injected; \
                     covered by maps::speed_limit_lane_and_connector"
                        .into(),
                ),
                Err(e) => Status::Fail(format!("with the limit injected: {e}")),
            }
        }
        m => match map_skip(m) {
            Some(r) => Status::SkippedMap(r.into()),
            None => Status::Fail(format!("no harness for metric {m}")),
        },
    };
    (name, status)
}

#[test]
fn devkit_metric_fixtures() {
    let dir = fixtures_dir();
    assert!(
        dir.is_dir(),
        "the nuPlan metric fixtures are missing: expected them at {} (committed \
         with the crate); this test must not be skipped",
        dir.display()
    );
    let cases = all_cases(&dir);
    assert_eq!(cases.len(), 45, "expected the 45 devkit fixture cases, found {}", cases.len());
    let results: Vec<(String, Status)> = cases.iter().map(|p| run_case(p)).collect();
    let (mut pass, mut skipped, mut artefact, mut fail) = (0, 0, 0, 0);
    println!("{:<70} status", "case");
    for (name, st) in &results {
        let (label, note) = match st {
            Status::Pass => {
                pass += 1;
                ("pass", String::new())
            }
            Status::SkippedMap(r) => {
                skipped += 1;
                ("skipped-map", r.clone())
            }
            Status::KnownArtefact(r) => {
                artefact += 1;
                ("known-artefact", r.clone())
            }
            Status::Fail(r) => {
                fail += 1;
                ("FAIL", r.clone())
            }
        };
        println!("{name:<70} {label:<15} {note}");
    }
    println!(
        "total {}: pass {pass}, skipped-map {skipped}, known-artefact {artefact}, fail {fail}",
        results.len()
    );
    let failures: Vec<String> = results
        .iter()
        .filter(|(_, s)| matches!(s, Status::Fail(_)))
        .map(|(n, s)| format!("{n}: {s:?}"))
        .collect();
    assert!(failures.is_empty(), "failing fixture cases:\n{}", failures.join("\n"));
    assert_eq!(pass, 27, "map-free cases passing");
}
