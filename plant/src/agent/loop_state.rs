//! The loop state both modes share: the plant core, the command gate, the emulated links, the
//! delay statistics, and what one sample does (admit a command, integrate, publish state and
//! telemetry, record).

use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use slidewire_protocol::inject::{LinkEmulator, LinkSpec, TraceReplay, stream_seed};
use slidewire_protocol::session::{
    TelemetryQueue, TelemetryThread, declare_loop_publisher, declare_telemetry_publisher,
    now_unix_ns, put_tagged,
};
use slidewire_protocol::throttle::Throttle;
use slidewire_protocol::{
    AuthKey, EndReason, Keys, LoopMode, PlantTelemetry, RunEnd, Sealer, StateSample, WatchdogState,
    encode, encode_into, id_hex, keys::controller_id_of,
};
use tracing::{debug, info, trace, warn};
use zenoh::handlers::FifoChannelHandler;
use zenoh::sample::{Sample, SampleKind};

use super::clock::{ClockSync, Exchange};
use super::delay::DelayHistogram;
use super::report::{NetworkReport, PlantRecord, PlantRunReport, RecordSink};
use super::{PlantAgentConfig, PlantAgentError, zerr};
use crate::supervisor::{CommandGate, Rejection, ValidCommand};
use crate::{Plant, Vec2, saturate};

/// The plant's publishers and its encode buffer.
pub(super) struct Publishers {
    pub(super) state: zenoh::pubsub::Publisher<'static>,
    /// The same key batched, for a state that another of the same tick follows (a lab's pacing
    /// thread sends its robots' states in a burst, and one robot's outbound emulator may release
    /// several in a tick; the burst's last, express, takes every earlier one out in its batch).
    /// Declared for an express real-time loop only: `None` where `state` is batched already,
    /// and in lockstep, where a state is never followed.
    pub(super) state_followed: Option<zenoh::pubsub::Publisher<'static>>,
    pub(super) telemetry: TelemetryQueue,
    pub(super) buf: Vec<u8>,
    /// The robot's key on the state key, if it has one.
    pub(super) state_sealer: Option<Sealer>,
}

pub(super) fn declare_publishers(
    session: &zenoh::Session,
    keys: &Keys,
    auth: Option<&AuthKey>,
    (express, bursts): (bool, bool),
    shared: Option<&TelemetryThread>,
) -> Result<Publishers, PlantAgentError> {
    let state =
        declare_loop_publisher(session, keys.state(), express).map_err(PlantAgentError::Zenoh)?;
    let state_followed = if express && bursts {
        Some(declare_loop_publisher(session, keys.state(), false).map_err(PlantAgentError::Zenoh)?)
    } else {
        None
    };
    let publisher = declare_telemetry_publisher(session, keys.plant_telemetry())
        .map_err(PlantAgentError::Zenoh)?;
    let telemetry = TelemetryQueue::on(shared, "plant", publisher, auth).map_err(zerr)?;
    let state_sealer = auth.map(|k| Sealer::new(k.clone(), keys.state()));
    Ok(Publishers { state, state_followed, telemetry, buf: Vec::with_capacity(256), state_sealer })
}

/// A period integrated, its telemetry not yet told.
pub(super) struct Integrated {
    pub(super) record: PlantRecord,
    pub(super) watchdog: WatchdogState,
}

/// The controllers' liveliness tokens, as the plant follows them.
pub(super) type ControllerTokens = zenoh::pubsub::Subscriber<FifoChannelHandler<Sample>>;

/// The loop state shared by both modes.
pub(super) struct LoopState {
    pub(super) config: PlantAgentConfig,
    pub(super) pubs: Publishers,
    pub(super) received: Arc<AtomicU64>,
    /// This run's id (a fresh one at every plant start).
    pub(super) run_id: u64,
    /// Liveliness of every controller of this robot: the bound one leaving unbinds it.
    pub(super) controllers: ControllerTokens,
    /// The command queue's drop count, for the telemetry.
    pub(super) queue_drops: Arc<AtomicU64>,
    pub(super) plant: Box<dyn Plant>,
    pub(super) gate: CommandGate,
    pub(super) clock: ClockSync,
    pub(super) rtt: DelayHistogram,
    pub(super) one_way_state: DelayHistogram,
    pub(super) one_way_cmd: DelayHistogram,
    pub(super) lateness: DelayHistogram,
    pub(super) records: Vec<PlantRecord>,
    pub(super) net: NetworkReport,
    pub(super) last_published_k: Option<u64>,
    pub(super) held: Option<ValidCommand>,
    pub(super) last_exchange: Option<Exchange>,
    pub(super) out_link: LinkEmulator<StateSample>,
    pub(super) in_link: LinkEmulator<ValidCommand>,
    /// Lockstep: the delay trace replayed on the command direction, if any.
    pub(super) in_replay: Option<TraceReplay<ValidCommand>>,
    pub(super) progress_at: Instant,
    pub(super) started: Instant,
    /// When the loop closed its last sample (lockstep), if it has: the run's wall time ends
    /// there, not when a watching thread noticed (up to a check period later).
    pub(super) ended: Option<Instant>,
    /// When the `foreign_controller` count was last logged.
    foreign_told: Throttle,
    /// When the count of other refusals (but stale ones) was last logged as a warning.
    refused_told: Throttle,
    /// Where every sample goes as it happens, if anywhere.
    pub(super) sink: Option<Box<dyn RecordSink>>,
}

