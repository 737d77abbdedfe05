//! One scenario's log content: the devkit's window and history, the ego (`ego_pose` through
//! `lidar_pc.ego_pose_token`, time stamped by the frame), the boxes, the lights, the scene's
//! goal and route.

use super::db::{Frame, LogDb, ScenarioRow, hex, index_by_token, sample_window};
use super::queries::BoxRow;
use crate::error::ImportError;
use soe_scenario::{AgentTrack, AgentType, EgoState, LightStatus, Pose};
use std::collections::{BTreeMap, HashMap};

/// The window of every scenario type (`nuplan_scenario_mapping.yaml`: `[15.0, -3.0]`).
pub const WINDOW_OFFSET_US: i64 = -3_000_000;
/// Window duration.
pub const WINDOW_DURATION_US: i64 = 15_000_000;
/// `subsample_ratio_override: 0.5`: every 2nd 20 Hz frame.
pub const SUBSAMPLE_STEP: usize = 2;
/// History samples before iteration 0 (`t0_index`): with the sample at iteration 0 they fill
/// the devkit's 22-sample history buffer (rows 2, 4, ..., 42 before iteration 0).
pub const HISTORY_SAMPLES: usize = 21;

/// The log part of one imported scenario, before the map is attached.
#[derive(Debug, Clone)]
pub(crate) struct ScenarioLog {
    pub timestamps_us: Vec<i64>,
    pub t0_index: usize,
    pub ego: Vec<EgoState>,
    pub agents: Vec<AgentTrack>,
    /// Light status per `lane_connectors.fid`, one per time stamp (`Unknown` where the frame
    /// has no row for it).
    pub lights: Vec<(i64, Vec<LightStatus>)>,
    pub goal: Option<Pose>,
    pub roadblock_ids: Vec<i64>,
}

/// The frames of a scenario: `HISTORY_SAMPLES` history frames (every 2nd row before iteration
/// 0), then the window `[anchor - 3 s, anchor + 12 s]` every 2nd row from its first frame.
/// `Err` with the reason when the log has too little before or in the window.
pub(crate) fn scenario_frames(frames: &[Frame], anchor_ts: i64) -> Result<Vec<usize>, String> {
    let start = anchor_ts + WINDOW_OFFSET_US;
    let window = sample_window(frames, start, start + WINDOW_DURATION_US, SUBSAMPLE_STEP);
    let Some(&first) = window.first() else {
        return Err("no frame in the window".into());
    };
    if window.len() < 2 {
        return Err(format!("{} frame(s) in the window", window.len()));
    }
    if first < SUBSAMPLE_STEP * HISTORY_SAMPLES {
        return Err(format!(
            "{first} frames before iteration 0: {} needed for {HISTORY_SAMPLES} history samples",
            SUBSAMPLE_STEP * HISTORY_SAMPLES
        ));
    }
    let mut out: Vec<usize> =
        (1..=HISTORY_SAMPLES).rev().map(|k| first - SUBSAMPLE_STEP * k).collect();
    out.extend(window);
    Ok(out)
}

/// Median of a non-empty list.
fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    v.get(v.len() / 2).copied().unwrap_or(0.0)
}

/// Why a scenario's log part could not be read.
#[derive(Debug)]
pub(crate) enum ReadError {
    /// Too little log around the anchor.
    Short(String),
    /// The data is bad.
    Import(ImportError),
}

/// Reads the ego, boxes, lights, goal and route of one scenario.
pub(crate) fn read_scenario(
    db: &LogDb,
    frames: &[Frame],
    row: &ScenarioRow,
) -> Result<ScenarioLog, ReadError> {
    let picked = scenario_frames(frames, row.timestamp).map_err(ReadError::Short)?;
    read_frames(db, frames, row, &picked).map_err(ReadError::Import)
}

