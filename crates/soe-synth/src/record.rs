//! Turns a world run into a scenario: the 171-sample window around t0 (21 history samples,
//! 150 iterations), the ego log, the agents within sensor range, the light series, the route
//! and the mission goal; and the quality gate every expert log must pass.
//!
//! Numbers are rounded (map to 0.1 mm, the ego to 0.1 mm, agents to 1 cm and 1 mrad) so that files stay
//! small and print the same everywhere; rounding is far below any metric's resolution.

use crate::world::{EGO, Frame, World};
use soe_scenario::builder::{HISTORY_STEPS, SCENARIO_ITERATIONS};
use soe_scenario::geometry::{Point, Pose};
use soe_scenario::{
    AgentState, AgentTrack, FORMAT_VERSION, LightStatus, Map, MapIndex, Route, Scenario,
    ScenarioType, SegIdx, TrafficLightSeries,
};
use std::collections::BTreeMap;

/// Agents farther than this from [`SENSOR_AHEAD`] m ahead of the ego centre are not
/// recorded (sensor range: 60 m ahead, 40 m behind), m. Wider than every planner's and
/// feature builder's view (the raster spans 72 m, the vector features keep 32 agents), and
/// the agent tracks are most of a file.
pub const SENSOR_RANGE: f64 = 50.0;
/// How far ahead of the ego centre the sensor range is centred, m.
pub const SENSOR_AHEAD: f64 = 10.0;

/// The centre of the recorded sensor range for an ego rear-axle pose.
pub fn sensor_centre(ego: Pose) -> Point {
    let cp = EGO.center_pose(ego);
    cp.point() + cp.direction() * SENSOR_AHEAD
}

fn r(x: f64, q: f64) -> f64 {
    let y = (x * q).round() / q;
    if y == 0.0 { 0.0 } else { y }
}

fn round_pts(pts: &mut [Point]) {
    for p in pts {
        *p = Point::new(r(p.x, 1e4), r(p.y, 1e4));
    }
}

/// Rounds every map coordinate to 0.1 mm.
pub fn round_map(map: &mut Map) {
    for l in map.lanes_and_connectors_mut() {
        round_pts(l.centerline);
        round_pts(l.left_boundary);
        round_pts(l.right_boundary);
        *l.speed_limit = l.speed_limit.map(|v| r(v, 1e3));
    }
    for c in &mut map.crosswalks {
        round_pts(&mut c.polygon);
    }
    for c in &mut map.stop_lines {
        round_pts(&mut c.polygon);
    }
    for c in &mut map.intersections {
        round_pts(&mut c.polygon);
    }
    for p in &mut map.drivable_area {
        round_pts(p);
    }
}

