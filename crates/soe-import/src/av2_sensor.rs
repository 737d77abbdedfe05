//! Argoverse 2 sensor-dataset logs, annotations only: `annotations.feather` (3D cuboids in
//! the ego frame of each 10 Hz lidar sweep), `city_SE3_egovehicle.feather` (ego poses at
//! about 200 Hz) and the log map. Feather files are Arrow IPC files.
//!
//! The ego-vehicle frame of AV2 has its origin at the rear axle, so the city pose of that
//! frame is the expert's rear-axle pose as it is; it is interpolated at each sweep's time
//! stamp (resampling the 200 Hz poses to the 10 Hz sweep clock), and its velocity is the
//! central difference of the interpolated poses 50 ms either side. Cuboids keep their
//! annotated size (the median over the track) and are moved to city coordinates with the
//! ego pose of their sweep; their velocity is the central difference of their positions.

use crate::assemble::{RawLog, assemble, velocities};
use crate::error::{ImportError, MAX_ROWS};
use crate::mapbuild::build_map;
use arrow_array::{
    Array, Float32Array, Float64Array, Int64Array, LargeStringArray, RecordBatch, StringArray,
};
use soe_scenario::{AgentState, AgentTrack, AgentType, Point, Pose, Scenario, angle_diff};
use std::collections::BTreeMap;
use std::path::Path;

/// soe type of an AV2 sensor-dataset cuboid category.
pub fn sensor_category(category: &str) -> AgentType {
    match category {
        "REGULAR_VEHICLE" | "LARGE_VEHICLE" | "BUS" | "BOX_TRUCK" | "TRUCK" | "TRUCK_CAB"
        | "VEHICULAR_TRAILER" | "SCHOOL_BUS" | "ARTICULATED_BUS" | "RAILED_VEHICLE" => {
            AgentType::Vehicle
        }
        "PEDESTRIAN" | "OFFICIAL_SIGNALER" | "STROLLER" | "WHEELCHAIR" => AgentType::Pedestrian,
        "BICYCLE" | "BICYCLIST" | "MOTORCYCLE" | "MOTORCYCLIST" | "WHEELED_RIDER"
        | "WHEELED_DEVICE" => AgentType::Bicycle,
        "CONSTRUCTION_CONE" => AgentType::TrafficCone,
        "CONSTRUCTION_BARREL" | "BOLLARD" => AgentType::Barrier,
        "MESSAGE_BOARD_TRAILER" | "MOBILE_PEDESTRIAN_CROSSING_SIGN" => AgentType::CzoneSign,
        _ => AgentType::GenericObject,
    }
}

/// Checks an Arrow IPC file's footer before arrow-ipc reads it: the footer length, and every
/// block (offset, metadata and body length) inside the file, so that no declared size is
/// allocated that the file does not hold.
fn check_footer(file: &Path, bytes: &[u8], size: u64) -> Result<(), ImportError> {
    let bad = |place: &str, reason: String| ImportError::Malformed {
        file: file.to_path_buf(),
        format: "Arrow IPC (feather)",
        place: place.to_string(),
        reason,
    };
    let n = bytes.len();
    if n < 18 || &bytes[..6] != b"ARROW1" || &bytes[n - 6..] != b"ARROW1" {
        return Err(bad("file magic", format!("{n} bytes without ARROW1 at both ends")));
    }
    let mut len4 = [0u8; 4];
    len4.copy_from_slice(&bytes[n - 10..n - 6]);
    let footer_len = i32::from_le_bytes(len4);
    let footer_len =
        usize::try_from(footer_len).ok().filter(|l| *l <= n - 18).ok_or_else(|| {
            bad("footer length", format!("{footer_len} does not fit in {size} bytes"))
        })?;
    let footer = arrow_ipc::root_as_footer(&bytes[n - 10 - footer_len..n - 10])
        .map_err(|e| bad("footer", e.to_string()))?;
    if footer.schema().is_none() {
        return Err(bad("footer", "no schema".into()));
    }
    let blocks = footer.recordBatches().into_iter().flatten().map(|b| ("record batch", b));
    let dicts = footer.dictionaries().into_iter().flatten().map(|b| ("dictionary", b));
    for (i, (what, b)) in blocks.chain(dicts).enumerate() {
        let (off, meta, body) = (b.offset(), i64::from(b.metaDataLength()), b.bodyLength());
        let end = off.checked_add(meta).and_then(|e| e.checked_add(body));
        if off < 0 || meta < 0 || body < 0 || end.is_none_or(|e| e as u64 > size) {
            return Err(bad(
                &format!("footer block {i} ({what})"),
                format!(
                    "offset {off} + metadata {meta} + body {body} bytes is outside the {size}-byte file"
                ),
            ));
        }
    }
    if let Some(kv) = footer.custom_metadata()
        && kv.iter().any(|kv| kv.key().is_none() || kv.value().is_none())
    {
        return Err(bad("footer custom metadata", "a key or value is absent".into()));
    }
    Ok(())
}

