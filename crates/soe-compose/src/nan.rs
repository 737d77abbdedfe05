//! serde_json writes a NaN `f64` as `null`; these read such a `null` back as NaN, so that a
//! result with an undefined number (an empty failure set's mean, a constant side's Spearman)
//! survives a write and a read.

use serde::{Deserialize, Deserializer};

/// A number, or NaN for `null`.
pub fn or_null<'de, D: Deserializer<'de>>(d: D) -> Result<f64, D::Error> {
    Ok(Option::<f64>::deserialize(d)?.unwrap_or(f64::NAN))
}
