//! CommonRoad XML (2020a): lanelets with left/right bounds, successors, adjacency, speed-limit
//! signs, traffic lights with cycles, intersections; dynamic obstacles with trajectories.
//!
//! CommonRoad scenarios recorded from traffic (NGSIM) have no ego trajectory, only a planning
//! problem. The expert ego is then chosen by [`choose_ego`]: among the cars observed at every
//! time step, the one that travels farthest (ties: the lowest id). It leaves the agent list.
//! Obstacle positions are shape centres; the ego is converted to the Pacifica's rear axle.

use crate::assemble::{RawLog, assemble, ego_from_centre};
use crate::error::ImportError;
use crate::mapbuild::{RawLane, RawMap, build_map};
use roxmltree::{Document, Node};
use soe_scenario::{
    AgentState, AgentTrack, AgentType, LOG_INTERVAL_US, LightStatus, Point, Pose, Scenario,
    StopLineType, TurnType,
};
use std::collections::{BTreeMap, HashMap};
use std::path::Path;

/// Last time step read (100 000 steps: 2.8 h at 10 Hz).
const MAX_STEP: i64 = 99_999;

/// Sign ids whose first value is a speed limit in m/s (US, German and generic codes).
const SPEED_LIMIT_SIGNS: [&str; 3] = ["R2-1", "274", "MAX_SPEED"];

struct Ctx<'a, 'i> {
    file: &'a Path,
    doc: &'a Document<'i>,
}

impl Ctx<'_, '_> {
    fn place(&self, n: Node<'_, '_>, what: &str) -> String {
        let pos = self.doc.text_pos_at(n.range().start);
        format!("line {}: <{}> {what}", pos.row, n.tag_name().name())
    }
    fn child<'a, 'i>(&self, n: Node<'a, 'i>, name: &str) -> Result<Node<'a, 'i>, ImportError> {
        n.children().find(|c| c.has_tag_name(name)).ok_or_else(|| ImportError::Missing {
            file: self.file.to_path_buf(),
            what: "element",
            name: format!("{} in {}", name, self.place(n, "")),
        })
    }
    fn path<'a, 'i>(&self, n: Node<'a, 'i>, path: &[&str]) -> Result<Node<'a, 'i>, ImportError> {
        path.iter().try_fold(n, |n, p| self.child(n, p))
    }
    fn num(&self, n: Node<'_, '_>, path: &[&str]) -> Result<f64, ImportError> {
        let e = self.path(n, path)?;
        let t = e.text().unwrap_or("").trim();
        let v = t.parse::<f64>().map_err(|_| ImportError::WrongType {
            file: self.file.to_path_buf(),
            place: self.place(e, ""),
            expected: "a number",
            found: format!("{t:?}"),
        })?;
        ImportError::finite(self.file, || self.place(e, ""), v)
    }
    /// A whole number in `range` (time steps, durations, offsets).
    fn int(
        &self,
        n: Node<'_, '_>,
        path: &[&str],
        range: std::ops::RangeInclusive<i64>,
    ) -> Result<i64, ImportError> {
        let v = self.num(n, path)?.round();
        if !(*range.start() as f64..=*range.end() as f64).contains(&v) {
            let e = self.path(n, path)?;
            return Err(ImportError::content(
                self.file,
                self.place(e, ""),
                format!("{v} is out of {}..={}", range.start(), range.end()),
            ));
        }
        Ok(v as i64)
    }
    fn id_attr(&self, n: Node<'_, '_>, attr: &str) -> Result<u64, ImportError> {
        let v = n.attribute(attr).unwrap_or("");
        v.parse().map_err(|_| ImportError::WrongType {
            file: self.file.to_path_buf(),
            place: self.place(n, &format!("attribute `{attr}`")),
            expected: "an integer id",
            found: format!("{v:?}"),
        })
    }
    fn refs(&self, n: Node<'_, '_>, tag: &str) -> Result<Vec<u64>, ImportError> {
        n.children().filter(|c| c.has_tag_name(tag)).map(|c| self.id_attr(c, "ref")).collect()
    }
    fn points(&self, n: Node<'_, '_>) -> Result<Vec<Point>, ImportError> {
        n.children()
            .filter(|c| c.has_tag_name("point"))
            .map(|p| Ok(Point::new(self.num(p, &["x"])?, self.num(p, &["y"])?)))
            .collect()
    }
}