/// All record batches of an Arrow IPC file, concatenated per column on demand.
struct Table {
    file: std::path::PathBuf,
    batches: Vec<RecordBatch>,
}

impl Table {
    fn read(file: &Path) -> Result<Self, ImportError> {
        let f = std::fs::File::open(file)
            .map_err(|source| ImportError::Io { file: file.to_path_buf(), source })?;
        let malformed = |place: String, e: &dyn std::fmt::Display| ImportError::Malformed {
            file: file.to_path_buf(),
            format: "Arrow IPC (feather)",
            place,
            reason: e.to_string(),
        };
        let size = ImportError::check_size(file)?;
        let bytes = std::fs::read(file)
            .map_err(|source| ImportError::Io { file: file.to_path_buf(), source })?;
        check_footer(file, &bytes, size)?;
        drop(f);
        // arrow-ipc unwraps on some malformed input (negative lengths, absent schema): a
        // panic in the decoder is turned into this file's error, never the caller's crash.
        let decoded = std::panic::catch_unwind(|| {
            let reader = arrow_ipc::reader::FileReader::try_new(std::io::Cursor::new(&bytes), None)
                .map_err(|e| malformed("footer/schema".into(), &e))?;
            let mut batches = Vec::new();
            let mut rows = 0u64;
            for (i, b) in reader.enumerate() {
                let b = b.map_err(|e| malformed(format!("record batch {i}"), &e))?;
                rows += b.num_rows() as u64;
                if rows > MAX_ROWS {
                    return Err(ImportError::TooLarge {
                        file: file.to_path_buf(),
                        place: format!("record batch {i}"),
                        what: "rows",
                        count: rows,
                        limit: MAX_ROWS,
                    });
                }
                batches.push(b);
            }
            Ok(batches)
        });
        let batches = match decoded {
            Ok(r) => r?,
            Err(p) => {
                let why =
                    soe_scenario::panic_message(&*p).unwrap_or_else(|| "decoder panicked".into());
                return Err(malformed("record batches".into(), &why));
            }
        };
        Ok(Self { file: file.to_path_buf(), batches })
    }
    fn columns(&self, name: &str) -> Result<Vec<&dyn Array>, ImportError> {
        self.batches
            .iter()
            .map(|b| {
                b.column_by_name(name).map(|c| c.as_ref()).ok_or_else(|| ImportError::Missing {
                    file: self.file.clone(),
                    what: "column",
                    name: name.to_string(),
                })
            })
            .collect()
    }
    fn wrong(&self, name: &str, expected: &'static str, a: &dyn Array) -> ImportError {
        ImportError::WrongType {
            file: self.file.clone(),
            place: format!("column `{name}`"),
            expected,
            found: a.data_type().to_string(),
        }
    }
    fn null(&self, name: &str, row: usize) -> ImportError {
        ImportError::WrongType {
            file: self.file.clone(),
            place: format!("column `{name}`, row {row}"),
            expected: "a value",
            found: "null".into(),
        }
    }
    fn f64s(&self, name: &str) -> Result<Vec<f64>, ImportError> {
        let mut out: Vec<Option<f64>> = Vec::new();
        for a in self.columns(name)? {
            if let Some(v) = a.as_any().downcast_ref::<Float64Array>() {
                out.extend(v.iter());
            } else if let Some(v) = a.as_any().downcast_ref::<Float32Array>() {
                out.extend(v.iter().map(|x| x.map(f64::from)));
            } else {
                return Err(self.wrong(name, "a float column", a));
            }
        }
        out.iter()
            .enumerate()
            .map(|(r, v)| match v {
                None => Err(self.null(name, r)),
                Some(v) => {
                    ImportError::finite(&self.file, || format!("column `{name}`, row {r}"), *v)
                }
            })
            .collect()
    }
    /// Nanosecond time stamps, in 0..2^62 so that no difference or half-window overflows.
    fn times(&self, name: &str) -> Result<Vec<i64>, ImportError> {
        let v = self.i64s(name)?;
        if let Some((r, t)) = v.iter().enumerate().find(|(_, t)| !(0..1 << 62).contains(*t)) {
            return Err(ImportError::content(
                &self.file,
                format!("column `{name}`, row {r}"),
                format!("time stamp {t} ns is out of 0..2^62"),
            ));
        }
        Ok(v)
    }
    fn i64s(&self, name: &str) -> Result<Vec<i64>, ImportError> {
        let mut out = Vec::new();
        for a in self.columns(name)? {
            let v = a
                .as_any()
                .downcast_ref::<Int64Array>()
                .ok_or_else(|| self.wrong(name, "an int64 column", a))?;
            for (i, x) in v.iter().enumerate() {
                out.push(x.ok_or_else(|| self.null(name, out.len() + i))?);
            }
        }
        Ok(out)
    }
    fn strings(&self, name: &str) -> Result<Vec<String>, ImportError> {
        let mut out = Vec::new();
        for a in self.columns(name)? {
            let vals: Vec<Option<&str>> = if let Some(v) = a.as_any().downcast_ref::<StringArray>()
            {
                v.iter().collect()
            } else if let Some(v) = a.as_any().downcast_ref::<LargeStringArray>() {
                v.iter().collect()
            } else {
                return Err(self.wrong(name, "a string column", a));
            };
            for x in vals {
                let r = out.len();
                out.push(x.ok_or_else(|| self.null(name, r))?.to_string());
            }
        }
        Ok(out)
    }
}

