//! soe's scenario data model: the map, the expert ego log with its history, agent tracks,
//! traffic lights, route and mission goal, and the [`SimLog`] the simulator writes and the
//! metrics read. RON load/save, a validator whose messages name the file and the place, and a
//! spatial [`MapIndex`].
//!
//! Conventions (as nuPlan): SI units, radians, microsecond time stamps, the ego pose at the rear
//! axle, agent poses at the box centre.
#![deny(missing_docs)]

pub mod builder;
pub mod geometry;
pub mod hash;
pub mod index;
pub mod io;
pub mod map;
pub mod panic;
pub mod scenario;
pub mod shapes;
pub mod simlog;
pub mod validate;
pub mod vehicle;

pub use geometry::{Point, Pose, angle_diff, wrap_angle};
pub use index::{Layer, MapIndex, SegIdx, Segment};
pub use io::{
    FormatError, load_scenario, load_simlog, parse_simlog, save_scenario, save_simlog, write_atomic,
};
pub use map::*;
pub use panic::panic_message;
pub use scenario::*;
pub use simlog::*;
pub use validate::{InvalidKind, ValidationError, validate_map, validate_scenario};
pub use vehicle::VehicleParameters;
