//! Counting a numbered stream: what arrived, what came late or twice, and what never came.
//!
//! Every sampled message carries its sample index `k`. A [`Sequence`] follows the indices a
//! receiver gets and sorts every expected index into exactly one of
//!
//! - **received** in order (above every index before it),
//! - received **late** (after a higher index: reordered), or
//! - **lost** (never received),
//!
//! and counts apart the **duplicates** (second copies of an index already received) and the
//! **expired** arrivals (an index that came after it had been counted lost; a subset of lost).
//!
//! Loss is decided, never guessed and taken back: an index counts as lost once the stream has
//! moved [`WINDOW`] indices past it without it (or when the stream is
//! [closed](Sequence::close)), so `lost` is a running total that only grows, and an index that
//! arrives late but within the window is late, not also lost. The cost is that a loss shows
//! [`WINDOW`] samples after it happened (about a second at 1 kHz).
//!
//! The indices expected start at a known first index ([`Sequence::starting_at`]: the plant's
//! states and telemetry start at `k = 0`, so a receiver that joins late counts the head it
//! missed) or at the first one received ([`Sequence::from_first`]: a stream whose first index
//! the receiver cannot know). The sender may [excuse](Sequence::excuse) an index it never sent
//! (its own injected loss), which then counts as nothing.

use std::collections::BTreeSet;

/// How far the stream moves past an index before a missing index counts as lost.
pub const WINDOW: u64 = 1024;

/// The highest index a stream counts: 2^62, beyond any run (146 000 years at 1 MHz) and far
/// enough below `u64::MAX` that the window's arithmetic cannot overflow. [`Sequence::see`]
/// refuses a higher index ([`Arrival::Beyond`], counted nowhere: the caller counts it where its
/// user sees it), and [`expect_through`](Sequence::expect_through) and
/// [`excuse`](Sequence::excuse) ignore one. (Before, one forged `k = u64::MAX` wrapped the
/// window round and its receiver counted for ever.)
pub const MAX_INDEX: u64 = 1 << 62;
const WORDS: usize = (WINDOW / 64) as usize;

/// What a stream's receiver counted (see the [module docs](self) for the definitions).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct SequenceCounts {
    /// Distinct indices received (in order or late).
    pub received: u64,
    /// Indices received after a higher one had been received (a subset of `received`).
    pub late: u64,
    /// Copies of an index already received.
    pub duplicates: u64,
    /// Expected indices never received (decided: [`WINDOW`] behind, or at the close).
    pub lost: u64,
    /// Arrivals of an index already counted lost (more than [`WINDOW`] late).
    pub expired: u64,
}

/// How one arrival was counted.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Arrival {
    /// Above every index before it.
    InOrder,
    /// Below the highest index so far, not received before.
    Late,
    /// An index already received.
    Duplicate,
    /// An index already counted lost.
    Expired,
    /// An index above [`MAX_INDEX`]: no stream gets there (a forgery); not counted.
    Beyond,
}

/// A receiver's view of one numbered stream (module docs).
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Sequence {
    /// The lowest index expected; `None` until the first arrival of a stream
    /// [from its first index](Self::from_first).
    floor: Option<u64>,
    /// One above the highest index the window has reached.
    next: u64,
    /// Bit `i % WINDOW`: index `i` of the window `[next − WINDOW, next)` is decided (received,
    /// excused, counted lost, or below the floor).
    decided: [u64; WORDS],
    /// Indices excused before the window reached them.
    excused: BTreeSet<u64>,
    /// The highest index received.
    newest_received: Option<u64>,
    counts: SequenceCounts,
}

impl Sequence {
    /// A stream whose indices start at `first` (every index from `first` on is expected).
    pub fn starting_at(first: u64) -> Self {
        Self {
            floor: Some(first),
            next: first,
            decided: [u64::MAX; WORDS],
            excused: BTreeSet::new(),
            newest_received: None,
            counts: SequenceCounts::default(),
        }
    }

