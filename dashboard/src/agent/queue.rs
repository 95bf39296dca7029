//! The bounded queue between zenoh's receive callbacks and the recorder thread.
//!
//! Callbacks never block zenoh: [`QueueTx::push`] uses `try_send`, and a full queue drops the
//! event and counts it: a sample ([`QueueTx::dropped`]) apart from an agent event, a liveliness
//! change or a run description ([`QueueTx::dropped_events`]). The counts of events queued and
//! dropped tell the agent how far behind the recorder is.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, SyncSender, TrySendError};
use std::time::Instant;

use slidewire_protocol::RunInfo;

/// What zenoh's callbacks hand to the recorder thread. Kept small (the rare run description is
/// boxed): the bounded queue allocates `queue_capacity` slots of this size up front.
pub(super) enum Event {
    /// A payload on a data key (state, command, telemetry), with its arrival time (Unix ns).
    Sample { key: String, bytes: Vec<u8>, arrival_ns: u64 },
    /// An agent's liveliness token appeared (`alive`) or went away.
    Alive { key: String, alive: bool },
    /// A run description answered to the agent's query sent at `asked_at`.
    Info {
        /// The description.
        info: Box<RunInfo>,
        /// When the query was sent: the answer says nothing of runs first seen after it.
        asked_at: Instant,
    },
}

/// Events that went through the queue, and those dropped because it was full: samples, and
/// agent events (liveliness, run descriptions).
#[derive(Default)]
struct Counts {
    queued: AtomicU64,
    dropped: AtomicU64,
    dropped_events: AtomicU64,
}

/// The sending side of the queue; cheap to clone (one per callback and query thread).
#[derive(Clone)]
pub(super) struct QueueTx {
    tx: SyncSender<Event>,
    counts: Arc<Counts>,
}

/// A queue of `capacity` events.
pub(super) fn queue(capacity: usize) -> (QueueTx, Receiver<Event>) {
    let (tx, rx) = std::sync::mpsc::sync_channel(capacity);
    (QueueTx { tx, counts: Arc::default() }, rx)
}

impl QueueTx {
    /// Queues `e` without waiting: a full queue drops it (counted), a closed one ignores it.
    pub(super) fn push(&self, e: Event) {
        match self.tx.try_send(e) {
            Ok(()) => {
                self.counts.queued.fetch_add(1, Ordering::Relaxed);
            }
            Err(TrySendError::Full(Event::Sample { .. })) => {
                self.counts.dropped.fetch_add(1, Ordering::Relaxed);
            }
            Err(TrySendError::Full(_)) => {
                self.counts.dropped_events.fetch_add(1, Ordering::Relaxed);
            }
            Err(TrySendError::Disconnected(_)) => {}
        }
    }

    /// Events queued so far.
    pub(super) fn queued(&self) -> u64 {
        self.counts.queued.load(Ordering::Relaxed)
    }

    /// Samples dropped so far because the queue was full.
    pub(super) fn dropped(&self) -> u64 {
        self.counts.dropped.load(Ordering::Relaxed)
    }

    /// Agent events (liveliness changes, run descriptions) dropped so far because the queue was
    /// full.
    pub(super) fn dropped_events(&self) -> u64 {
        self.counts.dropped_events.load(Ordering::Relaxed)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_queue_slots_stay_small() {
        // 2^17 slots: 8 MiB at 64 B, where an unboxed run description made it 28 MiB.
        assert!(std::mem::size_of::<Event>() <= 64, "{} B", std::mem::size_of::<Event>());
    }

    #[test]
    fn a_full_queue_drops_and_counts() {
        let (tx, rx) = queue(2);
        for alive in [true, false, true] {
            tx.push(Event::Alive { key: "k".into(), alive });
        }
        tx.push(Event::Sample { key: "k".into(), bytes: vec![], arrival_ns: 0 });
        // A dropped liveliness change is not a dropped sample.
        assert_eq!((tx.queued(), tx.dropped(), tx.dropped_events()), (2, 1, 1));
        assert_eq!(rx.try_iter().count(), 2);
        drop(rx);
        tx.push(Event::Alive { key: "k".into(), alive: true });
        assert_eq!(
            (tx.queued(), tx.dropped(), tx.dropped_events()),
            (2, 1, 1),
            "a closed queue counts nothing"
        );
    }
}