/// Builds the scenario from the frames of a run, with t0 at world step `t0`.
pub fn to_scenario(
    world: &World,
    t0: usize,
    id: &str,
    scenario_type: ScenarioType,
    route: &[SegIdx],
) -> Result<Scenario, String> {
    let first = t0.checked_sub(HISTORY_STEPS).ok_or("t0 leaves no room for history")?;
    let last = t0 + SCENARIO_ITERATIONS - 1;
    let frames: Vec<&Frame> =
        world.frames.iter().filter(|f| f.step >= first && f.step <= last).collect();
    if frames.len() != last - first + 1 {
        return Err(format!("run has {} of {} frames", frames.len(), last - first + 1));
    }
    let n = frames.len();
    let timestamps_us: Vec<i64> = frames.iter().map(|f| f.step as i64 * 100_000).collect();
    let ego: Vec<_> = frames
        .iter()
        .map(|f| {
            let mut e = f.ego;
            e.pose = Pose::new(r(e.pose.x, 1e4), r(e.pose.y, 1e4), r(e.pose.heading, 1e5));
            e.vx = r(e.vx, 1e4);
            e.vy = 0.0;
            e.ax = r(e.ax, 1e3);
            e.ay = r(e.ay, 1e3);
            e.steering_angle = r(e.steering_angle, 1e5);
            e.steering_rate = r(e.steering_rate, 1e4);
            e.angular_velocity = r(e.angular_velocity, 1e5);
            e.angular_acceleration = r(e.angular_acceleration, 1e3);
            e
        })
        .collect();
    let mut tracks: BTreeMap<u32, AgentTrack> = BTreeMap::new();
    for (k, f) in frames.iter().enumerate() {
        let c = sensor_centre(f.ego.pose);
        for b in &f.bodies {
            if b.pose.point().distance(c) > SENSOR_RANGE {
                continue;
            }
            let t = tracks.entry(b.id).or_insert_with(|| AgentTrack {
                id: b.id,
                agent_type: b.agent_type,
                length: r(b.length, 1e3),
                width: r(b.width, 1e3),
                height: r(b.height, 1e3),
                states: vec![None; n],
            });
            t.states[k] = Some(AgentState {
                x: r(b.pose.x, 1e2),
                y: r(b.pose.y, 1e2),
                heading: r(soe_scenario::wrap_angle(b.pose.heading), 1e3),
                vx: r(b.vel.x, 1e2),
                vy: r(b.vel.y, 1e2),
            });
        }
    }
    let mut series: Vec<TrafficLightSeries> = Vec::new();
    if let Some(f0) = frames.first() {
        for (j, (lc, _)) in f0.lights.iter().enumerate() {
            let states: Vec<LightStatus> = frames
                .iter()
                .map(|f| f.lights.get(j).map_or(LightStatus::Unknown, |x| x.1))
                .collect();
            series.push(TrafficLightSeries { lane_connector: *lc, states });
        }
    }
    let mut map = world.net.smap.map.clone();
    round_map(&mut map);
    let idx = &world.net.index;
    let mut roadblocks = Vec::new();
    for &sg in route {
        let rb = idx.segments[sg].roadblock;
        if roadblocks.last() != Some(&rb) {
            roadblocks.push(rb);
        }
    }
    let lanes = route.iter().map(|&sg| idx.segments[sg].id).collect();
    let goal = route.last().map(|&sg| {
        let seg = &idx.segments[sg];
        let p = seg.pose_at(seg.length() - 5.0);
        Pose::new(r(p.x, 1e4), r(p.y, 1e4), r(p.heading, 1e6))
    });
    Ok(Scenario {
        format_version: FORMAT_VERSION,
        id: id.to_string(),
        scenario_type,
        map,
        timestamps_us,
        t0_index: HISTORY_STEPS,
        ego,
        agents: tracks.into_values().collect(),
        traffic_lights: series,
        route: Route { roadblocks, lanes },
        mission_goal: goal,
    })
}

/// Largest distance a replay of the log may stray from it, m.
pub const MAX_REPLAY_DEVIATION: f64 = 1.2;

