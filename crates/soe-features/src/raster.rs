//! The bird's-eye raster of the RasterCnn (nuPlan's raster model, section 2 of planners.md,
//! made CPU-sized and given the route and lights it lacks): ego-centred, heading up, ego-left
//! on image-left. Channels, in order: ego, agents now, drivable map (lanes, connectors,
//! drivable area 1.0, crosswalks 0.5), centrelines, route lanes, connector lights (red 1.0,
//! yellow 0.66, green 0.33), then `history_frames` past agent frames (newest first).

use crate::FeatureError;
use crate::frame::EgoFrame;
use crate::scene::SceneView;
use serde::{Deserialize, Serialize};
use soe_scenario::geometry::{Point, box_corners};
use soe_scenario::{Layer, LightStatus, VehicleParameters};

/// Raster size and content.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct RasterConfig {
    /// Image side, pixels.
    pub size_px: usize,
    /// Metres per pixel.
    pub m_per_px: f64,
    /// Past agent frames, 0.5 s apart.
    pub history_frames: usize,
    /// Metres the image centre lies ahead of the ego rear axle: at speed the plan reaches far
    /// ahead, and what lies behind the ego matters less (0: nuPlan's centred raster).
    #[serde(default)]
    pub ahead_m: f64,
}

impl Default for RasterConfig {
    fn default() -> Self {
        Self { size_px: 96, m_per_px: 0.75, history_frames: 1, ahead_m: 0.0 }
    }
}

/// Channels before the history frames.
pub const BASE_CHANNELS: usize = 6;

impl RasterConfig {
    /// Number of channels.
    pub fn channels(&self) -> usize {
        BASE_CHANNELS + self.history_frames
    }
    /// Floats per raster.
    pub fn len(&self) -> usize {
        self.channels() * self.size_px * self.size_px
    }
    /// Whether the raster is empty (zero size).
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// A raster, `[channels, size, size]` row-major.
#[derive(Debug, Clone, PartialEq)]
pub struct RasterFeatures {
    /// Pixel values in [0, 1].
    pub data: Vec<f32>,
    /// Channel count.
    pub channels: usize,
    /// Image side.
    pub size: usize,
}

struct Canvas<'a> {
    buf: &'a mut [f32],
    size: usize,
    scale: f64,
    ahead_m: f64,
}

