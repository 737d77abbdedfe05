//! Independent checks on finished scenarios: they read only the `Scenario` (map, ego log,
//! agent tracks, lights) through soe-scenario, never the generator's internals.
#![allow(dead_code, clippy::unwrap_used, clippy::expect_used)]

use soe_scenario::geometry::{Point, Pose, box_corners, distance_to_polygon, point_in_polygon};
use soe_scenario::shapes::ConvexShape;
use soe_scenario::{
    AgentState, AgentType, Layer, LightStatus, MapIndex, Scenario, ScenarioType, TurnType,
    VehicleParameters, angle_diff,
};

pub const EGO: VehicleParameters = VehicleParameters::pacifica();

pub fn footprint(pose: Pose) -> ConvexShape {
    ConvexShape::hull(&EGO.footprint(pose)).unwrap()
}

pub fn agent_box(length: f64, width: f64, s: &AgentState) -> ConvexShape {
    ConvexShape::oriented_box(s.pose(), length, width).unwrap()
}

/// (type, length, width, state) of every agent present at log index k.
pub fn agents_at(s: &Scenario, k: usize) -> Vec<(AgentType, f64, f64, AgentState)> {
    s.agents
        .iter()
        .filter_map(|a| a.states[k].map(|st| (a.agent_type, a.length, a.width, st)))
        .collect()
}

/// Polygon distance between the ego footprint at k and an agent box.
pub fn ego_gap(s: &Scenario, k: usize, length: f64, width: f64, st: &AgentState) -> f64 {
    footprint(s.ego[k].pose).distance(&agent_box(length, width, st))
}

/// The lane (not connector) holding a point with the heading closest to `h`.
pub fn lane_at(map: &MapIndex, p: Point, h: f64) -> Option<usize> {
    map.containing(Layer::Lane, p).into_iter().min_by(|&a, &b| {
        let da = angle_diff(map.segments[a].nearest_pose(p).heading, h).abs();
        let db = angle_diff(map.segments[b].nearest_pose(p).heading, h).abs();
        da.total_cmp(&db)
    })
}

/// A centreline polyline starting with segment `seg` and continuing along first successors
/// for at least `len` metres.
pub fn chain_line(map: &MapIndex, seg: usize, len: f64) -> Vec<Point> {
    let mut pts: Vec<Point> = map.segments[seg].centerline.clone();
    let mut total = map.segments[seg].length();
    let mut cur = seg;
    while total < len {
        let Some(&n) = map.segments[cur].successors.first() else { break };
        pts.extend(map.segments[n].centerline.iter().skip(1));
        total += map.segments[n].length();
        cur = n;
    }
    pts
}

/// Distance along the route from the ego's rear axle at log index k to the first route lane
/// whose speed limit is at least 5 m/s below that of the ego's lane.
pub fn slower_zone_ahead(s: &Scenario, map: &MapIndex, k: usize) -> Option<f64> {
    let e = &s.ego[k];
    let route: Vec<usize> = s.route.lanes.iter().filter_map(|&id| map.seg_idx(id)).collect();
    let here = route.iter().position(|&i| map.segments[i].contains(e.pose.point()))?;
    let limit = map.segments[route[here]].speed_limit?;
    let mut d =
        map.segments[route[here]].length() - map.segments[route[here]].project(e.pose.point()).s;
    for &i in &route[here + 1..] {
        if map.segments[i].speed_limit.is_some_and(|l| l < limit - 5.0) {
            return Some(d);
        }
        d += map.segments[i].length();
    }
    None
}

/// The nearest vehicle ahead in the ego's lane at log index k: (gap from the front bumper
/// along the lane, lateral offset of its centre, length, speed).
pub fn lead_in_lane(s: &Scenario, map: &MapIndex, k: usize) -> Option<(f64, f64, f64, f64)> {
    let e = s.ego[k];
    let c = EGO.center_pose(e.pose);
    let lane = lane_at(map, c.point(), e.pose.heading)?;
    let line = chain_line(map, lane, 120.0);
    let cum = soe_scenario::geometry::cumulative_lengths(&line);
    let proj = |p: Point| soe_scenario::geometry::project_on_polyline(&line, &cum, p);
    let front = proj(e.pose.forward(EGO.front_length).point()).s;
    agents_at(s, k)
        .into_iter()
        .filter(|(t, ..)| *t == AgentType::Vehicle)
        .filter_map(|(_, l, w, st)| {
            let pc = proj(Point::new(st.x, st.y));
            if pc.s <= front || pc.distance > 2.5 {
                return None;
            }
            let gap = box_corners(st.pose(), l, w)
                .iter()
                .map(|q| proj(*q).s)
                .fold(f64::INFINITY, f64::min)
                - front;
            Some((gap, pc.distance, l, st.speed()))
        })
        .min_by(|a, b| a.0.total_cmp(&b.0))
}

