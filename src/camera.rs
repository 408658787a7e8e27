//! Pinhole depth cameras: eqs. (1)-(3) of the paper.
//!
//! Frames: the world frame, and each camera's optical frame (OpenCV: x right, y down, z forward).
//! Pixel convention (errata item 7): pixel `i` spans `[i - 0.5, i + 0.5)`, so integer coordinates
//! are pixel centres and `cx = 319.5` is the centre of a 640-wide image. The paper truncates
//! (`floor(p)`); calibration files (OpenCV, ROS `CameraInfo`) use centres.

use glam::{DMat3, DVec3};

/// Intrinsic parameters. `fx`, `fy` are the paper's `f s_x`, `f s_y` (pixels); `cx`, `cy` the
/// principal point (pixels); `width`, `height` the image size (pixels).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Intrinsics {
    pub fx: f64,
    pub fy: f64,
    pub cx: f64,
    pub cy: f64,
    pub width: u32,
    pub height: u32,
}

/// A rigid transform `p_to = rotation * p_from + translation` (metres).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Pose {
    pub rotation: DMat3,
    pub translation: DVec3,
}

/// A depth camera: intrinsics, the scale of its 16-bit images and its pose in the world.
#[derive(Clone, Debug, PartialEq)]
pub struct Camera {
    pub name: String,
    pub intrinsics: Intrinsics,
    /// Metres per unit of a 16-bit depth PNG.
    pub depth_scale: f64,
    /// Maps camera-frame points to world-frame points.
    pub world_from_camera: Pose,
}

/// A point in a camera's depth space: pixel coordinates `px`, `py` (pixels) and depth `d` (metres,
/// the camera-frame `z`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct DepthPoint {
    pub px: f64,
    pub py: f64,
    pub d: f64,
}

impl Pose {
    pub const IDENTITY: Pose = Pose { rotation: DMat3::IDENTITY, translation: DVec3::ZERO };

    pub fn transform_point(&self, p: DVec3) -> DVec3 {
        self.rotation * p + self.translation
    }

    /// The inverse transform; `rotation` must be orthonormal (the rig checks it at load).
    pub fn inverse(&self) -> Pose {
        let rotation = self.rotation.transpose();
        Pose { rotation, translation: -(rotation * self.translation) }
    }

    /// `self * other`: first `other`, then `self`.
    pub fn compose(&self, other: &Pose) -> Pose {
        Pose {
            rotation: self.rotation * other.rotation,
            translation: self.rotation * other.translation + self.translation,
        }
    }
}

/// The pixel whose area holds coordinate `u` (pixels): `floor(u + 0.5)`.
pub fn pixel_index(u: f64) -> i64 {
    (u + 0.5).floor() as i64
}

impl Intrinsics {
    /// Eq. (2): depth-space point of a camera-frame point `p_camera` (metres). Meaningful only
    /// for `p_camera.z > 0`.
    pub fn depth_point_from_camera(&self, p_camera: DVec3) -> DepthPoint {
        DepthPoint {
            px: p_camera.x * self.fx / p_camera.z + self.cx,
            py: p_camera.y * self.fy / p_camera.z + self.cy,
            d: p_camera.z,
        }
    }

    /// Eq. (3): camera-frame point (metres) of a depth-space point.
    pub fn camera_from_depth_point(&self, q: DepthPoint) -> DVec3 {
        DVec3::new((q.px - self.cx) * q.d / self.fx, (q.py - self.cy) * q.d / self.fy, q.d)
    }

    /// Camera-frame direction with `z = 1` through image coordinates `(px, py)` (pixels).
    pub fn ray_camera(&self, px: f64, py: f64) -> DVec3 {
        DVec3::new((px - self.cx) / self.fx, (py - self.cy) / self.fy, 1.0)
    }

