//! The monitor on a controllable clock: answers equal a fresh engine's on the frame they name,
//! the robot is rendered at the joint state of each image's timestamp, stale and missing cameras
//! are flagged at the first query past their age, and bad input gets a typed error or a flag
//! while the monitor keeps serving.

mod monitor_common;

use std::collections::HashMap;
use std::sync::atomic::{AtomicUsize, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use depthgrid::Error;
use depthgrid::frame::{DepthImage, Evidence, Frame, RobotShadow};
use depthgrid::monitor::{
    Answer, CameraState, JointHistory, JointSource, ManualClock, Monitor, MonitorConfig, RobotImage, RobotRenderer,
    Unknown, Warning, camera_frame,
};
use depthgrid::query::{ControlPoint, QueryOptions, Status};
use glam::DVec3;
use monitor_common::*;

const MS: Duration = Duration::from_millis(1);

struct Setup {
    scene: Arc<ArmScene>,
    clock: ManualClock,
    monitor: Monitor,
    images: HashMap<(usize, u64), DepthImage>,
    points: Vec<ControlPoint>,
}

impl Setup {
    fn new(renderer: Option<Arc<dyn RobotRenderer>>, config: impl FnOnce(MonitorConfig) -> MonitorConfig) -> Self {
        let scene = Arc::new(ArmScene::new(2, 64, 48));
        let clock = ManualClock::new(Duration::from_secs(1));
        let mut builder = Monitor::builder(scene.map.clone())
            .clock(Arc::new(clock.clone()))
            .config(config(MonitorConfig::new(&scene.rig)));
        if let Some(r) = renderer {
            builder = builder.renderer(r);
        }
        let monitor = builder.start().expect("a monitor");
        let points = points(q_at(Duration::ZERO, 0.0), 0.4);
        Setup { scene, clock, monitor, images: HashMap::new(), points }
    }

    fn with_arm() -> Self {
        let scene = Arc::new(ArmScene::new(2, 64, 48));
        let renderer: Arc<dyn RobotRenderer> = Arc::new(ArmRenderer(scene.clone()));
        let mut s = Setup::new(Some(renderer), |c| c);
        s.scene = scene;
        s
    }

    fn submit(&mut self, k: usize, at: Duration, image: DepthImage) -> u64 {
        let seq = self.monitor.submit_frame(k, at, image.clone()).expect("accepted");
        self.images.insert((k, seq), image);
        seq
    }

    fn renderer(&self) -> ArmRenderer {
        ArmRenderer(self.scene.clone())
    }
}

fn options() -> QueryOptions {
    QueryOptions { threads: 1, ..QueryOptions::default() }
}

#[test]
fn no_frame_yet_is_unknown_at_distance_zero() {
    let s = Setup::new(None, |c| c);
    let a = s.monitor.query(&s.points, &options()).unwrap();
    assert_eq!(a.unknown, Some(Unknown::NoFrame));
    assert!(a.frame.is_none());
    assert_eq!(a.points.len(), s.points.len());
    assert!(a.points.iter().all(|p| p.status == Status::Unknown && p.distance == 0.0));
    assert!(a.cameras.iter().all(|c| c.state == CameraState::Missing));
}

#[test]
fn answers_equal_a_fresh_engine_on_the_named_frame() {
    let mut s = Setup::with_arm();
    let q = q_at(Duration::ZERO, 0.0);
    let t0 = s.clock.now_for_test();
    s.monitor.submit_joints(t0 - 2 * MS, &joint_state(q)).unwrap();
    s.monitor.submit_joints(t0 + MS, &joint_state(q)).unwrap();
    let (d0, d1) = (s.scene.depth(0, q), s.scene.depth(1, q));
    s.submit(1, t0 - 3 * MS, d1);
    let seq = s.submit(0, t0, d0);
    let a = wait_for(&s.monitor, &s.points, &options(), seq);
    assert_eq!(a.unknown, None);
    let frame = a.frame.as_ref().unwrap();
    assert_eq!(frame.number, 1);
    assert_eq!((frame.cameras[0].seq, frame.cameras[1].seq), (Some(1), Some(1)));
    assert_eq!((frame.cameras[0].at, frame.cameras[1].at), (Some(t0), Some(t0 - 3 * MS)));
    assert_eq!(a.cameras[0].age, Some(Duration::ZERO));
    assert_eq!(a.cameras[1].age, Some(3 * MS));
    assert!(frame.cameras.iter().all(|c| c.robot == RobotImage::Rendered));
    assert!(a.warnings.is_empty(), "{:?}", a.warnings);
    let r = s.renderer();
    let want = expected(&s.scene.map, &a, &s.images, Some(&r), &s.points, &options(), RobotShadow::default());
    assert_eq!(a.points, want);
    // The arm's control points see their own arm subtracted: some are clear or at a distance,
    // not all stuck at the arm's surface.
    assert!(a.points.iter().any(|p| p.distance > 0.05), "{:?}", a.points);
    // The same answer again, and from another thread.
    assert_eq!(s.monitor.query(&s.points, &options()).unwrap().points, want);
    std::thread::scope(|t| {
        t.spawn(|| assert_eq!(s.monitor.query(&s.points, &options()).unwrap().points, want));
    });
    let json = serde_json::to_value(&a).unwrap();
    assert_eq!(json["frame"]["cameras"][0]["seq"], 1);
    assert_eq!(json["cameras"][1]["age"].as_f64(), Some(0.003));
    assert_eq!(json["frame"]["cameras"][0]["robot"]["robot"], "rendered");
}

/// `frame_of` gives the frame an answer was computed from while the queries still answer from
/// it: the images submitted (invalid values `0`), the robot rendered at the joint state the
/// answer names, and the evidence a fresh `Evidence::new` makes of that frame. Once a later
/// query takes a newer frame, the old answer gets `None` and the new one its own frame.
#[test]
fn frame_of_gives_the_frame_and_evidence_an_answer_used() {
    let mut s = Setup::with_arm();
    let q = q_at(Duration::ZERO, 0.0);
    let t0 = s.clock.now_for_test();
    s.monitor.submit_joints(t0 - 2 * MS, &joint_state(q)).unwrap();
    s.monitor.submit_joints(t0 + MS, &joint_state(q)).unwrap();
    let mut d0 = s.scene.depth(0, q);
    // A NaN and a negative depth: the frame holds them as invalid (0).
    (d0.metres[0], d0.metres[1]) = (f32::NAN, -1.0);
    s.submit(1, t0 - 3 * MS, s.scene.depth(1, q));
    let seq = s.submit(0, t0, d0);
    let a = wait_for(&s.monitor, &s.points, &options(), seq);
    let view = s.monitor.frame_of(&a).expect("the answer's frame is current");
    assert!(Arc::ptr_eq(&view.info, a.frame.as_ref().unwrap()));

    let rig = s.scene.map.rig();
    let renderer = s.renderer();
    let cameras = (0..2)
        .map(|k| {
            let input = &a.frame.as_ref().unwrap().cameras[k];
            let submitted = &s.images[&(k, input.seq.unwrap())];
            let metres = submitted.metres.iter().map(|&v| if v.is_finite() && v > 0.0 { v } else { 0.0 }).collect();
            let depth = DepthImage { metres, ..submitted.clone() };
            let (entry, exit) = renderer.render_body(&input.joints.as_ref().unwrap().state, k).unwrap().unwrap();
            camera_frame(&depth, Some(&entry), exit.as_ref())
        })
        .collect();
    let rebuilt = Frame::new(rig, cameras, std::path::Path::new("<test>")).unwrap();
    assert!(*view.frame == rebuilt, "the view's frame is the submitted images with the robot rendered");
    assert_eq!((view.frame.cameras[0].depth.metres[0], view.frame.cameras[0].depth.metres[1]), (0.0, 0.0));
    let evidence = view.evidence.as_ref().expect("a CPU engine shares its evidence");
    let fresh = Evidence::new(rig, &rebuilt, RobotShadow::default());
    assert_eq!(evidence.kinds(), fresh.kinds());
    assert_eq!(evidence.free_until(), fresh.free_until());
    assert_eq!(evidence.observed(), fresh.observed());
    assert_eq!(evidence.occupied_from(), fresh.occupied_from());

    // A newer frame: the old answer's view ends with the next query, the held one keeps its data.
    let t1 = t0 + 10 * MS;
    s.clock.set(t1);
    s.monitor.submit_joints(t1, &joint_state(q)).unwrap();
    let seq = s.submit(0, t1, s.scene.depth(0, q));
    let b = wait_for(&s.monitor, &s.points, &options(), seq);
    assert!(s.monitor.frame_of(&a).is_none(), "a replaced frame is not given");
    let newer = s.monitor.frame_of(&b).expect("the new answer's frame");
    assert_eq!(newer.info.number, view.info.number + 1);
    assert!(*view.frame == rebuilt, "a view held stays as it was");
    let none = s.monitor.query(&[], &options()).unwrap();
    assert!(s.monitor.frame_of(&Answer { frame: None, ..none }).is_none());
}

/// A moving arm: each camera's image shows it where it was at that image's timestamp, while
/// the joint states run on past it. Rendered at the latest joint state instead, the arm would
/// appear as its own obstacle next to where it is.
#[test]
fn the_robot_is_rendered_at_each_images_timestamp() {
    let mut s = Setup::with_arm();
    let rate = 4.0; // rad/s on joint 1: 8 cm at the tip in 40 ms
    let t0 = s.clock.now_for_test();
    s.clock.set(t0 + 40 * MS);
    let start = t0 - Duration::from_millis(50);
    let mut joints = Vec::new();
    for n in 0..=90u32 {
        let t = start + n * MS;
        s.monitor.submit_joints(t, &joint_state(q_at(t - start, rate))).unwrap();
        joints.push(t);
    }
    let (t_secondary, t_principal) = (t0 - Duration::from_micros(13_500), t0 - Duration::from_micros(2_250));
    let (q1, q0) = (q_at(t_secondary - start, rate), q_at(t_principal - start, rate));
    s.submit(1, t_secondary, s.scene.depth(1, q1));
    let seq = s.submit(0, t_principal, s.scene.depth(0, q0));
    let points = points(q0, 0.4);
    let a = wait_for(&s.monitor, &points, &options(), seq);
    let frame = a.frame.as_ref().unwrap();
    for (k, (t, q)) in [(t_principal, q0), (t_secondary, q1)].into_iter().enumerate() {
        let j = frame.cameras[k].joints.as_ref().expect("joints");
        assert_eq!(j.at, t);
        let before = Duration::from_micros((t.as_micros() as u64 / 1000) * 1000);
        assert_eq!(j.source, JointSource::Interpolated { before, after: before + MS }, "camera {k}");
        assert_eq!(j.gap, MS);
        let got = q_of(&j.state);
        assert!(got.iter().zip(q).all(|(a, b)| (a - b).abs() < 1e-12), "camera {k}: {got:?} vs {q:?}");
        assert_eq!(a.cameras[k].joints_age, Some(s.clock.now_for_test() - (before + MS)));
    }
    let r = s.renderer();
    let shadow = RobotShadow::default();
    let want = expected(&s.scene.map, &a, &s.images, Some(&r), &points, &options(), shadow);
    assert_eq!(a.points, want);
    // At the newest joint state the arm is 40 ms further on: its image no longer matches the
    // depth, and the arm's own surface reads as an obstacle nearer than any real one.
    let late = q_of(&JointState::from_iter(JOINTS.iter().copied().zip(q_at(joints[90] - start, rate))));
    let scene = s.scene.clone();
    let late_renderer = FixedArmRenderer(scene, late);
    let wrong = expected(&s.scene.map, &a, &s.images, Some(&late_renderer), &points, &options(), shadow);
    let nearest = |r: &[depthgrid::query::PointResult]| r.iter().map(|p| p.distance).fold(f64::INFINITY, f64::min);
    assert!(nearest(&wrong) < nearest(&a.points) - 0.02, "late {:?} vs {:?}", wrong, a.points);
}

#[test]
fn a_stale_principal_makes_every_answer_unknown_at_the_first_query_past_its_age() {
    let mut s = Setup::new(None, |c| c.with_max_age(0, 50 * MS));
    let q = q_at(Duration::ZERO, 0.0);
    let t0 = s.clock.now_for_test();
    s.submit(1, t0, s.scene.depth(1, q));
    let seq = s.submit(0, t0, s.scene.depth(0, q));
    let fresh = wait_for(&s.monitor, &s.points, &options(), seq);
    assert_eq!(fresh.unknown, None);
    s.clock.set(t0 + 50 * MS);
    let at_age = s.monitor.query(&s.points, &options()).unwrap();
    assert_eq!(at_age.unknown, None, "exactly at its maximum age a frame is still fresh");
    assert_eq!(at_age.points, fresh.points);
    s.clock.set(t0 + 50 * MS + Duration::from_nanos(1));
    let a = s.monitor.query(&s.points, &options()).unwrap();
    assert_eq!(a.unknown, Some(Unknown::PrincipalStale { age: 50 * MS + Duration::from_nanos(1), max_age: 50 * MS }));
    assert_eq!(a.cameras[0].state, CameraState::Stale);
    assert_eq!(a.points, vec![unknown(); s.points.len()]);
    assert_eq!(a.frame.as_ref().unwrap().cameras[0].seq, Some(seq), "it still names the frame it refused");
    let json = serde_json::to_value(&a).unwrap();
    assert_eq!(json["unknown"]["reason"], "principal_stale");
    assert_eq!(json["points"][0]["status"], "unknown");
    assert_eq!(json["points"][0]["distance"], 0.0);
    // A new principal image brings the answers back.
    s.clock.set(t0 + 60 * MS);
    let seq = s.submit(0, t0 + 60 * MS, s.scene.depth(0, q));
    assert_eq!(wait_for(&s.monitor, &s.points, &options(), seq).unknown, None);
}

/// Disabling a secondary camera must mean abstaining: the same answer as a secondary image
/// with no valid pixel, which clears nothing (and confirms nothing that other cameras clear).
#[test]
fn a_stale_or_missing_secondary_abstains() {
    let scene = Arc::new(ArmScene::new(2, 64, 48));
    let renderer = Arc::new(ArmRenderer(scene.clone()));
    let mut s = Setup::new(Some(renderer.clone()), |c| c.with_max_age(1, 30 * MS));
    s.scene = scene;
    let r = Some(&*renderer as &dyn RobotRenderer);
    let q = q_at(Duration::ZERO, 0.0);
    let t0 = s.clock.now_for_test();
    for n in 0..3 {
        s.monitor.submit_joints(t0 - MS + n * 2 * MS, &joint_state(q)).unwrap();
    }
    let options = options();
    // Missing: no image of camera 1 yet.
    let seq = s.submit(0, t0, s.scene.depth(0, q));
    let a = wait_for(&s.monitor, &s.points, &options, seq);
    assert_eq!(a.cameras[1].state, CameraState::Missing);
    assert_eq!(a.frame.as_ref().unwrap().cameras[1].seq, None);
    assert!(a.warnings.contains(&Warning::SecondaryAbstains { camera: "left".into(), state: CameraState::Missing }));
    let blank = DepthImage { width: 64, height: 48, metres: vec![0.0; 64 * 48] };
    let mut with_blank = s.images.clone();
    with_blank.insert((1, 99), blank.clone());
    let mut blank_answer = a.clone();
    let frame = Arc::make_mut(blank_answer.frame.as_mut().unwrap());
    frame.cameras[1].seq = Some(99);
    blank_answer.cameras[1].state = CameraState::Fresh;
    let blank_says = expected(&s.scene.map, &blank_answer, &with_blank, r, &s.points, &options, RobotShadow::default());
    assert_eq!(a.points, blank_says);
    // Both cameras fresh: the secondary clears gray area, so some point is farther.
    s.submit(1, t0 + MS, s.scene.depth(1, q));
    let seq = s.submit(0, t0 + 2 * MS, s.scene.depth(0, q));
    s.clock.set(t0 + 2 * MS);
    let both = wait_for(&s.monitor, &s.points, &options, seq);
    assert_eq!(both.cameras[1].state, CameraState::Fresh);
    assert!(both.warnings.is_empty(), "{:?}", both.warnings);
    assert_eq!(both.points, expected(&s.scene.map, &both, &s.images, r, &s.points, &options, RobotShadow::default()));
    assert!(both.points.iter().zip(&a.points).all(|(b, a)| b.distance >= a.distance));
    assert!(both.points.iter().zip(&a.points).any(|(b, a)| b.distance > a.distance), "the secondary clears something");
    // Stale at the first query past its age; the frame is not rebuilt, the answer changes.
    s.clock.set(t0 + MS + 30 * MS + Duration::from_nanos(1));
    let stale = s.monitor.query(&s.points, &options).unwrap();
    assert_eq!(stale.cameras[1].state, CameraState::Stale);
    assert_eq!(stale.cameras[0].state, CameraState::Fresh);
    assert!(stale.warnings.contains(&Warning::SecondaryAbstains { camera: "left".into(), state: CameraState::Stale }));
    assert_eq!(stale.points, expected(&s.scene.map, &stale, &s.images, r, &s.points, &options, RobotShadow::default()));
    assert_eq!(stale.points, a.points, "a stale secondary counts as much as a missing one");
    // It comes back.
    s.clock.set(t0 + 41 * MS);
    s.monitor.submit_joints(t0 + 39 * MS, &joint_state(q)).unwrap();
    s.monitor.submit_joints(t0 + 41 * MS, &joint_state(q)).unwrap();
    s.submit(1, t0 + 40 * MS, s.scene.depth(1, q));
    let seq = s.submit(0, t0 + 41 * MS, s.scene.depth(0, q));
    let back = wait_for(&s.monitor, &s.points, &options, seq);
    assert_eq!(back.cameras[1].state, CameraState::Fresh);
    assert!(back.warnings.is_empty(), "{:?}", back.warnings);
    assert_eq!(back.points, both.points);
}

#[test]
fn bad_frames_get_typed_errors_and_the_monitor_keeps_serving() {
    let mut s = Setup::new(None, |c| c);
    let q = q_at(Duration::ZERO, 0.0);
    let t0 = s.clock.now_for_test();
    let seq = s.submit(0, t0, s.scene.depth(0, q));
    let good = wait_for(&s.monitor, &s.points, &options(), seq);
    // Wrong size, wrong value count, unknown camera.
    let small = DepthImage { width: 32, height: 48, metres: vec![1.0; 32 * 48] };
    match s.monitor.submit_frame(1, t0 + MS, small) {
        Err(Error::Frame { camera, message, .. }) => {
            assert!(camera == "left" && message.contains("32x48"), "{message}")
        }
        other => panic!("{other:?}"),
    }
    let short = DepthImage { width: 64, height: 48, metres: vec![1.0; 10] };
    assert!(matches!(s.monitor.submit_frame(0, t0 + MS, short), Err(Error::Frame { .. })));
    let err = s.monitor.submit_frame(7, t0 + MS, s.scene.depth(0, q)).unwrap_err();
    assert!(matches!(&err, Error::Monitor { subject, .. } if subject == "camera #7"), "{err}");
    // Timestamps: equal, backwards, in the future.
    for at in [t0, t0 - MS] {
        let err = s.monitor.submit_frame(0, at, s.scene.depth(0, q)).unwrap_err();
        assert!(
            matches!(&err, Error::Monitor { subject, message } if subject == "camera `right`" && message.contains("increase")),
            "{err}"
        );
    }
    let err = s.monitor.submit_frame(0, t0 + 6 * MS, s.scene.depth(0, q)).unwrap_err();
    assert!(err.to_string().contains("never age"), "{err}");
    s.monitor.submit_frame(1, t0 + 5 * MS, s.scene.depth(1, q)).expect("within the tolerance");
    // Bad points.
    let bad = [ControlPoint { id: "p".into(), position: DVec3::new(f64::NAN, 0.0, 0.0), rho: 0.4 }];
    assert!(matches!(s.monitor.query(&bad, &options()), Err(Error::Points { .. })));
    // Still serving the good frame.
    assert_eq!(s.monitor.query(&s.points, &options()).unwrap().points, good.points);
    let h = s.monitor.health();
    assert_eq!(h.accepted, vec![1, 1]);
    assert!(h.worker_running);
}

#[test]
fn nan_floods_and_all_invalid_frames_are_flagged_and_answered_safely() {
    let mut s = Setup::new(None, |c| c);
    let q = q_at(Duration::ZERO, 0.0);
    let t0 = s.clock.now_for_test();
    s.submit(1, t0, s.scene.depth(1, q));
    let nan = DepthImage { width: 64, height: 48, metres: vec![f32::NAN; 64 * 48] };
    let seq = s.submit(0, t0 + MS, nan);
    s.clock.set(t0 + MS);
    let a = wait_for(&s.monitor, &s.points, &options(), seq);
    let input = &a.frame.as_ref().unwrap().cameras[0];
    assert_eq!((input.non_finite, input.valid_fraction), (64 * 48, 0.0));
    assert!(a.warnings.contains(&Warning::FewValidPixels { camera: "right".into(), valid_fraction: 0.0 }));
    assert_eq!(a.points, expected(&s.scene.map, &a, &s.images, None, &s.points, &options(), RobotShadow::default()));
    // The principal sees nothing: nothing near the robot is clear.
    assert!(a.points.iter().all(|p| p.status != Status::Clear), "{:?}", a.points);
    // Mixed garbage: negative, infinite, NaN and huge values in a real image.
    let mut garbage = s.scene.depth(0, q);
    for (n, v) in garbage.metres.iter_mut().enumerate() {
        *v = match n % 4 {
            0 => f32::NEG_INFINITY,
            1 => -1.0,
            2 => f32::NAN,
            _ => *v,
        };
    }
    let seq = s.submit(0, t0 + 2 * MS, garbage);
    s.clock.set(t0 + 2 * MS);
    let b = wait_for(&s.monitor, &s.points, &options(), seq);
    assert_eq!(b.frame.as_ref().unwrap().cameras[0].non_finite, 2 * 64 * 48 / 4);
    assert_eq!(b.points, expected(&s.scene.map, &b, &s.images, None, &s.points, &options(), RobotShadow::default()));
}

#[test]
fn joint_states_are_checked_and_stale_joints_withhold_the_robot() {
    let mut s = Setup::with_arm();
    let q = q_at(Duration::ZERO, 0.0);
    let t0 = s.clock.now_for_test();
    // No joint state at all: the robot is withheld, the arm is an obstacle to itself.
    let seq = s.submit(0, t0, s.scene.depth(0, q));
    let a = wait_for(&s.monitor, &s.points, &options(), seq);
    let frame = a.frame.as_ref().unwrap();
    assert!(matches!(&frame.cameras[0].robot, RobotImage::Withheld { reason } if reason.contains("no joint state")));
    assert!(a.warnings.iter().any(|w| matches!(w, Warning::RobotWithheld { camera, .. } if camera == "right")));
    assert_eq!(a.points, expected(&s.scene.map, &a, &s.images, None, &s.points, &options(), RobotShadow::default()));
    assert!(a.points.iter().all(|p| p.distance < 0.1), "{:?}", a.points);
    // Bad joint states.
    let good = joint_state(q);
    s.monitor.submit_joints(t0 - 100 * MS, &good).unwrap();
    for (state, at, needle) in [
        (good.clone(), t0 - 100 * MS, "increase"),
        (good.clone().with("q9", 0.0), t0 - 99 * MS, "q9"),
        (JOINTS[1..].iter().copied().zip(q).collect::<JointState>(), t0 - 99 * MS, "`joint1`: missing"),
        (good.clone().with("joint3", f64::NAN), t0 - 99 * MS, "finite"),
        (JointState::new(), t0 - 99 * MS, "no joints"),
        (good.clone(), t0 + 10 * MS, "never age"),
    ] {
        let err = s.monitor.submit_joints(at, &state).unwrap_err();
        assert!(matches!(err, Error::Monitor { .. }) && err.to_string().contains(needle), "{needle}: {err}");
    }
    // A joint state 99 ms before the image, none after: too far from it (20 ms allowed).
    let seq = s.submit(0, t0 + MS, s.scene.depth(0, q));
    let b = wait_for(&s.monitor, &s.points, &options(), seq);
    let input = &b.frame.as_ref().unwrap().cameras[0];
    assert_eq!(input.joints.as_ref().unwrap().source, JointSource::Nearest { sample: t0 - 100 * MS });
    assert!(
        matches!(&input.robot, RobotImage::Withheld { reason } if reason.contains("101.0 ms")),
        "{:?}",
        input.robot
    );
    // Joints 1 ms before the image: the nearest, close enough.
    s.monitor.submit_joints(t0 + MS, &good).unwrap();
    let seq = s.submit(0, t0 + 2 * MS, s.scene.depth(0, q));
    s.clock.set(t0 + 2 * MS);
    let c = wait_for(&s.monitor, &s.points, &options(), seq);
    let input = &c.frame.as_ref().unwrap().cameras[0];
    assert_eq!(input.robot, RobotImage::Rendered);
    assert_eq!(input.joints.as_ref().unwrap().gap, MS);
    let r = s.renderer();
    assert_eq!(
        c.points,
        expected(&s.scene.map, &c, &s.images, Some(&r), &s.points, &options(), RobotShadow::default())
    );
}

#[test]
fn a_failing_or_panicking_renderer_withholds_the_robot() {
    let calls = Arc::new(AtomicUsize::new(0));
    let counted = calls.clone();
    let renderer = move |_: &JointState, k: usize| -> depthgrid::Result<Option<DepthImage>> {
        match counted.fetch_add(1, Ordering::SeqCst) % 3 {
            0 => Err(Error::Monitor { subject: format!("camera {k}"), message: "mesh missing".into() }),
            1 => panic!("a renderer bug"),
            _ => Ok(Some(DepthImage { width: 3, height: 3, metres: vec![1.0; 9] })),
        }
    };
    let mut s = Setup::new(Some(Arc::new(renderer)), |c| c);
    let q = q_at(Duration::ZERO, 0.0);
    let t0 = s.clock.now_for_test();
    s.monitor.submit_joints(t0 - MS, &joint_state(q)).unwrap();
    s.monitor.submit_joints(t0 + MS, &joint_state(q)).unwrap();
    let mut reasons = Vec::new();
    for n in 0..3u32 {
        let seq = s.submit(0, t0 + n * Duration::from_micros(100), s.scene.depth(0, q));
        let a = wait_for(&s.monitor, &s.points, &options(), seq);
        match &a.frame.as_ref().unwrap().cameras[0].robot {
            RobotImage::Withheld { reason } => reasons.push(reason.clone()),
            other => panic!("{other:?}"),
        }
        assert_eq!(
            a.points,
            expected(&s.scene.map, &a, &s.images, None, &s.points, &options(), RobotShadow::default())
        );
    }
    assert!(reasons[0].contains("mesh missing"), "{reasons:?}");
    assert!(reasons[1].contains("panicked"), "{reasons:?}");
    assert!(reasons[2].contains("3x3"), "{reasons:?}");
    assert!(s.monitor.health().worker_running);
}

/// With the worker stuck in a render, camera and joint threads still submit at once, newer
/// images replace older ones, and queries answer from the last frame.
#[test]
fn submitting_and_querying_never_wait_for_the_worker() {
    let gate = Arc::new(Mutex::new(()));
    let entered = Arc::new(AtomicUsize::new(0));
    let (g, e) = (gate.clone(), entered.clone());
    let renderer = move |_: &JointState, _: usize| -> depthgrid::Result<Option<DepthImage>> {
        if e.fetch_add(1, Ordering::SeqCst) >= 1 {
            drop(g.lock().unwrap());
        }
        Ok(None)
    };
    let mut s = Setup::new(Some(Arc::new(renderer)), |c| c);
    // Taken after the monitor, so that a failing test lets the worker go before it is joined.
    let held = gate.lock().unwrap();
    let q = q_at(Duration::ZERO, 0.0);
    let t0 = s.clock.now_for_test();
    s.monitor.submit_joints(t0 - MS, &joint_state(q)).unwrap();
    let seq = s.submit(0, t0, s.scene.depth(0, q));
    let first = wait_for(&s.monitor, &s.points, &options(), seq);
    assert_eq!(first.frame.as_ref().unwrap().cameras[0].robot, RobotImage::NotInView);
    // The next frame's render blocks on the gate.
    s.submit(0, t0 + MS, s.scene.depth(0, q));
    while entered.load(Ordering::SeqCst) < 2 {
        std::thread::yield_now();
    }
    let image = s.scene.depth(0, q);
    s.clock.advance(10 * MS);
    for n in 2..50u32 {
        s.monitor.submit_frame(0, t0 + n * Duration::from_micros(100) + MS, image.clone()).unwrap();
        s.monitor.submit_joints(t0 + n * Duration::from_micros(100), &joint_state(q)).unwrap();
        let a = s.monitor.query(&s.points, &options()).unwrap();
        assert_eq!(a.frame.as_ref().unwrap().number, 1);
        assert_eq!(a.points, first.points);
    }
    drop(held);
    let last = wait_for(&s.monitor, &s.points, &options(), 50);
    assert_eq!(last.frame.as_ref().unwrap().number, 3, "the images between were replaced, not queued");
    let h = s.monitor.health();
    assert_eq!(h.accepted[0], 50);
    assert_eq!(h.dropped[0], 47);
}

#[test]
fn joint_history_interpolates_linearly_per_joint() {
    let mut h = JointHistory::new(Duration::from_secs(1));
    assert!(h.at(Duration::ZERO).is_none());
    let state = |a: f64, b: f64| JointState::new().with("a", a).with("b", b);
    h.push(10 * MS, &state(0.0, 1.0)).unwrap();
    h.push(20 * MS, &state(1.0, -1.0)).unwrap();
    h.push(40 * MS, &state(3.0, 0.0)).unwrap();
    let at = |h: &JointHistory, t: Duration| h.at(t).unwrap();
    let s = at(&h, Duration::from_micros(12_500));
    assert_eq!((s.state.get("a"), s.state.get("b")), (Some(0.25), Some(0.5)));
    assert_eq!(s.source, JointSource::Interpolated { before: 10 * MS, after: 20 * MS });
    assert_eq!(s.gap, 10 * MS);
    let s = at(&h, 30 * MS);
    assert_eq!((s.state.get("a"), s.state.get("b")), (Some(2.0), Some(-0.5)));
    assert_eq!(s.gap, 20 * MS);
    let s = at(&h, 20 * MS);
    assert_eq!((s.state.get("a"), s.gap), (Some(1.0), Duration::ZERO));
    let s = at(&h, 45 * MS);
    assert_eq!((s.state.get("a"), s.source, s.gap), (Some(3.0), JointSource::Nearest { sample: 40 * MS }, 5 * MS));
    let s = at(&h, MS);
    assert_eq!((s.state.get("b"), s.source, s.gap), (Some(1.0), JointSource::Nearest { sample: 10 * MS }, 9 * MS));
    // Old states are dropped past the history's length.
    h.push(Duration::from_millis(1_030), &state(0.0, 0.0)).unwrap();
    assert_eq!(at(&h, MS).source, JointSource::Nearest { sample: 40 * MS });
    h.push(Duration::from_millis(1_050), &state(0.0, 0.0)).unwrap();
    assert_eq!(at(&h, MS).source, JointSource::Nearest { sample: Duration::from_millis(1_030) });
}

trait NowForTest {
    fn now_for_test(&self) -> Duration;
}

impl NowForTest for ManualClock {
    fn now_for_test(&self) -> Duration {
        depthgrid::monitor::Clock::now(self)
    }
}
