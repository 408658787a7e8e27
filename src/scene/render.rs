//! Exact depth images of a scene: one ray through each pixel centre.

use std::path::Path;

use crate::camera::Camera;
use crate::frame::{CameraFrame, DepthImage, Frame};
use crate::rig::Rig;

use super::world::Scene;

/// A rendered depth image pair, row-major (`index = y * width + x`), in metres of camera-frame
/// `z`, `0.0` where the ray meets nothing.
#[derive(Clone, Debug, PartialEq)]
pub struct DepthRender {
    pub width: usize,
    pub height: usize,
    /// Depth of the nearest surface: what an ideal sensor measures.
    pub depth: Vec<f32>,
    /// Depth of the nearest robot surface, whatever lies in front of it: the robot's own depth
    /// image, as a robot model rendered from the joint positions would give it.
    pub robot: Vec<f32>,
}

impl DepthRender {
    pub fn index(&self, x: usize, y: usize) -> usize {
        y * self.width + x
    }
}

/// Rows rendered per thread; two threads halve the wall time without oversubscribing a test run.
const THREADS: usize = 2;

impl Scene {
    /// Renders the z-depth seen by `camera` through every pixel centre `(x, y)` (integer image
    /// coordinates, errata item 7). The ray through `(x, y)` has camera-frame direction
    /// `r = ((x - cx) / fx, (y - cy) / fy, 1)`; a hit at distance `t` along the unit direction lies
    /// at depth `z = t / |r|` (metres).
    pub fn render(&self, camera: &Camera) -> DepthRender {
        let i = &camera.intrinsics;
        let (width, height) = (i.width as usize, i.height as usize);
        let mut depth = vec![0.0f32; width * height];
        let mut robot = vec![0.0f32; width * height];
        let rows_per_chunk = height.div_ceil(THREADS).max(1);
        let pose = &camera.world_from_camera;
        let render_rows = |y0: usize, depth: &mut [f32], robot: &mut [f32]| {
            for (k, (d_row, r_row)) in depth.chunks_mut(width).zip(robot.chunks_mut(width)).enumerate() {
                let y = (y0 + k) as f64;
                for (x, (d, r)) in d_row.iter_mut().zip(r_row.iter_mut()).enumerate() {
                    let ray_camera = i.ray_camera(x as f64, y);
                    let len = ray_camera.length();
                    let dir = pose.rotation * (ray_camera / len);
                    let origin = pose.translation;
                    *d = self.nearest_hit(origin, dir).map_or(0.0, |h| (h.t / len) as f32);
                    *r = self.nearest_robot_hit(origin, dir).map_or(0.0, |h| (h.t / len) as f32);
                }
            }
        };
        std::thread::scope(|s| {
            let chunks = depth.chunks_mut(rows_per_chunk * width).zip(robot.chunks_mut(rows_per_chunk * width));
            for (n, (d, r)) in chunks.enumerate() {
                let render_rows = &render_rows;
                s.spawn(move || render_rows(n * rows_per_chunk, d, r));
            }
        });
        DepthRender { width, height, depth, robot }
    }
}

impl Scene {
    /// One camera's frame: the rendered depth as `measure` changes it (a sensor model: noise,
    /// dropouts; nothing for an ideal sensor), and the exact robot depth.
    pub fn camera_frame(&self, camera: &Camera, measure: impl FnOnce(&mut DepthRender)) -> CameraFrame {
        let mut render = self.render(camera);
        measure(&mut render);
        let i = camera.intrinsics;
        let image =
            |m: Vec<f32>| DepthImage::from_metres(i.width, i.height, m).expect("a render has its camera's size");
        CameraFrame { depth: image(render.depth), robot: Some(image(render.robot)), robot_exit: None }
    }

    /// Every camera of `rig`, each measured by `measure` (see [`Scene::camera_frame`]); with the
    /// robot's body from its model where the scene has one ([`Scene::robot`]).
    pub fn frame(&self, rig: &Rig, mut measure: impl FnMut(&Camera, &mut DepthRender)) -> Frame {
        let cameras = rig.cameras.iter().map(|c| self.camera_frame(c, |r| measure(c, r))).collect();
        let frame = Frame::new(rig, cameras, Path::new("<rendered>")).expect("renders of the rig's own cameras fit it");
        match &self.robot {
            Some(robot) => frame.with_robot_body(rig, robot),
            None => frame,
        }
    }
}
