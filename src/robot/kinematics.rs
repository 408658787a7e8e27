//! Forward kinematics: each joint's transform is `origin * motion(axis, q)`, composed down the
//! tree from `world_from_base` (metres, radians).

use glam::{DMat3, DVec3};

use crate::camera::Pose;

/// How a joint moves its child, in the joint frame (after the origin).
#[derive(Clone, Copy, Debug, PartialEq)]
pub enum Motion {
    Fixed,
    /// Revolute or continuous: a rotation by `q` (radians) about the unit `axis`.
    Rotation(DVec3),
    /// Prismatic: a translation by `q` (metres) along the unit `axis`.
    Translation(DVec3),
}

/// URDF's `rpy` (radians): `R = Rz(yaw) Ry(pitch) Rx(roll)`, fixed axes x, y, z in that order.
pub fn rotation_from_rpy([roll, pitch, yaw]: [f64; 3]) -> DMat3 {
    DMat3::from_rotation_z(yaw) * DMat3::from_rotation_y(pitch) * DMat3::from_rotation_x(roll)
}

/// A URDF `<origin xyz rpy>` as `parent_from_child` (metres, radians).
pub fn pose_from_origin(xyz: [f64; 3], rpy: [f64; 3]) -> Pose {
    Pose { rotation: rotation_from_rpy(rpy), translation: DVec3::from_array(xyz) }
}

impl Motion {
    /// The transform of the joint's motion by `q` (radians or metres).
    pub fn transform(&self, q: f64) -> Pose {
        match *self {
            Motion::Fixed => Pose::IDENTITY,
            Motion::Rotation(axis) => Pose { rotation: DMat3::from_axis_angle(axis, q), translation: DVec3::ZERO },
            Motion::Translation(axis) => Pose { rotation: DMat3::IDENTITY, translation: axis * q },
        }
    }
}

/// `world_from_child = world_from_parent * origin * motion(q)`.
pub fn child_pose(world_from_parent: &Pose, origin: &Pose, motion: &Motion, q: f64) -> Pose {
    world_from_parent.compose(origin).compose(&motion.transform(q))
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::f64::consts::FRAC_PI_2;

    #[test]
    fn rpy_is_fixed_axis_roll_pitch_yaw() {
        // Roll by 90 degrees turns y into z; a yaw of 90 degrees after it turns x into y.
        let r = rotation_from_rpy([FRAC_PI_2, 0.0, 0.0]);
        assert!((r * DVec3::Y - DVec3::Z).length() < 1e-15);
        let r = rotation_from_rpy([FRAC_PI_2, 0.0, FRAC_PI_2]);
        assert!((r * DVec3::X - DVec3::Y).length() < 1e-15);
        // Roll first: y -> z (roll), z stays under yaw.
        assert!((r * DVec3::Y - DVec3::Z).length() < 1e-15);
        // Pitch of 90 degrees: x -> -z.
        let r = rotation_from_rpy([0.0, FRAC_PI_2, 0.0]);
        assert!((r * DVec3::X + DVec3::Z).length() < 1e-15);
    }
}
