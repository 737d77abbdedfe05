//! Checkpoint loading with precise errors: a burnpack file is checked against its own header
//! before Burn reads it, the model sizes in `meta.json` are bounded before a model of that size
//! is allocated, and Burn's validation errors (tensor shapes, missing tensors, a checkpoint of
//! the other planner) become [`ModelError::CheckpointMismatch`] naming the file.

use crate::ModelError;
use crate::meta::{CheckpointMeta, PlannerKind, TrainConfig};
use burn::module::Module;
use std::io::Read;
use std::path::Path;

/// The checkpoint folder format this build reads (`meta.json`'s `format_version`).
pub const CHECKPOINT_FORMAT_VERSION: u32 = 1;

/// Largest model width, hidden size, channel count or step count accepted from `meta.json`.
pub const MAX_MODEL_DIM: usize = 4096;

/// Largest layer, head or mode count accepted from `meta.json`.
pub const MAX_MODEL_COUNT: usize = 64;

/// Burnpack's header: magic (u32), version (u16), metadata size (u32), little-endian.
const BURNPACK_MAGIC: u32 = 0x4255_524E;
const BURNPACK_HEADER: usize = 10;

/// Checks a burnpack file's header against the file: the magic number and a metadata size that
/// the file can hold (Burn allocates the declared size before reading it).
pub fn check_burnpack(path: &Path) -> Result<(), ModelError> {
    let corrupt =
        |reason: String| ModelError::CheckpointCorrupt { path: path.to_path_buf(), reason };
    let mut f = std::fs::File::open(path)
        .map_err(|e| ModelError::Checkpoint { path: path.to_path_buf(), reason: e.to_string() })?;
    let size = f
        .metadata()
        .map_err(|e| ModelError::Checkpoint { path: path.to_path_buf(), reason: e.to_string() })?
        .len();
    let mut h = [0u8; BURNPACK_HEADER];
    f.read_exact(&mut h).map_err(|_| {
        corrupt(format!("truncated: {size} bytes, shorter than the {BURNPACK_HEADER}-byte header"))
    })?;
    let magic = u32::from_le_bytes([h[0], h[1], h[2], h[3]]);
    if magic != BURNPACK_MAGIC {
        return Err(corrupt(format!("not a burnpack file (magic {magic:#010x})")));
    }
    let meta = u64::from(u32::from_le_bytes([h[6], h[7], h[8], h[9]]));
    if meta > size - BURNPACK_HEADER as u64 {
        return Err(corrupt(format!(
            "header declares {meta} bytes of metadata, the file holds {} after the header \
             (truncated?)",
            size - BURNPACK_HEADER as u64
        )));
    }
    Ok(())
}

/// Turns Burn's record error into the checkpoint error of the right kind.
pub fn record_error(path: &Path, e: burn::store::RecordError) -> ModelError {
    match e {
        burn::store::RecordError::Validation(reason) => {
            ModelError::CheckpointMismatch { path: path.to_path_buf(), reason }
        }
        burn::store::RecordError::Io(reason) => {
            ModelError::CheckpointCorrupt { path: path.to_path_buf(), reason }
        }
    }
}

/// Bounds the model sizes of a configuration read from `meta.json` (`path`), so that a
/// corrupt or hostile file cannot make the loader allocate a model of its choosing, and
/// rejects sizes Burn's constructors would panic on (zero sizes, heads not dividing the
/// width).
pub fn check_model_config(cfg: &TrainConfig, path: &Path) -> Result<(), ModelError> {
    let bad = |field: &str, reason: String| ModelError::CheckpointConfig {
        path: path.to_path_buf(),
        field: field.to_string(),
        reason,
    };
    let dim = |field: &str, v: usize, max: usize| {
        if v == 0 || v > max { Err(bad(field, format!("{v} is not in 1..={max}"))) } else { Ok(()) }
    };
    let r = &cfg.raster_cnn;
    dim("config.raster_cnn.in_channels", r.in_channels, MAX_MODEL_COUNT)?;
    for (k, w) in r.widths.iter().enumerate() {
        dim(&format!("config.raster_cnn.widths[{k}]"), *w, MAX_MODEL_DIM)?;
    }
    dim("config.raster_cnn.head_hidden", r.head_hidden, MAX_MODEL_DIM)?;
    dim("config.raster_cnn.future_steps", r.future_steps, MAX_MODEL_DIM)?;
    dim("config.raster_cnn.pool_side", r.pool_side, MAX_MODEL_COUNT)?;
    if !(0.0..=1.0).contains(&r.ego_dropout) {
        return Err(bad(
            "config.raster_cnn.ego_dropout",
            format!("{} is not in 0..=1", r.ego_dropout),
        ));
    }
    // A kinematic decoder's step must be its outputs' spacing (NaN and infinities fail too).
    let step_off = |step_s: f64, want: f64| !step_s.is_finite() || (step_s - want).abs() > 1e-9;
    if let Some(step_s) = r.decoder.kinematic_step() {
        let want = cfg.output_step_s(PlannerKind::Raster);
        if step_off(step_s, want) {
            return Err(bad(
                "config.raster_cnn.decoder.step_s",
                format!(
                    "{step_s} s, but the outputs are {want} s apart (the sample's future over future_steps)"
                ),
            ));
        }
    }
    let p = &cfg.plantf;
    dim("config.plantf.dim", p.dim, MAX_MODEL_DIM)?;
    dim("config.plantf.layers", p.layers, MAX_MODEL_COUNT)?;
    dim("config.plantf.heads", p.heads, MAX_MODEL_COUNT)?;
    dim("config.plantf.modes", p.modes, MAX_MODEL_COUNT)?;
    dim("config.plantf.future_steps", p.future_steps, MAX_MODEL_DIM)?;
    dim("config.plantf.history_steps", p.history_steps, MAX_MODEL_DIM)?;
    dim("config.plantf.polyline_points", p.polyline_points, MAX_MODEL_DIM)?;
    if p.dim % p.heads != 0 {
        return Err(bad(
            "config.plantf.heads",
            format!("{} heads do not divide dim {}", p.heads, p.dim),
        ));
    }
    let plantf_step_s = cfg.output_step_s(PlannerKind::Plantf);
    if let Some(step_s) = p.decoder.kinematic_step()
        && step_off(step_s, plantf_step_s)
    {
        return Err(bad(
            "config.plantf.decoder.step_s",
            format!("{step_s} s, but PlanTf's outputs are the log's {plantf_step_s} s steps"),
        ));
    }
    if !(0.0..=1.0).contains(&p.state_dropout) {
        return Err(bad(
            "config.plantf.state_dropout",
            format!("{} is not in 0..=1", p.state_dropout),
        ));
    }
    Ok(())
}

