//! The hand-off between zenoh's receive callback and an agent's loop thread.
//!
//! The callback only stamps and queues ([`InboxSender::offer`], never blocking, drops counted);
//! the loop thread takes messages with [`Inbox::recv_until`], which waits in one of three ways
//! ([`WaitPolicy`]). The default, [`WaitPolicy::Adaptive`], spins (yielding the core on every
//! turn, so the receive threads of a 2-core machine are not starved) for a bounded time learned
//! from the recent waits, and parks after that: a reply that comes as fast as it usually does
//! costs no thread wake-up, and a slow peer costs one wake-up, not a busy core.
//!
//! The budget ([`SpinBudget`]) is recomputed every [`SpinBudget::WINDOW`] waits: 1.25 × the
//! 90th percentile of the last window's waits, or of its 75th or 50th percentile when the 90th
//! would exceed [`SpinBudget::CAP`]; zero (park at once) when even the median would. A fast peer
//! is therefore caught while spinning nine times in ten, and a peer slower than `CAP` is waited
//! for without spinning at all.

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, RecvTimeoutError, SyncSender, TryRecvError, TrySendError};
use std::time::{Duration, Instant};

/// How [`Inbox::recv_until`] waits for the next message.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "snake_case")]
pub enum WaitPolicy {
    /// Spin for a learned, bounded time ([`SpinBudget`]), then park. The default.
    #[default]
    Adaptive,
    /// Spin until the message or the deadline: the lowest latency, one core busy all the time.
    Spin,
    /// Park at once (one thread wake-up per message).
    Park,
}

impl WaitPolicy {
    /// The policy's name on the command line and in reports.
    pub fn as_str(&self) -> &'static str {
        match self {
            Self::Adaptive => "adaptive",
            Self::Spin => "spin",
            Self::Park => "park",
        }
    }
}

/// Who runs an agent's loop: a thread of its own that waits on an [`Inbox`] with a
/// [`WaitPolicy`], or zenoh's receive callback itself.
///
/// The plant's default is [`LoopWait::CallbackSpin`], the controller's [`LoopWait::Callback`]
/// (one spinning thread per host of a 2-core pair: two spin in turn with four receive threads).
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
#[serde(rename_all = "kebab-case")]
pub enum LoopWait {
    /// A thread of its own, spinning for a learned, bounded time, then parking.
    Adaptive,
    /// A thread of its own, spinning until each message (one core busy).
    Spin,
    /// A thread of its own, parking at once.
    Park,
    /// Zenoh's receive callback runs the loop (no hand-off, but the answer is published from
    /// zenoh's receive thread).
    Callback,
    /// Zenoh's receive callback runs the loop, as with [`LoopWait::Callback`], and the agent's
    /// own thread spins beside it ([`hold`]; one core busy). A receive thread is then woken on
    /// a core that is running, not on one that sits idle: on a VM an idle vCPU is halted, and
    /// waking it costs tens of µs (docs/performance.md, "Who wakes whom").
    CallbackSpin,
}

impl LoopWait {
    /// The inbox policy, or `None` when zenoh's callback runs the loop ([`LoopWait::Callback`],
    /// [`LoopWait::CallbackSpin`]).
    pub fn policy(&self) -> Option<WaitPolicy> {
        match self {
            Self::Adaptive => Some(WaitPolicy::Adaptive),
            Self::Spin => Some(WaitPolicy::Spin),
            Self::Park => Some(WaitPolicy::Park),
            Self::Callback | Self::CallbackSpin => None,
        }
    }

    /// Whether the agent's own thread spins while zenoh's callback runs the loop.
    pub fn spins_beside(&self) -> bool {
        *self == Self::CallbackSpin
    }

    /// The name on the command line and in reports.
    pub fn as_str(&self) -> &'static str {
        match self {
            Self::Adaptive => WaitPolicy::Adaptive.as_str(),
            Self::Spin => WaitPolicy::Spin.as_str(),
            Self::Park => WaitPolicy::Park.as_str(),
            Self::Callback => "callback",
            Self::CallbackSpin => "callback-spin",
        }
    }
}

/// Spins until `until` or until `stop` is set (the thread of [`LoopWait::CallbackSpin`]): it
/// keeps its core running, so the threads woken beside it are not woken out of an idle core.
/// Every turn yields the core to any runnable thread (a receive thread woken on this core runs
/// at once, and a loaded host loses little to the spin): as fast as a bare spin in alternating
/// runs here (docs/performance.md).
pub fn hold(until: Instant, stop: &std::sync::atomic::AtomicBool) {
    while !stop.load(Ordering::Relaxed) && Instant::now() < until {
        std::thread::yield_now();
    }
}

/// How long to spin before parking, learned from the recent waits.
#[derive(Clone, Debug)]
pub struct SpinBudget {
    window: [u32; Self::WINDOW],
    filled: usize,
    budget: Duration,
}

