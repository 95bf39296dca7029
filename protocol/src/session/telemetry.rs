//! Telemetry off the loop's critical path: a publisher thread of its own.
//!
//! One [`TelemetryThread`] can publish several streams (the robots of a lab, each its
//! [`TelemetryQueue`]), so that a process serving many robots wakes one thread per flush, not
//! one per robot: eight robots' threads took 18 % of a lab controller process's CPU, mostly
//! their wake-ups (`perf`, docs/performance.md).
//!
//! The loop hands each encoded telemetry message to [`TelemetryQueue::send`], which only
//! queues it (no system call, no wake-up: the publisher thread is not waiting on the queue, it
//! sleeps for [`TelemetryQueue::FLUSH_EVERY`] and then publishes everything queued, in order).
//! So the next loop message never waits behind telemetry, and every telemetry sample is still
//! published, [`FLUSH_EVERY`](TelemetryQueue::FLUSH_EVERY) later at most. A full queue drops
//! (counted: [`TelemetryCounts::dropped`]); [`TelemetryQueue::finish`] publishes what is left
//! and returns the counts.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, Sender, SyncSender, TryRecvError};
use std::time::Duration;

/// What a telemetry queue did.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct TelemetryCounts {
    /// Messages published.
    pub published: u64,
    /// Messages dropped because the queue was full.
    pub dropped: u64,
    /// Publications zenoh refused.
    pub failed: u64,
}

/// A publisher thread for one or more telemetry streams: every
/// [`TelemetryQueue::FLUSH_EVERY`] it publishes what each stream's queue holds, stream by
/// stream, in order. It ends when every handle is gone and every stream finished.
#[derive(Clone, Debug)]
pub struct TelemetryThread {
    streams: Sender<Stream>,
}

impl TelemetryThread {
    /// Starts the thread (named `<name>-telemetry`).
    pub fn spawn(name: &str) -> Result<Self, std::io::Error> {
        let (streams, new) = std::sync::mpsc::channel();
        std::thread::Builder::new()
            .name(format!("{name}-telemetry"))
            .spawn(move || publish_until_closed(&new))?;
        Ok(Self { streams })
    }

    /// The thread a lab's robots share, or `None` after a warning when the host refuses one
    /// more thread (each robot then gets a thread of its own: [`TelemetryQueue::on`]).
    pub fn for_lab(name: &str) -> Option<Self> {
        super::spawned_or_warn(Self::spawn(name), "the lab's telemetry thread", "one per robot")
    }

    /// A queue for `publisher`'s stream, published by this thread. With `auth` (the robot's
    /// key), every message goes out with its authentication tag, computed on this thread.
    pub fn queue(
        &self,
        publisher: zenoh::pubsub::Publisher<'static>,
        auth: Option<&crate::AuthKey>,
    ) -> TelemetryQueue {
        let (tx, rx) = std::sync::mpsc::sync_channel(TelemetryQueue::CAPACITY);
        let (done, result) = std::sync::mpsc::sync_channel(1);
        let sealer = auth.map(|k| crate::Sealer::new(k.clone(), publisher.key_expr().as_str()));
        let stream = Stream {
            publisher,
            sealer,
            rx,
            counts: TelemetryCounts::default(),
            last_published: false,
            done,
        };
        // A thread that is gone (it panicked) leaves the queue's messages unpublished: its
        // `finish` then returns no counts but the drops.
        let registered = self.streams.send(stream).is_ok();
        TelemetryQueue {
            tx: registered.then_some(tx),
            dropped: Arc::new(AtomicU64::new(0)),
            result: Some(result),
        }
    }
}

/// One stream's end of a [`TelemetryThread`]: the loop queues its encoded messages here.
#[derive(Debug)]
pub struct TelemetryQueue {
    tx: Option<SyncSender<Outgoing>>,
    dropped: Arc<AtomicU64>,
    /// Where the thread answers when this stream is finished: its counts and whether its last
    /// message was published.
    result: Option<Receiver<(TelemetryCounts, bool)>>,
}