/// [`read_scenario`] once the frames are chosen (errors are import errors, not skips).
fn read_frames(
    db: &LogDb,
    frames: &[Frame],
    row: &ScenarioRow,
    picked: &[usize],
) -> Result<ScenarioLog, ImportError> {
    let file = &db.file;
    let sel: Vec<&Frame> = picked.iter().map(|&i| &frames[i]).collect();
    let timestamps_us: Vec<i64> = sel.iter().map(|f| f.timestamp).collect();
    let ego = db.ego_states(&sel)?;

    // Tracks in order of first appearance (the devkit's incremental track ids), per-box
    // states; one size per track: the median of its per-box sizes.
    let mut tracks: Vec<(AgentType, Vec<BoxRow>)> = Vec::new();
    let mut track_of: HashMap<Vec<u8>, usize> = HashMap::new();
    for b in db.boxes(&sel)? {
        let i = *track_of.entry(b.track.clone()).or_insert_with(|| {
            tracks.push((b.kind, Vec::new()));
            tracks.len() - 1
        });
        tracks[i].1.push(b);
    }
    ImportError::check_cells(file, "lidar_box tracks", tracks.len(), sel.len())?;
    let agents = tracks
        .into_iter()
        .enumerate()
        .map(|(i, (kind, obs))| {
            let mut states = vec![None; sel.len()];
            for o in &obs {
                if let Some(s) = states.get_mut(o.step) {
                    *s = Some(o.state);
                }
            }
            let size = |k: usize| median(obs.iter().map(|o| o.size[k]).collect());
            AgentTrack {
                id: i as u32 + 1,
                agent_type: kind,
                length: size(0),
                width: size(1),
                height: size(2),
                states,
            }
        })
        .collect();

    // Lights per connector fid and frame; a frame without a row is unknown (not green).
    let mut lights: BTreeMap<i64, Vec<LightStatus>> = BTreeMap::new();
    for l in db.lights(&sel)? {
        lights.entry(l.connector).or_insert_with(|| vec![LightStatus::Unknown; sel.len()])
            [l.step] = l.status;
    }

    // The anchor's scene: goal pose and route roadblocks.
    let anchor =
        index_by_token(frames).get(row.token.as_slice()).map(|&i| &frames[i]).ok_or_else(|| {
            ImportError::Dangling {
                file: file.clone(),
                place: "scenario discovery".into(),
                what: "lidar_pc token",
                id: hex(&row.token),
            }
        })?;
    let scene = db.scene_info(anchor)?;
    Ok(ScenarioLog {
        t0_index: HISTORY_SAMPLES,
        timestamps_us,
        ego,
        agents,
        lights: lights.into_iter().collect(),
        goal: scene.goal,
        roadblock_ids: scene.roadblock_ids,
    })
}

#[cfg(test)]
mod tests {
    use super::*;

    fn frames(n: i64, dt: i64) -> Vec<Frame> {
        (0..n)
            .map(|i| Frame {
                token: vec![i as u8, 0],
                timestamp: i * dt,
                ego_pose_token: vec![],
                scene_token: None,
            })
            .collect()
    }

    #[test]
    fn window_and_history_at_20_hz() {
        let f = frames(400, 50_000);
        let anchor = 200 * 50_000;
        let picked = scenario_frames(&f, anchor).unwrap();
        // Iteration 0 is the first frame at or after anchor - 3 s (frame 140); 151 iterations
        // to anchor + 12 s inclusive (frame 440 is beyond the log: the last is 398).
        assert_eq!(picked[HISTORY_SAMPLES], 140);
        assert_eq!(picked[0], 140 - 42);
        assert!(picked.windows(2).all(|w| w[1] - w[0] == 2));
        assert_eq!(*picked.last().unwrap(), 398);
        let g = frames(800, 50_000);
        let p = scenario_frames(&g, anchor).unwrap();
        assert_eq!(p.len() - HISTORY_SAMPLES, 151, "inclusive ends: 15 s / 0.1 s + 1");
        assert!(scenario_frames(&f, 50 * 50_000).unwrap_err().contains("history"));
    }
}
