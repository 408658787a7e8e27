//! The inspector's window: `ui` functions over [`Inspector`], one file per view.

pub mod calibration;
pub mod cameras;
pub mod controls;
pub mod image;
pub mod principal;
pub mod run;
pub mod slices;

use crate::state::{Inspector, View};

/// Draws the whole window (after bringing the analysis up to date).
pub fn show(ui: &mut egui::Ui, inspector: &mut Inspector) {
    inspector.sync();
    egui::Panel::top("views").show(ui, |ui| {
        ui.horizontal(|ui| {
            ui.strong("depthgrid inspector");
            ui.separator();
            for view in View::ALL {
                ui.selectable_value(&mut inspector.view, view, view.title());
            }
        });
    });
    egui::Panel::left("controls").resizable(false).exact_size(270.0).show(ui, |ui| {
        egui::ScrollArea::vertical().show(ui, |ui| controls::show(ui, inspector));
    });
    egui::CentralPanel::default().show(ui, |ui| {
        if let Some(error) = &inspector.error {
            ui.colored_label(egui::Color32::from_rgb(230, 60, 50), format!("Could not load the input: {error}"));
            ui.label("Fix the paths on the left and press Load, or open the bundled scene.");
            ui.separator();
        }
        if inspector.view == View::Run {
            egui::ScrollArea::both().auto_shrink(false).show(ui, |ui| run::show(ui, inspector));
            return;
        }
        if inspector.data.is_none() {
            ui.label("Nothing loaded.");
            return;
        }
        egui::ScrollArea::both().auto_shrink(false).show(ui, |ui| match inspector.view {
            View::Cameras => cameras::show(ui, inspector),
            View::Slices => slices::show(ui, inspector),
            View::Principal => principal::show(ui, inspector),
            View::Calibration => calibration::show(ui, inspector),
            View::Run => run::show(ui, inspector),
        });
    });
    if inspector.live.is_some() {
        // Each draw asks for an answer; the query thread wakes the window with it, and this
        // draws again should it not (no wake: tests, screenshots).
        ui.ctx().request_repaint_after(std::time::Duration::from_millis(16));
    }
}
