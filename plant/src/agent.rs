//! The plant agent: the simulated arm behind a Zenoh session.
//!
//! Thin shell around [`Plant`](crate::Plant), [`CommandGate`] and [`Watchdog`]: it publishes
//! [`StateSample`]s, receives [`Command`](slidewire_protocol::Command)s, applies them, and
//! publishes [`PlantTelemetry`]. Key expressions come from [`Keys`]. Two loop modes:
//!
//! - **lockstep**: publish state `k`, wait (bounded by `lockstep_timeout`) for the command that
//!   answers it, apply it over `[t_k, t_{k+1})`, advance. With no injected delay this is the
//!   offline loop to the bit. A timeout is a fault: the safe torque is applied for that sample.
//! - **real-time**: every `control_period` of wall clock, integrate the period that just ended
//!   with the newest valid command (zero-order hold), then publish the next state. A command
//!   that arrives within its period gives the offline result; a later one is counted as late
//!   and the previous command is held. No valid command for `watchdog_timeout` trips the
//!   watchdog (safe torque) until commands return.
//!
//! Latency injection: an outbound emulator on states and an inbound one on commands, counted
//! in samples in lockstep and in wall-clock nanoseconds in real time (see
//! [`slidewire_protocol::inject`]).
//!
//! Zenoh's synchronous API throughout (no async runtime is needed); commands are stamped on
//! arrival. In lockstep, zenoh's receive callback runs the loop (closes the sample with its
//! command, integrates, publishes the next state) while the calling thread watches for timeouts;
//! with `busy_poll` the callback only queues and the calling thread spins on the queue. In real
//! time, the callback queues into a bounded channel and the calling thread paces the loop.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{Receiver, SyncSender};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use serde::Serialize;
use slidewire_protocol::inject::{LinkEmulator, LinkSpec, stream_seed};
use slidewire_protocol::messages::ScenarioInfo;
use slidewire_protocol::session::{
    declare_info_queryable, declare_loop_publisher, declare_telemetry_publisher, now_unix_ns,
};
use slidewire_protocol::{
    AgentKind, DelaySummary, Keys, LoopMode, PROTOCOL_VERSION, PlantTelemetry, RejectCounts,
    RunInfo, StateSample, WatchdogState, encode_into,
};
use tracing::{debug, info, trace, warn};
use zenoh::Wait as _;
use zenoh::sample::SampleKind;

use crate::supervisor::{CommandGate, Rejection, ValidCommand, Watchdog, WatchdogEvent};
use crate::{ArmParams, Plant, PlantConfig, PlantError, SafeTorque, Vec2, saturate};

/// How the real-time loop waits for each period's deadline.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Timing {
    /// `thread::sleep` until the deadline: no CPU cost, late by the OS wake-up latency.
    Sleep,
    /// Sleep until `spin_margin` before the deadline, then spin.
    Hybrid,
    /// Spin the whole period: the least jitter, one core busy. The default: the only strategy
    /// that met ≤ 0.1 % deadline misses and ≤ 100 µs p99 lateness on our 2-core machines.
    #[default]
    Spin,
}

/// Everything the plant agent needs.
#[derive(Clone, Debug)]
pub struct PlantAgentConfig {
    /// Keys of this robot.
    pub keys: Keys,
    /// The simulated arm (its actuator limit is the plant's: the controller learns it).
    pub plant: PlantConfig,
    /// Nominal model, for the gravity-hold safe torque.
    pub nominal: ArmParams,
    /// Samples to run (`duration / period`).
    pub samples: u64,
    /// Loop pacing.
    pub mode: LoopMode,
    /// Torque applied without a valid command.
    pub safe_torque: SafeTorque,
    /// Lockstep: how long to wait for each command.
    pub lockstep_timeout: Duration,
    /// Lockstep: the calling thread spins on the command queue instead of letting zenoh's
    /// receive callback drive the loop. Costs a core; see `README.md` (Speed) for when it pays.
    pub busy_poll: bool,
    /// Real time: no valid command for this long trips the watchdog.
    pub watchdog_timeout: Duration,
    /// Real time: a period starting later than this after its deadline is a deadline miss.
    pub deadline_tolerance: Duration,
    /// Real time: how to wait for deadlines.
    pub timing: Timing,
    /// Real time, hybrid timing: spin this long before each deadline.
    pub spin_margin: Duration,
    /// Wait this long for a controller before starting (then start anyway in real time, fail
    /// in lockstep).
    pub wait_for_controller: Duration,
    /// Also wait (as long) for a dashboard, so that it records from the first sample.
    pub wait_for_dashboard: bool,
    /// Emulation of the state direction (outbound).
    pub inject_out: LinkSpec,
    /// Emulation of the command direction (inbound).
    pub inject_in: LinkSpec,
    /// Seed of the emulation.
    pub seed: u64,
    /// Publish [`PlantTelemetry`] every period.
    pub telemetry: bool,
    /// Keep every sample in the report (for metrics and traces).
    pub record: bool,
    /// Free-form scenario description for the run info (JSON text).
    pub details_json: String,
    /// Log progress this often.
    pub progress_every: Duration,
}

