use super::*;
use soe_scenario::builder::{self, SCENARIO_ITERATIONS};
use soe_scenario::{AgentState, AgentTrack, LightStatus};

fn run(scenario: &Scenario, steps: usize) -> (IdmAgents, MapIndex) {
    let map = MapIndex::new(&scenario.map);
    let vehicle = VehicleParameters::pacifica();
    let mut idm = IdmAgents::build(scenario, &map, &vehicle, IdmParameters::nuplan());
    for i in 0..steps {
        let ego = scenario.ego[scenario.log_index(i)];
        idm.step(scenario, &map, i, &ego);
    }
    (idm, map)
}

fn straight(length: f64, agents: Vec<AgentTrack>, ego_s: f64, ego_speed: f64) -> Scenario {
    let reference = builder::reference_line(length, None, 2.0);
    let map = builder::road_map("test", &reference, 1, 3.5, Some(15.0));
    let lane = map.lanes[0].centerline.clone();
    builder::scenario_on("t", map, &lane, ego_s, ego_speed, agents, LightStatus::Unknown)
}

fn gap_to_box(a: &IdmAgent, other: &ConvexShape) -> f64 {
    a.box_shape().map(|b| b.distance(other)).unwrap_or(f64::NAN)
}

#[test]
fn follower_stops_at_min_gap_behind_stopped_ego() {
    // Ego parked at x = 100 (rear axle); the follower is at x = 76.8 at t0 (60 + 8 m/s x 2.1 s
    // of history), 20 m behind the ego's rear bumper, at 8 m/s.
    let lane = builder::reference_line(400.0, None, 2.0);
    let follower = builder::vehicle_along(7, &lane, 60.0, 8.0, SCENARIO_ITERATIONS, 4.8, 2.0);
    let s = straight(400.0, vec![follower], 100.0, 0.0);
    let (idm, _) = run(&s, 148);
    assert_eq!(idm.agents.len(), 1);
    let a = &idm.agents[0];
    assert!(a.velocity < 0.1, "follower still moving at {} m/s", a.velocity);
    let ego_box =
        ConvexShape::hull(&VehicleParameters::pacifica().footprint(s.ego[s.t0_index].pose))
            .unwrap();
    let gap = gap_to_box(a, &ego_box);
    assert!(
        (gap - 1.0).abs() <= 0.1,
        "stopped {gap} m behind the ego, expected the 1.0 m minimum gap"
    );
}

#[test]
fn follower_stops_at_min_gap_behind_static_object() {
    let lane = builder::reference_line(400.0, None, 2.0);
    let follower = builder::vehicle_along(7, &lane, 50.0, 6.0, SCENARIO_ITERATIONS, 4.8, 2.0);
    let n = builder::HISTORY_STEPS + SCENARIO_ITERATIONS;
    let barrier = AgentTrack {
        id: 9,
        agent_type: AgentType::Barrier,
        length: 1.0,
        width: 3.0,
        height: 1.0,
        states: vec![Some(AgentState { x: 81.5, y: 0.0, heading: 0.0, vx: 0.0, vy: 0.0 }); n],
    };
    // Ego parked behind the follower (x = 62.6 at t0, 16 m from the barrier), within range.
    let s = straight(400.0, vec![follower, barrier], 30.0, 0.0);
    let (idm, _) = run(&s, 148);
    let a = &idm.agents[0];
    assert!(a.velocity < 0.1, "still moving at {}", a.velocity);
    let b = ConvexShape::oriented_box(Pose::new(81.5, 0.0, 0.0), 1.0, 3.0).unwrap();
    let gap = gap_to_box(a, &b);
    assert!((gap - 1.0).abs() <= 0.1, "stopped {gap} m behind the barrier");
}

