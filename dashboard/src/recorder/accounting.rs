//! How samples, losses and disorder are counted, per robot and stream.
//!
//! Every sampled message carries its sample index `k`, and each stream is a numbered
//! [`Sequence`]: a sample is received (in order, or late: after a higher one), or missing from
//! the recording (`gaps`: decided a [`WINDOW`](slidewire_protocol::sequence::WINDOW) of samples
//! later, or at the end), and copies of a sample already recorded are `duplicates` (a lockstep
//! plant republishing a state for a controller taking over), never disorder.
//!
//! The plant's streams (`state`, `telemetry/plant`) start at `k = 0`, so a dashboard that joined
//! late counts the head it missed. Where their tail ends: where the plant's [`RunEnd`] says its
//! run ended (a run stopped early has no missing tail); without it, at the run's length when
//! the plant's run description gave it (unless a new run of the robot cut this one short), else
//! at the highest sample recorded. The controller's streams (`cmd`, `telemetry/controller`) start at the first sample
//! received (a controller may join at any `k`). The text of [`accounting_text`] is what the
//! dashboard prints at the end and logs on `dashboard/accounting`.

use std::collections::BTreeMap;
use std::fmt::Write as _;

use slidewire_protocol::RunEnd;
use slidewire_protocol::sequence::{Sequence, SequenceCounts};

/// Samples, losses and disorder of one stream.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct StreamCount {
    /// Distinct samples recorded.
    pub received: u64,
    /// Samples of the stream missing from the recording (head, middle and tail; PROTOCOL.md).
    pub gaps: u64,
    /// Samples recorded after a higher one (reordered; not gaps).
    pub out_of_order: u64,
    /// Copies of a sample already recorded.
    pub duplicates: u64,
    /// Samples that arrived after they had been counted as gaps (more than a window late).
    pub expired: u64,
    #[serde(skip)]
    seq: Sequence,
    #[serde(skip)]
    last_k: Option<u64>,
}

impl StreamCount {
    /// A stream whose samples start at `k = 0`.
    pub fn from_zero() -> Self {
        Self::starting_at(0)
    }

    /// A stream whose samples start at `first` (a run that goes on from an earlier recording).
    pub fn starting_at(first: u64) -> Self {
        Self::with(Sequence::starting_at(first))
    }

    /// A stream counted from its first sample received.
    pub fn from_first() -> Self {
        Self::with(Sequence::from_first())
    }

    fn with(seq: Sequence) -> Self {
        Self { received: 0, gaps: 0, out_of_order: 0, duplicates: 0, expired: 0, seq, last_k: None }
    }

    /// The highest sample index recorded.
    pub fn last_k(&self) -> Option<u64> {
        self.last_k
    }

    fn update(&mut self, c: SequenceCounts) {
        (self.received, self.gaps, self.out_of_order, self.duplicates, self.expired) =
            (c.received, c.lost, c.late, c.duplicates, c.expired);
    }

    /// Counts a message of sample index `k`.
    pub(super) fn see(&mut self, k: u64) {
        self.seq.see(k);
        self.last_k = Some(self.last_k.map_or(k, |l| l.max(k)));
        let c = self.seq.counts();
        self.update(c);
    }

    /// The recording ends: every sample not recorded up to `last` (the run's last sample, when
    /// known; else the highest recorded) is a gap.
    pub(super) fn close(&mut self, last: Option<u64>) {
        let c = self.seq.close(last);
        self.update(c);
    }
}

impl Default for StreamCount {
    fn default() -> Self {
        Self::from_first()
    }
}

/// Per-robot accounting of the four sampled streams.
#[derive(Clone, Debug, PartialEq, Eq, serde::Serialize)]
pub struct RobotAccounting {
    /// `…/state`.
    pub state: StreamCount,
    /// `…/cmd`.
    pub command: StreamCount,
    /// `…/telemetry/controller`.
    pub controller_telemetry: StreamCount,
    /// `…/telemetry/plant`.
    pub plant_telemetry: StreamCount,
    /// Controller telemetry whose law signals were refused (bad names, too many, non-finite):
    /// the message was recorded without them.
    pub refused_signals: u64,
    /// The run's samples, from the plant's run description (`None`: not described).
    pub run_samples: Option<u64>,
    /// Where the plant said its run ended (`None`: not said, or not yet).
    pub run_end: Option<RunEndCounts>,
    /// The plant's liveliness token went away before it said where its run ended (killed, or
    /// cut off): the tail counted missing may be samples it never ran.
    pub plant_left_without_end: bool,
}

/// What a plant's [`RunEnd`] said of its streams.
#[derive(Clone, Copy, Debug, PartialEq, Eq, serde::Serialize)]
pub struct RunEndCounts {
    /// States published (`k = 0 … states − 1`).
    pub states: u64,
    /// Periods run: plant telemetry `k = 0 … samples − 1`.
    pub samples: u64,
    /// Why the run ended.
    pub reason: slidewire_protocol::EndReason,
}

