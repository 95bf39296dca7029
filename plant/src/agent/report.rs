//! What a plant run produced: the per-sample records and the network figures.

use serde::Serialize;
use slidewire_protocol::session::telemetry::TelemetryCounts;
use slidewire_protocol::{DelaySummary, RejectCounts};

use crate::Vec2;

/// One control period as the plant saw it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantRecord {
    /// Sample index.
    pub k: u64,
    /// `t_k`, s.
    pub t_s: f64,
    /// `q(t_k)`, rad.
    pub q: Vec2,
    /// `q̇(t_k)`, rad/s.
    pub qdot: Vec2,
    /// Command held over `[t_k, t_{k+1})`, N·m.
    pub tau_cmd_nm: Vec2,
    /// `sat(tau_cmd)`, N·m.
    pub tau_applied_nm: Vec2,
    /// State the command was computed from (`None`: safe torque).
    pub command_from_k: Option<u64>,
    /// The controller whose command it is (its id; `None`: safe torque).
    pub command_from_controller: Option<u64>,
}

/// Receives every sample of a run as it happens (metrics, a trace streamed to disk), so that a
/// run of any length keeps no per-sample records in memory ([`PlantAgentConfig::record`] keeps
/// them all, for tests and short runs). Called on the loop's thread: it must not block.
///
/// [`PlantAgentConfig::record`]: super::PlantAgentConfig::record
pub trait RecordSink: Send {
    /// One sample, in order.
    fn record(&mut self, r: &PlantRecord);
}

/// A sink shared with whoever reads it after the run.
impl<S: RecordSink> RecordSink for std::sync::Arc<std::sync::Mutex<S>> {
    fn record(&mut self, r: &PlantRecord) {
        if let Ok(mut s) = self.lock() {
            s.record(r);
        }
    }
}

/// Network figures of a run (the `network` object of the demo's JSON report).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct NetworkReport {
    /// `lockstep` or `real_time`.
    pub mode: String,
    /// This run's id, 16 hex digits (new at every plant start).
    pub run_id: String,
    /// The controller bound at the end (16 hex digits), if any.
    pub bound_controller: Option<String>,
    /// Bindings during the run: 1 for a run without a break; every unbinding (a takeover, the
    /// bound controller's token gone, a watchdog trip, a lockstep timeout) is followed by one
    /// more when a controller (the same one, or another) is bound again.
    pub controller_bindings: u64,
    /// Times the bound controller was declared gone (token vanished, watchdog, timeout).
    pub unbindings: u64,
    /// Round trip state → command → plant, µs.
    pub rtt_us: DelaySummary,
    /// Estimated one-way delay plant → controller, µs.
    pub one_way_state_us: DelaySummary,
    /// Estimated one-way delay controller → plant, µs.
    pub one_way_cmd_us: DelaySummary,
    /// Real time: how late each period started, µs.
    pub period_lateness_us: Option<DelaySummary>,
    /// States published (each `k` once).
    pub messages_sent: u64,
    /// States published again (lockstep: the awaited state, for a controller taking over).
    pub states_republished: u64,
    /// Samples received on the command key (valid or not).
    pub messages_received: u64,
    /// Commands refused, all reasons.
    pub messages_rejected: u64,
    /// Refusals by reason.
    pub rejected: RejectCounts,
    /// `k` of the last state published.
    pub last_state_k: Option<u64>,
    /// Sent states whose command never arrived (neither accepted nor refused as stale): a
    /// running total, decided a window of states later or at the end (PROTOCOL.md).
    pub commands_missed: u64,
    /// Messages the injector dropped (both directions at the plant).
    pub injected_drops: u64,
    /// Commands dropped by the hand-off queue between zenoh's callback and the loop (full).
    pub command_queue_drops: u64,
    /// The plant's telemetry: published, dropped (queue full), failed.
    pub telemetry: TelemetryCounts,
    /// Real-time periods that started later than the tolerance.
    pub deadline_misses: u64,
    /// Real-time periods whose newest command did not answer the previous state.
    pub late_commands: u64,
    /// Lockstep waits that timed out.
    pub timeouts: u64,
    /// Watchdog trips.
    pub watchdog_trips: u64,
    /// Periods run with the safe torque.
    pub safe_torque_periods: u64,
    /// Samples run (periods integrated), whether with a command or the safe torque; short of
    /// the scenario's samples when the run ended early.
    pub samples_run: u64,
    /// Wall time of the loop, s.
    pub wall_time_s: f64,
    /// Samples per second of wall time.
    pub steps_per_s: f64,
}

/// What a plant run produced.
#[derive(Clone, Debug)]
pub struct PlantRunReport {
    /// Every sample (empty unless `record`).
    pub records: Vec<PlantRecord>,
    /// Network figures.
    pub network: NetworkReport,
    /// Whether the run was stopped early (signal).
    pub interrupted: bool,
}
