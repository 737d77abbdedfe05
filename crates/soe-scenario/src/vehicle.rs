//! Ego vehicle geometry (nuPlan's `VehicleParameters`, Pacifica by default) and the
//! rear-axle to box-centre conversions the footprint, the collision checks and the comfort
//! metrics rely on.
//!
//! nuPlan references the ego at the rear axle; the box centre sits `rear_axle_to_center`
//! metres ahead along the heading. The centre velocity and acceleration follow the devkit's
//! `get_velocity_shifted` / `get_acceleration_shifted` exactly, including the component-wise
//! acceleration formula that is not textbook rigid-body kinematics (spec section 1.7).

use crate::EgoState;
use crate::geometry::{Point, Pose, box_corners};
use serde::{Deserialize, Serialize};

/// Dimensions of the ego vehicle, metres (nuPlan `VehicleParameters`). Chosen once per run
/// (`SimConfig`) and recorded in the [`crate::SimLog`], so that the metrics, the features and
/// the report measure the vehicle that was driven.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct VehicleParameters {
    /// Overall width.
    pub width: f64,
    /// Rear axle to front bumper.
    pub front_length: f64,
    /// Rear axle to rear bumper.
    pub rear_length: f64,
    /// Overall length (`front_length + rear_length`).
    pub length: f64,
    /// Rear axle to front axle.
    pub wheel_base: f64,
    /// Rear axle to centre of gravity.
    pub cog_position_from_rear_axle: f64,
    /// Overall height.
    pub height: f64,
}

impl VehicleParameters {
    /// nuPlan's Chrysler Pacifica (`get_pacifica_parameters`), the ego of every nuPlan log.
    pub const fn pacifica() -> Self {
        let front_length = 4.049;
        let rear_length = 1.127;
        Self {
            width: 1.1485 * 2.0,
            front_length,
            rear_length,
            length: front_length + rear_length,
            wheel_base: 3.089,
            cog_position_from_rear_axle: 1.67,
            height: 1.777,
        }
    }

    /// Why these dimensions cannot describe a vehicle (a size not finite and positive, or
    /// `length` not `front_length + rear_length`), or `None` when they can.
    pub fn problem(&self) -> Option<String> {
        let sizes = [
            ("width", self.width),
            ("front_length", self.front_length),
            ("rear_length", self.rear_length),
            ("length", self.length),
            ("wheel_base", self.wheel_base),
            ("height", self.height),
        ];
        if let Some((name, v)) = sizes.iter().find(|(_, v)| !(v.is_finite() && *v > 0.0)) {
            return Some(format!("vehicle {name} {v} is not a positive finite length"));
        }
        if !self.cog_position_from_rear_axle.is_finite() {
            return Some("vehicle cog_position_from_rear_axle is not finite".into());
        }
        let sum = self.front_length + self.rear_length;
        if (self.length - sum).abs() > 1e-6 * sum {
            return Some(format!(
                "vehicle length {} is not front_length + rear_length = {sum}",
                self.length
            ));
        }
        None
    }

    /// Distance from the rear axle forward to the box centre, `length/2 - rear_length`
    /// (1.461 m for the Pacifica).
    pub fn rear_axle_to_center(&self) -> f64 {
        self.length / 2.0 - self.rear_length
    }

    /// The box-centre pose of a vehicle whose rear axle is at `rear_axle`.
    pub fn center_pose(&self, rear_axle: Pose) -> Pose {
        rear_axle.forward(self.rear_axle_to_center())
    }

    /// The rear-axle pose of a vehicle whose box centre is at `center`.
    pub fn rear_axle_pose(&self, center: Pose) -> Pose {
        center.forward(-self.rear_axle_to_center())
    }

    /// The footprint corners for a rear-axle pose, in nuPlan's order FL, RL, RR, FR.
    pub fn footprint(&self, rear_axle: Pose) -> [Point; 4] {
        box_corners(self.center_pose(rear_axle), self.length, self.width)
    }

