//! Headless screenshots: one frame of the window drawn offscreen by egui_kittest's wgpu renderer
//! (on lavapipe where there is no GPU) and saved as a PNG.

use std::path::Path;

use egui_kittest::Harness;

use crate::app::InspectorApp;
use crate::state::Inspector;

/// Draws `inspector` in a window of `size` points and returns the pixels.
pub fn render(inspector: Inspector, size: egui::Vec2) -> Result<image::RgbaImage, String> {
    let mut harness = Harness::builder()
        .with_size(size)
        .with_pixels_per_point(1.0)
        .wgpu()
        .build_eframe(|_cc| InspectorApp::new(inspector));
    // Settles layout (sizing passes) before the frame is kept.
    harness.run_ok();
    harness.run_steps(2);
    harness.render()
}

/// Renders `inspector` and writes it to `path`.
pub fn save(inspector: Inspector, size: egui::Vec2, path: &Path) -> Result<(), String> {
    let image = render(inspector, size)?;
    image.save(path).map_err(|e| format!("{}: {e}", path.display()))
}
