//! Bird's-eye renders: lanes, connectors (coloured by their light), crosswalks, stop lines,
//! agents, the ego, its planned trajectory (coloured by the expert that planned it) and the
//! expert's logged path, centred on the ego. PNG for one time, GIF for the whole run.
//!
//! People find bugs by looking, so the palette keeps every layer distinguishable in print.

use crate::ReportError;
use crate::clip::{Rect, clip_polygon, clip_polyline};
use crate::glyphs;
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
    fn px_f(&self, p: Point) -> (f64, f64) {
        let x = (p.x - self.center.x) * self.px_per_m + self.w / 2.0;
        let y = self.h / 2.0 - (p.y - self.center.y) * self.px_per_m;
        (x, y)
    }
    /// The image rectangle with a little slack, so strokes end outside the edge.
    fn rect(&self) -> Rect {
        Rect { x0: -3.0, y0: -3.0, x1: self.w + 3.0, y1: self.h + 3.0 }
    }
    /// A polygon clipped to the image, in pixels (None when nothing of it shows).
    fn poly(&self, pts: &[Point]) -> Option<Vec<(i32, i32)>> {
        let f: Vec<(f64, f64)> = pts.iter().map(|p| self.px_f(*p)).collect();
        let c = clip_polygon(&f, &self.rect());
        (c.len() >= 3)
            .then(|| c.iter().map(|&(x, y)| (x.round() as i32, y.round() as i32)).collect())
    }
    /// The visible runs of a polyline, in pixels.
    fn lines(&self, pts: &[Point]) -> Vec<Vec<(i32, i32)>> {
        let f: Vec<(f64, f64)> = pts.iter().map(|p| self.px_f(*p)).collect();
        clip_polyline(&f, &self.rect())
            .into_iter()
            .map(|run| run.iter().map(|&(x, y)| (x.round() as i32, y.round() as i32)).collect())
            .collect()
    }
}

fn fill<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    view: &View,
    pts: &[Point],
    colour: impl Into<ShapeStyle>,
) -> Result<(), String> {
    match view.poly(pts) {
        Some(px) => area.draw(&Polygon::new(px, colour)).map_err(|e| e.to_string()),
        None => Ok(()),
    }
}

fn stroke<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    view: &View,
    pts: &[Point],
    style: ShapeStyle,
) -> Result<(), String> {
    for run in view.lines(pts) {
        area.draw(&PathElement::new(run, style)).map_err(|e| e.to_string())?;
    }
    Ok(())
}

/// The legend, bottom left: what each colour means (lights only where a light shows).
fn draw_legend<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    opts: &RenderOptions,
    lights: bool,
    planned: bool,
) -> Result<(), String> {
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    enum Key {
        Box(RGBColor),
        Line(RGBColor, u32),
    }
    let mut items = vec![
        ("EGO", Key::Box(EGO)),
        ("VEHICLE", Key::Box(agent_colour(AgentType::Vehicle))),
        ("PEDESTRIAN", Key::Box(agent_colour(AgentType::Pedestrian))),
        ("BICYCLE", Key::Box(agent_colour(AgentType::Bicycle))),
        ("ROUTE", Key::Box(ROUTE)),
        ("EXPERT LOG", Key::Line(EXPERT, 2)),
    ];
    if planned {
        items.push(("PLAN", Key::Line(PLAN, 3)));
    }
    if lights {
        items.push(("GREEN", Key::Line(RGBColor(26, 150, 65), 4)));
        items.push(("YELLOW", Key::Line(RGBColor(240, 180, 0), 4)));
        items.push(("RED", Key::Line(RGBColor(215, 25, 28), 4)));
    }
    let scale = if opts.width_px >= 600 { 2 } else { 1 };
    let row = 10 * scale + 4;
    let width = 28 + glyphs::text_width("PEDESTRIAN", scale) + 12;
    let height = items.len() as i32 * row + 10;
    let (x0, y0) = (8, opts.height_px as i32 - height - 8);
    area.draw(&Rectangle::new([(x0, y0), (x0 + width, y0 + height)], WHITE.mix(0.88).filled()))
        .map_err(e)?;
    area.draw(&Rectangle::new([(x0, y0), (x0 + width, y0 + height)], CENTERLINE.stroke_width(1)))
        .map_err(e)?;
    for (i, (label, key)) in items.iter().enumerate() {
        let y = y0 + 6 + i as i32 * row;
        let mid = y + 7 * scale / 2;
        match key {
            Key::Box(c) => area
                .draw(&Rectangle::new([(x0 + 6, y), (x0 + 22, y + 7 * scale)], c.filled()))
                .map_err(e)?,
            Key::Line(c, w) => area
                .draw(&PathElement::new(vec![(x0 + 5, mid), (x0 + 23, mid)], c.stroke_width(*w)))
                .map_err(e)?,
        }
        for (px, py) in glyphs::text_pixels(label, x0 + 28, y, scale) {
            area.draw(&Rectangle::new([(px, py), (px + scale, py + scale)], BLACK.filled()))
                .map_err(e)?;
        }
    }
    Ok(())
}

