//! The one engine: the backend rule, its life cycle on every target, and the README's
//! embedding example kept equal to `examples/embedding.rs` (which `scripts/test` builds with the
//! library's default features off).

mod common;
mod gpu_common;

use std::sync::Arc;

use depthgrid::engine::{Backend, GpuDevice, Target};
use depthgrid::frame::{Evidence, EvidenceBuffers, RobotShadow};
use depthgrid::map::DepthGridMap;
use depthgrid::query::{ControlPoint, QueryOptions};
use depthgrid::{Engine, Error};
use gpu_common::{Rng, gpu, random_case, random_points, random_rig, random_scene, render_frame};

fn targets() -> Vec<Target> {
    vec![Target::Cpu, Target::Twin, Target::Gpu(GpuDevice::from(gpu()))]
}

#[test]
fn auto_uses_a_hardware_gpu_and_says_why_it_skips_a_software_one() {
    let lavapipe = GpuDevice::from(gpu());
    let software = wgpu::AdapterInfo { device_type: wgpu::DeviceType::Cpu, ..lavapipe.info.clone() };
    let hardware = wgpu::AdapterInfo { device_type: wgpu::DeviceType::DiscreteGpu, ..lavapipe.info.clone() };
    let choice = Target::auto_on(GpuDevice { info: software, ..lavapipe.clone() });
    assert!(matches!(choice.target, Target::Cpu), "{}", choice.reason);
    assert!(choice.reason.contains("software") && choice.reason.contains(&lavapipe.info.name), "{}", choice.reason);
    let choice = Target::auto_on(GpuDevice { info: hardware, ..lavapipe.clone() });
    assert!(matches!(choice.target, Target::Gpu(_)), "{}", choice.reason);

    let cpu = Target::choose(Backend::Cpu).expect("the CPU is always there");
    assert!(matches!(cpu.target, Target::Cpu) && cpu.reason.contains("asked for"));
    // Whatever this machine has: auto never takes a software adapter, and says what it found.
    let auto = Target::choose(Backend::Auto).expect("auto falls back to the CPU");
    match &auto.target {
        Target::Gpu(d) => assert_ne!(d.info.device_type, wgpu::DeviceType::Cpu, "{}", auto.reason),
        Target::Cpu => assert!(auto.reason.contains("cpu, "), "{}", auto.reason),
        Target::Twin => panic!("auto never picks the twin"),
    }
    let gpu = Target::choose(Backend::Gpu).expect("lavapipe is installed for the tests");
    assert!(matches!(gpu.target, Target::Gpu(_)), "{}", gpu.reason);
    assert!(gpu.reason.starts_with(&format!("backend {} (asked for", gpu.target.describe())), "{}", gpu.reason);
    // A software adapter is taken when asked for, with its limits named.
    let software = matches!(&gpu.target, Target::Gpu(d) if d.is_software());
    assert_eq!(gpu.reason.contains("software adapter"), software, "{}", gpu.reason);
}

#[test]
fn every_target_answers_the_same_on_random_scenes() {
    for seed in 0..4u64 {
        let (rig, _, frame, mut rng) = random_case(0xe1 + seed, 0.02, seed % 2 == 0);
        let points = random_points(&rig, &mut rng, 12);
        let map = Arc::new(DepthGridMap::build(&rig, &mut |_| {}));
        let options = QueryOptions::default();
        let mut answers = Vec::new();
        for target in targets() {
            let mut engine = target.engine(map.clone()).unwrap_or_else(|e| panic!("{}: {e}", target.name()));
            engine.new_frame(&frame, RobotShadow::default()).expect("the rig's own frame");
            answers.push((target.name(), engine.evaluate(&points, &options).expect("valid points")));
        }
        let (cpu_name, cpu) = &answers[0];
        for (name, got) in &answers[1..] {
            for (n, (g, c)) in got.iter().zip(cpu).enumerate() {
                assert_eq!(g.status, c.status, "seed {seed} point {n}: {name} against {cpu_name}");
                let same = (g.distance - c.distance).abs() < 1e-4 || g.distance == c.distance;
                assert!(same, "seed {seed} point {n}: {name} {} against {cpu_name} {}", g.distance, c.distance);
            }
        }
    }
}