impl Canvas<'_> {
    /// Ego-frame metres to (column, row) in pixels: x forward is up, y left is left; the image
    /// centre is `ahead_m` in front of the rear axle.
    fn px(&self, p: Point) -> (f64, f64) {
        let c = self.size as f64 / 2.0;
        (c - p.y / self.scale, c - (p.x - self.ahead_m) / self.scale)
    }

    fn put(&mut self, col: isize, row: isize, v: f32) {
        if col >= 0 && row >= 0 && (col as usize) < self.size && (row as usize) < self.size {
            let i = row as usize * self.size + col as usize;
            self.buf[i] = self.buf[i].max(v);
        }
    }

    /// Even-odd scanline fill of a polygon given in ego-frame metres, anti-aliased: each pixel
    /// takes `v` times the fraction of it the polygon covers (four sub-rows, exact spans
    /// across), so an offset of a fraction of a pixel still changes the image. A binary fill
    /// at 1.25 m/px shows no lateral offset below about half a metre, and the model then
    /// cannot see how far it is from the lane centre. Polygons combine by maximum, so two that
    /// share an edge leave a seam of 0.5 to 1 along it where nothing else covers it (between
    /// adjacent lanes in the route channel: their boundary stays visible).
    ///
    /// Each sub-row tests only the edges spanning its pixel row (an active-edge list over the
    /// edges sorted by their low end) and each row touches only the columns its spans cover:
    /// lane and area polygons have tens to hundreds of vertices, most of them off the row, and
    /// testing every edge on every sub-row was a third of a RasterCnn closed-loop step. The
    /// crossings per sub-row are the same set, sorted, so the image is bit-identical to
    /// testing every edge (`fill_matches_testing_every_edge`).
    fn fill(&mut self, poly: &[Point], v: f32) {
        const SUB: usize = 4;
        let n = poly.len();
        if n < 3 {
            return;
        }
        let pts: Vec<(f64, f64)> = poly.iter().map(|p| self.px(*p)).collect();
        let (xmin, xmax, ymin, ymax) = pts.iter().fold(
            (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY),
            |(a, b, c, d), p| (a.min(p.0), b.max(p.0), c.min(p.1), d.max(p.1)),
        );
        let lim = self.size as f64;
        if ymax < 0.0 || ymin > lim || xmax < 0.0 || xmin > lim {
            return;
        }
        // Non-horizontal edges as (low end, high end) by row, sorted by the low end's row.
        let mut edges: Vec<((f64, f64), (f64, f64))> = (0..n)
            .filter_map(|i| {
                let (a, b) = (pts[i], pts[(i + 1) % n]);
                let (lo, hi) = if a.1 < b.1 { (a, b) } else { (b, a) };
                (lo.1 < hi.1).then_some((lo, hi))
            })
            .collect();
        edges.sort_by(|a, b| a.0.1.total_cmp(&b.0.1));
        let r0 = ymin.max(0.0).floor() as usize;
        let r1 = (ymax.ceil() as usize).min(self.size);
        let mut cover = vec![0.0f64; self.size];
        let mut xs: Vec<f64> = Vec::new();
        let mut active: Vec<usize> = Vec::new();
        let mut next = 0;
        for row in r0..r1 {
            let (top, bottom) = (row as f64, row as f64 + 1.0);
            while next < edges.len() && edges[next].0.1 < bottom {
                active.push(next);
                next += 1;
            }
            active.retain(|&e| edges[e].1.1 > top);
            let (mut cmin, mut cmax) = (self.size, 0);
            for sub in 0..SUB {
                let y = row as f64 + (sub as f64 + 0.5) / SUB as f64;
                xs.clear();
                for &e in &active {
                    let (lo, hi) = edges[e];
                    if lo.1 <= y && y < hi.1 {
                        xs.push(lo.0 + (y - lo.1) * (hi.0 - lo.0) / (hi.1 - lo.1));
                    }
                }
                xs.sort_by(f64::total_cmp);
                for pair in xs.chunks_exact(2) {
                    let (xa, xb) = (pair[0].max(0.0), pair[1].min(lim));
                    if xb <= xa {
                        continue;
                    }
                    let (c0, c1) = (xa.floor() as usize, (xb.ceil() as usize).min(self.size));
                    (cmin, cmax) = (cmin.min(c0), cmax.max(c1));
                    for (col, c) in cover.iter_mut().enumerate().take(c1).skip(c0) {
                        let overlap = (xb.min(col as f64 + 1.0) - xa.max(col as f64)).max(0.0);
                        *c += overlap / SUB as f64;
                    }
                }
            }
            for (col, c) in cover.iter_mut().enumerate().take(cmax).skip(cmin) {
                if *c > 1e-6 {
                    let i = row * self.size + col;
                    self.buf[i] = self.buf[i].max(v * c.min(1.0) as f32);
                }
                *c = 0.0;
            }
        }
    }

    /// A polyline, anti-aliased: a pixel whose centre lies d < 1 px from it takes
    /// `v * (1 - d)`, so the line's position is readable to a fraction of a pixel.
    fn line(&mut self, pts: &[Point], v: f32) {
        let lim = self.size as f64;
        for w in pts.windows(2) {
            let (a, b) = (self.px(w[0]), self.px(w[1]));
            let (x0, x1) = (a.0.min(b.0) - 1.0, a.0.max(b.0) + 1.0);
            let (y0, y1) = (a.1.min(b.1) - 1.0, a.1.max(b.1) + 1.0);
            if x1 < 0.0 || y1 < 0.0 || x0 > lim || y0 > lim {
                continue;
            }
            let (dx, dy) = (b.0 - a.0, b.1 - a.1);
            let len2 = dx * dx + dy * dy;
            let (c0, c1) =
                (x0.max(0.0).floor() as usize, (x1.ceil().max(0.0) as usize).min(self.size));
            let (r0, r1) =
                (y0.max(0.0).floor() as usize, (y1.ceil().max(0.0) as usize).min(self.size));
            for row in r0..r1 {
                for col in c0..c1 {
                    let (px, py) = (col as f64 + 0.5, row as f64 + 0.5);
                    let t = if len2 > 0.0 {
                        (((px - a.0) * dx + (py - a.1) * dy) / len2).clamp(0.0, 1.0)
                    } else {
                        0.0
                    };
                    let d = (px - a.0 - t * dx).hypot(py - a.1 - t * dy);
                    if d < 1.0 {
                        self.put(col as isize, row as isize, v * (1.0 - d) as f32);
                    }
                }
            }
        }
    }
}

/// [`build_raster_for`] a scene cut from a scenario log: its ego is the vehicle the log was
/// recorded with (`Scenario::ego_vehicle_parameters`, the Pacifica). A planner in the
/// simulator passes `PlannerInput::vehicle` to [`build_raster_for`] instead.
pub fn build_raster(
    scene: &SceneView<'_>,
    cfg: &RasterConfig,
) -> Result<RasterFeatures, FeatureError> {
    let recorded_ego = VehicleParameters::pacifica();
    build_raster_for(scene, &recorded_ego, cfg)
}

