//! Properties of the scores: ranges, expert replay, monotonicity in obstacles, invariance to a
//! time shift, TTC without agents.
#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may panic on broken fixtures

mod common;

use common::{expert_as_log, replay};
use proptest::prelude::*;
use soe_metrics::score::combine;
use soe_metrics::{ScenarioScore, open_loop_score, score_scenario};
use soe_scenario::{
    AgentType, MapIndex, ObservedAgent, Point, Pose, Scenario, SimLog, VehicleParameters, builder,
};
use std::sync::LazyLock;

const EGO: VehicleParameters = VehicleParameters::pacifica();

struct Case {
    scenario: Scenario,
    map: MapIndex,
    log: SimLog,
}

static CASES: LazyLock<Vec<Case>> = LazyLock::new(|| {
    let mut v = builder::example_set();
    v.push(builder::busy_road_scenario(50));
    v.into_iter()
        .map(|scenario| {
            let map = MapIndex::new(&scenario.map);
            let log = replay(&scenario);
            Case { scenario, map, log }
        })
        .collect()
});

fn in_set(v: f64, set: &[f64]) -> bool {
    set.contains(&v)
}

fn check_ranges(s: &ScenarioScore) {
    assert!(in_set(s.no_ego_at_fault_collisions, &[0.0, 0.5, 1.0]), "{s:?}");
    assert!(in_set(s.drivable_area_compliance, &[0.0, 1.0]));
    assert!(in_set(s.driving_direction_compliance, &[0.0, 0.5, 1.0]));
    assert!(in_set(s.ego_is_making_progress, &[0.0, 1.0]));
    assert!(in_set(s.time_to_collision_within_bound, &[0.0, 1.0]));
    assert!(in_set(s.ego_is_comfortable, &[0.0, 1.0]));
    assert!((0.0..=1.0).contains(&s.ego_progress_along_expert_route));
    assert!((0.0..=1.0).contains(&s.speed_limit_compliance));
    assert!((0.0..=1.0).contains(&s.score));
    if !s.flags.sim_failed {
        let expect = combine(
            [
                s.no_ego_at_fault_collisions,
                s.drivable_area_compliance,
                s.driving_direction_compliance,
                s.ego_is_making_progress,
            ],
            s.ego_progress_along_expert_route,
            s.time_to_collision_within_bound,
            s.speed_limit_compliance,
            s.ego_is_comfortable,
            [5.0, 5.0, 4.0, 2.0],
        );
        assert_eq!(s.score, expect);
    }
}

/// A perturbed copy of a replay: speed scaled, a lateral weave, an acceleration wobble, and
/// extra objects of random kinds near the path.
fn perturb(
    log: &SimLog,
    speed: f64,
    weave: f64,
    omega: f64,
    wobble: f64,
    objects: &[(f64, f64, f64, u8, f64)],
) -> SimLog {
    let mut out = log.clone();
    let p0 = log.steps[0].ego.pose.point();
    for (i, st) in out.steps.iter_mut().enumerate() {
        let t = i as f64 * 0.1;
        let e = &mut st.ego;
        let n = Point::new(-e.pose.heading.sin(), e.pose.heading.cos());
        let p = p0 + (e.pose.point() - p0) * speed + n * weave * (omega * t).sin();
        e.pose =
            Pose::new(p.x, p.y, e.pose.heading + 0.3 * weave * omega * (omega * t).cos() / 10.0);
        e.vx *= speed;
        e.ax = e.ax * speed + wobble * (3.0 * t).sin();
        e.angular_velocity = 0.03 * weave * omega * omega * (omega * t).cos();
        for (k, &(s, lat, h, kind, v)) in objects.iter().enumerate() {
            let base = log.steps[0].ego.pose;
            let pos = base.point()
                + base.direction() * s
                + Point::new(-base.heading.sin(), base.heading.cos()) * lat;
            let agent_type = [
                AgentType::Vehicle,
                AgentType::Pedestrian,
                AgentType::Bicycle,
                AgentType::TrafficCone,
                AgentType::GenericObject,
            ][kind as usize % 5];
            st.agents.push(ObservedAgent {
                track_id: 10_000 + k as u32,
                agent_type,
                pose: Pose::new(pos.x + v * t * h.cos(), pos.y + v * t * h.sin(), h),
                length: if agent_type == AgentType::Vehicle { 4.8 } else { 0.8 },
                width: if agent_type == AgentType::Vehicle { 2.0 } else { 0.8 },
                vx: v * h.cos(),
                vy: v * h.sin(),
            });
        }
    }
    out
}