impl PlantAgentConfig {
    /// Defaults for `keys` and a plant configuration, running `samples` samples.
    pub fn new(keys: Keys, plant: PlantConfig, samples: u64) -> Self {
        Self {
            keys,
            plant,
            nominal: ArmParams::PAPER_NOMINAL,
            samples,
            mode: LoopMode::Lockstep,
            safe_torque: SafeTorque::Zero,
            lockstep_timeout: Duration::from_millis(500),
            busy_poll: false,
            watchdog_timeout: Duration::from_millis(20),
            deadline_tolerance: Duration::from_micros(100),
            timing: Timing::Spin,
            spin_margin: Duration::from_micros(200),
            wait_for_controller: Duration::from_secs(30),
            wait_for_dashboard: false,
            inject_out: LinkSpec::default(),
            inject_in: LinkSpec::default(),
            seed: 0,
            telemetry: true,
            record: true,
            details_json: String::from("{}"),
            progress_every: Duration::from_secs(1),
        }
    }

    fn period(&self) -> Duration {
        Duration::from_secs_f64(self.plant.control_period_s)
    }
}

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
}

/// Network figures of a run (the `network` object of the demo's JSON report).
#[derive(Clone, Debug, Default, PartialEq, Serialize)]
pub struct NetworkReport {
    /// `lockstep` or `real_time`.
    pub mode: String,
    /// Round trip state → command → plant, µs.
    pub rtt_us: DelaySummary,
    /// Estimated one-way delay plant → controller, µs.
    pub one_way_state_us: DelaySummary,
    /// Estimated one-way delay controller → plant, µs.
    pub one_way_cmd_us: DelaySummary,
    /// Real time: how late each period started, µs.
    pub period_lateness_us: Option<DelaySummary>,
    /// States published.
    pub messages_sent: u64,
    /// Samples received on the command key (valid or not).
    pub messages_received: u64,
    /// Commands refused, all reasons.
    pub messages_rejected: u64,
    /// Refusals by reason.
    pub rejected: RejectCounts,
    /// Messages the injector dropped (both directions at the plant).
    pub injected_drops: u64,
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

/// The plant agent failed.
#[derive(Debug, thiserror::Error)]
pub enum PlantAgentError {
    /// The plant core failed (non-finite state).
    #[error(transparent)]
    Plant(#[from] PlantError),
    /// A zenoh declaration or publication failed.
    #[error("zenoh: {0}")]
    Zenoh(String),
    /// No controller appeared in time (lockstep).
    #[error(
        "no controller for robot `{robot}` appeared within {waited:?}; start `slidewire controller --robot {robot}` and connect it to this plant"
    )]
    NoController {
        /// Robot id.
        robot: String,
        /// How long we waited.
        waited: Duration,
    },
    /// A message could not be encoded.
    #[error(transparent)]
    Encode(#[from] slidewire_protocol::wire::EncodeError),
}

fn zerr(e: impl std::fmt::Display) -> PlantAgentError {
    PlantAgentError::Zenoh(e.to_string())
}

/// Delay percentiles accumulated in an HDR histogram (ns resolution, 3 significant digits).
#[derive(Clone, Debug)]
pub struct DelayHistogram {
    hist: Option<hdrhistogram::Histogram<u64>>,
}

impl Default for DelayHistogram {
    fn default() -> Self {
        Self { hist: hdrhistogram::Histogram::new_with_bounds(1, 60_000_000_000, 3).ok() }
    }
}

impl DelayHistogram {
    /// Adds a delay in ns (negative estimates count as 0).
    pub fn record_ns(&mut self, ns: f64) {
        if let Some(h) = &mut self.hist {
            let v = if ns.is_finite() { ns.max(1.0) as u64 } else { return };
            h.saturating_record(v);
        }
    }

    /// p50/p90/p99/max in µs.
    pub fn summary(&self) -> DelaySummary {
        match &self.hist {
            Some(h) if !h.is_empty() => DelaySummary {
                count: h.len(),
                p50_us: h.value_at_quantile(0.5) as f64 / 1e3,
                p90_us: h.value_at_quantile(0.9) as f64 / 1e3,
                p99_us: h.value_at_quantile(0.99) as f64 / 1e3,
                max_us: h.max() as f64 / 1e3,
            },
            _ => DelaySummary::default(),
        }
    }
}

/// Clock-offset estimate between plant and controller: the offset of the exchange with the
/// smallest round trip among the last [`ClockSync::WINDOW`] (NTP's clock-filter idea).
#[derive(Clone, Debug, Default)]
pub struct ClockSync {
    window: Vec<(f64, f64)>,
    next: usize,
}

/// One timed exchange, ns.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Exchange {
    /// Round trip without the controller's processing time.
    pub rtt_ns: f64,
    /// Controller-minus-plant clock offset estimate.
    pub offset_ns: f64,
    /// Plant → controller.
    pub one_way_state_ns: f64,
    /// Controller → plant.
    pub one_way_cmd_ns: f64,
}

impl ClockSync {
    /// Exchanges considered for the offset.
    pub const WINDOW: usize = 64;