fn connector_entered(s: &Scenario, map: &MapIndex, k: usize, turn: TurnType) -> Option<usize> {
    let e = s.ego[k];
    let front = e.pose.forward(EGO.front_length).point();
    map.containing(Layer::LaneConnector, front).into_iter().find(|&i| {
        let seg = &map.segments[i];
        let pr = seg.project(front);
        seg.turn_type == turn
            && pr.s < 6.0
            && angle_diff(seg.pose_at(pr.s).heading, e.pose.heading).abs() < 0.6
    })
}

/// Lateral acceleration at k from the logged poses: speed times the finite-difference yaw
/// rate.
pub fn lateral_accel(s: &Scenario, k: usize) -> f64 {
    let dh = angle_diff(s.ego[k + 1].pose.heading, s.ego[k - 1].pose.heading);
    s.ego[k].vx * dh / 0.2
}

/// Checks the defining situation of the scenario's type at t0; `Err` says what is missing.
pub fn check_t0(s: &Scenario) -> Result<(), String> {
    let map = MapIndex::new(&s.map);
    let k = s.t0_index;
    let e = s.ego[k];
    let v = e.vx;
    let near = |max: f64, v_min: f64| {
        agents_at(s, k)
            .iter()
            .filter(|(t, _, _, st)| *t == AgentType::Vehicle && st.speed() > v_min)
            .filter(|(_, l, w, st)| ego_gap(s, k, *l, *w, st) < max)
            .count()
    };
    let ok = |c: bool, what: String| if c { Ok(()) } else { Err(what) };
    match s.scenario_type {
        ScenarioType::StoppingWithLead => {
            let lead = lead_in_lane(s, &map, k);
            ok(lead.is_some_and(|l| l.0 < 6.0) && e.ax < -0.6, format!("lead {lead:?} ax {}", e.ax))
        }
        ScenarioType::FollowingLaneWithLead => {
            let lead = lead_in_lane(s, &map, k);
            ok(
                v > 3.5 && lead.is_some_and(|l| l.0 < 7.5 && l.3 > 3.5),
                format!("v {v} lead {lead:?}"),
            )
        }
        ScenarioType::BehindLongVehicle => {
            let lead = lead_in_lane(s, &map, k);
            ok(
                lead.is_some_and(|l| l.2 > 8.0 && l.1 < 0.5 && (3.0..10.0).contains(&l.0)),
                format!("lead {lead:?}"),
            )
        }
        ScenarioType::WaitingForPedestrianToCross => {
            // A pedestrian within 8 m of the ego, on (or at) a crosswalk across the ego's
            // lane less than 30 m ahead of its front bumper.
            let c = EGO.center_pose(e.pose);
            let lane = lane_at(&map, c.point(), e.pose.heading).ok_or("ego not in a lane")?;
            let line = chain_line(&map, lane, 80.0);
            let cum = soe_scenario::geometry::cumulative_lengths(&line);
            let front = e.pose.forward(EGO.front_length).point();
            let s0 = soe_scenario::geometry::project_on_polyline(&line, &cum, front).s;
            let ahead: Vec<usize> = (0..map.crosswalks.len())
                .filter(|&cw| {
                    (0..=60).any(|i| {
                        let p = soe_scenario::geometry::interpolate_polyline(
                            &line,
                            &cum,
                            s0 + 0.5 * i as f64,
                        );
                        point_in_polygon(&map.crosswalks[cw].polygon, p.point())
                    })
                })
                .collect();
            let ped = agents_at(s, k).into_iter().any(|(t, l, w, st)| {
                t == AgentType::Pedestrian
                    && ego_gap(s, k, l, w, &st) < 8.0
                    && ahead.iter().any(|&c| {
                        distance_to_polygon(&map.crosswalks[c].polygon, Point::new(st.x, st.y))
                            < 2.0
                    })
            });
            ok(v > 0.3 && ped, format!("v {v} crosswalks ahead {ahead:?} pedestrian {ped}"))
        }
        ScenarioType::StartingLeftTurn | ScenarioType::StartingRightTurn => {
            let turn = if s.scenario_type == ScenarioType::StartingLeftTurn {
                TurnType::Left
            } else {
                TurnType::Right
            };
            let entered = connector_entered(s, &map, k, turn);
            let oncoming = agents_at(s, k).iter().any(|(t, _, _, st)| {
                *t == AgentType::Vehicle
                    && st.speed() > 1.0
                    && angle_diff(st.heading, e.pose.heading + std::f64::consts::PI).abs() < 0.52
                    && Point::new(st.x, st.y).distance(e.pose.point()) < 90.0
            });
            let left_ok = turn != TurnType::Left || oncoming;
            ok(
                v > 0.3 && entered.is_some() && left_ok,
                format!("v {v} entered {entered:?} oncoming {oncoming}"),
            )
        }
        ScenarioType::StartingStraightTrafficLightIntersectionTraversal => {
            let entered = connector_entered(s, &map, k, TurnType::Straight);
            let lit = entered.is_some_and(|i| {
                let seg = &map.segments[i];
                seg.has_traffic_light
                    && s.lights_at(k).iter().any(|(id, st)| {
                        *id == seg.id && matches!(st, LightStatus::Green | LightStatus::Yellow)
                    })
            });
            ok(v > 0.3 && lit, format!("v {v} entered {entered:?} lit {lit}"))
        }
        ScenarioType::ChangingLane => {
            let c = EGO.center_pose(e.pose);
            let lane = lane_at(&map, c.point(), e.pose.heading).ok_or("ego not in a lane")?;
            let off = map.segments[lane].project(c.point()).distance;
            // Within 10 s the centre moves most of a lane width sideways off the lane (and
            // its continuation), towards a side that has a neighbour.
            let seg = &map.segments[lane];
            let width = seg.polygon[0].distance(seg.polygon[seg.polygon.len() - 1]);
            let line = chain_line(&map, lane, 250.0);
            let cum = soe_scenario::geometry::cumulative_lengths(&line);
            let changed = (k..(k + 100).min(s.ego.len())).any(|j| {
                let p = EGO.center_pose(s.ego[j].pose).point();
                let pr = soe_scenario::geometry::project_on_polyline(&line, &cum, p);
                let pose = soe_scenario::geometry::interpolate_polyline(&line, &cum, pr.s);
                let lat = pose.inverse_transform_point(p).y;
                let side = if lat > 0.0 { seg.left_neighbor } else { seg.right_neighbor };
                lat.abs() > 0.75 * width && side.is_some()
            });
            ok(off < 0.6 && changed, format!("offset {off} changed {changed}"))
        }
        ScenarioType::NearMultipleVehicles => {
            let n = near(8.0, 0.5);
            ok(v > 6.0 && n > 6, format!("v {v} near {n}"))
        }
        ScenarioType::StationaryInTraffic => {
            let n = near(8.0, -1.0);
            ok(v.abs() < 0.2 && n > 6, format!("v {v} near {n}"))
        }
        ScenarioType::TraversingPickupDropoff => {
            let c = EGO.center_pose(e.pose).point();
            let pudo = map.containing(Layer::Lane, c).into_iter().any(|i| {
                let rb = map.segments[i].roadblock;
                rb >= soe_synth::maps::PUDO_ROADBLOCK_BASE
                    && map.roadblocks.get(&rb).is_some_and(|m| {
                        m.iter().any(|&l| {
                            map.segments[l].predecessors.is_empty()
                                && map.segments[l].successors.is_empty()
                        })
                    })
            });
            let zone = slower_zone_ahead(s, &map, k);
            ok(
                v > 0.3 && pudo && zone.is_some_and(|d| d < 200.0),
                format!("v {v} in pudo {pudo} slower zone at {zone:?}"),
            )
        }
        ScenarioType::HighLateralAcceleration => {
            let a = lateral_accel(s, k).abs();
            let c = EGO.center_pose(e.pose).point();
            let on_lane = map.is_in_layer(Layer::Lane, c);
            ok((1.5..3.0).contains(&a) && on_lane, format!("lateral {a} on lane {on_lane}"))
        }
        ScenarioType::HighMagnitudeSpeed => {
            let zone = slower_zone_ahead(s, &map, k);
            ok(
                v > 9.0 && e.ax.abs() < 1.0 && zone.is_some_and(|d| (50.0..210.0).contains(&d)),
                format!("v {v} ax {} slower zone at {zone:?}", e.ax),
            )
        }
        ScenarioType::LowMagnitudeSpeed => {
            ok(v > 0.3 && v < 1.2 && e.ax.abs() < 1.0, format!("v {v} ax {}", e.ax))
        }
        ScenarioType::Other => Err("untagged".into()),
    }
}