impl LoopState {
    pub(super) fn new(
        config: PlantAgentConfig,
        pubs: Publishers,
        received: Arc<AtomicU64>,
        run_id: u64,
        controllers: ControllerTokens,
        queue_drops: Arc<AtomicU64>,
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
        let in_replay = config.inject_in_trace.clone().map(TraceReplay::new);
        // Preallocate a 10 s run at most; longer ones grow as they go.
        const PREALLOCATED_RECORDS: u64 = 10_000;
        let capacity = if config.record { config.samples.min(PREALLOCATED_RECORDS) } else { 0 };
        let capacity = usize::try_from(capacity).unwrap_or(0);
        Ok(Self {
            plant: config.model.build(&config.plant)?,
            gate: match &config.auth {
                Some(key) => CommandGate::new(config.keys.robot(), run_id)
                    .authenticated(Sealer::new(key.clone(), config.keys.command())),
                None => CommandGate::new(config.keys.robot(), run_id),
            },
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
            in_replay,
            progress_at: Instant::now() + config.progress_every,
            started: Instant::now(),
            ended: None,
            config,
            pubs,
            received,
            run_id,
            controllers,
            queue_drops,
            foreign_told: Throttle::default(),
            refused_told: Throttle::default(),
            sink: None,
        })
    }

    /// Checks one received command (`tag`: its attachment); returns it if valid, logging
    /// refusals (rate-limited warnings, but stale ones).
    pub(super) fn admit(&mut self, bytes: &[u8], tag: Option<&[u8]>) -> Option<ValidCommand> {
        let was_bound = self.gate.bound();
        match self.gate.check_tagged(bytes, tag, self.last_published_k) {
            Ok(cmd) => {
                if was_bound.is_none() && self.gate.bound().is_some() {
                    info!(
                        robot = self.config.keys.robot(),
                        k = cmd.k,
                        "bound to controller {}",
                        id_hex(cmd.controller_id)
                    );
                }
                Some(cmd)
            }
            Err(rejection) => {
                match &rejection {
                    Rejection::Stale { .. } => trace!("{rejection}"),
                    // A second controller, or an intruder: loud, but not once per sample.
                    Rejection::Foreign { .. } => {
                        let n = self.gate.rejected().foreign_controller;
                        if self.foreign_told.due(n) {
                            warn!(
                                robot = self.config.keys.robot(),
                                "refused {n} command(s) so far: {rejection} (a second controller for this robot, or an intruder)"
                            );
                        }
                    }
                    // Garbage, another version, another robot or run, an implausible torque, a
                    // state never published: visible at the default level, rate-limited.
                    _ => {
                        let r = self.gate.rejected();
                        let n = r.total() - r.stale - r.foreign_controller;
                        if self.refused_told.due(n) {
                            warn!(
                                robot = self.config.keys.robot(),
                                "refused {n} command(s) so far (not counting stale or foreign ones): {rejection} (a misconfigured agent, a law computing garbage, or an intruder; counted in `rejected` of the plant's telemetry)"
                            );
                        } else {
                            debug!(
                                robot = self.config.keys.robot(),
                                "rejected command: {rejection}"
                            );
                        }
                    }
                }
                None
            }
        }
    }

    /// Follows the controllers' liveliness: the bound controller's token vanishing unbinds
    /// it. Returns whether it did.
    pub(super) fn watch_controllers(&mut self) -> bool {
        let mut unbound = false;
        while let Ok(Some(s)) = self.controllers.try_recv() {
            let Some(id) = controller_id_of(s.key_expr().as_str()) else { continue };
            match s.kind() {
                SampleKind::Put => {
                    debug!(robot = self.config.keys.robot(), "controller {} is alive", id_hex(id))
                }
                SampleKind::Delete if self.gate.bound() == Some(id) => {
                    unbound |= self.unbind("its liveliness token vanished");
                }
                SampleKind::Delete => {
                    info!(robot = self.config.keys.robot(), "controller {} left", id_hex(id));
                }
            }
        }
        unbound
    }

