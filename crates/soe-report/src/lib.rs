//! soe's report pieces: bird's-eye renders of scenarios and closed-loop runs today; tables,
//! plots and the HTML report as the pipeline grows.
#![deny(missing_docs)]

pub mod birdseye;
pub mod clip;
mod glyphs;

pub use birdseye::{RenderOptions, render_gif, render_png};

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
}