#[test]
fn frames_made_in_the_last_frames_buffers_answer_as_fresh_ones() {
    // One rig, frames of different scenes, dropouts and robot images in turn: the engine reuses
    // the last frame's evidence and per-frame state; a fresh engine and fresh evidence do not.
    let (rig, _, _, mut rng) = random_case(0xb0f, 0.02, true);
    let map = Arc::new(DepthGridMap::build(&rig, &mut |_| {}));
    let points = random_points(&rig, &mut rng, 40);
    let options = QueryOptions::default();
    let mut reused = Target::Cpu.engine(map.clone()).expect("a CPU engine");
    let mut buffers = EvidenceBuffers::default();
    for n in 0..12 {
        let scene = random_scene(&mut rng);
        let frame = render_frame(&rig, &scene, &mut rng, [0.0, 0.05, 0.02][n % 3], n % 2 == 0);
        let shadow = RobotShadow::default();
        let made = Evidence::new_in(&rig, &frame, shadow, &mut buffers);
        assert!(made == Evidence::new(&rig, &frame, shadow), "frame {n}: evidence in reused buffers differs");
        made.recycle(&mut buffers);
        reused.new_frame(&frame, shadow).expect("the rig's own frame");
        let mut fresh = Target::Cpu.engine(map.clone()).expect("a CPU engine");
        fresh.new_frame(&frame, shadow).expect("the rig's own frame");
        let want = fresh.evaluate(&points, &options).expect("valid points");
        assert_eq!(reused.evaluate(&points, &options).expect("valid points"), want, "frame {n}");
        // Twice: the second cycle reads the per-frame state the first one filled.
        assert_eq!(reused.evaluate(&points, &options).expect("valid points"), want, "frame {n}, warm");
    }
    // The animated bundled scene at full size: a person walks in, the arm moves.
    let rig = depthgrid::scene::bundled::rig();
    let map = Arc::new(DepthGridMap::build(&rig, &mut |_| {}));
    let mut reused = Target::Cpu.engine(map.clone()).expect("a CPU engine");
    for t in [0.0, 3.0, 1.5, 4.5] {
        let (scene, points) = depthgrid::scene::bundled::scene_at(t);
        let frame = depthgrid::scene::bundled::frame(&rig, &scene);
        reused.new_frame(&frame, RobotShadow::default()).expect("the rig's own frame");
        let mut fresh = Target::Cpu.engine(map.clone()).expect("a CPU engine");
        fresh.new_frame(&frame, RobotShadow::default()).expect("the rig's own frame");
        let want = fresh.evaluate(&points, &options).expect("valid points");
        assert_eq!(reused.evaluate(&points, &options).expect("valid points"), want, "bundled scene at {t} s");
    }
}

#[test]
fn no_frame_another_rigs_frame_and_bad_points_are_typed_errors_on_every_target() {
    let mut rng = Rng::new(0xe2);
    let rig = random_rig(&mut rng);
    let other = loop {
        let r = random_rig(&mut rng);
        if r.principal().intrinsics.pixel_count() != rig.principal().intrinsics.pixel_count() {
            break r;
        }
    };
    let scene = random_scene(&mut rng);
    let wrong_frame = render_frame(&other, &scene, &mut rng, 0.0, false);
    let map = Arc::new(DepthGridMap::build(&rig, &mut |_| {}));
    let point = ControlPoint { id: "p".into(), position: glam::DVec3::new(0.0, 0.0, 0.5), rho: 0.3 };
    for target in targets() {
        let mut engine: Engine = target.engine(map.clone()).unwrap();
        let name = target.name();
        let no_frame = engine.evaluate(std::slice::from_ref(&point), &QueryOptions::default());
        assert!(
            matches!(&no_frame, Err(Error::NoFrame)) || matches!(&no_frame, Err(Error::Gpu(_))),
            "{name}: {no_frame:?}"
        );
        let wrong = engine.new_frame(&wrong_frame, RobotShadow::default());
        assert!(matches!(wrong, Err(Error::Frame { .. })), "{name}: {wrong:?}");
        let bad = ControlPoint { rho: -1.0, ..point.clone() };
        engine.new_frame(&render_frame(&rig, &scene, &mut rng, 0.0, false), RobotShadow::default()).unwrap();
        let refused = engine.evaluate(&[bad], &QueryOptions::default());
        let message = refused.as_ref().map_err(|e| e.to_string()).unwrap_err();
        assert!(message.contains("rho"), "{name}: {message}");
    }
}

#[test]
fn the_readme_embedding_example_is_examples_embedding_rs() {
    let root = std::path::Path::new(env!("CARGO_MANIFEST_DIR"));
    let readme = std::fs::read_to_string(root.join("README.md")).unwrap();
    let example = std::fs::read_to_string(root.join("examples/embedding.rs")).unwrap();
    let section = readme.split("## Embedding it").nth(1).expect("the README has the section");
    let block = section.split("```rust\n").nth(1).and_then(|b| b.split("```").next()).expect("a rust block");
    assert_eq!(block, example, "the README's block and examples/embedding.rs differ");
}
