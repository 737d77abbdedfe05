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

    /// Even-odd scanline fill of a polygon given in ego-frame metres (pixel centres inside).
    fn fill(&mut self, poly: &[Point], v: f32) {
        let n = poly.len();
        if n < 3 {
            return;
        }
        let pts: Vec<(f64, f64)> = poly.iter().map(|p| self.px(*p)).collect();
        let (ymin, ymax) = pts
            .iter()
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(a, b), p| (a.min(p.1), b.max(p.1)));
        if ymax < 0.0 || ymin > self.size as f64 {
            return;
        }
        let r0 = ymin.max(0.0).floor() as usize;
        let r1 = (ymax.ceil() as usize).min(self.size);
        let mut crossings: Vec<Vec<f64>> = vec![Vec::new(); r1.saturating_sub(r0)];
        for i in 0..n {
            let (a, b) = (pts[i], pts[(i + 1) % n]);
            if a.1 == b.1 {
                continue;
            }
            let (lo, hi) = if a.1 < b.1 { (a, b) } else { (b, a) };
            // Rows whose centre y (row + 0.5) lies in [lo.y, hi.y).
            let start = ((lo.1 - 0.5).ceil().max(r0 as f64)) as usize;
            let end = ((hi.1 - 0.5).ceil().min(r1 as f64)).max(0.0) as usize;
            for row in start..end {
                let y = row as f64 + 0.5;
                let x = lo.0 + (y - lo.1) * (hi.0 - lo.0) / (hi.1 - lo.1);
                crossings[row - r0].push(x);
            }
        }
        for (k, xs) in crossings.iter_mut().enumerate() {
            xs.sort_by(f64::total_cmp);
            for pair in xs.chunks_exact(2) {
                let c0 = (pair[0] - 0.5).ceil().max(0.0) as isize;
                let c1 = ((pair[1] - 0.5).floor() as isize).min(self.size as isize - 1);
                for col in c0..=c1 {
                    self.put(col, (r0 + k) as isize, v);
                }
            }
        }
    }

    /// A 1-px polyline.
    fn line(&mut self, pts: &[Point], v: f32) {
        let lim = self.size as f64;
        for w in pts.windows(2) {
            let (a, b) = (self.px(w[0]), self.px(w[1]));
            if (a.0 < 0.0 && b.0 < 0.0)
                || (a.1 < 0.0 && b.1 < 0.0)
                || (a.0 > lim && b.0 > lim)
                || (a.1 > lim && b.1 > lim)
            {
                continue;
            }
            let steps = ((b.0 - a.0).abs().max((b.1 - a.1).abs()) * 2.0).ceil().max(1.0) as usize;
            for s in 0..=steps {
                let t = s as f64 / steps as f64;
                let (x, y) = (a.0 + (b.0 - a.0) * t, a.1 + (b.1 - a.1) * t);
                self.put(x.floor() as isize, y.floor() as isize, v);
            }
        }
    }
}

/// Builds the raster of `scene` now.
pub fn build_raster(
    scene: &SceneView<'_>,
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
        let veh = VehicleParameters::pacifica();
        let fp = to_local(&veh.footprint(ego.pose));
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
        // Centreline of lane 1 passes under the ego column; lane 1 is on the route.
        assert_eq!(at(&r, 3, c, c + 10), 1.0);
        assert_eq!(at(&r, 4, c, c + 10), 1.0);
        // The past frame (0.5 s ago) has the left-lane vehicle 5.5 m further back (11 m/s).
        let row_past = (c as f64 - (dx - 5.5) / 0.5).floor() as usize;
        assert_eq!(at(&r, BASE_CHANNELS, c - 7, row_past), 1.0);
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
        assert_eq!(at(&r, 5, 48, row), 1.0);
        assert_eq!(at(&r, 5, 48, 48), 0.0);
    }
}
