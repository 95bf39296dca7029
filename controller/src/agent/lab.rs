//! A lab's answering thread: one thread answers the real-time states of every robot of a
//! controller process (`slidewire controller --robots`) and sends each burst's commands
//! together.
//!
//! A lab's plant process sends the states of a tick in one burst, in one zenoh batch per link
//! (the plant's `send_burst`). Answered one by one in zenoh's callback, each command went
//! out express in a batch of its own: eight writes a tick to the plant, eight more to the
//! dashboard, each waking its reader. Here zenoh's callback only queues the state; this
//! thread takes every state already queued, answers each (its law, its command built and held
//! in its [`Responder`]), then publishes the held commands in order: each but the last
//! batched, the last express. An express message takes the batch it joins out at once, so
//! the burst's commands leave in one batch per link and none waits for zenoh's batching
//! timer. A command is stamped (`send_time_ns`) when it is published.
//!
//! Lockstep runs, real-time runs with latency injection and robots told to `--wait` on a
//! queue of their own answer as one robot does.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use slidewire_protocol::session::{Inbox, InboxSender, Recv, WaitPolicy};

use super::respond::Responder;

/// One robot's receive path, shared with its run's thread.
pub(super) type Core = Arc<Mutex<Responder>>;

/// A state for the lab thread: whose it is, zenoh's sample and its arrival (Unix ns).
pub(super) struct LabArrival {
    core: Core,
    sample: zenoh::sample::Sample,
    recv_ns: u64,
}

/// Capacity of the lab's queue, per robot (as one robot's `STATE_QUEUE`).
const PER_ROBOT: usize = 1024;

/// How often the lab thread looks at its stop flag while no state comes.
const POLL: Duration = Duration::from_millis(20);

/// The callbacks' end of the lab thread's queue.
#[derive(Clone)]
pub(super) struct LabQueue {
    tx: InboxSender<LabArrival>,
}

impl LabQueue {
    /// Queues a state of `core`'s robot; a full queue drops it, counted in `drops` (that
    /// robot's `state_queue_drops`).
    pub(super) fn offer(
        &self,
        core: &Core,
        sample: zenoh::sample::Sample,
        recv_ns: u64,
        drops: &AtomicU64,
    ) {
        if !self.tx.offer(LabArrival { core: core.clone(), sample, recv_ns }) {
            drops.fetch_add(1, Ordering::Relaxed);
        }
    }
}

/// The lab thread's queue for `robots` robots, and its end for [`run_lab`].
pub(super) fn lab_queue(robots: usize) -> (LabQueue, Inbox<LabArrival>) {
    let (tx, inbox) = Inbox::bounded(PER_ROBOT * robots.max(1), WaitPolicy::Park);
    (LabQueue { tx }, inbox)
}

/// Answers the queued states in bursts until `stop` is set or every sender is gone.
pub(super) fn run_lab(mut inbox: Inbox<LabArrival>, stop: &AtomicBool) {
    let mut burst: Vec<Core> = Vec::new();
    while !stop.load(Ordering::Relaxed) {
        match inbox.recv_until(Instant::now() + POLL) {
            Recv::Message(first) => {
                answer(first, &mut burst);
                while let Some(next) = inbox.try_recv() {
                    answer(next, &mut burst);
                }
                flush(&mut burst);
            }
            Recv::Timeout => {}
            Recv::Disconnected => break,
        }
    }
}

/// Answers one state, holding its command; its robot joins the burst if it now holds one.
/// A law that panics poisons its own robot's lock (that robot is answered no more, as in
/// zenoh's callback), not the thread that answers the others.
fn answer(arrival: LabArrival, burst: &mut Vec<Core>) {
    let holds = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        let Ok(mut core) = arrival.core.lock() else { return false };
        core.holding = true;
        core.on_sample(&arrival.sample, arrival.recv_ns);
        core.holding = false;
        core.has_held()
    }))
    .unwrap_or(false);
    if holds && !burst.iter().any(|c| Arc::ptr_eq(c, &arrival.core)) {
        burst.push(arrival.core);
    }
}

/// Publishes the burst's held commands in order, the last express. Every robot of the burst
/// is locked while it does (only this thread locks more than one, always in burst order), so
/// none turns standby between the choice of the last and its publication: a batched command
/// with no express one after it would wait for zenoh's timer.
fn flush(burst: &mut Vec<Core>) {
    let mut held: Vec<_> = burst.iter().filter_map(|c| c.lock().ok()).collect();
    let last = held.iter().rposition(|c| c.publishes_held());
    for (i, core) in held.iter_mut().enumerate() {
        core.flush(last.is_some_and(|l| i < l));
    }
    drop(held);
    burst.clear();
}

#[cfg(test)]
mod tests {
    #![allow(clippy::unwrap_used)]

    use super::super::respond::Role;
    use super::super::respond::tests::{Sent, responder_into, state};
    use super::*;

    const ME: u64 = 0xaaaa;

    /// Three robots' answers held in one burst, sharing one record of what was sent.
    fn burst_of_three(sent: &Sent) -> Vec<Core> {
        (0..3)
            .map(|_| {
                let mut r = responder_into(ME, false, sent.clone());
                r.holding = true;
                r.on_state(&state(0, 0), 10);
                r.holding = false;
                Arc::new(Mutex::new(r))
            })
            .collect()
    }

    #[test]
    fn a_burst_goes_out_batched_but_for_its_last_command_which_is_express() {
        let sent = Sent::default();
        let mut burst = burst_of_three(&sent);
        assert!(sent.commands().is_empty());
        flush(&mut burst);
        assert_eq!(sent.followed(), [true, true, false]);
        assert!(burst.is_empty());
    }

    #[test]
    fn the_express_command_is_the_last_that_goes_out() {
        // The burst's last robot turned standby after its answer was held: it sends nothing,
        // so the one before it is express (a batched command with none after it would wait for
        // zenoh's timer).
        let sent = Sent::default();
        let mut burst = burst_of_three(&sent);
        burst[2].lock().unwrap().role = Role::Standby;
        flush(&mut burst);
        assert_eq!(sent.followed(), [true, false]);
    }
}