    /// Adds the exchange `t1` (state sent, plant), `t2` (received, controller), `t3` (command
    /// sent, controller), `t4` (received, plant).
    pub fn exchange(&mut self, t1: u64, t2: u64, t3: u64, t4: u64) -> Exchange {
        let (t1, t2, t3, t4) = (t1 as f64, t2 as f64, t3 as f64, t4 as f64);
        let rtt = (t4 - t1) - (t3 - t2);
        let offset = ((t2 - t1) + (t3 - t4)) / 2.0;
        if self.window.len() < Self::WINDOW {
            self.window.push((rtt, offset));
        } else {
            self.window[self.next] = (rtt, offset);
            self.next = (self.next + 1) % Self::WINDOW;
        }
        let best = self
            .window
            .iter()
            .copied()
            .fold((f64::INFINITY, offset), |b, x| if x.0 < b.0 { x } else { b })
            .1;
        Exchange {
            rtt_ns: rtt,
            offset_ns: best,
            one_way_state_ns: t2 - t1 - best,
            one_way_cmd_ns: t4 - t3 + best,
        }
    }
}

/// The plant's publishers and its encode buffer.
struct Publishers {
    state: zenoh::pubsub::Publisher<'static>,
    telemetry: zenoh::pubsub::Publisher<'static>,
    buf: Vec<u8>,
}

/// Capacity of the real-time command hand-off channel; beyond it, samples are dropped (and
/// counted as received but never seen), so zenoh's receive thread never blocks on the plant.
const COMMAND_QUEUE: usize = 1024;

fn run_info(config: &PlantAgentConfig) -> RunInfo {
    RunInfo {
        protocol_version: PROTOCOL_VERSION,
        robot: config.keys.robot().to_owned(),
        agent: AgentKind::Plant,
        scenario: Some(ScenarioInfo {
            duration_s: config.samples as f64 * config.plant.control_period_s,
            control_period_s: config.plant.control_period_s,
            substeps: config.plant.substeps,
            torque_limit_nm: config.plant.torque_limit_nm,
            q0_rad: config.plant.q0_rad,
            qdot0_rad_s: config.plant.qdot0_rad_s,
            mode: config.mode,
            details_json: config.details_json.clone(),
        }),
        controller: None,
        parameters_toml: String::new(),
        started_time_ns: now_unix_ns(),
        software_version: env!("CARGO_PKG_VERSION").to_owned(),
    }
}

fn declare_publishers(
    session: &zenoh::Session,
    keys: &Keys,
) -> Result<Publishers, PlantAgentError> {
    let state = declare_loop_publisher(session, keys.state()).map_err(PlantAgentError::Zenoh)?;
    let telemetry = declare_telemetry_publisher(session, keys.plant_telemetry())
        .map_err(PlantAgentError::Zenoh)?;
    Ok(Publishers { state, telemetry, buf: Vec::with_capacity(256) })
}

/// Waits until a controller's liveliness token is visible and our state publisher has a
/// matching subscriber (so state 0 is not lost).
fn wait_for_controller(
    session: &zenoh::Session,
    config: &PlantAgentConfig,
    state_matching: &dyn Fn() -> bool,
    stop: &AtomicBool,
) -> Result<bool, PlantAgentError> {
    let deadline = Instant::now() + config.wait_for_controller;
    let alive = session
        .liveliness()
        .declare_subscriber(config.keys.alive(AgentKind::Controller))
        .history(true)
        .wait()
        .map_err(zerr)?;
    let dashboards = session
        .liveliness()
        .declare_subscriber(slidewire_protocol::keys::dashboard_alive(config.keys.prefix(), "*"))
        .history(true)
        .wait()
        .map_err(zerr)?;
    let mut controller_alive = false;
    let mut dashboard_alive = !config.wait_for_dashboard;
    let mut logged = false;
    loop {
        while let Ok(Some(s)) = alive.try_recv() {
            controller_alive = s.kind() == SampleKind::Put;
        }
        while let Ok(Some(s)) = dashboards.try_recv() {
            dashboard_alive |= s.kind() == SampleKind::Put;
        }
        if controller_alive && dashboard_alive && state_matching() {
            return Ok(true);
        }
        let now = Instant::now();
        if now >= deadline || stop.load(Ordering::Relaxed) {
            return Ok(false);
        }
        if !logged {
            info!(
                robot = config.keys.robot(),
                "waiting for a controller{}",
                if config.wait_for_dashboard { " and a dashboard" } else { "" }
            );
            logged = true;
        }
        // Wake on the controller's liveliness, or re-check every 20 ms.
        if let Ok(Some(s)) = alive.recv_timeout((deadline - now).min(Duration::from_millis(20))) {
            controller_alive = s.kind() == SampleKind::Put;
        }
    }
}

