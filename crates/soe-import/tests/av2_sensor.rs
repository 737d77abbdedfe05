//! The Argoverse 2 sensor-log annotations in tests/data/argoverse2.
#![allow(clippy::unwrap_used, clippy::expect_used)] // test helpers outside #[test] fns
mod common;
use soe_scenario::AgentMode;

fn import() -> soe_scenario::Scenario {
    let d = common::real("av2-sensor-log");
    soe_import::import_av2_sensor(
        &d.join("annotations.feather"),
        &d.join("city_SE3_egovehicle.feather"),
        &d.join("log_map_archive_adcf7d18-0510-35b0-a2fa-b4cea13a6d76____PIT_city_57819.json"),
    )
    .expect("import")
}

#[test]
fn imports_and_validates() {
    let s = import();
    assert!(soe_scenario::validate_scenario(&s).is_empty());
    println!(
        "steps {} t0 {} agents {} lanes {} connectors {} route {:?}",
        s.timestamps_us.len(),
        s.t0_index,
        s.agents.len(),
        s.map.lanes.len(),
        s.map.lane_connectors.len(),
        s.route
    );
    let dts: Vec<i64> = s.timestamps_us.windows(2).map(|w| w[1] - w[0]).collect();
    println!("dt min {:?} max {:?}", dts.iter().min(), dts.iter().max());
}

/// One Int64 and two Float64 columns of a raw feather file, read here directly (not through
/// the importer).
fn raw_columns(file: &str, t: &str, xy: Option<(&str, &str)>) -> Vec<(i64, f64, f64)> {
    use arrow_array::{Array, Float64Array, Int64Array};
    let f = std::fs::File::open(common::real("av2-sensor-log").join(file)).unwrap();
    let mut out = Vec::new();
    for b in arrow_ipc::reader::FileReader::try_new(f, None).unwrap() {
        let b = b.unwrap();
        let col = |n: &str| b.column_by_name(n).unwrap().clone();
        let ts = col(t);
        let ts = ts.as_any().downcast_ref::<Int64Array>().unwrap();
        let (xs, ys) = match xy {
            Some((x, y)) => (Some(col(x)), Some(col(y))),
            None => (None, None),
        };
        let f64s = |c: &Option<arrow_array::ArrayRef>, i: usize| {
            c.as_ref().map_or(0.0, |c| c.as_any().downcast_ref::<Float64Array>().unwrap().value(i))
        };
        for i in 0..ts.len() {
            out.push((ts.value(i), f64s(&xs, i), f64s(&ys, i)));
        }
    }
    out
}

/// The raw ego track of `city_SE3_egovehicle.feather` (rear axle, ~200 Hz) linearly
/// interpolated at the raw sweep time stamps of `annotations.feather` (ns).
fn raw_ego_at_sweeps() -> (Vec<i64>, Vec<soe_scenario::Point>) {
    let mut poses =
        raw_columns("city_SE3_egovehicle.feather", "timestamp_ns", Some(("tx_m", "ty_m")));
    poses.sort_by_key(|p| p.0);
    let mut sweeps: Vec<i64> =
        raw_columns("annotations.feather", "timestamp_ns", None).iter().map(|r| r.0).collect();
    sweeps.sort_unstable();
    sweeps.dedup();
    let at = |t: i64| {
        let i = poses.partition_point(|p| p.0 <= t);
        let (a, b) = (poses[i - 1], poses[i.min(poses.len() - 1)]);
        let f = if b.0 > a.0 { (t - a.0) as f64 / (b.0 - a.0) as f64 } else { 0.0 };
        soe_scenario::Point::new(a.1 + f * (b.1 - a.1), a.2 + f * (b.2 - a.2))
    };
    let pts = sweeps.iter().map(|&t| at(t)).collect();
    (sweeps, pts)
}

/// Log replay in CL-NR: every multiplier at 1, and the progress ratio at the ceiling the raw
/// log allows (see `progress_shortfall_is_in_the_raw_log`).
#[test]
fn log_replay_scores_full_multipliers() {
    let s = import();
    let sc = common::run(&s, "log", AgentMode::NonReactive);
    println!("{}", common::describe(&sc));
    assert_eq!(
        sc.no_ego_at_fault_collisions,
        1.0,
        "{:?}",
        sc.details.as_ref().map(|d| &d.collisions)
    );
    assert_eq!(sc.drivable_area_compliance, 1.0);
    assert_eq!(sc.driving_direction_compliance, 1.0);
    assert_eq!(sc.ego_is_making_progress, 1.0);
}

