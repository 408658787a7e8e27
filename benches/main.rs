//! The on-line phase on the bundled scene (the paper's setup: 2 cameras at 640x480, 343 cells,
//! 9 control points, rho 0.4 m), the offline map build, and the remap of a distorted camera's
//! frame. Inputs are loaded before timing.

use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use depthgrid::bench::inputs::sampled_points;
use depthgrid::distortion::{Distortion, DistortionModel};
use depthgrid::frame::{Evidence, Frame, RobotShadow};
use depthgrid::gpu::{AdapterPreference, GpuContext, GpuQuery};
use depthgrid::map::DepthGridMap;
use depthgrid::query::{Mode, Query, QueryOptions, load_points_csv};
use depthgrid::remap::{DepthKind, RemapTable};
use depthgrid::rig::Rig;

fn bundled(c: &mut Criterion) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/bundled");
    let rig = Rig::load(&dir.join("rig.toml")).expect("bundled rig");
    let frame = Frame::load_dir(&rig, &dir.join("frame")).expect("bundled frame");
    let points = load_points_csv(&dir.join("points.csv")).expect("bundled points");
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
    group.bench_function("new_frame_evidence_only", |b| b.iter(|| black_box(Evidence::new(&rig, &frame, shadow))));
    group.finish();

    let mut group = c.benchmark_group("offline");
    group.sample_size(10);
    group.bench_function("map_build_640x480x343_one_secondary", |b| {
        b.iter(|| black_box(DepthGridMap::build(&rig, &mut |_| {})))
    });
    group.finish();
}

/// CPU and GPU side by side: one cycle (points up, dispatch, results back for the GPU) for 1 to
/// 10,000 control points sampled near the arm, and the map build. On a software adapter
/// (lavapipe) the GPU rows stop at 100 points: a 1,000-point cycle takes over 10 s there.
fn cpu_and_gpu(c: &mut Criterion) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/bundled");
    let rig = Rig::load(&dir.join("rig.toml")).expect("bundled rig");
    let frame = Frame::load_dir(&rig, &dir.join("frame")).expect("bundled frame");
    let map = DepthGridMap::build(&rig, &mut |_| {});
    let query = Query::new(&map);
    let shadow = RobotShadow::default();
    let evidence = Evidence::new(&rig, &frame, shadow);
    let context = match GpuContext::headless(AdapterPreference::PreferHardware) {
        Ok(context) => {
            eprintln!("bench: GPU rows on {}", context.describe());
            Some(context)
        }
        Err(e) => {
            eprintln!("bench: no GPU rows: {e}");
            None
        }
    };
    let mut gpu = context.as_ref().map(|ctx| {
        let mut q = GpuQuery::new(&ctx.device, &ctx.queue, &map).expect("GPU map");
        q.timeout = std::time::Duration::from_secs(120);
        q.upload_frame(&frame, shadow).expect("GPU frame");
        (q, ctx.info.device_type == wgpu::DeviceType::Cpu)
    });
    let options = QueryOptions::default();
    let mut group = c.benchmark_group("cycle_by_points");
    group.sample_size(10);
    for n in [1usize, 9, 100, 1_000, 10_000] {
        let points = sampled_points(n, 0.4, 0x5eed);
        group.throughput(Throughput::Elements(n as u64));
        group.bench_function(format!("cpu/{n}"), |b| {
            b.iter(|| black_box(query.evaluate(&evidence, &points, &options).unwrap()))
        });
        if let Some((q, software)) = gpu.as_mut()
            && !(*software && n > 100)
        {
            group.bench_function(format!("gpu/{n}"), |b| b.iter(|| black_box(q.evaluate(&points, &options).unwrap())));
        }
    }
    group.finish();

    let mut group = c.benchmark_group("map_build");
    group.sample_size(10);
    group.bench_function("cpu", |b| b.iter(|| black_box(DepthGridMap::build(&rig, &mut |_| {}))));
    if let Some(ctx) = context.as_ref() {
        group.bench_function("gpu", |b| b.iter(|| black_box(GpuQuery::new(&ctx.device, &ctx.queue, &map).unwrap())));
    }
    group.finish();
}

/// The per-frame remap of one raw 640x480 camera onto its virtual pinhole camera (a Kinect v1
/// `plumb_bob` lens, the bundled principal frame as the raw image), and its table's build.
fn remap_vga(c: &mut Criterion) {
    let dir = Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/bundled");
    let rig = Rig::load(&dir.join("rig.toml")).expect("bundled rig");
    let frame = Frame::load_dir(&rig, &dir.join("frame")).expect("bundled frame");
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

criterion_group!(benches, bundled, cpu_and_gpu, remap_vga);
criterion_main!(benches);