/// The loop state shared by both modes.
struct LoopState {
    config: PlantAgentConfig,
    pubs: Publishers,
    received: Arc<AtomicU64>,
    plant: Plant,
    gate: CommandGate,
    clock: ClockSync,
    rtt: DelayHistogram,
    one_way_state: DelayHistogram,
    one_way_cmd: DelayHistogram,
    lateness: DelayHistogram,
    records: Vec<PlantRecord>,
    net: NetworkReport,
    last_published_k: Option<u64>,
    held: Option<ValidCommand>,
    last_exchange: Option<Exchange>,
    out_link: LinkEmulator<StateSample>,
    in_link: LinkEmulator<ValidCommand>,
    pending_telemetry: Option<PlantTelemetry>,
    progress_at: Instant,
    started: Instant,
}

impl LoopState {
    fn new(
        config: PlantAgentConfig,
        pubs: Publishers,
        received: Arc<AtomicU64>,
    ) -> Result<Self, PlantAgentError> {
        let period = config.period();
        // Lockstep counts emulated delays in samples, real time in wall-clock nanoseconds.
        fn link<T>(
            mode: LoopMode,
            spec: &LinkSpec,
            period: Duration,
            seed: u64,
        ) -> LinkEmulator<T> {
            match mode {
                LoopMode::Lockstep => LinkEmulator::in_samples(spec, period, seed),
                LoopMode::RealTime => LinkEmulator::in_nanos(spec, period, seed),
            }
        }
        let seed = |stream| stream_seed(config.seed, stream);
        let out_link = link(config.mode, &config.inject_out, period, seed("plant/out"));
        let in_link = link(config.mode, &config.inject_in, period, seed("plant/in"));
        let capacity = if config.record { usize::try_from(config.samples).unwrap_or(0) } else { 0 };
        Ok(Self {
            plant: Plant::new(config.plant.clone())?,
            gate: CommandGate::new(config.keys.robot()),
            clock: ClockSync::default(),
            rtt: DelayHistogram::default(),
            one_way_state: DelayHistogram::default(),
            one_way_cmd: DelayHistogram::default(),
            lateness: DelayHistogram::default(),
            records: Vec::with_capacity(capacity),
            net: NetworkReport {
                mode: match config.mode {
                    LoopMode::Lockstep => "lockstep".into(),
                    LoopMode::RealTime => "real_time".into(),
                },
                ..NetworkReport::default()
            },
            last_published_k: None,
            held: None,
            last_exchange: None,
            out_link,
            in_link,
            pending_telemetry: None,
            progress_at: Instant::now() + config.progress_every,
            started: Instant::now(),
            config,
            pubs,
            received,
        })
    }

    /// Checks one received command; returns it if valid, logging refusals at debug level.
    fn admit(&mut self, bytes: &[u8]) -> Option<ValidCommand> {
        match self.gate.check(bytes, self.last_published_k) {
            Ok(cmd) => Some(cmd),
            Err(rejection) => {
                match &rejection {
                    Rejection::Stale { .. } => trace!("{rejection}"),
                    _ => debug!(robot = self.config.keys.robot(), "rejected command: {rejection}"),
                }
                None
            }
        }
    }

    /// Records the delays of the exchange that `cmd` closes, `t4_ns` being when it reached the
    /// plant (after any emulated delay), Unix ns.
    fn account(&mut self, cmd: &ValidCommand, t4_ns: u64) {
        let x =
            self.clock.exchange(cmd.state_send_time_ns, cmd.recv_time_ns, cmd.send_time_ns, t4_ns);
        self.rtt.record_ns(x.rtt_ns);
        self.one_way_state.record_ns(x.one_way_state_ns);
        self.one_way_cmd.record_ns(x.one_way_cmd_ns);
        self.last_exchange = Some(x);
    }

    /// Offers the current state to the outbound emulator (or sends it at once on an ideal
    /// link) and sends whatever is due at `now` (in the emulator's unit). Returns the last `k`
    /// sent, if any.
    fn publish_state(&mut self, now: u64, tau_prev: Vec2) -> Result<Option<u64>, PlantAgentError> {
        let s = self.plant.state();
        let msg = StateSample {
            robot: self.config.keys.robot().to_owned(),
            k: s.k,
            t_s: s.t_s,
            q_rad: s.q.into(),
            qdot_rad_s: s.qdot.into(),
            tau_applied_prev_nm: tau_prev.into(),
            // Stamped when the state is produced: an emulated delay counts as network delay.
            send_time_ns: now_unix_ns(),
        };
        let sent = if self.out_link.is_ideal() {
            let k = msg.k;
            self.send_state(msg)?;
            Some(k)
        } else {
            let _ = self.out_link.push(now, msg);
            self.release_states(now)?
        };
        self.flush_telemetry()?;
        Ok(sent)
    }

    /// Publishes the telemetry of the last period, if not yet sent.
    fn flush_telemetry(&mut self) -> Result<(), PlantAgentError> {
        if let Some(msg) = self.pending_telemetry.take() {
            encode_into(&msg, &mut self.pubs.buf)?;
            self.pubs.telemetry.put(self.pubs.buf.as_slice()).wait().map_err(zerr)?;
        }
        Ok(())
    }

    /// Sends every emulated state due at `now`; returns the last `k` sent.
    fn release_states(&mut self, now: u64) -> Result<Option<u64>, PlantAgentError> {
        let mut last = None;
        while let Some(m) = self.out_link.pop_due(now) {
            last = Some(m.k);
            self.send_state(m)?;
        }
        Ok(last)
    }

