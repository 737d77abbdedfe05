//! Tests of the raster: the fill against a full edge scan, where things land, the channels.

use super::*;
use crate::scene::LogObservations;
use soe_scenario::{MapIndex, builder};

/// `Canvas::fill` as it was before its active-edge list: every edge tested on every
/// sub-row, every column of every row visited.
fn fill_every_edge(c: &mut Canvas<'_>, poly: &[Point], v: f32) {
    const SUB: usize = 4;
    let n = poly.len();
    if n < 3 {
        return;
    }
    let pts: Vec<(f64, f64)> = poly.iter().map(|p| c.px(*p)).collect();
    let (ymin, ymax) =
        pts.iter().fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.1), b.max(p.1)));
    if ymax < 0.0 || ymin > c.size as f64 {
        return;
    }
    let r0 = ymin.max(0.0).floor() as usize;
    let r1 = (ymax.ceil() as usize).min(c.size);
    let mut cover = vec![0.0f64; c.size];
    let mut xs: Vec<f64> = Vec::new();
    for row in r0..r1 {
        cover.iter_mut().for_each(|c| *c = 0.0);
        for sub in 0..SUB {
            let y = row as f64 + (sub as f64 + 0.5) / SUB as f64;
            xs.clear();
            for i in 0..n {
                let (a, b) = (pts[i], pts[(i + 1) % n]);
                let (lo, hi) = if a.1 < b.1 { (a, b) } else { (b, a) };
                if lo.1 <= y && y < hi.1 {
                    xs.push(lo.0 + (y - lo.1) * (hi.0 - lo.0) / (hi.1 - lo.1));
                }
            }
            xs.sort_by(f64::total_cmp);
            for pair in xs.chunks_exact(2) {
                let (xa, xb) = (pair[0].max(0.0), pair[1].min(c.size as f64));
                if xb <= xa {
                    continue;
                }
                let (c0, c1) = (xa.floor() as usize, (xb.ceil() as usize).min(c.size));
                for (col, cv) in cover.iter_mut().enumerate().take(c1).skip(c0) {
                    let overlap = (xb.min(col as f64 + 1.0) - xa.max(col as f64)).max(0.0);
                    *cv += overlap / SUB as f64;
                }
            }
        }
        for (col, cv) in cover.iter().enumerate() {
            if *cv > 1e-6 {
                c.put(col as isize, row as isize, v * cv.min(1.0) as f32);
            }
        }
    }
}

proptest::proptest! {
    #[test]
    fn fill_matches_testing_every_edge(
        pts in proptest::collection::vec((-60.0f64..100.0, -70.0f64..70.0), 3..60),
        v in 0.1f32..1.0,
        ahead in 0.0f64..20.0,
        size in 8usize..40,
    ) {
        let poly: Vec<Point> = pts.iter().map(|&(x, y)| Point::new(x, y)).collect();
        let (mut a, mut b) = (vec![0.0f32; size * size], vec![0.0f32; size * size]);
        // A first polygon under it, so that the max-combination is exercised too.
        let under = [Point::new(0.0, -3.0), Point::new(30.0, -3.0), Point::new(30.0, 3.0)];
        for (buf, fast) in [(&mut a, true), (&mut b, false)] {
            let mut c = Canvas { buf, size, scale: 1.25, ahead_m: ahead };
            for (p, val) in [(&under[..], 0.5f32), (&poly[..], v)] {
                if fast { c.fill(p, val) } else { fill_every_edge(&mut c, p, val) }
            }
        }
        proptest::prop_assert_eq!(a, b);
    }
}

fn at(r: &RasterFeatures, ch: usize, col: usize, row: usize) -> f32 {
    r.data[ch * r.size * r.size + row * r.size + col]
}

