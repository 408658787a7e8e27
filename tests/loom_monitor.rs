//! The monitor's hand-over primitives under every interleaving loom explores. Run with
//! `RUSTFLAGS="--cfg loom" cargo test --release --test loom_monitor` (in a target directory of
//! its own: the flag rebuilds everything); without the flag this file is empty.

#![cfg(loom)]

use std::time::Duration;

use depthgrid::monitor::exchange::{Exchange, Inbox};
use loom::sync::Arc;
use loom::thread;

/// An engine: which one, and the frame it was last given.
type Engine = (u32, u32);

/// The worker prepares frames 1 and 2 while a query takes what is ready: it only ever sees
/// newer frames, the worker always finds an engine (two suffice: one answering, one being
/// prepared), and at the end every engine is somewhere exactly once.
#[test]
fn engines_are_handed_over_newest_first_and_never_lost() {
    loom::model(|| {
        let exchange = Arc::new(Exchange::new(vec![(0, 0), (1, 0)]));
        let worker = {
            let exchange = exchange.clone();
            thread::spawn(move || {
                for frame in 1..=2 {
                    let mut engine: Engine = exchange.checkout().expect("a spare or the unread ready one");
                    engine.1 = frame;
                    exchange.publish(engine);
                }
            })
        };
        let mut current: Option<Engine> = None;
        let mut seen = 0;
        for _ in 0..2 {
            if exchange.swap(&mut current) {
                let frame = current.expect("swapped in").1;
                assert!(frame > seen, "frame {frame} after {seen}");
                seen = frame;
            }
        }
        worker.join().unwrap();
        let exchange = Arc::try_unwrap(exchange).expect("the worker is done");
        let (ready, spares) = exchange.into_parts();
        if let Some(r) = ready {
            assert!(r.1 > seen, "the ready frame {} is newer than the one answering ({seen})", r.1);
        }
        let mut ids: Vec<u32> = current.into_iter().chain(ready).chain(spares).map(|e| e.0).collect();
        ids.sort();
        assert_eq!(ids, vec![0, 1]);
    });
}

/// A camera thread submits a secondary image and then two principal ones; the worker, waiting
/// on the doorbell, is never left asleep, gets the principal images in order (the older one
/// possibly replaced), and takes the secondary one with the first principal image it gets.
#[test]
fn the_worker_wakes_for_every_principal_image_and_loses_none() {
    loom::model(|| {
        let inbox = Arc::new(Inbox::new(2));
        let camera = {
            let inbox = inbox.clone();
            thread::spawn(move || {
                let ns = Duration::from_nanos;
                assert_eq!(inbox.submit(1, ns(1), |seq| seq), Ok(1));
                assert_eq!(inbox.submit(0, ns(1), |seq| seq), Ok(1));
                assert_eq!(inbox.submit(0, ns(2), |seq| seq), Ok(2));
                assert!(inbox.submit(0, ns(2), |seq| seq).is_err(), "not after the last");
            })
        };
        let (mut last, mut secondary) = (0, false);
        while last < 2 {
            let taken = inbox.wait().expect("not closed");
            let principal = taken[0].expect("woken for a principal image");
            assert!(principal > last);
            if last == 0 {
                assert_eq!(taken[1], Some(1), "the secondary image came before the first principal one");
            }
            secondary |= taken[1].is_some();
            last = principal;
        }
        assert!(secondary);
        camera.join().unwrap();
        let (accepted, dropped) = inbox.counts();
        assert_eq!(accepted, vec![2, 1]);
        assert!(dropped[0] <= 1 && dropped[1] == 0);
    });
}

/// Closing wakes a waiting worker for good.
#[test]
fn closing_wakes_the_worker() {
    loom::model(|| {
        let inbox: Arc<Inbox<u64>> = Arc::new(Inbox::new(1));
        let worker = {
            let inbox = inbox.clone();
            thread::spawn(move || while inbox.wait().is_some() {})
        };
        let _ = inbox.submit(0, Duration::from_nanos(1), |seq| seq);
        inbox.close();
        worker.join().unwrap();
        assert!(inbox.submit(0, Duration::from_nanos(2), |seq| seq).is_err());
    });
}