    fn send_state(&mut self, msg: StateSample) -> Result<(), PlantAgentError> {
        encode_into(&msg, &mut self.pubs.buf)?;
        self.pubs.state.put(self.pubs.buf.as_slice()).wait().map_err(zerr)?;
        self.last_published_k = Some(self.last_published_k.map_or(msg.k, |p| p.max(msg.k)));
        self.net.messages_sent += 1;
        Ok(())
    }

    /// Integrates the current period with `tau_cmd` (or the safe torque), records and
    /// publishes telemetry.
    fn step(
        &mut self,
        command: Option<&ValidCommand>,
        watchdog: WatchdogState,
        lateness_us: Option<f64>,
    ) -> Result<Vec2, PlantAgentError> {
        let s = self.plant.state();
        let (tau_cmd, from_k) =
            match command.and_then(|c| c.torque_nm.map(|t| (t, c.computed_from_k))) {
                Some((t, k)) if watchdog == WatchdogState::Ok => (t, Some(k)),
                _ => {
                    self.net.safe_torque_periods += 1;
                    (self.config.safe_torque.torque(&self.config.nominal, &s.q), None)
                }
            };
        let tau_applied = saturate(&tau_cmd, self.config.plant.torque_limit_nm);
        if self.config.record {
            self.records.push(PlantRecord {
                k: s.k,
                t_s: s.t_s,
                q: s.q,
                qdot: s.qdot,
                tau_cmd_nm: tau_cmd,
                tau_applied_nm: tau_applied,
                command_from_k: from_k,
            });
        }
        self.plant.step(tau_cmd)?;
        if self.config.telemetry {
            let summary_due = (s.k + 1).is_multiple_of(1000);
            let x = self.last_exchange.take();
            let msg = PlantTelemetry {
                robot: self.config.keys.robot().to_owned(),
                k: s.k,
                t_s: s.t_s,
                tau_cmd_nm: tau_cmd.into(),
                tau_applied_nm: tau_applied.into(),
                command_from_k: from_k,
                watchdog,
                rtt_us: x.map(|x| x.rtt_ns / 1e3),
                one_way_state_us: x.map(|x| x.one_way_state_ns / 1e3),
                one_way_cmd_us: x.map(|x| x.one_way_cmd_ns / 1e3),
                clock_offset_us: x.map(|x| x.offset_ns / 1e3),
                period_lateness_us: lateness_us,
                deadline_misses: self.net.deadline_misses,
                late_commands: self.net.late_commands,
                timeouts: self.net.timeouts,
                watchdog_trips: self.net.watchdog_trips,
                rejected: self.gate.rejected(),
                rtt_summary: summary_due.then(|| self.rtt.summary()),
            };
            // Sent after the next state (see `publish_state`): off the loop's critical path.
            self.pending_telemetry = Some(msg);
        }
        if Instant::now() >= self.progress_at {
            self.progress_at += self.config.progress_every;
            let r = self.rtt.summary();
            info!(
                robot = self.config.keys.robot(),
                "t = {:.1} s / {:.1} s, rtt p50 {:.0} µs p99 {:.0} µs, rejected {}, safe-torque periods {}",
                s.t_s,
                self.config.samples as f64 * self.config.plant.control_period_s,
                r.p50_us,
                r.p99_us,
                self.gate.rejected().total(),
                self.net.safe_torque_periods
            );
        }
        Ok(tau_applied)
    }

    fn finish(mut self, interrupted: bool) -> PlantRunReport {
        let wall = self.started.elapsed().as_secs_f64();
        let steps = self.plant.state().k;
        self.net.rtt_us = self.rtt.summary();
        self.net.one_way_state_us = self.one_way_state.summary();
        self.net.one_way_cmd_us = self.one_way_cmd.summary();
        if self.config.mode == LoopMode::RealTime {
            self.net.period_lateness_us = Some(self.lateness.summary());
        }
        self.net.messages_received = self.received.load(Ordering::Relaxed);
        self.net.rejected = self.gate.rejected();
        self.net.messages_rejected = self.net.rejected.total();
        self.net.injected_drops = self.out_link.dropped() + self.in_link.dropped();
        self.net.wall_time_s = wall;
        self.net.steps_per_s = if wall > 0.0 { steps as f64 / wall } else { 0.0 };
        PlantRunReport { records: self.records, network: self.net, interrupted }
    }
}