impl TelemetryQueue {
    /// How often the publisher thread publishes what was queued.
    pub const FLUSH_EVERY: Duration = Duration::from_millis(5);
    /// Messages queued at most per stream: 2 s of a 1 kHz stream, or 46 ms of the fastest
    /// lockstep loop we measured (44 000 steps/s), nine flush periods.
    pub const CAPACITY: usize = 2048;

    /// Starts a publisher thread of its own for `publisher`. With `auth` (the robot's key),
    /// every message goes out with its authentication tag, computed on that thread.
    pub fn spawn(
        name: &str,
        publisher: zenoh::pubsub::Publisher<'static>,
        auth: Option<&crate::AuthKey>,
    ) -> Result<Self, std::io::Error> {
        Ok(TelemetryThread::spawn(name)?.queue(publisher, auth))
    }

    /// A queue for `publisher` on `shared` (a lab's thread) where given, else on a thread of its
    /// own ([`Self::spawn`]).
    pub fn on(
        shared: Option<&TelemetryThread>,
        name: &str,
        publisher: zenoh::pubsub::Publisher<'static>,
        auth: Option<&crate::AuthKey>,
    ) -> Result<Self, std::io::Error> {
        match shared {
            Some(thread) => Ok(thread.queue(publisher, auth)),
            None => Self::spawn(name, publisher, auth),
        }
    }

    /// Queues one encoded message; never blocks. Whether it was queued (else it was dropped,
    /// and counted).
    pub fn send(&self, bytes: Vec<u8>) -> bool {
        let queued = match &self.tx {
            Some(tx) => tx.try_send(Outgoing { bytes, last: false }).is_ok(),
            None => false,
        };
        if !queued {
            self.dropped.fetch_add(1, Ordering::Relaxed);
        }
        queued
    }

    /// Messages dropped so far.
    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }

    /// Publishes everything still queued and returns the counts (the thread's next flush, one
    /// flush period at most); later [`send`](Self::send)s are dropped (and counted).
    pub fn finish(&mut self) -> TelemetryCounts {
        self.close().0
    }

    /// Publishes everything still queued and then `last` (a stream's end: it waits for room
    /// rather than be dropped) and returns the counts (`last` not among them) and whether
    /// `last` was published.
    pub fn finish_with(&mut self, last: Vec<u8>) -> (TelemetryCounts, bool) {
        if let Some(tx) = &self.tx {
            // Blocks for one flush period at most when the queue is full; fails only if the
            // thread is gone.
            let _ = tx.send(Outgoing { bytes: last, last: true });
        }
        self.close()
    }

    fn close(&mut self) -> (TelemetryCounts, bool) {
        drop(self.tx.take());
        let (mut counts, last) = self.result.take().and_then(|r| r.recv().ok()).unwrap_or_default();
        counts.dropped += self.dropped.load(Ordering::Relaxed);
        (counts, last)
    }
}

impl Drop for TelemetryQueue {
    fn drop(&mut self) {
        if self.result.is_some() {
            self.finish();
        }
    }
}

/// One message for the publisher thread; `last`: a stream's end, not counted as telemetry.
struct Outgoing {
    bytes: Vec<u8>,
    last: bool,
}

/// One stream of a [`TelemetryThread`].
struct Stream {
    publisher: zenoh::pubsub::Publisher<'static>,
    sealer: Option<crate::Sealer>,
    rx: Receiver<Outgoing>,
    counts: TelemetryCounts,
    last_published: bool,
    done: SyncSender<(TelemetryCounts, bool)>,
}

impl Stream {
    /// Publishes what is queued; whether the stream is finished (its queue closed and
    /// emptied: its result is sent).
    fn publish(&mut self) -> bool {
        loop {
            match self.rx.try_recv() {
                Ok(Outgoing { bytes, last }) => {
                    let put = super::put_tagged(&self.publisher, bytes, self.sealer.as_ref());
                    match (last, put) {
                        (true, put) => self.last_published = put.is_ok(),
                        (false, Ok(())) => self.counts.published += 1,
                        // Counted, not logged: the protocol crate does not log; the agents
                        // report the count.
                        (false, Err(_)) => self.counts.failed += 1,
                    }
                }
                Err(TryRecvError::Empty) => return false,
                Err(TryRecvError::Disconnected) => {
                    let _ = self.done.try_send((self.counts, self.last_published));
                    return true;
                }
            }
        }
    }
}

