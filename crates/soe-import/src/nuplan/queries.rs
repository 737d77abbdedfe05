//! The devkit's per-frame queries on a list of frames: the ego state
//! (`get_ego_state_for_lidarpc_token_from_db`), the tracked objects
//! (`get_tracked_objects_for_lidarpc_token_from_db`), the light statuses
//! (`get_traffic_light_status_for_lidarpc_token_from_db`) and the scene's goal and route
//! (`get_mission_goal_for_sensor_data_token_from_db`, `get_roadblock_ids_for_lidarpc_token_from_db`).

use super::db::{Frame, LogDb, hex, quaternion_yaw};
use super::values::{category_type, light_status, parse_roadblock_ids};
use crate::error::ImportError;
use soe_scenario::{AgentState, AgentType, EgoState, LightStatus, Pose};
use std::collections::HashMap;

/// One `lidar_box` row with its track's category.
#[derive(Debug, Clone, PartialEq)]
pub struct BoxRow {
    /// Index of its frame in the list queried.
    pub step: usize,
    /// `lidar_box.token`.
    pub token: Vec<u8>,
    /// `lidar_box.track_token`.
    pub track: Vec<u8>,
    /// The category's type.
    pub kind: AgentType,
    /// Box centre, yaw and global velocity (zero for static objects, as the devkit's
    /// `StaticObject` has none).
    pub state: AgentState,
    /// Per-box length, width, height.
    pub size: [f64; 3],
}

/// One `traffic_light_status` row.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct LightRow {
    /// Index of its frame in the list queried.
    pub step: usize,
    /// `lane_connector_id` (a `lane_connectors.fid`).
    pub connector: i64,
    /// The devkit's status mapping.
    pub status: LightStatus,
}

/// The anchor scene's goal and route.
#[derive(Debug, Clone, PartialEq)]
pub struct SceneInfo {
    /// `ego_pose` at `goal_ego_pose_token` (x, y, yaw); `None` when NULL.
    pub goal: Option<Pose>,
    /// `roadblock_ids`, split.
    pub roadblock_ids: Vec<i64>,
}

fn steps<'a>(frames: &[&'a Frame]) -> HashMap<&'a [u8], usize> {
    frames.iter().enumerate().map(|(k, f)| (f.token.as_slice(), k)).collect()
}

impl LogDb {
    /// The ego state of each frame: `ego_pose` joined through `lidar_pc.ego_pose_token`,
    /// stamped with the frame's `lidar_pc.timestamp` (never `ego_pose.timestamp`), rear axle,
    /// yaw from the quaternion, body-frame velocity and acceleration; steering, yaw rate and
    /// yaw acceleration zero (the devkit's DB loader).
    pub fn ego_states(&self, frames: &[&Frame]) -> Result<Vec<EgoState>, ImportError> {
        let tokens: Vec<&[u8]> = frames.iter().map(|f| f.ego_pose_token.as_slice()).collect();
        let mut poses: HashMap<Vec<u8>, EgoState> = HashMap::new();
        self.by_tokens(
            "SELECT token, x, y, qw, qx, qy, qz, vx, vy, acceleration_x, acceleration_y FROM ego_pose WHERE token IN",
            &tokens,
            "table ego_pose",
            |r| {
                let token = self.cells("ego_pose", r, String::new()).token(0, "token")?;
                let c = self.cells("ego_pose", r, hex(&token));
                let yaw = quaternion_yaw(c.f64(3, "qw")?, c.f64(4, "qx")?, c.f64(5, "qy")?, c.f64(6, "qz")?);
                let e = EgoState {
                    pose: Pose::new(c.f64(1, "x")?, c.f64(2, "y")?, yaw),
                    vx: c.f64(7, "vx")?,
                    vy: c.f64(8, "vy")?,
                    ax: c.f64(9, "acceleration_x")?,
                    ay: c.f64(10, "acceleration_y")?,
                    ..EgoState::default()
                };
                poses.insert(token, e);
                Ok(())
            },
        )?;
        frames
            .iter()
            .map(|f| {
                let e = poses.get(&f.ego_pose_token).ok_or_else(|| ImportError::Dangling {
                    file: self.file.clone(),
                    place: format!("table lidar_pc column ego_pose_token row {}", hex(&f.token)),
                    what: "ego_pose token",
                    id: hex(&f.ego_pose_token),
                })?;
                Ok(EgoState { timestamp_us: f.timestamp, ..*e })
            })
            .collect()
    }

