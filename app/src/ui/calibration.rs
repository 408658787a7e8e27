//! The calibration check: per secondary camera, the estimated pose error and its verdict, the
//! residual image (principal depth minus the secondary's depth) at the rig's pose and at the
//! corrected one, and the refined rig to save.

use depthgrid::calibration::{CameraCheck, ResidualImage, Verdict, refined_rig};
use egui::{Color32, RichText, TextureOptions};

use crate::colormap;
use crate::state::Inspector;
use crate::textures::key_of;
use crate::ui::image;

const GREEN: Color32 = Color32::from_rgb(60, 200, 90);
const RED: Color32 = Color32::from_rgb(235, 60, 50);
const YELLOW: Color32 = Color32::from_rgb(240, 200, 40);

pub fn show(ui: &mut egui::Ui, inspector: &mut Inspector) {
    let Some(data) = &inspector.data else { return };
    let Some(result) = data.analysis.calibration.clone() else {
        ui.label("Calibration check: computing…");
        // The check runs on a thread of its own; look again shortly.
        ui.ctx().request_repaint_after(std::time::Duration::from_millis(100));
        return;
    };
    let report = match result.as_ref() {
        Ok(report) => report,
        Err(e) => {
            ui.label(RichText::new(format!("Calibration check could not run: {e}")).color(RED));
            return;
        }
    };
    let colour = if report.passed() {
        GREEN
    } else if report.cameras.iter().any(|c| c.verdict == Verdict::Failed) {
        RED
    } else {
        YELLOW
    };
    ui.label(RichText::new(report.summary()).color(colour).strong());
    let o = report.options;
    ui.label(format!(
        "Each secondary camera's surfaces are registered onto {}'s (robust point-to-plane ICP from the rig's \
         pose): a camera passes when the correction is within {:.2}° and {:.0} mm, fails when it is clearly beyond, \
         and is undecided when the shared view cannot tell.",
        data.map.rig().principal().name,
        o.max_rotation_deg,
        o.max_translation_m * 1e3,
    ));
    let scale = colormap::RESIDUAL_SCALE_M * 100.0;
    image::colour_bar(
        ui,
        |t| colormap::residual((t * 2.0 - 1.0) * colormap::RESIDUAL_SCALE_M),
        &format!("-{scale:.0} cm"),
        &format!("+{scale:.0} cm"),
    );
    image::legend(
        ui,
        &[
            (colormap::residual(-colormap::RESIDUAL_SCALE_M), "principal sees nearer".into()),
            (colormap::residual(colormap::RESIDUAL_SCALE_M), "principal sees farther".into()),
            (colormap::NO_COMPARISON, "no comparison".into()),
        ],
    );
    let generation = data.analysis.generation;
    let width = ((ui.available_width() - 16.0) / 2.0).clamp(160.0, inspector.max_image_width.max(160.0));
    for check in &report.cameras {
        ui.separator();
        camera(ui, inspector, generation, check, width);
    }
    if report.cameras.iter().any(|c| c.refinement().is_some()) {
        ui.separator();
        let Some(data) = &inspector.data else { return };
        let refined = refined_rig(data.map.rig(), report);
        ui.label(RichText::new("Refined rig (each failed camera's pose corrected by its estimate):").strong());
        ui.horizontal(|ui| {
            let label = ui.label("save to");
            ui.text_edit_singleline(&mut inspector.fields.refined_rig).labelled_by(label.id);
            if ui.button("Save refined rig").clicked() {
                let path = std::path::PathBuf::from(inspector.fields.refined_rig.trim());
                inspector.error = std::fs::write(&path, refined.to_toml())
                    .err()
                    .map(|e| format!("{}: could not write the refined rig: {e}", path.display()));
            }
        });
    }
}

fn camera(ui: &mut egui::Ui, inspector: &mut Inspector, generation: u64, check: &CameraCheck, width: f32) {
    let (text, colour) = match check.verdict {
        Verdict::Passed => ("passed", GREEN),
        Verdict::Failed => ("failed", RED),
        Verdict::Undecided => ("undecided", YELLOW),
    };
    ui.label(RichText::new(format!("{}: check {text}", check.name)).color(colour).strong());
    ui.label(&check.reason);
    let [ax, ay, az] = check.rotation_axis;
    ui.label(format!(
        "estimated error: {:.2}° about ({ax:+.2}, {ay:+.2}, {az:+.2}), {:.1} mm; overlap {:.0} % ({} points); \
         residual {:.1} mm before, {:.1} mm after",
        check.rotation_error_deg,
        check.translation_error_m * 1e3,
        check.overlap * 100.0,
        check.overlap_points,
        check.residual_before_m * 1e3,
        check.residual_after_m * 1e3,
    ));
    ui.horizontal_top(|ui| {
        for (what, residual) in [("at the rig's pose", &check.residual_before), ("corrected", &check.residual_after)] {
            ui.vertical(|ui| {
                ui.label(what);
                residual_image(ui, inspector, (generation, check.camera, what), residual, width);
            });
        }
    });
}

fn residual_image(
    ui: &mut egui::Ui,
    inspector: &mut Inspector,
    (generation, camera, what): (u64, usize, &str),
    residual: &ResidualImage,
    width: f32,
) {
    let texture = inspector.textures.get(
        ui.ctx(),
        &format!("residual/{camera}/{what}"),
        key_of((generation, camera, residual.compared())),
        TextureOptions::LINEAR,
        || colormap::residual_image(residual.width, residual.height, &residual.metres),
    );
    let placed = image::show(ui, &texture, width);
    if let Some((x, y)) = placed.hovered_pixel() {
        let r = residual.metres[(y * residual.width + x) as usize];
        let text = if r.is_finite() {
            format!("pixel ({x}, {y}): {:+.1} mm", r * 1e3)
        } else {
            format!("pixel ({x}, {y}): no comparison")
        };
        placed.response.on_hover_text(text);
    }
}