/// No two bodies (agents and the ego) overlap at t0.
pub fn check_no_overlap_t0(s: &Scenario) -> Result<(), String> {
    let k = s.t0_index;
    let mut boxes = vec![(0u32, footprint(s.ego[k].pose))];
    for a in &s.agents {
        if let Some(st) = a.states[k] {
            boxes.push((a.id, agent_box(a.length, a.width, &st)));
        }
    }
    for i in 0..boxes.len() {
        for j in i + 1..boxes.len() {
            if boxes[i].1.intersects(&boxes[j].1) {
                return Err(format!("{} overlaps {} at t0", boxes[i].0, boxes[j].0));
            }
        }
    }
    Ok(())
}

/// The expert over the whole log: no contact with any agent, corners on the drivable area
/// (nuPlan's 0.3 m tolerance), nuPlan's comfort bounds, no red light, no speeding.
pub fn check_expert(s: &Scenario) -> Result<(), String> {
    let map = MapIndex::new(&s.map);
    for (k, e) in s.ego.iter().enumerate() {
        let fp = footprint(e.pose);
        for a in &s.agents {
            if let Some(st) = a.states[k] {
                if fp.intersects(&agent_box(a.length, a.width, &st)) {
                    return Err(format!("collision with {} at {k}", a.id));
                }
            }
        }
        for c in EGO.footprint(e.pose) {
            let near = |l: Layer| map.distance_to_layer(l, c, 0.3).is_some_and(|d| d < 0.3);
            if !(map.is_drivable(c)
                || near(Layer::Lane)
                || near(Layer::LaneConnector)
                || near(Layer::DrivableArea))
            {
                return Err(format!("corner off the drivable area at {k}"));
            }
        }
        if !(e.ax > -4.05 && e.ax < 2.4) || e.ay.abs() >= 4.89 {
            return Err(format!("accelerations ({}, {}) at {k}", e.ax, e.ay));
        }
        if k > 0 {
            let rate = angle_diff(e.pose.heading, s.ego[k - 1].pose.heading) / 0.1;
            if rate.abs() >= 0.95 {
                return Err(format!("yaw rate {rate} at {k}"));
            }
            let front = e.pose.forward(EGO.front_length).point();
            let before = s.ego[k - 1].pose.forward(EGO.front_length).point();
            for i in map.containing(Layer::LaneConnector, front) {
                let seg = &map.segments[i];
                let red =
                    s.lights_at(k).iter().any(|(id, st)| *id == seg.id && *st == LightStatus::Red);
                if red
                    && seg.project(before).s <= 0.0
                    && seg.project(front).s > 0.0
                    && !seg.contains(before)
                {
                    return Err(format!("entered connector {} on red at {k}", seg.id));
                }
            }
        }
        let c = EGO.center_pose(e.pose).point();
        let limit = map
            .containing(Layer::Lane, c)
            .iter()
            .chain(map.containing(Layer::LaneConnector, c).iter())
            .filter_map(|&i| map.segments[i].speed_limit)
            .reduce(f64::max);
        if let Some(l) = limit {
            if e.vx > l + 0.1 {
                return Err(format!("{} m/s over the {l} m/s limit at {k}", e.vx));
            }
        }
    }
    Ok(())
}
