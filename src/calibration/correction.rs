//! The pose correction of a camera, in the convention the check reports and refine applies.

use glam::{DMat3, DQuat, DVec3};

use crate::camera::Pose;

/// A change of a camera's world pose about the camera's own centre, in the world frame:
/// `R' = rotation · R` and `t' = t + translation`, where `world_from_camera = (R, t)` is the
/// rig's pose and `(R', t')` the corrected one. `translation` is thus how far the camera centre
/// moves (metres) and `rotation` how its orientation turns, independently: a camera turned about
/// its centre needs no translation.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PoseCorrection {
    pub rotation: DMat3,
    pub translation: DVec3,
}

impl PoseCorrection {
    pub const IDENTITY: PoseCorrection = PoseCorrection { rotation: DMat3::IDENTITY, translation: DVec3::ZERO };

    /// The correction that takes the pose `from` to the pose `to`.
    pub fn between(from: &Pose, to: &Pose) -> Self {
        PoseCorrection {
            rotation: to.rotation * from.rotation.transpose(),
            translation: to.translation - from.translation,
        }
    }

    /// The correction of the camera at `world_from_camera` whose `principal_from_camera` is to be
    /// replaced by `principal_frame ∘ principal_from_camera` (a rigid motion in the principal
    /// camera's frame, as the registration estimates it).
    pub fn from_principal_frame(world_from_principal: &Pose, world_from_camera: &Pose, principal_frame: &Pose) -> Self {
        let corrected = world_from_principal
            .compose(principal_frame)
            .compose(&world_from_principal.inverse())
            .compose(world_from_camera);
        Self::between(world_from_camera, &corrected)
    }

    /// The corrected pose.
    pub fn apply(&self, world_from_camera: &Pose) -> Pose {
        Pose {
            rotation: self.rotation * world_from_camera.rotation,
            translation: world_from_camera.translation + self.translation,
        }
    }

    /// The unit axis (world frame) and angle (radians, in `[0, π]`) of `rotation`; the axis is
    /// `x` for no rotation.
    pub fn axis_angle(&self) -> (DVec3, f64) {
        let q = DQuat::from_mat3(&self.rotation).normalize();
        let q = if q.w < 0.0 { -q } else { q };
        q.to_axis_angle()
    }

    /// The rotation angle (degrees).
    pub fn angle_deg(&self) -> f64 {
        self.axis_angle().1.to_degrees()
    }
}
