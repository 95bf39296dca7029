//! `slidewire sweep --realtime`: the grid's delay × jitter cells run for real, beside their
//! lockstep predictions.
//!
//! Each real cell is a plant agent paced at 1 kHz on the wall clock and a controller agent,
//! each with its own Zenoh session on loopback, the controller reaching the plant through
//! [`slidewire_link`] (a TCP relay): the cell's delay `d` and jitter `J` become the link's delay
//! and jitter on the command path (controller → plant), the state path is left ideal. What the
//! loop then meets is measured, not assumed: the plant's records say which state each applied
//! command was computed from, so the delay of period `k` is `k − from_k` samples. Beside the
//! real run stand two lockstep runs of the same controller:
//!
//! - **at the measured median delay**: a constant delay of `median(k − from_k)` samples, what
//!   a user would predict from the measured figure alone;
//! - **replayed**: the measured sequence itself (`--delay-trace` of the real run), which
//!   applies exactly the commands the real plant applied, when it applied them. What still
//!   differs from the real run is the law: in the replay it steps on every state, while the
//!   real controller may have missed some (`states_missed` of its report).
//!
//! All three are judged by the same criterion ([`crate::criterion`]). This module holds what
//! a real cell reports; the runner is [`crate::realtime_run`] (feature `realtime`).

use serde::Serialize;

use crate::cell::CellResult;
use crate::criterion::Verdict;

/// One cell run for real, and its lockstep predictions.
#[derive(Clone, Debug, Serialize)]
pub struct RealtimeCell {
    /// Run name of the controller.
    pub name: String,
    /// The link's command-path delay, samples.
    pub delay_samples: u64,
    /// The link's command-path jitter, samples.
    pub jitter_samples: u64,
    /// What the plant measured: `k − from_k` per period with a command.
    pub measured: MeasuredDelay,
    /// The real run.
    pub real: Outcome,
    /// Lockstep at the measured median delay.
    pub lockstep_at_median: Outcome,
    /// Lockstep replaying the measured delays.
    pub replay: Outcome,
    /// States the controller missed (the replay stepped the law on each of them).
    pub controller_states_missed: u64,
}

/// The delays the real loop had, in control samples of the plant's own count: a plant that
/// falls behind its deadlines (a loaded machine) counts fewer samples for the same wall-clock
/// delay, and the lockstep replay reproduces exactly these sample delays.
#[derive(Clone, Copy, Debug, Default, Serialize)]
pub struct MeasuredDelay {
    /// Smallest.
    pub min: u64,
    /// Median.
    pub p50: u64,
    /// 99th percentile.
    pub p99: u64,
    /// Largest.
    pub max: u64,
    /// Periods with no command yet or after the watchdog (the safe torque).
    pub safe_torque_periods: u64,
}

/// One run's figures.
#[derive(Clone, Debug, Serialize)]
pub struct Outcome {
    /// IAE per joint, rad·s.
    pub iae: [f64; 2],
    /// The criterion's verdict.
    #[serde(flatten)]
    pub verdict: Verdict,
}

impl Outcome {
    /// The figures of a lockstep cell.
    pub fn of(r: &CellResult) -> Self {
        Self { iae: r.report.iae, verdict: r.verdict.clone() }
    }
}

/// The delays of a real run from the plant's records (`command_from_k` per period, `None` on the
/// safe torque); percentiles from an HDR histogram (exact below 2 048 samples).
pub fn measured_delay(applied: &[Option<u64>]) -> MeasuredDelay {
    let mut h = hdrhistogram::Histogram::<u64>::new(3).ok();
    let (mut min, mut max) = (u64::MAX, 0);
    for (k, from) in applied.iter().enumerate() {
        let Some(from) = from else { continue };
        let d = (k as u64).saturating_sub(*from);
        (min, max) = (min.min(d), max.max(d));
        if let Some(h) = h.as_mut() {
            h.saturating_record(d);
        }
    }
    let at = |q: f64| h.as_ref().map_or(0, |h| h.value_at_quantile(q));
    MeasuredDelay {
        min: if min == u64::MAX { 0 } else { min },
        p50: at(0.5),
        p99: at(0.99),
        max,
        safe_torque_periods: applied.iter().filter(|f| f.is_none()).count() as u64,
    }
}

/// The printed table of the real cells.
pub fn realtime_table(cells: &[RealtimeCell], period_s: f64) -> String {
    use std::fmt::Write as _;
    let ms = |s: u64| s as f64 * period_s * 1e3;
    let mut out = String::new();
    let _ = writeln!(
        out,
        "real time through `slidewire link` (command path), beside lockstep at the measured median delay and the replayed delays\n\
         {:<18} {:>6} {:>6} | {:>24} | {:>22} | {:>22} | {:>22}",
        "run",
        "d ms",
        "J ms",
        "measured k−from_k p50/p99/max",
        "real IAE1 / verdict",
        "lockstep@p50 IAE1",
        "replay IAE1"
    );
    for c in cells {
        let o = |x: &Outcome| {
            format!("{:.3e} {}", x.iae[0], if x.verdict.is_bounded() { "ok" } else { "NOT" })
        };
        let _ = writeln!(
            out,
            "{:<18} {:>6.1} {:>6.1} | {:>24} | {:>22} | {:>22} | {:>22}",
            c.name,
            ms(c.delay_samples),
            ms(c.jitter_samples),
            format!(
                "{}/{}/{} ({} safe)",
                c.measured.p50, c.measured.p99, c.measured.max, c.measured.safe_torque_periods
            ),
            o(&c.real),
            o(&c.lockstep_at_median),
            o(&c.replay),
        );
    }
    out.push_str("ok: bounded by the criterion; NOT: not bounded. Delays in control samples.\n");
    out
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn measured_delays_count_samples_and_safe_periods() {
        let applied = [None, None, Some(0), Some(1), Some(1), Some(3), None];
        let m = measured_delay(&applied);
        assert_eq!((m.min, m.p50, m.max, m.safe_torque_periods), (2, 2, 3, 3));
    }
}
