//! Bird's-eye renders: lanes, connectors (coloured by their light), crosswalks, stop lines,
//! agents, the ego, its planned trajectory (coloured by the expert that planned it) and the
//! expert's logged path, centred on the ego. PNG for one time, GIF for the whole run.
//!
//! People find bugs by looking, so the palette keeps every layer distinguishable in print.

use crate::ReportError;
use plotters::coord::Shift;
use plotters::prelude::*;
use soe_scenario::geometry::{Point, Pose, box_corners};
use soe_scenario::{
    AgentType, LightStatus, ObservedAgent, Scenario, SimLog, SimStep, VehicleParameters,
};
use std::path::Path;

/// What to draw and how large.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct RenderOptions {
    /// Image width, px.
    pub width_px: u32,
    /// Image height, px.
    pub height_px: u32,
    /// Scale, px per metre.
    pub px_per_m: f64,
    /// GIF: draw every `stride`-th iteration.
    pub stride: usize,
    /// GIF: delay between frames, ms.
    pub frame_delay_ms: u32,
}

impl Default for RenderOptions {
    fn default() -> Self {
        Self { width_px: 800, height_px: 800, px_per_m: 8.0, stride: 2, frame_delay_ms: 200 }
    }
}

const BACKGROUND: RGBColor = RGBColor(246, 246, 242);
const DRIVABLE: RGBColor = RGBColor(214, 214, 210);
const LANE: RGBColor = RGBColor(196, 198, 202);
const ROUTE: RGBColor = RGBColor(184, 196, 222);
const BOUNDARY: RGBColor = RGBColor(255, 255, 255);
const CENTERLINE: RGBColor = RGBColor(150, 150, 150);
const CROSSWALK: RGBColor = RGBColor(250, 250, 250);
const EGO: RGBColor = RGBColor(33, 102, 172);
const EXPERT: RGBColor = RGBColor(120, 120, 120);
/// Planned-trajectory colours per expert index (SoE), then the single-planner colour.
const EXPERT_COLOURS: [RGBColor; 4] =
    [RGBColor(230, 97, 1), RGBColor(94, 60, 153), RGBColor(27, 158, 119), RGBColor(217, 95, 2)];
const PLAN: RGBColor = RGBColor(230, 97, 1);

fn agent_colour(t: AgentType) -> RGBColor {
    match t {
        AgentType::Vehicle => RGBColor(120, 120, 126),
        AgentType::Pedestrian => RGBColor(202, 0, 32),
        AgentType::Bicycle => RGBColor(166, 97, 26),
        _ => RGBColor(90, 90, 60),
    }
}

fn light_colour(s: LightStatus) -> Option<RGBColor> {
    match s {
        LightStatus::Green => Some(RGBColor(26, 150, 65)),
        LightStatus::Yellow => Some(RGBColor(240, 180, 0)),
        LightStatus::Red => Some(RGBColor(215, 25, 28)),
        LightStatus::Unknown => None,
    }
}

/// Map frame to pixels around a centre.
#[derive(Clone, Copy)]
struct View {
    center: Point,
    px_per_m: f64,
    w: f64,
    h: f64,
}

impl View {
    fn px(&self, p: Point) -> (i32, i32) {
        let x = (p.x - self.center.x) * self.px_per_m + self.w / 2.0;
        let y = self.h / 2.0 - (p.y - self.center.y) * self.px_per_m;
        (x.round().clamp(-1e6, 1e6) as i32, y.round().clamp(-1e6, 1e6) as i32)
    }
    fn pts(&self, pts: &[Point]) -> Vec<(i32, i32)> {
        pts.iter().map(|p| self.px(*p)).collect()
    }
    fn visible(&self, pts: &[Point]) -> bool {
        let half = Point::new(self.w, self.h) / (2.0 * self.px_per_m) + Point::splat(5.0);
        pts.iter().any(|p| {
            (p.x - self.center.x).abs() < half.x * 3.0 && (p.y - self.center.y).abs() < half.y * 3.0
        })
    }
}

/// One frame's dynamic content.
struct Frame<'a> {
    ego: Pose,
    agents: Vec<ObservedAgent>,
    lights: Vec<(u32, LightStatus)>,
    step: Option<&'a SimStep>,
}

fn draw_err(path: &Path) -> impl Fn(String) -> ReportError + '_ {
    move |reason| ReportError::Draw { path: path.display().to_string(), reason }
}

