//! The on-line phase on the bundled scene (the paper's setup: 2 cameras at 640x480, 343 cells,
//! 9 control points, rho 0.4 m), and the offline map build. Inputs are loaded before timing.

use std::hint::black_box;
use std::path::Path;

use criterion::{Criterion, Throughput, criterion_group, criterion_main};
use depthgrid::frame::{Evidence, Frame, RobotShadow};
use depthgrid::map::DepthGridMap;
use depthgrid::query::{Mode, Query, QueryOptions, load_points_csv};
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

criterion_group!(benches, bundled);
criterion_main!(benches);
