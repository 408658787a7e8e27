//! `robot_body.wgsl` on the host: a camera's triangles set up in f64 (`robot::body`), rounded
//! to f32 and binned per `BODY_TILE` tile, then one invocation per pixel (twin:
//! `gpu::cpu::robot_body`).

use super::super::bindings::ROBOT_BODY_ENTRY;
use super::super::error::GpuError;
use super::super::layout::{BODY_TILE, BodyParams, BodyTileEntry, BodyTriangle};
use super::{ComputePipeline, READBACK, STORAGE, UNIFORM, buffer, check_binding, dispatch_grid};
use crate::camera::Camera;
use crate::robot::PosedRobot;
use crate::robot::body::{NEAR_M, TOUCH_M, camera_setups};

/// The pass's input for one camera: its parameters, each tile's entries (`tile_start` has one
/// more element than tiles) and the triangles.
#[derive(Clone, Debug, Default, PartialEq)]
pub struct BodyInput {
    pub params: BodyParams,
    pub tile_start: Vec<u32>,
    pub tile_entries: Vec<BodyTileEntry>,
    pub triangles: Vec<BodyTriangle>,
}

impl BodyInput {
    pub fn new(robot: &PosedRobot, camera: &Camera) -> BodyInput {
        let k = &camera.intrinsics;
        let (tiles_x, tiles_y) = (k.width.div_ceil(BODY_TILE), k.height.div_ceil(BODY_TILE));
        let params = BodyParams {
            width: k.width,
            height: k.height,
            tiles_x,
            tiles_y,
            near: NEAR_M as f32,
            touch: TOUCH_M as f32,
            pad0: 0,
            pad1: 0,
        };
        let setups = camera_setups(robot, camera);
        let triangles: Vec<BodyTriangle> = setups
            .iter()
            .map(|s| BodyTriangle {
                a: [s.edges[0][0] as f32, s.edges[1][0] as f32, s.edges[2][0] as f32, s.det as f32],
                b: [s.edges[0][1] as f32, s.edges[1][1] as f32, s.edges[2][1] as f32, 0.0],
                facing: s.facing,
                ties: s.tie.iter().enumerate().map(|(i, &t)| (t as u32) << i).sum(),
                pad0: 0,
                pad1: 0,
            })
            .collect();
        // Tiles a triangle's pixel box reaches, as a prefix sum.
        let tiles = (tiles_x * tiles_y) as usize;
        let tile_range = |s: &crate::robot::body::Setup| {
            let t = BODY_TILE as i32;
            ((s.u0 / t) as usize..=(s.u1 / t) as usize, (s.v0 / t) as usize..=(s.v1 / t) as usize)
        };
        let mut tile_start = vec![0u32; tiles + 1];
        for s in &setups {
            let (xs, ys) = tile_range(s);
            for y in ys {
                for x in xs.clone() {
                    tile_start[y * tiles_x as usize + x + 1] += 1;
                }
            }
        }
        for t in 0..tiles {
            tile_start[t + 1] += tile_start[t];
        }
        let mut cursor = tile_start.clone();
        let mut tile_entries = vec![BodyTileEntry::default(); tile_start[tiles] as usize];
        for (i, s) in setups.iter().enumerate() {
            let (xs, ys) = tile_range(s);
            for y in ys {
                for x in xs.clone() {
                    let slot = &mut cursor[y * tiles_x as usize + x];
                    // The edge functions at the tile's first pixel, in f64: `a U + b V + c`.
                    let (u, v) = ((x as u32 * BODY_TILE) as f64, (y as u32 * BODY_TILE) as f64);
                    let c = s.edges.map(|[a, b, c]| (a * u + (b * v + c)) as f32);
                    tile_entries[*slot as usize] = BodyTileEntry { c, triangle: i as u32 };
                    *slot += 1;
                }
            }
        }
        BodyInput { params, tile_start, tile_entries, triangles }
    }
}

/// The pipeline and the buffers of one size of input; made again when an input outgrows them.
pub struct RobotBodyPass {
    pipeline: ComputePipeline,
    params: wgpu::Buffer,
    tile_start: wgpu::Buffer,
    tile_entries: wgpu::Buffer,
    triangles: wgpu::Buffer,
    /// Per pixel `(entry, exit)` (metres).
    pub body: wgpu::Buffer,
    /// Where `body` is read back from.
    pub staging: wgpu::Buffer,
    bind: wgpu::BindGroup,
    /// Capacities in elements: tiles + 1, tile entries, triangles, pixels.
    capacity: [u64; 4],
}

