//! The inspector rendered with wgpu (lavapipe where there is no GPU): snapshots of the main views,
//! and interaction checked against what the library reports. Snapshots are refreshed with
//! `UPDATE_SNAPSHOTS=1 cargo test --release -p depthgrid-inspector`.

use std::sync::{Arc, OnceLock};
use std::time::Duration;

use depthgrid::calibration::Verdict;
use depthgrid::camera::Pose;
use depthgrid::map::DepthGridMap;
use depthgrid::query::{PrincipalView, Query, QueryOptions};
use depthgrid_inspector::analysis::{SliceAxis, SliceKey};
use depthgrid_inspector::clock::MockClock;
use depthgrid_inspector::{GpuDevice, InputPaths, Inputs, Inspector, InspectorApp, View};
use egui_kittest::Harness;
use egui_kittest::kittest::{NodeT, Queryable};
use glam::{DMat3, DVec3};

/// The bundled scene's inputs, rendered once for all tests.
fn bundled() -> Inputs {
    static INPUTS: OnceLock<Inputs> = OnceLock::new();
    INPUTS.get_or_init(Inputs::bundled).clone()
}

/// A clock that moves on 1 ms per reading: every measured query takes 1 ms.
fn mock_clock() -> Arc<MockClock> {
    Arc::new(MockClock::new(Duration::ZERO, Duration::from_millis(1)))
}

fn inspector(inputs: Inputs, view: View) -> Inspector {
    let mut inspector = Inspector::new(Ok(inputs), mock_clock());
    inspector.view = view;
    // Small snapshots.
    inspector.max_image_width = 400.0;
    inspector
}

fn harness(inspector: Inspector, width: f32, height: f32) -> Harness<'static, InspectorApp> {
    let mut harness = Harness::builder()
        .with_size(egui::vec2(width, height))
        .with_pixels_per_point(1.0)
        .wgpu()
        .build_eframe(|_cc| InspectorApp::new(inspector));
    harness.run();
    harness
}

/// The text of the node whose text contains `part`.
fn text_containing(harness: &Harness<'_, InspectorApp>, part: &str) -> String {
    let node = harness.get_by_label_contains(part).accesskit_node();
    // AccessKit keeps a label widget's text in its value.
    node.value().or_else(|| node.label()).expect("a node with text")
}

/// The number in a text `<prefix><number><rest>`.
fn number_after(harness: &Harness<'_, InspectorApp>, prefix: &str) -> usize {
    let label = text_containing(harness, prefix);
    let rest = label.split_once(prefix).expect("the prefix").1;
    rest.split(|c: char| !c.is_ascii_digit()).next().unwrap().parse().unwrap()
}

/// Gray-area obstacle cells of a slice, counted with the library alone.
fn gray_cells(map: &DepthGridMap, inspector: &Inspector, key: SliceKey, disabled: u64) -> usize {
    let evidence = &inspector.data.as_ref().unwrap().analysis.evidence;
    let query = Query::new(map);
    let options = QueryOptions { disabled_secondaries: disabled, ..QueryOptions::default() };
    let i = map.rig().principal().intrinsics;
    let (w, h) = match key.axis {
        SliceAxis::Row { .. } => (i.width, map.grid().cells()),
        SliceAxis::Depth { .. } => (i.width, i.height),
    };
    let mut n = 0;
    for v in 0..h {
        for u in 0..w {
            let (gx, gy, gd) = match key.axis {
                SliceAxis::Row { gy } => (u, gy, v),
                SliceAxis::Depth { gd } => (u, v, gd),
            };
            let state = query.cell_state(evidence, gx, gy, gd, &options);
            n += usize::from(state.principal == PrincipalView::Gray && state.obstacle);
        }
    }
    n
}

#[test]
fn snapshot_principal_view() {
    let mut harness = harness(inspector(bundled(), View::Principal), 720.0, 640.0);
    harness.snapshot("principal");
}

#[test]
fn snapshot_cameras_view() {
    let mut harness = harness(inspector(bundled(), View::Cameras), 1000.0, 440.0);
    harness.snapshot("cameras");
}

#[test]
fn snapshot_slices_view() {
    let mut harness = harness(inspector(bundled(), View::Slices), 1100.0, 620.0);
    harness.snapshot("slices");
}

/// An inspector of the calibration view with the check (run off the UI thread) done.
fn calibration_inspector(inputs: Inputs) -> Inspector {
    let mut inspector = inspector(inputs, View::Calibration);
    assert!(inspector.wait_for_calibration(Duration::from_secs(120)), "the calibration check finishes");
    inspector
}

#[test]
fn snapshot_calibration_view() {
    let mut harness = harness(calibration_inspector(bundled()), 900.0, 760.0);
    harness.snapshot("calibration");
}

