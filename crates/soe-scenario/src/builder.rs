//! Small hand-made maps and scenarios for tests, benches, docs and examples.
//!
//! They are deliberately simple (straight or circular roads, one signalised crossing line) so
//! that a test's expected value can be worked out by hand; the synthetic world (soe-synth)
//! builds the rich ones.

use crate::geometry::{Point, Pose, cumulative_lengths, interpolate_polyline};
use crate::map::{
    Intersection, IntersectionType, Lane, LaneConnector, Map, Roadblock, StopLine, StopLineType,
    TurnType,
};
use crate::scenario::{
    AgentState, AgentTrack, AgentType, EgoState, FORMAT_VERSION, LOG_INTERVAL_US, LightStatus,
    Route, Scenario, ScenarioType, TrafficLightSeries,
};
use glam::DVec2;

/// History samples before t0 that fill nuPlan's 22-sample buffer (t0-2.1 s .. t0-0.1 s).
pub const HISTORY_STEPS: usize = 21;
/// Iterations in a nuPlan scenario (15 s at 10 Hz).
pub const SCENARIO_ITERATIONS: usize = 150;

fn offset_polyline(center: &[Point], offset: f64) -> Vec<Point> {
    let n = center.len();
    (0..n)
        .map(|i| {
            let d = if i + 1 < n { center[i + 1] - center[i] } else { center[i] - center[i - 1] };
            let nrm = d.normalize_or_zero().perp();
            center[i] + nrm * offset
        })
        .collect()
}

/// A reference line: straight along +x from the origin (`radius = None`) or a left-turning
/// circular arc of the given radius starting at the origin heading +x.
pub fn reference_line(length: f64, radius: Option<f64>, spacing: f64) -> Vec<Point> {
    let n = (length / spacing).ceil().max(1.0) as usize;
    (0..=n)
        .map(|k| {
            let s = length * k as f64 / n as f64;
            match radius {
                None => DVec2::new(s, 0.0),
                Some(r) => {
                    let a = s / r;
                    DVec2::new(r * a.sin(), r - r * a.cos())
                }
            }
        })
        .collect()
}

/// A one-roadblock road of `num_lanes` parallel lanes (ids 1.., lane 1 rightmost) along a
/// reference line, with neighbours, a speed limit and a drivable-area polygon.
pub fn road_map(
    name: &str,
    reference: &[Point],
    num_lanes: usize,
    lane_width: f64,
    speed_limit: Option<f64>,
) -> Map {
    let mut lanes = Vec::new();
    for k in 0..num_lanes {
        let off = k as f64 * lane_width;
        let id = k as u32 + 1;
        lanes.push(Lane {
            id,
            roadblock: 100,
            centerline: offset_polyline(reference, off),
            left_boundary: offset_polyline(reference, off + lane_width / 2.0),
            right_boundary: offset_polyline(reference, off - lane_width / 2.0),
            speed_limit,
            successors: vec![],
            predecessors: vec![],
            left_neighbor: (k + 1 < num_lanes).then_some(id + 1),
            right_neighbor: (k > 0).then_some(id - 1),
        });
    }
    let left = offset_polyline(reference, (num_lanes as f64 - 0.5) * lane_width);
    let mut area = offset_polyline(reference, -lane_width / 2.0);
    area.extend(left.iter().rev());
    Map {
        name: name.to_string(),
        roadblocks: vec![Roadblock {
            id: 100,
            is_connector: false,
            lanes: (1..=num_lanes as u32).collect(),
            successors: vec![],
            predecessors: vec![],
        }],
        lanes,
        drivable_area: vec![area],
        ..Map::default()
    }
}

