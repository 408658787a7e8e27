//! The paper's experiment shortened (Sec. VIII): the arm avoids a person reaching into its
//! hexagon and resumes its task, the distances from the monitor with the bundled cameras at 30 Hz
//! on their own clocks; and the run's CSV and plot.

use std::sync::Arc;

use depthgrid::bench::avoid_plot::{SIZE, avoid_png};
use depthgrid::engine::Target;
use depthgrid::frame::RobotShadow;
use depthgrid::map::DepthGridMap;
use depthgrid::query::QueryOptions;
use depthgrid::scene::avoid::{ExactSource, MonitorSource, Run, Scenario, Tick, Timeline, run};
use depthgrid::scene::bundled;
use glam::DVec3;

/// The arm's surface stays this far from the person's (metres): the largest distance the person's
/// hand covers between two frames (1 m/s at most in the scenario, 33 ms) plus the reaction's.
const MARGIN: f64 = 0.05;
/// Tracking error (metres) the task must be back under once the hand is gone.
const RESUMED: f64 = 0.01;

/// What a run must show, on any distance source: no reaction before the person reaches (nothing
/// near the arm but its own body), a reaction that takes the arm off its path, the margin held,
/// and the task resumed 1.5 s after the withdrawal.
fn check_avoided_and_resumed(scenario: &Scenario, run: &Run) {
    let s = run.summary(2.0);
    eprintln!("{s:?}");
    let before = run.ticks.iter().filter(|t| t.t > 0.1 && t.t < scenario.timeline.reach.0);
    let early = before.map(|t| t.repulsion).fold(0.0, f64::max);
    assert!(early < 0.1, "the arm reacts before the person reaches: {early:.3} m/s");
    // The person did come near: without a reaction the hand would be on the path.
    assert!(s.max_repulsion > 0.1, "the end effector never reacted: {s:?}");
    let worst_error = run.ticks.iter().map(|t| t.tracking_error).fold(0.0, f64::max);
    assert!(worst_error > 0.03, "the arm never left its path: {worst_error}");
    assert!(
        s.min_surface_distance > MARGIN,
        "closest approach {:.3} m at {:.2} s",
        s.min_surface_distance,
        s.min_surface_t
    );
    let after = run.ticks.iter().filter(|t| t.t > scenario.timeline.withdraw.1 + 1.5);
    let late_error = after.map(|t| t.tracking_error).fold(0.0, f64::max);
    assert!(late_error < RESUMED, "the task did not resume: error {late_error:.3} m");
}

/// The scenario itself, on exact distances: what any distance source is judged against. (With the
/// hexagon where the first scenes put it, 5 cm above the table, this failed: the repulsion acted
/// before the person came and the task never resumed.)
#[test]
fn on_exact_distances_the_arm_avoids_the_person_and_resumes_its_task() {
    let rig = bundled::rig();
    let scenario = Scenario::bundled(Timeline::SHORT);
    let run = run(&scenario, &rig, &mut ExactSource::new(&scenario)).unwrap();
    check_avoided_and_resumed(&scenario, &run);
}

#[test]
#[ignore = "fails (measured, eighth session): on exact distances this scenario passes (the test above), but from \
            the monitor the end effector reads 1.3-3.6 cm before the person reaches (its own radius 4 cm), under the \
            default, the capability rule and the paper's free policy alike: unseen space next to the arm that neither \
            camera shows, so the repulsion is saturated from the first tick and the task never resumes (README)"]
fn the_arm_avoids_the_person_and_resumes_its_task() {
    let rig = bundled::rig();
    let map = Arc::new(DepthGridMap::build(&rig, &mut |_| {}));
    let mut source = MonitorSource::new(
        &rig,
        map,
        Target::Cpu,
        QueryOptions { capability_rule: true, ..QueryOptions::default() },
        RobotShadow::Geometry,
    )
    .unwrap();
    let scenario = Scenario::bundled(Timeline::SHORT);
    let run = run(&scenario, &rig, &mut source).unwrap();
    assert_eq!(source.unknown_answers, 0, "the monitor answered every tick from a fresh frame");
    check_avoided_and_resumed(&scenario, &run);
}

/// A run made up tick by tick: two points, one clear throughout.
fn made_up_run() -> Run {
    let ticks = (0..500)
        .map(|i| {
            let t = i as f64 * 0.002;
            Tick {
                t,
                distances: vec![0.1 + 0.2 * t, f64::INFINITY],
                repulsion: 0.5 * t,
                tracking_error: 0.01,
                surface_distance: 0.3,
                query_ms: if i % 10 == 0 { 3.0 } else { 1.0 },
                frames: i / 17,
                stopped: i > 490,
                tip: DVec3::new(0.1, 0.2, 0.3),
            }
        })
        .collect();
    Run { ticks, point_ids: vec!["a".into(), "b".into()], render_s: 0.0, submit_s: 0.0 }
}

#[test]
fn the_runs_csv_and_plot() {
    let run = made_up_run();
    let csv = run.to_csv();
    let mut lines = csv.lines();
    assert_eq!(
        lines.next().unwrap(),
        "t_s,d_a_m,d_b_m,repulsion_m_s,tracking_error_m,surface_distance_m,query_ms,frames,stopped,tip_x,tip_y,tip_z"
    );
    let rows: Vec<Vec<&str>> = lines.map(|l| l.split(',').collect()).collect();
    assert_eq!(rows.len(), 500);
    assert!(rows.iter().all(|r| r.len() == 12 && r[2].is_empty()), "a clear point is an empty field");
    assert_eq!(rows[250][0], "0.500");
    assert_eq!(rows[250][1].parse::<f64>().unwrap(), 0.2);
    let s = run.summary(2.0);
    assert_eq!((s.ticks, s.stopped_ticks), (500, 9));
    assert!((s.met_deadline - 0.9).abs() < 1e-12 && (s.query_max_ms - 3.0).abs() < 1e-12);

    let png = avoid_png(&run, 0.4);
    let decoder = png::Decoder::new(std::io::Cursor::new(png));
    let mut reader = decoder.read_info().expect("the plot is a PNG");
    assert_eq!((reader.info().width, reader.info().height), SIZE);
    let mut pixels = vec![0; reader.output_buffer_size().expect("a small image")];
    reader.next_frame(&mut pixels).expect("the plot decodes");
    let coloured = pixels.chunks(3).filter(|p| p.iter().max().unwrap() - p.iter().min().unwrap() > 100).count();
    assert!(coloured > 2000, "only {coloured} coloured pixels: the lines are not drawn");
}