/// Builds a module with `init` and loads `path` into it: the header check first, then Burn's
/// loader; a panic inside Burn on a malformed file becomes an error naming the file.
pub fn load_module<M: Module>(init: impl FnOnce() -> M, path: &Path) -> Result<M, ModelError> {
    check_burnpack(path)?;
    let loaded =
        std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| init().try_load_file(path)));
    match loaded {
        Ok(r) => r.map_err(|e| record_error(path, e)),
        Err(p) => {
            let why = soe_scenario::panic_message(&*p).unwrap_or_else(|| "unknown panic".into());
            Err(ModelError::CheckpointCorrupt {
                path: path.to_path_buf(),
                reason: format!("the loader panicked: {why}"),
            })
        }
    }
}

/// Reads a checkpoint's metadata, naming the file on error.
pub fn read_meta(dir: &Path) -> Result<CheckpointMeta, ModelError> {
    let p = dir.join("meta.json");
    let text = std::fs::read_to_string(&p)
        .map_err(|e| ModelError::Checkpoint { path: p.clone(), reason: e.to_string() })?;
    let meta: CheckpointMeta =
        serde_json::from_str(&text).map_err(|e| ModelError::CheckpointMeta {
            path: p.clone(),
            line: e.line(),
            column: e.column(),
            reason: format!("not a checkpoint's meta.json: {e}"),
        })?;
    let expected = CHECKPOINT_FORMAT_VERSION;
    if meta.format_version != expected {
        return Err(ModelError::CheckpointVersion {
            path: p,
            found: meta.format_version,
            expected,
        });
    }
    check_model_config(&meta.config, &p)?;
    Ok(meta)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::kinematic::Decoder;

    #[test]
    fn a_kinematic_step_off_the_outputs_spacing_is_refused() {
        let path = Path::new("profile.ron");
        let mut cfg = TrainConfig::default_for(PlannerKind::Raster, 0);
        for step_s in [f64::NAN, 0.0, -0.5, 0.4, f64::INFINITY] {
            cfg.raster_cnn.decoder = Decoder::Kinematic { step_s };
            let e = check_model_config(&cfg, path).map(|_| ()).unwrap_err().to_string();
            assert!(e.contains("raster_cnn.decoder.step_s"), "{step_s}: {e}");
            cfg.plantf.decoder = Decoder::Kinematic { step_s };
            cfg.raster_cnn.decoder = Decoder::Poses;
            let e = check_model_config(&cfg, path).map(|_| ()).unwrap_err().to_string();
            assert!(e.contains("plantf.decoder.step_s"), "{step_s}: {e}");
            cfg.plantf.decoder = Decoder::Poses;
        }
        // 80 future steps over 16 outputs: 0.5 s; PlanTf's 80 outputs: 0.1 s.
        cfg.raster_cnn.decoder = Decoder::Kinematic { step_s: 0.5 };
        cfg.plantf.decoder = Decoder::Kinematic { step_s: 0.1 };
        assert!(check_model_config(&cfg, path).is_ok());
        // The decoder integrates from the true speed, which state dropout hides from the head
        // only.
        cfg.raster_cnn.ego_dropout = 0.5;
        assert!(check_model_config(&cfg, path).is_ok());
        cfg.raster_cnn.ego_dropout = 1.5;
        let e = check_model_config(&cfg, path).map(|_| ()).unwrap_err().to_string();
        assert!(e.contains("ego_dropout"), "{e}");
    }
}
