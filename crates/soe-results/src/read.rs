//! Reading a run's outputs back, with errors that name the file and the field.

use crate::{RESULTS_SCHEMA, RESULTS_VERSION, Results, ResultsError, ScoreCsvRow, Timings};
use serde::Deserialize;
use std::path::Path;

fn read(path: &Path) -> Result<String, ResultsError> {
    std::fs::read_to_string(path)
        .map_err(|e| ResultsError::Io { path: path.display().to_string(), reason: e.to_string() })
}

fn parse_err(path: &Path, reason: impl std::fmt::Display) -> ResultsError {
    ResultsError::Parse { path: path.display().to_string(), reason: reason.to_string() }
}

impl Results {
    /// Reads and checks `results.json`.
    pub fn read(path: &Path) -> Result<Results, ResultsError> {
        Self::from_json(&read(path)?, path)
    }

    /// Parses and checks the text of a results.json; `path` names it in errors.
    pub fn from_json(text: &str, path: &Path) -> Result<Results, ResultsError> {
        #[derive(Deserialize)]
        struct Header {
            schema: Option<String>,
            version: Option<u32>,
        }
        let h: Header = serde_json::from_str(text).map_err(|e| parse_err(path, e))?;
        if h.schema.as_deref() != Some(RESULTS_SCHEMA) || h.version != Some(RESULTS_VERSION) {
            return Err(parse_err(
                path,
                format!(
                    "schema {:?} version {:?}; this build reads {RESULTS_SCHEMA} version {RESULTS_VERSION}",
                    h.schema, h.version
                ),
            ));
        }
        let r: Results = serde_json::from_str(text).map_err(|e| parse_err(path, e))?;
        r.check_shapes().map_err(|reason| parse_err(path, reason))?;
        Ok(r)
    }

    /// What serde cannot check: square matrices of the models' size, pair indices in range.
    fn check_shapes(&self) -> Result<(), String> {
        let square = |field: String, names: &[String], matrix: &[Vec<f64>]| {
            let m = names.len();
            if matrix.len() != m || matrix.iter().any(|row| row.len() != m) {
                return Err(format!("{field} is not {m} x {m}"));
            }
            Ok(())
        };
        for (name, p) in &self.planners {
            let m = p.models.len();
            square(format!("planners.{name}.matrix"), &p.models, &p.matrix)?;
            if let Some(a) = &p.ablation {
                square(format!("planners.{name}.ablation.matrix"), &a.names, &a.matrix)?;
            }
            if let Some(x) = &p.robustness {
                let field = format!("planners.{name}.robustness.train_val_matrix");
                square(field, &x.train_val_names, &x.train_val_matrix)?;
            }
            if let Some(t) = &p.transfer {
                square(format!("planners.{name}.transfer.matrix"), &p.models, &t.matrix)?;
            }
            if p.pairs_best().is_none() && !p.stats.pairs.is_empty() {
                return Err(format!("planners.{name}.stats.best is out of range"));
            }
            if p.stats.pairs.iter().any(|q| q.a >= m || q.b >= m) || p.stats.better_expert >= m {
                return Err(format!("planners.{name}.stats names a model beyond {m}"));
            }
        }
        Ok(())
    }
}

/// Reads `timings.json`.
pub fn read_timings(path: &Path) -> Result<Timings, ResultsError> {
    serde_json::from_str(&read(path)?).map_err(|e| parse_err(path, e))
}

/// Reads `scores.csv`.
pub fn read_scores(path: &Path) -> Result<Vec<ScoreCsvRow>, ResultsError> {
    let mut r = csv::Reader::from_path(path).map_err(|e| parse_err(path, e))?;
    r.deserialize().map(|row| row.map_err(|e| parse_err(path, e))).collect()
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]
    use super::*;
    use crate::PipelineConfig;
    use std::path::Path;

    #[test]
    fn a_run_survives_write_and_read_and_a_wrong_version_is_named() {
        let r = Results::new("tiny", "ab", "g", PipelineConfig::profile("tiny").unwrap());
        let text = serde_json::to_string_pretty(&r).unwrap();
        assert_eq!(Results::from_json(&text, Path::new("r.json")).unwrap(), r);
        let other = text.replace("\"version\": 1", "\"version\": 7");
        let e = Results::from_json(&other, Path::new("r.json")).unwrap_err().to_string();
        assert!(e.contains("r.json") && e.contains("version Some(7)"), "{e}");
    }

    #[test]
    fn nan_written_as_null_reads_back_as_nan() {
        let row = crate::FailureRow {
            set: "both".into(),
            scenarios: 0,
            soe_fails: 0,
            mean_a: f64::NAN,
            mean_b: 0.5,
            mean_soe: f64::NAN,
            ids: vec![],
        };
        let text = serde_json::to_string(&row).unwrap();
        assert!(text.contains("\"mean_a\":null"), "{text}");
        let back: crate::FailureRow = serde_json::from_str(&text).unwrap();
        assert!(back.mean_a.is_nan() && back.mean_b == 0.5 && back.mean_soe.is_nan());
    }
}
