//! The robot's body along every pixel's ray on a GPU (`robot_body.wgsl`), on the caller's device.

use std::time::Duration;

use super::context::{GpuContext, read_back, scoped};
use super::error::GpuError;
use super::pass::{BodyInput, RobotBodyPass};
use crate::camera::Camera;
use crate::robot::{BodyImage, PosedRobot};

/// Renders [`BodyImage`]s on a device: the host sets up and bins the triangles
/// ([`BodyInput`]), the GPU resolves every pixel. It keeps handles to the device and queue it
/// is given.
pub struct GpuRobotBody {
    device: wgpu::Device,
    queue: wgpu::Queue,
    limits: wgpu::Limits,
    pass: RobotBodyPass,
    readback: Vec<[f32; 2]>,
    /// Fill the image buffer with NaN before each render, so that a pixel the shader leaves
    /// unwritten cannot pass for one (tests turn it on; it costs an upload).
    pub poison: bool,
    /// How long a readback may wait for the GPU.
    pub timeout: Duration,
}

impl GpuRobotBody {
    pub fn new(device: &wgpu::Device, queue: &wgpu::Queue) -> Result<Self, GpuError> {
        let pass = scoped(device, "building the robot body pipeline", || RobotBodyPass::new(device))?;
        Ok(GpuRobotBody {
            device: device.clone(),
            queue: queue.clone(),
            limits: device.limits(),
            pass,
            readback: Vec::new(),
            poison: false,
            timeout: Duration::from_secs(10),
        })
    }

    pub fn from_context(context: &GpuContext) -> Result<Self, GpuError> {
        GpuRobotBody::new(&context.device, &context.queue)
    }

    /// The robot's body as `camera` sees it (the same as [`crate::robot::render_body`] but for
    /// f32 rounding near triangle edges, see `tests/gpu.rs`).
    pub fn render(&mut self, robot: &PosedRobot, camera: &Camera) -> Result<BodyImage, GpuError> {
        let input = BodyInput::new(robot, camera);
        let pixels = input.params.width as usize * input.params.height as usize;
        if pixels == 0 {
            return Ok(BodyImage::from_parts(input.params.width, input.params.height, Vec::new(), Vec::new()));
        }
        let (device, queue) = (&self.device, &self.queue);
        let (pass, limits, poison) = (&mut self.pass, &self.limits, self.poison);
        let submission = scoped(device, "rendering the robot body", || -> Result<_, GpuError> {
            pass.upload(device, queue, &input, limits)?;
            if poison {
                queue.write_buffer(&pass.body, 0, &vec![0xff; pixels * 8]);
            }
            let mut encoder =
                device.create_command_encoder(&wgpu::CommandEncoderDescriptor { label: Some("robot body") });
            pass.record(&mut encoder, &input, limits)?;
            Ok(queue.submit([encoder.finish()]))
        })??;
        self.readback.resize(pixels, [0.0; 2]);
        read_back(device, &self.pass.staging, submission, &mut self.readback, self.timeout, "reading the robot body")?;
        Ok(BodyImage::from_parts(
            input.params.width,
            input.params.height,
            self.readback.iter().map(|b| b[0]).collect(),
            self.readback.iter().map(|b| b[1]).collect(),
        ))
    }
}
