//! Colours of depth, residuals and cell classes.

use egui::{Color32, ColorImage};

use crate::analysis::{CellClass, Slice};

/// Invalid pixels (no measurement: unknown space).
pub const INVALID: Color32 = Color32::from_rgb(255, 0, 255);
/// Pixels with no comparison in a residual image.
pub const NO_COMPARISON: Color32 = Color32::from_rgb(40, 40, 40);

/// The turbo colormap (Mikhailov 2019, polynomial fit) at `t` in `[0, 1]`: near is blue, far red.
pub fn turbo(t: f32) -> Color32 {
    let t = t.clamp(0.0, 1.0);
    let poly = |c: [f32; 6]| c[0] + t * (c[1] + t * (c[2] + t * (c[3] + t * (c[4] + t * c[5]))));
    let r = poly([0.135_721_4, 4.615_392_6, -42.660_324, 132.131_08, -152.942_4, 59.286_38]);
    let g = poly([0.091_402_61, 2.194_188_4, 4.842_966_6, -14.185_033, 4.277_298_6, 2.829_566]);
    let b = poly([0.106_673_3, 12.641_946, -60.582_05, 110.362_76, -89.903_11, 27.348_25]);
    let byte = |v: f32| (v.clamp(0.0, 1.0) * 255.0).round() as u8;
    Color32::from_rgb(byte(r), byte(g), byte(b))
}

/// A depth image (metres, `0` invalid) in turbo over `[near, far]`, invalid pixels [`INVALID`],
/// robot pixels (`robot[i]`) lightened.
pub fn depth_image(width: u32, height: u32, metres: &[f32], robot: Option<&[bool]>, near: f32, far: f32) -> ColorImage {
    let pixels = metres
        .iter()
        .enumerate()
        .map(|(i, &d)| {
            if !(d > 0.0) {
                return INVALID;
            }
            let c = turbo((d - near) / (far - near));
            if robot.is_some_and(|r| r[i]) { c.lerp_to_gamma(Color32::WHITE, 0.6) } else { c }
        })
        .collect();
    ColorImage::new([width as usize, height as usize], pixels)
}

/// Largest absolute residual of the colour scale (metres).
pub const RESIDUAL_SCALE_M: f32 = 0.10;

/// A signed residual (metres): blue where the principal camera sees nearer than the
/// reprojection, red where farther, white at zero; NaN [`NO_COMPARISON`].
pub fn residual(r: f32) -> Color32 {
    if !r.is_finite() {
        return NO_COMPARISON;
    }
    let t = (r / RESIDUAL_SCALE_M).clamp(-1.0, 1.0);
    if t < 0.0 {
        Color32::WHITE.lerp_to_gamma(Color32::from_rgb(30, 80, 220), -t)
    } else {
        Color32::WHITE.lerp_to_gamma(Color32::from_rgb(220, 40, 30), t)
    }
}

pub fn residual_image(width: u32, height: u32, residuals: &[f32]) -> ColorImage {
    ColorImage::new([width as usize, height as usize], residuals.iter().map(|&r| residual(r)).collect())
}

const CLEARED: [Color32; 4] = [
    Color32::from_rgb(70, 190, 90),
    Color32::from_rgb(40, 170, 170),
    Color32::from_rgb(160, 205, 60),
    Color32::from_rgb(20, 120, 60),
];

pub fn cell_class(class: CellClass) -> Color32 {
    match class {
        CellClass::Free => Color32::from_rgb(236, 236, 236),
        CellClass::Surface => Color32::from_rgb(15, 15, 15),
        CellClass::Robot => Color32::from_rgb(60, 110, 230),
        CellClass::GrayPrincipalOnly => Color32::from_rgb(140, 140, 140),
        CellClass::GrayConfirmed => Color32::from_rgb(235, 145, 40),
        CellClass::GrayNotSeen => Color32::from_rgb(205, 50, 60),
        CellClass::ClearedBy(s) => CLEARED[s % CLEARED.len()],
    }
}

pub fn slice_image(slice: &Slice) -> ColorImage {
    ColorImage::new(
        [slice.width as usize, slice.height as usize],
        slice.classes.iter().map(|&c| cell_class(c)).collect(),
    )
}

/// Colour of a control point's marks by its status.
pub fn status(status: depthgrid::query::Status) -> Color32 {
    use depthgrid::query::Status;
    match status {
        Status::Obstacle => Color32::from_rgb(255, 60, 40),
        Status::Clear => Color32::from_rgb(60, 220, 90),
        Status::Unmonitored => Color32::from_rgb(255, 210, 0),
        Status::OutsideView | Status::BehindCamera | Status::OutsideGrid | Status::Unknown => {
            Color32::from_rgb(255, 0, 255)
        }
    }
}