/// A light's status at a time step from its cycle (commonroad-io's rule: the cycle position
/// is `(step - timeOffset) mod cycle length`).
fn light_at(cycle: &[(i64, LightStatus)], offset: i64, step: i64) -> LightStatus {
    let total: i64 = cycle.iter().map(|c| c.0).sum();
    if total <= 0 {
        return LightStatus::Unknown;
    }
    let mut t = (step - offset).rem_euclid(total);
    for &(d, s) in cycle {
        if t < d {
            return s;
        }
        t -= d;
    }
    LightStatus::Unknown
}

fn light_status(color: &str) -> LightStatus {
    match color {
        "green" => LightStatus::Green,
        "yellow" => LightStatus::Yellow,
        // red-yellow announces green but still forbids entry
        "red" | "redYellow" => LightStatus::Red,
        _ => LightStatus::Unknown,
    }
}

fn agent_type(t: &str) -> AgentType {
    match t {
        "car" | "truck" | "bus" | "priorityVehicle" | "parkedVehicle" | "taxi" | "train" => {
            AgentType::Vehicle
        }
        "bicycle" | "motorcycle" => AgentType::Bicycle,
        "pedestrian" => AgentType::Pedestrian,
        _ => AgentType::GenericObject,
    }
}

/// One obstacle: id, type name, size, and its (time step, centre pose, speed) states.
struct Obstacle {
    id: u64,
    kind: String,
    length: f64,
    width: f64,
    states: Vec<(i64, Pose, f64)>,
}

fn read_obstacle(c: &Ctx<'_, '_>, o: Node<'_, '_>) -> Result<Obstacle, ImportError> {
    let id = c.id_attr(o, "id")?;
    let kind = c.child(o, "type")?.text().unwrap_or("").trim().to_string();
    let shape = c.child(o, "shape")?;
    let (length, width) = if let Some(r) = shape.children().find(|n| n.has_tag_name("rectangle")) {
        (c.num(r, &["length"])?, c.num(r, &["width"])?)
    } else {
        let r = 2.0 * c.num(shape, &["circle", "radius"])?;
        (r, r)
    };
    let state = |s: Node<'_, '_>| -> Result<(i64, Pose, f64), ImportError> {
        let t = c.int(s, &["time", "exact"], 0..=MAX_STEP)?;
        let x = c.num(s, &["position", "point", "x"])?;
        let y = c.num(s, &["position", "point", "y"])?;
        let h = c.num(s, &["orientation", "exact"])?;
        let v = s
            .children()
            .find(|n| n.has_tag_name("velocity"))
            .map_or(Ok(0.0), |_| c.num(s, &["velocity", "exact"]))?;
        Ok((t, Pose::new(x, y, h), v))
    };
    let mut states = vec![state(c.child(o, "initialState")?)?];
    if let Some(tr) = o.children().find(|n| n.has_tag_name("trajectory")) {
        for s in tr.children().filter(|n| n.has_tag_name("state")) {
            let st = state(s)?;
            let previous = states.last().map_or(-1, |p| p.0);
            if st.0 <= previous {
                return Err(ImportError::NonMonotonicTime {
                    file: c.file.to_path_buf(),
                    place: format!("obstacle {id}, {}", c.place(s, "")),
                    previous,
                    time: st.0,
                });
            }
            states.push(st);
        }
    }
    Ok(Obstacle { id, kind, length, width, states })
}

/// The expert ego rule: cars observed at every step `0..steps`, the farthest-travelling first,
/// ties to the lowest id. Returns its index in `obs`.
pub fn choose_ego(obs: &[(u64, &str, Vec<Option<Point>>)]) -> Option<usize> {
    let mut best: Option<(usize, f64)> = None;
    for (i, (_, kind, pts)) in obs.iter().enumerate() {
        if *kind != "car" || pts.iter().any(Option::is_none) {
            continue;
        }
        let d: f64 = pts.windows(2).filter_map(|w| Some(w[0]?.distance(w[1]?))).sum();
        if best.is_none_or(|(_, bd)| d > bd) {
            best = Some((i, d));
        }
    }
    best.map(|b| b.0)
}

