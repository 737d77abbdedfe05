//! A synthetic soe scenario written as a nuPlan log DB + GeoPackage map (our own writer,
//! `soe_import::nuplan::write`) and imported back gives the same scenario within the stated
//! tolerances, and log replay on it scores 1 in both modes; a broken route is repaired and
//! reported.
#![cfg(feature = "nuplan")]
#![allow(clippy::unwrap_used, clippy::expect_used)]
mod common;

use soe_import::nuplan::write::{WriteOptions, write_nuplan};
use soe_import::nuplan::{DbFilter, MapCache, NuplanLog, NuplanOptions};
use soe_scenario::builder::{self, SCENARIO_ITERATIONS};
use soe_scenario::geometry::Point;
use soe_scenario::{AgentMode, AgentState, AgentTrack, AgentType, Scenario};
use std::path::{Path, PathBuf};

/// Position tolerance after lon/lat and back, m (the projection round trip is < 1e-6 m).
const POS_TOL: f64 = 1e-6;
/// Headings, velocities, accelerations: stored as f64, exact up to rounding.
const VAL_TOL: f64 = 1e-9;
/// Agent sizes, relative: the track's size is the median of its per-box sizes, which the
/// writer spreads by -1 %, 0, +1 % (exact for tracks observed long enough).
const SIZE_TOL: f64 = 0.0101;