/// A straight single-lane road of `length` metres with a signalised crossing: lane 1 up to
/// `stop_x`, connector 2 from `stop_x` to `stop_x + 20`, lane 3 beyond; a stop line at `stop_x`
/// and an intersection polygon over the connector.
pub fn signalised_road(length: f64, stop_x: f64, speed_limit: Option<f64>) -> Map {
    let w = 3.5;
    let seg = |x0: f64, x1: f64| {
        reference_line(x1 - x0, None, 2.0)
            .into_iter()
            .map(|p| p + DVec2::new(x0, 0.0))
            .collect::<Vec<_>>()
    };
    let bounds = |c: &[Point]| (offset_polyline(c, w / 2.0), offset_polyline(c, -w / 2.0));
    let (c1, c2, c3) = (seg(0.0, stop_x), seg(stop_x, stop_x + 20.0), seg(stop_x + 20.0, length));
    let (l1, r1) = bounds(&c1);
    let (l2, r2) = bounds(&c2);
    let (l3, r3) = bounds(&c3);
    let rect = |x0: f64, x1: f64, y0: f64, y1: f64| {
        vec![DVec2::new(x0, y0), DVec2::new(x1, y0), DVec2::new(x1, y1), DVec2::new(x0, y1)]
    };
    Map {
        name: "signalised_road".into(),
        lanes: vec![
            Lane {
                id: 1,
                roadblock: 100,
                centerline: c1,
                left_boundary: l1,
                right_boundary: r1,
                speed_limit,
                successors: vec![2],
                predecessors: vec![],
                left_neighbor: None,
                right_neighbor: None,
            },
            Lane {
                id: 3,
                roadblock: 102,
                centerline: c3,
                left_boundary: l3,
                right_boundary: r3,
                speed_limit,
                successors: vec![],
                predecessors: vec![2],
                left_neighbor: None,
                right_neighbor: None,
            },
        ],
        lane_connectors: vec![LaneConnector {
            id: 2,
            roadblock: 101,
            centerline: c2,
            left_boundary: l2,
            right_boundary: r2,
            speed_limit,
            successors: vec![3],
            predecessors: vec![1],
            turn_type: TurnType::Straight,
            has_traffic_light: true,
            signal_group: Some(0),
            stop_lines: vec![1],
            intersection: Some(1),
        }],
        roadblocks: vec![
            Roadblock {
                id: 100,
                is_connector: false,
                lanes: vec![1],
                successors: vec![101],
                predecessors: vec![],
            },
            Roadblock {
                id: 101,
                is_connector: true,
                lanes: vec![2],
                successors: vec![102],
                predecessors: vec![100],
            },
            Roadblock {
                id: 102,
                is_connector: false,
                lanes: vec![3],
                successors: vec![],
                predecessors: vec![101],
            },
        ],
        stop_lines: vec![StopLine {
            id: 1,
            kind: StopLineType::TrafficLight,
            polygon: rect(stop_x - 0.5, stop_x, -w / 2.0, w / 2.0),
        }],
        intersections: vec![Intersection {
            id: 1,
            kind: IntersectionType::TrafficLight,
            polygon: rect(stop_x, stop_x + 20.0, -10.0, 10.0),
        }],
        crosswalks: vec![],
        drivable_area: vec![rect(0.0, length, -w / 2.0, w / 2.0)],
    }
}

/// Log time stamps for `HISTORY_STEPS` history samples and `iterations` iterations.
pub fn timestamps(iterations: usize) -> Vec<i64> {
    (0..HISTORY_STEPS + iterations).map(|k| k as i64 * LOG_INTERVAL_US).collect()
}

/// A track moving along `path` from arc length `s0` at constant `speed`, one state per time
/// stamp of `timestamps(iterations)` (the first state at log index 0).
pub fn states_along(path: &[Point], s0: f64, speed: f64, iterations: usize) -> Vec<Pose> {
    let cum = cumulative_lengths(path);
    (0..HISTORY_STEPS + iterations)
        .map(|k| interpolate_polyline(path, &cum, s0 + speed * k as f64 * 0.1))
        .collect()
}

/// An expert ego driving `path` at constant `speed` (rear axle on the path), starting at arc
/// length `s0` at log index 0.
pub fn ego_along(path: &[Point], s0: f64, speed: f64, iterations: usize) -> Vec<EgoState> {
    let ts = timestamps(iterations);
    states_along(path, s0, speed, iterations)
        .into_iter()
        .zip(ts)
        .map(|(pose, t)| EgoState { timestamp_us: t, pose, vx: speed, ..EgoState::default() })
        .collect()
}

/// A vehicle track (box centre on `path`) at constant speed.
pub fn vehicle_along(
    id: u32,
    path: &[Point],
    s0: f64,
    speed: f64,
    iterations: usize,
    length: f64,
    width: f64,
) -> AgentTrack {
    let states = states_along(path, s0, speed, iterations)
        .into_iter()
        .map(|p| {
            Some(AgentState {
                x: p.x,
                y: p.y,
                heading: p.heading,
                vx: speed * p.heading.cos(),
                vy: speed * p.heading.sin(),
            })
        })
        .collect();
    AgentTrack { id, agent_type: AgentType::Vehicle, length, width, height: 1.8, states }
}

/// A scenario on `map` whose expert drives lane `lane_id`'s centreline at `speed` from arc
/// length `s0`, with the given agents, all lights `light` and the route through every roadblock.
pub fn scenario_on(
    id: &str,
    map: Map,
    lane_path: &[Point],
    s0: f64,
    speed: f64,
    agents: Vec<AgentTrack>,
    light: LightStatus,
) -> Scenario {
    let iterations = SCENARIO_ITERATIONS;
    let ego = ego_along(lane_path, s0, speed, iterations);
    let n = ego.len();
    let traffic_lights = map
        .lane_connectors
        .iter()
        .filter(|c| c.has_traffic_light)
        .map(|c| TrafficLightSeries { lane_connector: c.id, states: vec![light; n] })
        .collect();
    let goal = ego.last().map(|e| e.pose);
    Scenario {
        format_version: FORMAT_VERSION,
        id: id.to_string(),
        scenario_type: ScenarioType::FollowingLaneWithLead,
        route: Route { roadblocks: map.roadblocks.iter().map(|r| r.id).collect(), lanes: vec![] },
        map,
        timestamps_us: timestamps(iterations),
        t0_index: HISTORY_STEPS,
        ego,
        agents,
        traffic_lights,
        mission_goal: goal,
    }
}

