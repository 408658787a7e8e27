//! Time: the monitor's [`Clock`] (`depthgrid::monitor`), so that live mode's cameras, joints and
//! queries and the measured query times all read one clock. Tests drive live mode with a
//! [`ManualClock`] and the static views with a [`MockClock`].

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

pub use depthgrid::monitor::{Clock, ManualClock, SystemClock};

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
