//! `slidewire sweep --realtime`: the grid's delay × jitter cells run for real, beside their
//! lockstep predictions.
//!
//! Each real cell is a plant agent paced at 1 kHz on the wall clock and a controller agent,
//! each with its own Zenoh session on loopback, the controller reaching the plant through
//! [`crate::link`] (a TCP relay): the cell's delay `d` and jitter `J` become the link's delay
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
//! All three are judged by the same criterion ([`super::criterion`]).

use std::sync::Arc;
use std::sync::atomic::AtomicBool;
use std::time::Duration;

use anyhow::Context as _;
use serde::Serialize;
use slidewire_controller::ParamSet;
use slidewire_plant::agent::Timing;
use slidewire_protocol::inject::DelayTrace;
use slidewire_protocol::{Keys, LoopMode};

use super::cell::{Cell, CellResult, run_cell};
use super::criterion::{Judge, Stop, Verdict};
use crate::demo::{agent_configs, start_pair_linked};
use crate::link::{Direction, LinkConfig};
use crate::metrics::MetricsAccumulator;
use crate::scenario::Scenario;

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
    fn of(r: &CellResult) -> Self {
        Self { iae: r.report.iae, verdict: r.verdict.clone() }
    }
}

fn measured_delay(applied: &[Option<u64>]) -> MeasuredDelay {
    let mut d: Vec<u64> = applied
        .iter()
        .enumerate()
        .filter_map(|(k, f)| f.map(|f| (k as u64).saturating_sub(f)))
        .collect();
    d.sort_unstable();
    let at = |q: f64| d.get(((d.len() as f64 - 1.0) * q).round() as usize).copied().unwrap_or(0);
    MeasuredDelay {
        min: d.first().copied().unwrap_or(0),
        p50: at(0.5),
        p99: at(0.99),
        max: d.last().copied().unwrap_or(0),
        safe_torque_periods: applied.iter().filter(|f| f.is_none()).count() as u64,
    }
}

/// Runs `cell` (its delay and jitter; no loss or misses) for real through the link, then its
/// two lockstep predictions.
pub async fn run_realtime_cell(
    cell: &Cell,
    scenario: &Scenario,
    params: &ParamSet,
    robot: &str,
) -> anyhow::Result<RealtimeCell> {
    let period_s = scenario.plant.control_period_s;
    let span = |samples: u64| Duration::from_secs_f64(samples as f64 * period_s);
    let keys = Keys::new("slidewire-sweep", robot)?;
    let scenario = scenario.clone().with_saturation(cell.spec.saturation_nm);
    let (mut plant, controller) =
        agent_configs(&scenario, &keys, cell.spec.law.clone(), params.clone(), LoopMode::RealTime);
    // Sleep, then spin the last 200 µs: leaves cores for the controller and the link.
    plant.timing = Timing::Hybrid;
    plant.record = true;
    let mut link = LinkConfig::new(String::new(), String::new());
    link.up = Direction { delay: span(cell.delay), jitter: span(cell.jitter), ..link.up };
    link.seed = cell.seed.unwrap_or(0);
    let handle =
        start_pair_linked(plant, controller, Arc::new(AtomicBool::new(false)), None, Some(link))
            .await?;
    let outcome =
        handle.join().await.with_context(|| format!("real-time cell {}", cell.label()))?;
    let records = &outcome.plant.records;
    let applied: Vec<Option<u64>> = records.iter().map(|r| r.command_from_k).collect();
    let mut judge = Judge::new(scenario.duration_s, Stop::AtDivergence);
    let mut metrics = MetricsAccumulator::new(scenario.settling_tolerance_rad);
    for r in records {
        let e = r.q - scenario.reference.sample(r.t_s).q;
        let finite =
            r.q.iter().chain(r.qdot.iter()).chain(r.tau_cmd_nm.iter()).all(|v| v.is_finite());
        metrics.push(r.t_s, &e, &r.tau_applied_nm);
        if judge.observe(r.t_s, e.norm(), finite).is_break() {
            break;
        }
    }
    let real = Outcome { iae: metrics.finish().iae, verdict: judge.verdict(None) };
    let measured = measured_delay(&applied);
    let at_median = Cell::delayed(cell.spec.clone(), measured.p50);
    let lockstep_at_median = run_cell(&at_median, &scenario, params, Stop::AtDivergence, false)?;
    let trace =
        DelayTrace::new(applied).map_err(|e| anyhow::anyhow!("the real run's delays: {e}"))?;
    let replayed = Cell { trace: Some(Arc::new(trace)), ..Cell::delayed(cell.spec.clone(), 0) };
    let replay = run_cell(&replayed, &scenario, params, Stop::AtDivergence, false)?;
    Ok(RealtimeCell {
        name: cell.spec.name.clone(),
        delay_samples: cell.delay,
        jitter_samples: cell.jitter,
        measured,
        real,
        lockstep_at_median: Outcome::of(&lockstep_at_median),
        replay: Outcome::of(&replay),
        controller_states_missed: outcome.controller.states_missed,
    })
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