#[test]
fn ego_agents_and_road_land_where_the_frame_puts_them() {
    let s = builder::straight_road_scenario();
    let map = MapIndex::new(&s.map);
    let obs = LogObservations::new(&s);
    let scene = obs.scene(&s, &map, s.t0_index, 20);
    let cfg = RasterConfig {
        size_px: 96,
        m_per_px: 0.5,
        history_frames: 1,
        ahead_m: 0.0,
        agent_speed_mps: 0.0,
    };
    let r = build_raster(&scene, &cfg).unwrap();
    assert_eq!(r.data.len(), cfg.len());
    let c = 48;
    // Ego: 4.049 m ahead of the rear axle is 8 px up; the box covers rows 40..50 at centre col.
    assert_eq!(at(&r, 0, c, c - 4), 1.0);
    assert_eq!(at(&r, 0, c, c - 12), 0.0);
    // Lead vehicle (lane 1, 30 m ahead of the rear axle): 60 px up, outside 96/2: not drawn.
    // Vehicle in lane 2 (3.5 m to the left = 7 px left).
    let a2 = s.agents[1].states[s.t0_index].unwrap();
    let dx = a2.x - s.ego[s.t0_index].pose.x;
    let row = (c as f64 - dx / 0.5).floor() as usize;
    assert_eq!(at(&r, 1, c - 7, row), 1.0, "agent in the left lane");
    // Road under the ego and the left lane; nothing 6 m to the right of the rear axle.
    assert_eq!(at(&r, 2, c, c), 1.0);
    assert_eq!(at(&r, 2, c - 7, c), 1.0);
    assert_eq!(at(&r, 2, c + 12, c), 0.0);
    // Centreline of lane 1 runs along the boundary between the two centre columns (y = 0),
    // half a pixel from either centre: 0.5 in both; lane 1 is on the route.
    assert_eq!((at(&r, 3, c - 1, c + 10), at(&r, 3, c, c + 10)), (0.5, 0.5));
    assert_eq!(at(&r, 3, c + 1, c + 10), 0.0);
    assert_eq!(at(&r, 4, c, c + 10), 1.0);
    // The past frame (0.5 s ago) has the left-lane vehicle 5.5 m further back (11 m/s).
    let row_past = (c as f64 - (dx - 5.5) / 0.5).floor() as usize;
    assert_eq!(at(&r, BASE_CHANNELS, c - 7, row_past), 1.0);
}

#[test]
fn the_speed_channel_fills_each_agent_with_its_speed() {
    let mut s = builder::straight_road_scenario();
    let cfg = RasterConfig {
        size_px: 96,
        m_per_px: 0.5,
        history_frames: 1,
        ahead_m: 0.0,
        agent_speed_mps: 22.0,
    };
    assert_eq!((cfg.channels(), cfg.len()), (8, 8 * 96 * 96));
    let (c, speed_ch) = (48, BASE_CHANNELS + 1);
    let a2 = s.agents[1].states[s.t0_index].unwrap();
    let dx = a2.x - s.ego[s.t0_index].pose.x;
    let row = (c as f64 - dx / 0.5).floor() as usize;
    let draw = |s: &soe_scenario::Scenario, cfg: &RasterConfig| {
        let map = MapIndex::new(&s.map);
        let obs = LogObservations::new(s);
        build_raster(&obs.scene(s, &map, s.t0_index, 20), cfg).unwrap()
    };
    // 11 m/s over 22 m/s; the other channels are those of the raster without it.
    let r = draw(&s, &cfg);
    assert!((at(&r, speed_ch, c - 7, row) - 0.5).abs() < 1e-6);
    assert_eq!(at(&r, speed_ch, c, c), 0.0, "the ego is not an agent");
    let plain = draw(&s, &RasterConfig { agent_speed_mps: 0.0, ..cfg });
    assert_eq!(plain.channels, 7);
    assert_eq!(&r.data[..plain.data.len()], &plain.data[..]);
    // The same agent stopped: still in the agents channel, absent from the speed channel.
    for st in s.agents[1].states.iter_mut().flatten() {
        (st.vx, st.vy) = (0.0, 0.0);
    }
    let stopped = draw(&s, &cfg);
    assert_eq!(at(&stopped, 1, c - 7, row), 1.0);
    assert_eq!(at(&stopped, speed_ch, c - 7, row), 0.0);
}

#[test]
fn the_ego_box_is_the_configured_vehicle() {
    let s = builder::straight_road_scenario();
    let map = MapIndex::new(&s.map);
    let obs = LogObservations::new(&s);
    let scene = obs.scene(&s, &map, s.t0_index, 20);
    let cfg = RasterConfig { size_px: 96, m_per_px: 0.5, history_frames: 0, ..Default::default() };
    let p = VehicleParameters::pacifica();
    let long = VehicleParameters { front_length: 10.0, length: 10.0 + p.rear_length, ..p };
    let a = build_raster(&scene, &cfg).unwrap();
    let b = build_raster_for(&scene, &long, &cfg).unwrap();
    // 10 m ahead of the rear axle is 20 px up: inside the long box, outside the Pacifica.
    let c = 48;
    assert_eq!((at(&a, 0, c, c - 16), at(&b, 0, c, c - 16)), (0.0, 1.0));
    assert_eq!(at(&b, 0, c, c - 22), 0.0);
}

