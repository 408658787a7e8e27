//! One struct per compute pipeline, built once per device: the pipeline and its bind group
//! layout, labelled after the pass. Layouts come from the shaders themselves (wgpu derives them),
//! so no binding list is kept by hand.

use super::layout::shader_source;

/// A compute pipeline and the layout of its group 0.
#[derive(Debug)]
pub struct ComputePipeline {
    pub label: &'static str,
    pub pipeline: wgpu::ComputePipeline,
    pub bind_group_layout: wgpu::BindGroupLayout,
}

impl ComputePipeline {
    fn new(device: &wgpu::Device, module: &wgpu::ShaderModule, label: &'static str) -> Self {
        let pipeline = device.create_compute_pipeline(&wgpu::ComputePipelineDescriptor {
            label: Some(label),
            layout: None,
            module,
            entry_point: Some(label),
            compilation_options: wgpu::PipelineCompilationOptions::default(),
            cache: None,
        });
        let bind_group_layout = pipeline.get_bind_group_layout(0);
        ComputePipeline { label, pipeline, bind_group_layout }
    }

    /// A bind group with `buffers[n]` at binding `n`, the order the shader declares them in.
    pub fn bind(&self, device: &wgpu::Device, buffers: &[&wgpu::Buffer]) -> wgpu::BindGroup {
        let entries: Vec<wgpu::BindGroupEntry> = buffers
            .iter()
            .enumerate()
            .map(|(n, b)| wgpu::BindGroupEntry { binding: n as u32, resource: b.as_entire_binding() })
            .collect();
        device.create_bind_group(&wgpu::BindGroupDescriptor {
            label: Some(self.label),
            layout: &self.bind_group_layout,
            entries: &entries,
        })
    }
}

fn module(device: &wgpu::Device, name: &'static str) -> wgpu::ShaderModule {
    let source = shader_source(name).expect("every pass is in layout::SHADERS");
    device.create_shader_module(wgpu::ShaderModuleDescriptor {
        label: Some(name),
        source: wgpu::ShaderSource::Wgsl(source.into()),
    })
}

/// Every pipeline of the GPU path.
#[derive(Debug)]
pub struct Pipelines {
    pub corner_rays: ComputePipeline,
    pub visible_intervals: ComputePipeline,
    pub frame_evidence: ComputePipeline,
    pub query: ComputePipeline,
    pub query_reduce: ComputePipeline,
}

impl Pipelines {
    pub fn new(device: &wgpu::Device) -> Self {
        let map_build = module(device, "map_build");
        Pipelines {
            corner_rays: ComputePipeline::new(device, &map_build, "corner_rays"),
            visible_intervals: ComputePipeline::new(device, &map_build, "visible_intervals"),
            frame_evidence: ComputePipeline::new(device, &module(device, "frame_evidence"), "frame_evidence"),
            query: ComputePipeline::new(device, &module(device, "query"), "query"),
            query_reduce: ComputePipeline::new(device, &module(device, "query_reduce"), "query_reduce"),
        }
    }
}
