//! The surveillance window, eqs. (8)-(9) and errata item 1.

use glam::DVec3;

use crate::camera::{Intrinsics, pixel_index};

/// An inclusive pixel rectangle `x0..=x1`, `y0..=y1` of the principal image.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct PixelWindow {
    pub x0: u32,
    pub y0: u32,
    pub x1: u32,
    pub y1: u32,
}

impl PixelWindow {
    pub fn whole(i: &Intrinsics) -> Self {
        PixelWindow { x0: 0, y0: 0, x1: i.width - 1, y1: i.height - 1 }
    }

    pub fn contains(&self, x: u32, y: u32) -> bool {
        (self.x0..=self.x1).contains(&x) && (self.y0..=self.y1).contains(&y)
    }

    pub fn pixel_count(&self) -> usize {
        (self.x1 - self.x0 + 1) as usize * (self.y1 - self.y0 + 1) as usize
    }
}

/// The principal pixels whose frustum meets the cube of side `2 rho` (metres) centred on
/// `p_camera` (principal frame, metres): the bounding box of the projections of the cube's 8
/// corners (errata item 1), clamped to the image. A pixel `i` is taken when its area
/// `[i - 0.5, i + 0.5)` meets the box. When the cube reaches the camera plane
/// (`z - rho <= 0`) the window is the whole image. `None` when the cube misses the image.
pub fn surveillance_window(i: &Intrinsics, p_camera: DVec3, rho: f64) -> Option<PixelWindow> {
    if p_camera.z - rho <= 0.0 {
        return Some(PixelWindow::whole(i));
    }
    let (mut umin, mut umax, mut vmin, mut vmax) = (f64::INFINITY, f64::NEG_INFINITY, f64::INFINITY, f64::NEG_INFINITY);
    for c in 0..8 {
        let s = |bit: usize| if c & bit == 0 { -rho } else { rho };
        let q = i.depth_point_from_camera(p_camera + DVec3::new(s(1), s(2), s(4)));
        umin = umin.min(q.px);
        umax = umax.max(q.px);
        vmin = vmin.min(q.py);
        vmax = vmax.max(q.py);
    }
    clamp_window(i, umin, umax, vmin, vmax)
}

/// Eqs. (8)-(9) as printed: `[p_x - x_s/2, p_x + x_s/2]` with `x_s = rho f s_x / (d_p - rho)`,
/// which covers only half of the cube's near face and ignores the off-axis asymmetry. Kept for
/// comparison; the query uses [`surveillance_window`].
pub fn surveillance_window_printed(i: &Intrinsics, p_camera: DVec3, rho: f64) -> Option<PixelWindow> {
    if p_camera.z - rho <= 0.0 {
        return Some(PixelWindow::whole(i));
    }
    let q = i.depth_point_from_camera(p_camera);
    let xs = rho * i.fx / (q.d - rho);
    let ys = rho * i.fy / (q.d - rho);
    clamp_window(i, q.px - xs / 2.0, q.px + xs / 2.0, q.py - ys / 2.0, q.py + ys / 2.0)
}

fn clamp_window(i: &Intrinsics, umin: f64, umax: f64, vmin: f64, vmax: f64) -> Option<PixelWindow> {
    let (w, h) = (i.width as i64 - 1, i.height as i64 - 1);
    let (x0, x1) = (pixel_index(umin).max(0), pixel_index(umax).min(w));
    let (y0, y1) = (pixel_index(vmin).max(0), pixel_index(vmax).min(h));
    (x0 <= x1 && y0 <= y1).then_some(PixelWindow { x0: x0 as u32, y0: y0 as u32, x1: x1 as u32, y1: y1 as u32 })
}
