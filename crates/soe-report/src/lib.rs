//! soe's report: bird's-eye renders of scenarios and closed-loop runs, traces of runs for
//! animations, SVG plots and the static HTML report of a pipeline run.
#![deny(missing_docs)]

pub mod anim;
pub mod birdseye;
pub mod build;
pub mod clip;
pub mod experiments;
mod glyphs;
mod html;
pub mod page;
pub mod plots;
/// The run's outputs as the pipeline wrote them: one schema, from soe-results.
pub use soe_results as results;
pub mod scenarios;
pub mod trace;

pub use anim::AnimOptions;
pub use birdseye::{RenderOptions, render_gif, render_png};
pub use build::{ReportSummary, write_report};
pub use trace::{Trace, TraceSet, TraceStep};

/// Errors of writing a render or report.
#[derive(Debug, thiserror::Error)]
pub enum ReportError {
    /// Drawing or encoding failed.
    #[error("{path}: cannot draw: {reason}")]
    Draw {
        /// The output file.
        path: String,
        /// What the backend said.
        reason: String,
    },
    /// The request cannot be rendered (e.g. a time outside the scenario).
    #[error("{0}")]
    Invalid(String),
    /// Reading or writing a file failed.
    #[error("{path}: {reason}")]
    Io {
        /// The file.
        path: String,
        /// What the OS said.
        reason: String,
    },
    /// results.json, scores.csv or timings.json cannot be read or does not hold the schema.
    #[error(transparent)]
    Results(#[from] soe_results::ResultsError),
    /// A file the report reads is malformed.
    #[error("{path}: cannot parse: {reason}")]
    Parse {
        /// The file.
        path: String,
        /// What is wrong, with the position where known.
        reason: String,
    },
}
