//! The on-line phase on the bundled scene (the paper's setup: 2 cameras at 640x480, 343 cells,
//! 9 control points, rho 0.4 m), the offline map build, the remap of a distorted camera's
//! frame, the hole rule, the robot's body and the calibration check. Inputs are loaded before
//! timing.

use std::hint::black_box;
use std::path::Path;
use std::sync::Arc;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use depthgrid::bench::inputs::sampled_points;
use depthgrid::bench::run::SOFTWARE_GPU_MAX_POINTS;
use depthgrid::calibration::{CalibrationOptions, check_calibration};
use depthgrid::distortion::{Distortion, DistortionModel};
use depthgrid::engine::{Backend, Target};
use depthgrid::frame::holes::{HoleInput, HoleScratch, hole_fill_sparse};
use depthgrid::frame::robot_body::load_robot_pose;
use depthgrid::frame::{Evidence, EvidenceBuffers, Frame, RobotShadow};
use depthgrid::map::DepthGridMap;
use depthgrid::points::PointSet;
use depthgrid::query::{ControlPoint, Mode, Query, QueryOptions};
use depthgrid::remap::{DepthKind, RemapTable};
use depthgrid::rig::Rig;
use depthgrid::robot::synthetic::{arm_joint_names, arm_urdf, write_mesh_arm};
use depthgrid::robot::{BodyImage, BodyRenderer, JointPositions, LoadOptions, RobotModel, render_bodies};

/// The bundled scene's files, loaded.
fn bundled_inputs() -> (Rig, Frame, Vec<ControlPoint>) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/bundled");
    let rig = Rig::load(&dir.join("rig.toml")).expect("bundled rig");
    let frame = Frame::load_dir(&rig, &dir.join("frame")).expect("bundled frame");
    let robot = load_robot_pose(&rig, &dir.join("frame")).expect("bundled joints");
    let points =
        PointSet::load(&dir.join("points.csv")).and_then(|set| set.resolve(robot.as_ref())).expect("bundled points");
    (rig, frame, points)
}

fn bundled(c: &mut Criterion) {
    let (rig, frame, points) = bundled_inputs();
    let (_, scene, _) = depthgrid::scene::bundled::scene();
    let mut group = c.benchmark_group("scene_render");
    group.sample_size(10);
    group.bench_function("bundled_principal_view_640x480", |b| b.iter(|| black_box(scene.render(rig.principal()))));
    group.finish();

    let map = DepthGridMap::build(&rig, &mut |_| {});
    let query = Query::new(&map);
    let shadow = RobotShadow::default();

    let mut group = c.benchmark_group("online_bundled_9_points");
    group.throughput(Throughput::Elements(1));
    let warm = Evidence::new(&rig, &frame, shadow);
    for (name, options) in [
        ("cycle_all_cameras", QueryOptions::default()),
        ("cycle_min_distance", QueryOptions { mode: Mode::Min, ..QueryOptions::default() }),
        ("cycle_principal_only", QueryOptions { principal_only: true, ..QueryOptions::default() }),
        ("cycle_all_cameras_1_thread", QueryOptions { threads: 1, ..QueryOptions::default() }),
        ("cycle_capability_rule", QueryOptions { capability_rule: true, ..QueryOptions::default() }),
    ] {
        group.bench_function(name, |b| b.iter(|| black_box(query.evaluate(&warm, &points, &options).unwrap())));
    }
    // A new frame: classify its pixels, then the first cycle fills the per-frame verdicts.
    group.bench_function("new_frame_evidence_and_first_cycle", |b| {
        b.iter(|| {
            let evidence = Evidence::new(&rig, &frame, shadow);
            black_box(query.evaluate(&evidence, &points, &QueryOptions::default()).unwrap())
        })
    });
    group.bench_function("new_frame_evidence_and_first_cycle_capability_rule", |b| {
        let options = QueryOptions { capability_rule: true, ..QueryOptions::default() };
        b.iter(|| {
            let evidence = Evidence::new(&rig, &frame, shadow);
            black_box(query.evaluate(&evidence, &points, &options).unwrap())
        })
    });
    group.bench_function("new_frame_evidence_only", |b| b.iter(|| black_box(Evidence::new(&rig, &frame, shadow))));
    // The evidence stage as the engine runs it: in the last frame's buffers.
    group.bench_function("new_frame_evidence_in_last_buffers", |b| {
        let mut buffers = EvidenceBuffers::default();
        b.iter(|| Evidence::new_in(&rig, &frame, shadow, &mut buffers).recycle(&mut buffers))
    });
    // The same through the engine, as a controller runs it: the last frame's buffers reused.
    group.bench_function("new_frame_engine", |b| {
        let mut engine = Target::Cpu.engine(Arc::new(map.clone())).expect("a CPU engine");
        b.iter(|| {
            engine.new_frame(&frame, shadow).expect("the bundled frame");
            black_box(engine.evaluate(&points, &QueryOptions::default()).expect("valid points"))
        })
    });
    group.finish();

    let mut group = c.benchmark_group("offline");
    group.sample_size(10);
    group.bench_function("map_build_640x480x343_one_secondary", |b| {
        b.iter(|| black_box(DepthGridMap::build(&rig, &mut |_| {})))
    });
    group.finish();
}