/// The log-replay gate: the scenario simulated with soe-sim's log-replay planner, non-reactive
/// agents and nuPlan's controller (which starts from the log state with zero steering and
/// tracks the log with its lightly damped LQR) must stay within
/// [`MAX_REPLAY_DEVIATION`] of the log, on the drivable area (0.3 m tolerance) and clear of
/// every agent. This is what makes the expert's log replay score near the top.
pub fn check_replay(s: &Scenario, map: &MapIndex) -> Result<(), String> {
    use soe_scenario::shapes::ConvexShape;
    let cfg = soe_sim::SimConfig::nuplan(soe_scenario::AgentMode::NonReactive);
    let ep = soe_sim::Episode { scenario: s, map };
    let log = soe_sim::simulate_batch(&[ep], &mut soe_planners::LogReplayPlanner, &cfg).remove(0);
    if let Some(f) = &log.failure {
        return Err(format!("replay failed: {}", f.reason));
    }
    for st in &log.steps {
        let k = s.log_index(st.iteration);
        let dev = st.ego.pose.point().distance(s.ego[k].pose.point());
        if dev > MAX_REPLAY_DEVIATION {
            return Err(format!("replay strays {dev:.2} m at iteration {}", st.iteration));
        }
        let corners = EGO.footprint(st.ego.pose);
        for c in corners {
            let near =
                |l: soe_scenario::Layer| map.distance_to_layer(l, c, 0.3).is_some_and(|d| d < 0.3);
            if !(map.is_drivable(c)
                || near(soe_scenario::Layer::Lane)
                || near(soe_scenario::Layer::LaneConnector)
                || near(soe_scenario::Layer::DrivableArea))
            {
                return Err(format!("replay off the drivable area at iteration {}", st.iteration));
            }
        }
        let Some(fp) = ConvexShape::hull(&corners) else { continue };
        for a in &st.agents {
            if ConvexShape::oriented_box(a.pose, a.length, a.width)
                .is_some_and(|b| b.intersects(&fp))
            {
                return Err(format!(
                    "replay touches agent {} at iteration {}",
                    a.track_id, st.iteration
                ));
            }
        }
    }
    Ok(())
}

/// The expert's quality gate on the recorded log: comfort (nuPlan's bounds with a margin),
/// no reversing, speed limits, red lights. Collisions and the drivable area are checked at
/// every world step already.
pub fn check_expert(s: &Scenario, map: &MapIndex) -> Result<(), String> {
    let e = &s.ego;
    for (k, x) in e.iter().enumerate() {
        if !(x.ax > -3.9 && x.ax < 2.3) {
            return Err(format!("longitudinal acceleration {:.2} at {k}", x.ax));
        }
        if x.ay.abs() > 4.4 || x.angular_velocity.abs() > 0.85 {
            return Err(format!(
                "lateral acceleration {:.2} / yaw rate {:.2} at {k}",
                x.ay, x.angular_velocity
            ));
        }
        if x.vx < -0.05 {
            return Err(format!("reversing at {:.2} m/s at {k}", x.vx));
        }
    }
    for k in 5..e.len() {
        if ((e[k].ax - e[k - 5].ax) / 0.5).abs() > 3.9 {
            return Err(format!("jerk over 0.5 s at {k}"));
        }
    }
    let lights: BTreeMap<u32, &Vec<LightStatus>> =
        s.traffic_lights.iter().map(|t| (t.lane_connector, &t.states)).collect();
    let mut prev: Vec<usize> = Vec::new();
    for (k, x) in e.iter().enumerate() {
        let c = EGO.center_pose(x.pose).point();
        let front = x.pose.forward(EGO.front_length).point();
        // Connectors the front has just entered through their stop line: near their start
        // and heading along them (crossing the box passes through other connectors too).
        let here: Vec<usize> = map
            .containing(soe_scenario::Layer::LaneConnector, front)
            .into_iter()
            .filter(|&i| {
                let seg = &map.segments[i];
                let pr = seg.project(front);
                let h = seg.pose_at(pr.s).heading;
                pr.s < 3.0 && soe_scenario::angle_diff(h, x.pose.heading).abs() < 0.6
            })
            .collect();
        for &i in &here {
            let seg = &map.segments[i];
            let red = lights.get(&seg.id).is_some_and(|st| st[k] == LightStatus::Red);
            if red && k > 0 && !prev.contains(&i) {
                return Err(format!("entered connector {} on red at {k}", seg.id));
            }
        }
        prev = here;
        let mut cands = map.containing(soe_scenario::Layer::Lane, c);
        if cands.is_empty() {
            cands = map.containing(soe_scenario::Layer::LaneConnector, c);
        }
        if let Some(limit) =
            cands.iter().filter_map(|&i| map.segments[i].speed_limit).reduce(f64::max)
        {
            if x.vx > limit + 0.05 {
                return Err(format!("{:.2} m/s over the {limit:.2} m/s limit at {k}", x.vx));
            }
        }
    }
    Ok(())
}