/// Builds the raster of `scene` now, the ego box drawn as `vehicle`.
pub fn build_raster_for(
    scene: &SceneView<'_>,
    vehicle: &VehicleParameters,
    cfg: &RasterConfig,
) -> Result<RasterFeatures, FeatureError> {
    let ego = scene.current().ok_or(FeatureError::NoEgo)?;
    if !ego.pose.is_finite() {
        return Err(FeatureError::NonFinite("ego pose"));
    }
    let frame = EgoFrame::new(ego.pose);
    let (size, channels) = (cfg.size_px, cfg.channels());
    let plane = size * size;
    let mut data = vec![0.0f32; channels * plane];
    let to_local = |pts: &[Point]| pts.iter().map(|p| frame.point(*p)).collect::<Vec<_>>();
    let map = scene.map;
    let canvas = RasterGeometry { plane, size, scale: cfg.m_per_px, ahead_m: cfg.ahead_m };
    // Everything drawn lies within the image's circumcircle around its centre.
    let radius = cfg.m_per_px * size as f64 * std::f64::consts::FRAC_1_SQRT_2 + 1.0;
    let here = ego.pose.transform_point(Point::new(cfg.ahead_m, 0.0));
    // Ego box.
    {
        let fp = to_local(&vehicle.footprint(ego.pose));
        canvas.of(&mut data, 0).fill(&fp, 1.0);
    }
    // Agents now and in the past.
    let n_hist = scene.agents.len();
    let draw_agents = |ch: usize, step_back: usize, data: &mut [f32]| {
        if step_back >= n_hist {
            return;
        }
        let mut c = canvas.of(data, ch);
        for a in scene.agents[n_hist - 1 - step_back] {
            let corners = box_corners(a.pose, a.length, a.width);
            c.fill(&to_local(&corners), 1.0);
        }
    };
    draw_agents(1, 0, &mut data);
    for j in 0..cfg.history_frames {
        draw_agents(BASE_CHANNELS + j, 5 * (j + 1), &mut data);
    }
    // Map.
    {
        let mut c = canvas.of(&mut data, 2);
        for i in map.within_radius(Layer::DrivableArea, here, radius) {
            c.fill(&to_local(&map.drivable_area[i]), 1.0);
        }
        for layer in [Layer::Lane, Layer::LaneConnector] {
            for i in map.within_radius(layer, here, radius) {
                c.fill(&to_local(&map.segments[i].polygon), 1.0);
            }
        }
        for i in map.within_radius(Layer::Crosswalk, here, radius) {
            c.fill(&to_local(&map.crosswalks[i].polygon), 0.5);
        }
    }
    let mut segs = map.within_radius(Layer::Lane, here, radius);
    segs.extend(map.within_radius(Layer::LaneConnector, here, radius));
    for &i in &segs {
        let s = &map.segments[i];
        let center = to_local(&s.centerline);
        canvas.of(&mut data, 3).line(&center, 1.0);
        if scene.route.contains(&s.roadblock) {
            canvas.of(&mut data, 4).fill(&to_local(&s.polygon), 1.0);
        }
        if s.is_connector {
            let v = match scene.lights.iter().find(|(id, _)| *id == s.id).map(|(_, st)| *st) {
                Some(LightStatus::Red) => 1.0,
                Some(LightStatus::Yellow) => 0.66,
                Some(LightStatus::Green) => 0.33,
                _ => 0.0,
            };
            if v > 0.0 {
                canvas.of(&mut data, 5).line(&center, v);
            }
        }
    }
    Ok(RasterFeatures { data, channels, size })
}

/// Where pixels lie, shared by every plane.
#[derive(Clone, Copy)]
struct RasterGeometry {
    plane: usize,
    size: usize,
    scale: f64,
    ahead_m: f64,
}

impl RasterGeometry {
    /// A canvas over the `ch`-th plane of a CHW buffer.
    fn of<'a>(&self, data: &'a mut [f32], ch: usize) -> Canvas<'a> {
        Canvas {
            buf: &mut data[ch * self.plane..(ch + 1) * self.plane],
            size: self.size,
            scale: self.scale,
            ahead_m: self.ahead_m,
        }
    }
}

#[cfg(test)]
mod tests {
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
        let (ymin, ymax) = pts
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.1), b.max(p.1)));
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
        let cfg = RasterConfig { size_px: 96, m_per_px: 0.5, history_frames: 1, ahead_m: 0.0 };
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
    fn the_ego_box_is_the_configured_vehicle() {
        let s = builder::straight_road_scenario();
        let map = MapIndex::new(&s.map);
        let obs = LogObservations::new(&s);
        let scene = obs.scene(&s, &map, s.t0_index, 20);
        let cfg =
            RasterConfig { size_px: 96, m_per_px: 0.5, history_frames: 0, ..Default::default() };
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
        let centred = RasterConfig { size_px: 96, m_per_px: 0.5, history_frames: 0, ahead_m: 0.0 };
        let ahead = RasterConfig { ahead_m: 12.0, ..centred };
        let (rc, ra) =
            (build_raster(&scene, &centred).unwrap(), build_raster(&scene, &ahead).unwrap());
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
        let cfg = RasterConfig { size_px: 64, m_per_px: 1.25, history_frames: 0, ahead_m: 0.0 };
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
            &RasterConfig { size_px: 96, m_per_px: 1.0, history_frames: 0, ahead_m: 0.0 },
        )
        .unwrap();
        let row = (48.0 - (62.0 - s.ego[s.t0_index].pose.x)).floor() as usize;
        // The connector's centreline lies on a column boundary: half the value on either side.
        assert_eq!(at(&r, 5, 47, row) + at(&r, 5, 48, row), 1.0);
        assert_eq!(at(&r, 5, 48, 48), 0.0);
    }
}
