//! The side panel: input, settings, camera switches, live mode and the cell under the pointer.

use depthgrid::query::{PrincipalView, SecondaryVerdict};

use crate::inputs::Inputs;
use crate::state::{HoveredCell, Inspector};

pub fn show(ui: &mut egui::Ui, inspector: &mut Inspector) {
    input(ui, inspector);
    if inspector.data.is_none() {
        return;
    }
    ui.separator();
    settings(ui, inspector);
    ui.separator();
    live(ui, inspector);
    if let Some(cell) = &inspector.hovered {
        ui.separator();
        ui.strong("Cell under the pointer");
        hovered_cell(ui, inspector, cell);
    }
}

fn input(ui: &mut egui::Ui, inspector: &mut Inspector) {
    ui.strong("Input");
    if let Some(data) = &inspector.data {
        ui.label(format!("Showing: {}", data.source));
    }
    egui::Grid::new("paths").num_columns(2).show(ui, |ui| {
        for (label, field) in [
            ("rig", &mut inspector.fields.rig),
            ("frames", &mut inspector.fields.frames),
            ("points", &mut inspector.fields.points),
        ] {
            ui.label(label);
            ui.add(egui::TextEdit::singleline(field).desired_width(190.0).hint_text("path"));
            ui.end_row();
        }
    });
    ui.horizontal(|ui| {
        if ui.button("Load").clicked() {
            let inputs = Inputs::load(&inspector.fields.to_paths());
            inspector.set_inputs(inputs);
        }
        if ui.button("Bundled scene").clicked() {
            inspector.set_inputs(Ok(Inputs::bundled()));
        }
    });
}

fn settings(ui: &mut egui::Ui, inspector: &mut Inspector) {
    let Some(data) = &inspector.data else { return };
    let rig = data.map.rig().clone();
    let grid = data.map.grid().clone();
    let i = rig.principal().intrinsics;
    ui.strong("Settings");
    ui.add(egui::Slider::new(&mut inspector.settings.rho, 0.05..=1.0).step_by(0.01).text("rho (m)"));
    ui.add(egui::Slider::new(&mut inspector.settings.row_gy, 0..=i.height - 1).text("row slice gy"));
    ui.add(egui::Slider::new(&mut inspector.settings.depth_gd, 0..=grid.cells() - 1).text("depth slice gd"));
    let gd = inspector.settings.depth_gd;
    ui.label(format!("depth cell {gd}: {:.3}–{:.3} m", grid.near(gd), grid.far(gd)));
    ui.add_space(4.0);
    ui.label(format!("Principal camera: {}", rig.principal().name));
    if rig.secondaries().is_empty() {
        ui.label("No secondary camera: all gray area is an obstacle.");
    }
    for (s, camera) in rig.secondaries().iter().enumerate() {
        let mut enabled = inspector.secondary_enabled(s);
        if ui.checkbox(&mut enabled, format!("use {}", camera.name)).changed() {
            inspector.set_secondary_enabled(s, enabled);
        }
    }
}

fn live(ui: &mut egui::Ui, inspector: &mut Inspector) {
    ui.strong("Live");
    let mut on = inspector.live.is_some();
    if ui.checkbox(&mut on, "animate the bundled scene").changed() {
        if on {
            inspector.start_live(Some(ui.ctx().clone()));
        } else {
            inspector.stop_live();
        }
    }
    let Some(live) = &mut inspector.live else { return };
    ui.checkbox(&mut live.paused, "pause");
    let points = inspector.data.as_ref().map_or(0, |d| d.points.len());
    match (live.query_rate.per_second(), live.query_rate.mean()) {
        (Some(rate), Some(mean)) => {
            ui.label(format!(
                "query rate: {rate:.0} cycles/s ({:.2} ms for {points} points)",
                mean.as_secs_f64() * 1e3
            ));
        }
        _ => {
            ui.label("query rate: waiting for the first frame");
        }
    }
    if let Some(frame) = &live.latest {
        ui.label(format!(
            "t = {:.2} s; frame {:.0} ms (render, evidence, query)",
            frame.t,
            frame.frame_time.as_secs_f64() * 1e3
        ));
    }
}

/// The library's account of one cell: indices, depth span and each camera's verdict.
pub fn hovered_cell(ui: &mut egui::Ui, inspector: &Inspector, cell: &HoveredCell) {
    let Some(data) = &inspector.data else { return };
    let rig = data.map.rig();
    ui.label(format!("cell (gx, gy, gd) = ({}, {}, {})", cell.gx, cell.gy, cell.gd));
    ui.label(format!("depth {:.3}–{:.3} m in {}", cell.near, cell.far, rig.principal().name));
    let principal = match cell.state.principal {
        PrincipalView::Free => "free (in front of the measured surface)",
        PrincipalView::Surface => "the measured surface",
        PrincipalView::Robot => "the robot",
        PrincipalView::Gray => "gray area (hidden or unknown)",
    };
    ui.label(format!("{}: {principal}", rig.principal().name));
    for (s, camera) in rig.secondaries().iter().enumerate() {
        let verdict = match cell.state.verdicts.get(s).copied().flatten() {
            Some(SecondaryVerdict::Clears) => "clears it (sees beyond it)".to_string(),
            Some(SecondaryVerdict::Confirms) => "confirms it".to_string(),
            Some(SecondaryVerdict::NotSeen) => "does not see all of it".to_string(),
            None if !inspector.secondary_enabled(s) => "switched off".to_string(),
            None => "not asked (the cell is not gray)".to_string(),
        };
        ui.label(format!("{}: {verdict}", camera.name));
        if let Some(Some(fp)) = cell.footprints.get(s) {
            ui.label(format!(
                "    pixels x {}..={}, y {}..={}, depth {:.3}–{:.3} m",
                fp.x0, fp.x1, fp.y0, fp.y1, fp.d_start, fp.d_end
            ));
        }
    }
    ui.label(if cell.state.obstacle { "obstacle: yes" } else { "obstacle: no" });
}
