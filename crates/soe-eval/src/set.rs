//! Scenario sets: loaded once with their map indexes, or streamed from files a batch at a time.

use crate::EvalError;
use rayon::prelude::*;
use soe_scenario::{MapIndex, Scenario, io};
use std::path::{Path, PathBuf};

/// Folders up to this many bytes of scenario files are held in memory whole.
const RESIDENT_BYTES: u64 = 512 << 20;

/// Scenarios to evaluate, in a fixed order (file name order for folders).
#[derive(Debug)]
pub struct ScenarioSet {
    files: Vec<PathBuf>,
    resident: Option<(Vec<Scenario>, Vec<MapIndex>)>,
}

/// Loads files in parallel; on failure, the error of the first bad file in order.
fn load_files(files: &[PathBuf]) -> Result<Vec<Scenario>, EvalError> {
    let loaded: Vec<_> = files.par_iter().map(|f| io::load_scenario(f)).collect();
    loaded.into_iter().map(|r| r.map_err(EvalError::from)).collect()
}

/// The scenario files of a `.ron` file or a folder; none is an error naming the path.
fn scenario_files(path: &Path) -> Result<Vec<PathBuf>, EvalError> {
    let files = io::scenario_files(path)?;
    if files.is_empty() {
        return Err(EvalError::NoScenarios(path.to_path_buf()));
    }
    Ok(files)
}

/// Every scenario of a `.ron` file or a folder of them, without map indexes (for training
/// data, which indexes its own); none is an error naming the path.
pub fn load_scenarios(path: &Path) -> Result<Vec<Scenario>, EvalError> {
    load_files(&scenario_files(path)?)
}

fn indexed(scenarios: Vec<Scenario>) -> (Vec<Scenario>, Vec<MapIndex>) {
    let maps = scenarios.par_iter().map(|s| MapIndex::new(&s.map)).collect();
    (scenarios, maps)
}

impl ScenarioSet {
    /// The scenarios of a `.ron` file or a folder of them: held in memory when the files
    /// total at most 512 MiB, otherwise read one batch at a time as they are evaluated.
    pub fn load(path: &Path) -> Result<Self, EvalError> {
        Self::load_with(path, RESIDENT_BYTES)
    }

    /// [`ScenarioSet::load`] with another threshold (0: always stream).
    pub fn load_with(path: &Path, resident_bytes: u64) -> Result<Self, EvalError> {
        let files = scenario_files(path)?;
        let mut bytes = 0u64;
        for f in &files {
            bytes += std::fs::metadata(f)
                .map_err(|source| EvalError::Io { path: f.clone(), source })?
                .len();
        }
        let resident =
            if bytes <= resident_bytes { Some(indexed(load_files(&files)?)) } else { None };
        Ok(Self { files, resident })
    }

    /// Scenarios already in memory, with their map indexes built once here.
    pub fn from_scenarios(scenarios: Vec<Scenario>) -> Self {
        Self { files: Vec::new(), resident: Some(indexed(scenarios)) }
    }

    /// Number of scenarios.
    pub fn len(&self) -> usize {
        match &self.resident {
            Some((s, _)) => s.len(),
            None => self.files.len(),
        }
    }

    /// Whether there are none.
    pub fn is_empty(&self) -> bool {
        self.len() == 0
    }

    /// The scenario files, in order (empty for [`ScenarioSet::from_scenarios`]).
    pub fn files(&self) -> &[PathBuf] {
        &self.files
    }

    /// The scenarios and map indexes when held in memory.
    pub fn resident(&self) -> Option<(&[Scenario], &[MapIndex])> {
        self.resident.as_ref().map(|(s, m)| (s.as_slice(), m.as_slice()))
    }

    /// Calls `f` on each run of up to `batch` scenarios, in order, with their map indexes;
    /// a streamed set loads each run just before its call and drops it after.
    pub fn for_batches<E: From<EvalError>>(
        &self,
        batch: usize,
        mut f: impl FnMut(&[Scenario], &[MapIndex]) -> Result<(), E>,
    ) -> Result<(), E> {
        let batch = batch.max(1);
        match &self.resident {
            Some((scenarios, maps)) => {
                for (s, m) in scenarios.chunks(batch).zip(maps.chunks(batch)) {
                    f(s, m)?;
                }
            }
            None => {
                for files in self.files.chunks(batch) {
                    let (s, m) = indexed(load_files(files)?);
                    f(&s, &m)?;
                }
            }
        }
        Ok(())
    }
}