fn draw_frame<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    scenario: &Scenario,
    frame: &Frame<'_>,
    expert_path: &[Point],
    opts: &RenderOptions,
) -> Result<(), String> {
    let veh = VehicleParameters::pacifica();
    let view = View {
        center: veh.center_pose(frame.ego).point(),
        px_per_m: opts.px_per_m,
        w: opts.width_px as f64,
        h: opts.height_px as f64,
    };
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    area.fill(&BACKGROUND).map_err(e)?;
    let map = &scenario.map;
    for poly in &map.drivable_area {
        if view.visible(poly) {
            area.draw(&Polygon::new(view.pts(poly), DRIVABLE.filled())).map_err(e)?;
        }
    }
    let route: std::collections::HashSet<u32> = scenario.route.roadblocks.iter().copied().collect();
    let lane_polys = map
        .lanes
        .iter()
        .map(|l| (l.roadblock, &l.left_boundary, &l.right_boundary, &l.centerline, None))
        .chain(map.lane_connectors.iter().map(|c| {
            (c.roadblock, &c.left_boundary, &c.right_boundary, &c.centerline, Some(c.id))
        }));
    let mut centerlines = Vec::new();
    for (rb, left, right, center, connector) in lane_polys {
        if !view.visible(center) {
            continue;
        }
        let mut poly = left.clone();
        poly.extend(right.iter().rev());
        let fill = if route.contains(&rb) { ROUTE } else { LANE };
        if connector.is_none() {
            area.draw(&Polygon::new(view.pts(&poly), fill.filled())).map_err(e)?;
            area.draw(&PathElement::new(view.pts(left), BOUNDARY.stroke_width(1))).map_err(e)?;
            area.draw(&PathElement::new(view.pts(right), BOUNDARY.stroke_width(1))).map_err(e)?;
        }
        let light = connector
            .and_then(|id| frame.lights.iter().find(|(c, _)| *c == id))
            .and_then(|(_, s)| light_colour(*s));
        centerlines.push((center.clone(), light));
    }
    for cw in &map.crosswalks {
        if view.visible(&cw.polygon) {
            area.draw(&Polygon::new(view.pts(&cw.polygon), CROSSWALK.filled())).map_err(e)?;
            let mut ring = cw.polygon.clone();
            if let Some(first) = ring.first().copied() {
                ring.push(first);
            }
            area.draw(&PathElement::new(view.pts(&ring), CENTERLINE.stroke_width(1))).map_err(e)?;
        }
    }
    for (center, light) in &centerlines {
        let style = match light {
            Some(c) => c.stroke_width(3),
            None => CENTERLINE.stroke_width(1),
        };
        area.draw(&PathElement::new(view.pts(center), style)).map_err(e)?;
    }
    for c in &map.lane_connectors {
        let Some(colour) =
            frame.lights.iter().find(|(id, _)| *id == c.id).and_then(|(_, s)| light_colour(*s))
        else {
            continue;
        };
        for sl in map.stop_lines.iter().filter(|s| c.stop_lines.contains(&s.id)) {
            area.draw(&Polygon::new(view.pts(&sl.polygon), colour.filled())).map_err(e)?;
        }
    }
    if expert_path.len() > 1 {
        area.draw(&PathElement::new(view.pts(expert_path), EXPERT.mix(0.6).stroke_width(2)))
            .map_err(e)?;
    }
    for a in &frame.agents {
        let corners = box_corners(a.pose, a.length, a.width);
        if !view.visible(&corners) {
            continue;
        }
        let colour = agent_colour(a.agent_type);
        area.draw(&Polygon::new(view.pts(&corners), colour.filled())).map_err(e)?;
        let nose = a.pose.forward(a.length / 2.0).point();
        area.draw(&PathElement::new(view.pts(&[a.pose.point(), nose]), WHITE.stroke_width(2)))
            .map_err(e)?;
    }
    if let Some(traj) = frame.step.and_then(|s| s.trajectory.as_ref()) {
        let colour = frame
            .step
            .and_then(|s| s.expert_index)
            .map_or(PLAN, |i| EXPERT_COLOURS[i as usize % EXPERT_COLOURS.len()]);
        let pts: Vec<Point> = traj.points.iter().map(|p| p.pose.point()).collect();
        area.draw(&PathElement::new(view.pts(&pts), colour.stroke_width(3))).map_err(e)?;
    }
    let ego_box = veh.footprint(frame.ego);
    area.draw(&Polygon::new(view.pts(&ego_box), EGO.filled())).map_err(e)?;
    let nose = frame.ego.forward(veh.front_length).point();
    area.draw(&PathElement::new(view.pts(&[frame.ego.point(), nose]), WHITE.stroke_width(2)))
        .map_err(e)?;
    Ok(())
}