/// The canonical small scenario: a straight 2-lane, 400 m road (limit 15 m/s), the expert in
/// lane 1 at 8 m/s, a lead vehicle 30 m ahead at the same speed, a faster vehicle in lane 2.
pub fn straight_road_scenario() -> Scenario {
    let reference = reference_line(400.0, None, 2.0);
    let map = road_map("straight_2_lane", &reference, 2, 3.5, Some(15.0));
    let lane1 = map.lanes[0].centerline.clone();
    let lane2 = map.lanes[1].centerline.clone();
    let agents = vec![
        vehicle_along(1, &lane1, 40.0, 8.0, SCENARIO_ITERATIONS, 4.8, 2.0),
        vehicle_along(2, &lane2, 5.0, 11.0, SCENARIO_ITERATIONS, 4.8, 2.0),
    ];
    let mut s = scenario_on("straight_road", map, &lane1, 10.0, 8.0, agents, LightStatus::Unknown);
    s.route.lanes = vec![1];
    s
}

/// A scenario on a left-curving single-lane road of radius `radius`, the expert at `speed`
/// behind a lead at the same speed `gap` metres ahead.
pub fn curved_road_scenario(radius: f64, speed: f64, gap: f64) -> Scenario {
    let reference = reference_line(400.0, Some(radius), 2.0);
    lane_with_lead(&format!("curved_r{radius:.0}"), "curved_1_lane", &reference, speed, gap)
}

/// A 3.5 m single-lane road along `reference`, the expert from 10 m at `speed` behind a lead
/// `gap` metres ahead at the same speed: a high-lateral-acceleration case when it curves.
fn lane_with_lead(id: &str, map_name: &str, reference: &[Point], speed: f64, gap: f64) -> Scenario {
    let map = road_map(map_name, reference, 1, 3.5, Some(15.0));
    let lane = map.lanes[0].centerline.clone();
    let agents = vec![vehicle_along(1, &lane, 10.0 + gap, speed, SCENARIO_ITERATIONS, 4.8, 2.0)];
    let mut s = scenario_on(id, map, &lane, 10.0, speed, agents, LightStatus::Unknown);
    s.scenario_type = ScenarioType::HighLateralAcceleration;
    s
}

/// A single-lane road that runs straight for `lead_in` metres from the ego's position at t0
/// and then bends left with radius `radius`; the expert at `speed` behind a lead `gap` metres
/// ahead. Unlike [`curved_road_scenario`] the ego starts on the straight, so the simulation's
/// zero initial steering (nuPlan's) costs nothing and the bend is met in closed loop.
pub fn bend_scenario(lead_in: f64, radius: f64, speed: f64, gap: f64) -> Scenario {
    let start = 10.0 + speed * HISTORY_STEPS as f64 * 0.1 + lead_in;
    let n = 200;
    let reference: Vec<Point> = (0..=n)
        .map(|k| {
            let s = 400.0 * k as f64 / n as f64;
            if s <= start {
                DVec2::new(s, 0.0)
            } else {
                let a = (s - start) / radius;
                DVec2::new(start + radius * a.sin(), radius - radius * a.cos())
            }
        })
        .collect();
    lane_with_lead(&format!("bend_r{radius:.0}"), "bend_1_lane", &reference, speed, gap)
}

