//! The hand-over of prepared engines between the worker and the queries, and the inbox the
//! cameras push into. Every lock here is held only to move a value in or out: never during a
//! query, a frame's processing or a render. Checked with loom (`tests/loom_monitor.rs`).

use std::time::Duration;

#[cfg(loom)]
use loom::sync::{Condvar, Mutex, MutexGuard};
#[cfg(not(loom))]
use std::sync::{Condvar, Mutex, MutexGuard};

fn lock<T>(m: &Mutex<T>) -> MutexGuard<'_, T> {
    // Nothing panics while holding these locks (they only move values); a poisoned one still
    // holds consistent state.
    m.lock().unwrap_or_else(std::sync::PoisonError::into_inner)
}

/// Prepared values (engines with their frame) from a producer to a consumer, newest wins, with
/// the values the consumer is done with kept as spares for the producer.
#[derive(Debug)]
pub struct Exchange<T> {
    slots: Mutex<Slots<T>>,
}

#[derive(Debug)]
struct Slots<T> {
    ready: Option<T>,
    spares: Vec<T>,
}

impl<T> Exchange<T> {
    pub fn new(spares: Vec<T>) -> Self {
        Exchange { slots: Mutex::new(Slots { ready: None, spares }) }
    }

    /// Producer: a value to prepare: a spare, else the ready one the consumer has not taken
    /// (about to be superseded anyway).
    pub fn checkout(&self) -> Option<T> {
        let mut s = lock(&self.slots);
        s.spares.pop().or_else(|| s.ready.take())
    }

    /// Producer: publishes a prepared value; a ready one the consumer has not taken becomes a spare.
    pub fn publish(&self, value: T) {
        let mut s = lock(&self.slots);
        if let Some(old) = s.ready.replace(value) {
            s.spares.push(old);
        }
    }

    /// Producer: returns a value it did not publish.
    pub fn give_back(&self, value: T) {
        lock(&self.slots).spares.push(value);
    }

    /// The ready value and the spares (for checks that nothing was lost).
    pub fn into_parts(self) -> (Option<T>, Vec<T>) {
        let s = self.slots.into_inner().unwrap_or_else(std::sync::PoisonError::into_inner);
        (s.ready, s.spares)
    }

    /// Consumer: replaces `current` by the ready value, if there is one, and keeps the old one
    /// as a spare. Whether it did.
    pub fn swap(&self, current: &mut Option<T>) -> bool {
        let mut s = lock(&self.slots);
        let Some(new) = s.ready.take() else { return false };
        if let Some(old) = current.replace(new) {
            s.spares.push(old);
        }
        true
    }
}

/// Why the inbox refused a submission.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Refusal {
    /// Not after the camera's last accepted timestamp, which is given.
    NotAfter(Duration),
    /// The monitor is shutting down.
    Closed,
}

/// Per camera the newest submission not yet taken, and the worker's doorbell: it rings when
/// camera 0 (the principal) has one.
#[derive(Debug)]
pub struct Inbox<T> {
    state: Mutex<InboxState<T>>,
    bell: Condvar,
}

#[derive(Debug)]
struct InboxState<T> {
    pending: Vec<Option<T>>,
    last_at: Vec<Option<Duration>>,
    accepted: Vec<u64>,
    /// Submissions replaced before the worker took them.
    dropped: Vec<u64>,
    closed: bool,
}

/// What the worker takes: per camera the newest submission since the last take.
pub type Taken<T> = Vec<Option<T>>;

impl<T> Inbox<T> {
    pub fn new(cameras: usize) -> Self {
        Inbox {
            state: Mutex::new(InboxState {
                pending: (0..cameras).map(|_| None).collect(),
                last_at: vec![None; cameras],
                accepted: vec![0; cameras],
                dropped: vec![0; cameras],
                closed: false,
            }),
            bell: Condvar::new(),
        }
    }

    /// Camera `k`'s submission at `at`, made by `make` from its sequence number (1, 2, ... per
    /// camera) once `at` is known to be later than the camera's last. Replaces one not taken yet.
    ///
    /// # Panics
    /// If `k` is not a camera of the inbox (the monitor checks it first).
    pub fn submit(&self, k: usize, at: Duration, make: impl FnOnce(u64) -> T) -> Result<u64, Refusal> {
        let mut s = lock(&self.state);
        if s.closed {
            return Err(Refusal::Closed);
        }
        if let Some(last) = s.last_at[k]
            && at <= last
        {
            return Err(Refusal::NotAfter(last));
        }
        s.last_at[k] = Some(at);
        s.accepted[k] += 1;
        let seq = s.accepted[k];
        let replaced = s.pending[k].replace(make(seq));
        if replaced.is_some() {
            s.dropped[k] += 1;
        }
        drop(s);
        // The replaced image is freed outside the lock.
        drop(replaced);
        if k == 0 {
            self.bell.notify_one();
        }
        Ok(seq)
    }

    /// Worker: waits until the principal camera has a submission, then takes every camera's
    /// pending one. `None` once closed.
    pub fn wait(&self) -> Option<Taken<T>> {
        let mut s = lock(&self.state);
        loop {
            if s.closed {
                return None;
            }
            if s.pending[0].is_some() {
                return Some(s.pending.iter_mut().map(Option::take).collect());
            }
            s = self.bell.wait(s).unwrap_or_else(std::sync::PoisonError::into_inner);
        }
    }

    /// Per camera: submissions accepted, and those replaced before the worker took them.
    pub fn counts(&self) -> (Vec<u64>, Vec<u64>) {
        let s = lock(&self.state);
        (s.accepted.clone(), s.dropped.clone())
    }

    /// Wakes the worker for good: [`Inbox::wait`] returns `None` from now on.
    pub fn close(&self) {
        lock(&self.state).closed = true;
        self.bell.notify_all();
    }
}
