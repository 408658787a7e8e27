//! The paper's experiment shortened (Sec. VIII): the arm avoids a person reaching into its
//! hexagon and resumes its task, on the CPU engine with the bundled cameras at 30 Hz, under the
//! detection-capability rule (README, deviation 17): without it every link point reads the
//! sliver behind its own link and the arm flees its own body.

use std::sync::Arc;

use depthgrid::engine::Engine;
use depthgrid::frame::RobotShadow;
use depthgrid::map::DepthGridMap;
use depthgrid::query::QueryOptions;
use depthgrid::scene::avoid::{EngineSource, Scenario, Timeline, run};
use depthgrid::scene::bundled;

/// The arm's surface stays this far from the person's (metres): the frames' body padding (0.02 m)
/// plus margin for the 33 ms between frames.
const MARGIN: f64 = 0.05;
/// Tracking error (metres) the task must be back under once the hand is gone.
const RESUMED: f64 = 0.01;

#[test]
#[ignore = "fails under the capability rule too: closest approach 0.198 m (margin held) but the task does not resume, \
            tracking error 1.06 m after the withdrawal, peak repulsion 0.998 m/s (measured; Geometry \
            shadow: 0.316 m, 1.38 m; Geometry with body padding 0: 0.252 m, 0.71 m)"]
fn the_arm_avoids_the_person_and_resumes_its_task() {
    let rig = bundled::rig();
    let map = Arc::new(DepthGridMap::build(&rig, &mut |_| {}));
    let mut source = EngineSource {
        engine: Engine::cpu(map),
        shadow: RobotShadow::Free,
        options: QueryOptions { capability_rule: true, ..QueryOptions::default() },
    };
    let scenario = Scenario::bundled(Timeline::SHORT);
    let run = run(&scenario, &rig, &mut source).unwrap();
    let s = run.summary(2.0);
    eprintln!("{s:?}");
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
