//! The principal image with each control point, its surveillance window and a line to its nearest
//! obstacle (the paper's Figs. 8, 12, 13), and a table of the results.

use depthgrid::query::{Status, surveillance_window};
use egui::{Align2, Color32, FontId, Rect, Stroke, StrokeKind, TextureOptions};

use crate::colormap;
use crate::state::Inspector;
use crate::textures::key_of;
use crate::ui::cameras::{FAR_M, NEAR_M};
use crate::ui::image;

pub fn show(ui: &mut egui::Ui, inspector: &mut Inspector) {
    let Some(data) = &inspector.data else { return };
    let analysis = &data.analysis;
    let rig = data.map.rig();
    let principal = rig.principal();
    let i = principal.intrinsics;
    let depth = &analysis.frame.cameras[0].depth;
    let texture = inspector.textures.get(
        ui.ctx(),
        "depth/0",
        key_of(("depth", analysis.generation, 0usize)),
        TextureOptions::LINEAR,
        || {
            let robot: Vec<bool> =
                analysis.evidence.kinds()[0].iter().map(|k| *k == depthgrid::frame::PixelKind::Robot).collect();
            colormap::depth_image(depth.width, depth.height, &depth.metres, Some(&robot), NEAR_M, FAR_M)
        },
    );
    ui.strong(format!("{} (principal): control points, surveillance windows, nearest obstacles", principal.name));
    image::legend(
        ui,
        &[
            (colormap::status(Status::Obstacle), "obstacle within rho".into()),
            (colormap::status(Status::Clear), "clear".into()),
            (colormap::status(Status::Unmonitored), "unmonitored space nearest".into()),
            (colormap::status(Status::OutsideView), "not evaluated (distance 0)".into()),
        ],
    );
    let width = ui.available_width().min(inspector.max_image_width).clamp(240.0, i.width as f32);
    let placed = image::show(ui, &texture, width);
    let painter = ui.painter_at(placed.rect);
    for (point, result) in analysis.points.iter().zip(&analysis.results) {
        let colour = colormap::status(result.status);
        let p_camera = principal.camera_from_world(point.position);
        if !(p_camera.z > 0.0) {
            continue;
        }
        if let Some(w) = surveillance_window(&i, p_camera, point.rho) {
            let rect = Rect::from_min_max(
                placed.to_screen(w.x0 as f64 - 0.5, w.y0 as f64 - 0.5),
                placed.to_screen(w.x1 as f64 + 0.5, w.y1 as f64 + 0.5),
            );
            painter.rect_stroke(rect, 0.0, Stroke::new(1.0, colour.gamma_multiply(0.7)), StrokeKind::Inside);
        }
        let q = i.depth_point_from_camera(p_camera);
        let at = placed.to_screen(q.px, q.py);
        if let Some(nearest) = result.nearest {
            let n = principal.depth_point_from_world(nearest);
            if n.d > 0.0 {
                let to = placed.to_screen(n.px, n.py);
                painter.line_segment([at, to], Stroke::new(2.0, colour));
                painter.circle_filled(to, 2.5, colour);
            }
        }
        painter.circle_filled(at, 4.0, Color32::BLACK);
        painter.circle_filled(at, 3.0, colour);
        painter.text(
            at + egui::vec2(5.0, -5.0),
            Align2::LEFT_BOTTOM,
            &point.id,
            FontId::proportional(11.0),
            Color32::WHITE,
        );
    }
    ui.add_space(6.0);
    table(ui, inspector);
}

fn table(ui: &mut egui::Ui, inspector: &Inspector) {
    let Some(data) = &inspector.data else { return };
    let analysis = &data.analysis;
    if analysis.points.is_empty() {
        ui.label("No control points: give --points.");
        return;
    }
    // Live mode knows the points' own radii: clearance = distance - radius.
    let radii = (inspector.live.as_ref().and_then(|l| l.latest.as_ref()))
        .map(|a| a.radii.clone())
        .filter(|r| r.len() == analysis.points.len() && r.iter().any(Option::is_some));
    let columns = if radii.is_some() { 6 } else { 5 };
    egui::Grid::new("results").striped(true).num_columns(columns).show(ui, |ui| {
        let mut headers = vec!["point", "distance (m)"];
        if radii.is_some() {
            headers.push("clearance (m)");
        }
        headers.extend(["direction (world)", "count", "status"]);
        for h in headers {
            ui.strong(h);
        }
        ui.end_row();
        for (n, (point, r)) in analysis.points.iter().zip(&analysis.results).enumerate() {
            ui.label(&point.id);
            ui.label(if r.distance.is_finite() { format!("{:.3}", r.distance) } else { "inf".into() });
            if let Some(radii) = &radii {
                ui.label(match radii[n] {
                    Some(radius) if r.status.is_evaluated() && r.distance.is_finite() => {
                        format!("{:+.3}", r.distance - radius)
                    }
                    Some(_) if r.distance.is_finite() => "-".into(),
                    _ => "".into(),
                });
            }
            ui.label(format!("({:+.2}, {:+.2}, {:+.2})", r.direction.x, r.direction.y, r.direction.z));
            ui.label(r.count.to_string());
            ui.colored_label(colormap::status(r.status), format!("{:?}", r.status));
            ui.end_row();
        }
    });
    ui.label(format!(
        "{} points, rho {:.2} m, query {:.2} ms on {}",
        analysis.points.len(),
        analysis.settings.rho,
        analysis.query_time.as_secs_f64() * 1e3,
        inspector.backend()
    ));
}
