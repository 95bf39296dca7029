//! `--realtime`: the grid's delay × jitter cells run for real, a plant and a controller agent on
//! loopback with the link emulator between them (feature `realtime`; what a cell reports is
//! [`crate::realtime`]).

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use anyhow::Context as _;
use slidewire_controller::ParamSet;
use slidewire_harness::pair::{agent_configs, start_pair_linked};
use slidewire_link::{Direction, LinkConfig};
use slidewire_plant::agent::Timing;
use slidewire_protocol::inject::DelayTrace;
use slidewire_protocol::{Keys, LoopMode};
use slidewire_sim::metrics::MetricsAccumulator;
use slidewire_sim::scenario::Scenario;
use tracing::{info, warn};

use crate::cell::{Cell, CellResult, run_cell};
use crate::criterion::{Judge, Stop};
use crate::realtime::{Outcome, RealtimeCell, measured_delay};

/// Runs `cell` (its delay and jitter; no loss or misses) for real through the link, then its
/// two lockstep predictions.
///
/// `None` when `stop` was set (a signal) before the run ended: a cut-short run says nothing of
/// the cell (its delays would replay a shorter run, its error never reached the window).
pub async fn run_realtime_cell(
    cell: &Cell,
    scenario: &Scenario,
    params: &ParamSet,
    robot: &str,
    stop: Arc<AtomicBool>,
) -> anyhow::Result<Option<RealtimeCell>> {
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
    let handle = start_pair_linked(plant, controller, stop, None, Some(link)).await?;
    let outcome =
        handle.join().await.with_context(|| format!("real-time cell {}", cell.label()))?;
    let records = &outcome.plant.records;
    if outcome.plant.interrupted || (records.len() as u64) < scenario.samples() {
        return Ok(None);
    }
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
    Ok(Some(RealtimeCell {
        name: cell.spec.name.clone(),
        delay_samples: cell.delay,
        jitter_samples: cell.jitter,
        measured,
        real,
        lockstep_at_median: Outcome::of(&lockstep_at_median),
        replay: Outcome::of(&replay),
        controller_states_missed: outcome.controller.states_missed,
    }))
}

/// What the real-time phase ran.
#[derive(Debug)]
pub struct RealtimePhase {
    /// The cells run to their end, in the grid's order.
    pub cells: Vec<RealtimeCell>,
    /// The cells the grid had for it (more than `cells` when a signal stopped the phase).
    pub planned: usize,
    /// A signal (SIGINT/SIGTERM) stopped the phase: the cell it cut short and the ones after
    /// it did not run.
    pub interrupted: bool,
    /// Wall time of the phase, s.
    pub wall_time_s: f64,
}

/// The grid's delay × jitter cells (first seed, no loss or misses, no replay), each run for
/// real after the other on a runtime of their own. A signal stops the phase (the cell it cuts
/// short is left out, and so are the cells after it); what ran is returned, with the
/// interruption said.
pub fn run_realtime_cells(
    results: &[CellResult],
    scenario: &Scenario,
    params: &slidewire_controller::ParamSet,
) -> anyhow::Result<RealtimePhase> {
    let mut cells: Vec<Cell> = Vec::new();
    for r in results {
        let c = &r.cell;
        let plain = c.loss == 0.0 && c.misses.is_none() && c.trace.is_none();
        let seen =
            cells.iter().any(|o| o.spec == c.spec && o.delay == c.delay && o.jitter == c.jitter);
        if plain && !seen {
            cells.push(c.clone());
        }
    }
    anyhow::ensure!(!cells.is_empty(), "--realtime: the grid has no cell without loss or misses");
    let scenario = scenario.clone();
    let params = params.clone();
    // A runtime of their own, made and dropped on a thread of their own (this function runs
    // inside the command's runtime, where another cannot be dropped).
    std::thread::scope(|scope| {
        scope
            .spawn(|| {
                let runtime = tokio::runtime::Builder::new_multi_thread()
                    .worker_threads(2)
                    .enable_all()
                    .build()
                    .context("starting the runtime of the real-time cells")?;
                runtime.block_on(async {
                    let started = Instant::now();
                    // One listener for the whole phase: a signal between two cells (while no
                    // pair listens) stops the phase too.
                    let stop = Arc::new(AtomicBool::new(false));
                    let listener = {
                        let (stop, signal) =
                            (stop.clone(), slidewire_harness::session::shutdown_signal_armed());
                        tokio::spawn(async move {
                            signal.await;
                            stop.store(true, Ordering::Relaxed);
                        })
                    };
                    let mut out = Vec::new();
                    for (i, cell) in cells.iter().enumerate() {
                        if stop.load(Ordering::Relaxed) {
                            break;
                        }
                        info!("real-time cell {}/{}: {}", i + 1, cells.len(), cell.label());
                        let robot = format!("rt{}-{i}", std::process::id());
                        let ran = run_realtime_cell(cell, &scenario, &params, &robot, stop.clone())
                            .await?;
                        match ran {
                            Some(c) => out.push(c),
                            None => break,
                        }
                    }
                    listener.abort();
                    let interrupted = out.len() < cells.len();
                    if interrupted {
                        warn!(
                            "interrupted: {} of the {} real-time cells ran to their end",
                            out.len(),
                            cells.len()
                        );
                    }
                    Ok(RealtimePhase {
                        cells: out,
                        planned: cells.len(),
                        interrupted,
                        wall_time_s: started.elapsed().as_secs_f64(),
                    })
                })
            })
            .join()
            .map_err(|_| anyhow::anyhow!("the real-time cells' thread panicked"))?
    })
}
