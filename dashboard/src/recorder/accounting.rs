//! How samples, gaps and disorder are counted, per robot and stream.
//!
//! Every sampled message carries its sample index `k`. A stream counts what it received, the
//! indices it skipped (`k` jumped by more than one: a gap of `k − last − 1` samples) and the
//! messages that came out of order (`k` not above the highest one seen). The text of
//! [`accounting_text`] is what the dashboard prints at the end and logs on
//! `dashboard/accounting`.

use std::collections::BTreeMap;
use std::fmt::Write as _;

/// Samples, gaps and disorder of one stream.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct StreamCount {
    /// Messages recorded.
    pub received: u64,
    /// Sample indices skipped (`k` jumped by more than one).
    pub gaps: u64,
    /// Messages whose `k` was not above the previous one.
    pub out_of_order: u64,
    last_k: Option<u64>,
}

impl StreamCount {
    /// The highest sample index seen.
    pub fn last_k(&self) -> Option<u64> {
        self.last_k
    }

    /// Counts a message of sample index `k`.
    pub(super) fn see(&mut self, k: u64) {
        self.received += 1;
        match self.last_k {
            Some(last) if k > last => self.gaps += k - last - 1,
            Some(_) => self.out_of_order += 1,
            None => {}
        }
        self.last_k = Some(self.last_k.map_or(k, |l| l.max(k)));
    }
}

/// Per-robot accounting of the four sampled streams.
#[derive(Clone, Debug, Default, PartialEq, Eq, serde::Serialize)]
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
}

impl RobotAccounting {
    /// Gaps over all streams.
    pub fn gaps(&self) -> u64 {
        self.state.gaps
            + self.command.gaps
            + self.controller_telemetry.gaps
            + self.plant_telemetry.gaps
    }
}

/// The accounting as printed at the end of a run: one line per robot and stream, then `extra`.
pub fn accounting_text(accounting: &BTreeMap<String, RobotAccounting>, extra: &str) -> String {
    let mut out = String::new();
    for (robot, a) in accounting {
        for (name, s) in [
            ("state", a.state),
            ("cmd", a.command),
            ("telemetry/controller", a.controller_telemetry),
            ("telemetry/plant", a.plant_telemetry),
        ] {
            let _ = writeln!(
                out,
                "{robot}/{name}: {} samples, {} gaps, {} out of order",
                s.received, s.gaps, s.out_of_order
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
    fn stream_counts_gaps_and_disorder() {
        let mut s = StreamCount::default();
        for k in [0, 1, 2, 5, 6, 6, 4, 7] {
            s.see(k);
        }
        assert_eq!((s.received, s.gaps, s.out_of_order), (8, 2, 2));
        assert_eq!(s.last_k(), Some(7));
    }

    #[test]
    fn accounting_text_has_a_line_per_stream() {
        let mut a = RobotAccounting::default();
        a.state.see(0);
        a.state.see(3);
        let text = accounting_text(&BTreeMap::from([("arm1".to_owned(), a.clone())]), "end\n");
        assert_eq!(
            text,
            "arm1/state: 2 samples, 2 gaps, 0 out of order\n\
             arm1/cmd: 0 samples, 0 gaps, 0 out of order\n\
             arm1/telemetry/controller: 0 samples, 0 gaps, 0 out of order\n\
             arm1/telemetry/plant: 0 samples, 0 gaps, 0 out of order\n\
             end\n"
        );
        assert_eq!(a.gaps(), 2);
    }
}
