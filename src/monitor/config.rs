//! How old the monitor lets its inputs get, and how it builds frames.

use std::time::Duration;

use crate::error::{Error, Result};
use crate::frame::RobotShadow;
use crate::rig::Rig;

/// A camera's image is stale once older than this by default: three frames at 30 Hz.
pub const DEFAULT_MAX_AGE: Duration = Duration::from_millis(100);

#[derive(Clone, Debug, PartialEq)]
pub struct MonitorConfig {
    /// Per rig camera (rig order), the oldest its image may be at a query. A principal image
    /// older than this makes every answer unknown; a secondary one abstains.
    pub max_age: Vec<Duration>,
    /// The widest a joint state may be off an image's timestamp (the interpolation's interval,
    /// or the distance to the nearest state outside the states known): beyond it the robot's
    /// image is withheld from that camera and the robot reads as an obstacle there.
    pub joint_max_gap: Duration,
    /// Joint states kept, back from the newest.
    pub joint_history: Duration,
    /// How far in the monitor's future a timestamp may be (clock skew between a driver and the
    /// host); a later one is refused, as it would never age.
    pub future_tolerance: Duration,
    /// What lies behind a robot pixel.
    pub shadow: RobotShadow,
    /// A camera image with fewer valid pixels than this share is flagged (0 to 1).
    pub min_valid_fraction: f64,
}

impl MonitorConfig {
    /// [`DEFAULT_MAX_AGE`] for every camera of `rig`, joint states within 20 ms, 2 s of them
    /// kept, 5 ms of clock skew, the default robot shadow, and images under 10 % valid flagged.
    pub fn new(rig: &Rig) -> Self {
        MonitorConfig {
            max_age: vec![DEFAULT_MAX_AGE; rig.cameras.len()],
            joint_max_gap: Duration::from_millis(20),
            joint_history: Duration::from_secs(2),
            future_tolerance: Duration::from_millis(5),
            shadow: RobotShadow::default(),
            min_valid_fraction: 0.1,
        }
    }

    /// The same with camera `k`'s maximum age set.
    pub fn with_max_age(mut self, k: usize, max_age: Duration) -> Self {
        if let Some(m) = self.max_age.get_mut(k) {
            *m = max_age;
        }
        self
    }

    pub(super) fn validate(&self, rig: &Rig) -> Result<()> {
        let err = |field: &str, message: String| Error::Monitor { subject: format!("config `{field}`"), message };
        if self.max_age.len() != rig.cameras.len() {
            return Err(err("max_age", format!("{} ages for {} cameras", self.max_age.len(), rig.cameras.len())));
        }
        if let Some(k) = self.max_age.iter().position(|a| a.is_zero()) {
            return Err(err("max_age", format!("camera `{}`: must be > 0", rig.cameras[k].name)));
        }
        if self.joint_history < self.joint_max_gap {
            return Err(err("joint_history", "must be at least joint_max_gap".into()));
        }
        if let RobotShadow::Thickness { metres } = self.shadow
            && !(metres >= 0.0)
        {
            return Err(err("shadow", format!("thickness must be >= 0 m, got {metres}")));
        }
        if !(0.0..=1.0).contains(&self.min_valid_fraction) {
            return Err(err("min_valid_fraction", format!("must be 0 to 1, got {}", self.min_valid_fraction)));
        }
        Ok(())
    }
}
