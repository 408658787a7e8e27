//! The monitor under load on the system clock: camera threads at 30 Hz with random stalls,
//! drops and garbage, a joint-state thread at 1 kHz with stalls of its own, and a controller
//! querying as fast as it can. No panic; every answer equals a fresh engine's on the frames
//! and joint states it names; every camera is flagged stale at the first answer past its
//! maximum age. A few seconds by default; `DEPTHGRID_SOAK_SECS` for longer.

mod monitor_common;

use std::collections::{BTreeMap, HashMap};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use depthgrid::Error;
use depthgrid::frame::{DepthImage, RobotShadow};
use depthgrid::monitor::{
    Answer, CameraState, Clock, JointSource, Monitor, MonitorConfig, RobotRenderer, SystemClock, Unknown,
};
use depthgrid::query::QueryOptions;
use depthgrid::scene::rng::SplitMix64;
use monitor_common::*;

const CAMERAS: usize = 3;
const MAX_AGE: Duration = Duration::from_millis(100);
/// Joint 1's speed (rad/s): the arm moves visibly between frames.
const RATE: f64 = 0.8;

/// At least 3 s: every camera's long stall falls in them.
fn seconds() -> f64 {
    std::env::var("DEPTHGRID_SOAK_SECS").ok().and_then(|s| s.parse().ok()).unwrap_or(3.0f64).max(3.0)
}

/// Submissions a camera thread refused, by kind (all expected).
#[derive(Default, Debug)]
struct Refused {
    wrong_size: usize,
    not_after: usize,
    future: usize,
}

#[test]
fn soak() {
    let secs = seconds();
    let scene = Arc::new(ArmScene::new(CAMERAS, 64, 48));
    let clock = Arc::new(SystemClock::new());
    let renderer = Arc::new(ArmRenderer(scene.clone()));
    let mut config = MonitorConfig::new(&scene.rig);
    config.max_age = vec![MAX_AGE; CAMERAS];
    let monitor = Monitor::builder(scene.map.clone())
        .clock(clock.clone())
        .renderer(renderer.clone())
        .config(config)
        .start()
        .expect("a monitor");
    let images: Mutex<HashMap<(usize, u64), DepthImage>> = Mutex::new(HashMap::new());
    let refused: Mutex<Refused> = Mutex::new(Refused::default());
    let end = clock.now() + Duration::from_secs_f64(secs);
    let points = points(q_at(Duration::from_secs_f64(secs / 2.0), RATE), 0.4);
    let options = QueryOptions { threads: 1, ..QueryOptions::default() };
    let sleep = |d: Duration| std::thread::sleep(d);

    let summary: Summary = std::thread::scope(|s| {
        for k in 0..CAMERAS {
            let (scene, clock, monitor, images, refused) = (&scene, &clock, &monitor, &images, &refused);
            s.spawn(move || {
                let mut rng = SplitMix64::new(0x50a1 + k as u64);
                let mut n = 0u32;
                while clock.now() < end {
                    n += 1;
                    // One long stall per camera at its own time, and random short ones.
                    let stall = if n == 20 + 25 * k as u32 {
                        250
                    } else if rng.uniform() < 0.03 {
                        rng.below(150)
                    } else {
                        0
                    };
                    sleep(Duration::from_millis(33 + stall as u64));
                    if rng.uniform() < 0.05 {
                        continue; // dropped by the driver
                    }
                    // Taken a few milliseconds before it arrives.
                    let at = clock.now().saturating_sub(Duration::from_micros(1_000 + rng.below(4_000) as u64));
                    let i = scene.rig.cameras[k].intrinsics;
                    let r = rng.uniform();
                    let image = if r < 0.04 {
                        DepthImage { width: i.width, height: i.height, metres: vec![f32::NAN; i.pixel_count()] }
                    } else if r < 0.06 {
                        DepthImage { width: i.width, height: i.height, metres: vec![0.0; i.pixel_count()] }
                    } else {
                        scene.depth(k, q_at(at, RATE))
                    };
                    let garbage = rng.uniform();
                    let submit = |at: Duration, image: DepthImage| monitor.submit_frame(k, at, image);
                    let result = if garbage < 0.03 {
                        submit(
                            at,
                            DepthImage {
                                width: i.width - 1,
                                height: i.height,
                                metres: vec![1.0; i.pixel_count() - i.height as usize],
                            },
                        )
                    } else if garbage < 0.06 {
                        submit(Duration::ZERO, image.clone())
                    } else if garbage < 0.08 {
                        submit(clock.now() + Duration::from_millis(50), image.clone())
                    } else {
                        let kept = image.clone();
                        submit(at, image).inspect(|&seq| {
                            images.lock().unwrap().insert((k, seq), kept);
                        })
                    };
                    match result {
                        Ok(_) => {}
                        Err(Error::Frame { .. }) => refused.lock().unwrap().wrong_size += 1,
                        Err(Error::Monitor { message, .. }) if message.contains("increase") => {
                            refused.lock().unwrap().not_after += 1
                        }
                        Err(Error::Monitor { message, .. }) if message.contains("never age") => {
                            refused.lock().unwrap().future += 1
                        }
                        Err(e) => panic!("camera {k}: unexpected refusal: {e}"),
                    }
                }
            });
        }
        {
            let (clock, monitor) = (&clock, &monitor);
            s.spawn(move || {
                let mut rng = SplitMix64::new(0x101a);
                while clock.now() < end {
                    sleep(Duration::from_millis(1));
                    if rng.uniform() < 0.0005 {
                        sleep(Duration::from_millis(60)); // the joint stream stalls
                    }
                    let t = clock.now();
                    monitor.submit_joints(t, &joint_state(q_at(t, RATE))).expect("joint states in order");
                }
            });
        }
        let controller = s.spawn(|| {
            let mut summary = Summary::default();
            let mut last: Option<Answer> = None;
            while clock.now() < end {
                let a = monitor.query(&points, &options).expect("a query");
                summary.check(&a, last.as_ref());
                last = Some(a);
            }
            summary
        });
        controller.join().expect("the controller")
    });

    let health = monitor.health();
    let refused = refused.into_inner().unwrap();
    let images = images.into_inner().unwrap();
    eprintln!("soak: {secs} s, {health:?}, refused {refused:?}");
    assert!(health.worker_running, "{health:?}");
    assert!(refused.wrong_size > 0 && refused.not_after > 0 && refused.future > 0, "{refused:?}");

    let Summary { answers, fresh, unknown_stale, abstained, distinct } = summary;
    eprintln!(
        "soak: {answers} answers: {fresh} evaluated, {unknown_stale} unknown (principal stale), {abstained} with a secondary abstaining"
    );
    assert!(fresh > 0 && unknown_stale > 0 && abstained > 0, "every path was taken");

    // Every answer equals a fresh engine's on what it names (answers naming the same frame and
    // camera states were checked equal to the first of them as they came).
    let r: &dyn RobotRenderer = &*renderer;
    for a in distinct.values() {
        let want = expected(&scene.map, a, &images, Some(r), &points, &options, RobotShadow::default());
        assert_eq!(a.points, want, "frame {:?}", a.frame.as_ref().unwrap().number);
    }
    eprintln!("soak: {} distinct frames and camera states checked against a fresh engine", distinct.len());
}

