//! Small valid inputs for every loader, built in memory: the committed text bases under
//! `tests/malformed/valid/` and AV2 parquet / feather files written here with the same road
//! (two 100 m lanes along +x) and a 5 s drive on it. The malformed-input tests edit them; the
//! fuzz targets (`fuzz/`) start from them.

use arrow_array::{ArrayRef, Float64Array, Int64Array, RecordBatch, StringArray};
use parquet::data_type::{ByteArray, ByteArrayType, DoubleType, Int64Type};
use parquet::file::properties::WriterProperties;
use parquet::file::writer::SerializedFileWriter;
use std::sync::Arc;

/// A valid AV2 log map (`log_map_archive_*.json`).
pub const AV2_MAP_JSON: &str = include_str!("../malformed/valid/av2_map.json");
/// A valid CommonRoad scenario.
pub const COMMONROAD_XML: &str = include_str!("../malformed/valid/commonroad.xml");
/// A valid scenario (soe-scenario's `tiny_compact.ron`).
pub const SCENARIO_RON: &str = include_str!("../malformed/valid/scenario.ron");
/// A valid pipeline config (`cargo xtask pipeline --config`).
pub const CONFIG_RON: &str = include_str!("../malformed/valid/config.ron");

/// Steps of the AV2 logs (5 s at 10 Hz).
pub const STEPS: usize = 50;

/// One column of a table.
#[derive(Debug, Clone, PartialEq)]
pub enum Column {
    /// UTF-8 strings.
    Str(Vec<String>),
    /// 64-bit integers.
    I64(Vec<i64>),
    /// 64-bit floats.
    F64(Vec<f64>),
}

impl Column {
    /// Rows.
    pub fn len(&self) -> usize {
        match self {
            Self::Str(v) => v.len(),
            Self::I64(v) => v.len(),
            Self::F64(v) => v.len(),
        }
    }
    /// Whether it has no rows.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }
}

/// A table: named columns of equal length.
pub type Table = Vec<(String, Column)>;

/// The column named `name` (for edits in tests).
pub fn column<'a>(t: &'a mut Table, name: &str) -> Option<&'a mut Column> {
    t.iter_mut().find(|(n, _)| n == name).map(|(_, c)| c)
}

fn strs(v: impl IntoIterator<Item = impl Into<String>>) -> Column {
    Column::Str(v.into_iter().map(Into::into).collect())
}

/// The AV2 motion-forecasting table: the `AV` track at 8 m/s from x = 20 m and vehicle `7`
/// ahead of it at x = 45 m, [`STEPS`] steps each.
pub fn av2_motion_table() -> Table {
    let mut track = Vec::new();
    let mut kind = Vec::new();
    let mut step = Vec::new();
    let (mut x, mut y, mut h, mut vx, mut vy) = (vec![], vec![], vec![], vec![], vec![]);
    for (id, x0) in [("AV", 20.0), ("7", 45.0)] {
        for k in 0..STEPS {
            track.push(id.to_string());
            kind.push("vehicle".to_string());
            step.push(k as i64);
            x.push(x0 + 0.8 * k as f64);
            y.push(0.0);
            h.push(0.0);
            vx.push(8.0);
            vy.push(0.0);
        }
    }
    let n = track.len();
    vec![
        ("observed".into(), Column::I64(vec![1; n])),
        ("track_id".into(), strs(track)),
        ("object_type".into(), strs(kind)),
        ("object_category".into(), Column::I64(vec![2; n])),
        ("timestep".into(), Column::I64(step)),
        ("position_x".into(), Column::F64(x)),
        ("position_y".into(), Column::F64(y)),
        ("heading".into(), Column::F64(h)),
        ("velocity_x".into(), Column::F64(vx)),
        ("velocity_y".into(), Column::F64(vy)),
        ("scenario_id".into(), strs(vec!["soe-test".to_string(); n])),
    ]
}