proptest! {
    #![proptest_config(ProptestConfig { cases: 48, ..ProptestConfig::default() })]

    /// Every metric stays in its value set or range and the score is the documented product.
    #[test]
    fn every_score_stays_in_its_range(
        which in 0usize..5,
        speed in 0.0f64..1.6,
        weave in 0.0f64..4.0,
        omega in 0.1f64..2.0,
        wobble in 0.0f64..6.0,
        objects in proptest::collection::vec((0.0f64..120.0, -6.0f64..6.0, -3.2f64..3.2, 0u8..5, 0.0f64..12.0), 0..6),
    ) {
        let c = &CASES[which];
        let log = perturb(&c.log, speed, weave, omega, wobble, &objects);
        let s = score_scenario(&log, &c.scenario, &c.map);
        check_ranges(&s);
        let ol = open_loop_score(&log, &c.scenario);
        prop_assert!((0.0..=1.0).contains(&ol.score));
        for m in [&ol.ade, &ol.fde, &ol.ahe, &ol.fhe] {
            prop_assert!((0.0..=1.0).contains(&m.score));
        }
    }

    /// A stopped object anywhere never raises the collision score (nor the score); in the ego's
    /// path it is an at-fault collision.
    #[test]
    fn a_stopped_vehicle_never_raises_the_collision_score(
        which in 0usize..5,
        s in 5.0f64..110.0,
        lat in -4.0f64..4.0,
        h in -3.2f64..3.2,
        kind in 0u8..5,
    ) {
        let c = &CASES[which];
        let base = score_scenario(&c.log, &c.scenario, &c.map);
        let log = perturb(&c.log, 1.0, 0.0, 1.0, 0.0, &[(s, lat, h, kind, 0.0)]);
        let with = score_scenario(&log, &c.scenario, &c.map);
        prop_assert!(with.no_ego_at_fault_collisions <= base.no_ego_at_fault_collisions);
        prop_assert!(with.score <= base.score);
        prop_assert!(with.time_to_collision_within_bound <= base.time_to_collision_within_bound);
        // Straight scenario, object centred on the ego's lane ahead: hit, at fault.
        if which == 0 && lat.abs() < 0.5 && (20.0..100.0).contains(&s) {
            prop_assert!(with.flags.collision);
            prop_assert!(with.no_ego_at_fault_collisions < 1.0);
        }
    }

    /// Shifting every time stamp (log, scenario, plans) by a constant changes no score.
    #[test]
    fn a_time_shift_changes_no_score(which in 0usize..5, shift in prop_oneof![
        -2_000_000i64..2_000_000, 1_000_000_000i64..2_000_000_000_000, Just(1_600_000_000_000_000i64)
    ]) {
        let c = &CASES[which];
        let mut scenario = c.scenario.clone();
        for t in &mut scenario.timestamps_us {
            *t += shift;
        }
        for e in &mut scenario.ego {
            e.timestamp_us += shift;
        }
        let mut log = c.log.clone();
        for st in &mut log.steps {
            st.ego.timestamp_us += shift;
            for p in st.trajectory.iter_mut().flat_map(|t| t.points.iter_mut()) {
                p.timestamp_us += shift;
            }
        }
        let a = score_scenario(&c.log, &c.scenario, &c.map);
        let b = score_scenario(&log, &scenario, &c.map);
        let metrics = |s: &ScenarioScore| [
            s.score, s.no_ego_at_fault_collisions, s.drivable_area_compliance,
            s.driving_direction_compliance, s.ego_is_making_progress,
            s.ego_progress_along_expert_route, s.time_to_collision_within_bound,
            s.speed_limit_compliance, s.ego_is_comfortable,
        ];
        prop_assert_eq!(metrics(&a), metrics(&b));
        prop_assert_eq!(&a.flags, &b.flags);
        prop_assert_eq!(open_loop_score(&c.log, &c.scenario).score, open_loop_score(&log, &scenario).score);
    }

    /// Without agents the TTC is infinite everywhere: score 1.
    #[test]
    fn no_agents_means_ttc_one(which in 0usize..5, speed in 0.0f64..1.6, weave in 0.0f64..4.0) {
        let c = &CASES[which];
        let mut log = perturb(&c.log, speed, weave, 0.7, 0.0, &[]);
        for st in &mut log.steps {
            st.agents.clear();
        }
        let s = score_scenario(&log, &c.scenario, &c.map);
        prop_assert_eq!(s.time_to_collision_within_bound, 1.0);
        prop_assert_eq!(s.details.as_ref().unwrap().min_ttc, None);
        prop_assert!(!s.flags.ttc_violation);
    }
}