impl Default for RobotAccounting {
    fn default() -> Self {
        Self {
            state: StreamCount::from_zero(),
            command: StreamCount::from_first(),
            controller_telemetry: StreamCount::from_first(),
            plant_telemetry: StreamCount::from_zero(),
            refused_signals: 0,
            run_samples: None,
            run_end: None,
            plant_left_without_end: false,
        }
    }
}

/// Whether a message of sample index `k` can be a run's of `run_samples` samples (`None`: not
/// described): below the run's length where the plant described it, and below
/// [`MAX_INDEX`](slidewire_protocol::sequence::MAX_INDEX) always. A message that cannot is
/// refused before anything of it is recorded or counted (a forged `k` far ahead would otherwise
/// count every sample up to it as a gap).
pub fn check_k(run_samples: Option<u64>, k: u64) -> Result<(), String> {
    match run_samples {
        Some(n) if k >= n => Err(format!("k = {k} beyond the run's {n} samples")),
        _ if k > slidewire_protocol::sequence::MAX_INDEX => {
            Err(format!("k = {k} beyond any run (2^62 samples)"))
        }
        _ => Ok(()),
    }
}

impl RobotAccounting {
    /// Gaps over all streams.
    pub fn gaps(&self) -> u64 {
        self.state.gaps
            + self.command.gaps
            + self.controller_telemetry.gaps
            + self.plant_telemetry.gaps
    }

    /// Whether `end` can be the end of this robot's run: plausible for its described length
    /// ([`check_run_end`](slidewire_protocol::plausible::check_run_end)), and claiming no fewer
    /// states or periods than the recording already has.
    pub fn check_end(&self, robot: &str, end: &RunEnd) -> Result<(), String> {
        slidewire_protocol::plausible::check_run_end(end, robot, self.run_samples)
            .map_err(|e| e.to_string())?;
        for (what, told, stream) in
            [("states", end.states, &self.state), ("samples", end.samples, &self.plant_telemetry)]
        {
            if let Some(k) = stream.last_k().filter(|&k| k >= told) {
                return Err(format!("{what} = {told}, but k = {k} is recorded"));
            }
        }
        Ok(())
    }

    /// The plant said where its run ended (checked with [`check_end`](Self::check_end)).
    pub(super) fn ended(&mut self, end: &RunEnd) {
        self.run_end =
            Some(RunEndCounts { states: end.states, samples: end.samples, reason: end.reason });
    }

    /// The recording ends; `run_complete`: the run was not cut short by a new one, so the
    /// plant's streams are expected to their last sample: the last the plant said it sent,
    /// else the described run's.
    pub(super) fn close(&mut self, run_complete: bool) {
        let described = self.run_samples.filter(|_| run_complete).and_then(|n| n.checked_sub(1));
        let (state_last, telemetry_last) = match self.run_end {
            Some(end) => (end.states.checked_sub(1), end.samples.checked_sub(1)),
            None => (described, described),
        };
        self.state.close(state_last);
        self.plant_telemetry.close(telemetry_last);
        self.command.close(None);
        self.controller_telemetry.close(None);
    }
}