/// CPU and GPU side by side: one cycle (points up, dispatch, results back for the GPU) for 1 to
/// 10,000 control points sampled near the arm, a new frame with its first answer, and the map
/// build. On a software adapter
/// (lavapipe) the GPU rows stop at 100 points: a 1,000-point cycle takes over 10 s there.
fn cpu_and_gpu(c: &mut Criterion) {
    let (rig, frame, bundled_points) = bundled_inputs();
    let map = Arc::new(DepthGridMap::build(&rig, &mut |_| {}));
    let shadow = RobotShadow::default();
    let mut engines = vec![Target::Cpu.engine(map.clone()).expect("the CPU engine")];
    // `gpu` takes a software adapter too: on lavapipe the GPU rows show the path's overhead.
    match Target::choose(Backend::Gpu) {
        Ok(choice) => {
            eprintln!("bench: GPU rows: {}", choice.reason);
            engines.push(choice.target.engine(map.clone()).expect("the GPU engine"));
        }
        Err(e) => eprintln!("bench: no GPU rows: {e}"),
    }
    for engine in &mut engines {
        engine.new_frame(&frame, shadow).expect("the bundled frame");
    }
    let options = QueryOptions::default();
    let mut group = c.benchmark_group("cycle_by_points");
    group.sample_size(10);
    for n in [1usize, 9, 100, 1_000, 10_000] {
        let points = sampled_points(n, 0.4, 0x5eed);
        group.throughput(Throughput::Elements(n as u64));
        for engine in &mut engines {
            let software = matches!(engine.target(), Target::Gpu(d) if d.is_software());
            if software && n > SOFTWARE_GPU_MAX_POINTS {
                continue;
            }
            let name = if let Target::Gpu(_) = engine.target() { "gpu" } else { "cpu" };
            group.bench_function(format!("{name}/{n}"), |b| {
                b.iter(|| black_box(engine.evaluate(&points, &options).unwrap()))
            });
        }
    }
    group.finish();

    // A new frame and its first answer (the bundled points): evidence, the per-frame state (the
    // GPU's square minima) and the first cycle, which judges the gray cells.
    let mut group = c.benchmark_group("new_frame_by_backend");
    group.sample_size(10);
    for engine in &mut engines {
        let name = if let Target::Gpu(_) = engine.target() { "gpu" } else { "cpu" };
        group.bench_function(format!("{name}/bundled_points"), |b| {
            b.iter(|| {
                engine.new_frame(&frame, shadow).expect("the bundled frame");
                black_box(engine.evaluate(&bundled_points, &options).unwrap())
            })
        });
    }
    group.finish();

    let mut group = c.benchmark_group("map_build");
    group.sample_size(10);
    for engine in &engines {
        let target = engine.target().clone();
        let name = if let Target::Gpu(_) = target { "gpu" } else { "cpu" };
        group.bench_function(name, |b| b.iter(|| black_box(target.engine(map.clone()).unwrap())));
    }
    group.finish();
}