/// Runs the plant agent on `session` until `config.samples` samples are done or `stop` is set.
///
/// Blocks the calling thread (run it on a dedicated thread from async code).
pub fn run_plant(
    session: &zenoh::Session,
    config: &PlantAgentConfig,
    stop: &AtomicBool,
) -> Result<PlantRunReport, PlantAgentError> {
    let keys = &config.keys;
    let pubs = declare_publishers(session, keys)?;
    let received = Arc::new(AtomicU64::new(0));
    let state = LoopState::new(config.clone(), pubs, received.clone())?;
    match config.mode {
        LoopMode::Lockstep => {
            let driver = Arc::new(Mutex::new(Lockstep::new(state)));
            // Busy-poll: the callback only queues; the calling thread spins on the queue.
            let (tx, commands) = std::sync::mpsc::sync_channel::<(Vec<u8>, u64)>(COMMAND_QUEUE);
            let sub = {
                let driver = driver.clone();
                let busy_poll = config.busy_poll;
                session
                    .declare_subscriber(keys.command())
                    .callback(move |sample| {
                        let arrival = now_unix_ns();
                        received.fetch_add(1, Ordering::Relaxed);
                        if busy_poll {
                            let _ =
                                tx.try_send((sample.payload().to_bytes().into_owned(), arrival));
                        } else if let Ok(mut d) = driver.lock() {
                            d.on_command(&sample.payload().to_bytes(), arrival);
                        }
                    })
                    .wait()
                    .map_err(zerr)?
            };
            let _announced = announce(session, config)?;
            let matching = || driver.lock().ok().and_then(|d| d.matching()).unwrap_or(false);
            if !wait_for_controller(session, config, &matching, stop)? {
                if stop.load(Ordering::Relaxed) {
                    return Ok(take_state(&driver)?.finish(true));
                }
                return Err(PlantAgentError::NoController {
                    robot: keys.robot().to_owned(),
                    waited: config.wait_for_controller,
                });
            }
            info!(
                robot = keys.robot(),
                mode = ?config.mode,
                samples = config.samples,
                busy_poll = config.busy_poll,
                "plant running"
            );
            let commands = config.busy_poll.then_some(&commands);
            let interrupted = run_lockstep(&driver, config, commands, stop)?;
            drop(sub);
            let mut state = take_state(&driver)?;
            state.flush_telemetry()?;
            Ok(state.finish(interrupted))
        }
        LoopMode::RealTime => {
            let (tx, commands): (SyncSender<(Vec<u8>, u64)>, _) =
                std::sync::mpsc::sync_channel(COMMAND_QUEUE);
            let _sub = session
                .declare_subscriber(keys.command())
                .callback(move |sample| {
                    let arrival = now_unix_ns();
                    received.fetch_add(1, Ordering::Relaxed);
                    let _ = tx.try_send((sample.payload().to_bytes().into_owned(), arrival));
                })
                .wait()
                .map_err(zerr)?;
            let _announced = announce(session, config)?;
            let mut state = state;
            let matching = || state.pubs.state.matching_status().wait().is_ok_and(|m| m.matching());
            if !wait_for_controller(session, config, &matching, stop)?
                && !stop.load(Ordering::Relaxed)
            {
                warn!(robot = keys.robot(), "no controller yet; starting with the safe torque");
            }
            info!(robot = keys.robot(), mode = ?config.mode, samples = config.samples, "plant running");
            let interrupted =
                stop.load(Ordering::Relaxed) || run_real_time(&mut state, &commands, stop)?;
            state.flush_telemetry()?;
            Ok(state.finish(interrupted))
        }
    }
}

/// The plant's liveliness token and run-description queryable, declared once its command
/// subscription exists (a controller that sees them can send commands right away).
fn announce(
    session: &zenoh::Session,
    config: &PlantAgentConfig,
) -> Result<(zenoh::liveliness::LivelinessToken, zenoh::query::Queryable<()>), PlantAgentError> {
    let keys = &config.keys;
    let token =
        session.liveliness().declare_token(keys.alive(AgentKind::Plant)).wait().map_err(zerr)?;
    let info = declare_info_queryable(session, keys.info(AgentKind::Plant), &run_info(config))
        .map_err(PlantAgentError::Zenoh)?;
    Ok((token, info))
}

fn take_state(driver: &Mutex<Lockstep>) -> Result<LoopState, PlantAgentError> {
    driver
        .lock()
        .ok()
        .and_then(|mut d| d.state.take())
        .ok_or_else(|| PlantAgentError::Zenoh("the lockstep state was lost".into()))
}

/// The lockstep loop, driven by command arrivals: zenoh's receive callback closes the current
/// sample with the command that answers it, integrates, and publishes the next state, so the
/// loop costs no thread wake-up beyond zenoh's own. A monitor (the calling thread) applies the
/// safe torque when a command is overdue.
struct Lockstep {
    state: Option<LoopState>,
    /// The state sample whose command we wait for.
    awaiting: Option<u64>,
    tick: u64,
    tau_prev: Vec2,
    done: bool,
    error: Option<PlantAgentError>,
}

impl Lockstep {
    fn new(state: LoopState) -> Self {
        Self {
            state: Some(state),
            awaiting: None,
            tick: 0,
            tau_prev: Vec2::zeros(),
            done: false,
            error: None,
        }
    }

    fn matching(&self) -> Option<bool> {
        let st = self.state.as_ref()?;
        st.pubs.state.matching_status().wait().ok().map(|m| m.matching())
    }

    fn fail(&mut self, e: PlantAgentError) {
        self.error = Some(e);
        self.done = true;
    }