#[test]
fn switching_a_secondary_off_adds_the_gray_cells_the_library_reports() {
    let mut harness = harness(inspector(bundled(), View::Slices), 1100.0, 620.0);
    let (row, depth) = (harness.state().state.row_key(), harness.state().state.depth_key());
    let (row_on, depth_on) = (number_after(&harness, "row slice: "), number_after(&harness, "depth slice: "));
    harness.get_by_label("use left").click();
    harness.run();
    assert!(!harness.state().state.secondary_enabled(0), "the checkbox switches the camera off");
    let (row_off, depth_off) = (number_after(&harness, "row slice: "), number_after(&harness, "depth slice: "));

    let state = &harness.state().state;
    let map = state.data.as_ref().unwrap().map.clone();
    let row_lib = (gray_cells(&map, state, row, 0), gray_cells(&map, state, row, 1));
    let depth_lib = (gray_cells(&map, state, depth, 0), gray_cells(&map, state, depth, 1));
    assert_eq!((row_on, row_off), row_lib, "row slice gray cells (on, off) as shown vs the library");
    assert_eq!((depth_on, depth_off), depth_lib, "depth slice gray cells (on, off) as shown vs the library");
    assert!(row_off > row_on && depth_off > depth_on, "switching the secondary off grows the gray area");

    harness.get_by_label("use left").click();
    harness.run();
    assert_eq!(number_after(&harness, "row slice: "), row_on, "switching it back on restores the count");
}

#[test]
fn hovering_a_cell_shows_its_indices_span_and_verdicts() {
    let mut harness = harness(inspector(bundled(), View::Slices), 1100.0, 620.0);
    let image = harness.get_by_label_contains("row slice: ").rect();
    // Just below the count label is the row slice image; hover a few cells into it, then 40 and
    // 20 points further right and down.
    let at = image.left_bottom() + egui::vec2(200.0, 60.0);
    harness.hover_at(at);
    harness.run();
    let cell = harness.state().state.hovered.clone().expect("a cell is under the pointer");
    harness.hover_at(at + egui::vec2(40.0, 20.0));
    harness.run();
    let moved = harness.state().state.hovered.clone().expect("a cell is under the pointer");
    // The slice is drawn 400 points wide (the test's max_image_width) for 640 columns: 0.625
    // points per cell, so 40 points are 64 columns and 20 points 32 cells of depth, give or take
    // one for where the pointer falls in a cell.
    let (dx, dd) = (moved.gx as i64 - cell.gx as i64, moved.gd as i64 - cell.gd as i64);
    assert!((dx - 64).abs() <= 1 && (dd - 32).abs() <= 1, "moved by ({dx}, {dd}) cells");
    harness.hover_at(at);
    harness.run();

    // What is shown is the library's own answer for that cell, asked here without the inspector.
    let state = &harness.state().state;
    let data = state.data.as_ref().unwrap();
    assert_eq!(cell.gy, state.settings.row_gy);
    let (near, far) = (data.map.grid().near(cell.gd), data.map.grid().far(cell.gd));
    assert_eq!((cell.near, cell.far), (near, far));
    let options = QueryOptions { disabled_secondaries: state.settings.disabled_secondaries, ..QueryOptions::default() };
    let library = Query::new(&data.map).cell_state(&data.analysis.evidence, cell.gx, cell.gy, cell.gd, &options);
    assert_eq!(cell.state, library);
    let footprints: Vec<_> = data.map.secondaries().iter().map(|s| s.footprint(cell.gx, cell.gy, near, far)).collect();
    assert_eq!(cell.footprints, footprints);
    harness.get_by_label(&format!("cell (gx, gy, gd) = ({}, {}, {})", cell.gx, cell.gy, cell.gd));
    harness.get_by_label(&format!("depth {:.3}–{:.3} m in right", cell.near, cell.far));
    harness.get_by_label_contains("left: ");
}

/// The bundled rig with the secondary camera ("left") turned 2° about its own `y` axis; the
/// frames are still those of the true rig.
fn rotated_left(degrees: f64) -> Inputs {
    let mut inputs = bundled();
    let k = inputs.rig.cameras.iter().position(|c| c.name == "left").unwrap();
    let pose = &mut inputs.rig.cameras[k].world_from_camera;
    let turn = Pose { rotation: DMat3::from_axis_angle(DVec3::Y, degrees.to_radians()), translation: DVec3::ZERO };
    *pose = pose.compose(&turn);
    inputs.source = format!("bundled scene, left turned {degrees}°");
    inputs
}

