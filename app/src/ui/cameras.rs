//! Every camera's depth image in a colormap, invalid pixels marked.

use depthgrid::frame::PixelKind;
use egui::TextureOptions;

use crate::colormap;
use crate::state::Inspector;
use crate::textures::key_of;
use crate::ui::image;

/// Depth range of the colormap (metres).
pub const NEAR_M: f32 = 0.5;
pub const FAR_M: f32 = 6.0;

pub fn show(ui: &mut egui::Ui, inspector: &mut Inspector) {
    let Some(data) = &inspector.data else { return };
    let analysis = &data.analysis;
    let rig = data.map.rig();
    let count = rig.cameras.len().max(1) as f32;
    let width =
        ((ui.available_width() - 8.0 * (count - 1.0)) / count).clamp(160.0, inspector.max_image_width.max(160.0));
    image::colour_bar(ui, colormap::turbo, &format!("{NEAR_M} m"), &format!("{FAR_M} m"));
    image::legend(
        ui,
        &[
            (colormap::INVALID, "invalid (unknown)".into()),
            (colormap::turbo(0.5).lerp_to_gamma(egui::Color32::WHITE, 0.6), "robot pixel (lightened)".into()),
        ],
    );
    ui.horizontal_top(|ui| {
        for (k, camera) in rig.cameras.iter().enumerate() {
            let depth = &analysis.frame.cameras[k].depth;
            let kinds = &analysis.evidence.kinds()[k];
            let robot: Vec<bool> = kinds.iter().map(|k| *k == PixelKind::Robot).collect();
            let texture = inspector.textures.get(
                ui.ctx(),
                &format!("depth/{k}"),
                key_of(("depth", analysis.generation, k)),
                TextureOptions::LINEAR,
                || colormap::depth_image(depth.width, depth.height, &depth.metres, Some(&robot), NEAR_M, FAR_M),
            );
            ui.vertical(|ui| {
                let role = if k == 0 { "principal" } else { "secondary" };
                ui.strong(format!("{} ({role})", camera.name));
                let invalid = depth.metres.len() - depth.valid_count();
                let robot_count = robot.iter().filter(|r| **r).count();
                ui.label(format!("{}×{}, {invalid} invalid, {robot_count} robot pixels", depth.width, depth.height));
                let placed = image::show(ui, &texture, width);
                if let Some((x, y)) = placed.hovered_pixel() {
                    let d = depth.at(x, y);
                    let kind = match kinds[(y * depth.width + x) as usize] {
                        PixelKind::Invalid => "invalid",
                        PixelKind::Surface => "surface",
                        PixelKind::Robot => "robot",
                    };
                    placed.response.on_hover_text(format!("pixel ({x}, {y}): {d:.3} m, {kind}"));
                }
            });
        }
    });
}
