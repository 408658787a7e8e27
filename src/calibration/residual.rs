//! The residual image the inspector shows: per principal pixel, principal depth minus the
//! depth of the secondary camera's surface reprojected there.

use crate::camera::{Camera, DepthPoint, Pose, pixel_index};
use crate::frame::CameraFrame;

/// Per principal pixel, row-major: principal depth minus reprojected secondary depth (metres);
/// NaN where no comparison was made.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct ResidualImage {
    pub width: u32,
    pub height: u32,
    pub metres: Vec<f32>,
}

impl ResidualImage {
    /// Pixels compared (finite entries).
    pub fn compared(&self) -> usize {
        self.metres.iter().filter(|r| r.is_finite()).count()
    }
}

/// Every surface pixel `(x, y)` of the secondary camera with depth `d` is lifted (eq. 3), mapped
/// by `principal_from_secondary`, projected into the principal image (eqs. 1-2) and kept in the
/// pixel `pixel_index(p_x), pixel_index(p_y)` that holds it, the nearest winning (the surface the
/// principal camera would see). Where that pixel is a principal surface pixel too, the residual
/// is the principal depth minus the reprojected depth: about zero where both see the same
/// surface, negative where the principal camera sees something in front of it (an occlusion).
/// `*_mask` are the surface masks ([`super::surface::surface_mask`]).
pub fn residual_image(
    principal: &Camera,
    principal_frame: &CameraFrame,
    principal_mask: &[bool],
    secondary: &Camera,
    secondary_frame: &CameraFrame,
    secondary_mask: &[bool],
    principal_from_secondary: &Pose,
) -> ResidualImage {
    let pi = principal.intrinsics;
    let (pw, ph) = (pi.width as i64, pi.height as i64);
    let mut nearest = vec![f32::INFINITY; pi.pixel_count()];
    let si = secondary.intrinsics;
    let depth = &secondary_frame.depth.metres;
    for y in 0..si.height as usize {
        for x in 0..si.width as usize {
            let idx = y * si.width as usize + x;
            if !secondary_mask[idx] {
                continue;
            }
            let p_secondary =
                si.camera_from_depth_point(DepthPoint { px: x as f64, py: y as f64, d: depth[idx] as f64 });
            let p = principal_from_secondary.transform_point(p_secondary);
            if !(p.z > 0.0) {
                continue;
            }
            let q = pi.depth_point_from_camera(p);
            let (gx, gy) = (pixel_index(q.px), pixel_index(q.py));
            if gx < 0 || gy < 0 || gx >= pw || gy >= ph {
                continue;
            }
            let slot = &mut nearest[(gy * pw + gx) as usize];
            *slot = slot.min(q.d as f32);
        }
    }
    let metres = principal_frame
        .depth
        .metres
        .iter()
        .zip(&nearest)
        .zip(principal_mask)
        .map(|((&z, &r), &surface)| if surface && r.is_finite() { z - r } else { f32::NAN })
        .collect();
    ResidualImage { width: pi.width, height: pi.height, metres }
}