#[test]
fn miscalibrated_rig_fails_the_check_in_the_calibration_view() {
    let mut harness = harness(calibration_inspector(rotated_left(2.0)), 900.0, 760.0);
    harness.get_by_label("left: check failed");
    harness.get_by_label_contains("Calibration check failed for left");
    let calibration = harness.state().state.data.as_ref().unwrap().analysis.calibration.clone().unwrap();
    let report = calibration.as_ref().as_ref().expect("the check runs");
    assert_eq!(report.cameras[0].verdict, Verdict::Failed);
    // The estimate finds the 2° turn, and the refined rig is offered.
    assert!((report.cameras[0].rotation_error_deg - 2.0).abs() < 0.6, "{}", report.cameras[0].rotation_error_deg);
    harness.get_by_label("Save refined rig");
    harness.snapshot("calibration_failed");
}

/// The bundled rig is correct: it never fails. Its shared view leaves one translation of `left`
/// unconstrained, so the honest verdict shown is the library's `undecided` (see the README).
#[test]
fn calibrated_rig_does_not_fail_the_check_in_the_calibration_view() {
    let harness = harness(calibration_inspector(bundled()), 900.0, 760.0);
    assert!(harness.query_by_label("left: check failed").is_none());
    let calibration = harness.state().state.data.as_ref().unwrap().analysis.calibration.clone().unwrap();
    let verdict = calibration.as_ref().as_ref().expect("the check runs").cameras[0].verdict;
    assert_ne!(verdict, Verdict::Failed);
    let shown = if verdict == Verdict::Passed { "left: check passed" } else { "left: check undecided" };
    harness.get_by_label(shown);
    assert!(harness.query_by_label("Save refined rig").is_none(), "nothing to refine");
}

#[test]
fn file_errors_are_shown_in_the_window() {
    let paths = InputPaths {
        rig: Some("/nonexistent/rig.toml".into()),
        frames: Some("/nonexistent/frames".into()),
        points: None,
    };
    let inspector = Inspector::from_paths(&paths);
    let harness = harness(inspector, 800.0, 400.0);
    assert!(text_containing(&harness, "Could not load the input").contains("/nonexistent/rig.toml"));
    harness.get_by_label("Nothing loaded.");
}

#[test]
fn the_bundled_files_load_from_command_line_paths() {
    let assets = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("../assets/bundled");
    let paths = InputPaths {
        rig: Some(assets.join("rig.toml")),
        frames: Some(assets.join("frame")),
        points: Some(assets.join("points.csv")),
    };
    let inputs = Inputs::load(&paths).expect("the bundled files load");
    assert_eq!(inputs.points.len(), 9);
    assert_eq!(inputs.rig.cameras.len(), 2);
    let paths = InputPaths { points: Some(assets.join("rig.toml")), ..paths };
    let error = Inputs::load(&paths).unwrap_err().to_string();
    assert!(error.contains("rig.toml") && error.contains("header"), "{error}");
}

#[test]
fn live_mode_shows_the_measured_query_rate_with_a_mocked_clock() {
    let mut inspector = inspector(bundled(), View::Principal);
    inspector.live_start_t = 5.0;
    inspector.start_live(None);
    inspector.live.as_mut().unwrap().paused = true;
    assert!(inspector.wait_for_live_frame(Duration::from_secs(120)), "the worker sends a frame");
    let mut harness = harness(inspector, 720.0, 640.0);
    let live = harness.state().state.live.as_ref().unwrap();
    let frame = live.latest.as_ref().unwrap();
    // The clock reads once at the start, once per frame, and twice around the query: 1 ms apart.
    assert!((frame.t - 5.001).abs() < 1e-9, "t = {}", frame.t);
    assert_eq!(frame.analysis.query_time, Duration::from_millis(1));
    harness.get_by_label_contains("query rate: 1000 cycles/s");
    harness.get_by_label_contains("t = 5.00 s; frame");
    assert_eq!(frame.analysis.results.len(), 9);
    harness.snapshot("live_principal");
}

/// The query on a GPU (lavapipe here) through the inspector gives the CPU's answers.
#[test]
fn gpu_backend_answers_like_the_cpu() {
    let context = depthgrid::gpu::GpuContext::headless(depthgrid::gpu::AdapterPreference::PreferSoftware)
        .expect("no GPU adapter: install mesa-vulkan-drivers (scripts/test does)");
    let mut inspector = Inspector::from_paths(&Default::default());
    let cpu = inspector.data.as_ref().expect("the bundled scene loads").analysis.results.clone();
    inspector.use_gpu(GpuDevice::from(&context));
    assert!(inspector.backend().starts_with("gpu"), "{}", inspector.backend());
    assert_eq!(inspector.error, None);
    let gpu = &inspector.data.as_ref().unwrap().analysis.results;
    assert_eq!(gpu.len(), cpu.len());
    for (g, c) in gpu.iter().zip(&cpu) {
        assert_eq!(g.status, c.status);
        assert_eq!(g.count, c.count);
        assert!((g.distance - c.distance).abs() < 1e-4, "{} vs {}", g.distance, c.distance);
    }
}
