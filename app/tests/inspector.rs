//! The inspector rendered with wgpu (lavapipe where there is no GPU): snapshots of the main views,
//! and interaction checked against what the library reports. Snapshots are refreshed with
//! `UPDATE_SNAPSHOTS=1 cargo test --release -p depthgrid-inspector`.

use std::sync::{Arc, OnceLock};
use std::time::Duration;

use depthgrid::calibration::Verdict;
use depthgrid::camera::Pose;
use depthgrid::map::DepthGridMap;
use depthgrid::query::{PrincipalView, Query, QueryOptions};
use depthgrid_inspector::analysis::{CellClass, SliceAxis, SliceKey};
use depthgrid_inspector::clock::{ManualClock, MockClock};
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

    // The cell is the one under the pointer: the slice image starts one item spacing below its
    // count label, 0.625 points per cell.
    let spacing = harness.ctx.global_style().spacing.item_spacing.y;
    let (u, v) = ((at.x - image.left()) / 0.625, (at.y - image.bottom() - spacing) / 0.625);
    assert!((cell.gx as f32 - u).abs() <= 1.0 && (cell.gd as f32 - v).abs() <= 1.0, "({u}, {v}) vs {cell:?}");
    // What is shown is the library's answer for that cell, asked here without the inspector,
    // and the colour the slice draws there is that answer's class.
    let state = &harness.state().state;
    let data = state.data.as_ref().unwrap();
    assert_eq!(cell.gy, state.settings.row_gy);
    let (near, far) = (data.map.grid().near(cell.gd), data.map.grid().far(cell.gd));
    assert_eq!((cell.near, cell.far), (near, far));
    let options = QueryOptions { disabled_secondaries: state.settings.disabled_secondaries, ..QueryOptions::default() };
    let library = Query::new(&data.map).cell_state(&data.analysis.evidence, cell.gx, cell.gy, cell.gd, &options);
    assert_eq!(cell.state, library);
    let drawn = state.slice(state.row_key()).expect("the row slice is drawn").class_at(cell.gx, cell.gd);
    assert_eq!(drawn, CellClass::of(&library), "the slice's colour at the hovered cell");
    let footprints: Vec<_> = data.map.secondaries().iter().map(|s| s.footprint(cell.gx, cell.gy, near, far)).collect();
    assert_eq!(cell.footprints, footprints);
    harness.get_by_label(&format!("cell (gx, gy, gd) = ({}, {}, {})", cell.gx, cell.gy, cell.gd));
    harness.get_by_label(&format!("depth {:.3}–{:.3} m in right", cell.near, cell.far));
    harness.get_by_label(if library.obstacle { "obstacle: yes" } else { "obstacle: no" });
    let principal = match library.principal {
        PrincipalView::Free => "right: free (in front of the measured surface)",
        PrincipalView::Surface => "right: the measured surface",
        PrincipalView::Robot => "right: the robot",
        PrincipalView::Gray => "right: gray area (hidden or unknown)",
    };
    harness.get_by_label(principal);
    harness.get_by_label_contains("left: ");
}