    /// Integrates the current sample with the command that answered it (or none), and moves
    /// to the next one.
    fn close_tick(
        &mut self,
        cmd: Option<(ValidCommand, u64)>,
        timed_out: bool,
    ) -> Result<(), PlantAgentError> {
        let Some(st) = self.state.as_mut() else { return Ok(()) };
        let k = self.tick;
        if let Some((c, arrival)) = cmd {
            st.account(&c, arrival);
            if c.torque_nm.is_some() {
                if st.in_link.is_ideal() {
                    st.held = Some(c);
                } else {
                    let _ = st.in_link.push(k, c);
                }
            }
        }
        while let Some(c) = st.in_link.pop_due(k) {
            st.held = Some(c);
        }
        let held = if timed_out { None } else { st.held };
        self.tau_prev = st.step(held.as_ref(), WatchdogState::Ok, None)?;
        self.tick += 1;
        Ok(())
    }

    /// Publishes states until one is actually sent (and awaits its command) or the run ends.
    fn open_tick(&mut self) -> Result<(), PlantAgentError> {
        loop {
            let Some(st) = self.state.as_mut() else { return Ok(()) };
            if self.tick >= st.config.samples {
                self.done = true;
                self.awaiting = None;
                return Ok(());
            }
            match st.publish_state(self.tick, self.tau_prev)? {
                Some(k) => {
                    self.awaiting = Some(k);
                    return Ok(());
                }
                // Nothing sent this sample (emulated delay or loss): nothing to wait for.
                None => self.close_tick(None, false)?,
            }
        }
    }

    fn on_command(&mut self, bytes: &[u8], arrival: u64) {
        if self.done {
            return;
        }
        let Some(st) = self.state.as_mut() else { return };
        let Some(cmd) = st.admit(bytes) else { return };
        if Some(cmd.k) != self.awaiting {
            return;
        }
        self.awaiting = None;
        if let Err(e) = self.close_tick(Some((cmd, arrival)), false).and_then(|()| self.open_tick())
        {
            self.fail(e);
        }
    }

    fn on_timeout(&mut self) {
        let Some(st) = self.state.as_mut() else { return };
        st.net.timeouts += 1;
        warn!(
            robot = st.config.keys.robot(),
            k = self.tick,
            "no command within {:?}: safe torque",
            st.config.lockstep_timeout
        );
        self.awaiting = None;
        if let Err(e) = self.close_tick(None, true).and_then(|()| self.open_tick()) {
            self.fail(e);
        }
    }
}

/// Starts the lockstep loop and watches it: applies the safe torque when a command is overdue,
/// stops on `stop`. With `commands` (busy-poll), the calling thread also spins on that queue and
/// feeds the loop itself. Returns whether it was interrupted.
fn run_lockstep(
    driver: &Mutex<Lockstep>,
    config: &PlantAgentConfig,
    commands: Option<&Receiver<(Vec<u8>, u64)>>,
    stop: &AtomicBool,
) -> Result<bool, PlantAgentError> {
    let lock = || {
        driver.lock().map_err(|_| PlantAgentError::Zenoh("the lockstep state was poisoned".into()))
    };
    {
        let mut d = lock()?;
        if let Err(e) = d.open_tick() {
            d.fail(e);
        }
    }
    // The monitor checks progress at a fraction of the timeout (a timeout fires within
    // [timeout, 1.1 × timeout]).
    let check =
        (config.lockstep_timeout / 10).clamp(Duration::from_micros(500), Duration::from_millis(20));
    let mut last = (u64::MAX, Instant::now());
    let mut next_check = Instant::now() + check;
    loop {
        match commands {
            None => std::thread::sleep(check),
            Some(commands) => match commands.try_recv() {
                Ok((bytes, arrival)) => {
                    lock()?.on_command(&bytes, arrival);
                    continue;
                }
                Err(_) if Instant::now() < next_check => {
                    std::hint::spin_loop();
                    continue;
                }
                Err(_) => next_check = Instant::now() + check,
            },
        }
        let mut d = lock()?;
        if d.done {
            return match d.error.take() {
                Some(e) => Err(e),
                None => Ok(false),
            };
        }
        if stop.load(Ordering::Relaxed) {
            d.done = true;
            return Ok(true);
        }
        if d.tick != last.0 {
            last = (d.tick, Instant::now());
        } else if last.1.elapsed() >= config.lockstep_timeout {
            d.on_timeout();
            last = (d.tick, Instant::now());
        }
    }
}

/// Waits for `deadline` with the configured timing, sending emulated states as they fall due.
fn wait_until(
    state: &mut LoopState,
    deadline: Instant,
    origin: Instant,
) -> Result<(), PlantAgentError> {
    let (timing, margin) = (state.config.timing, state.config.spin_margin);
    loop {
        let now = Instant::now();
        if now >= deadline {
            return Ok(());
        }
        let mut until = deadline;
        if let Some(due_ns) = state.out_link.next_due() {
            let due = origin + Duration::from_nanos(due_ns);
            if due <= now {
                let now_ns = nanos_since(origin);
                state.release_states(now_ns)?;
                continue;
            }
            until = until.min(due);
        }
        let left = until - now;
        match timing {
            Timing::Sleep => std::thread::sleep(left),
            Timing::Hybrid if left > margin => std::thread::sleep(left - margin),
            Timing::Hybrid | Timing::Spin => std::hint::spin_loop(),
        }
    }
}