/// Issue 9 asks log replay for a progress ratio >= 0.99. On this log nuPlan's own metric and
/// tracker cannot give it, and the raw pose file shows why:
///
/// 1. `ego_progress_along_expert_route` scores the N-1 simulated samples (iterations
///    0..N-2) against the expert's N log samples (`scenario.get_expert_ego_trajectory()`,
///    devkit `ego_progress_along_expert_route.py`; the history stops at N-2,
///    `step_simulation_time_controller.py`). An ego that drives the log *exactly* therefore
///    scores 1 - (last sweep interval)/(distance from t0): here the ego starts at rest and
///    ends at 5.5 m/s after only 38.2 m, so that ceiling is 0.986 (< 0.99) from the raw
///    file. Perfect tracking meets it.
/// 2. nuPlan's longitudinal LQR commands a = 10/11 (v_ref(t + 1 s) - v): on an accelerating
///    reference the ego's speed trails it by (11/10 - 1) * 1 s = 0.1 s, i.e. the ego falls
///    behind by about 0.1 s * (v_end - v_start) = 0.55 m at most. With a near-unity gain
///    (Q_lon 1e4) the ratio returns to the ceiling, so the rest is the tracker's gain, not
///    the initial state (the raw log is at rest at t0: no initial velocity or acceleration
///    to get wrong).
#[test]
fn progress_shortfall_is_in_the_raw_log() {
    let s = import();
    let (sweeps, raw) = raw_ego_at_sweeps();
    let ts: Vec<i64> = sweeps.iter().map(|t| t / 1000).collect();
    assert_eq!(ts, s.timestamps_us, "the scenario clock is the raw sweep clock");
    let (k0, n) = (s.t0_index, raw.len());
    let chord = |k: usize| (raw[k + 1] - raw[k]).length();
    let dt = |k: usize| (sweeps[k + 1] - sweeps[k]) as f64 * 1e-9;
    let distance: f64 = (k0..n - 1).map(chord).sum();
    let last = chord(n - 2);
    let (v_start, v_end) = (chord(k0) / dt(k0), last / dt(n - 2));
    let ceiling = 1.0 - last / distance;
    let lag_bound = 0.1 * (v_end - v_start) / distance;
    println!(
        "raw: {distance:.3} m from t0, last interval {last:.3} m; v {v_start:.3} -> {v_end:.3} \
         m/s; exact-replay ceiling {ceiling:.4}, LQR lag bound {lag_bound:.4}"
    );
    assert!(v_start.abs() < 0.05, "the ego is at rest at t0: {v_start}");
    assert!(ceiling < 0.99, "the raw log allows {ceiling}");

    let mut cfg = soe_sim::SimConfig::nuplan(AgentMode::NonReactive);
    cfg.controller = soe_sim::EgoController::PerfectTracking;
    let perfect = common::run_with(&s, "log", &cfg);
    println!("perfect tracking: {}", common::describe(&perfect));
    let p = perfect.ego_progress_along_expert_route;
    assert!((p - ceiling).abs() < 0.002, "perfect tracking {p} vs ceiling {ceiling}");

    let lqr = common::run(&s, "log", AgentMode::NonReactive);
    let r = lqr.ego_progress_along_expert_route;
    println!("LQR: {}", common::describe(&lqr));
    assert!(r >= ceiling - lag_bound - 0.002, "LQR {r} below {ceiling} - {lag_bound}");
    assert!(r < ceiling, "the LQR lags an accelerating log: {r}");

    let mut c = soe_sim::controller::TwoStageController::nuplan();
    c.tracker.q_longitudinal = 1e4;
    cfg.controller = soe_sim::EgoController::TwoStage(c);
    let stiff = common::run_with(&s, "log", &cfg);
    println!("LQR, Q_lon 1e4: {}", common::describe(&stiff));
    let q = stiff.ego_progress_along_expert_route;
    assert!((q - ceiling).abs() < 0.004, "near-unity gain {q} vs ceiling {ceiling}");
}

#[test]
fn rule_based_planners_run_both_modes() {
    let s = import();
    for p in ["idm", "pdm"] {
        for m in [AgentMode::NonReactive, AgentMode::Reactive] {
            let sc = common::run(&s, p, m);
            println!("{}", common::describe(&sc));
            assert!(!sc.flags.sim_failed, "{}", common::describe(&sc));
        }
    }
}
