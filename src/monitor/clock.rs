//! The monitor's time: a [`Duration`] since an epoch the caller chooses. Every timestamp given to
//! the monitor (frames, joint states) and every age it reports are on its [`Clock`].

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// Where the monitor reads "now". Timestamps submitted to it must be on the same clock.
pub trait Clock: Send + Sync {
    /// Time since the clock's epoch.
    fn now(&self) -> Duration;
}

/// The system's monotonic clock, its epoch the moment it was made (or an `Instant` given).
#[derive(Clone, Copy, Debug)]
pub struct SystemClock {
    epoch: Instant,
}

impl SystemClock {
    pub fn new() -> Self {
        SystemClock { epoch: Instant::now() }
    }

    /// A clock whose epoch is `epoch`: a driver's `Instant` `t` is the timestamp [`SystemClock::at`]`(t)`.
    pub fn since(epoch: Instant) -> Self {
        SystemClock { epoch }
    }

    /// An `Instant` as a timestamp on this clock (`0` for one before the epoch).
    pub fn at(&self, instant: Instant) -> Duration {
        instant.saturating_duration_since(self.epoch)
    }
}

impl Default for SystemClock {
    fn default() -> Self {
        SystemClock::new()
    }
}

impl Clock for SystemClock {
    fn now(&self) -> Duration {
        self.epoch.elapsed()
    }
}

/// A clock that moves only when told: for tests. Clones share the time.
#[derive(Clone, Debug, Default)]
pub struct ManualClock {
    nanos: Arc<AtomicU64>,
}

impl ManualClock {
    pub fn new(start: Duration) -> Self {
        let clock = ManualClock::default();
        clock.set(start);
        clock
    }

    pub fn set(&self, t: Duration) {
        self.nanos.store(t.as_nanos().min(u64::MAX as u128) as u64, Ordering::SeqCst);
    }

    pub fn advance(&self, by: Duration) {
        self.nanos.fetch_add(by.as_nanos().min(u64::MAX as u128) as u64, Ordering::SeqCst);
    }
}

impl Clock for ManualClock {
    fn now(&self) -> Duration {
        Duration::from_nanos(self.nanos.load(Ordering::SeqCst))
    }
}