fn yaw(qw: f64, qx: f64, qy: f64, qz: f64) -> f64 {
    (2.0 * (qw * qz + qx * qy)).atan2(1.0 - 2.0 * (qy * qy + qz * qz))
}

/// Ego poses sorted by time, interpolated linearly (heading along the shorter arc).
struct PoseTrack(Vec<(i64, Pose)>);

impl PoseTrack {
    fn at(&self, t: i64) -> Option<Pose> {
        let v = &self.0;
        let i = v.partition_point(|(ti, _)| *ti <= t);
        if i == 0 || i > v.len() {
            return None;
        }
        let (t0, a) = v[i - 1];
        if t0 == t || i == v.len() {
            return (t0 == t).then_some(a);
        }
        let (t1, b) = v[i];
        let f = (t - t0) as f64 / (t1 - t0) as f64;
        Some(Pose::new(
            a.x + f * (b.x - a.x),
            a.y + f * (b.y - a.y),
            a.heading + f * angle_diff(b.heading, a.heading),
        ))
    }
}

/// Imports one AV2 sensor log from its annotations, ego poses and log map.
pub fn import_av2_sensor(
    annotations: &Path,
    poses: &Path,
    map_json: &Path,
) -> Result<Scenario, ImportError> {
    let pt = Table::read(poses)?;
    let (ts, qw, qx, qy, qz, tx, ty) = (
        pt.times("timestamp_ns")?,
        pt.f64s("qw")?,
        pt.f64s("qx")?,
        pt.f64s("qy")?,
        pt.f64s("qz")?,
        pt.f64s("tx_m")?,
        pt.f64s("ty_m")?,
    );
    let mut track: Vec<(i64, Pose)> = (0..ts.len())
        .map(|i| (ts[i], Pose::new(tx[i], ty[i], yaw(qw[i], qx[i], qy[i], qz[i]))))
        .collect();
    track.sort_by_key(|p| p.0);
    let ego_track = PoseTrack(track);

    let at = Table::read(annotations)?;
    let t_ns = at.times("timestamp_ns")?;
    let uuid = at.strings("track_uuid")?;
    let cat = at.strings("category")?;
    let (len, wid, hei) = (at.f64s("length_m")?, at.f64s("width_m")?, at.f64s("height_m")?);
    let (bw, bx, by, bz) = (at.f64s("qw")?, at.f64s("qx")?, at.f64s("qy")?, at.f64s("qz")?);
    let (btx, bty) = (at.f64s("tx_m")?, at.f64s("ty_m")?);
    let mut sweeps: Vec<i64> = t_ns.clone();
    sweeps.sort_unstable();
    sweeps.dedup();
    // Sweeps the pose file does not cover cannot be placed in the city frame.
    sweeps.retain(|&t| ego_track.at(t).is_some());
    let n = sweeps.len();
    let ego: Vec<Pose> = sweeps.iter().filter_map(|&t| ego_track.at(t)).collect();
    let half = 50_000_000; // 50 ms either side
    let ego_velocity: Vec<Point> = sweeps
        .iter()
        .map(|&t| {
            let a = ego_track.at(t - half).or(ego_track.at(t)).map(|p| (t - half, p));
            let b = ego_track.at(t + half).or(ego_track.at(t)).map(|p| (t + half, p));
            match (a, b) {
                (Some((ta, pa)), Some((tb, pb)))
                    if ego_track.at(t - half).is_some() || ego_track.at(t + half).is_some() =>
                {
                    let dt = if ego_track.at(t - half).is_some() && ego_track.at(t + half).is_some()
                    {
                        (tb - ta) as f64
                    } else {
                        half as f64
                    };
                    (pb.point() - pa.point()) / (dt * 1e-9)
                }
                _ => Point::ZERO,
            }
        })
        .collect();
    let slot: BTreeMap<i64, usize> = sweeps.iter().enumerate().map(|(i, t)| (*t, i)).collect();
    let mut by_track: BTreeMap<&str, Vec<usize>> = BTreeMap::new();
    for (r, u) in uuid.iter().enumerate() {
        by_track.entry(u.as_str()).or_default().push(r);
    }
    ImportError::check_cells(annotations, "tracks x sweeps", by_track.len(), n)?;
    let rows = t_ns.len();
    for (name, len) in [
        ("track_uuid", uuid.len()),
        ("category", cat.len()),
        ("length_m", len.len()),
        ("width_m", wid.len()),
        ("height_m", hei.len()),
        ("qw", bw.len()),
        ("qx", bx.len()),
        ("qy", by.len()),
        ("qz", bz.len()),
        ("tx_m", btx.len()),
        ("ty_m", bty.len()),
    ] {
        if len != rows {
            return Err(ImportError::content(
                annotations,
                format!("column `{name}`"),
                format!("{len} rows, `timestamp_ns` has {rows}"),
            ));
        }
    }
    let mut agents = Vec::new();
    for (i, (u, rows)) in by_track.iter().enumerate() {
        let mut states: Vec<Option<AgentState>> = vec![None; n];
        let mut sizes = (Vec::new(), Vec::new(), Vec::new());
        let mut kinds = BTreeMap::<&str, usize>::new();
        for &r in rows {
            let Some(&k) = slot.get(&t_ns[r]) else { continue };
            if states[k].is_some() {
                return Err(ImportError::DuplicateId {
                    file: annotations.to_path_buf(),
                    place: format!("column `track_uuid`, row {r} (sweep {} ns)", t_ns[r]),
                    id: u.to_string(),
                });
            }
            let e = ego[k];
            let (s, c) = e.heading.sin_cos();
            let p = Point::new(e.x + c * btx[r] - s * bty[r], e.y + s * btx[r] + c * bty[r]);
            states[k] = Some(AgentState {
                x: p.x,
                y: p.y,
                heading: e.heading + yaw(bw[r], bx[r], by[r], bz[r]),
                vx: 0.0,
                vy: 0.0,
            });
            sizes.0.push(len[r]);
            sizes.1.push(wid[r]);
            sizes.2.push(hei[r]);
            *kinds.entry(cat[r].as_str()).or_default() += 1;
        }
        let obs: Vec<usize> = (0..n).filter(|&k| states[k].is_some()).collect();
        if obs.is_empty() {
            continue;
        }
        // Velocities over the observed frames (their own time stamps: gaps are allowed).
        let pts: Vec<Point> =
            obs.iter().filter_map(|&k| states[k].map(|s| Point::new(s.x, s.y))).collect();
        let t_us: Vec<i64> = obs.iter().map(|&k| sweeps[k] / 1000).collect();
        for (j, v) in velocities(&pts, &t_us).into_iter().enumerate() {
            if let Some(s) = states[obs[j]].as_mut() {
                s.vx = v.x;
                s.vy = v.y;
            }
        }
        let median = |v: &mut Vec<f64>| {
            v.sort_by(f64::total_cmp);
            v[v.len() / 2]
        };
        let kind = kinds.iter().max_by_key(|(_, c)| **c).map_or("", |(k, _)| *k);
        agents.push(AgentTrack {
            id: i as u32 + 1,
            agent_type: sensor_category(kind),
            length: median(&mut sizes.0),
            width: median(&mut sizes.1),
            height: median(&mut sizes.2),
            states,
        });
    }
    let name = map_json
        .file_stem()
        .map(|s| s.to_string_lossy().rsplit("____").next().unwrap_or("av2").to_string())
        .unwrap_or_default();
    let log_id = annotations
        .parent()
        .and_then(|p| p.file_name())
        .map(|s| s.to_string_lossy().into_owned())
        .unwrap_or_default();
    let built = build_map(map_json, crate::av2_map::read_av2_map(map_json, &name)?)?;
    let map_log = map_json
        .file_stem()
        .map(|s| {
            s.to_string_lossy()
                .trim_start_matches("log_map_archive_")
                .split("____")
                .next()
                .unwrap_or("")
                .to_string()
        })
        .unwrap_or(log_id);
    let raw = RawLog {
        id: format!("av2_sensor_{map_log}"),
        timestamps_us: sweeps.iter().map(|t| t / 1000).collect(),
        ego,
        ego_velocity: Some(ego_velocity),
        agents,
        lights: built.lights,
    };
    assemble(annotations, map_json, raw, built.map)
}