fn nanos_since(origin: Instant) -> u64 {
    u64::try_from(origin.elapsed().as_nanos()).unwrap_or(u64::MAX)
}

fn run_real_time(
    state: &mut LoopState,
    commands: &Receiver<(Vec<u8>, u64)>,
    stop: &AtomicBool,
) -> Result<bool, PlantAgentError> {
    let config = state.config.clone();
    let period = config.period();
    let watchdog_ns = u64::try_from(config.watchdog_timeout.as_nanos()).unwrap_or(u64::MAX);
    let tolerance = config.deadline_tolerance;
    // Emulator time: ns since `origin`; arrival stamps are Unix ns, so keep both origins.
    let origin = Instant::now();
    let origin_unix_ns = now_unix_ns();
    let start = origin + Duration::from_millis(1);
    let mut watchdog = Watchdog::new(watchdog_ns, 0);
    // Tick 0: the initial state.
    wait_until(state, start, origin)?;
    let mut tau_prev = Vec2::zeros();
    state.publish_state(nanos_since(origin), tau_prev)?;
    for k in 0..config.samples {
        // Tick k + 1 closes period k.
        let deadline = start + period.mul_f64((k + 1) as f64);
        wait_until(state, deadline, origin)?;
        if stop.load(Ordering::Relaxed) {
            return Ok(true);
        }
        let late = Instant::now().saturating_duration_since(deadline);
        state.lateness.record_ns(late.as_nanos() as f64);
        if late > tolerance {
            state.net.deadline_misses += 1;
        }
        let now = nanos_since(origin);
        // Every command that arrived during the period that just ended.
        while let Ok((bytes, arrival)) = commands.try_recv() {
            let Some(cmd) = state.admit(&bytes) else { continue };
            if state.in_link.is_ideal() {
                state.account(&cmd, arrival);
                if watchdog.feed(now) == Some(WatchdogEvent::Recovered) {
                    info!(robot = config.keys.robot(), k, "commands are back: watchdog recovered");
                }
                if cmd.torque_nm.is_some() {
                    state.held = Some(cmd);
                }
            } else {
                let _ = state.in_link.push(arrival.saturating_sub(origin_unix_ns), cmd);
            }
        }
        let released_ns = now_unix_ns();
        while let Some(cmd) = state.in_link.pop_due(now) {
            state.account(&cmd, released_ns);
            if watchdog.feed(now) == Some(WatchdogEvent::Recovered) {
                info!(robot = config.keys.robot(), k, "commands are back: watchdog recovered");
            }
            if cmd.torque_nm.is_some()
                && state.held.is_none_or(|h| cmd.computed_from_k >= h.computed_from_k)
            {
                state.held = Some(cmd);
            }
        }
        // The command for period k answers state k; anything older is late (held).
        if state.held.is_some_and(|h| h.k != k) {
            state.net.late_commands += 1;
        }
        if watchdog.check(now) == Some(WatchdogEvent::Tripped) {
            state.net.watchdog_trips += 1;
            warn!(
                robot = config.keys.robot(),
                k,
                "no valid command for {:?}: watchdog tripped, safe torque",
                config.watchdog_timeout
            );
        }
        let held = state.held;
        let lateness_us = late.as_secs_f64() * 1e6;
        tau_prev = state.step(held.as_ref(), watchdog.state(), Some(lateness_us))?;
        if k + 1 < config.samples {
            state.publish_state(now, tau_prev)?;
        }
    }
    Ok(false)
}
#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clock_sync_recovers_a_fixed_offset() {
        let mut c = ClockSync::default();
        // Controller clock ahead by 5 ms; 40 µs each way, 10 µs processing; one slow exchange.
        let offset = 5_000_000u64;
        let mut last = None;
        for i in 0..100u64 {
            let t1 = i * 1_000_000;
            let extra = if i == 50 { 400_000 } else { 0 };
            let t2 = t1 + 40_000 + extra + offset;
            let t3 = t2 + 10_000;
            let t4 = t3 - offset + 40_000;
            last = Some(c.exchange(t1, t2, t3, t4));
        }
        let x = last.unwrap();
        assert!((x.offset_ns - offset as f64).abs() < 1.0);
        assert!((x.rtt_ns - 80_000.0).abs() < 1.0);
        assert!((x.one_way_state_ns - 40_000.0).abs() < 1.0);
        assert!((x.one_way_cmd_ns - 40_000.0).abs() < 1.0);
    }

    #[test]
    fn delay_histogram_percentiles() {
        let mut h = DelayHistogram::default();
        for us in 1..=1000 {
            h.record_ns(us as f64 * 1e3);
        }
        let s = h.summary();
        assert_eq!(s.count, 1000);
        assert!((s.p50_us - 500.0).abs() < 1.0, "{s:?}");
        assert!((s.p99_us - 990.0).abs() < 1.5, "{s:?}");
        assert!((s.max_us - 1000.0).abs() < 1.0, "{s:?}");
    }
}