/// Expert log replay (perfect tracking): no collision, and the progress ratio nuPlan gives an
/// exact replay. The history holds N-1 samples and the expert route N, so the replay misses
/// exactly the expert's last step (ratio 148/149 at constant speed; nuPlan's log replay scores
/// the same); the expert's full N-sample log scores exactly 1.
#[test]
fn expert_log_replay_makes_the_expert_progress_without_collision() {
    for c in CASES.iter() {
        let s = score_scenario(&c.log, &c.scenario, &c.map);
        check_ranges(&s);
        let d = s.details.as_ref().unwrap();
        assert!(d.collisions.is_empty(), "{}: {:?}", c.scenario.id, d.collisions);
        assert_eq!(s.no_ego_at_fault_collisions, 1.0);
        assert_eq!(s.drivable_area_compliance, 1.0, "{}", c.scenario.id);
        assert_eq!(s.driving_direction_compliance, 1.0);
        assert_eq!(s.ego_is_making_progress, 1.0);
        assert_eq!(s.speed_limit_compliance, 1.0);
        assert_eq!(s.ego_is_comfortable, 1.0, "{}: {:?}", c.scenario.id, d.comfort_failed);
        // The only progress missing is the expert's last step (centre to centre, along the
        // lane on these straight and circular roads).
        let n = c.scenario.num_iterations();
        let e = &c.scenario.ego[c.scenario.t0_index..];
        assert_eq!(e.len(), n);
        let last =
            EGO.center_pose(e[n - 1].pose).point().distance(EGO.center_pose(e[n - 2].pose).point());
        assert!(
            (d.expert_progress - d.ego_progress - last).abs() < 1e-3,
            "{}: {} - {} vs {last}",
            c.scenario.id,
            d.expert_progress,
            d.ego_progress
        );
        assert!(s.ego_progress_along_expert_route > 0.98);
        let full = score_scenario(&expert_as_log(&c.scenario), &c.scenario, &c.map);
        assert_eq!(full.ego_progress_along_expert_route, 1.0, "{}", c.scenario.id);
        // The replayed plans are the expert: open-loop errors vanish.
        let ol = open_loop_score(&c.log, &c.scenario);
        assert!(ol.ade.mean < 1e-9 && ol.fhe.mean < 1e-9, "{}: {:?}", c.scenario.id, ol.ade);
        assert!((ol.score - 1.0).abs() < 1e-9);
    }
}

/// The busy benchmark road: its expert log (vehicles in its lane at its own speed) replays
/// without any collision among 50 vehicles.
#[test]
fn busy_road_expert_replay_has_no_collision() {
    let s = builder::busy_road_scenario(50);
    let map = MapIndex::new(&s.map);
    let sc = score_scenario(&replay(&s), &s, &map);
    let d = sc.details.as_ref().unwrap();
    assert!(d.collisions.is_empty(), "{:?}", d.collisions);
    assert_eq!(sc.no_ego_at_fault_collisions, 1.0);
}

/// A stopped vehicle on the ego's lane: an at-fault collision with a stopped track.
#[test]
fn a_stopped_vehicle_in_the_path_is_an_at_fault_collision() {
    let c = &CASES[0];
    let log = perturb(&c.log, 1.0, 0.0, 1.0, 0.0, &[(60.0, 0.0, 0.0, 0, 0.0)]);
    let s = score_scenario(&log, &c.scenario, &c.map);
    let d = s.details.as_ref().unwrap();
    assert_eq!(d.collisions.len(), 1);
    assert_eq!(d.collisions[0].collision_type, soe_metrics::CollisionType::StoppedTrack);
    assert!(d.collisions[0].at_fault);
    assert_eq!(s.no_ego_at_fault_collisions, 0.0);
    assert_eq!(s.score, 0.0);
    assert!(s.flags.collision && s.flags.ttc_violation);
    // A cone instead: one object collision halves the multiplier.
    let log = perturb(&c.log, 1.0, 0.0, 1.0, 0.0, &[(60.0, 0.0, 0.0, 3, 0.0)]);
    assert_eq!(score_scenario(&log, &c.scenario, &c.map).no_ego_at_fault_collisions, 0.5);
}

/// A failed simulation scores 0 with the reason kept (nuPlan drops such scenarios).
#[test]
fn a_failed_simulation_scores_zero() {
    let c = &CASES[0];
    let mut log = c.log.clone();
    log.failure =
        Some(soe_scenario::SimFailure { iteration: 12, reason: "planner panicked".into() });
    let s = score_scenario(&log, &c.scenario, &c.map);
    assert_eq!(s.score, 0.0);
    assert!(s.flags.sim_failed);
    assert!(s.flags.sim_failure_reason.as_deref().unwrap().contains("planner panicked"));
    let sum = soe_metrics::summarize(&[s, score_scenario(&c.log, &c.scenario, &c.map)]);
    assert_eq!(sum.overall.count, 2);
    assert_eq!(sum.overall.sim_failed, 1);
    assert!(open_loop_score(&log, &c.scenario).sim_failed);
}