    /// A stream expected from the first index received on.
    pub fn from_first() -> Self {
        Self { floor: None, ..Self::starting_at(0) }
    }

    /// The counts so far.
    pub fn counts(&self) -> SequenceCounts {
        self.counts
    }

    /// The highest index the stream reached (received or [expected](Self::expect_through)).
    pub fn newest(&self) -> Option<u64> {
        let floor = self.floor?;
        (self.next > floor).then(|| self.next - 1)
    }

    fn bit(i: u64) -> (usize, u64) {
        let slot = i % WINDOW;
        ((slot / 64) as usize, 1u64 << (slot % 64))
    }

    fn is_decided(&self, i: u64) -> bool {
        let (w, b) = Self::bit(i);
        self.decided[w] & b != 0
    }

    fn set_decided(&mut self, i: u64, on: bool) {
        let (w, b) = Self::bit(i);
        if on {
            self.decided[w] |= b;
        } else {
            self.decided[w] &= !b;
        }
    }

    /// Counts every undecided index of the window as lost.
    fn settle_window(&mut self) {
        let Some(floor) = self.floor else { return };
        for i in self.next.saturating_sub(WINDOW).max(floor)..self.next {
            if !self.is_decided(i) {
                self.counts.lost += 1;
                self.set_decided(i, true);
            }
        }
    }

    /// Moves the window up so that `k` is its highest index; indices that leave it undecided
    /// are lost.
    fn advance(&mut self, k: u64) {
        let Some(floor) = self.floor else { return };
        if k < self.next {
            return;
        }
        if k - self.next >= WINDOW {
            // Indices [next, k + 1 − WINDOW) pass through the window at once.
            self.settle_window();
            let (from, to) = (self.next, k + 1 - WINDOW);
            let excused = self.excused.range(from..to).count() as u64;
            self.excused = self.excused.split_off(&to);
            self.counts.lost += (to - from) - excused;
            self.next = to;
            self.decided = [u64::MAX; WORDS];
        }
        while self.next <= k {
            let i = self.next;
            // The slot of `i` held `i − WINDOW`, which leaves the window now.
            if i >= floor + WINDOW && !self.is_decided(i) {
                self.counts.lost += 1;
            }
            let excused = self.excused.remove(&i);
            self.set_decided(i, excused);
            self.next += 1;
        }
    }

    /// The sender says indices up to `k` were sent: the window moves up to `k` (a receiver
    /// that knows what was sent, like the plant for the states it published, decides loss
    /// relative to that instead of to what came back).
    pub fn expect_through(&mut self, k: u64) {
        if self.floor.is_some() && k <= MAX_INDEX {
            self.advance(k);
        }
    }

    /// Index `k` was never sent (the sender's own injected loss): it is neither received nor
    /// lost. Indices already decided are left as counted.
    pub fn excuse(&mut self, k: u64) {
        match self.floor {
            _ if k > MAX_INDEX => {}
            Some(floor) if k < floor => {}
            Some(_) if k >= self.next => {
                self.excused.insert(k);
            }
            Some(_) if k + WINDOW >= self.next => self.set_decided(k, true),
            Some(_) => {}
            None => {
                self.excused.insert(k);
            }
        }
    }

    /// Counts an arrival of index `k`.
    pub fn see(&mut self, k: u64) -> Arrival {
        if k > MAX_INDEX {
            return Arrival::Beyond;
        }
        if self.floor.is_none() {
            self.floor = Some(k);
            self.next = k;
        }
        let floor = self.floor.unwrap_or(k);
        let late = self.newest_received.is_some_and(|n| k < n);
        if k < floor {
            // Before the first index of a stream counted from its first arrival: a reordered
            // sample of the head, received but never expected.
            self.counts.received += 1;
            self.counts.late += 1;
            return Arrival::Late;
        }
        if k >= self.next {
            self.advance(k);
        } else if k + WINDOW < self.next {
            self.counts.expired += 1;
            return Arrival::Expired;
        } else if self.is_decided(k) {
            self.counts.duplicates += 1;
            return Arrival::Duplicate;
        }
        self.set_decided(k, true);
        self.counts.received += 1;
        self.newest_received = Some(self.newest_received.map_or(k, |n| n.max(k)));
        if late {
            self.counts.late += 1;
            Arrival::Late
        } else {
            Arrival::InOrder
        }
    }