/// A signalised road whose light is red for `red_s` seconds after t0 and green afterwards;
/// the expert approaches, stops at the line and drives on.
pub fn red_light_scenario(red_s: f64) -> Scenario {
    let stop_x = 60.0;
    let map = signalised_road(400.0, stop_x, Some(12.0));
    let path: Vec<Point> = reference_line(400.0, None, 2.0);
    let n = HISTORY_STEPS + SCENARIO_ITERATIONS;
    // Expert: constant deceleration to stop 1 m before the line (front bumper), wait, go.
    let front = 4.049;
    let (v0, x0) = (8.0, 10.0);
    let stop_at = stop_x - 1.0 - front;
    let decel = v0 * v0 / (2.0 * (stop_at - x0 - v0 * HISTORY_STEPS as f64 * 0.1).max(1.0));
    let mut ego = Vec::with_capacity(n);
    let (mut x, mut v) = (x0, v0);
    let green_at = HISTORY_STEPS + (red_s * 10.0).round() as usize;
    for k in 0..n {
        let a = if k < HISTORY_STEPS {
            0.0
        } else if k < green_at {
            if v > 0.0 { -decel } else { 0.0 }
        } else {
            1.0_f64.min(12.0 - v)
        };
        let _ = &path;
        ego.push(EgoState {
            timestamp_us: k as i64 * LOG_INTERVAL_US,
            pose: Pose::new(x, 0.0, 0.0),
            vx: v,
            ax: a,
            ..EgoState::default()
        });
        x += v * 0.1;
        v = (v + a * 0.1).max(0.0);
        if k >= HISTORY_STEPS && k < green_at && v == 0.0 {
            x = x.min(stop_at);
        }
    }
    let states =
        (0..n).map(|k| if k < green_at { LightStatus::Red } else { LightStatus::Green }).collect();
    Scenario {
        format_version: FORMAT_VERSION,
        id: format!("red_light_{red_s:.0}s"),
        scenario_type: ScenarioType::StartingStraightTrafficLightIntersectionTraversal,
        route: Route { roadblocks: vec![100, 101, 102], lanes: vec![1, 2, 3] },
        map,
        timestamps_us: timestamps(SCENARIO_ITERATIONS),
        t0_index: HISTORY_STEPS,
        mission_goal: ego.last().map(|e| e.pose),
        ego,
        agents: vec![],
        traffic_lights: vec![TrafficLightSeries { lane_connector: 2, states }],
    }
}

/// A two-lane road with a stopped vehicle in the ego lane; the expert changes to lane 2.
pub fn stopped_vehicle_scenario() -> Scenario {
    let reference = reference_line(400.0, None, 2.0);
    let map = road_map("straight_2_lane", &reference, 2, 3.5, Some(15.0));
    let lane1 = map.lanes[0].centerline.clone();
    let lane2 = map.lanes[1].centerline.clone();
    let agents = vec![
        vehicle_along(1, &lane1, 70.0, 0.0, SCENARIO_ITERATIONS, 4.8, 2.0),
        vehicle_along(2, &lane2, 150.0, 9.0, SCENARIO_ITERATIONS, 4.8, 2.0),
    ];
    // Expert path: lane 1, a smooth 3.5 m shift to lane 2 between x = 30 and 60, then lane 2.
    let path: Vec<Point> = (0..=200)
        .map(|k| {
            let x = k as f64 * 2.0;
            let u = ((x - 30.0) / 30.0).clamp(0.0, 1.0);
            DVec2::new(x, 3.5 * (3.0 * u * u - 2.0 * u * u * u))
        })
        .collect();
    let mut s = scenario_on("stopped_vehicle", map, &path, 5.0, 9.0, agents, LightStatus::Unknown);
    s.scenario_type = ScenarioType::ChangingLane;
    s
}

/// The small embedded scenario set the `default` pipeline profile runs until the synthetic
/// world exists: following, curve, red light, lane change around a stopped car.
pub fn example_set() -> Vec<Scenario> {
    vec![
        straight_road_scenario(),
        curved_road_scenario(80.0, 9.0, 25.0),
        red_light_scenario(6.0),
        stopped_vehicle_scenario(),
    ]
}

/// A busy three-lane road (600 m, limit 15 m/s) with `n_agents` vehicles spread over the lanes
/// at 6-12 m/s and the expert in the middle lane at 10 m/s: the benchmark scene.
pub fn busy_road_scenario(n_agents: usize) -> Scenario {
    let reference = reference_line(900.0, None, 2.0);
    let map = road_map("straight_3_lane", &reference, 3, 3.5, Some(15.0));
    let lanes: Vec<Vec<Point>> = map.lanes.iter().map(|l| l.centerline.clone()).collect();
    let agents = (0..n_agents)
        .map(|i| {
            let lane = i % 3;
            let s0 = 20.0 + 14.0 * (i / 3) as f64 + 4.0 * lane as f64;
            // The expert's lane moves at its 10 m/s so that its log has no collision; the
            // other lanes mix 6-12 m/s.
            let speed = if lane == 1 { 10.0 } else { 6.0 + (i % 7) as f64 };
            let s0 = if lane == 1 && (s0 - 10.0).abs() < 12.0 { s0 + 16.0 } else { s0 };
            vehicle_along(i as u32 + 1, &lanes[lane], s0, speed, SCENARIO_ITERATIONS, 4.6, 1.9)
        })
        .collect();
    let mut s =
        scenario_on("busy_road", map, &lanes[1].clone(), 0.0, 10.0, agents, LightStatus::Unknown);
    s.scenario_type = ScenarioType::NearMultipleVehicles;
    s
}