/// The hole rule on one VGA camera's frame: the bundled principal frame (Kinect noise, 2 %
/// dropouts, five black spots).
fn holes_vga(c: &mut Criterion) {
    let (rig, frame, _) = bundled_inputs();
    let camera = &frame.cameras[0];
    let input = HoleInput {
        depth: &camera.depth.metres,
        robot: camera.robot.as_ref().map(|r| r.metres.as_slice()),
        intrinsics: &rig.principal().intrinsics,
        noise: &rig.noise[0],
        tolerance: &rig.robot_tolerance,
        detection_capability: rig.detection_capability,
        d_max: depthgrid::grid::DepthGrid::new(rig.grid).d_max(),
    };
    let mut scratch = HoleScratch::default();
    let mut group = c.benchmark_group("holes_vga_one_camera");
    group.throughput(Throughput::Elements(1));
    // The filled pixels as a list, as the CPU evidence and the GPU upload take them.
    group.bench_function("label_and_fill", |b| b.iter(|| black_box(hole_fill_sparse(&input, &mut scratch).len())));
    group.finish();
}

/// The per-frame remap of one raw 640x480 camera onto its virtual pinhole camera (a Kinect v1
/// `plumb_bob` lens, the bundled principal frame as the raw image), and its table's build.
fn remap_vga(c: &mut Criterion) {
    let (rig, frame, _) = bundled_inputs();
    let raw = &frame.cameras[0];
    let robot = raw.robot.as_ref().expect("bundled robot image");
    let intrinsics = rig.principal().intrinsics;
    let lens = Distortion::new(DistortionModel::PlumbBob, &[0.2624, -0.9531, -0.0054, 0.0026, 1.1633]).expect("lens");
    let plumb_bob = RemapTable::new(intrinsics, Some(&lens), DepthKind::Z);
    let plumb_bob_range = RemapTable::new(intrinsics, Some(&lens), DepthKind::Range);
    let range = RemapTable::new(intrinsics, None, DepthKind::Range);

    let mut group = c.benchmark_group("remap_vga_one_camera");
    group.throughput(Throughput::Elements(1));
    group.bench_function("plumb_bob_depth_and_robot", |b| {
        b.iter(|| black_box(plumb_bob.remap(&raw.depth, Some(robot)).unwrap()))
    });
    group.bench_function("plumb_bob_depth_only", |b| b.iter(|| black_box(plumb_bob.remap(&raw.depth, None).unwrap())));
    group.bench_function("plumb_bob_range_depth_and_robot", |b| {
        b.iter(|| black_box(plumb_bob_range.remap(&raw.depth, Some(robot)).unwrap()))
    });
    group.bench_function("range_only_depth_and_robot", |b| {
        b.iter(|| black_box(range.remap(&raw.depth, Some(robot)).unwrap()))
    });
    group.sample_size(10);
    group.bench_function("table_build_plumb_bob", |b| {
        b.iter(|| black_box(RemapTable::new(intrinsics, Some(&lens), DepthKind::Z)))
    });
    group.finish();
}