    /// Ends the stream: every expected index not received is lost, up to `last` when the
    /// receiver knows the stream's last index (the run's sample count), else up to the highest
    /// one it reached. Returns the final counts; the sequence can go on being fed (a late
    /// arrival after the close is expired).
    pub fn close(&mut self, last: Option<u64>) -> SequenceCounts {
        if let Some(last) = last.map(|l| l.min(MAX_INDEX)) {
            if self.floor.is_none() {
                return self.counts;
            }
            self.advance(last);
        }
        self.settle_window();
        self.excused.clear();
        self.counts
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn feed(seq: &mut Sequence, ks: impl IntoIterator<Item = u64>) -> Vec<Arrival> {
        ks.into_iter().map(|k| seq.see(k)).collect()
    }

    #[test]
    fn an_index_no_stream_reaches_is_refused_and_counts_nothing() {
        for mut s in [Sequence::starting_at(0), Sequence::from_first()] {
            feed(&mut s, 0..10);
            let before = s.counts();
            for k in [u64::MAX, u64::MAX - 1, u64::MAX - WINDOW, MAX_INDEX + 1] {
                assert_eq!(s.see(k), Arrival::Beyond, "{k}");
                s.expect_through(k);
                s.excuse(k);
            }
            assert_eq!((s.counts(), s.newest()), (before, Some(9)));
            // The stream goes on as if nothing had come.
            assert!(feed(&mut s, 10..20).iter().all(|a| *a == Arrival::InOrder));
            assert_eq!(s.close(Some(u64::MAX)).lost, MAX_INDEX - 19);
        }
        // The highest index counted still counts, without overflow.
        let mut s = Sequence::from_first();
        assert_eq!(s.see(MAX_INDEX), Arrival::InOrder);
        assert_eq!(s.see(MAX_INDEX - 1), Arrival::Late);
        assert_eq!(s.close(Some(MAX_INDEX)).received, 2);
        let mut s = Sequence::starting_at(0);
        s.see(0);
        assert_eq!(s.see(MAX_INDEX), Arrival::InOrder);
        assert_eq!(s.counts().lost, MAX_INDEX - 1 - (WINDOW - 1));
    }

    #[test]
    fn an_in_order_stream_loses_nothing() {
        let mut s = Sequence::starting_at(0);
        assert!(feed(&mut s, 0..5000).iter().all(|a| *a == Arrival::InOrder));
        let c = s.close(Some(4999));
        assert_eq!(c, SequenceCounts { received: 5000, ..SequenceCounts::default() });
    }

    #[test]
    fn a_reordered_sample_is_late_not_lost() {
        let mut s = Sequence::starting_at(0);
        use Arrival::*;
        assert_eq!(feed(&mut s, [0, 1, 3, 2, 4]), [InOrder, InOrder, InOrder, Late, InOrder]);
        // Moving far past it does not make it lost afterwards.
        feed(&mut s, 5..3000);
        let c = s.close(Some(2999));
        assert_eq!((c.received, c.late, c.lost, c.duplicates), (3000, 1, 0, 0));
    }

    #[test]
    fn loss_is_decided_a_window_later_and_only_grows() {
        let mut s = Sequence::starting_at(0);
        feed(&mut s, (0..2000).filter(|k| *k != 10));
        // 10 left the window at k = 10 + WINDOW.
        assert_eq!(s.counts().lost, 1);
        let mut s = Sequence::starting_at(0);
        let mut last = 0;
        for k in (0..5000).filter(|k| k % 7 != 0) {
            s.see(k);
            assert!(s.counts().lost >= last, "lost went down at k = {k}");
            last = s.counts().lost;
            // An index is lost once the stream is a window past it.
            let expected = if k >= WINDOW { (k - WINDOW) / 7 + 1 } else { 0 };
            assert_eq!(last, expected, "k = {k}");
        }
        let c = s.close(Some(4999));
        assert_eq!(c.lost, 5000u64.div_ceil(7));
        assert_eq!(c.received + c.lost, 5000);
    }

    #[test]
    fn a_duplicate_is_neither_a_sample_nor_disorder() {
        let mut s = Sequence::starting_at(0);
        use Arrival::*;
        assert_eq!(
            feed(&mut s, [0, 1, 1, 2, 0]),
            [InOrder, InOrder, Duplicate, InOrder, Duplicate]
        );
        let c = s.close(Some(2));
        assert_eq!((c.received, c.late, c.duplicates, c.lost), (3, 0, 2, 0));
    }

    #[test]
    fn the_head_and_the_tail_of_a_known_stream_count_as_lost() {
        // Joined at k = 300 of a stream starting at 0, left at 700 of a run of 1000 samples.
        let mut s = Sequence::starting_at(0);
        feed(&mut s, 300..700);
        let c = s.close(Some(999));
        assert_eq!((c.received, c.lost), (400, 600));
        // The same stream counted from its first arrival knows no head.
        let mut s = Sequence::from_first();
        feed(&mut s, 300..700);
        assert_eq!(s.close(None).lost, 0);
    }

    #[test]
    fn a_jump_beyond_the_window_counts_every_index_it_skipped() {
        let mut s = Sequence::starting_at(0);
        feed(&mut s, [0, 1, 2]);
        s.see(10_000);
        assert_eq!(s.counts().lost, 10_000 - 3 - WINDOW + 1);
        let c = s.close(Some(10_000));
        assert_eq!((c.received, c.lost), (4, 10_001 - 4));
        // An index far behind was counted lost: it arrives expired.
        assert_eq!(s.see(5), Arrival::Expired);
        assert_eq!(s.counts().expired, 1);
        assert_eq!(s.counts().lost, 10_001 - 4);
    }

    #[test]
    fn excused_indices_are_neither_received_nor_lost() {
        let mut s = Sequence::starting_at(0);
        for k in 0..3000 {
            s.expect_through(k);
            if k % 10 == 0 {
                s.excuse(k);
            } else if k % 10 != 5 {
                s.see(k);
            }
        }
        let c = s.close(Some(2999));
        assert_eq!((c.received, c.lost), (2400, 300));
        // Excused ahead of the window, and across a jump.
        let mut s = Sequence::starting_at(0);
        s.excuse(3);
        s.excuse(2000);
        s.see(0);
        s.see(5000);
        let c = s.close(Some(5000));
        assert_eq!((c.received, c.lost), (2, 5001 - 2 - 2));
    }

    #[test]
    fn expected_indices_without_arrivals_are_lost_when_they_leave_the_window() {
        let mut s = Sequence::starting_at(0);
        s.see(0);
        for k in 1..3000 {
            s.expect_through(k);
        }
        assert_eq!(s.counts().lost, 2999 - WINDOW);
        // An answer within the window is received, not lost (in order: nothing higher came).
        assert_eq!(s.see(2500), Arrival::InOrder);
        assert_eq!(s.see(2400), Arrival::Late);
        assert_eq!(s.see(100), Arrival::Expired);
        assert_eq!(s.close(None).lost, 2999 - 2);
    }

    #[test]
    fn a_stream_counted_from_its_first_arrival_takes_a_reordered_head_as_late() {
        let mut s = Sequence::from_first();
        use Arrival::*;
        assert_eq!(feed(&mut s, [4000, 3999, 4001, 4003]), [InOrder, Late, InOrder, InOrder]);
        let c = s.close(None);
        assert_eq!((c.received, c.late, c.lost), (4, 1, 1));
    }
}