/// Publishes every stream's queue every [`TelemetryQueue::FLUSH_EVERY`] until every handle
/// of the thread is gone and every stream finished.
fn publish_until_closed(new: &Receiver<Stream>) {
    let mut streams: Vec<Stream> = Vec::new();
    let mut open = true;
    loop {
        // Sleep rather than block on the queues: a blocked receiver would be woken (a system
        // call on the loop's thread) by every message.
        std::thread::sleep(TelemetryQueue::FLUSH_EVERY);
        while open {
            match new.try_recv() {
                Ok(stream) => streams.push(stream),
                Err(TryRecvError::Empty) => break,
                Err(TryRecvError::Disconnected) => open = false,
            }
        }
        streams.retain_mut(|s| !s.publish());
        if !open && streams.is_empty() {
            return;
        }
    }
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used, clippy::expect_used)]

    use std::collections::BTreeMap;

    use zenoh::Wait as _;

    use super::*;

    /// A session that reaches nobody: its own subscribers hear its puts.
    fn local_session() -> zenoh::Session {
        let mut config = zenoh::Config::default();
        config.insert_json5("scouting/multicast/enabled", "false").unwrap();
        config.insert_json5("listen/endpoints", "[]").unwrap();
        zenoh::open(config).wait().expect("a local session")
    }

    #[test]
    fn one_thread_publishes_several_streams_each_whole_and_in_order() {
        let session = local_session();
        let heard = session.declare_subscriber("telemetry-test/**").wait().unwrap();
        let publisher = |key: &str| session.declare_publisher(key.to_owned()).wait().unwrap();
        let thread = TelemetryThread::spawn("test").unwrap();
        let mut a = thread.queue(publisher("telemetry-test/a"), None);
        let mut b = thread.queue(publisher("telemetry-test/b"), None);
        let mut c = thread.queue(publisher("telemetry-test/c"), None);
        drop(thread);
        for i in 0..3u8 {
            assert!(a.send(vec![i]) && b.send(vec![10 + i]));
        }
        assert_eq!(a.finish(), TelemetryCounts { published: 3, dropped: 0, failed: 0 });
        assert!(!a.send(vec![9]), "a finished stream takes nothing more");
        assert_eq!(a.dropped(), 1);
        assert!(c.send(vec![20]));
        let (counts, last) = c.finish_with(vec![21]);
        assert_eq!((counts.published, last), (1, true), "the last message is not counted");
        // `b` still goes on after its neighbours finished, on the same thread.
        assert!(b.send(vec![13]));
        assert_eq!(b.finish().published, 4);
        let mut got: BTreeMap<String, Vec<u8>> = BTreeMap::new();
        while let Ok(Some(s)) = heard.try_recv() {
            let bytes = s.payload().to_bytes();
            got.entry(s.key_expr().as_str().to_owned()).or_default().extend_from_slice(&bytes);
        }
        assert_eq!(got["telemetry-test/a"], [0, 1, 2]);
        assert_eq!(got["telemetry-test/b"], [10, 11, 12, 13]);
        assert_eq!(got["telemetry-test/c"], [20, 21]);
    }

    #[test]
    fn a_queue_of_its_own_publishes_and_finishes_as_before() {
        let session = local_session();
        let heard = session.declare_subscriber("telemetry-own/x").wait().unwrap();
        let publisher = session.declare_publisher("telemetry-own/x").wait().unwrap();
        let mut q = TelemetryQueue::spawn("own", publisher, None).unwrap();
        assert!(q.send(vec![1]) && q.send(vec![2]));
        assert_eq!(q.finish().published, 2);
        let mut n = 0;
        while let Ok(Some(_)) = heard.try_recv() {
            n += 1;
        }
        assert_eq!(n, 2);
    }
}