/// The robot's body (entry and exit along every ray) for the bundled rig's two 640x480 cameras:
/// the bundled arm (`assets/bundled/robot/arm.urdf` at the bundled frame's joints), a 6-link arm
/// of URDF primitives (cylinders and spheres on a box) and the same arm as STL meshes of 15,000
/// triangles; and the forward kinematics with the world triangles it yields.
fn robot_body(c: &mut Criterion) {
    let rig = depthgrid::scene::bundled::rig();
    let joints: JointPositions = arm_joint_names(6).into_iter().zip([0.35, 0.8, 0.2, -1.1, 0.3, 0.9]).collect();
    let primitive = RobotModel::parse(&arm_urdf(6), Path::new("arm.urdf"), &LoadOptions::default()).expect("arm");
    let dir = std::env::temp_dir().join(format!("depthgrid-bench-mesh-arm-{}", std::process::id()));
    let urdf = write_mesh_arm(&dir, 6, 2_600).expect("mesh arm files");
    let mesh = RobotModel::load(&urdf, &LoadOptions::default()).expect("mesh arm");
    let mut gpu = match depthgrid::gpu::GpuContext::headless(depthgrid::gpu::AdapterPreference::PreferHardware)
        .and_then(|context| depthgrid::gpu::GpuRobotBody::from_context(&context))
    {
        Ok(gpu) => Some(gpu),
        Err(e) => {
            eprintln!("bench: no GPU robot body rows: {e}");
            None
        }
    };
    let bundled_dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/bundled");
    let bundled_rig = Rig::load(&bundled_dir.join("rig.toml")).expect("bundled rig");
    let bundled_joints = depthgrid::robot::load_joints_csv(&bundled_dir.join("frame/joints.csv")).expect("joints");
    let bundled_robot = bundled_rig.robot.as_ref().expect("the bundled rig has a robot");
    let mut group = c.benchmark_group("robot_body");
    for (name, model, world_from_base, joints) in [
        ("bundled_arm", &*bundled_robot.model, bundled_robot.world_from_base, &bundled_joints),
        ("primitive_arm", &primitive, depthgrid::camera::Pose::IDENTITY, &joints),
        ("mesh_arm", &mesh, depthgrid::camera::Pose::IDENTITY, &joints),
    ] {
        let posed = model.pose(&world_from_base, joints).expect("pose");
        eprintln!("bench: robot_body/{name}: {} triangles", posed.triangle_count());
        // A renderer kept from frame to frame, writing into the same images: the cameras at once.
        let mut renderer = BodyRenderer::new();
        let mut images = vec![BodyImage::default(); rig.cameras.len()];
        group.bench_function(format!("{name}_2_cameras_640x480"), |b| {
            b.iter(|| {
                renderer.render_cameras(&posed, &rig.cameras, &mut images);
                black_box(&images);
            })
        });
        // The same renderer, one camera after the other, each on every thread.
        group.bench_function(format!("{name}_2_cameras_640x480_in_turn"), |b| {
            b.iter(|| {
                for (camera, image) in rig.cameras.iter().zip(&mut images) {
                    renderer.render(&posed, camera, image);
                }
                black_box(&images);
            })
        });
        // A new renderer and new images per call (what `Frame::with_robot_body` does).
        group.bench_function(format!("{name}_2_cameras_640x480_fresh"), |b| {
            b.iter(|| black_box(render_bodies(&posed, &rig.cameras)))
        });
        // The GPU pass (host setup and binning, dispatch, readback) on the bench's adapter.
        if let Some(gpu) = &mut gpu {
            group.bench_function(format!("{name}_2_cameras_640x480_gpu"), |b| {
                b.iter(|| {
                    for camera in &rig.cameras {
                        black_box(gpu.render(&posed, camera).unwrap());
                    }
                })
            });
        }
        group.bench_function(format!("{name}_pose"), |b| {
            b.iter(|| black_box(model.pose(&world_from_base, joints).unwrap()))
        });
    }
    group.finish();
    let _ = std::fs::remove_dir_all(dir);
}

/// The calibration check of the bundled rig's one secondary camera at 640x480 (the goal:
/// at most 1 s per camera).
fn calibration(c: &mut Criterion) {
    let (rig, frame, _) = bundled_inputs();
    let options = CalibrationOptions::default();
    let mut group = c.benchmark_group("calibration");
    group.sample_size(10);
    group.bench_function("check_bundled_one_secondary_640x480", |b| {
        b.iter(|| black_box(check_calibration(&rig, &frame, &options).unwrap()))
    });
    group.finish();
}

criterion_group!(benches, bundled, cpu_and_gpu, remap_vga, holes_vga, robot_body, calibration);
criterion_main!(benches);
