//! The inspector in an eframe window.

use crate::state::Inspector;

pub struct InspectorApp {
    pub state: Inspector,
}

impl InspectorApp {
    pub fn new(state: Inspector) -> Self {
        InspectorApp { state }
    }
}

impl eframe::App for InspectorApp {
    fn ui(&mut self, ui: &mut egui::Ui, _frame: &mut eframe::Frame) {
        crate::ui::show(ui, &mut self.state);
    }
}

/// Opens the window and runs until it is closed.
pub fn run(state: Inspector) -> eframe::Result {
    let options = eframe::NativeOptions {
        viewport: egui::ViewportBuilder::default().with_title("depthgrid inspector").with_inner_size([1400.0, 900.0]),
        ..Default::default()
    };
    eframe::run_native("depthgrid inspector", options, Box::new(|_cc| Ok(Box::new(InspectorApp::new(state)))))
}