    /// Forgets the bound controller (it is gone, for `why`); returns whether one was bound.
    pub(super) fn unbind(&mut self, why: &str) -> bool {
        let Some(id) = self.gate.unbind() else { return false };
        self.net.unbindings += 1;
        warn!(
            robot = self.config.keys.robot(),
            k = self.plant.state().k,
            "controller {} is gone ({why}): unbound; the next controller to answer takes over",
            id_hex(id)
        );
        true
    }

    /// Records the delays of the exchange that `cmd` closes, `t4_ns` being when it reached the
    /// plant (after any emulated delay), Unix ns.
    pub(super) fn account(&mut self, cmd: &ValidCommand, t4_ns: u64) {
        let x =
            self.clock.exchange(cmd.state_send_time_ns, cmd.recv_time_ns, cmd.send_time_ns, t4_ns);
        self.rtt.record_ns(x.rtt_ns);
        self.one_way_state.record_ns(x.one_way_state_ns);
        self.one_way_cmd.record_ns(x.one_way_cmd_ns);
        self.last_exchange = Some(x);
    }

    /// Lockstep: hands `cmd` (the command that answered state `k`, if any) to the command
    /// direction and returns what the actuator holds over period `k`. On an ideal link the
    /// command is held at once; through the emulator, every command due at `k` arrives and the
    /// newest (highest `computed_from_k`) is held, as in real time (jitter can deliver an older
    /// command after a newer one: it is not applied); a replayed trace applies the command of
    /// the state it names. The offline loop (`slidewire::offline::CommandPath`) does the same.
    pub(super) fn deliver_lockstep(
        &mut self,
        k: u64,
        cmd: Option<ValidCommand>,
    ) -> Option<ValidCommand> {
        if let Some(replay) = self.in_replay.as_mut() {
            if let Some(c) = cmd.filter(|c| c.torque_nm.is_some()) {
                replay.offer(c.computed_from_k, c);
            }
            return replay.applied(k).copied();
        }
        if let Some(c) = cmd.filter(|c| c.torque_nm.is_some()) {
            if self.in_link.is_ideal() {
                self.held = Some(c);
            } else {
                let _ = self.in_link.push(k, c);
            }
        }
        while let Some(c) = self.in_link.pop_due(k) {
            if self.held.is_none_or(|h| c.computed_from_k >= h.computed_from_k) {
                self.held = Some(c);
            }
        }
        self.held
    }

    /// Offers the current state to the outbound emulator (or sends it at once on an ideal
    /// link) and sends whatever is due at `now` (in the emulator's unit). Returns the last `k`
    /// sent, if any.
    pub(super) fn publish_state(
        &mut self,
        now: u64,
        tau_prev: Vec2,
    ) -> Result<Option<u64>, PlantAgentError> {
        let msg = self.current_state(tau_prev);
        self.offer_state(now, msg)
    }

    /// The message of the current state, stamped now (its production: an emulated delay, or a
    /// wait before it is sent, counts as network delay).
    pub(super) fn current_state(&self, tau_prev: Vec2) -> StateSample {
        let s = self.plant.state();
        StateSample {
            robot: self.config.keys.robot().to_owned(),
            run_id: self.run_id,
            k: s.k,
            t_s: s.t_s,
            q_rad: s.q.into(),
            qdot_rad_s: s.qdot.into(),
            tau_applied_prev_nm: tau_prev.into(),
            bound_controller: self.gate.bound().unwrap_or(0),
            send_time_ns: now_unix_ns(),
        }
    }

    /// Offers `msg` to the outbound emulator (or sends it at once on an ideal link) and sends
    /// whatever is due at `now`; returns the last `k` sent, if any.
    pub(super) fn offer_state(
        &mut self,
        now: u64,
        msg: StateSample,
    ) -> Result<Option<u64>, PlantAgentError> {
        if self.out_link.is_ideal() {
            let k = msg.k;
            self.send_state(msg)?;
            return Ok(Some(k));
        }
        self.admit_state(now, msg);
        self.release_states(now)
    }

