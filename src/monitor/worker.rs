//! The worker thread: takes the cameras' images, renders the robot for them, builds each frame
//! on an engine of its own (double buffered: the queries keep answering from the last one),
//! warms it up with the last query, and hands it over.

use std::sync::atomic::Ordering;
use std::sync::{Arc, PoisonError};

use crate::engine::Engine;
use crate::frame::Frame;

use super::Shared;
use super::answer::FrameInfo;
use super::assemble::{CameraImage, frame};

/// An engine with the frame it was given (`None`: a spare).
pub(super) struct Prepared {
    pub engine: Engine,
    pub info: Option<Arc<FrameInfo>>,
    /// The frame itself, kept for [`super::Monitor::frame_of`].
    pub frame: Option<Arc<Frame>>,
}

pub(super) fn run(shared: Arc<Shared>) {
    let rig = shared.map.rig().clone();
    let mut images: Vec<Option<CameraImage>> = (0..rig.cameras.len()).map(|_| None).collect();
    let mut number = 0u64;
    while let Some(taken) = shared.inbox.wait() {
        for (k, submission) in taken.into_iter().enumerate() {
            let Some(submission) = submission else { continue };
            match CameraImage::new(&rig, k, submission) {
                Ok(image) => images[k] = Some(image),
                Err(e) => shared.record_failure(e.to_string()),
            }
        }
        let renderer = shared.renderer.as_deref();
        for (k, image) in images.iter_mut().enumerate() {
            if let Some(image) = image
                && image.needs_robot()
            {
                image.render_robot(&rig, k, renderer, &shared.joints, shared.config.joint_max_gap);
            }
        }
        let (frame, cameras, warnings) = match frame(&rig, &images, shared.config.min_valid_fraction) {
            Ok(built) => built,
            Err(e) => {
                shared.record_failure(e.to_string());
                continue;
            }
        };
        let frame = Arc::new(frame);
        let Some(mut prepared) = shared.exchange.checkout().or_else(|| shared.new_engine()) else { continue };
        number += 1;
        let info = Arc::new(FrameInfo { number, cameras, warnings });
        let warm = shared.warm.lock().unwrap_or_else(PoisonError::into_inner).clone();
        // A panic in the engine loses that engine and this frame, not the monitor.
        let result = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
            prepared.engine.new_frame(&frame, shared.config.shadow)?;
            if let Some(warm) = &warm
                && let Err(e) = prepared.engine.evaluate(&warm.0, &warm.1)
            {
                // The first cycle on a frame fills the engine's per-frame state; its answer is
                // the query's to compute again, and so is its error.
                shared.record_failure(format!("warm-up query: {e}"));
            }
            Ok::<(), crate::Error>(())
        }));
        match result {
            Ok(Ok(())) => {
                prepared.info = Some(info);
                prepared.frame = Some(frame);
                shared.exchange.publish(prepared);
                shared.frames.fetch_add(1, Ordering::Relaxed);
            }
            Ok(Err(e)) => {
                shared.record_failure(e.to_string());
                (prepared.info, prepared.frame) = (None, None);
                shared.exchange.give_back(prepared);
            }
            Err(_) => shared.record_failure("the engine panicked on a frame; that engine was dropped".into()),
        }
    }
}
