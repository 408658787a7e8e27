//! The calibration check on the bundled scene: the rig it was rendered with passes, noisy or not;
//! the same frames judged with the secondary camera's pose off by 2° or 5 cm fail.

use std::sync::OnceLock;

use depthgrid::calibration::{CalibrationOptions, Verdict, check_calibration};
use depthgrid::camera::Pose;
use depthgrid::frame::Frame;
use depthgrid::rig::Rig;
use depthgrid::scene::bundled;
use glam::{DMat3, DVec3};

/// The bundled scene's frame rendered with the true rig: noise-free, and with the bundled noise
/// (fixed seeds per camera).
fn frames() -> &'static (Rig, Frame, Frame) {
    static FRAMES: OnceLock<(Rig, Frame, Frame)> = OnceLock::new();
    FRAMES.get_or_init(|| {
        let (rig, scene, _) = bundled::scene();
        let renders: Vec<_> = rig.cameras.iter().map(|c| scene.render(c)).collect();
        let exact = frame(&rig, renders.iter().map(|r| r.depth.clone()).collect(), &renders);
        let noise = bundled::bundled_noise();
        let noisy_depth = renders
            .iter()
            .zip(&rig.cameras)
            .map(|(r, c)| {
                let mut d = r.depth.clone();
                noise.apply(&mut d, r.width, r.height, bundled::noise_seed(&c.name));
                d
            })
            .collect();
        let noisy = frame(&rig, noisy_depth, &renders);
        (rig, exact, noisy)
    })
}

fn frame(rig: &Rig, depth: Vec<Vec<f32>>, renders: &[depthgrid::scene::DepthRender]) -> Frame {
    let depth: Vec<&[f32]> = depth.iter().map(Vec::as_slice).collect();
    let robot: Vec<&[f32]> = renders.iter().map(|r| r.robot.as_slice()).collect();
    Frame::from_slices(rig, &depth, Some(&robot)).unwrap()
}

/// The rig with camera `k`'s pose changed by `camera_from_perturbed` (in that camera's frame).
fn perturbed(rig: &Rig, k: usize, camera_from_perturbed: Pose) -> Rig {
    let mut rig = rig.clone();
    let pose = &mut rig.cameras[k].world_from_camera;
    *pose = pose.compose(&camera_from_perturbed);
    rig
}

fn rotated(axis: DVec3, degrees: f64) -> Pose {
    Pose { rotation: DMat3::from_axis_angle(axis.normalize(), degrees.to_radians()), translation: DVec3::ZERO }
}

fn translated(t: DVec3) -> Pose {
    Pose { rotation: DMat3::IDENTITY, translation: t }
}

fn left(rig: &Rig) -> usize {
    rig.cameras.iter().position(|c| c.name == "left").unwrap()
}

#[test]
fn calibrated_rig_passes_noise_free_and_noisy() {
    let (rig, exact, noisy) = frames();
    for (what, frame) in [("noise-free", exact), ("noisy", noisy)] {
        let report = check_calibration(rig, frame, &CalibrationOptions::default());
        for c in &report.checks {
            eprintln!("{what}: {}", c.message);
        }
        assert!(report.passed(), "{what}: {}", report.summary());
        let check = &report.checks[0];
        assert!(check.compared > 40_000, "{what}: only {} pixels compared", check.compared);
        // Occlusions: many pixels disagree in a correct rig too, which is why the verdict does not
        // judge them one by one.
        assert!(check.share_beyond > 0.1, "{what}: {}", check.message);
        assert!(
            check.block_median_abs_m < 0.6 * CalibrationOptions::default().max_block_median_m,
            "{what}: {}",
            check.message
        );
        assert_eq!(check.residual.iter().filter(|r| r.is_finite()).count(), check.compared);
    }
}

#[test]
fn secondary_rotated_by_two_degrees_fails() {
    let (rig, exact, noisy) = frames();
    let k = left(rig);
    for axis in [DVec3::X, DVec3::Y, DVec3::Z, DVec3::new(1.0, 1.0, 0.0)] {
        let wrong = perturbed(rig, k, rotated(axis, 2.0));
        for (what, frame) in [("noise-free", exact), ("noisy", noisy)] {
            let report = check_calibration(&wrong, frame, &CalibrationOptions::default());
            let check = &report.checks[0];
            eprintln!("2° about {axis}, {what}: {}", check.message);
            assert_eq!(check.verdict, Verdict::Failed, "2° about {axis}, {what}: {}", check.message);
            assert!(
                check.block_median_abs_m > 1.5 * CalibrationOptions::default().max_block_median_m,
                "{}",
                check.message
            );
            assert!(!report.passed());
        }
    }
}

#[test]
fn secondary_translated_by_five_centimetres_fails() {
    let (rig, exact, noisy) = frames();
    let k = left(rig);
    for t in [DVec3::X, DVec3::Y, DVec3::Z] {
        let wrong = perturbed(rig, k, translated(t * 0.05));
        for (what, frame) in [("noise-free", exact), ("noisy", noisy)] {
            let check = &check_calibration(&wrong, frame, &CalibrationOptions::default()).checks[0];
            eprintln!("5 cm along {t}, {what}: {}", check.message);
            assert_eq!(check.verdict, Verdict::Failed, "5 cm along {t}, {what}: {}", check.message);
            assert!(
                check.block_median_abs_m > 1.5 * CalibrationOptions::default().max_block_median_m,
                "{}",
                check.message
            );
        }
    }
}

#[test]
fn cameras_that_share_no_view_are_inconclusive() {
    let (rig, exact, _) = frames();
    let k = left(rig);
    // Turned around: the secondary camera's points land behind the principal camera or off its image.
    let wrong = perturbed(rig, k, rotated(DVec3::Y, 180.0));
    let check = &check_calibration(&wrong, exact, &CalibrationOptions::default()).checks[0];
    assert_ne!(check.verdict, Verdict::Passed, "{}", check.message);
}

#[test]
fn principal_only_rig_has_nothing_to_check() {
    let (rig, exact, _) = frames();
    let mut alone = rig.clone();
    alone.cameras.truncate(1);
    let frame = Frame { cameras: exact.cameras[..1].to_vec() };
    let report = check_calibration(&alone, &frame, &CalibrationOptions::default());
    assert!(report.checks.is_empty() && report.passed());
}