#[test]
fn ahead_m_moves_the_ego_down_and_shows_more_road_ahead() {
    let s = builder::straight_road_scenario();
    let map = MapIndex::new(&s.map);
    let obs = LogObservations::new(&s);
    let scene = obs.scene(&s, &map, s.t0_index, 20);
    let centred = RasterConfig {
        size_px: 96,
        m_per_px: 0.5,
        history_frames: 0,
        ahead_m: 0.0,
        agent_speed_mps: 0.0,
    };
    let ahead = RasterConfig { ahead_m: 12.0, ..centred };
    let (rc, ra) = (build_raster(&scene, &centred).unwrap(), build_raster(&scene, &ahead).unwrap());
    let c = 48;
    // The rear axle sits 12 m = 24 px below the centre; the box (1.1 m behind to 4.0 m ahead
    // of the axle) covers rows 64..74 at the centre column.
    assert_eq!(at(&ra, 0, c, c + 24 - 4), 1.0);
    assert_eq!(at(&ra, 0, c, c - 4), 0.0);
    assert_eq!(at(&rc, 0, c, c - 4), 1.0);
    // The lead vehicle 30 m ahead (60 px) is outside the centred raster but inside this one.
    let lead = s.agents[0].states[s.t0_index].unwrap();
    let dx = lead.x - s.ego[s.t0_index].pose.x;
    let row = (c as f64 - (dx - 12.0) / 0.5).floor() as usize;
    assert!(dx > 24.0, "lead {dx} m ahead");
    assert_eq!(at(&ra, 1, c, row), 1.0);
    // The road 35 m ahead is drawn near the top.
    assert_eq!(at(&ra, 2, c, 2), 1.0);
}

/// The point of anti-aliasing: the intensity-weighted column of the centreline and of the
/// lane's left edge move with a lateral offset of a fraction of a pixel.
#[test]
fn sub_pixel_offsets_move_the_centreline_and_the_lane_edge() {
    let s = builder::straight_road_scenario();
    let map = MapIndex::new(&s.map);
    let obs = LogObservations::new(&s);
    let cfg = RasterConfig {
        size_px: 64,
        m_per_px: 1.25,
        history_frames: 0,
        ahead_m: 0.0,
        agent_speed_mps: 0.0,
    };
    let row = 40;
    let centre_col = |dy: f64| {
        let mut scene = obs.scene(&s, &map, s.t0_index, 20);
        let e = scene.ego.last_mut().unwrap();
        let g = e.pose.transform_point(Point::new(0.0, dy));
        e.pose = soe_scenario::Pose::new(g.x, g.y, e.pose.heading);
        let r = build_raster(&scene, &cfg).unwrap();
        // Lane 1's centreline near the centre column (lane 2's lies 2.8 px to the left).
        let cols = 30..35;
        let w: f64 = cols.clone().map(|c| f64::from(at(&r, 3, c, row))).sum();
        let m: f64 = cols.map(|c| (c as f64 + 0.5) * f64::from(at(&r, 3, c, row))).sum();
        let road: f64 = (0..64).map(|c| f64::from(at(&r, 2, c, row))).sum();
        (m / w, road)
    };
    let (c0, road0) = centre_col(0.0);
    for dy in [0.2, 0.4, -0.3] {
        // The ego moves left by dy: the lane moves right by dy / 1.25 px.
        let (c, road) = centre_col(dy);
        assert!((c - c0 - dy / 1.25).abs() < 0.05, "dy {dy}: column {c} from {c0}");
        // The road's covered width is conserved to within a small fraction of a pixel.
        assert!((road - road0).abs() < 0.05, "dy {dy}: road {road} against {road0}");
    }
}

#[test]
fn red_connector_lights_the_light_channel() {
    let s = builder::red_light_scenario(6.0);
    let map = MapIndex::new(&s.map);
    let obs = LogObservations::new(&s);
    // Ego at x = 10 + 8 * 2.1 = 26.8 at t0; the connector starts at x = 60 (33 m ahead).
    let scene = obs.scene(&s, &map, s.t0_index, 20);
    let r = build_raster(
        &scene,
        &RasterConfig {
            size_px: 96,
            m_per_px: 1.0,
            history_frames: 0,
            ahead_m: 0.0,
            agent_speed_mps: 0.0,
        },
    )
    .unwrap();
    let row = (48.0 - (62.0 - s.ego[s.t0_index].pose.x)).floor() as usize;
    // The connector's centreline lies on a column boundary: half the value on either side.
    assert_eq!(at(&r, 5, 47, row) + at(&r, 5, 48, row), 1.0);
    assert_eq!(at(&r, 5, 48, 48), 0.0);
}
