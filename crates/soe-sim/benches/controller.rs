//! Controller timings: one LQR `track` on an 8 s, 81-pose plan, its two halves, one full
//! `TwoStageController::step`, and a 150-step closed loop (the simulator's budget is 2 ms).

use criterion::{Criterion, criterion_group, criterion_main};
use soe_scenario::geometry::Pose;
use soe_scenario::{EgoState, Trajectory, TrajectoryPoint};
use soe_sim::controller::TwoStageController;
use std::hint::black_box;

const STEP_US: i64 = 100_000;

/// An 8 s, 81-pose plan from `now_us` on a 50 m circle driven at 8 m/s.
fn plan(now_us: i64) -> Trajectory {
    let (radius, v) = (50.0, 8.0);
    Trajectory {
        points: (0..=80)
            .map(|k| {
                let t_us = now_us + k * STEP_US;
                let phi = v * (t_us as f64 * 1e-6) / radius;
                TrajectoryPoint {
                    timestamp_us: t_us,
                    pose: Pose::new(radius * phi.sin(), radius - radius * phi.cos(), phi),
                }
            })
            .collect(),
    }
}

fn start() -> EgoState {
    EgoState {
        pose: Pose::new(0.1, -0.2, 0.01),
        vx: 7.5,
        steering_angle: 0.06,
        ..EgoState::default()
    }
}

fn bench(c: &mut Criterion) {
    let ctl = TwoStageController::nuplan();
    let traj = plan(0);
    let s = start();
    c.bench_function("lqr_track_81_poses", |b| {
        b.iter(|| ctl.tracker.track(black_box(&s), black_box(&traj)))
    });
    c.bench_function("lqr_prepare_81_poses", |b| b.iter(|| ctl.tracker.prepare(black_box(&traj))));
    if let Ok(reference) = ctl.tracker.prepare(&traj) {
        c.bench_function("lqr_command_prepared", |b| {
            b.iter(|| ctl.tracker.command(black_box(&s), black_box(&reference)))
        });
    }
    c.bench_function("two_stage_step", |b| {
        b.iter(|| ctl.step(black_box(&s), black_box(&traj), STEP_US))
    });
    let plans: Vec<Trajectory> = (0..150).map(|k| plan(k * STEP_US)).collect();
    c.bench_function("closed_loop_150_steps", |b| {
        b.iter(|| {
            let mut e = start();
            for p in &plans {
                match ctl.step(&e, p, e.timestamp_us + STEP_US) {
                    Ok(n) => e = n,
                    Err(_) => break,
                }
            }
            black_box(e)
        })
    });
}

criterion_group!(benches, bench);
criterion_main!(benches);
