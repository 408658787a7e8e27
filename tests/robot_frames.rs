//! The robot's body from its URDF in frames: a hand hidden behind a link, a joint that moves
//! between frames, and the rig and frames folder that name the robot.

mod common;

use std::path::Path;

use common::*;
use depthgrid::engine::Engine;
use depthgrid::frame::{Frame, PixelKind, RobotShadow};
use depthgrid::query::{QueryOptions, Status};
use depthgrid::rig::Rig;
use depthgrid::robot::render_body;
use depthgrid::scene::bundled::{self, STATIC_JOINTS, posed_arm};
use depthgrid::scene::{Primitive, Scene, Sphere};
use glam::DVec3;
use std::sync::Arc;

/// The bundled scene with the arm at `q` and `extra` solids, as a clean frame of the bundled rig.
fn arm_scene(q: [f64; 7], extra: &[Primitive]) -> (Rig, Scene, Frame) {
    let (rig, mut scene, _) = bundled::scene();
    let posed = Arc::new(posed_arm(q));
    scene.primitives.retain(|p| !p.robot);
    scene.primitives.extend(
        depthgrid::scene::robot::robot_primitives(
            bundled::ARM_URDF,
            &bundled::arm_urdf_path(),
            Default::default(),
            &posed,
        )
        .unwrap(),
    );
    scene.primitives.extend_from_slice(extra);
    scene.robot = Some(posed);
    let frame = scene.frame(&rig, |_, _| {});
    (rig, scene, frame)
}

#[test]
fn a_hand_touching_the_arm_where_no_camera_sees_is_reported_near() {
    // A hand on the upper arm's far side from the principal, touching it; a ball in front of
    // the secondary, far from the arm, hides it there.
    let posed = posed_arm(STATIC_JOINTS);
    let link = posed.link_pose("link3").unwrap();
    let on_axis = link.transform_point(DVec3::new(0.0, 0.0, 0.2));
    let axis = link.rotation * DVec3::Z;
    let away = on_axis - bundled::RIGHT_EYE;
    let side = (away - axis * away.dot(axis)).normalize();
    let hand = Sphere { centre: on_axis + side * (0.065 + 0.03), radius: 0.03 };
    let screen =
        Sphere { centre: bundled::LEFT_EYE + (hand.centre - bundled::LEFT_EYE).normalize() * 0.8, radius: 0.1 };
    let (rig, scene, frame) = arm_scene(STATIC_JOINTS, &[Primitive::obstacle(hand), Primitive::obstacle(screen)]);
    for c in &rig.cameras {
        for n in 0..200 {
            let s = hand.centre + SplitMix64::new(n).unit_vector() * hand.radius;
            assert!(!scene.visible_from(c.world_from_camera.translation, s, 1e-6), "{} sees the hand at {s}", c.name);
        }
    }
    let map = Arc::new(map(&rig));
    let mut engine = Engine::cpu(map);
    engine.new_frame(&frame, RobotShadow::Geometry).unwrap();
    // A point on the link's surface next to the hand, and its axis point.
    for (what, p) in [("surface", on_axis + side * 0.065), ("axis", on_axis)] {
        let truth = hand.distance(p);
        let r = engine.evaluate(&[point(p, 0.3)], &QueryOptions::default()).unwrap()[0];
        println!("{what}: hand at {truth:.4} m, {r:?}");
        assert_eq!(r.status, Status::Obstacle, "{what}");
        // Within a principal pixel's diagonal at the point (tests/reference.rs: b_safe).
        let i = rig.principal().intrinsics;
        let w = project(rig.principal(), p).2 * (1.0 / (i.fx * i.fx) + 1.0 / (i.fy * i.fy)).sqrt();
        assert!(r.distance <= truth + w, "{what}: the hidden hand at {truth} reported at {}", r.distance);
    }
}

#[test]
fn the_body_follows_a_joint_moved_between_two_frames() {
    let mut moved = STATIC_JOINTS;
    moved[1] += 0.5;
    moved[3] -= 0.4;
    let (rig, _, first) = arm_scene(STATIC_JOINTS, &[]);
    let (_, _, second) = arm_scene(moved, &[]);
    let map = Arc::new(map(&rig));
    let mut engine = Engine::cpu(map);
    let points = bundled::point_set();
    for (q, frame) in [(STATIC_JOINTS, &first), (moved, &second)] {
        let posed = posed_arm(q);
        // Each frame carries the body at its own joints.
        for (c, f) in rig.cameras.iter().zip(&frame.cameras) {
            assert_eq!(f.robot_exit.as_ref().unwrap().metres, render_body(&posed, c).exit(), "{}", c.name);
        }
        engine.new_frame(frame, RobotShadow::Geometry).unwrap();
        let robot_pixels = engine.evidence().unwrap().kinds()[0].iter().filter(|k| **k == PixelKind::Robot).count();
        assert!(robot_pixels > 5_000, "{robot_pixels} robot pixels");
        let resolved = points.resolve(Some(&posed)).unwrap();
        let results = engine.evaluate(&resolved, &QueryOptions::default()).unwrap();
        for ((spec, p), r) in points.points.iter().zip(&resolved).zip(&results) {
            // On the links, the nearest unknown space is a few centimetres away, never the
            // robot's own surface: had the body stayed behind, the moved links would read 0.
            let radius = spec.radius.unwrap();
            assert!(r.distance > 0.5 * radius, "{} at {}: {r:?}", spec.id, p.position);
        }
    }
    let (a, b) = (posed_arm(STATIC_JOINTS).link_pose("link7").unwrap(), posed_arm(moved).link_pose("link7").unwrap());
    assert!((a.translation - b.translation).length() > 0.1, "the joints moved the wrist");
}

#[test]
fn a_rig_with_a_urdf_needs_the_frames_joints() {
    let dir = std::env::temp_dir().join(format!("depthgrid-robot-frames-{}", std::process::id()));
    bundled::write_assets(&dir).unwrap();
    let rig = Rig::load(&dir.join("rig.toml")).unwrap();
    assert!(rig.robot.is_some());
    let frame = Frame::load_dir(&rig, &dir.join("frame")).unwrap();
    assert!(frame.cameras.iter().all(|c| c.robot_exit.is_some()), "the body from the URDF");
    std::fs::remove_file(dir.join("frame/joints.csv")).unwrap();
    let e = Frame::load_dir(&rig, &dir.join("frame")).unwrap_err().to_string();
    assert!(e.contains("joints.csv") && e.contains("missing"), "{e}");
    // A joint missing from the file.
    std::fs::write(dir.join("frame/joints.csv"), "joint,position\njoint1,0.1\n").unwrap();
    let e = Frame::load_dir(&rig, &dir.join("frame")).unwrap_err().to_string();
    assert!(e.contains("joint2"), "{e}");
    // The rig's [robot] names a URDF that is not there.
    let text = std::fs::read_to_string(dir.join("rig.toml")).unwrap().replace("robot/arm.urdf", "robot/none.urdf");
    let e = Rig::from_toml(&text, &dir.join("rig.toml")).unwrap_err().to_string();
    assert!(e.contains("none.urdf"), "{e}");
    // A pose without a URDF.
    let text = std::fs::read_to_string(dir.join("rig.toml")).unwrap().replace("urdf = \"robot/arm.urdf\"", "");
    let e = Rig::from_toml(&text, Path::new("rig.toml")).unwrap_err().to_string();
    assert!(e.contains("robot.urdf"), "{e}");
    std::fs::remove_dir_all(&dir).unwrap();
}