    /// The normalized image coordinates `((mx0, mx1), (my0, my1))` of the outer edges of pixels
    /// `x0..=x1` × `y0..=y1`: the rays `z (mx, my, 1)` through the block's area.
    pub fn block_bounds(&self, (x0, x1): (u32, u32), (y0, y1): (u32, u32)) -> ((f64, f64), (f64, f64)) {
        let ((mx0, _), (my0, _)) = self.pixel_edges(x0, y0);
        let ((_, mx1), (_, my1)) = self.pixel_edges(x1, y1);
        ((mx0, mx1), (my0, my1))
    }

    /// The normalized image coordinates `((mx0, mx1), (my0, my1))` of the edges of pixel
    /// `(x, y)`: its column's left and right, its row's top and bottom.
    pub fn pixel_edges(&self, x: u32, y: u32) -> ((f64, f64), (f64, f64)) {
        let x = |edge: f64| (x as f64 + edge - self.cx) / self.fx;
        let y = |edge: f64| (y as f64 + edge - self.cy) / self.fy;
        ((x(-0.5), x(0.5)), (y(-0.5), y(0.5)))
    }

    /// Whether `(px, py)` lies on the image, pixel areas included: `[-0.5, width - 0.5)`.
    pub fn contains(&self, px: f64, py: f64) -> bool {
        px >= -0.5 && py >= -0.5 && px < self.width as f64 - 0.5 && py < self.height as f64 - 0.5
    }

    pub fn pixel_count(&self) -> usize {
        self.width as usize * self.height as usize
    }
}

impl Camera {
    /// Eq. (1): `^C P = R ^W P + t`, with `R`, `t` the inverse of `world_from_camera`.
    pub fn camera_from_world(&self, p_world: DVec3) -> DVec3 {
        self.world_from_camera.rotation.transpose() * (p_world - self.world_from_camera.translation)
    }

    pub fn world_from_camera_point(&self, p_camera: DVec3) -> DVec3 {
        self.world_from_camera.transform_point(p_camera)
    }

    /// Eqs. (1)-(2): depth-space point of a world-frame point.
    pub fn depth_point_from_world(&self, p_world: DVec3) -> DepthPoint {
        self.intrinsics.depth_point_from_camera(self.camera_from_world(p_world))
    }

    /// Eqs. (3) then inverse (1): world-frame point of a depth-space point.
    pub fn world_from_depth_point(&self, q: DepthPoint) -> DVec3 {
        self.world_from_camera_point(self.intrinsics.camera_from_depth_point(q))
    }

    /// World-frame origin and unit direction of the ray through image coordinates `(px, py)`.
    pub fn ray_world(&self, px: f64, py: f64) -> (DVec3, DVec3) {
        let dir = self.world_from_camera.rotation * self.intrinsics.ray_camera(px, py);
        (self.world_from_camera.translation, dir.normalize())
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn camera() -> Camera {
        Camera {
            name: "c".into(),
            intrinsics: Intrinsics { fx: 525.0, fy: 520.0, cx: 319.5, cy: 239.5, width: 640, height: 480 },
            depth_scale: 0.001,
            world_from_camera: Pose {
                rotation: DMat3::from_cols(
                    DVec3::new(0.0, 1.0, 0.0),
                    DVec3::new(0.0, 0.0, -1.0),
                    DVec3::new(-1.0, 0.0, 0.0),
                ),
                translation: DVec3::new(3.5, 0.0, 1.2),
            },
        }
    }

    #[test]
    fn world_depth_round_trip() {
        let c = camera();
        let p = DVec3::new(0.3, -0.2, 0.7);
        let q = c.depth_point_from_world(p);
        assert!((c.world_from_depth_point(q) - p).length() < 1e-12);
        // The camera looks along -x of the world from x = 3.5.
        assert!((q.d - 3.2).abs() < 1e-12);
    }

    #[test]
    fn pixel_centres_are_integers() {
        assert_eq!(pixel_index(0.49), 0);
        assert_eq!(pixel_index(0.5), 1);
        assert_eq!(pixel_index(-0.5), 0);
        assert_eq!(pixel_index(-0.51), -1);
        let c = camera();
        let q = c.intrinsics.depth_point_from_camera(DVec3::new(0.0, 0.0, 2.0));
        assert_eq!((q.px, q.py), (319.5, 239.5));
    }
}