impl RobotBodyPass {
    pub fn new(device: &wgpu::Device) -> Self {
        let pipeline = ComputePipeline::new(device, &ROBOT_BODY_ENTRY);
        let params = buffer(device, "robot body params", size_of::<BodyParams>() as u64, UNIFORM);
        let capacity = [16; 4];
        let (tile_start, tile_entries, triangles, body, staging, bind) =
            Self::buffers(&pipeline, device, &params, capacity);
        RobotBodyPass { pipeline, params, tile_start, tile_entries, triangles, body, staging, bind, capacity }
    }

    fn buffers(
        pipeline: &ComputePipeline,
        device: &wgpu::Device,
        params: &wgpu::Buffer,
        [tiles, entries, triangles, pixels]: [u64; 4],
    ) -> (wgpu::Buffer, wgpu::Buffer, wgpu::Buffer, wgpu::Buffer, wgpu::Buffer, wgpu::BindGroup) {
        let tile_start = buffer(device, "robot body tile starts", tiles * 4, STORAGE);
        let tile_entries =
            buffer(device, "robot body tile entries", entries * size_of::<BodyTileEntry>() as u64, STORAGE);
        let triangles = buffer(device, "robot body triangles", triangles * size_of::<BodyTriangle>() as u64, STORAGE);
        let body = buffer(device, "robot body", pixels * 8, STORAGE);
        let staging = buffer(device, "robot body readback", pixels * 8, READBACK);
        let bind = pipeline.bind(
            device,
            &[
                ("params", params),
                ("tile_start", &tile_start),
                ("tile_entries", &tile_entries),
                ("triangles", &triangles),
                ("body", &body),
            ],
        );
        (tile_start, tile_entries, triangles, body, staging, bind)
    }

    /// Queues `input` (buffers grown to hold it; none is bound larger than the device allows).
    pub fn upload(
        &mut self,
        device: &wgpu::Device,
        queue: &wgpu::Queue,
        input: &BodyInput,
        limits: &wgpu::Limits,
    ) -> Result<(), GpuError> {
        let pixels = input.params.width as u64 * input.params.height as u64;
        let needed =
            [input.tile_start.len() as u64, input.tile_entries.len() as u64, input.triangles.len() as u64, pixels];
        check_binding(limits, "the robot body's tile lists", needed[1] * size_of::<BodyTileEntry>() as u64)?;
        check_binding(limits, "the robot body's triangles", needed[2] * size_of::<BodyTriangle>() as u64)?;
        check_binding(limits, "the robot body image", needed[3] * 8)?;
        if needed.iter().zip(&self.capacity).any(|(n, c)| n > c) {
            // Room to grow without a new buffer every frame.
            let capacity: [u64; 4] = std::array::from_fn(|i| needed[i].max(self.capacity[i]) * 5 / 4 + 16);
            (self.tile_start, self.tile_entries, self.triangles, self.body, self.staging, self.bind) =
                Self::buffers(&self.pipeline, device, &self.params, capacity);
            self.capacity = capacity;
        }
        queue.write_buffer(&self.params, 0, bytemuck::bytes_of(&input.params));
        queue.write_buffer(&self.tile_start, 0, bytemuck::cast_slice(&input.tile_start));
        if !input.tile_entries.is_empty() {
            queue.write_buffer(&self.tile_entries, 0, bytemuck::cast_slice(&input.tile_entries));
            queue.write_buffer(&self.triangles, 0, bytemuck::cast_slice(&input.triangles));
        }
        Ok(())
    }

    /// Records the pass over `input`'s tiles and the copy of the image to the staging buffer.
    pub fn record(
        &self,
        encoder: &mut wgpu::CommandEncoder,
        input: &BodyInput,
        limits: &wgpu::Limits,
    ) -> Result<(), GpuError> {
        let tiles = input.params.tiles_x * input.params.tiles_y;
        self.pipeline.record(encoder, &self.bind, dispatch_grid(tiles, limits)?);
        let bytes = input.params.width as u64 * input.params.height as u64 * 8;
        encoder.copy_buffer_to_buffer(&self.body, 0, &self.staging, 0, bytes);
        Ok(())
    }
}
