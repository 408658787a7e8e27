//! The bench end to end on tiny sizes: every row of the report is there with positive timings,
//! in the markdown, the JSON and the plot. Speed is not asserted.

use depthgrid::bench::report::Sweep;
use depthgrid::bench::{BenchConfig, Report, run_config};
use depthgrid::engine::Target;
use depthgrid::frame::RobotShadow;
use depthgrid::map::DepthGridMap;
use depthgrid::query::QueryOptions;

fn expected_cases(config: &BenchConfig) -> Vec<(Sweep, String)> {
    let (w, h) = config.resolutions[0];
    let mut rows = Vec::new();
    for &k in &config.cameras {
        rows.push((Sweep::Cameras, format!("| cameras | {k} | {w}x{h} | 9 bundled | 0.4 |")));
    }
    for &n in &config.points {
        rows.push((Sweep::Points, format!("| points | 2 | {w}x{h} | {n} sampled | 0.4 |")));
    }
    for &r in &config.rhos {
        rows.push((Sweep::Rho, format!("| rho | 2 | {w}x{h} | 9 bundled | {r:.1} |")));
    }
    for &(w, h) in &config.resolutions {
        rows.push((Sweep::Resolution, format!("| resolution | 2 | {w}x{h} | 9 bundled | 0.4 |")));
    }
    rows
}

fn check(report: &Report, config: &BenchConfig, backends: &[&str]) {
    let expected = expected_cases(config);
    assert_eq!(report.cases.len(), expected.len());
    let markdown = report.markdown();
    let voxels: Vec<String> = config.voxel_sizes.iter().map(|v| format!("voxel {} cm", v * 100.0)).collect();
    for ((sweep, prefix), case) in expected.iter().zip(&report.cases) {
        assert_eq!(case.sweep, *sweep);
        let names: Vec<&str> = case.cycles.iter().map(|c| c.backend.as_str()).collect();
        assert_eq!(names, backends, "{prefix}");
        for c in &case.cycles {
            assert!(
                c.warm.median_ms > 0.0 && c.new_frame.median_ms > 0.0 && c.warm.runs >= 1,
                "{prefix} {}",
                c.backend
            );
            let row = format!("{prefix} {} |", c.backend);
            assert_eq!(markdown.matches(&row).count(), 1, "markdown row `{row}` in\n{markdown}");
        }
        let baselines: Vec<&str> = case.baselines.iter().map(|b| b.name.as_str()).collect();
        let mut wanted: Vec<&str> = voxels.iter().map(String::as_str).collect();
        wanted.push("k-d tree");
        assert_eq!(baselines, wanted, "{prefix}");
        for b in &case.baselines {
            assert!(b.build.median_ms > 0.0 && b.query.median_ms > 0.0, "{prefix} {}", b.name);
            assert!((b.total_ms - b.build.median_ms - b.query.median_ms).abs() < 1e-9);
        }
        assert!(markdown.contains(prefix), "baseline query row {prefix}");
    }
    let rigs: Vec<(usize, u32, u32)> = report.rigs.iter().map(|r| (r.cameras, r.width, r.height)).collect();
    for &k in &config.cameras {
        assert!(rigs.contains(&(k, config.resolutions[0].0, config.resolutions[0].1)), "rig of {k} cameras");
    }
    for r in &report.rigs {
        assert!(r.map_build.median_ms > 0.0);
        assert_eq!(r.map_memory_bytes > 0, r.cameras > 1);
        assert_eq!(r.baselines.len(), config.voxel_sizes.len() + 1);
        assert!(r.baselines.iter().all(|b| b.build.median_ms > 0.0 && b.memory_bytes > 0));
    }
    assert_eq!(report.targets.len(), 8);
    assert!(report.targets.iter().all(|t| markdown.contains(&t.name)));
    // The robot's body: both robots on every backend that renders it (the CPU at least), each
    // with its goal judged.
    let robots: Vec<&str> = report.robot_body.iter().filter(|r| r.backend == "cpu").map(|r| r.robot.as_str()).collect();
    assert_eq!(robots, ["bundled arm", "mesh arm (STL)"]);
    for r in &report.robot_body {
        assert!(r.median_ms > 0.0 && r.cameras == 2 && (r.width, r.height) == (640, 480), "{r:?}");
        let row = format!("| {} | {} | 2 | 640x480 | {} |", r.robot, r.triangles, r.backend);
        assert!(markdown.contains(&row), "markdown row `{row}` in\n{markdown}");
    }
    let mesh = report.robot_body.iter().find(|r| r.robot.starts_with("mesh")).unwrap();
    assert!((14_000..=15_000).contains(&mesh.triangles), "{mesh:?}");
    assert!(report.targets.iter().filter(|t| t.name.starts_with("robot body")).all(|t| t.met.is_some()));

    let json: serde_json::Value = serde_json::from_str(&report.to_json()).expect("the JSON parses");
    let cases = json["cases"].as_array().expect("cases");
    assert_eq!(cases.len(), expected.len());
    for case in cases {
        for c in case["cycles"].as_array().unwrap() {
            assert!(c["warm"]["median_ms"].as_f64().unwrap() > 0.0);
            assert!(c["new_frame"]["median_ms"].as_f64().unwrap() > 0.0);
        }
        for b in case["baselines"].as_array().unwrap() {
            assert!(b["total_ms"].as_f64().unwrap() > 0.0);
        }
    }
    assert!(json["machine"]["cores"].as_u64().unwrap() >= 1);

    let png = depthgrid::bench::plot::scaling_png(report);
    let decoder = png::Decoder::new(std::io::Cursor::new(png));
    let mut reader = decoder.read_info().expect("the plot is a PNG");
    assert_eq!((reader.info().width, reader.info().height), depthgrid::bench::plot::SIZE);
    let mut pixels = vec![0; reader.output_buffer_size().expect("a small image")];
    reader.next_frame(&mut pixels).expect("the plot decodes");
    // Something is drawn: not a blank page.
    let dark = pixels.chunks(3).filter(|p| p.iter().all(|&c| c < 128)).count();
    assert!(dark > 1000, "only {dark} dark pixels in the plot");
}

