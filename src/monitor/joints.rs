//! The robot's joint states on the monitor's clock, and the state at any instant between two of
//! them (linear per joint). A state is the robot model's [`JointPositions`](crate::robot::JointPositions).

use std::collections::VecDeque;
use std::sync::Arc;
use std::time::Duration;

use crate::error::{Error, Result};

/// The robot's joint state: its joint positions by name (radians or metres, as the robot
/// model defines each joint), the robot model's own type.
pub type JointState = crate::robot::JointPositions;

/// Where a frame's joint state came from.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize)]
#[serde(rename_all = "snake_case", tag = "kind")]
pub enum JointSource {
    /// Linear per joint between the states at `before` and `after` (`before <= at <= after`).
    Interpolated {
        #[serde(with = "super::answer::seconds")]
        before: Duration,
        #[serde(with = "super::answer::seconds")]
        after: Duration,
    },
    /// The nearest state, at `sample`: `at` lies outside the states known.
    Nearest {
        #[serde(with = "super::answer::seconds")]
        sample: Duration,
    },
}

/// The joint state at an instant and how well it is known.
#[derive(Clone, Debug, PartialEq, serde::Serialize)]
pub struct JointSample {
    #[serde(with = "super::answer::seconds")]
    pub at: Duration,
    pub state: Arc<JointState>,
    pub source: JointSource,
    /// How far the state may be from the truth in time: the width of the interpolation's
    /// interval, or the distance to the nearest state.
    #[serde(with = "super::answer::seconds")]
    pub gap: Duration,
}

impl JointSample {
    /// The newest measured state this one was made from.
    pub fn newest(&self) -> Duration {
        match self.source {
            JointSource::Interpolated { after, .. } => after,
            JointSource::Nearest { sample } => sample,
        }
    }
}

/// Recent joint states, oldest first, all with the same joints.
#[derive(Debug)]
pub struct JointHistory {
    names: Vec<String>,
    states: VecDeque<(Duration, Vec<f64>)>,
    keep: Duration,
}

/// States kept at most, whatever `keep` says (10 s at 1 kHz).
const MAX_STATES: usize = 10_000;

impl JointHistory {
    /// A history that keeps states up to `keep` older than the newest.
    pub fn new(keep: Duration) -> Self {
        JointHistory { names: Vec::new(), states: VecDeque::new(), keep }
    }

    /// The newest state's time.
    pub fn newest(&self) -> Option<Duration> {
        self.states.back().map(|s| s.0)
    }

    /// Adds the state at `at`: later than every state so far, finite values, and the joints of
    /// the first state.
    pub fn push(&mut self, at: Duration, state: &JointState) -> Result<()> {
        let err = |subject: String, message: String| Error::Monitor { subject, message };
        if state.is_empty() {
            return Err(err("joint state".into(), "has no joints".into()));
        }
        if let Some((name, v)) = state.iter().find(|(_, v)| !v.is_finite()) {
            return Err(err(format!("joint `{name}`"), format!("position must be finite, got {v}")));
        }
        if let Some(last) = self.newest()
            && at <= last
        {
            return Err(err(
                "joint state".into(),
                format!(
                    "timestamp {:.6} s is not after the last one, {:.6} s: timestamps must increase",
                    at.as_secs_f64(),
                    last.as_secs_f64()
                ),
            ));
        }
        if self.names.is_empty() {
            self.names = state.iter().map(|(n, _)| n.to_string()).collect();
        } else if let Some(missing) = self.names.iter().find(|n| state.get(n).is_none()) {
            return Err(err(format!("joint `{missing}`"), "missing from the joint state".into()));
        } else if let Some((extra, _)) = state.iter().find(|(n, _)| !self.names.iter().any(|m| m == n)) {
            return Err(err(
                format!("joint `{extra}`"),
                format!("not among the joints of the first state ({})", self.names.join(", ")),
            ));
        }
        let values = self.names.iter().map(|n| state.get(n).unwrap_or(f64::NAN)).collect();
        self.states.push_back((at, values));
        while self.states.len() > MAX_STATES || self.states.front().is_some_and(|s| s.0.saturating_add(self.keep) < at)
        {
            self.states.pop_front();
        }
        Ok(())
    }

    /// The state at `at`: interpolated between the two states around it, else the nearest one.
    pub fn at(&self, at: Duration) -> Option<JointSample> {
        let n = self.states.partition_point(|s| s.0 <= at);
        let state = |values: &[f64]| Arc::new(self.names.iter().cloned().zip(values.iter().copied()).collect());
        let sample = match (n.checked_sub(1).and_then(|i| self.states.get(i)), self.states.get(n)) {
            (Some((t0, v0)), _) if *t0 == at => JointSample {
                at,
                state: state(v0),
                source: JointSource::Interpolated { before: *t0, after: *t0 },
                gap: Duration::ZERO,
            },
            (Some((t0, v0)), Some((t1, v1))) => {
                let s = (at - *t0).as_secs_f64() / (*t1 - *t0).as_secs_f64();
                let values: Vec<f64> = v0.iter().zip(v1).map(|(a, b)| a + (b - a) * s).collect();
                JointSample {
                    at,
                    state: state(&values),
                    source: JointSource::Interpolated { before: *t0, after: *t1 },
                    gap: *t1 - *t0,
                }
            }
            (Some((t, v)), None) => {
                JointSample { at, state: state(v), source: JointSource::Nearest { sample: *t }, gap: at - *t }
            }
            (None, Some((t, v))) => {
                JointSample { at, state: state(v), source: JointSource::Nearest { sample: *t }, gap: *t - at }
            }
            (None, None) => return None,
        };
        Some(sample)
    }
}