/// One frame's dynamic content.
struct Frame<'a> {
    ego: Pose,
    /// The ego's geometry: the SimLog's vehicle, or the scenario's recorded one.
    vehicle: VehicleParameters,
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
    legend: bool,
) -> Result<(), String> {
    let veh = frame.vehicle;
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
        fill(area, &view, poly, DRIVABLE.filled())?;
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
        let mut poly = left.clone();
        poly.extend(right.iter().rev());
        let fill = if route.contains(&rb) { ROUTE } else { LANE };
        if connector.is_none() {
            self::fill(area, &view, &poly, fill.filled())?;
            stroke(area, &view, left, BOUNDARY.stroke_width(1))?;
            stroke(area, &view, right, BOUNDARY.stroke_width(1))?;
        }
        let light = connector
            .and_then(|id| frame.lights.iter().find(|(c, _)| *c == id))
            .and_then(|(_, s)| light_colour(*s));
        centerlines.push((center.clone(), light));
    }
    for cw in &map.crosswalks {
        fill(area, &view, &cw.polygon, CROSSWALK.filled())?;
        let mut ring = cw.polygon.clone();
        if let Some(first) = ring.first().copied() {
            ring.push(first);
        }
        stroke(area, &view, &ring, CENTERLINE.stroke_width(1))?;
    }
    for (center, light) in &centerlines {
        let style = match light {
            Some(c) => c.stroke_width(3),
            None => CENTERLINE.stroke_width(1),
        };
        stroke(area, &view, center, style)?;
    }
    for c in &map.lane_connectors {
        let Some(colour) =
            frame.lights.iter().find(|(id, _)| *id == c.id).and_then(|(_, s)| light_colour(*s))
        else {
            continue;
        };
        for sl in map.stop_lines.iter().filter(|s| c.stop_lines.contains(&s.id)) {
            fill(area, &view, &sl.polygon, colour.filled())?;
        }
    }
    if expert_path.len() > 1 {
        stroke(area, &view, expert_path, EXPERT.mix(0.6).stroke_width(2))?;
    }
    for a in &frame.agents {
        let corners = box_corners(a.pose, a.length, a.width);
        let colour = agent_colour(a.agent_type);
        fill(area, &view, &corners, colour.filled())?;
        let nose = a.pose.forward(a.length / 2.0).point();
        stroke(area, &view, &[a.pose.point(), nose], WHITE.stroke_width(2))?;
    }
    if let Some(traj) = frame.step.and_then(|s| s.trajectory.as_ref()) {
        let colour = frame
            .step
            .and_then(|s| s.expert_index)
            .map_or(PLAN, |i| EXPERT_COLOURS[i as usize % EXPERT_COLOURS.len()]);
        let pts: Vec<Point> = traj.points.iter().map(|p| p.pose.point()).collect();
        stroke(area, &view, &pts, colour.stroke_width(3))?;
    }
    let ego_box = veh.footprint(frame.ego);
    fill(area, &view, &ego_box, EGO.filled())?;
    let nose = frame.ego.forward(veh.front_length).point();
    stroke(area, &view, &[frame.ego.point(), nose], WHITE.stroke_width(2))?;
    let lit = frame.lights.iter().any(|(_, s)| light_colour(*s).is_some());
    let planned = frame.step.is_some_and(|s| s.trajectory.is_some());
    if legend { draw_legend(area, opts, lit, planned) } else { Ok(()) }
}

