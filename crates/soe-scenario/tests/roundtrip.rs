//! RON round trips: scenarios and SimLogs save, load and save again byte-identically.

#![allow(clippy::unwrap_used, clippy::expect_used)]

use soe_scenario::builder::straight_road_scenario;
use soe_scenario::io::{from_ron_str, parse_scenario, to_ron_string};
use soe_scenario::{
    AgentMode, AgentType, EgoState, FormatError, LightStatus, ObservedAgent, Pose,
    SIMLOG_FORMAT_VERSION, Scenario, ScenarioType, SimFailure, SimLog, SimStep, Trajectory,
    TrajectoryPoint, VehicleParameters, load_scenario, load_simlog, parse_simlog, save_scenario,
    save_simlog,
};
use std::path::{Path, PathBuf};

/// A fresh folder under the system temp dir, removed on drop.
struct TempDir(PathBuf);

impl TempDir {
    fn new(name: &str) -> Self {
        let p = std::env::temp_dir().join(format!("soe-scenario-{}-{name}", std::process::id()));
        let _ = std::fs::remove_dir_all(&p);
        std::fs::create_dir_all(&p).unwrap();
        Self(p)
    }
}

impl Drop for TempDir {
    fn drop(&mut self) {
        let _ = std::fs::remove_dir_all(&self.0);
    }
}

fn data(name: &str) -> PathBuf {
    Path::new(env!("CARGO_MANIFEST_DIR")).join("tests/data").join(name)
}