    /// Offers `msg` to the outbound emulator (or, on an ideal link, takes it as due at once)
    /// and appends to `due` every state due at `now`, for the caller to send in order (with
    /// [`Self::send_state_followed`]).
    pub(super) fn stage_state(&mut self, now: u64, msg: StateSample, due: &mut Vec<StateSample>) {
        if self.out_link.is_ideal() {
            due.push(msg);
            return;
        }
        self.admit_state(now, msg);
        while let Some(m) = self.out_link.pop_due(now) {
            due.push(m);
        }
    }

    /// Pushes `msg` into the outbound emulator, counting it not sent if the link drops it.
    fn admit_state(&mut self, now: u64, msg: StateSample) {
        let k = msg.k;
        if self.out_link.push(now, msg) == slidewire_protocol::inject::Admission::Dropped {
            self.gate.not_sent(k);
        }
    }

    /// Sends every emulated state due at `now`; returns the last `k` sent.
    pub(super) fn release_states(&mut self, now: u64) -> Result<Option<u64>, PlantAgentError> {
        let mut last = None;
        while let Some(m) = self.out_link.pop_due(now) {
            last = Some(m.k);
            self.send_state(m)?;
        }
        Ok(last)
    }

    pub(super) fn send_state(&mut self, msg: StateSample) -> Result<(), PlantAgentError> {
        self.send_state_followed(msg, false)
    }

    /// Sends `msg`; `followed`: another state of this session follows at once (the same
    /// tick's burst), so this one may wait in zenoh's batch for it (see
    /// [`Publishers::state_followed`]). The burst's last must be sent with `followed` false.
    pub(super) fn send_state_followed(
        &mut self,
        msg: StateSample,
        followed: bool,
    ) -> Result<(), PlantAgentError> {
        encode_into(&msg, &mut self.pubs.buf)?;
        let publisher = match &self.pubs.state_followed {
            Some(p) if followed => p,
            _ => &self.pubs.state,
        };
        put_tagged(publisher, self.pubs.buf.as_slice(), self.pubs.state_sealer.as_ref())
            .map_err(zerr)?;
        match self.last_published_k {
            // A state sent again (lockstep, for a controller taking over): not a new state.
            Some(p) if p == msg.k => self.net.states_republished += 1,
            _ => self.net.messages_sent += 1,
        }
        self.last_published_k = Some(self.last_published_k.map_or(msg.k, |p| p.max(msg.k)));
        self.gate.sent(msg.k);
        Ok(())
    }

    /// Integrates the current period with `tau_cmd` (or the safe torque), records and
    /// publishes telemetry.
    pub(super) fn step(
        &mut self,
        command: Option<&ValidCommand>,
        watchdog: WatchdogState,
        lateness_us: Option<f64>,
    ) -> Result<Vec2, PlantAgentError> {
        let done = self.integrate(command, watchdog)?;
        self.tell(&done, lateness_us)?;
        Ok(done.record.tau_applied_nm)
    }

    /// Integrates the current period with the command's torque (or the safe torque) and
    /// records the sample (the report's records, the sink): what a period must do before the
    /// next state can be sent. Its telemetry is [`Self::tell`]'s.
    pub(super) fn integrate(
        &mut self,
        command: Option<&ValidCommand>,
        watchdog: WatchdogState,
    ) -> Result<Integrated, PlantAgentError> {
        let s = self.plant.state();
        let (tau_cmd, from_k, from_controller) = match command
            .and_then(|c| c.torque_nm.map(|t| (t, c.computed_from_k, c.controller_id)))
        {
            Some((t, k, id)) if watchdog == WatchdogState::Ok => (t, Some(k), Some(id)),
            _ => {
                self.net.safe_torque_periods += 1;
                (self.config.safe_torque_at(&s.q), None, None)
            }
        };
        let tau_applied = saturate(&tau_cmd, self.config.plant.torque_limit_nm);
        let record = PlantRecord {
            k: s.k,
            t_s: s.t_s,
            q: s.q,
            qdot: s.qdot,
            tau_cmd_nm: tau_cmd,
            tau_applied_nm: tau_applied,
            command_from_k: from_k,
            command_from_controller: from_controller,
        };
        if let Some(sink) = self.sink.as_mut() {
            sink.record(&record);
        }
        if self.config.record {
            self.records.push(record);
        }
        self.plant.step(tau_applied)?;
        Ok(Integrated { record, watchdog })
    }