/// Imports one CommonRoad scenario file.
pub fn import_commonroad(file: &Path) -> Result<Scenario, ImportError> {
    let text = ImportError::read_text(file)?;
    let doc = Document::parse(&text).map_err(|e| ImportError::Malformed {
        file: file.to_path_buf(),
        format: "XML",
        place: e.pos().to_string(),
        reason: e.to_string(),
    })?;
    let c = Ctx { file, doc: &doc };
    let root = doc.root_element();
    let dt = root.attribute("timeStepSize").unwrap_or("0.1");
    if dt.parse::<f64>().ok().is_none_or(|v| (v - 0.1).abs() > 1e-9) {
        return Err(ImportError::content(
            file,
            "commonRoad@timeStepSize",
            format!("{dt} s: only 0.1 s logs are read"),
        ));
    }
    let name = root.attribute("benchmarkID").unwrap_or("commonroad").to_string();
    let mut obstacles = Vec::new();
    let mut ids = std::collections::HashSet::new();
    for o in root
        .children()
        .filter(|n| n.has_tag_name("dynamicObstacle") || n.has_tag_name("staticObstacle"))
    {
        let ob = read_obstacle(&c, o)?;
        if !ids.insert(ob.id) {
            return Err(ImportError::DuplicateId {
                file: file.to_path_buf(),
                place: c.place(o, "attribute `id`"),
                id: ob.id.to_string(),
            });
        }
        obstacles.push((o.has_tag_name("staticObstacle"), ob));
    }
    // Time steps are in 0..=MAX_STEP (checked as read).
    let steps =
        obstacles.iter().flat_map(|(_, o)| o.states.iter().map(|s| s.0)).max().unwrap_or(0) + 1;
    if steps < 2 {
        return Err(ImportError::content(
            file,
            "obstacle time steps",
            format!("{steps} step: at least 2 are needed"),
        ));
    }
    let n = steps as usize;
    ImportError::check_cells(file, "obstacles x time steps", obstacles.len(), n)?;
    let grid = |o: &Obstacle, fill: bool| -> Vec<Option<(Pose, f64)>> {
        let mut g = vec![None; n];
        for &(t, p, v) in &o.states {
            g[t as usize] = Some((p, v));
        }
        if fill {
            g = vec![Some((o.states[0].1, 0.0)); n];
        }
        g
    };
    let grids: Vec<Vec<Option<(Pose, f64)>>> =
        obstacles.iter().map(|(st, o)| grid(o, *st)).collect();
    let cand: Vec<(u64, &str, Vec<Option<Point>>)> = obstacles
        .iter()
        .zip(&grids)
        .map(|((st, o), g)| {
            (
                o.id,
                if *st { "" } else { o.kind.as_str() },
                g.iter().map(|s| s.map(|s| s.0.point())).collect(),
            )
        })
        .collect();
    let Some(ego_i) = choose_ego(&cand) else {
        return Err(ImportError::content(
            file,
            "dynamicObstacle",
            "no car is observed at every time step: no expert ego",
        ));
    };
    let timestamps_us: Vec<i64> = (0..steps).map(|k| k * LOG_INTERVAL_US).collect();
    let centre: Vec<Pose> = grids[ego_i].iter().flatten().map(|s| s.0).collect();
    let vel: Vec<Point> = grids[ego_i].iter().flatten().map(|s| s.0.direction() * s.1).collect();
    let (ego, ego_velocity) = ego_from_centre(&centre, &vel, &timestamps_us, &crate::EGO);
    let mut agents = Vec::new();
    for (i, ((_, o), g)) in obstacles.iter().zip(&grids).enumerate() {
        if i == ego_i {
            continue;
        }
        let id = u32::try_from(o.id).map_err(|_| {
            ImportError::content(file, format!("obstacle {}", o.id), "id does not fit in 32 bits")
        })?;
        // Global velocity from the recorded speed along the orientation.
        let states = g
            .iter()
            .map(|s| {
                s.map(|(p, v)| AgentState {
                    x: p.x,
                    y: p.y,
                    heading: p.heading,
                    vx: v * p.heading.cos(),
                    vy: v * p.heading.sin(),
                })
            })
            .collect();
        agents.push(AgentTrack {
            id,
            agent_type: agent_type(&o.kind),
            length: o.length,
            width: o.width,
            height: 1.5,
            states,
        });
    }
    let map = read_map(&c, root, n, &name)?;
    let built = build_map(file, map)?;
    let raw = RawLog {
        id: format!("commonroad_{name}"),
        timestamps_us,
        ego,
        ego_velocity: Some(ego_velocity),
        agents,
        lights: built.lights,
    };
    assemble(file, file, raw, built.map)
}