fn tmp(name: &str) -> PathBuf {
    let d = std::env::temp_dir().join(format!("soe-nuplan-rt-{}-{name}", std::process::id()));
    let _ = std::fs::remove_dir_all(&d);
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// The signalised road with a lead vehicle beyond the crossing, a pedestrian and a cone.
fn red_light_with_agents() -> Scenario {
    with_agents(builder::red_light_scenario(4.0))
}

fn with_agents(mut s: Scenario) -> Scenario {
    let lane3 = s.map.lanes.iter().find(|l| l.id == 3).unwrap().centerline.clone();
    s.agents.push(builder::vehicle_along(7, &lane3, 30.0, 6.0, SCENARIO_ITERATIONS, 4.8, 2.0));
    let n = s.timestamps_us.len();
    let still = |id: u32, t: AgentType, x: f64, y: f64, from: usize| AgentTrack {
        id,
        agent_type: t,
        length: 0.6,
        width: 0.5,
        height: 1.7,
        states: (0..n)
            .map(|k| (k >= from).then_some(AgentState { x, y, heading: 0.3, vx: 0.0, vy: 0.0 }))
            .collect(),
    };
    s.agents.push(still(8, AgentType::Pedestrian, 40.0, 6.0, 30));
    s.agents.push(still(9, AgentType::TrafficCone, 120.0, -3.0, 0));
    s
}

fn import_one(s: &Scenario, dir: &Path, types: bool) -> (soe_import::nuplan::Imported, String) {
    let opts = WriteOptions::default();
    let (db, token) = write_nuplan(
        s,
        &dir.join("db"),
        "2021.01.01.00.00.00_veh-0_00001",
        &dir.join("maps"),
        &opts,
    )
    .unwrap();
    let mut o = NuplanOptions::default();
    if types {
        o.filter =
            DbFilter { types: Some(vec![s.scenario_type.name().into()]), ..DbFilter::default() };
    }
    let t = std::time::Instant::now();
    let log = NuplanLog::open(&db, &o).unwrap();
    let row = log
        .scenarios
        .iter()
        .find(|r| soe_import::nuplan::hex(&r.token) == token)
        .expect("scenario found");
    let map = MapCache::default().get(&dir.join("maps"), &log.map_name, &o).unwrap();
    let imp = log.import(row, &map, &o).unwrap();
    println!("{}: imported in {:.3} s", s.id, t.elapsed().as_secs_f64());
    (imp, token)
}

fn near(a: Point, b: Point) -> bool {
    a.distance(b) < POS_TOL
}

fn assert_line(a: &[Point], b: &[Point], o: Point, what: &str) {
    assert_eq!(a.len(), b.len(), "{what}: lengths");
    for (p, q) in a.iter().zip(b) {
        assert!(near(*p - o, *q), "{what}: {p} - origin vs {q}");
    }
}

/// Compares the imported scenario with the original, shifted by the UTM origin.
fn assert_same(imported: &soe_import::nuplan::Imported, s: &Scenario, token: &str) {
    let imp = &imported.scenario;
    // The import is re-centred on a whole-kilometre UTM origin; the writer put the scenario's
    // (0, 0) at WriteOptions::origin.
    let o = WriteOptions::default().origin - imported.origin;
    assert_eq!(imp.id, token);
    assert_eq!(imp.scenario_type, s.scenario_type);
    assert_eq!(imp.timestamps_us, s.timestamps_us);
    assert_eq!(imp.t0_index, s.t0_index);
    for (a, b) in imp.ego.iter().zip(&s.ego) {
        assert!(
            near(a.pose.point() - o, b.pose.point()),
            "ego {} vs {}",
            a.pose.point() - o,
            b.pose.point()
        );
        assert!(soe_scenario::angle_diff(a.pose.heading, b.pose.heading).abs() < VAL_TOL);
        for (x, y) in [(a.vx, b.vx), (a.vy, b.vy), (a.ax, b.ax), (a.ay, b.ay)] {
            assert!((x - y).abs() < VAL_TOL, "ego rates {x} vs {y}");
        }
    }
    let goal = |g: Option<soe_scenario::Pose>| g.map(|g| g.point());
    assert!(near(goal(imp.mission_goal).unwrap() - o, goal(s.mission_goal).unwrap()));
    // Agents: ids are assigned by first appearance; matched by type and first position.
    assert_eq!(imp.agents.len(), s.agents.len());
    for a in &s.agents {
        let first = a.states.iter().position(Option::is_some).unwrap();
        let p0 = a.states[first].map(|q| Point::new(q.x, q.y)).unwrap();
        let b = imp
            .agents
            .iter()
            .find(|b| {
                b.agent_type == a.agent_type
                    && b.states[first].is_some_and(|q| near(Point::new(q.x, q.y) - o, p0))
            })
            .unwrap_or_else(|| panic!("agent {} not found", a.id));
        for (x, y) in [(a.length, b.length), (a.width, b.width), (a.height, b.height)] {
            assert!((x - y).abs() <= SIZE_TOL * x, "agent {} size {x} vs {y}", a.id);
        }
        for (p, q) in a.states.iter().zip(&b.states) {
            assert_eq!(p.is_some(), q.is_some(), "agent {} observed", a.id);
            if let (Some(p), Some(q)) = (p, q) {
                assert!(near(Point::new(q.x, q.y) - o, Point::new(p.x, p.y)));
                assert!((p.vx - q.vx).abs() < VAL_TOL && (p.vy - q.vy).abs() < VAL_TOL);
                assert!(soe_scenario::angle_diff(p.heading, q.heading).abs() < VAL_TOL);
            }
        }
    }
    let mut lights = imp.traffic_lights.clone();
    lights.retain(|l| l.states.iter().any(|x| *x != soe_scenario::LightStatus::Unknown));
    let mut want = s.traffic_lights.clone();
    want.retain(|l| l.states.iter().any(|x| *x != soe_scenario::LightStatus::Unknown));
    assert_eq!(lights, want);
    assert_eq!(imp.route.roadblocks, s.route.roadblocks);
    // The map, object by object.
    let (m, n) = (&imp.map, &s.map);
    assert!(m.name.starts_with(&format!("{} utm11n+", n.name)), "{}", m.name);
    assert_eq!(m.lanes.len(), n.lanes.len());
    for b in &n.lanes {
        let a = m.lanes.iter().find(|a| a.id == b.id).unwrap();
        assert_line(&a.centerline, &b.centerline, o, "centerline");
        assert_line(&a.left_boundary, &b.left_boundary, o, "left boundary");
        assert_line(&a.right_boundary, &b.right_boundary, o, "right boundary");
        assert_eq!(
            (a.roadblock, &a.successors, &a.predecessors),
            (b.roadblock, &b.successors, &b.predecessors)
        );
        assert_eq!(
            (a.left_neighbor, a.right_neighbor),
            (b.left_neighbor, b.right_neighbor),
            "lane {}",
            b.id
        );
        assert_eq!(a.speed_limit, b.speed_limit);
    }
    assert_eq!(m.lane_connectors.len(), n.lane_connectors.len());
    for b in &n.lane_connectors {
        let a = m.lane_connectors.iter().find(|a| a.id == b.id).unwrap();
        assert_line(&a.centerline, &b.centerline, o, "connector centerline");
        assert_line(&a.left_boundary, &b.left_boundary, o, "connector left");
        assert_line(&a.right_boundary, &b.right_boundary, o, "connector right");
        assert_eq!(
            (&a.successors, &a.predecessors, a.turn_type),
            (&b.successors, &b.predecessors, b.turn_type)
        );
        assert_eq!(
            (&a.stop_lines, a.intersection, a.has_traffic_light),
            (&b.stop_lines, b.intersection, b.has_traffic_light)
        );
        assert_eq!(a.speed_limit, b.speed_limit);
    }
    // Roadblock members come back left to right (nuPlan's lane_index); compared as sets.
    let norm = |v: &[soe_scenario::Roadblock]| {
        let mut v = v.to_vec();
        v.iter_mut().for_each(|r| r.lanes.sort());
        v.sort_by_key(|r| r.id);
        v
    };
    assert_eq!(norm(&m.roadblocks), norm(&n.roadblocks));
    for (a, b) in m.stop_lines.iter().zip(&n.stop_lines) {
        assert_eq!((a.id, a.kind), (b.id, b.kind));
        assert_line(&a.polygon, &b.polygon, o, "stop line");
    }
    for (a, b) in m.intersections.iter().zip(&n.intersections) {
        assert_eq!((a.id, a.kind), (b.id, b.kind));
        assert_line(&a.polygon, &b.polygon, o, "intersection");
    }
    assert_eq!(m.stop_lines.len(), n.stop_lines.len());
    assert_eq!(m.intersections.len(), n.intersections.len());
    // nuPlan's drivable area is road segments plus intersections (and two more layers).
    assert_eq!(m.drivable_area.len(), n.drivable_area.len() + n.intersections.len());
}

/// The original in the import's object order: lanes, connectors and roadblocks by id (a nuPlan
/// map knows no other order, and the simulator breaks ties between overlapping connectors by
/// their order).
fn canonical(s: &Scenario) -> Scenario {
    let mut c = s.clone();
    c.map.lanes.sort_by_key(|l| l.id);
    c.map.lane_connectors.sort_by_key(|l| l.id);
    c.map.roadblocks.sort_by_key(|l| l.id);
    c
}

/// Log replay on the imported scenario scores what it scores on the original (to 1e-9), in
/// both modes, and IDM runs; returns the log-replay scores (NR, R).
/// With `chaotic`, CL-R is only run (see the synthetic-world test).
fn assert_log_replay_and_idm(s: &Scenario, original: &Scenario, chaotic: bool) -> (f64, f64) {
    let mut scores = Vec::new();
    for mode in [AgentMode::NonReactive, AgentMode::Reactive] {
        let sc = common::run(s, "log", mode);
        let orig = common::run(&canonical(original), "log", mode);
        println!("{}\n  original: {}", common::describe(&sc), common::describe(&orig));
        if !(chaotic && mode == AgentMode::Reactive) {
            assert!((sc.score - orig.score).abs() < 1e-9, "{} vs {}", sc.score, orig.score);
        }
        scores.push(sc.score);
        let idm = common::run(s, "idm", mode);
        println!("{}", common::describe(&idm));
        assert!(!idm.flags.sim_failed, "{}", common::describe(&idm));
    }
    (scores[0], scores[1])
}

#[test]
fn signalised_road_round_trips() {
    let s = red_light_with_agents();
    let dir = tmp("red");
    let (imp, token) = import_one(&s, &dir, true);
    assert!(!imp.route_repair.changed(), "{:?}", imp.route_repair);
    assert_same(&imp, &s, &token);
    // The expert accelerates away from the line: nuPlan's LQR trails an accelerating
    // reference, so log replay's progress is 0.989 here, on the original as on the import.
    assert_log_replay_and_idm(&imp.scenario, &s, false);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The expert brakes to a stop at a light that stays red: log replay scores 1 in both modes,
/// on the import as on the original.
#[test]
fn stopping_at_a_red_light_scores_one_in_both_modes() {
    let s = with_agents(builder::red_light_scenario(30.0));
    let dir = tmp("stop");
    let (imp, token) = import_one(&s, &dir, true);
    assert_same(&imp, &s, &token);
    assert_eq!(assert_log_replay_and_idm(&imp.scenario, &s, false), (1.0, 1.0));
    let _ = std::fs::remove_dir_all(&dir);
}

#[test]
fn multi_lane_road_round_trips() {
    let s = builder::busy_road_scenario(9);
    let dir = tmp("busy");
    let (imp, token) = import_one(&s, &dir, true);
    assert_same(&imp, &s, &token);
    // The builder's busy road is a simulator benchmark, not a clean log: IDM agents rear-end
    // the log-replay ego in CL-R, on the original as on the import.
    assert_log_replay_and_idm(&imp.scenario, &s, false);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Scenarios of the synthetic world (tiny profile) whose maps nuPlan can express (lanes linked
/// only through connectors) round trip; log replay scores on each what it scores on the
/// original, and 1 in both modes where the original does (nuPlan's progress ratio puts an
/// accelerating expert's own log below 1: docs/import.md).
#[test]
fn synthetic_world_round_trips_with_log_replay_at_one() {
    let cfg = soe_synth::SynthConfig::profile("tiny").unwrap();
    let (mut done, mut ones) = (0, 0);
    for (k, family) in soe_scenario::ScenarioType::CHALLENGE.iter().enumerate() {
        let s = soe_synth::generate::generate_one(&cfg, soe_synth::Split::Val, *family, 0).unwrap();
        let dir = tmp(&format!("synth-{k}"));
        let written =
            write_nuplan(&s, &dir.join("db"), "log", &dir.join("maps"), &WriteOptions::default());
        if let Err(e) = written {
            println!("{}: not expressible in nuPlan: {e}", s.id);
            let _ = std::fs::remove_dir_all(&dir);
            continue;
        }
        let _ = std::fs::remove_dir_all(&dir);
        let (imp, token) = import_one(&s, &dir, true);
        assert_same(&imp, &s, &token);
        let (nr, r) = assert_log_replay_and_idm(&imp.scenario, &s, false);
        println!("{}: log replay NR {nr:.4} R {r:.4}", s.id);
        done += 1;
        ones += usize::from(nr == 1.0 && r == 1.0);
        assert!(nr > 0.98, "{}: log replay NR {nr}", s.id);
        let _ = std::fs::remove_dir_all(&dir);
    }
    println!("{done} synthetic families round-tripped, {ones} with log replay 1 in both modes");
    assert!(done >= 5, "{done} round trips");
}

#[test]
fn discovery_keeps_the_valid_scene_and_drops_the_decoy() {
    let s = red_light_with_agents();
    let dir = tmp("disc");
    let opts = WriteOptions::default();
    let (db, token) = write_nuplan(&s, &dir.join("db"), "log", &dir.join("maps"), &opts).unwrap();
    // Unfiltered: every frame of the third (only valid) scene, untagged ones included.
    let log = NuplanLog::open(&db, &NuplanOptions::default()).unwrap();
    let frames = log.frames.len();
    assert_eq!(log.scenarios.len(), frames - 40, "scene 3 = frames 20 .. F - 20");
    let tagged: Vec<_> = log.scenarios.iter().filter(|r| r.scenario_type.is_some()).collect();
    assert_eq!(tagged.len(), 1, "the decoy in scene 1 is dropped");
    assert_eq!(soe_import::nuplan::hex(&tagged[0].token), token);
    let _ = std::fs::remove_dir_all(&dir);
}

/// Rewrites the scene's route and imports again.
fn with_route(route: &str, name: &str) -> soe_import::nuplan::Imported {
    let s = red_light_with_agents();
    let dir = tmp(name);
    let (db, token) =
        write_nuplan(&s, &dir.join("db"), "log", &dir.join("maps"), &WriteOptions::default())
            .unwrap();
    let c = rusqlite::Connection::open(&db).unwrap();
    c.execute("UPDATE scene SET roadblock_ids = ?1", [route]).unwrap();
    drop(c);
    let o = NuplanOptions::default();
    let log = NuplanLog::open(&db, &o).unwrap();
    let row = log.scenarios.iter().find(|r| soe_import::nuplan::hex(&r.token) == token).unwrap();
    let map = MapCache::default().get(&dir.join("maps"), &log.map_name, &o).unwrap();
    let imp = log.import(row, &map, &o).unwrap();
    let _ = std::fs::remove_dir_all(&dir);
    imp
}

#[test]
fn a_gap_in_the_route_is_filled_and_reported() {
    let imp = with_route("100 102", "gap");
    assert_eq!(imp.scenario.route.roadblocks, vec![100, 101, 102]);
    assert_eq!(imp.route_repair.filled, vec![101]);
    assert_log_replay_and_idm(&imp.scenario, &red_light_with_agents(), false);
}

#[test]
fn an_off_route_start_is_searched_backwards() {
    let imp = with_route("101 102 999", "start");
    assert_eq!(imp.scenario.route.roadblocks, vec![100, 101, 102]);
    assert_eq!(imp.route_repair.prepended, vec![100]);
    assert_eq!(imp.route_repair.dropped, vec![999], "an id the map lacks");
}