#[test]
fn free_road_speed_approaches_the_speed_limit() {
    let lane = builder::reference_line(1500.0, None, 2.0);
    let agent = builder::vehicle_along(3, &lane, 30.0, 5.0, SCENARIO_ITERATIONS, 4.8, 2.0);
    let s = straight(1500.0, vec![agent], 0.0, 0.0);
    let map = MapIndex::new(&s.map);
    let mut idm =
        IdmAgents::build(&s, &map, &VehicleParameters::pacifica(), IdmParameters::nuplan());
    let mut prev = 5.0;
    for i in 0..148 {
        // Keep the ego near the agent so the 100 m range filter does not remove it.
        let mut ego = s.ego[s.log_index(i)];
        ego.pose.x = idm.agents[0].pose().x - 60.0;
        idm.step(&s, &map, i, &ego);
        let v = idm.agents[0].velocity;
        assert!(v >= prev - 1e-12 && v <= 15.0, "speed {v} after {prev}");
        prev = v;
    }
    assert!(prev > 14.0, "free-road speed only reached {prev} m/s of 15");
}

#[test]
fn off_lane_overlapping_and_bicycle_tracks_are_dropped() {
    let lane = builder::reference_line(400.0, None, 2.0);
    let n = builder::HISTORY_STEPS + SCENARIO_ITERATIONS;
    let at = |id: u32, agent_type: AgentType, x: f64, y: f64| AgentTrack {
        id,
        agent_type,
        length: 4.5,
        width: 1.9,
        height: 1.5,
        states: vec![Some(AgentState { x, y, heading: 0.0, vx: 5.0, vy: 0.0 }); n],
    };
    // At t0 (2.1 s of history at 5 m/s) track 1 is at x = 70.5 and the ego's rear axle at 20.5.
    let agents = vec![
        builder::vehicle_along(1, &lane, 60.0, 5.0, SCENARIO_ITERATIONS, 4.5, 1.9), // kept
        at(2, AgentType::Vehicle, 72.0, 0.3),                                       // overlaps 1
        at(3, AgentType::Vehicle, 120.0, 15.0),                                     // off the road
        at(4, AgentType::Vehicle, 23.0, 0.0), // overlaps the ego
        at(5, AgentType::Bicycle, 150.0, 0.0), // bicycle
        at(6, AgentType::Vehicle, 200.0, 0.5), // kept, snapped
    ];
    let s = straight(400.0, agents, 10.0, 5.0);
    let map = MapIndex::new(&s.map);
    let idm = IdmAgents::build(&s, &map, &VehicleParameters::pacifica(), IdmParameters::nuplan());
    let ids: Vec<u32> = idm.agents.iter().map(|a| a.track_id).collect();
    assert_eq!(ids, vec![1, 6]);
    // Snapped onto the centreline.
    assert!(idm.agents[1].pose().y.abs() < 1e-9);
    // The bicycle is neither an IDM agent nor an open-loop object.
    assert!(idm.observe(&s).iter().all(|o| o.track_id != 5));
}

#[test]
fn red_light_stops_agents_and_green_releases_them() {
    let stop_x = 80.0;
    let map = builder::signalised_road(400.0, stop_x, Some(12.0));
    let lane = map.lanes[0].centerline.clone();
    let agent = builder::vehicle_along(1, &lane, 30.0, 8.0, SCENARIO_ITERATIONS, 4.5, 1.9);
    let mut s = builder::scenario_on("red", map, &lane, 0.0, 0.0, vec![agent], LightStatus::Red);
    // Red for 9 s after t0, then green.
    let green = s.t0_index + 90;
    for k in green..s.timestamps_us.len() {
        s.traffic_lights[0].states[k] = LightStatus::Green;
    }
    let map = MapIndex::new(&s.map);
    let mut idm =
        IdmAgents::build(&s, &map, &VehicleParameters::pacifica(), IdmParameters::nuplan());
    for i in 0..89 {
        let ego = s.ego[s.log_index(i)];
        idm.step(&s, &map, i, &ego);
    }
    let a = &idm.agents[0];
    let front = a.pose().x + a.length / 2.0;
    assert!(
        a.velocity < 0.1 && front < stop_x - 0.5 + 1e-6 && front > stop_x - 3.0,
        "front at {front}, v {}",
        a.velocity
    );
    for i in 89..148 {
        let ego = s.ego[s.log_index(i)];
        idm.step(&s, &map, i, &ego);
    }
    assert!(idm.agents[0].pose().x > stop_x + 2.0, "agent did not drive on at green");
}