/// The accounting as printed at the end of a run: one line per robot and stream, then `extra`.
pub fn accounting_text(accounting: &BTreeMap<String, RobotAccounting>, extra: &str) -> String {
    let mut out = String::new();
    for (robot, a) in accounting {
        for (name, s) in [
            ("state", &a.state),
            ("cmd", &a.command),
            ("telemetry/controller", &a.controller_telemetry),
            ("telemetry/plant", &a.plant_telemetry),
        ] {
            let _ = write!(
                out,
                "{robot}/{name}: {} samples, {} gaps, {} out of order",
                s.received, s.gaps, s.out_of_order
            );
            if s.duplicates > 0 {
                let _ = write!(out, ", {} duplicates", s.duplicates);
            }
            if s.expired > 0 {
                let _ = write!(out, ", {} after their gap was counted", s.expired);
            }
            out.push('\n');
        }
        if let Some(end) =
            a.run_end.filter(|e| e.reason != slidewire_protocol::EndReason::Completed)
        {
            let of = a.run_samples.map_or_else(String::new, |n| format!(" of {n}"));
            let _ = writeln!(
                out,
                "{robot}: run {} after {}{of} samples ({} states): its unrun tail is not counted",
                if end.reason == slidewire_protocol::EndReason::Failed {
                    "failed"
                } else {
                    "interrupted"
                },
                end.samples,
                end.states
            );
        }
        if a.plant_left_without_end && a.run_end.is_none() {
            let _ = writeln!(
                out,
                "{robot}: the plant left without saying where its run ended (killed, or cut off): the tail counted in its gaps may never have run"
            );
        }
        if a.refused_signals > 0 {
            let _ = writeln!(
                out,
                "{robot}/telemetry/controller: {} messages recorded without their law signals (refused names or values)",
                a.refused_signals
            );
        }
    }
    out.push_str(extra);
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_reordered_sample_is_out_of_order_not_a_gap_and_a_copy_is_a_duplicate() {
        let mut s = StreamCount::from_zero();
        for k in [0, 1, 2, 5, 6, 6, 4, 7] {
            s.see(k);
        }
        s.close(Some(7));
        assert_eq!((s.received, s.gaps, s.out_of_order, s.duplicates), (7, 1, 1, 1));
        assert_eq!(s.last_k(), Some(7));
    }

    #[test]
    fn the_head_and_tail_of_a_described_run_missing_from_the_recording_are_gaps() {
        let mut a = RobotAccounting { run_samples: Some(100), ..RobotAccounting::default() };
        for k in 10..90 {
            a.state.see(k);
            a.plant_telemetry.see(k);
            a.command.see(k);
        }
        let mut cut = a.clone();
        a.close(true);
        assert_eq!((a.state.received, a.state.gaps), (80, 20));
        assert_eq!(a.plant_telemetry.gaps, 20);
        // A controller stream has no known head or tail.
        assert_eq!(a.command.gaps, 0);
        // A run cut short by a new one: its unrun tail is not a gap, its missed head is.
        cut.close(false);
        assert_eq!(cut.state.gaps, 10);
    }

    #[test]
    fn a_run_the_plant_ended_early_has_no_missing_tail_but_its_lost_samples_are_gaps() {
        let mut a = RobotAccounting { run_samples: Some(10_000), ..RobotAccounting::default() };
        for k in (0..3_001).filter(|&k| k != 1_500) {
            a.state.see(k);
        }
        for k in 0..2_990 {
            a.plant_telemetry.see(k);
        }
        let end = |states, samples| RunEnd {
            robot: "arm1".into(),
            run_id: 3,
            states,
            samples,
            reason: slidewire_protocol::EndReason::Interrupted,
        };
        // It cannot claim fewer than were recorded, nor more than its run.
        assert_eq!(
            a.check_end("arm1", &end(3_000, 3_000)).unwrap_err(),
            "states = 3000, but k = 3000 is recorded"
        );
        assert!(a.check_end("arm1", &end(10_001, 10_000)).is_err());
        assert!(a.check_end("arm2", &end(3_001, 3_000)).is_err());
        let told = end(3_001, 3_000);
        assert_eq!(a.check_end("arm1", &told), Ok(()));
        a.ended(&told);
        let mut without = a.clone();
        without.run_end = None;
        a.close(true);
        // The state lost in the middle and the 10 telemetry samples lost at the end are gaps;
        // the 7 000 samples never run are not.
        assert_eq!((a.state.received, a.state.gaps), (3_000, 1));
        assert_eq!((a.plant_telemetry.received, a.plant_telemetry.gaps), (2_990, 10));
        let text = accounting_text(&BTreeMap::from([("arm1".to_owned(), a)]), "");
        assert!(
            text.contains("arm1: run interrupted after 3000 of 10000 samples (3001 states): its unrun tail is not counted"),
            "{text}"
        );
        // Without the plant's word, the described run's tail is missing; a plant that left
        // without it is said to have left so.
        without.plant_left_without_end = true;
        without.close(true);
        assert_eq!(without.state.gaps, 1 + 6_999);
        let text = accounting_text(&BTreeMap::from([("arm1".to_owned(), without)]), "");
        assert!(text.contains("arm1: the plant left without saying where its run ended"), "{text}");
    }

    #[test]
    fn a_sample_beyond_the_run_is_refused() {
        assert!(check_k(None, u64::MAX).is_err() && check_k(None, 1 << 40).is_ok());
        assert!(check_k(Some(2000), 1999).is_ok());
        assert_eq!(
            check_k(Some(2000), 2000).unwrap_err(),
            "k = 2000 beyond the run's 2000 samples"
        );
    }

    #[test]
    fn accounting_text_has_a_line_per_stream() {
        let mut a = RobotAccounting::default();
        a.state.see(0);
        a.state.see(3);
        a.state.see(3);
        a.close(false);
        let text = accounting_text(&BTreeMap::from([("arm1".to_owned(), a.clone())]), "end\n");
        assert_eq!(
            text,
            "arm1/state: 2 samples, 2 gaps, 0 out of order, 1 duplicates\n\
             arm1/cmd: 0 samples, 0 gaps, 0 out of order\n\
             arm1/telemetry/controller: 0 samples, 0 gaps, 0 out of order\n\
             arm1/telemetry/plant: 0 samples, 0 gaps, 0 out of order\n\
             end\n"
        );
        assert_eq!(a.gaps(), 2);
    }
}
