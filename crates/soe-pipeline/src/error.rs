//! The pipeline's one error type. Stages add what they were doing (`context`), so that an
//! error reads as a chain: `select raster: raster-s1e3 on train-val (nr): runs/...: cannot read`.

/// Everything a pipeline run can fail on.
#[derive(Debug, thiserror::Error)]
pub enum PipelineError {
    /// A bad setting, file or state, with what and where.
    #[error("{0}")]
    Invalid(String),
    /// A stage could not finish in this shard: other shards' items are missing. Not a
    /// failure of the run: merge the shards' outputs and run again.
    #[error("stage `{0}` waits for other shards")]
    Incomplete(String),
    /// What the pipeline was doing when `source` happened.
    #[error("{context}: {source}")]
    Context {
        /// The step, file or item.
        context: String,
        /// What went wrong there.
        source: Box<PipelineError>,
    },
    /// A file system error (the context names the file).
    #[error(transparent)]
    Io(#[from] std::io::Error),
    /// JSON of a record, manifest or results file.
    #[error(transparent)]
    Json(#[from] serde_json::Error),
    /// scores.csv.
    #[error(transparent)]
    Csv(#[from] csv::Error),
    /// Loading or evaluating scenarios.
    #[error(transparent)]
    Eval(#[from] soe_eval::EvalError),
    /// Training or loading a model.
    #[error(transparent)]
    Model(#[from] soe_models::ModelError),
    /// Schedules, matrices, statistics.
    #[error(transparent)]
    Compose(#[from] soe_compose::ComposeError),
    /// Generating the synthetic world.
    #[error(transparent)]
    Synth(#[from] soe_synth::SynthError),
    /// Scenario files.
    #[error(transparent)]
    Format(#[from] soe_scenario::FormatError),
    /// The results schema.
    #[error(transparent)]
    Results(#[from] soe_results::ResultsError),
    /// The report.
    #[error(transparent)]
    Report(#[from] soe_report::ReportError),
}

impl PipelineError {
    /// The stage that waits for other shards, when this is (or was caused by)
    /// [`PipelineError::Incomplete`]: a shard's share is done, not a failure.
    pub fn incomplete_stage(&self) -> Option<&str> {
        match self {
            PipelineError::Incomplete(stage) => Some(stage),
            PipelineError::Context { source, .. } => source.incomplete_stage(),
            _ => None,
        }
    }
}

/// `Result` with [`PipelineError`].
pub type Result<T, E = PipelineError> = std::result::Result<T, E>;

/// Adds what the pipeline was doing to an error (or turns a `None` into one).
pub(crate) trait Context<T> {
    /// With a fixed message.
    fn context(self, context: impl std::fmt::Display) -> Result<T>;
    /// With a message built only on error.
    fn with_context<C: std::fmt::Display>(self, f: impl FnOnce() -> C) -> Result<T>;
}

impl<T, E: Into<PipelineError>> Context<T> for std::result::Result<T, E> {
    fn context(self, context: impl std::fmt::Display) -> Result<T> {
        self.map_err(|e| PipelineError::Context {
            context: context.to_string(),
            source: Box::new(e.into()),
        })
    }
    fn with_context<C: std::fmt::Display>(self, f: impl FnOnce() -> C) -> Result<T> {
        self.map_err(|e| PipelineError::Context {
            context: f().to_string(),
            source: Box::new(e.into()),
        })
    }
}

impl<T> Context<T> for Option<T> {
    fn context(self, context: impl std::fmt::Display) -> Result<T> {
        self.ok_or_else(|| PipelineError::Invalid(context.to_string()))
    }
    fn with_context<C: std::fmt::Display>(self, f: impl FnOnce() -> C) -> Result<T> {
        self.ok_or_else(|| PipelineError::Invalid(f().to_string()))
    }
}

/// `return Err(PipelineError::Invalid(format!(...)))`.
macro_rules! bail {
    ($($arg:tt)*) => {
        return Err($crate::error::PipelineError::Invalid(format!($($arg)*)))
    };
}
pub(crate) use bail;
