//! The inspector in an eframe window.

use crate::state::{GpuDevice, Inspector};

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
            // The query shares the window's GPU, unless that is a software one (lavapipe), on
            // which the CPU path is faster.
            if let Some(render) = &cc.wgpu_render_state {
                let info = render.adapter.get_info();
                if info.device_type != eframe::wgpu::DeviceType::Cpu {
                    state.use_gpu(GpuDevice {
                        device: render.device.clone(),
                        queue: render.queue.clone(),
                        adapter: depthgrid::gpu::describe_adapter(&info),
                    });
                }
            }
            Ok(Box::new(InspectorApp::new(state)))
        }),
    )
}