#[test]
fn smoke_bench_reports_every_row_with_positive_timings() {
    let config = BenchConfig::smoke();
    let report = run_config(&config, &[Target::Cpu]).expect("the smoke bench runs");
    check(&report, &config, &["cpu"]);
    // The baselines see the bundled scene's obstacles near the robot too: a fair comparison.
    let base = report.cases.iter().find(|c| c.sweep == Sweep::Cameras && c.cameras == 2).unwrap();
    assert!(base.within_rho.values().all(|&n| n > 0), "{:?}", base.within_rho);
}

#[test]
fn a_second_target_gets_its_own_rows_with_the_same_answers() {
    let config = BenchConfig {
        cameras: vec![2],
        points: vec![3],
        rhos: vec![0.4],
        resolutions: vec![(64, 48)],
        ..BenchConfig::smoke()
    };
    let report = run_config(&config, &[Target::Cpu, Target::Twin]).expect("the bench runs");
    check(&report, &config, &["cpu", "twin"]);
    // The twin computes the CPU query's function: the same points have an obstacle within rho.
    assert!(report.cases.iter().all(|c| c.within_rho["twin"] == c.within_rho["cpu"]), "{:?}", report.cases);
}

/// Not a check: the base case's work, for a profiler (`BENCHMARKS.md` gives the command). Runs
/// one new frame and `DEPTHGRID_PROFILE_WARM` (default 20) warm cycles of the depth grid on one
/// thread, then one build and query of each baseline, on `DEPTHGRID_PROFILE_CAMERAS` cameras
/// (default 2) at 640x480.
#[test]
#[ignore = "profiling driver, run under callgrind"]
fn profile_driver_base_case() {
    use depthgrid::baseline::{PointCloud, PointCloudTree, VoxelGrid};
    use depthgrid::bench::inputs::{Frames, bundled_points, rig};
    use depthgrid::frame::Evidence;
    use depthgrid::query::Query;
    let cameras = std::env::var("DEPTHGRID_PROFILE_CAMERAS").ok().and_then(|v| v.parse().ok()).unwrap_or(2);
    let rig = rig(cameras, 640, 480);
    let frame = Frames::new().frame(&rig);
    let points = bundled_points(0.4);
    let map = DepthGridMap::build(&rig, &mut |_| {});
    let query = Query::new(&map);
    let options = QueryOptions { threads: 1, ..QueryOptions::default() };
    let shadow = RobotShadow::default();
    let evidence = Evidence::new(&rig, &frame, shadow);
    std::hint::black_box(query.evaluate(&evidence, &points, &options).unwrap());
    let warm = std::env::var("DEPTHGRID_PROFILE_WARM").ok().and_then(|v| v.parse().ok()).unwrap_or(20);
    for _ in 0..warm {
        std::hint::black_box(query.evaluate(&evidence, &points, &options).unwrap());
    }
    let workspace = rig.workspace.unwrap();
    let grid = VoxelGrid::from_frame(workspace, 0.02, &rig, &frame, shadow, 1);
    std::hint::black_box(grid.nearest_all(&points, 1));
    let tree = PointCloudTree::build(PointCloud::from_frame(&rig, &frame, Some(workspace)));
    std::hint::black_box(tree.nearest_all(&points, 1));
}
