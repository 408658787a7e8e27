//! Grid slices: a row slice (`gx × gd` at a fixed `gy`, the paper's Fig. 5) and a depth slice
//! (`gx × gy` at a fixed `gd`), each cell coloured by its state, with a legend and the cell under
//! the pointer explained.

use egui::{Color32, Stroke, TextureOptions, pos2};

use crate::analysis::{CellClass, Slice, SliceKey};
use crate::colormap;
use crate::state::Inspector;
use crate::textures::key_of;
use crate::ui::image;

pub fn show(ui: &mut egui::Ui, inspector: &mut Inspector) {
    let Some(data) = &inspector.data else { return };
    let rig = data.map.rig();
    let mut entries = vec![
        (colormap::cell_class(CellClass::Free), format!("free (seen by {})", rig.principal().name)),
        (colormap::cell_class(CellClass::Surface), "observed surface".into()),
        (colormap::cell_class(CellClass::Robot), "robot".into()),
        (colormap::cell_class(CellClass::GrayPrincipalOnly), "gray, principal camera only".into()),
        (colormap::cell_class(CellClass::GrayConfirmed), "gray, confirmed by every secondary seeing it".into()),
        (colormap::cell_class(CellClass::GrayNotSeen), "gray, seen by no secondary".into()),
    ];
    for (s, camera) in rig.secondaries().iter().enumerate() {
        entries.push((colormap::cell_class(CellClass::ClearedBy(s)), format!("cleared by {}", camera.name)));
    }
    image::legend(ui, &entries);
    let (row_key, depth_key) = (inspector.row_key(), inspector.depth_key());
    let width = ((ui.available_width() - 24.0) / 2.0).clamp(200.0, inspector.max_image_width.max(200.0));
    let mut hovered = None;
    ui.horizontal_top(|ui| {
        for (key, title) in [(row_key, "Row slice"), (depth_key, "Depth slice")] {
            ui.vertical(|ui| {
                if let Some(cell) = slice_panel(ui, inspector, key, title, width) {
                    hovered = Some(cell);
                }
            });
        }
    });
    let cell = hovered.and_then(|(gx, gy, gd)| inspector.inspect_cell(gx, gy, gd));
    inspector.hovered = cell;
}

/// Draws one slice; returns the cell under the pointer.
fn slice_panel(
    ui: &mut egui::Ui,
    inspector: &mut Inspector,
    key: SliceKey,
    title: &str,
    width: f32,
) -> Option<(u32, u32, u32)> {
    let data = inspector.data.as_ref()?;
    let Some(slice) = data.analysis.slice(key) else {
        ui.label(format!("{title}: computing…"));
        return None;
    };
    let grid = data.map.grid();
    let s = inspector.settings;
    let caption = match key.axis {
        crate::analysis::SliceAxis::Row { gy } => format!("{title} at gy = {gy}: gx across, gd (depth) down"),
        crate::analysis::SliceAxis::Depth { gd } => {
            format!("{title} at gd = {gd} ({:.2}–{:.2} m): gx across, gy down", grid.near(gd), grid.far(gd))
        }
    };
    ui.strong(caption);
    let name = match key.axis {
        crate::analysis::SliceAxis::Row { .. } => "row slice",
        crate::analysis::SliceAxis::Depth { .. } => "depth slice",
    };
    ui.label(format!("{name}: {} gray cells", slice.gray_count()));
    let texture_key = key_of((data.analysis.generation, key));
    let texture =
        inspector.textures.get(ui.ctx(), name, texture_key, TextureOptions::NEAREST, || colormap::slice_image(slice));
    let placed = image::show(ui, &texture, width);
    // Where the other slice cuts this one.
    let stroke = Stroke::new(1.0, Color32::from_rgb(255, 0, 200));
    let line_y = match key.axis {
        crate::analysis::SliceAxis::Row { .. } => s.depth_gd,
        crate::analysis::SliceAxis::Depth { .. } => s.row_gy,
    };
    let y = placed.to_screen(0.0, line_y as f64).y;
    ui.painter().line_segment([pos2(placed.rect.min.x, y), pos2(placed.rect.max.x, y)], stroke);
    counts(ui, inspector, slice);
    let (u, v) = placed.hovered_pixel()?;
    Some(Slice::cell_at(key.axis, u, v))
}

fn counts(ui: &mut egui::Ui, inspector: &Inspector, slice: &Slice) {
    let Some(data) = &inspector.data else { return };
    let mut text = format!(
        "surface {}, robot {}, gray: principal only {}, confirmed {}, unseen {}",
        slice.count(CellClass::Surface),
        slice.count(CellClass::Robot),
        slice.count(CellClass::GrayPrincipalOnly),
        slice.count(CellClass::GrayConfirmed),
        slice.count(CellClass::GrayNotSeen)
    );
    for (s, camera) in data.map.rig().secondaries().iter().enumerate() {
        text += &format!(", cleared by {} {}", camera.name, slice.count(CellClass::ClearedBy(s)));
    }
    ui.small(text);
}
