//! Telemetry off the loop's critical path: a publisher thread of its own.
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
use std::sync::mpsc::{Receiver, SyncSender, TryRecvError};
use std::thread::JoinHandle;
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

/// A telemetry publisher running on its own thread.
#[derive(Debug)]
pub struct TelemetryQueue {
    tx: Option<SyncSender<Outgoing>>,
    dropped: Arc<AtomicU64>,
    thread: Option<JoinHandle<(TelemetryCounts, bool)>>,
}

impl TelemetryQueue {
    /// How often the publisher thread publishes what was queued.
    pub const FLUSH_EVERY: Duration = Duration::from_millis(5);
    /// Messages queued at most: 2 s of a 1 kHz stream, or 0.15 s of the fastest lockstep loop
    /// we measured (14 000 steps/s), far beyond one flush period.
    pub const CAPACITY: usize = 2048;

    /// Starts the publisher thread for `publisher`. With `auth` (the robot's key), every
    /// message goes out with its authentication tag, computed on that thread.
    pub fn spawn(
        name: &str,
        publisher: zenoh::pubsub::Publisher<'static>,
        auth: Option<&crate::AuthKey>,
    ) -> Result<Self, std::io::Error> {
        let (tx, rx) = std::sync::mpsc::sync_channel(Self::CAPACITY);
        let sealer = auth.map(|k| crate::Sealer::new(k.clone(), publisher.key_expr().as_str()));
        let thread = std::thread::Builder::new()
            .name(format!("{name}-telemetry"))
            .spawn(move || publish_until_closed(&publisher, sealer.as_ref(), &rx))?;
        Ok(Self { tx: Some(tx), dropped: Arc::new(AtomicU64::new(0)), thread: Some(thread) })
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

    /// Publishes everything still queued, stops the thread and returns the counts; later
    /// [`send`](Self::send)s are dropped (and counted).
    pub fn finish(&mut self) -> TelemetryCounts {
        self.close().0
    }

    /// Publishes everything still queued and then `last` (a stream's end: it waits for room
    /// rather than be dropped), stops the thread and returns the counts (`last` not among
    /// them) and whether `last` was published.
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
        let (mut counts, last) = self.thread.take().and_then(|t| t.join().ok()).unwrap_or_default();
        counts.dropped += self.dropped.load(Ordering::Relaxed);
        (counts, last)
    }
}

impl Drop for TelemetryQueue {
    fn drop(&mut self) {
        if self.thread.is_some() {
            self.finish();
        }
    }
}

/// One message for the publisher thread; `last`: a stream's end, not counted as telemetry.
struct Outgoing {
    bytes: Vec<u8>,
    last: bool,
}

/// Publishes what is queued every [`TelemetryQueue::FLUSH_EVERY`] until the queue closes: the
/// counts, and whether a last message was published.
fn publish_until_closed(
    publisher: &zenoh::pubsub::Publisher<'static>,
    sealer: Option<&crate::Sealer>,
    rx: &Receiver<Outgoing>,
) -> (TelemetryCounts, bool) {
    let mut counts = TelemetryCounts::default();
    let mut last_published = false;
    loop {
        // Sleep rather than block on the queue: a blocked receiver would be woken (a system
        // call on the loop's thread) by every message.
        std::thread::sleep(TelemetryQueue::FLUSH_EVERY);
        loop {
            match rx.try_recv() {
                Ok(Outgoing { bytes, last }) => {
                    let put = super::put_tagged(publisher, bytes, sealer);
                    match (last, put) {
                        (true, put) => last_published = put.is_ok(),
                        (false, Ok(())) => counts.published += 1,
                        // Counted, not logged: the protocol crate does not log; the agents
                        // report the count.
                        (false, Err(_)) => counts.failed += 1,
                    }
                }
                Err(TryRecvError::Empty) => break,
                Err(TryRecvError::Disconnected) => return (counts, last_published),
            }
        }
    }
}