fn read_map(
    c: &Ctx<'_, '_>,
    root: Node<'_, '_>,
    steps: usize,
    name: &str,
) -> Result<RawMap, ImportError> {
    let mut limits: HashMap<u64, f64> = HashMap::new();
    for s in root.children().filter(|n| n.has_tag_name("trafficSign")) {
        let id = c.id_attr(s, "id")?;
        for e in s.children().filter(|n| n.has_tag_name("trafficSignElement")) {
            let code = c.child(e, "trafficSignID")?.text().unwrap_or("").trim();
            if SPEED_LIMIT_SIGNS.contains(&code) {
                limits.insert(id, c.num(e, &["additionalValue"])?);
            }
        }
    }
    let mut lights: HashMap<u64, Vec<LightStatus>> = HashMap::new();
    for l in root.children().filter(|n| n.has_tag_name("trafficLight")) {
        let id = c.id_attr(l, "id")?;
        let cyc = c.child(l, "cycle")?;
        let mut cycle = Vec::new();
        for e in cyc.children().filter(|n| n.has_tag_name("cycleElement")) {
            let color = c.child(e, "color")?.text().unwrap_or("").trim();
            cycle.push((c.int(e, &["duration"], 0..=MAX_STEP)?, light_status(color)));
        }
        let offset = cyc
            .children()
            .find(|n| n.has_tag_name("timeOffset"))
            .map_or(Ok(0), |_| c.int(cyc, &["timeOffset"], -MAX_STEP..=MAX_STEP))?;
        let active = l
            .children()
            .find(|n| n.has_tag_name("active"))
            .and_then(|a| a.text())
            .is_none_or(|t| t.trim() != "false");
        let states = (0..steps as i64)
            .map(|k| if active { light_at(&cycle, offset, k) } else { LightStatus::Unknown })
            .collect();
        lights.insert(id, states);
    }
    // Connectors: the successors an intersection lists for its incomings, with their turn.
    let mut turns: HashMap<u64, TurnType> = HashMap::new();
    for i in root.children().filter(|n| n.has_tag_name("intersection")) {
        for inc in i.children().filter(|n| n.has_tag_name("incoming")) {
            for (tag, t) in [
                ("successorsRight", TurnType::Right),
                ("successorsStraight", TurnType::Straight),
                ("successorsLeft", TurnType::Left),
            ] {
                for r in c.refs(inc, tag)? {
                    turns.insert(r, t);
                }
            }
        }
    }
    let mut lanes = Vec::new();
    let mut light_of: HashMap<u64, u64> = HashMap::new();
    for l in root.children().filter(|n| n.has_tag_name("lanelet")) {
        let id = c.id_attr(l, "id")?;
        let side = |tag: &str| -> Result<Option<u64>, ImportError> {
            match l.children().find(|n| n.has_tag_name(tag)) {
                Some(a) if a.attribute("drivingDir") == Some("same") => {
                    Ok(Some(c.id_attr(a, "ref")?))
                }
                _ => Ok(None),
            }
        };
        let speed_limit = c
            .refs(l, "trafficSignRef")?
            .iter()
            .filter_map(|s| limits.get(s).copied())
            .reduce(f64::min);
        let stop = l.children().find(|n| n.has_tag_name("stopLine"));
        let mut light_refs = c.refs(l, "trafficLightRef")?;
        if let Some(s) = stop {
            light_refs.extend(c.refs(s, "trafficLightRef")?);
        }
        for r in &light_refs {
            if !lights.contains_key(r) {
                return Err(ImportError::content(
                    c.file,
                    c.place(l, ""),
                    format!("unknown traffic light {r}"),
                ));
            }
        }
        if let Some(&r) = light_refs.first() {
            light_of.insert(id, r);
        }
        lanes.push(RawLane {
            id,
            left: c.points(c.child(l, "leftBound")?)?,
            right: c.points(c.child(l, "rightBound")?)?,
            centre: None,
            connector: turns.contains_key(&id),
            turn: turns.get(&id).copied().unwrap_or_default(),
            successors: c.refs(l, "successor")?,
            predecessors: c.refs(l, "predecessor")?,
            left_neighbor: side("adjacentLeft")?,
            right_neighbor: side("adjacentRight")?,
            speed_limit,
            stop_line_at_end: stop.map(|_| {
                if light_refs.is_empty() {
                    StopLineType::StopSign
                } else {
                    StopLineType::TrafficLight
                }
            }),
            light: None,
        });
    }
    // A light guards the connectors entered from the lanelet that references it.
    let by_id: BTreeMap<u64, usize> = lanes.iter().enumerate().map(|(i, l)| (l.id, i)).collect();
    for i in 0..lanes.len() {
        let Some(&light) = light_of.get(&lanes[i].id) else { continue };
        let targets: Vec<u64> =
            if lanes[i].connector { vec![lanes[i].id] } else { lanes[i].successors.clone() };
        for t in targets {
            if let Some(&j) = by_id.get(&t)
                && lanes[j].connector
                && lanes[j].light.is_none()
            {
                lanes[j].light = lights.get(&light).cloned();
            }
        }
    }
    Ok(RawMap {
        name: name.to_string(),
        lanes,
        crosswalks: Vec::new(),
        drivable: Vec::new(),
        strict_refs: true,
    })
}