/// What the controller saw, checked answer by answer as they come.
#[derive(Default)]
struct Summary {
    answers: usize,
    fresh: usize,
    unknown_stale: usize,
    abstained: usize,
    /// The first answer per frame number and camera states.
    distinct: BTreeMap<(u64, Vec<CameraState>), Answer>,
}

impl Summary {
    /// Ages and states from the answer's own clock reading: a camera past its maximum age is
    /// stale in the first answer after; the joint state named is the arm's at each image's
    /// timestamp; answers go forward in time and frames.
    fn check(&mut self, a: &Answer, previous: Option<&Answer>) {
        self.answers += 1;
        if let Some(p) = previous {
            assert!(a.at >= p.at);
            if let (Some(f), Some(g)) = (&p.frame, &a.frame) {
                assert!(g.number >= f.number, "frames go forward");
            }
        }
        let Some(frame) = &a.frame else {
            assert_eq!(a.unknown, Some(Unknown::NoFrame));
            return;
        };
        for (k, (c, input)) in a.cameras.iter().zip(&frame.cameras).enumerate() {
            let age = input.at.map(|t| a.at.saturating_sub(t));
            assert_eq!(c.age, age, "camera {k}");
            let want = match age {
                None => CameraState::Missing,
                Some(age) if age > MAX_AGE => CameraState::Stale,
                Some(_) => CameraState::Fresh,
            };
            assert_eq!(c.state, want, "camera {k} at {:?}: age {age:?}", a.at);
            if let (Some(j), Some(t)) = (&input.joints, input.at) {
                assert_eq!(j.at, t);
                let truth = match j.source {
                    JointSource::Interpolated { .. } => q_at(t, RATE),
                    JointSource::Nearest { sample } => q_at(sample, RATE),
                };
                let got = q_of(&j.state);
                assert!(got.iter().zip(truth).all(|(g, w)| (g - w).abs() < 1e-9), "camera {k}: {got:?} vs {truth:?}");
            }
        }
        match a.unknown {
            Some(Unknown::PrincipalStale { .. }) => {
                self.unknown_stale += 1;
                assert!(a.points.iter().all(|p| *p == unknown()));
            }
            Some(Unknown::NoFrame) => panic!("no frame, yet a frame is named"),
            None => {
                self.fresh += 1;
                self.abstained += usize::from(a.cameras[1..].iter().any(|c| c.state != CameraState::Fresh));
            }
        }
        let key = (frame.number, a.cameras.iter().map(|c| c.state).collect());
        let first = self.distinct.entry(key).or_insert_with(|| a.clone());
        assert_eq!(first.points, a.points, "the same frame and camera states, another answer");
    }
}