fn frame_at<'a>(
    scenario: &Scenario,
    log: Option<&'a SimLog>,
    iteration: usize,
) -> Result<Frame<'a>, ReportError> {
    match log {
        Some(l) => {
            let step = l.steps.get(iteration).ok_or_else(|| {
                ReportError::Invalid(format!(
                    "iteration {iteration} is beyond the {} simulated steps of {}",
                    l.steps.len(),
                    l.scenario_id
                ))
            })?;
            Ok(Frame {
                ego: step.ego.pose,
                agents: step.agents.clone(),
                lights: step.traffic_lights.clone(),
                step: Some(step),
            })
        }
        None => {
            let k = scenario.log_index(iteration);
            let ego = scenario.ego.get(k).ok_or_else(|| {
                ReportError::Invalid(format!(
                    "iteration {iteration} is beyond the {} iterations of {}",
                    scenario.num_iterations(),
                    scenario.id
                ))
            })?;
            let agents = scenario.observed_at(k);
            Ok(Frame { ego: ego.pose, agents, lights: scenario.lights_at(k), step: None })
        }
    }
}

fn expert_path(scenario: &Scenario) -> Vec<Point> {
    scenario.ego[scenario.t0_index.min(scenario.ego.len())..]
        .iter()
        .map(|e| e.pose.point())
        .collect()
}

/// Renders the scenario (or the simulation in `log`) at `t_s` seconds after t0 into a PNG.
pub fn render_png(
    scenario: &Scenario,
    log: Option<&SimLog>,
    t_s: f64,
    out: &Path,
    opts: &RenderOptions,
) -> Result<(), ReportError> {
    if !t_s.is_finite() || t_s < 0.0 {
        return Err(ReportError::Invalid(format!("time {t_s} s is not a time after t0")));
    }
    let iteration = (t_s * 10.0).round() as usize;
    let frame = frame_at(scenario, log, iteration)?;
    let area = BitMapBackend::new(out, (opts.width_px, opts.height_px)).into_drawing_area();
    draw_frame(&area, scenario, &frame, &expert_path(scenario), opts).map_err(draw_err(out))?;
    area.present().map_err(|e| draw_err(out)(e.to_string()))
}

/// Renders the whole run (every `stride`-th iteration) as an animated GIF.
pub fn render_gif(
    scenario: &Scenario,
    log: Option<&SimLog>,
    out: &Path,
    opts: &RenderOptions,
) -> Result<(), ReportError> {
    let n = match log {
        Some(l) => l.steps.len(),
        None => scenario.num_iterations(),
    };
    let area = BitMapBackend::gif(out, (opts.width_px, opts.height_px), opts.frame_delay_ms)
        .map_err(|e| draw_err(out)(e.to_string()))?
        .into_drawing_area();
    let path = expert_path(scenario);
    for it in (0..n).step_by(opts.stride.max(1)) {
        let frame = frame_at(scenario, log, it)?;
        draw_frame(&area, scenario, &frame, &path, opts).map_err(draw_err(out))?;
        area.present().map_err(|e| draw_err(out)(e.to_string()))?;
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use soe_scenario::builder;

    fn pixel(path: &Path, x: u32, y: u32) -> [u8; 3] {
        let decoder =
            png::Decoder::new(std::io::BufReader::new(std::fs::File::open(path).unwrap()));
        let mut reader = decoder.read_info().unwrap();
        let mut buf = vec![0; reader.output_buffer_size()];
        let info = reader.next_frame(&mut buf).unwrap();
        let bpp = info.color_type.samples();
        let i = (y as usize * info.width as usize + x as usize) * bpp;
        [buf[i], buf[i + 1], buf[i + 2]]
    }

    #[test]
    fn png_shows_the_ego_at_the_centre_and_the_lead_ahead() {
        let s = builder::straight_road_scenario();
        let dir = std::env::temp_dir().join(format!("soe-render-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let out = dir.join("t0.png");
        let opts = RenderOptions::default();
        render_png(&s, None, 0.0, &out, &opts).unwrap();
        // The view is centred on the ego's box centre: just beside its heading tick, ego blue.
        assert_eq!(pixel(&out, 400, 405), [EGO.0, EGO.1, EGO.2]);
        // The lead vehicle's centre is 30 m ahead of the ego's rear axle (+x is right).
        let lead_dx =
            (s.agents[0].states[s.t0_index].unwrap().x - s.ego[s.t0_index].pose.x - 1.461)
                * opts.px_per_m;
        let c = agent_colour(AgentType::Vehicle);
        assert_eq!(pixel(&out, (400.0 + lead_dx).round() as u32, 405), [c.0, c.1, c.2]);
        // Far off the road: background.
        assert_eq!(pixel(&out, 400, 20), [BACKGROUND.0, BACKGROUND.1, BACKGROUND.2]);
        let gif = dir.join("run.gif");
        render_gif(&s, None, &gif, &RenderOptions { stride: 30, ..opts }).unwrap();
        let bytes = std::fs::read(&gif).unwrap();
        assert!(bytes.starts_with(b"GIF89a") && bytes.len() > 1000);
        assert!(
            render_png(&s, None, 99.0, &out, &opts).is_err(),
            "a time past the scenario must be refused"
        );
        std::fs::remove_dir_all(&dir).ok();
    }
}