#[test]
fn builder_scenario_round_trips_byte_identically() {
    let dir = TempDir::new("scenario");
    let original = straight_road_scenario();
    let a = dir.0.join("a.ron");
    let b = dir.0.join("nested/b.ron");
    save_scenario(&original, &a).unwrap();
    let loaded = load_scenario(&a).unwrap();
    assert_eq!(loaded, original, "load(save(s)) != s");
    save_scenario(&loaded, &b).unwrap();
    let (ba, bb) = (std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    assert_eq!(ba, bb, "save(load(save(s))) differs from save(s)");
    // Sanity of what was written: 150 iterations after 21 history samples, one agent state per
    // time stamp, newline-terminated text, no temporary file left behind.
    assert_eq!(loaded.timestamps_us.len(), 171);
    assert_eq!(loaded.t0_index, 21);
    assert!(loaded.agents.iter().all(|a| a.states.len() == 171));
    assert_eq!(ba.last(), Some(&b'\n'));
    let names: Vec<String> = std::fs::read_dir(&dir.0)
        .unwrap()
        .map(|e| e.unwrap().file_name().to_string_lossy().into_owned())
        .collect();
    let mut names = names;
    names.sort();
    assert_eq!(names, vec!["a.ron".to_string(), "nested".to_string()]);
}

#[test]
fn committed_file_reserialises_to_its_own_bytes() {
    let path = data("tiny.ron");
    let text = std::fs::read_to_string(&path).unwrap();
    let s = parse_scenario(&text, &path).unwrap();
    assert_eq!(to_ron_string(&s).unwrap(), text);
    // And the values are the ones written in the file.
    assert_eq!(s.id, "tiny_crossing_0001");
    assert_eq!(s.ego[1].pose, Pose::new(5.8, 0.0, 0.0));
    assert_eq!(s.agents[1].states[2].map(|st| st.y), Some(-3.88));
    assert_eq!(s.map.lanes[0].speed_limit, Some(13.9));
}

#[test]
fn compact_file_parses_to_the_same_values_as_the_canonical_one() {
    // tiny_compact.ron omits defaulted fields (vy, ax, ..., empty lists, None neighbours) and
    // the crosswalk, stop line, intersection and drivable area of tiny.ron.
    let mut full: Scenario = load_scenario(&data("tiny.ron")).unwrap();
    let compact: Scenario = load_scenario(&data("tiny_compact.ron")).unwrap();
    full.id = "tiny".into();
    full.map.crosswalks.clear();
    full.map.stop_lines.clear();
    full.map.intersections.clear();
    full.map.drivable_area.clear();
    full.map.lane_connectors[0].stop_lines.clear();
    full.map.lane_connectors[0].intersection = None;
    assert_eq!(compact, full);
}

#[test]
fn floats_that_do_not_print_short_survive() {
    // 0.1 + 0.2, a subnormal, the largest finite, -1/3 and -0.0 all print and reparse exactly.
    let mut s = straight_road_scenario();
    let values = [0.1 + 0.2, 5e-324, 1.7976931348623157e308, -1.0 / 3.0, -0.0];
    for (k, v) in values.iter().enumerate() {
        s.ego[k].ax = *v;
    }
    let text = to_ron_string(&s).unwrap();
    let back = parse_scenario(&text, Path::new("floats.ron")).unwrap();
    for (k, v) in values.iter().enumerate() {
        assert_eq!(back.ego[k].ax.to_bits(), v.to_bits(), "value {v}");
    }
    assert_eq!(to_ron_string(&back).unwrap(), text);
}

/// A vehicle that is not the Pacifica, so that a round trip shows the field is kept.
fn bus() -> VehicleParameters {
    let (front_length, rear_length) = (9.0, 3.0);
    VehicleParameters {
        width: 2.55,
        front_length,
        rear_length,
        length: front_length + rear_length,
        wheel_base: 6.0,
        cog_position_from_rear_axle: 2.5,
        height: 3.2,
    }
}

fn sample_simlog() -> SimLog {
    let ego = |k: usize| EgoState {
        timestamp_us: 2_100_000 + k as i64 * 100_000,
        pose: Pose::new(10.0 + 0.8 * k as f64, 0.25, 0.01 * k as f64),
        vx: 8.0,
        vy: -0.05,
        ax: 0.3,
        steering_angle: 0.02,
        ..EgoState::default()
    };
    let trajectory = |k: usize| Trajectory {
        points: (0..3)
            .map(|j| TrajectoryPoint {
                timestamp_us: ego(k).timestamp_us + j * 500_000,
                pose: Pose::new(10.0 + 0.8 * k as f64 + 4.0 * j as f64, 0.25, 0.0),
            })
            .collect(),
    };
    let steps = (0..3)
        .map(|k| SimStep {
            iteration: k,
            ego: ego(k),
            agents: vec![ObservedAgent {
                track_id: 1,
                agent_type: AgentType::Vehicle,
                pose: Pose::new(40.0 + 0.8 * k as f64, 0.0, 0.0),
                length: 4.8,
                width: 2.0,
                vx: 8.0,
                vy: 0.0,
            }],
            traffic_lights: vec![(2, if k < 2 { LightStatus::Red } else { LightStatus::Green })],
            trajectory: (k != 1).then(|| trajectory(k)),
            expert_index: if k == 0 { None } else { Some(k as u8) },
        })
        .collect();
    SimLog {
        format_version: SIMLOG_FORMAT_VERSION,
        scenario_id: "straight_road".into(),
        scenario_type: ScenarioType::FollowingLaneWithLead,
        planner: "soe".into(),
        mode: AgentMode::Reactive,
        vehicle: bus(),
        steps,
        failure: Some(SimFailure { iteration: 2, reason: "planner returned \"NaN\"\n".into() }),
    }
}

#[test]
fn simlog_round_trips_byte_identically() {
    let dir = TempDir::new("simlog");
    let log = sample_simlog();
    let (a, b) = (dir.0.join("a.simlog.ron"), dir.0.join("b.simlog.ron"));
    save_simlog(&log, &a).unwrap();
    let loaded = load_simlog(&a).unwrap();
    assert_eq!(loaded, log);
    save_simlog(&loaded, &b).unwrap();
    assert_eq!(std::fs::read(&a).unwrap(), std::fs::read(&b).unwrap());
    assert_eq!(loaded.steps[1].trajectory, None);
    assert_eq!(loaded.steps[2].trajectory.as_ref().map(|t| t.duration_s()), Some(1.0));
    assert_eq!(
        loaded.failure.as_ref().map(|f| f.reason.as_str()),
        Some("planner returned \"NaN\"\n")
    );
}

#[test]
fn simlog_unknown_field_is_a_parse_error() {
    let text = to_ron_string(&sample_simlog()).unwrap().replacen("planner: ", "planer: ", 1);
    let line = text.lines().position(|l| l.contains("planer:")).unwrap() + 1;
    let err = from_ron_str::<SimLog>(&text, Path::new("x.simlog.ron")).unwrap_err();
    let FormatError::Parse { line: l, reason, .. } = &err else { panic!("{err:?}") };
    assert_eq!(*l, line);
    assert!(reason.contains("planer"), "{reason}");
    assert!(err.to_string().starts_with(&format!("x.simlog.ron:{line}:")), "{err}");
}

/// A SimLog as version 1 wrote it: no `vehicle` field.
const V1_SIMLOG: &str = "(
  format_version: 1,
  scenario_id: \"old\",
  scenario_type: stopping_with_lead,
  planner: \"idm\",
  mode: non_reactive,
  steps: [
    (
      iteration: 0,
      ego: (timestamp_us: 0, pose: (x: 1.0, y: 2.0, heading: 0.0), vx: 3.0, vy: 0.0, ax: 0.0, ay: 0.0, angular_velocity: 0.0, angular_acceleration: 0.0, steering_angle: 0.0, steering_rate: 0.0),
      agents: [],
      traffic_lights: [],
      trajectory: None,
    ),
  ],
  failure: None,
)
";

