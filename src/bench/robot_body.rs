//! The robot's body for every camera of the bundled rig (issue 9): the bundled arm at the
//! bundled frame's joints and a 6-link arm of binary-STL meshes of about 15,000 triangles,
//! rendered by a [`BodyRenderer`] kept from frame to frame (the cameras at once), and by the
//! GPU pass on each GPU target.

use std::hint::black_box;

use crate::camera::Pose;
use crate::engine::Target;
use crate::error::Error;
use crate::gpu::GpuRobotBody;
use crate::robot::synthetic::{arm_joint_names, write_mesh_arm};
use crate::robot::{BodyImage, BodyRenderer, JointPositions, LoadOptions, PosedRobot, RobotModel};
use crate::scene::bundled;

use super::report::RobotBodyTiming;
use super::timing::{Repeat, measure};

/// The mesh arm's links and triangles per link: 14,700 triangles in all.
const MESH_LINKS: usize = 6;
const MESH_TRIANGLES_PER_LINK: usize = 2_600;

/// Times the body of both robots for the bundled rig's cameras on the CPU and on each GPU target.
pub fn run(repeat: Repeat, targets: &[Target]) -> Result<Vec<RobotBodyTiming>, Error> {
    let rig = bundled::rig();
    let arm = rig.robot.as_ref().expect("the bundled rig has its arm");
    let bundled_arm = arm.pose(&bundled::arm_joints(bundled::STATIC_JOINTS))?;
    let dir = std::env::temp_dir().join(format!("depthgrid-bench-mesh-arm-{}", std::process::id()));
    let urdf = write_mesh_arm(&dir, MESH_LINKS, MESH_TRIANGLES_PER_LINK)
        .map_err(|source| Error::Io { path: dir.clone(), source })?;
    let mesh = RobotModel::load(&urdf, &LoadOptions::default());
    let _ = std::fs::remove_dir_all(&dir);
    let joints: JointPositions =
        arm_joint_names(MESH_LINKS).into_iter().zip([0.35, 0.8, 0.2, -1.1, 0.3, 0.9]).collect();
    let mesh_arm = mesh?.pose(&Pose::IDENTITY, &joints)?;

    let mut rows = Vec::new();
    for (robot, posed) in [("bundled arm", &bundled_arm), ("mesh arm (STL)", &mesh_arm)] {
        let row = |backend: String, median_ms: f64| RobotBodyTiming {
            robot: robot.into(),
            triangles: posed.triangle_count(),
            cameras: rig.cameras.len(),
            width: rig.principal().intrinsics.width,
            height: rig.principal().intrinsics.height,
            backend,
            median_ms,
        };
        rows.push(row("cpu".into(), cpu_ms(repeat, posed, &rig.cameras)));
        for target in targets {
            if let Target::Gpu(device) = target {
                let mut gpu = GpuRobotBody::new(&device.device, &device.queue)?;
                let mut failed = None;
                let timing = measure(repeat, || {
                    for camera in &rig.cameras {
                        if let Err(e) = gpu.render(posed, camera).map(black_box) {
                            failed = Some(e);
                        }
                    }
                });
                if let Some(e) = failed {
                    return Err(e.into());
                }
                rows.push(row(target.name(), timing.median_ms));
            }
        }
    }
    Ok(rows)
}

fn cpu_ms(repeat: Repeat, posed: &PosedRobot, cameras: &[crate::camera::Camera]) -> f64 {
    let mut renderer = BodyRenderer::new();
    let mut images = vec![BodyImage::default(); cameras.len()];
    measure(repeat, || {
        renderer.render_cameras(posed, cameras, &mut images);
        black_box(&images);
    })
    .median_ms
}
