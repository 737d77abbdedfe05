//! Why a metric could not be computed. The devkit raises in the same situations; we return
//! an error so that the caller decides (scoring turns it into a failed scenario).

/// A metric that cannot be computed from its input.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum MetricError {
    /// A Savitzky-Golay window not larger than the polynomial order (scipy raises).
    #[error("Savitzky-Golay polyorder {polyorder} must be less than window {window}")]
    WindowTooShort {
        /// Window length actually used (min(w, n)).
        window: usize,
        /// Polynomial order.
        polyorder: usize,
    },
    /// scipy's mode='interp' needs at least `window` samples.
    #[error("Savitzky-Golay window {window} longer than the {len} samples")]
    WindowLongerThanSignal {
        /// Window length.
        window: usize,
        /// Signal length.
        len: usize,
    },
    /// Time stamps that do not strictly increase (`approximate_derivatives` raises).
    #[error("time stamps do not strictly increase")]
    NonIncreasingTime,
    /// No samples at all.
    #[error("no samples to score")]
    Empty,
    /// Inputs of different lengths.
    #[error("input lengths differ: {0}")]
    LengthMismatch(String),
    /// A singular least-squares system (cannot happen for valid windows).
    #[error("singular least-squares system")]
    Singular,
}
