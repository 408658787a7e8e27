//! Time, read through a [`Clock`] so that tests with a [`MockClock`] see the same animation time
//! and the same measured query rate on every run.

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

/// A monotonic time source.
pub trait Clock: Send + Sync {
    /// Time since the clock's own origin.
    fn now(&self) -> Duration;
}

/// The system's monotonic clock.
#[derive(Debug)]
pub struct SystemClock {
    origin: Instant,
}

impl Default for SystemClock {
    fn default() -> Self {
        SystemClock { origin: Instant::now() }
    }
}

impl Clock for SystemClock {
    fn now(&self) -> Duration {
        self.origin.elapsed()
    }
}

/// A clock for tests: it reads `now` and then moves it on by `tick`, so that each measured
/// interval is a whole number of ticks.
#[derive(Debug)]
pub struct MockClock {
    nanos: AtomicU64,
    tick_nanos: u64,
}

impl MockClock {
    pub fn new(start: Duration, tick: Duration) -> Self {
        MockClock { nanos: AtomicU64::new(start.as_nanos() as u64), tick_nanos: tick.as_nanos() as u64 }
    }

    pub fn set(&self, now: Duration) {
        self.nanos.store(now.as_nanos() as u64, Ordering::SeqCst);
    }
}

impl Clock for MockClock {
    fn now(&self) -> Duration {
        Duration::from_nanos(self.nanos.fetch_add(self.tick_nanos, Ordering::SeqCst))
    }
}