#[test]
fn a_version_1_simlog_loads_as_the_pacifica() {
    let log = parse_simlog(V1_SIMLOG, Path::new("old.simlog.ron")).unwrap();
    assert_eq!(log.format_version, 1);
    assert_eq!(log.vehicle, VehicleParameters::pacifica());
    assert_eq!(log.steps.len(), 1);
    assert_eq!(log.steps[0].expert_index, None);
}

#[test]
fn the_vehicle_field_is_gated_on_the_version() {
    let v2 = to_ron_string(&sample_simlog()).unwrap();
    assert!(v2.contains("vehicle: ("), "{v2}");
    let v1_with_vehicle = v2.replacen("format_version: 2,", "format_version: 1,", 1);
    let err = parse_simlog(&v1_with_vehicle, Path::new("a.simlog.ron")).unwrap_err();
    assert!(err.to_string().contains("version-1 SimLog has no `vehicle`"), "{err}");
    let v2_without = V1_SIMLOG.replacen("format_version: 1,", "format_version: 2,", 1);
    let err = parse_simlog(&v2_without, Path::new("b.simlog.ron")).unwrap_err();
    assert!(err.to_string().starts_with("b.simlog.ron:"), "{err}");
    assert!(err.to_string().contains("`vehicle`"), "{err}");
    let bad = v2.replacen("width: 2.55,", "width: -2.55,", 1);
    let err = parse_simlog(&bad, Path::new("c.simlog.ron")).unwrap_err();
    assert!(err.to_string().contains("vehicle width -2.55"), "{err}");
}

#[test]
fn a_newer_simlog_version_is_refused_by_name() {
    let v3 = to_ron_string(&sample_simlog())
        .unwrap()
        .replacen("format_version: 2,", "format_version: 3,", 1)
        .replacen("planner: ", "sensor_rig: \"lidar\",\n  planner: ", 1);
    let err = parse_simlog(&v3, Path::new("new.simlog.ron")).unwrap_err();
    let FormatError::UnsupportedVersion { found: 3, .. } = &err else { panic!("{err:?}") };
    assert_eq!(
        err.to_string(),
        "new.simlog.ron: SimLog format_version 3 is not supported (this build reads 1 and 2)"
    );
    let plain = v3.replacen("sensor_rig: \"lidar\",\n  ", "", 1);
    let err = parse_simlog(&plain, Path::new("new.simlog.ron")).unwrap_err();
    assert!(matches!(err, FormatError::UnsupportedVersion { found: 3, .. }), "{err:?}");
}

#[test]
fn saving_replaces_an_existing_file_atomically() {
    let dir = TempDir::new("replace");
    let path = dir.0.join("s.ron");
    std::fs::write(&path, "old contents").unwrap();
    let s = straight_road_scenario();
    save_scenario(&s, &path).unwrap();
    assert_eq!(load_scenario(&path).unwrap(), s);
    let leftovers: Vec<_> =
        std::fs::read_dir(&dir.0).unwrap().map(|e| e.unwrap().file_name()).collect();
    assert_eq!(leftovers.len(), 1, "{leftovers:?}");
}