/// The bundled rig with the secondary camera ("left") turned 2° about its own `y` axis, as a
/// user with that rig file loads it: the depth images are the true rig's, the robot's body is
/// rendered where the turned rig puts it.
fn rotated_left(degrees: f64) -> Inputs {
    let mut inputs = bundled();
    let k = inputs.rig.cameras.iter().position(|c| c.name == "left").unwrap();
    let pose = &mut inputs.rig.cameras[k].world_from_camera;
    let turn = Pose { rotation: DMat3::from_axis_angle(DVec3::Y, degrees.to_radians()), translation: DVec3::ZERO };
    *pose = pose.compose(&turn);
    let (_, scene, _) = depthgrid::scene::bundled::scene();
    inputs.frame = inputs.frame.with_robot_body(&inputs.rig, scene.robot.as_ref().unwrap());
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

const MS: Duration = Duration::from_millis(1);

/// Live mode on a clock stepped by hand, at its first frame (every camera's first image, the
/// robot rendered), its cameras paused.
fn live_inspector(clock: &ManualClock) -> Inspector {
    let mut inspector = Inspector::new(Ok(bundled()), Arc::new(clock.clone()));
    inspector.view = View::Principal;
    inspector.max_image_width = 400.0;
    inspector.live_start_t = 5.0;
    inspector.start_live(None);
    assert!(inspector.step_live_to_first_frame(clock, Duration::from_secs(120)), "the first frame is answered");
    inspector.live.as_ref().unwrap().set_paused(true);
    inspector
}

/// Sets the clock and waits for the first answer asked at that time.
fn answer_at(harness: &mut Harness<'_, InspectorApp>, clock: &ManualClock, at: Duration) -> depthgrid::monitor::Answer {
    clock.set(at);
    let state = &mut harness.state_mut().state;
    assert!(state.wait_for_live_answer(Duration::from_secs(60), |a| a.answer.at == at), "an answer at {at:?}");
    harness.run();
    harness.state().state.live.as_ref().unwrap().latest.as_ref().unwrap().answer.clone()
}

/// Live mode answers from the monitor: the answer names each camera's image stamped at its
/// tick, equals a fresh engine's on the frame the views draw, and the ages shown are the clock's
/// time since those ticks. With the cameras paused the principal goes stale: the first answer
/// asked past its maximum age is unknown for every point, and the window says so.
#[test]
fn live_mode_answers_from_the_monitor_and_shows_a_paused_camera_go_stale() {
    let clock = ManualClock::new(Duration::ZERO);
    let inspector = live_inspector(&clock);
    let live = inspector.live.as_ref().unwrap();
    let (start, max_age) = (live.start_time(), live.config().max_age);
    let ticks = [start + live.camera_phase(0), start + live.camera_phase(1)];
    assert!(ticks[1] < ticks[0], "the secondary's first image comes first");
    let latest = live.latest.as_ref().unwrap();
    let a = &latest.answer;
    let frame = a.frame.as_ref().unwrap();
    assert_eq!((frame.cameras[0].at, frame.cameras[1].at), (Some(ticks[0]), Some(ticks[1])));
    assert_eq!(a.at, ticks[0]);
    assert_eq!((a.cameras[0].age, a.cameras[1].age), (Some(Duration::ZERO), Some(ticks[0] - ticks[1])));
    assert_eq!(a.unknown, None);
    assert_eq!(a.points.len(), 9);
    // The frame the views draw is the one the answer was computed from.
    let analysis = latest.analysis.as_ref().expect("the answer's frame");
    let mut engine = depthgrid::Engine::cpu(Arc::new(DepthGridMap::build(&bundled().rig, &mut |_| {})));
    engine.new_frame(&analysis.frame, depthgrid::frame::RobotShadow::default()).unwrap();
    let options = inspector.settings.query_options();
    assert_eq!(engine.evaluate(&latest.points, &options).unwrap(), a.points);
    assert_eq!(analysis.results, a.points);

    let mut harness = harness(inspector, 720.0, 900.0);
    harness.get_by_label("status: evaluated (9 points)");
    harness.snapshot("live_principal");

    // 50 ms on: every age is 50 ms more, as shown.
    let at = ticks[0] + 50 * MS;
    let a = answer_at(&mut harness, &clock, at);
    assert_eq!(a.unknown, None);
    assert_eq!((a.cameras[0].age, a.cameras[1].age), (Some(at - ticks[0]), Some(at - ticks[1])));
    let ms = |d: Duration| format!("{:.1} ms old", d.as_secs_f64() * 1e3);
    harness.get_by_label(&ms(at - ticks[0]));
    harness.get_by_label(&ms(at - ticks[1]));
    harness.get_by_label("right: fresh");
    harness.get_by_label("left: fresh");

    // At the principal's maximum age it is still fresh; the secondary, older, abstains.
    let at = ticks[0] + max_age;
    let a = answer_at(&mut harness, &clock, at);
    assert_eq!(a.unknown, None);
    harness.get_by_label("right: fresh");
    harness.get_by_label("left: stale");
    harness.get_by_label("left abstains (clears and confirms nothing)");

    // One millisecond past it, the first answer asked is unknown.
    let at = ticks[0] + max_age + MS;
    let a = answer_at(&mut harness, &clock, at);
    assert!(matches!(a.unknown, Some(depthgrid::monitor::Unknown::PrincipalStale { .. })), "{:?}", a.unknown);
    assert!(a.points.iter().all(|p| p.status == depthgrid::query::Status::Unknown && p.distance == 0.0));
    harness.get_by_label("right: stale");
    harness.get_by_label(&format!(
        "status: unknown (principal image {:.1} ms old, max {:.1} ms)",
        (max_age + MS).as_secs_f64() * 1e3,
        max_age.as_secs_f64() * 1e3
    ));
    assert_eq!(harness.query_all_by_label("Unknown").count(), 9, "every point's status shows unknown");

    // Resumed, the cameras bring the answers back as the clock reaches their next ticks.
    harness.state().state.live.as_ref().unwrap().set_paused(false);
    let mut at = at;
    let state = &mut harness.state_mut().state;
    let fresh = (0..600).any(|_| {
        at += 5 * MS;
        clock.set(at);
        state.wait_for_live_answer(Duration::from_millis(100), |a| a.answer.unknown.is_none())
    });
    assert!(fresh, "a fresh image after resuming");
}

/// The slices view in live mode draws the slices of the frame the answer was computed from,
/// computed off the UI thread: their gray-cell counts are the library's on that frame's evidence.
#[test]
fn live_mode_draws_the_slices_of_the_answers_frame() {
    let clock = ManualClock::new(Duration::ZERO);
    let mut inspector = live_inspector(&clock);
    inspector.view = View::Slices;
    let (row, depth) = (inspector.row_key(), inspector.depth_key());
    let sliced = |a: &depthgrid_inspector::live::LiveAnswer| {
        a.analysis.as_ref().is_some_and(|an| an.slice(row).is_some() && an.slice(depth).is_some())
    };
    assert!(inspector.wait_for_live_answer(Duration::from_secs(120), sliced), "the query thread computes the slices");
    let harness = harness(inspector, 1100.0, 620.0);
    let state = &harness.state().state;
    let latest = state.live.as_ref().unwrap().latest.as_ref().unwrap();
    let analysis = latest.analysis.as_ref().unwrap();
    assert!(Arc::ptr_eq(&state.data.as_ref().unwrap().analysis.evidence, &analysis.evidence));
    let map = state.data.as_ref().unwrap().map.clone();
    assert_eq!(number_after(&harness, "row slice: "), gray_cells(&map, state, row, 0));
    assert_eq!(number_after(&harness, "depth slice: "), gray_cells(&map, state, depth, 0));
}

/// On the system clock, with the threads on their own: each camera keeps submitting images
/// stamped at its ticks (increasing, a whole number of frame periods apart), and answers from
/// the monitor's frames arrive while the UI only posts requests.
#[test]
fn live_mode_on_the_system_clock_keeps_submitting_and_answering() {
    let mut inspector = Inspector::new(Ok(bundled()), Arc::new(depthgrid_inspector::clock::SystemClock::new()));
    inspector.start_live(None);
    let framed = |a: &depthgrid_inspector::live::LiveAnswer| {
        a.answer.frame.as_ref().is_some_and(|f| f.cameras.iter().all(|c| c.seq >= Some(2)))
    };
    assert!(inspector.wait_for_live_answer(Duration::from_secs(60), framed), "answers from frames of later images");
    let live = inspector.live.as_ref().unwrap();
    for k in 0..2 {
        let activity = live.camera_activity(k);
        let stamps: Vec<Duration> = activity.recent.iter().map(|r| r.1 - live.start_time()).collect();
        assert!(stamps.len() >= 2 && stamps.windows(2).all(|w| w[0] < w[1]), "camera {k}: {stamps:?}");
        let phase = live.camera_phase(k);
        for stamp in stamps {
            let periods = (stamp - phase).as_secs_f64() * live.source().camera_hz(k);
            assert!((periods - periods.round()).abs() < 1e-6, "camera {k}: {stamp:?} is not on a tick");
        }
    }
    assert!(live.joint_activity().submitted >= 2);
    assert!(live.answers >= 1);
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

/// A run in which a person comes within 0.15 m of the arm and leaves: the distances dip and the
/// repulsion rises in the middle, with a point clear at the start.
fn synthetic_run() -> depthgrid::scene::avoid::Run {
    use depthgrid::scene::avoid::{Run, Tick};
    let ticks = (0..=2000)
        .map(|i| {
            let t = i as f64 * 0.002;
            let near = (-((t - 2.0) / 0.6).powi(2)).exp();
            Tick {
                t,
                distances: (0..9)
                    .map(|k| if t < 0.5 && k == 0 { f64::INFINITY } else { 0.35 - 0.25 * near + 0.005 * k as f64 })
                    .collect(),
                repulsion: 0.8 * near,
                tracking_error: 0.1 * near,
                surface_distance: 0.8 - 0.65 * near,
                query_ms: 1.0,
                frames: (t * 30.0) as usize,
                stopped: false,
                tip: DVec3::ZERO,
            }
        })
        .collect();
    Run { ticks, point_ids: (0..9).map(|k| format!("cp{k}")).collect(), render_s: 0.0, submit_s: 0.0 }
}

/// The synthetic run written as the demo writes it and read back through the inspector.
fn playback_of(run: &depthgrid::scene::avoid::Run) -> depthgrid_inspector::playback::Playback {
    let dir = std::env::temp_dir().join(format!("depthgrid-run-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("avoid.csv");
    std::fs::write(&path, run.to_csv()).unwrap();
    depthgrid_inspector::playback::Playback::load(&path).unwrap()
}

#[test]
fn snapshot_run_view() {
    let mut inspector = inspector(bundled(), View::Run);
    let mut playback = playback_of(&synthetic_run());
    playback.t = 2.0;
    // Not the temporary path, which changes from run to run.
    playback.source = "avoid.csv (synthetic)".into();
    inspector.playback = Some(playback);
    let mut harness = harness(inspector, 900.0, 640.0);
    harness.snapshot("run");
}

#[test]
fn playback_follows_the_clock_shows_the_tick_and_stops_at_the_end() {
    // The run as the file holds it (rounded to its decimals), read by the library.
    let run =
        depthgrid::scene::avoid::Run::from_csv(&synthetic_run().to_csv(), std::path::Path::new("avoid.csv")).unwrap();
    let clock = ManualClock::new(Duration::ZERO);
    let mut inspector = Inspector::new(Ok(bundled()), Arc::new(clock.clone()));
    inspector.view = View::Run;
    let mut playback = playback_of(&run);
    playback.play();
    inspector.playback = Some(playback);
    let mut harness = harness(inspector, 900.0, 640.0);
    // 1.5 s of clock at 1×: the cursor at the tick of t = 1.5 s, whose values the panel shows.
    clock.advance(Duration::from_millis(1500));
    harness.run_steps(1);
    let t = harness.state().state.playback.as_ref().unwrap().t;
    assert!((t - 1.5).abs() < 1e-9, "playback at {t} s");
    let tick = run.ticks.iter().rfind(|tick| tick.t <= t + 1e-12).unwrap();
    let label = text_containing(&harness, "t = ");
    assert!(label.starts_with(&format!("t = {:.3} s: repulsion {:.3} m/s", tick.t, tick.repulsion)), "{label}");
    harness.get_by_label(&format!("{:.3} m", tick.distances[8]));
    // Past the end it stops there.
    clock.advance(Duration::from_secs(10));
    harness.run_steps(1);
    let playback = harness.state().state.playback.as_ref().unwrap();
    assert!(!playback.playing && playback.t == run.ticks.last().unwrap().t);
}

#[test]
fn a_bad_recorded_run_names_the_file_and_line() {
    let dir = std::env::temp_dir().join(format!("depthgrid-badrun-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let path = dir.join("avoid.csv");
    let mut text = synthetic_run().to_csv();
    text.push_str("9.000,x\n");
    std::fs::write(&path, text).unwrap();
    let e = depthgrid_inspector::playback::Playback::load(&path).err().expect("an error");
    assert!(e.contains(&path.display().to_string()) && e.contains("line 2003"), "{e}");
}