impl Default for SpinBudget {
    fn default() -> Self {
        Self { window: [0; Self::WINDOW], filled: 0, budget: Self::CAP }
    }
}

impl SpinBudget {
    /// Waits per re-estimate.
    pub const WINDOW: usize = 64;
    /// The longest spin: a peer that usually takes longer is waited for parked. Five times the
    /// slowest lockstep round trip we measured on loopback (about 100 µs).
    pub const CAP: Duration = Duration::from_micros(500);
    /// Margin over the chosen percentile.
    const MARGIN: f64 = 1.25;

    /// The current budget.
    pub fn budget(&self) -> Duration {
        self.budget
    }

    /// Adds one observed wait (from the start of the wait to the message).
    pub fn observe(&mut self, waited: Duration) {
        let ns = u32::try_from(waited.as_nanos()).unwrap_or(u32::MAX);
        self.window[self.filled] = ns;
        self.filled += 1;
        if self.filled == Self::WINDOW {
            self.filled = 0;
            let mut sorted = self.window;
            sorted.sort_unstable();
            let at = |q: f64| {
                let i = ((Self::WINDOW - 1) as f64 * q).round() as usize;
                Duration::from_nanos(u64::from(sorted[i])).mul_f64(Self::MARGIN)
            };
            self.budget = [0.9, 0.75, 0.5]
                .into_iter()
                .map(at)
                .find(|b| *b <= Self::CAP)
                .unwrap_or(Duration::ZERO);
        }
    }
}

/// The callback's end of an [`Inbox`].
#[derive(Debug)]
pub struct InboxSender<T> {
    tx: SyncSender<T>,
    dropped: Arc<AtomicU64>,
}

impl<T> Clone for InboxSender<T> {
    fn clone(&self) -> Self {
        Self { tx: self.tx.clone(), dropped: self.dropped.clone() }
    }
}

impl<T> InboxSender<T> {
    /// Queues `msg` without blocking; a full queue drops it (counted in [`Inbox::dropped`]).
    /// Returns whether it was queued.
    pub fn offer(&self, msg: T) -> bool {
        match self.tx.try_send(msg) {
            Ok(()) => true,
            Err(TrySendError::Full(_) | TrySendError::Disconnected(_)) => {
                self.dropped.fetch_add(1, Ordering::Relaxed);
                false
            }
        }
    }
}

/// The loop thread's end: a bounded queue and the wait policy.
#[derive(Debug)]
pub struct Inbox<T> {
    rx: Receiver<T>,
    dropped: Arc<AtomicU64>,
    policy: WaitPolicy,
    spin: SpinBudget,
}

impl<T> Inbox<T> {
    /// A queue of `capacity` messages waited on with `policy`.
    pub fn bounded(capacity: usize, policy: WaitPolicy) -> (InboxSender<T>, Self) {
        let (tx, rx) = std::sync::mpsc::sync_channel(capacity);
        let dropped = Arc::new(AtomicU64::new(0));
        (
            InboxSender { tx, dropped: dropped.clone() },
            Self { rx, dropped, policy, spin: SpinBudget::default() },
        )
    }

    /// The shared count behind [`dropped`](Self::dropped), for whoever reports it live.
    pub fn drop_counter(&self) -> Arc<AtomicU64> {
        self.dropped.clone()
    }

    /// Messages dropped because the queue was full.
    pub fn dropped(&self) -> u64 {
        self.dropped.load(Ordering::Relaxed)
    }

    /// The current spin budget (adaptive policy).
    pub fn spin_budget(&self) -> Duration {
        self.spin.budget()
    }

    /// A message already queued, without waiting.
    pub fn try_recv(&self) -> Option<T> {
        self.rx.try_recv().ok()
    }

    /// The next message, waiting until `deadline` at most: [`Recv::Timeout`] at the deadline,
    /// [`Recv::Disconnected`] at once when every sender is gone (the subscription closed: no
    /// message will ever come, and a loop that took it for a timeout would spin).
    pub fn recv_until(&mut self, deadline: Instant) -> Recv<T> {
        let start = Instant::now();
        let spin_until = match self.policy {
            WaitPolicy::Adaptive => start + self.spin.budget(),
            WaitPolicy::Spin => deadline,
            WaitPolicy::Park => start,
        };
        let got = loop {
            match self.rx.try_recv() {
                Ok(msg) => break msg,
                Err(TryRecvError::Disconnected) => return Recv::Disconnected,
                Err(TryRecvError::Empty) => {}
            }
            let now = Instant::now();
            if now >= deadline {
                return Recv::Timeout;
            }
            if now < spin_until {
                // Give the core to a runnable thread (zenoh's receive thread, say), if any.
                std::thread::yield_now();
                continue;
            }
            match self.rx.recv_timeout(deadline - now) {
                Ok(msg) => break msg,
                Err(RecvTimeoutError::Timeout) => return Recv::Timeout,
                Err(RecvTimeoutError::Disconnected) => return Recv::Disconnected,
            }
        };
        if self.policy == WaitPolicy::Adaptive {
            self.spin.observe(start.elapsed());
        }
        Recv::Message(got)
    }
}