/// Writes a table as a parquet file (one row group, uncompressed, required columns).
pub fn parquet_bytes(t: &Table) -> Result<Vec<u8>, parquet::errors::ParquetError> {
    let fields: Vec<String> = t
        .iter()
        .map(|(n, c)| match c {
            Column::Str(_) => format!("REQUIRED BYTE_ARRAY {n} (UTF8);"),
            Column::I64(_) => format!("REQUIRED INT64 {n};"),
            Column::F64(_) => format!("REQUIRED DOUBLE {n};"),
        })
        .collect();
    let schema = parquet::schema::parser::parse_message_type(&format!(
        "message schema {{ {} }}",
        fields.join(" ")
    ))?;
    let mut buf = Vec::new();
    let props = Arc::new(WriterProperties::builder().build());
    let mut w = SerializedFileWriter::new(&mut buf, Arc::new(schema), props)?;
    let mut rg = w.next_row_group()?;
    let mut k = 0;
    while let Some(mut col) = rg.next_column()? {
        match &t[k].1 {
            Column::Str(v) => {
                let v: Vec<ByteArray> = v.iter().map(|s| ByteArray::from(s.as_str())).collect();
                col.typed::<ByteArrayType>().write_batch(&v, None, None)?;
            }
            Column::I64(v) => {
                col.typed::<Int64Type>().write_batch(v, None, None)?;
            }
            Column::F64(v) => {
                col.typed::<DoubleType>().write_batch(v, None, None)?;
            }
        }
        col.close()?;
        k += 1;
    }
    rg.close()?;
    w.close()?;
    Ok(buf)
}

/// Writes a table as an Arrow IPC (feather v2) file, one record batch.
pub fn feather_bytes(t: &Table) -> Result<Vec<u8>, arrow_schema::ArrowError> {
    let cols: Vec<(String, ArrayRef)> = t
        .iter()
        .map(|(n, c)| {
            let a: ArrayRef = match c {
                Column::Str(v) => Arc::new(StringArray::from(v.clone())),
                Column::I64(v) => Arc::new(Int64Array::from(v.clone())),
                Column::F64(v) => Arc::new(Float64Array::from(v.clone())),
            };
            (n.clone(), a)
        })
        .collect();
    let batch = RecordBatch::try_from_iter(cols)?;
    let mut buf = Vec::new();
    {
        let mut w = arrow_ipc::writer::FileWriter::try_new(&mut buf, &batch.schema())?;
        w.write(&batch)?;
        w.finish()?;
    }
    Ok(buf)
}

/// Sensor-log time of sweep `k`, ns.
fn sweep_ns(k: usize) -> i64 {
    1_000_000_000 + k as i64 * 100_000_000
}

/// AV2 sensor-log ego poses (`city_SE3_egovehicle.feather`): every 50 ms, along +x at 8 m/s
/// from x = 20 m, covering the [`STEPS`] sweeps.
pub fn av2_poses_table() -> Table {
    let n = 2 * STEPS + 1;
    let t: Vec<i64> = (0..n).map(|i| sweep_ns(0) + i as i64 * 50_000_000).collect();
    let x: Vec<f64> = (0..n).map(|i| 20.0 + 0.4 * i as f64).collect();
    vec![
        ("timestamp_ns".into(), Column::I64(t)),
        ("qw".into(), Column::F64(vec![1.0; n])),
        ("qx".into(), Column::F64(vec![0.0; n])),
        ("qy".into(), Column::F64(vec![0.0; n])),
        ("qz".into(), Column::F64(vec![0.0; n])),
        ("tx_m".into(), Column::F64(x)),
        ("ty_m".into(), Column::F64(vec![0.0; n])),
        ("tz_m".into(), Column::F64(vec![0.0; n])),
    ]
}

/// AV2 sensor-log annotations (`annotations.feather`): one car 25 m ahead of the ego in its
/// frame at every sweep.
pub fn av2_annotations_table() -> Table {
    let n = STEPS;
    vec![
        ("timestamp_ns".into(), Column::I64((0..n).map(sweep_ns).collect())),
        ("track_uuid".into(), strs(vec!["car-1".to_string(); n])),
        ("category".into(), strs(vec!["REGULAR_VEHICLE".to_string(); n])),
        ("length_m".into(), Column::F64(vec![4.5; n])),
        ("width_m".into(), Column::F64(vec![1.9; n])),
        ("height_m".into(), Column::F64(vec![1.6; n])),
        ("qw".into(), Column::F64(vec![1.0; n])),
        ("qx".into(), Column::F64(vec![0.0; n])),
        ("qy".into(), Column::F64(vec![0.0; n])),
        ("qz".into(), Column::F64(vec![0.0; n])),
        ("tx_m".into(), Column::F64(vec![25.0; n])),
        ("ty_m".into(), Column::F64(vec![0.0; n])),
        ("tz_m".into(), Column::F64(vec![0.0; n])),
    ]
}
