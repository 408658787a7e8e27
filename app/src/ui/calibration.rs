//! The calibration check: per secondary camera, the residual image (principal depth minus the
//! secondary's reprojected depth), its statistics and a plain verdict.

use depthgrid::calibration::Verdict;
use egui::{Color32, RichText, TextureOptions};

use crate::colormap;
use crate::state::Inspector;
use crate::textures::key_of;
use crate::ui::image;

pub fn show(ui: &mut egui::Ui, inspector: &mut Inspector) {
    let Some(data) = &inspector.data else { return };
    let Some(report) = data.analysis.calibration.clone() else {
        ui.label("Calibration check: computing…");
        return;
    };
    let passed = report.passed();
    let colour = if passed { Color32::from_rgb(60, 200, 90) } else { Color32::from_rgb(235, 60, 50) };
    ui.label(RichText::new(report.summary()).color(colour).strong());
    let o = report.options;
    ui.label(format!(
        "Each secondary camera's pixels are reprojected into {}. A pixel disagrees when |residual| > {:.0} mm + \
         {:.1} mm/m² · z², but occlusions make many disagree in any rig; the verdict judges blocks of {b}×{b} pixels \
         instead: a camera passes when the median |block median residual| is at most {:.0} mm.",
        data.map.rig().principal().name,
        o.threshold_m * 1e3,
        o.threshold_per_m2 * 1e3,
        o.max_block_median_m * 1e3,
        b = depthgrid::calibration::BLOCK,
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
    let width = ui.available_width().clamp(240.0, inspector.max_image_width.max(240.0));
    for check in &report.checks {
        ui.separator();
        let (text, colour) = match check.verdict {
            Verdict::Passed => ("passed", Color32::from_rgb(60, 200, 90)),
            Verdict::Failed => ("failed", Color32::from_rgb(235, 60, 50)),
            Verdict::Inconclusive => ("inconclusive", Color32::from_rgb(240, 200, 40)),
        };
        ui.label(RichText::new(format!("{}: check {text}", check.name)).color(colour).strong());
        ui.label(&check.message);
        let texture = inspector.textures.get(
            ui.ctx(),
            &format!("residual/{}", check.camera),
            key_of((generation, check.camera, check.compared, check.median_abs_m.to_bits())),
            TextureOptions::LINEAR,
            || colormap::residual_image(check.width, check.height, &check.residual),
        );
        let placed = image::show(ui, &texture, width);
        if let Some((x, y)) = placed.hovered_pixel() {
            let r = check.residual[(y * check.width + x) as usize];
            let text = if r.is_finite() {
                format!("pixel ({x}, {y}): {:+.1} mm", r * 1e3)
            } else {
                format!("pixel ({x}, {y}): no comparison")
            };
            placed.response.on_hover_text(text);
        }
    }
}