    /// Box-centre velocity in the body frame, `v_ra + (-0*omega, d*omega)` with
    /// `d = rear_axle_to_center` (devkit `get_velocity_shifted`).
    pub fn center_velocity(&self, ego: &EgoState) -> (f64, f64) {
        let d = self.rear_axle_to_center();
        let w = ego.angular_velocity;
        (ego.vx + -0.0 * w, ego.vy + d * w)
    }

    /// Box-centre acceleration in the body frame exactly as the devkit's
    /// `get_acceleration_shifted` computes it: the displacement `(d, 0)` is multiplied
    /// component-wise by `omega^2` and by `alpha`, so `x = a_x + d*omega^2 + d*alpha` and
    /// `y = a_y`. The comfort metrics read this quantity, so it is kept as the devkit has it.
    pub fn center_acceleration(&self, ego: &EgoState) -> (f64, f64) {
        let d = self.rear_axle_to_center();
        let w2 = ego.angular_velocity * ego.angular_velocity;
        let alpha = ego.angular_acceleration;
        (ego.ax + d * w2 + d * alpha, ego.ay + 0.0 * w2 + 0.0 * alpha)
    }
}

impl Default for VehicleParameters {
    fn default() -> Self {
        Self::pacifica()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use proptest::prelude::*;
    use std::f64::consts::PI;

    #[test]
    fn pacifica_numbers() {
        let v = VehicleParameters::pacifica();
        assert!((v.length - 5.176).abs() < 1e-12);
        assert!((v.width - 2.297).abs() < 1e-12);
        assert!((v.rear_axle_to_center() - 1.461).abs() < 1e-12);
        assert_eq!(v.wheel_base, 3.089);
    }

    #[test]
    fn center_and_rear_axle_round_trip() {
        let v = VehicleParameters::pacifica();
        let ra = Pose::new(3.0, -2.0, 0.7);
        let c = v.center_pose(ra);
        assert!((c.point().distance(ra.point()) - 1.461).abs() < 1e-12);
        let back = v.rear_axle_pose(c);
        assert!(back.point().distance(ra.point()) < 1e-12);
        assert_eq!(back.heading, ra.heading);
    }

    #[test]
    fn center_kinematics_follow_the_devkit_formula() {
        let v = VehicleParameters::pacifica();
        let ego = EgoState {
            vx: 5.0,
            vy: 0.1,
            ax: 1.0,
            ay: 0.3,
            angular_velocity: 0.2,
            angular_acceleration: -0.5,
            ..EgoState::default()
        };
        let d = 1.461;
        let (cvx, cvy) = v.center_velocity(&ego);
        assert!((cvx - 5.0).abs() < 1e-12);
        assert!((cvy - (0.1 + d * 0.2)).abs() < 1e-12);
        let (cax, cay) = v.center_acceleration(&ego);
        assert!((cax - (1.0 + d * 0.04 + d * -0.5)).abs() < 1e-12);
        assert_eq!(cay, 0.3);
    }

    proptest! {
        /// The corners sit where the Pacifica geometry puts them: the front edge 4.049 m
        /// ahead of the rear axle, the rear edge 1.127 m behind, 1.1485 m to either side.
        #[test]
        fn footprint_matches_pacifica_geometry(x in -1e3f64..1e3, y in -1e3f64..1e3, h in -PI..PI) {
            let v = VehicleParameters::pacifica();
            let ra = Pose::new(x, y, h);
            let k = v.footprint(ra);
            let expected = [(4.049, 1.1485), (-1.127, 1.1485), (-1.127, -1.1485), (4.049, -1.1485)];
            for (corner, (lon, lat)) in k.iter().zip(expected) {
                let local = ra.inverse_transform_point(*corner);
                prop_assert!((local.x - lon).abs() < 1e-9, "lon {} vs {}", local.x, lon);
                prop_assert!((local.y - lat).abs() < 1e-9, "lat {} vs {}", local.y, lat);
            }
        }
    }
}