    /// Publishes the telemetry of the period [`Self::integrate`] ran (through the telemetry
    /// thread: never in front of the next state) and logs progress.
    pub(super) fn tell(
        &mut self,
        done: &Integrated,
        lateness_us: Option<f64>,
    ) -> Result<(), PlantAgentError> {
        let r = &done.record;
        if self.config.telemetry {
            let summary_due = (r.k + 1).is_multiple_of(1000);
            let x = self.last_exchange.take();
            let msg = PlantTelemetry {
                robot: self.config.keys.robot().to_owned(),
                run_id: self.run_id,
                k: r.k,
                t_s: r.t_s,
                tau_cmd_nm: r.tau_cmd_nm.into(),
                tau_applied_nm: r.tau_applied_nm.into(),
                command_from_k: r.command_from_k,
                watchdog: done.watchdog,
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
                bound_controller: self.gate.bound().unwrap_or(0),
                commands_missed: self.gate.commands_missed(),
                command_queue_drops: self.queue_drops.load(Ordering::Relaxed),
                rtt_summary: summary_due.then(|| self.rtt.summary()),
            };
            self.pubs.telemetry.send(encode(&msg)?);
        }
        if Instant::now() >= self.progress_at {
            self.progress_at += self.config.progress_every;
            let r = self.rtt.summary();
            info!(
                robot = self.config.keys.robot(),
                "t = {:.1} s / {:.1} s, rtt p50 {:.0} µs p99 {:.0} µs, rejected {}, safe-torque periods {}",
                done.record.t_s,
                self.config.samples as f64 * self.config.plant.control_period_s,
                r.p50_us,
                r.p99_us,
                self.gate.rejected().total(),
                self.net.safe_torque_periods
            );
        }
        Ok(())
    }

    /// Starts the loop's clock (the report's wall time and steps/s count from here, not from
    /// the start-up handshake).
    pub(super) fn start_clock(&mut self) {
        self.started = Instant::now();
        self.ended = None;
        self.progress_at = self.started + self.config.progress_every;
    }

    /// The loop is over (its last sample closed, or it failed): the wall time ends now.
    pub(super) fn mark_end(&mut self) {
        self.ended.get_or_insert_with(Instant::now);
    }

    /// Publishes the telemetry still queued, then the run's end ([`RunEnd`], why: `reason`), and
    /// sums the run up; `command_queue_drops`: commands the hand-off queue dropped.
    pub(super) fn finish(mut self, reason: EndReason, command_queue_drops: u64) -> PlantRunReport {
        let wall =
            self.ended.unwrap_or_else(Instant::now).duration_since(self.started).as_secs_f64();
        let steps = self.plant.state().k;
        let end = RunEnd {
            robot: self.config.keys.robot().to_owned(),
            run_id: self.run_id,
            states: self.last_published_k.map_or(0, |k| k + 1),
            samples: steps,
            reason,
        };
        self.net.telemetry = match encode(&end) {
            Ok(bytes) => {
                let (counts, told) = self.pubs.telemetry.finish_with(bytes);
                if !told {
                    warn!(
                        robot = self.config.keys.robot(),
                        "the run's end could not be published: a dashboard will count its unrun tail as lost"
                    );
                }
                counts
            }
            Err(e) => {
                warn!("the run's end could not be encoded: {e}");
                self.pubs.telemetry.finish()
            }
        };
        self.net.command_queue_drops = command_queue_drops;
        self.net.rtt_us = self.rtt.summary();
        self.net.one_way_state_us = self.one_way_state.summary();
        self.net.one_way_cmd_us = self.one_way_cmd.summary();
        if self.config.mode == LoopMode::RealTime {
            self.net.period_lateness_us = Some(self.lateness.summary());
        }
        self.net.messages_received = self.received.load(Ordering::Relaxed);
        self.net.rejected = self.gate.rejected();
        self.net.run_id = id_hex(self.run_id);
        self.net.last_state_k = self.last_published_k;
        // States still in the emulated link were never sent: no command was due for them.
        while let Some(m) = self.out_link.pop_due(u64::MAX) {
            self.gate.not_sent(m.k);
        }
        self.net.commands_missed = self.gate.close().lost;
        self.net.controller_bindings = self.gate.bindings();
        self.net.bound_controller = self.gate.bound().map(id_hex);
        self.net.messages_rejected = self.net.rejected.total();
        self.net.injected_drops = self.out_link.dropped() + self.in_link.dropped();
        self.net.samples_run = steps;
        self.net.wall_time_s = wall;
        self.net.steps_per_s = if wall > 0.0 { steps as f64 / wall } else { 0.0 };
        let interrupted = reason == EndReason::Interrupted;
        PlantRunReport { records: self.records, network: self.net, interrupted }
    }
}