    /// The boxes of the frames with their categories, ordered by frame then box token. A box
    /// whose track or category is missing is an error (the devkit's inner joins would drop it).
    pub fn boxes(&self, frames: &[&Frame]) -> Result<Vec<BoxRow>, ImportError> {
        let step_of = steps(frames);
        let tokens: Vec<&[u8]> = frames.iter().map(|f| f.token.as_slice()).collect();
        let mut out = Vec::new();
        self.by_tokens(
            "SELECT lb.token, lb.lidar_pc_token, lb.track_token, t.token, t.category_token, c.name, \
             lb.x, lb.y, lb.yaw, lb.width, lb.length, lb.height, lb.vx, lb.vy \
             FROM lidar_box AS lb LEFT JOIN track AS t ON t.token = lb.track_token \
             LEFT JOIN category AS c ON c.token = t.category_token WHERE lb.lidar_pc_token IN",
            &tokens,
            "table lidar_box",
            |r| {
                let token = self.cells("lidar_box", r, String::new()).token(0, "token")?;
                let c = self.cells("lidar_box", r, hex(&token));
                let frame = c.token(1, "lidar_pc_token")?;
                let track = c.token(2, "track_token")?;
                if c.opt_token(3, "track.token")?.is_none() {
                    return Err(ImportError::Dangling {
                        file: self.file.clone(),
                        place: format!("table lidar_box column track_token row {}", hex(&token)),
                        what: "track token",
                        id: hex(&track),
                    });
                }
                let cat_token = self.cells("track", r, hex(&track)).token(4, "category_token")?;
                let Some(name) = c.opt_text(5, "category.name")? else {
                    return Err(ImportError::Dangling {
                        file: self.file.clone(),
                        place: format!("table track column category_token row {}", hex(&track)),
                        what: "category token",
                        id: hex(&cat_token),
                    });
                };
                let kind = category_type(&name).ok_or_else(|| ImportError::WrongType {
                    file: self.file.clone(),
                    place: format!("table category column name row {}", hex(&cat_token)),
                    expected: "one of the devkit's 7 category names",
                    found: format!("'{name}'"),
                })?;
                let mut state = AgentState {
                    x: c.f64(6, "x")?,
                    y: c.f64(7, "y")?,
                    heading: c.f64(8, "yaw")?,
                    vx: c.f64(12, "vx")?,
                    vy: c.f64(13, "vy")?,
                };
                if !kind.is_agent() {
                    (state.vx, state.vy) = (0.0, 0.0);
                }
                let size = [c.f64(10, "length")?, c.f64(9, "width")?, c.f64(11, "height")?];
                let step = step_of.get(frame.as_slice()).copied().unwrap_or(usize::MAX);
                out.push(BoxRow { step, token, track, kind, state, size });
                Ok(())
            },
        )?;
        out.sort_by(|a, b| (a.step, &a.token).cmp(&(b.step, &b.token)));
        Ok(out)
    }

    /// The light-status rows of the frames.
    pub fn lights(&self, frames: &[&Frame]) -> Result<Vec<LightRow>, ImportError> {
        let step_of = steps(frames);
        let tokens: Vec<&[u8]> = frames.iter().map(|f| f.token.as_slice()).collect();
        let mut out = Vec::new();
        self.by_tokens(
            "SELECT token, lidar_pc_token, lane_connector_id, status FROM traffic_light_status WHERE lidar_pc_token IN",
            &tokens,
            "table traffic_light_status",
            |r| {
                let token = self.cells("traffic_light_status", r, String::new()).token(0, "token")?;
                let c = self.cells("traffic_light_status", r, hex(&token));
                let frame = c.token(1, "lidar_pc_token")?;
                let connector = c.i64(2, "lane_connector_id")?;
                let status = light_status(&c.opt_text(3, "status")?.unwrap_or_default());
                if let Some(&step) = step_of.get(frame.as_slice()) {
                    out.push(LightRow { step, connector, status });
                }
                Ok(())
            },
        )?;
        out.sort_by_key(|l| (l.step, l.connector));
        Ok(out)
    }

    /// The goal and route of a frame's scene.
    pub fn scene_info(&self, frame: &Frame) -> Result<SceneInfo, ImportError> {
        let scene = frame.scene_token.clone().ok_or_else(|| {
            ImportError::content(
                &self.file,
                format!("table lidar_pc row {}", hex(&frame.token)),
                "scene_token is NULL",
            )
        })?;
        let mut found: Option<(Option<Vec<u8>>, Option<String>)> = None;
        self.by_tokens(
            "SELECT token, goal_ego_pose_token, roadblock_ids FROM scene WHERE token IN",
            &[scene.as_slice()],
            "table scene",
            |r| {
                let c = self.cells("scene", r, hex(&scene));
                found =
                    Some((c.opt_token(1, "goal_ego_pose_token")?, c.opt_text(2, "roadblock_ids")?));
                Ok(())
            },
        )?;
        let (goal_token, roadblocks) = found.ok_or_else(|| ImportError::Dangling {
            file: self.file.clone(),
            place: format!("table lidar_pc column scene_token row {}", hex(&frame.token)),
            what: "scene token",
            id: hex(&scene),
        })?;
        let mut goal = None;
        if let Some(g) = &goal_token {
            self.by_tokens(
                "SELECT token, x, y, qw, qx, qy, qz FROM ego_pose WHERE token IN",
                &[g],
                "table ego_pose",
                |r| {
                    let c = self.cells("ego_pose", r, hex(g));
                    let yaw = quaternion_yaw(
                        c.f64(3, "qw")?,
                        c.f64(4, "qx")?,
                        c.f64(5, "qy")?,
                        c.f64(6, "qz")?,
                    );
                    goal = Some(Pose::new(c.f64(1, "x")?, c.f64(2, "y")?, yaw));
                    Ok(())
                },
            )?;
        }
        let roadblock_ids =
            parse_roadblock_ids(&roadblocks.unwrap_or_default()).map_err(|found| {
                ImportError::WrongType {
                    file: self.file.clone(),
                    place: format!("table scene column roadblock_ids row {}", hex(&scene)),
                    expected: "space-separated integer fids",
                    found,
                }
            })?;
        Ok(SceneInfo { goal, roadblock_ids })
    }
}