/// Draws step `iteration` of `log` (its last step when the run ended earlier) into `area`,
/// `opts` giving the area's size and scale, without the legend: the report's animation
/// panels are too small for one and the page carries it.
pub(crate) fn draw_log_step<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    scenario: &Scenario,
    log: &SimLog,
    iteration: usize,
    expert_path: &[Point],
    opts: &RenderOptions,
) -> Result<(), String> {
    let Some(step) = log.steps.get(iteration).or(log.steps.last()) else {
        return Err(format!("{} has no simulated step", log.scenario_id));
    };
    let frame = Frame {
        ego: step.ego.pose,
        vehicle: log.vehicle,
        agents: step.agents.clone(),
        lights: step.traffic_lights.clone(),
        step: Some(step),
    };
    draw_frame(area, scenario, &frame, expert_path, opts, false)
}

/// Writes `text` (capitals, '-' and '/') at `(x, y)` in the built-in font.
pub(crate) fn draw_label<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    text: &str,
    x: i32,
    y: i32,
    scale: i32,
    colour: RGBColor,
) -> Result<(), String> {
    let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
    let w = glyphs::text_width(text, scale);
    area.draw(&Rectangle::new(
        [(x - 3, y - 3), (x + w + 3, y + 7 * scale + 3)],
        WHITE.mix(0.85).filled(),
    ))
    .map_err(e)?;
    for (px, py) in glyphs::text_pixels(text, x, y, scale) {
        area.draw(&Rectangle::new([(px, py), (px + scale, py + scale)], colour.filled()))
            .map_err(e)?;
    }
    Ok(())
}

/// Planned-trajectory colour of expert `i` (SoE), as the renders draw it, for the page's key.
pub fn expert_colour(i: Option<u8>) -> (u8, u8, u8) {
    let c = i.map_or(PLAN, |i| EXPERT_COLOURS[i as usize % EXPERT_COLOURS.len()]);
    (c.0, c.1, c.2)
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
                vehicle: l.vehicle,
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
            Ok(Frame {
                ego: ego.pose,
                vehicle: scenario.ego_vehicle_parameters(),
                agents,
                lights: scenario.lights_at(k),
                step: None,
            })
        }
    }
}

/// The expert log's path from t0, drawn under every frame.
pub(crate) fn expert_path(scenario: &Scenario) -> Vec<Point> {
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
    draw_frame(&area, scenario, &frame, &expert_path(scenario), opts, true)
        .map_err(draw_err(out))?;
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
        draw_frame(&area, scenario, &frame, &path, opts, true).map_err(draw_err(out))?;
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

    #[test]
    fn shapes_far_outside_the_view_leave_no_trace_and_the_legend_shows() {
        let mut s = builder::straight_road_scenario();
        let e = s.ego[s.t0_index].pose.point();
        // A sliver that starts in view and runs kilometres out, and one wholly outside.
        s.map.drivable_area.push(vec![
            Point::new(e.x - 20.0, e.y + 30.0),
            Point::new(e.x + 5e4, e.y + 30.5),
            Point::new(e.x + 5e4, e.y + 31.0),
        ]);
        s.map.drivable_area.push(vec![
            Point::new(e.x - 9e5, e.y - 9e5),
            Point::new(e.x - 8e5, e.y - 9e5),
            Point::new(e.x - 8e5, e.y - 8e5),
        ]);
        let dir = std::env::temp_dir().join(format!("soe-render-clip-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let out = dir.join("clip.png");
        let opts = RenderOptions::default();
        render_png(&s, None, 0.0, &out, &opts).unwrap();
        let bg = [BACKGROUND.0, BACKGROUND.1, BACKGROUND.2];
        // The corners away from the road and the legend stay background.
        assert_eq!(pixel(&out, 2, 2), bg);
        assert_eq!(pixel(&out, 797, 2), bg);
        assert_eq!(pixel(&out, 797, 797), bg);
        // The sliver shows where it is in view (30 m above the ego centre is 240 px up).
        let d = [DRIVABLE.0, DRIVABLE.1, DRIVABLE.2];
        let y = (400.0 - 30.3 * opts.px_per_m).round() as u32;
        assert!((y - 3..=y + 3).any(|yy| pixel(&out, 600, yy) == d));
        // The legend, bottom left: its ego key is ego blue.
        let legend =
            (8..200).any(|x| (600..792).any(|y| pixel(&out, x, y) == [EGO.0, EGO.1, EGO.2]));
        assert!(legend, "no legend key in the bottom-left corner");
        std::fs::remove_dir_all(&dir).ok();
    }
}
