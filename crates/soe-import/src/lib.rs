//! Real recorded traffic to soe scenarios (`docs/import.md`): nuPlan log databases and
//! GeoPackage maps (feature `nuplan`, on by default: SQLite bundled), Argoverse 2
//! motion-forecasting scenarios and sensor-log annotations (feature `av2`, on by default:
//! parquet and Arrow IPC readers), and CommonRoad XML (always).
//!
//! Every importer keeps the log's real length, uses its first 2 s as history, takes the ego
//! at the rear axle of nuPlan's Pacifica, and returns a scenario that passes
//! `soe_scenario::validate_scenario`. Errors name the file and the place.
#![deny(missing_docs)]

mod assemble;
mod av2_map;
#[cfg(feature = "av2")]
mod av2_motion;
#[cfg(feature = "av2")]
mod av2_sensor;
mod commonroad;
mod error;
mod mapbuild;
#[cfg(feature = "nuplan")]
pub mod nuplan;

pub use assemble::{EGO, HISTORY_STEPS, MIN_ITERATIONS};
#[cfg(feature = "av2")]
pub use av2_motion::{EGO_TRACK, default_size, import_av2_motion};
#[cfg(feature = "av2")]
pub use av2_sensor::{import_av2_sensor, sensor_category};
pub use commonroad::{choose_ego, import_commonroad};
pub use error::{ImportError, MAX_FILE_BYTES, MAX_ROWS, MAX_TRACK_CELLS};
