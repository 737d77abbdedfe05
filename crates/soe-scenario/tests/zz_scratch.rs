use glam::DVec2;
use soe_scenario::*;

fn p(x: f64, y: f64) -> DVec2 { DVec2::new(x, y) }
fn strip(x0: f64, x1: f64) -> (Vec<DVec2>, Vec<DVec2>, Vec<DVec2>) {
    (vec![p(x0, 0.0), p(x1, 0.0)], vec![p(x0, 1.75), p(x1, 1.75)], vec![p(x0, -1.75), p(x1, -1.75)])
}

#[test]
fn dump() {
    let (c1, l1, r1) = strip(0.0, 20.0);
    let (c2, l2, r2) = strip(20.0, 30.0);
    let (c3, l3, r3) = strip(30.0, 50.0);
    let map = Map {
        name: "tiny_crossing".into(),
        lanes: vec![
            Lane { id: 1, roadblock: 10, centerline: c1, left_boundary: l1, right_boundary: r1, speed_limit: Some(13.9), successors: vec![2], predecessors: vec![], left_neighbor: None, right_neighbor: None },
            Lane { id: 3, roadblock: 12, centerline: c3, left_boundary: l3, right_boundary: r3, speed_limit: Some(13.9), successors: vec![], predecessors: vec![2], left_neighbor: None, right_neighbor: None },
        ],
        lane_connectors: vec![LaneConnector { id: 2, roadblock: 11, centerline: c2, left_boundary: l2, right_boundary: r2, speed_limit: Some(11.1), successors: vec![3], predecessors: vec![1], turn_type: TurnType::Straight, has_traffic_light: true, signal_group: Some(0), stop_lines: vec![1], intersection: Some(1) }],
        roadblocks: vec![
            Roadblock { id: 10, is_connector: false, lanes: vec![1], successors: vec![11], predecessors: vec![] },
            Roadblock { id: 11, is_connector: true, lanes: vec![2], successors: vec![12], predecessors: vec![10] },
            Roadblock { id: 12, is_connector: false, lanes: vec![3], successors: vec![], predecessors: vec![11] },
        ],
        crosswalks: vec![Crosswalk { id: 1, polygon: vec![p(26.0, -3.0), p(28.0, -3.0), p(28.0, 3.0), p(26.0, 3.0)] }],
        stop_lines: vec![StopLine { id: 1, kind: StopLineType::TrafficLight, polygon: vec![p(19.5, -1.75), p(20.0, -1.75), p(20.0, 1.75), p(19.5, 1.75)] }],
        intersections: vec![Intersection { id: 1, kind: IntersectionType::TrafficLight, polygon: vec![p(20.0, -10.0), p(30.0, -10.0), p(30.0, 10.0), p(20.0, 10.0)] }],
        drivable_area: vec![vec![p(0.0, -1.75), p(50.0, -1.75), p(50.0, 1.75), p(0.0, 1.75)]],
    };
    let ts = vec![1_000_000, 1_100_000, 1_200_000];
    let ego = (0..3).map(|k| EgoState { timestamp_us: ts[k], pose: Pose::new(5.0 + 0.8 * k as f64, 0.0, 0.0), vx: 8.0, ..EgoState::default() }).collect();
    let car = AgentTrack { id: 7, agent_type: AgentType::Vehicle, length: 4.8, width: 2.0, height: 1.8,
        states: (0..3).map(|k| Some(AgentState { x: 15.0 + 0.8 * k as f64, y: 0.0, heading: 0.0, vx: 8.0, vy: 0.0 })).collect() };
    let ped = AgentTrack { id: 8, agent_type: AgentType::Pedestrian, length: 0.6, width: 0.6, height: 1.7,
        states: vec![None, Some(AgentState { x: 27.0, y: -4.0, heading: 1.5707963267948966, vx: 0.0, vy: 1.2 }), Some(AgentState { x: 27.0, y: -3.88, heading: 1.5707963267948966, vx: 0.0, vy: 1.2 })] };
    let s = Scenario {
        format_version: FORMAT_VERSION, id: "tiny_crossing_0001".into(), scenario_type: ScenarioType::StartingStraightTrafficLightIntersectionTraversal,
        map, timestamps_us: ts, t0_index: 1, ego, agents: vec![car, ped],
        traffic_lights: vec![TrafficLightSeries { lane_connector: 2, states: vec![LightStatus::Red, LightStatus::Red, LightStatus::Green] }],
        route: Route { roadblocks: vec![10, 11, 12], lanes: vec![1, 2, 3] },
        mission_goal: Some(Pose::new(45.0, 0.0, 0.0)),
    };
    assert!(validate_scenario(&s).is_empty(), "{:?}", validate_scenario(&s));
    let text = io::to_ron_string(&s).unwrap();
    std::fs::write(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/tiny.ron"), &text).unwrap();
    let mut b = s.clone();
    b.id = "tiny".into();
    b.map.crosswalks.clear(); b.map.stop_lines.clear(); b.map.intersections.clear(); b.map.drivable_area.clear();
    b.map.lane_connectors[0].stop_lines.clear(); b.map.lane_connectors[0].intersection = None;
    assert!(validate_scenario(&b).is_empty());
    std::fs::write("/tmp/base.ron", io::to_ron_string(&b).unwrap()).unwrap();
    let big = io::to_ron_string(&builder::straight_road_scenario()).unwrap();
    std::fs::write("/tmp/straight.ron", &big).unwrap();
}

#[test]
fn show() {
    let dir = std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/malformed"));
    let mut v: Vec<_> = std::fs::read_dir(dir).unwrap().map(|e| e.unwrap().path()).collect();
    v.sort();
    for p in v {
        match io::load_scenario(&p) {
            Ok(_) => println!("OK?? {}", p.display()),
            Err(e) => { println!("{e}"); if let FormatError::Invalid { errors, .. } = &e { for x in errors { println!("   {:?} {}", x.kind, x); } } if let FormatError::Parse{line,col,reason,..} = &e { println!("   parse {line}:{col} {reason:?}"); } }
        }
    }
    println!("{:?}", io::load_scenario(std::path::Path::new(concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/tiny_compact.ron"))).map(|s| s.id));
}