/// What [`Inbox::recv_until`] got.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Recv<T> {
    /// The next message.
    Message(T),
    /// Nothing came before the deadline.
    Timeout,
    /// Every sender is gone: nothing will ever come.
    Disconnected,
}

#[cfg(test)]
mod tests {
    use super::*;

    fn feed(b: &mut SpinBudget, us: impl Fn(usize) -> u64) {
        for i in 0..SpinBudget::WINDOW {
            b.observe(Duration::from_micros(us(i)));
        }
    }

    #[test]
    fn the_budget_follows_a_fast_peer() {
        let mut b = SpinBudget::default();
        assert_eq!(b.budget(), SpinBudget::CAP, "spin fully until something is learned");
        // 40 µs replies, one in sixteen at 80 µs (above the 90th percentile).
        feed(&mut b, |i| if i % 16 == 0 { 80 } else { 40 });
        assert_eq!(b.budget(), Duration::from_micros(50));
    }

    #[test]
    fn a_slow_peer_is_waited_for_parked_and_a_fast_one_wins_the_spin_back() {
        let mut b = SpinBudget::default();
        feed(&mut b, |_| 1_000);
        assert_eq!(b.budget(), Duration::ZERO);
        feed(&mut b, |_| 60);
        assert_eq!(b.budget(), Duration::from_micros(75));
    }

    #[test]
    fn a_heavy_tail_falls_back_to_a_lower_percentile() {
        let mut b = SpinBudget::default();
        // A fifth of the waits are slow (2 ms): the 90th percentile is over the cap, the 75th
        // is not.
        feed(&mut b, |i| if i % 5 == 0 { 2_000 } else { 100 });
        assert_eq!(b.budget(), Duration::from_micros(125));
    }

    #[test]
    fn messages_arrive_in_order_drops_are_counted_and_the_deadline_holds() {
        for policy in [WaitPolicy::Adaptive, WaitPolicy::Spin, WaitPolicy::Park] {
            let (tx, mut inbox) = Inbox::bounded(2, policy);
            assert!(tx.offer(1));
            assert!(tx.offer(2));
            assert!(!tx.offer(3), "a full queue drops");
            assert_eq!(inbox.dropped(), 1);
            let far = Instant::now() + Duration::from_secs(5);
            assert_eq!(inbox.recv_until(far), Recv::Message(1));
            assert_eq!(inbox.recv_until(far), Recv::Message(2));
            let deadline = Instant::now() + Duration::from_millis(5);
            assert_eq!(inbox.recv_until(deadline), Recv::Timeout);
            assert!(Instant::now() >= deadline, "{policy:?} returned before its deadline");
        }
    }

    #[test]
    fn a_parked_receiver_is_woken_by_a_message_from_another_thread() {
        let (tx, mut inbox) = Inbox::bounded(4, WaitPolicy::Park);
        let sender = std::thread::spawn(move || {
            assert!(tx.offer(7u32));
        });
        assert_eq!(inbox.recv_until(Instant::now() + Duration::from_secs(30)), Recv::Message(7));
        sender.join().unwrap();
        // Every sender gone: no wait at all, and not a timeout.
        let asked = Instant::now();
        assert_eq!(inbox.recv_until(asked + Duration::from_secs(30)), Recv::Disconnected);
        assert!(asked.elapsed() < Duration::from_secs(5));
    }

    #[test]
    fn a_hold_ends_at_its_deadline_or_at_once_when_stopped() {
        let stop = std::sync::atomic::AtomicBool::new(false);
        let start = Instant::now();
        hold(start + Duration::from_millis(2), &stop);
        assert!(start.elapsed() >= Duration::from_millis(2), "held {:?}", start.elapsed());
        stop.store(true, Ordering::Relaxed);
        let again = Instant::now();
        hold(again + Duration::from_secs(60), &stop);
        assert!(again.elapsed() < Duration::from_secs(30), "a stopped hold spun on");
    }

    #[test]
    fn every_loop_wait_has_its_command_line_name() {
        let names = [
            LoopWait::Adaptive,
            LoopWait::Spin,
            LoopWait::Park,
            LoopWait::Callback,
            LoopWait::CallbackSpin,
        ]
        .map(|w| (w.as_str(), w.policy().is_none(), w.spins_beside()));
        assert_eq!(
            names,
            [
                ("adaptive", false, false),
                ("spin", false, false),
                ("park", false, false),
                ("callback", true, false),
                ("callback-spin", true, true),
            ]
        );
    }
}
