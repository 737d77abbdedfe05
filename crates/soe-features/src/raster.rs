//! The bird's-eye raster of the RasterCnn (nuPlan's raster model, section 2 of planners.md,
//! made CPU-sized and given the route and lights it lacks): ego-centred, heading up, ego-left
//! on image-left. Channels, in order: ego, agents now, drivable map (lanes, connectors,
//! drivable area 1.0, crosswalks 0.5), centrelines, route lanes, connector lights (red 1.0,
//! yellow 0.66, green 0.33), then `history_frames` past agent frames (newest first), then,
//! when `agent_speed_mps` is set, the agents now filled with their speed.

use crate::FeatureError;
use crate::frame::EgoFrame;
use crate::scene::SceneView;
use serde::{Deserialize, Serialize};
use soe_scenario::geometry::{Point, box_corners};
use soe_scenario::{Layer, LightStatus, ObservedAgent, VehicleParameters};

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
    /// When positive, one more channel: each agent's box now, filled with its speed over this
    /// value (saturating at 1). A stopped lead and a moving one otherwise differ only by a
    /// pixel's shift against the past frame (0: no such channel, nuPlan's raster).
    #[serde(default, skip_serializing_if = "crate::is_zero_f64")]
    pub agent_speed_mps: f64,
}

impl Default for RasterConfig {
    fn default() -> Self {
        Self { size_px: 96, m_per_px: 0.75, history_frames: 1, ahead_m: 0.0, agent_speed_mps: 0.0 }
    }
}

/// Channels before the history frames.
pub const BASE_CHANNELS: usize = 6;

impl RasterConfig {
    /// Number of channels.
    pub fn channels(&self) -> usize {
        BASE_CHANNELS + self.history_frames + usize::from(self.has_speed_channel())
    }
    /// Whether the agents' speed channel is drawn (the last one).
    pub fn has_speed_channel(&self) -> bool {
        self.agent_speed_mps > 0.0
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
    // Agents now and in the past, each box filled with `value` (left out where it is 0).
    let n_hist = scene.agents.len();
    let draw_agents =
        |ch: usize, step_back: usize, data: &mut [f32], value: &dyn Fn(&ObservedAgent) -> f32| {
            if step_back >= n_hist {
                return;
            }
            let mut c = canvas.of(data, ch);
            for a in scene.agents[n_hist - 1 - step_back] {
                let v = value(a);
                if v > 0.0 {
                    c.fill(&to_local(&box_corners(a.pose, a.length, a.width)), v);
                }
            }
        };
    draw_agents(1, 0, &mut data, &|_| 1.0);
    for j in 0..cfg.history_frames {
        draw_agents(BASE_CHANNELS + j, 5 * (j + 1), &mut data, &|_| 1.0);
    }
    if cfg.has_speed_channel() {
        let speed = |a: &ObservedAgent| (a.speed() / cfg.agent_speed_mps).min(1.0) as f32;
        draw_agents(BASE_CHANNELS + cfg.history_frames, 0, &mut data, &speed);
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
mod tests;
