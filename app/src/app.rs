//! The inspector in an eframe window.

use depthgrid::engine::{GpuDevice, Target};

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
    eframe::run_native(
        "depthgrid inspector",
        options,
        Box::new(|cc| {
            let mut state = state;
            // The query shares the window's GPU, by the library's auto rule.
            if let Some(render) = &cc.wgpu_render_state {
                let device = GpuDevice {
                    device: render.device.clone(),
                    queue: render.queue.clone(),
                    info: render.adapter.get_info(),
                };
                let choice = Target::auto_on(device);
                eprintln!("depthgrid-inspector: {}", choice.reason);
                if let Target::Gpu(device) = choice.target {
                    state.use_gpu(device);
                }
            }
            Ok(Box::new(InspectorApp::new(state)))
        }),
    )
}
