//! The receive path: check a state, step the law, answer with a command and telemetry. A pure
//! state machine beside the plant's `CommandGate`: bytes and times in, commands and telemetry
//! out through an [`Outbox`] (the agent's Zenoh publishers, or a test's record); its roles,
//! takeovers and the lockstep republish and resend are unit-tested below.
//!
//! Every state passes, in order: decoding and the robot of the body; the run (a state of
//! another run than the confirmed one waits, bounded, until the main thread has confirmed the
//! new run with the plant's run description, see [`Responder::start_run`]); plausibility
//! ([`check_state`]); and order (`k` after the last one answered in this run: a repeated `k`
//! gets the same command again without stepping the law, an older one is refused; a state that
//! never came is counted in `states_missed`, once the run has moved a window past it or ended:
//! [`Sequence`]).
//!
//! Roles: the active controller publishes commands and telemetry; a standby steps its law
//! with every state (its memory, b̂ and ζ, stays warm) and publishes nothing. Each state says
//! which controller the plant is bound to ([`StateSample::bound_controller`]):
//! - bound to us: active;
//! - bound to another: standby (a second controller for one robot, or a returning primary,
//!   stands by instead of fighting);
//!
//! A standby's memory (b̂, ζ) is the active controller's: it keeps the states it stepped for
//! the last [`HISTORY`] samples, and when the active controller's telemetry for one of them
//! reports estimates other than those it used there, it [adopts](Controller::adopt) them and
//! steps the states since again ([`Responder::on_peer_telemetry`]). Its shadow command, the one
//! it sends at a takeover, is then the active controller's own to the bit (a standby that
//! joined mid-run would otherwise integrate its estimates from its own later start).
//!
//! - bound to nobody: an active controller answers. A standby takes over at once when the
//!   plant released the controller it followed (a state says nobody is bound after one said
//!   that controller was), or when that controller's liveliness token vanished
//!   ([`Responder::bound_controller_left`]); a standby that never saw anyone bound (started
//!   alone) takes over after `takeover_after` such states in a row.

use std::collections::VecDeque;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Instant;

use slidewire_plant::integrator::JointState;
use slidewire_protocol::inject::LinkEmulator;
use slidewire_protocol::plausible::{MAX_ABS_TORQUE_NM, check_motion, check_state};
use slidewire_protocol::sequence::Sequence;
use slidewire_protocol::session::{
    TelemetryCounts, TelemetryQueue, attachment_of, now_unix_ns, put_tagged,
};
use slidewire_protocol::throttle::Throttle;
use slidewire_protocol::{
    Command, ControllerTelemetry, MessageKind, ScenarioInfo, Sealer, Signal, StateSample, Unread,
    decode, encode, encode_into, id_hex,
};
use tracing::{debug, info, warn};

use crate::laws::{ControlOutput, Controller, Signals};
use crate::reference::Reference;

/// States of an unconfirmed run kept while the main thread asks the plant about it.
pub(super) const PENDING_STATES: usize = 256;

/// States a standby keeps to adopt the active controller's memory from its telemetry (its
/// telemetry trails the states by a few samples).
pub(super) const HISTORY: usize = 256;

/// Shadow steps after which a standby that heard no telemetry of the controller it follows
/// says so.
const SILENT_ACTIVE_STEPS: u64 = 1000;

/// Whether this controller's commands are published.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub(super) enum Role {
    /// Publishes commands and telemetry.
    Active,
    /// Steps the law with every state, publishes nothing.
    Standby,
}

/// Everything the receive path needs, behind one lock (uncontended: one state at a time).
pub(super) struct Responder {
    pub(super) robot: String,
    pub(super) controller_id: u64,
    pub(super) law: Box<dyn Controller>,
    /// The law's own signal names (checked), in the order of its outputs' signals.
    pub(super) signal_names: Vec<String>,
    pub(super) reference: Reference,
    pub(super) dt_s: f64,
    /// The run's samples (from the plant's run description): no state has a `k` beyond.
    pub(super) run_samples: u64,
    /// When the state `last_k` arrived.
    pub(super) last_at: Option<u64>,
    /// States refused as evidence of a forgery (or of a second plant), by kind.
    pub(super) alarms: Alarms,
    /// The robot's key on the state key: states without its tag are refused.
    pub(super) auth: Option<Sealer>,
    /// The last state accepted in this run: what the next one must be able to follow.
    pub(super) last_state: Option<Motion>,
    pub(super) telemetry: bool,
    /// Where commands and telemetry go (the agent's publishers; a test's record).
    pub(super) out: Box<dyn Outbox>,
    /// Lockstep delay line of states (in samples), if any.
    pub(super) lockstep_line: Option<LinkEmulator<StateSample>>,
    pub(super) last_output: Option<ControlOutput>,
    /// The confirmed run.
    pub(super) run_id: u64,
    /// The last state answered (or shadowed) in this run.
    pub(super) last_k: Option<u64>,
    /// The command computed for `last_k` (sent again for a repeated state, or at a takeover).
    pub(super) last_cmd: Option<Command>,
    /// States of another run, waiting for it to be confirmed.
    pub(super) pending: VecDeque<(StateSample, u64)>,
    /// The run those states belong to.
    pub(super) pending_run: Option<u64>,
    pub(super) role: Role,
    /// Whether the role is [`Role::Standby`] (read by the telemetry callback without the lock).
    pub(super) standing_by: Arc<AtomicBool>,
    /// A standby's last stepped states (with their arrival times and what the law used there),
    /// oldest first: what it steps again after adopting the active controller's memory.
    pub(super) history: VecDeque<(StateSample, u64, ControlOutput)>,
    /// The law cannot adopt another instance's memory ([`Controller::adopt`] said no).
    pub(super) cannot_adopt: bool,
    /// Implausible torques in a row (0: the last one was plausible).
    pub(super) implausible_streak: u64,
    /// Telemetry of the followed controller reached this standby (else it warns once: its
    /// session does not hear that controller, so it keeps its own memory).
    pub(super) heard_active: bool,
    /// Started with `--standby`.
    pub(super) standby: bool,
    /// A standby takes over after this many states in a row say nobody is bound.
    pub(super) takeover_after: u32,
    pub(super) unbound_streak: u32,
    /// The controller the plant was last seen bound to (not us).
    pub(super) followed: u64,
    pub(super) queue_drops: Arc<AtomicU64>,
    /// Set by a lab's answering thread around each state it answers ([`super::lab`]): the
    /// answer is held (see `held`), to go out with the burst's others at [`Self::flush`].
    pub(super) holding: bool,
    /// An answer held while `holding`: `last_cmd` is its command, not yet published; this is
    /// its telemetry (its `k` and bytes), queued after it.
    pub(super) held: Option<Option<(u64, Vec<u8>)>>,
    /// This run's states as a numbered stream, from the first one received (a controller
    /// that joins late has missed nothing before it).
    pub(super) states: Sequence,
    pub(super) counts: ResponderCounts,
}

/// Where the receive path's output goes: the agent's Zenoh publishers ([`ZenohOutbox`]), or
/// a test's record. The receive path itself does no I/O.
pub(super) trait Outbox: Send {
    /// Publishes `cmd`; whether it went out. `followed`: another command of this session
    /// follows at once (a lab's burst), so this one may wait in zenoh's batch for the burst's
    /// last, which takes it out.
    fn command(&mut self, cmd: &Command, followed: bool) -> bool;
    /// Hands encoded telemetry on (never in front of the next command); whether it was taken
    /// (a full queue drops it).
    fn telemetry(&mut self, bytes: Vec<u8>) -> bool;
    /// The run is over: what the telemetry path sent and dropped.
    fn finish(&mut self) -> TelemetryCounts;
}

/// The agent's outbox: the command publisher, and the telemetry thread's queue.
pub(super) struct ZenohOutbox {
    pub(super) commands: zenoh::pubsub::Publisher<'static>,
    /// The same key batched, for a command that another of the same burst follows (`None`
    /// where `commands` is batched already).
    pub(super) commands_followed: Option<zenoh::pubsub::Publisher<'static>>,
    pub(super) telemetry: TelemetryQueue,
    pub(super) buf: Vec<u8>,
    /// The robot's key on the command key, if it has one.
    pub(super) sealer: Option<Sealer>,
}

impl Outbox for ZenohOutbox {
    fn command(&mut self, cmd: &Command, followed: bool) -> bool {
        if encode_into(cmd, &mut self.buf).is_err() {
            return false;
        }
        let publisher = match &self.commands_followed {
            Some(p) if followed => p,
            _ => &self.commands,
        };
        match put_tagged(publisher, self.buf.as_slice(), self.sealer.as_ref()) {
            Ok(()) => true,
            Err(e) => {
                warn!("command publish failed: {e}");
                false
            }
        }
    }

    fn telemetry(&mut self, bytes: Vec<u8>) -> bool {
        self.telemetry.send(bytes)
    }

    fn finish(&mut self) -> TelemetryCounts {
        self.telemetry.finish()
    }
}

/// How a [`Responder`] starts.
pub(super) struct ResponderSetup {
    pub(super) robot: String,
    pub(super) controller_id: u64,
    /// The confirmed run and its scenario.
    pub(super) run_id: u64,
    pub(super) scenario: ScenarioInfo,
    pub(super) served: super::Served,
    pub(super) lockstep_line: Option<LinkEmulator<StateSample>>,
    pub(super) telemetry: bool,
    pub(super) standby: bool,
    pub(super) takeover_after: u32,
    pub(super) queue_drops: Arc<AtomicU64>,
    pub(super) standing_by: Arc<AtomicBool>,
    /// The robot's key on the state key, if it has one.
    pub(super) auth: Option<Sealer>,
}

/// Consecutive states a run may lose with no time passing between the arrivals around the gap
/// (a burst dropped at once): beyond it, and beyond twice the periods between the arrivals, a
/// jump ahead is refused. Small, since every state further ahead that is accepted makes the real
/// ones before it look old.
pub(super) const LOSS_BURST: u64 = 64;

/// The physical part of an accepted state: a later state must be reachable from it, and a
/// second state for the same `k` must equal it (a republish), else it came from elsewhere.
#[derive(Clone, Copy, Debug, PartialEq)]
pub(super) struct Motion {
    k: u64,
    t_s: f64,
    q: [f64; 2],
    qdot: [f64; 2],
    tau_prev: [f64; 2],
}

impl Motion {
    fn of(s: &StateSample) -> Self {
        Self { k: s.k, t_s: s.t_s, q: s.q_rad, qdot: s.qdot_rad_s, tau_prev: s.tau_applied_prev_nm }
    }

    /// The same state, to the bit (send time and binding may differ in a republish).
    fn same_as(&self, other: &Self) -> bool {
        let bits = |m: &Self| {
            [m.t_s, m.q[0], m.q[1], m.qdot[0], m.qdot[1], m.tau_prev[0], m.tau_prev[1]]
                .map(f64::to_bits)
        };
        self.k == other.k && bits(self) == bits(other)
    }
}

/// One kind of refused evidence: how many, and when it was last told at the default level
/// (the first, then every 1000th: a flood of forgeries must not flood the log).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(super) struct Alarm {
    pub(super) count: u64,
    told: Throttle,
}

impl Alarm {
    /// Counts one; whether to say so now.
    fn raise(&mut self) -> bool {
        self.count += 1;
        self.told.due(self.count)
    }
}

/// States refused because they cannot be this run's, by why.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(super) struct Alarms {
    /// A `k` beyond the run, or further ahead than lost states explain.
    pub(super) jumps: Alarm,
    /// A change of `q` or `q̇` since the last state no plausible acceleration allows.
    pub(super) impossible_motion: Alarm,
    /// A state other than the one already accepted for the same `k`.
    pub(super) second_source: Alarm,
    /// A state without the robot's authentication tag, or with a wrong one.
    pub(super) unauthenticated: Alarm,
}

/// Whether `a` and `b` hold the same values, to the bit, and as many.
fn same_bits(a: &[f64], b: impl IntoIterator<Item = f64>) -> bool {
    let mut b = b.into_iter();
    a.iter().all(|x| b.next().is_some_and(|y| x.to_bits() == y.to_bits())) && b.next().is_none()
}

/// What kind of evidence a refused state is.
#[derive(Clone, Copy, Debug)]
enum Evidence {
    Jump,
    Motion,
    SecondSource,
}

/// What the receive path counted.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub(super) struct ResponderCounts {
    pub(super) steps: u64,
    pub(super) rejected: u64,
    /// States missed in earlier runs (this run's are in [`Responder::states`]).
    pub(super) missed_before: u64,
    /// States the lockstep delay lines of earlier runs dropped (this run's line counts its own).
    pub(super) injected_drops_before: u64,
    pub(super) sent: u64,
    pub(super) repeats: u64,
    pub(super) shadow_steps: u64,
    pub(super) takeovers: u64,
    pub(super) stand_downs: u64,
    /// Times a standby took over the active controller's memory (its estimates had drifted).
    pub(super) adoptions: u64,
    /// Torques its law computed beyond the plausibility bound (the plant refuses them).
    pub(super) implausible_commands: u64,
    pub(super) runs: u64,
    pub(super) last_command_k: Option<u64>,
    pub(super) last_telemetry_k: Option<u64>,
}

/// A computed command, before it is sent.
pub(super) struct Outgoing {
    pub(super) cmd: Command,
    pub(super) telemetry: Option<ControllerTelemetry>,
}

impl Responder {
    /// A receive path for the run of `setup`, sending through `out`.
    pub(super) fn new(setup: ResponderSetup, out: Box<dyn Outbox>) -> Self {
        let s = setup;
        s.standing_by.store(s.standby, Ordering::Relaxed);
        Self {
            robot: s.robot,
            controller_id: s.controller_id,
            law: s.served.law,
            signal_names: s.served.signal_names,
            reference: s.served.reference,
            dt_s: s.scenario.control_period_s,
            run_samples: s.scenario.samples(),
            last_at: None,
            alarms: Alarms::default(),
            auth: s.auth,
            last_state: None,
            telemetry: s.telemetry,
            out,
            lockstep_line: s.lockstep_line,
            last_output: None,
            run_id: s.run_id,
            last_k: None,
            last_cmd: None,
            pending: VecDeque::new(),
            pending_run: None,
            role: if s.standby { Role::Standby } else { Role::Active },
            standing_by: s.standing_by,
            history: VecDeque::new(),
            cannot_adopt: false,
            heard_active: false,
            implausible_streak: 0,
            standby: s.standby,
            takeover_after: s.takeover_after.max(1),
            unbound_streak: 0,
            followed: 0,
            queue_drops: s.queue_drops,
            holding: false,
            held: None,
            states: Sequence::from_first(),
            counts: ResponderCounts { runs: 1, ..ResponderCounts::default() },
        }
    }

    /// Whether the last state of the run was answered (the plant leaving then is its run's end).
    pub(super) fn run_complete(&self) -> bool {
        self.last_k.is_some_and(|k| k + 1 >= self.run_samples)
    }

    /// States of every run so far that never arrived (a running total: a missing state counts
    /// once the run's states have moved a window past it, or when the run ends).
    /// States the lockstep delay lines dropped, over every run served.
    pub(super) fn lockstep_drops(&self) -> u64 {
        self.counts.injected_drops_before
            + self.lockstep_line.as_ref().map_or(0, LinkEmulator::dropped)
    }

    pub(super) fn states_missed(&self) -> u64 {
        self.counts.missed_before + self.states.counts().lost
    }

    /// Steps the law with `state`, returning the command (answering `answers`) and telemetry.
    pub(super) fn compute(
        &mut self,
        state: &StateSample,
        answers: &StateSample,
        recv_ns: u64,
    ) -> Outgoing {
        let started = Instant::now();
        let x = JointState { q: state.q_rad.into(), qdot: state.qdot_rad_s.into() };
        let r = self.reference.sample(state.t_s);
        let out = self.law.step(&x, &r, self.dt_s);
        let compute_ns = u64::try_from(started.elapsed().as_nanos()).unwrap_or(u64::MAX);
        self.counts.steps += 1;
        if self.role == Role::Standby {
            self.shadow_step();
        }
        self.last_output = Some(out);
        self.check_output(state.k, &out);
        if self.role == Role::Standby && self.lockstep_line.is_none() {
            if self.history.len() >= HISTORY {
                self.history.pop_front();
            }
            self.history.push_back((state.clone(), recv_ns, out));
        } else if !self.history.is_empty() {
            self.history.clear();
        }
        let telemetry = self.telemetry.then(|| ControllerTelemetry {
            robot: self.robot.clone(),
            run_id: state.run_id,
            controller_id: self.controller_id,
            k: state.k,
            t_s: state.t_s,
            q_ref_rad: r.q.into(),
            qdot_ref_rad_s: r.qdot.into(),
            e_rad: out.e.into(),
            edot_rad_s: out.edot.into(),
            s: out.s.into(),
            eta: out.eta,
            b_hat: out.b_hat,
            zeta: out.zeta.map(Into::into),
            tau_sa_nm: out.tau_sa_nm.into(),
            delta_u_nm: out.delta_u_nm.map(Into::into),
            tau_cmd_nm: out.tau_nm.into(),
            compute_time_ns: compute_ns,
            states_missed: self.states_missed(),
            states_rejected: self.counts.rejected,
            state_queue_drops: self.queue_drops.load(Ordering::Relaxed),
            signals: self
                .signal_names
                .iter()
                .zip(out.signals.as_slice())
                .map(|(name, &value)| Signal { name: name.clone(), value })
                .collect(),
        });
        Outgoing {
            cmd: self.answer(answers, Some(state.k), Some(out.tau_nm.into()), recv_ns),
            telemetry,
        }
    }

    pub(super) fn answer(
        &self,
        answers: &StateSample,
        from_k: Option<u64>,
        torque: Option<[f64; 2]>,
        recv_ns: u64,
    ) -> Command {
        Command {
            robot: self.robot.clone(),
            run_id: answers.run_id,
            controller_id: self.controller_id,
            k: answers.k,
            computed_from_k: from_k.unwrap_or(answers.k),
            torque_nm: torque,
            state_send_time_ns: answers.send_time_ns,
            recv_time_ns: recv_ns,
            send_time_ns: 0,
        }
    }

    /// A standby stepped its law (counted per law step: a lockstep delay line's filling answers
    /// step no law, and one state can release several delayed ones).
    fn shadow_step(&mut self) {
        self.counts.shadow_steps += 1;
        if self.counts.shadow_steps == SILENT_ACTIVE_STEPS
            && !self.heard_active
            && self.followed != 0
            && self.telemetry
        {
            warn!(
                robot = %self.robot,
                "no telemetry of the active controller {} reached this standby in {SILENT_ACTIVE_STEPS} states: it keeps its own memory (b̂, ζ) and a takeover will not be bumpless; connect it to the active controller too (or run both through a router)",
                id_hex(self.followed)
            );
        }
    }

    /// Publishes `out` if this controller is active (a standby keeps it: it is the command it
    /// would send at a takeover).
    pub(super) fn send(&mut self, mut out: Outgoing) {
        if self.role == Role::Standby {
            self.last_cmd = Some(out.cmd);
            return;
        }
        let telemetry = out.telemetry.and_then(|t| Some((t.k, encode(&t).ok()?)));
        if self.holding {
            // One robot's second answer in a burst: the first goes now, this one follows it.
            self.flush(true);
            self.last_cmd = Some(out.cmd);
            self.held = Some(telemetry);
            return;
        }
        if out.cmd.send_time_ns == 0 {
            out.cmd.send_time_ns = now_unix_ns();
        }
        self.publish(&out.cmd, false);
        self.last_cmd = Some(out.cmd);
        self.queue_telemetry(telemetry);
    }

    /// Publishes the answer held in a lab's burst (stamped now: the wait for the burst is
    /// the controller's time, not the network's), then queues its telemetry. `followed`: as
    /// [`Outbox::command`]'s; the burst's last is flushed with `false`.
    pub(super) fn flush(&mut self, followed: bool) {
        let Some(telemetry) = self.held.take() else { return };
        if self.role == Role::Active
            && let Some(mut cmd) = self.last_cmd.take()
        {
            cmd.send_time_ns = now_unix_ns();
            self.publish(&cmd, followed);
            self.last_cmd = Some(cmd);
        }
        self.queue_telemetry(telemetry);
    }

    /// Whether an answer is held for [`Self::flush`].
    pub(super) fn has_held(&self) -> bool {
        self.held.is_some()
    }

    /// Whether [`Self::flush`] would publish a command now.
    pub(super) fn publishes_held(&self) -> bool {
        self.held.is_some() && self.role == Role::Active && self.last_cmd.is_some()
    }

    /// Hands an answer's telemetry to the telemetry thread, which publishes it: never in front
    /// of the next command. `last_telemetry_k` is the last one queued: a dropped one is not
    /// awaited by a recording.
    fn queue_telemetry(&mut self, telemetry: Option<(u64, Vec<u8>)>) {
        if let Some((k, bytes)) = telemetry
            && self.out.telemetry(bytes)
        {
            self.counts.last_telemetry_k = Some(k);
        }
    }

    /// Publishes `cmd`; the one place that does (a first answer or one sent again, at a
    /// takeover or for a republished state), so `sent` and `last_command_k` count them all.
    fn publish(&mut self, cmd: &Command, followed: bool) {
        if self.out.command(cmd, followed) {
            self.counts.sent += 1;
            self.counts.last_command_k = Some(cmd.k);
        }
    }

    /// Sends the command of the last state again, if active. `again`: the plant published that
    /// state again (its new send time, and when we received it), so the round trip measured is
    /// this exchange's; without it (a takeover on a liveliness change), the command keeps the
    /// state's original times and the wait counts as time held here, not as network delay.
    fn resend_last(&mut self, again: Option<(&StateSample, u64)>) {
        // A held answer goes out as this one (it is `last_cmd`), its telemetry after it.
        let held = self.held.take();
        if self.role == Role::Active
            && let Some(mut cmd) = self.last_cmd.clone()
        {
            if let Some((state, recv_ns)) = again {
                cmd.state_send_time_ns = state.send_time_ns;
                cmd.recv_time_ns = recv_ns;
            }
            cmd.send_time_ns = now_unix_ns();
            self.publish(&cmd, false);
            self.last_cmd = Some(cmd);
        }
        if let Some(telemetry) = held {
            self.queue_telemetry(telemetry);
        }
    }

    fn refuse(&mut self, what: std::fmt::Arguments<'_>) {
        self.counts.rejected += 1;
        debug!(robot = %self.robot, "rejected state: {what}");
    }

    /// Refuses a state that cannot be this run's, counts it by kind and warns (rate-limited).
    fn refuse_evidence(&mut self, kind: Evidence, k: u64, why: &str) {
        self.refuse(format_args!("k = {k}: {why}"));
        let (alarm, what, cause) = match kind {
            Evidence::Jump => (
                &mut self.alarms.jumps,
                "that jump ahead of the run",
                "a forged state, or a second plant for this robot",
            ),
            Evidence::Motion => (
                &mut self.alarms.impossible_motion,
                "whose motion since the last state is physically impossible",
                "a forged state, or a plant whose states are not one arm's",
            ),
            Evidence::SecondSource => (
                &mut self.alarms.second_source,
                "that differ from the state already received for the same k",
                "a second source of states for this run: a forger, or a second plant with its run id",
            ),
        };
        if alarm.raise() {
            warn!(
                robot = %self.robot,
                "refused {} state(s) so far {what}: k = {k}: {why} ({cause})",
                alarm.count
            );
        }
    }

    /// Where the controller holds the robot's key: whether `bytes` carry its tag (`tag`: the
    /// attachment). A state that does not is refused (counted, warned of, rate-limited) and
    /// never decoded. Without a key, every state passes.
    pub(super) fn authenticate(&mut self, bytes: &[u8], tag: Option<&[u8]>) -> bool {
        let Some(sealer) = &self.auth else { return true };
        let why = match sealer.check(MessageKind::State, bytes, tag) {
            Ok(()) => return true,
            // Longer than any state: malformed (as decoding says), not a missing tag.
            Err(Unread::TooLong(e)) => {
                self.refuse(format_args!("{e}"));
                return false;
            }
            Err(Unread::Unauthenticated(why)) => why,
        };
        self.refuse(format_args!("unauthenticated: {why}"));
        if self.alarms.unauthenticated.raise() {
            warn!(
                robot = %self.robot,
                "refused {} unauthenticated state(s) so far: {why} (a sender without this robot's key: a forger, or a plant started without --auth-key)",
                self.alarms.unauthenticated.count
            );
        }
        false
    }

    /// The receive path of one sample from the network: authenticated, then
    /// [`on_state`](Self::on_state).
    pub(super) fn on_sample(&mut self, sample: &zenoh::sample::Sample, recv_ns: u64) {
        let bytes = sample.payload().to_bytes();
        if self.authenticate(&bytes, attachment_of(sample).as_deref()) {
            self.on_state(&bytes, recv_ns);
        }
    }

    /// Decodes and checks a state sample; `None` when it is refused, belongs to a run not yet
    /// confirmed (kept for [`start_run`](Self::start_run)), or repeats the last `k` (answered
    /// again here).
    pub(super) fn admit(&mut self, bytes: &[u8], recv_ns: u64) -> Option<StateSample> {
        let state = match decode::<StateSample>(bytes) {
            Ok(s) => s,
            Err(e) => {
                self.refuse(format_args!("{e}"));
                return None;
            }
        };
        if state.robot != self.robot {
            self.refuse(format_args!("for robot `{}`", state.robot));
            return None;
        }
        if state.run_id != self.run_id {
            if self.pending_run != Some(state.run_id) {
                // States of an earlier unconfirmed run are refused, not forgotten.
                self.counts.rejected += self.pending.len() as u64;
                self.pending.clear();
                self.pending_run = Some(state.run_id);
                info!(robot = %self.robot, "states of a new run {}: asking the plant", id_hex(state.run_id));
            }
            if self.pending.len() < PENDING_STATES {
                self.pending.push_back((state, recv_ns));
            } else {
                self.refuse(format_args!("of the unconfirmed run {}", id_hex(state.run_id)));
            }
            return None;
        }
        if let Err(e) = check_state(&state, &self.robot, self.dt_s) {
            // Never reaches the law: its adaptive memory would keep the damage.
            self.refuse(format_args!("k = {}: {e}", state.k));
            return None;
        }
        // A state is evidence, not an order: one forged far-ahead `k` must not make every real
        // state after it look old, nor one forged pose reach the law's memory. Refused, loudly
        // (not once per sample), and the reference stays the last state accepted.
        if let Err(why) = self.plausible_jump(&state, recv_ns) {
            self.refuse_evidence(Evidence::Jump, state.k, &why);
            return None;
        }
        if let Some(last) = self.last_state.filter(|l| state.k > l.k) {
            let dt_s = (state.k - last.k) as f64 * self.dt_s;
            let next = (state.q_rad, state.qdot_rad_s);
            if let Err(e) = check_motion((last.q, last.qdot), next, dt_s) {
                let why = format!("{e} (since k = {})", last.k);
                self.refuse_evidence(Evidence::Motion, state.k, &why);
                return None;
            }
        }
        if let Some(last) = self.last_state.filter(|l| state.k == l.k)
            && !last.same_as(&Motion::of(&state))
        {
            let why = "another state than the one already received for this k";
            self.refuse_evidence(Evidence::SecondSource, state.k, why);
            return None;
        }
        // It came: whatever the order check below says, it is not a missed state.
        self.states.see(state.k);
        match self.last_k {
            Some(last) if state.k < last => {
                self.refuse(format_args!("k = {} after k = {last}", state.k));
                return None;
            }
            Some(last) if state.k == last => {
                // The plant published it again (its bound controller left while it waited):
                // the same command again, the law is not stepped twice.
                self.counts.repeats += 1;
                self.decide_role(&state);
                self.resend_last(Some((&state, recv_ns)));
                return None;
            }
            _ => {}
        }
        self.last_k = Some(state.k);
        self.last_at = Some(recv_ns);
        self.last_state = Some(Motion::of(&state));
        self.decide_role(&state);
        Some(state)
    }

    /// Whether `state`'s `k` (arrived at `recv_ns`) can be a state of this run after the last
    /// one: below the run's length, and at most as far ahead as the time between their
    /// arrivals and a burst of lost states explain ([`LOSS_BURST`] + twice the periods between
    /// the arrivals: a real-time plant publishes one state per period, and a lockstep plant only
    /// after a command, so a larger gap arriving sooner is a forgery). Arrival stamps, not the
    /// time of this check: states that queued while the controller was busy keep their spacing.
    fn plausible_jump(&self, state: &StateSample, recv_ns: u64) -> Result<(), String> {
        if state.k >= self.run_samples {
            return Err(format!("beyond the run's {} samples", self.run_samples));
        }
        if let (Some(last), Some(at)) = (self.last_k, self.last_at)
            && state.k > last
        {
            let elapsed_s = recv_ns.saturating_sub(at) as f64 * 1e-9;
            let explained = LOSS_BURST as f64 + 2.0 * elapsed_s / self.dt_s;
            let jump = state.k - last;
            if jump as f64 > explained {
                return Err(format!(
                    "{jump} samples after k = {last}, {:.1} ms later (loss explains {explained:.0} at most)",
                    elapsed_s * 1e3
                ));
            }
        }
        Ok(())
    }

    /// Says loudly (rate-limited) when the law computes a torque the plant will refuse
    /// (non-finite, or beyond ±[`MAX_ABS_TORQUE_NM`]: forged states, or a law that diverged),
    /// and when its torques are plausible again.
    fn check_output(&mut self, k: u64, out: &ControlOutput) {
        let t = out.tau_nm;
        let plausible = t.iter().all(|v| v.is_finite() && v.abs() <= MAX_ABS_TORQUE_NM);
        if plausible {
            if self.implausible_streak > 0 {
                info!(
                    robot = %self.robot,
                    k,
                    "the law's torques are plausible again after {} implausible one(s)",
                    self.implausible_streak
                );
                self.implausible_streak = 0;
            }
            return;
        }
        self.counts.implausible_commands += 1;
        self.implausible_streak += 1;
        let n = self.counts.implausible_commands;
        if self.implausible_streak == 1 || n.is_multiple_of(1000) {
            warn!(
                robot = %self.robot,
                k,
                "the law computed the torque [{:e}, {:e}] N·m, beyond the plausible ±{MAX_ABS_TORQUE_NM:e}: the plant refuses it ({n} so far; forged states, or a diverged law)",
                t[0],
                t[1]
            );
        }
    }

    fn set_role(&mut self, role: Role) {
        self.role = role;
        self.standing_by.store(role == Role::Standby, Ordering::Relaxed);
    }

    /// A standby adopts the memory of the controller it follows from that controller's
    /// telemetry `t` (see the module docs): if the estimates `t` reports for sample `k` are not
    /// those this law used at `k`, it takes them over and steps the states from `k` on again,
    /// so its shadow command (sent at a takeover) is the active controller's own. Telemetry
    /// from anyone but the followed controller of this run, for a state not in the history,
    /// or that the law cannot adopt, changes nothing.
    pub(super) fn on_peer_telemetry(&mut self, t: &ControllerTelemetry) {
        if t.controller_id == self.followed && t.controller_id != 0 {
            self.heard_active = true;
        }
        if self.role != Role::Standby
            || self.cannot_adopt
            || t.controller_id == self.controller_id
            || t.controller_id != self.followed
            || t.run_id != self.run_id
            || t.robot != self.robot
        {
            return;
        }
        let Some(at) = self.history.iter().position(|(s, _, _)| s.k == t.k) else { return };
        let used = &self.history[at].2;
        // Compared bit by bit in place: this runs for every telemetry message the active
        // controller sends, under the responder's lock.
        let same = match (used.b_hat, t.b_hat) {
            (Some(a), Some(b)) => same_bits(&a, b),
            (a, b) => a.is_none() && b.is_none(),
        } && match (used.zeta, t.zeta) {
            (Some(a), Some(b)) => same_bits(a.as_slice(), b),
            (a, b) => a.is_none() && b.is_none(),
        } && same_bits(used.signals.as_slice(), t.signals.iter().map(|s| s.value));
        if same {
            // In step: nothing to take over; what is older is no longer needed.
            self.history.drain(..at);
            return;
        }
        let reported = ControlOutput {
            tau_nm: t.tau_cmd_nm.into(),
            e: t.e_rad.into(),
            edot: t.edot_rad_s.into(),
            s: t.s.into(),
            eta: t.eta,
            tau_sa_nm: t.tau_sa_nm.into(),
            b_hat: t.b_hat,
            zeta: t.zeta.map(Into::into),
            delta_u_nm: t.delta_u_nm.map(Into::into),
            signals: Signals::from_slice(&t.signals.iter().map(|s| s.value).collect::<Vec<_>>()),
        };
        if !self.law.adopt(&reported) {
            self.cannot_adopt = true;
            info!(
                robot = %self.robot,
                "the law `{}` cannot take over the active controller's memory: this standby keeps its own",
                self.law.name()
            );
            return;
        }
        self.counts.adoptions += 1;
        if self.counts.adoptions == 1 {
            info!(
                robot = %self.robot,
                k = t.k,
                "took over the active controller's memory (b̂, ζ) at k = {}: its shadow commands are that controller's own",
                t.k
            );
        } else {
            debug!(robot = %self.robot, k = t.k, "took over the active controller's memory again");
        }
        self.history.drain(..at);
        let mut last = None;
        for (state, recv_ns, used) in self.history.iter_mut() {
            let x = JointState { q: state.q_rad.into(), qdot: state.qdot_rad_s.into() };
            let r = self.reference.sample(state.t_s);
            *used = self.law.step(&x, &r, self.dt_s);
            last = Some((state.clone(), *recv_ns, *used));
        }
        if let Some((state, recv_ns, out)) = last {
            self.last_output = Some(out);
            self.last_cmd =
                Some(self.answer(&state, Some(state.k), Some(out.tau_nm.into()), recv_ns));
        }
    }

    /// Updates the role from who the plant says is bound.
    fn decide_role(&mut self, state: &StateSample) {
        let bound = state.bound_controller;
        if bound == self.controller_id {
            self.unbound_streak = 0;
            self.set_role(Role::Active);
        } else if bound != 0 {
            self.unbound_streak = 0;
            self.followed = bound;
            if self.role == Role::Active {
                self.set_role(Role::Standby);
                self.counts.stand_downs += 1;
                warn!(
                    robot = %self.robot,
                    k = state.k,
                    "the plant is bound to controller {}: standing by (shadow commands, nothing published)",
                    id_hex(bound)
                );
            }
        } else {
            self.unbound_streak = self.unbound_streak.saturating_add(1);
            // The plant let the controller we followed go (its token vanished, or the
            // watchdog tripped): it is gone, take over now.
            let released = self.followed != 0;
            let patient = self.standby && self.unbound_streak < self.takeover_after;
            if self.role == Role::Standby && (released || !patient) {
                let why = if released {
                    format!("the plant released controller {}", id_hex(self.followed))
                } else {
                    format!("no controller bound for {} states", self.unbound_streak)
                };
                self.followed = 0;
                self.take_over(state.k, &why);
            }
        }
    }

    fn take_over(&mut self, k: u64, why: &str) {
        self.set_role(Role::Active);
        self.history.clear();
        self.counts.takeovers += 1;
        warn!(robot = %self.robot, k, "taking over ({why}): publishing commands");
    }

    /// The controller the plant was bound to lost its liveliness token: a standby takes over
    /// at once, answering the last state with the command it already computed for it.
    pub(super) fn bound_controller_left(&mut self, id: u64) {
        if self.role == Role::Standby && id == self.followed {
            self.followed = 0;
            let k = self.last_k.unwrap_or(0);
            self.take_over(k, &format!("controller {} left", id_hex(id)));
            self.resend_last(None);
        }
    }

    /// The run whose states wait for confirmation, if any.
    pub(super) fn pending_run(&self) -> Option<u64> {
        self.pending_run
    }

    /// Refuses the waiting states of `run` (the plant does not confirm it).
    pub(super) fn refuse_pending(&mut self, run: u64) {
        if self.pending_run == Some(run) {
            self.counts.rejected += self.pending.len() as u64;
            self.pending.clear();
            self.pending_run = None;
        }
    }

    /// Starts confirmed run `run_id` with a fresh law (policy: a new run starts the law's
    /// memory from its initial values: the plant restarted from its initial state, and the
    /// old b̂, ζ and filters belong to the old trajectory) and answers its waiting states.
    pub(super) fn start_run(
        &mut self,
        run_id: u64,
        served: super::Served,
        scenario: &ScenarioInfo,
        lockstep_line: Option<LinkEmulator<StateSample>>,
    ) {
        let dt_s = scenario.control_period_s;
        self.run_samples = scenario.samples();
        self.last_at = None;
        self.run_id = run_id;
        self.counts.missed_before += self.states.close(None).lost;
        self.states = Sequence::from_first();
        self.law = served.law;
        self.signal_names = served.signal_names;
        self.reference = served.reference;
        self.dt_s = dt_s;
        let ended_line = std::mem::replace(&mut self.lockstep_line, lockstep_line);
        self.counts.injected_drops_before += ended_line.as_ref().map_or(0, LinkEmulator::dropped);
        self.last_k = None;
        self.last_state = None;
        self.last_cmd = None;
        self.held = None;
        self.last_output = None;
        // A standby that took over is the robot's controller now: it starts the next run
        // active (standing by again would cost the restarted run its takeover wait on the safe
        // torque). One that is still standing by stays so; a primary starts active, and if
        // another controller is active too, the plant binds one and the other stands down.
        self.set_role(if self.standby && self.role == Role::Standby {
            Role::Standby
        } else {
            Role::Active
        });
        self.history.clear();
        self.cannot_adopt = false;
        self.unbound_streak = 0;
        self.followed = 0;
        self.counts.runs += 1;
        let waiting: Vec<_> = if self.pending_run == Some(run_id) {
            self.pending.drain(..).collect()
        } else {
            // States waiting for another run than the one starting: refused.
            self.counts.rejected += self.pending.len() as u64;
            self.pending.clear();
            Vec::new()
        };
        self.pending_run = None;
        for (state, recv_ns) in waiting {
            if let Ok(bytes) = encode(&state) {
                self.on_state(&bytes, recv_ns);
            }
        }
    }

    /// The whole receive path without real-time injection.
    pub(super) fn on_state(&mut self, bytes: &[u8], recv_ns: u64) {
        let Some(state) = self.admit(bytes, recv_ns) else { return };
        let out = match self.lockstep_line.as_mut() {
            None => self.compute(&state, &state, recv_ns),
            Some(line) => {
                let _ = line.push(state.k, state.clone());
                let mut due = Vec::new();
                while let Some(old) = line.pop_due(state.k) {
                    due.push(old);
                }
                let mut last = None;
                for old in &due {
                    last = Some(self.compute(old, &state, recv_ns));
                }
                last.unwrap_or_else(|| Outgoing {
                    cmd: self.answer(&state, None, None, recv_ns),
                    telemetry: None,
                })
            }
        };
        self.send(out);
    }
}

#[cfg(test)]
pub(super) mod tests {
    //! The roles as a state machine, fed encoded states and telemetry, its output recorded:
    //! answering, standing by, taking over (the plant released the followed controller, its
    //! token vanished, or nobody was bound for long), the lockstep republish and resend, and
    //! the warm start from the active controller's telemetry.
    #![allow(clippy::unwrap_used, clippy::expect_used)]

    use std::sync::Mutex;

    use super::*;
    use crate::ControllerKind;
    use crate::agent::ControllerAgentConfig;
    use slidewire_protocol::{Keys, LoopMode};

    const RUN: u64 = 0x5eed;
    const ME: u64 = 0xaaaa;
    const OTHER: u64 = 0xbbbb;

    /// What a responder sent (its commands, its telemetry, and whether each command was sent
    /// followed); with the flag set, its telemetry queue is full (drops everything).
    #[derive(Clone, Default)]
    pub(in crate::agent) struct Sent(Arc<Mutex<Record>>, Arc<AtomicBool>);

    /// Commands, telemetry, and whether each command was sent followed.
    type Record = (Vec<Command>, Vec<ControllerTelemetry>, Vec<bool>);

    impl Sent {
        pub(in crate::agent) fn commands(&self) -> Vec<Command> {
            self.0.lock().unwrap().0.clone()
        }
        fn telemetry(&self) -> Vec<ControllerTelemetry> {
            self.0.lock().unwrap().1.clone()
        }
        pub(in crate::agent) fn followed(&self) -> Vec<bool> {
            self.0.lock().unwrap().2.clone()
        }
    }

    impl Outbox for Sent {
        fn command(&mut self, cmd: &Command, followed: bool) -> bool {
            let mut sent = self.0.lock().unwrap();
            sent.0.push(cmd.clone());
            sent.2.push(followed);
            true
        }
        fn telemetry(&mut self, bytes: Vec<u8>) -> bool {
            if self.1.load(Ordering::Relaxed) {
                return false;
            }
            self.0.lock().unwrap().1.push(decode(&bytes).unwrap());
            true
        }
        fn finish(&mut self) -> TelemetryCounts {
            TelemetryCounts::default()
        }
    }

    fn scenario() -> ScenarioInfo {
        ScenarioInfo {
            duration_s: 10.0,
            control_period_s: 1e-3,
            substeps: 10,
            torque_limit_nm: Some(50.0),
            q0_rad: [1.0, 1.5],
            qdot0_rad_s: [0.0, 0.0],
            mode: LoopMode::Lockstep,
            details_json: "{}".into(),
            scenario_toml: String::new(),
        }
    }

    fn responder(id: u64, standby: bool) -> (Responder, Sent) {
        let sent = Sent::default();
        (responder_into(id, standby, sent.clone()), sent)
    }

    /// A responder of controller `id` sending into `sent` (several may share one record).
    pub(in crate::agent) fn responder_into(id: u64, standby: bool, sent: Sent) -> Responder {
        let keys = Keys::new("slidewire", "arm1").unwrap();
        let config = ControllerAgentConfig::new(keys, ControllerKind::AnfsmcAs.law());
        let served = super::super::serve(&config, &scenario()).unwrap();
        let setup = ResponderSetup {
            robot: "arm1".into(),
            controller_id: id,
            run_id: RUN,
            scenario: scenario(),
            served,
            lockstep_line: None,
            telemetry: true,
            standby,
            takeover_after: 3,
            queue_drops: Arc::default(),
            standing_by: Arc::default(),
            auth: None,
        };
        Responder::new(setup, Box::new(sent))
    }

    /// State `k` of a made-up trajectory, saying `bound` is bound.
    pub(in crate::agent) fn state(k: u64, bound: u64) -> Vec<u8> {
        let t = k as f64 * 1e-3;
        encode(&StateSample {
            robot: "arm1".into(),
            run_id: RUN,
            k,
            t_s: t,
            q_rad: [1.0 - 0.4 * t, 1.5 + 0.1 * t],
            qdot_rad_s: [-0.4, 0.1],
            tau_applied_prev_nm: [0.0, 0.0],
            bound_controller: bound,
            send_time_ns: 1 + k,
        })
        .unwrap()
    }

    fn torque(c: &Command) -> [u64; 2] {
        c.torque_nm.unwrap().map(f64::to_bits)
    }

    #[test]
    fn an_active_controller_answers_each_state_and_a_republished_one_with_the_same_command() {
        let (mut r, sent) = responder(ME, false);
        for k in 0..5 {
            r.on_state(&state(k, if k == 0 { 0 } else { ME }), 10 + k);
        }
        let cmds = sent.commands();
        assert_eq!(cmds.iter().map(|c| c.k).collect::<Vec<_>>(), [0, 1, 2, 3, 4]);
        assert_eq!(sent.telemetry().len(), 5);
        // The plant publishes state 4 again: the same torque, the law not stepped again.
        r.on_state(&state(4, 0), 99);
        let cmds = sent.commands();
        assert_eq!(cmds.len(), 6);
        assert_eq!((cmds[5].k, torque(&cmds[5])), (4, torque(&cmds[4])));
        assert_eq!(cmds[5].recv_time_ns, 99, "the resend carries the republished state's times");
        assert_eq!((r.counts.steps, r.counts.repeats), (5, 1));
        // An older state is refused.
        r.on_state(&state(2, ME), 100);
        assert_eq!((sent.commands().len(), r.counts.rejected), (6, 1));
    }

    #[test]
    fn a_held_answer_goes_out_at_its_flush_stamped_then_its_telemetry_after_it() {
        let (mut r, sent) = responder(ME, false);
        r.holding = true;
        r.on_state(&state(0, 0), 10);
        r.holding = false;
        assert!(sent.commands().is_empty() && sent.telemetry().is_empty(), "held, not sent");
        assert!(r.publishes_held());
        assert_eq!(r.counts.sent, 0, "counted when it goes out");
        let before = now_unix_ns();
        r.flush(false);
        let cmds = sent.commands();
        assert_eq!(cmds.len(), 1);
        assert!(cmds[0].send_time_ns >= before, "stamped when published");
        assert_eq!((sent.telemetry().len(), sent.followed()), (1, vec![false]));
        assert_eq!((r.counts.sent, r.counts.last_command_k), (1, Some(0)));
        r.flush(false);
        assert_eq!(sent.commands().len(), 1, "nothing held, nothing sent");
        // Two states of one robot in one burst: the first goes out (followed) as the second is
        // held.
        r.holding = true;
        r.on_state(&state(1, ME), 11);
        r.on_state(&state(2, ME), 12);
        r.holding = false;
        assert_eq!(sent.followed(), [false, true]);
        r.flush(false);
        assert_eq!(sent.commands().iter().map(|c| c.k).collect::<Vec<_>>(), [0, 1, 2]);
        assert_eq!((sent.followed(), sent.telemetry().len()), (vec![false, true, false], 3));
        // A held answer sent again for its republished state goes out once, not again at the
        // flush.
        r.holding = true;
        r.on_state(&state(3, ME), 13);
        r.holding = false;
        r.on_state(&state(3, ME), 14);
        r.flush(false);
        let cmds = sent.commands();
        assert_eq!(cmds.iter().map(|c| c.k).collect::<Vec<_>>(), [0, 1, 2, 3]);
        assert_eq!((cmds[3].recv_time_ns, sent.telemetry().len()), (14, 4));
        assert!(!r.has_held());
    }

    #[test]
    fn a_standby_holds_nothing() {
        let (mut r, sent) = responder(ME, true);
        r.holding = true;
        r.on_state(&state(0, OTHER), 10);
        r.holding = false;
        assert!(!r.has_held() && !r.publishes_held());
        r.flush(false);
        assert!(sent.commands().is_empty());
    }

    /// State `k` of run `run`.
    fn state_of(run: u64, k: u64) -> Vec<u8> {
        let mut s: StateSample = decode(&state(k, 0)).unwrap();
        s.run_id = run;
        encode(&s).unwrap()
    }

    #[test]
    fn states_waiting_for_a_run_that_never_starts_are_refused_not_forgotten() {
        let (mut r, sent) = responder(ME, false);
        r.on_state(&state(0, 0), 10);
        // Two states of an unconfirmed run, then one of another: the first two are refused.
        r.on_state(&state_of(0x111, 0), 20);
        r.on_state(&state_of(0x111, 1), 21);
        assert_eq!((r.pending_run(), r.counts.rejected), (Some(0x111), 0));
        r.on_state(&state_of(0x222, 0), 22);
        assert_eq!((r.pending_run(), r.counts.rejected), (Some(0x222), 2));
        // A third run starts, not the one waiting: its state is refused too.
        let config = ControllerAgentConfig::new(
            Keys::new("slidewire", "arm1").unwrap(),
            ControllerKind::AnfsmcAs.law(),
        );
        let served = super::super::serve(&config, &scenario()).unwrap();
        r.start_run(0x333, served, &scenario(), None);
        assert_eq!((r.pending_run(), r.counts.rejected), (None, 3));
        assert_eq!(sent.commands().len(), 1, "nothing of the waiting states was answered");
    }

    /// A standby counts the law steps it shadowed: behind a lockstep delay line of 3 samples,
    /// 20 states step the law 17 times (it counted 20, one per answer, filling answers too).
    #[test]
    fn a_standby_behind_a_delay_line_counts_its_law_steps_not_its_answers() {
        let (mut standby, sent) = responder(ME, true);
        let spec = slidewire_protocol::inject::LinkSpec {
            delay: slidewire_protocol::inject::Span::Samples(3),
            ..Default::default()
        };
        standby.lockstep_line =
            Some(LinkEmulator::in_samples(&spec, std::time::Duration::from_millis(1), 1));
        for k in 0..20 {
            standby.on_state(&state(k, OTHER), 10 + k);
        }
        assert!(sent.commands().is_empty());
        assert_eq!((standby.counts.steps, standby.counts.shadow_steps), (17, 17));
    }

    #[test]
    fn a_standby_publishes_nothing_and_takes_over_a_republished_state_with_its_shadow_command() {
        let (mut active, active_sent) = responder(OTHER, false);
        let (mut standby, sent) = responder(ME, true);
        for k in 0..20 {
            let bytes = state(k, OTHER);
            active.on_state(&bytes, 10 + k);
            standby.on_state(&bytes, 10 + k);
        }
        assert!(sent.commands().is_empty() && sent.telemetry().is_empty());
        assert_eq!((standby.role, standby.counts.shadow_steps), (Role::Standby, 20));
        // The lockstep plant lost OTHER while waiting for 20: it publishes 19 again, nobody
        // bound. The standby takes over and answers with the command it computed for 19: the
        // active controller's own (both stepped every state from k = 0).
        standby.on_state(&state(19, 0), 500);
        let cmds = sent.commands();
        assert_eq!(cmds.len(), 1);
        assert_eq!((standby.role, standby.counts.takeovers), (Role::Active, 1));
        assert_eq!((cmds[0].k, cmds[0].controller_id), (19, ME));
        // Its report names the command it published (before, only a first answer counted).
        assert_eq!((standby.counts.sent, standby.counts.last_command_k), (1, Some(19)));
        assert_eq!(torque(&cmds[0]), torque(&active_sent.commands()[19]));
        // From then on it answers.
        standby.on_state(&state(20, 0), 501);
        assert_eq!(sent.commands().len(), 2);
    }

    #[test]
    fn a_standby_takes_over_when_the_followed_controller_s_token_vanishes() {
        let (mut standby, sent) = responder(ME, true);
        for k in 0..5 {
            standby.on_state(&state(k, OTHER), k);
        }
        // Some other controller leaving changes nothing; the followed one does.
        standby.bound_controller_left(0x1234);
        assert!(sent.commands().is_empty());
        standby.bound_controller_left(OTHER);
        let cmds = sent.commands();
        assert_eq!((cmds.len(), cmds[0].k), (1, 4), "the last state's command, at once");
        assert_eq!(standby.counts.last_command_k, Some(4));
        assert_eq!(cmds[0].recv_time_ns, 4, "with the state's original times");
        assert_eq!(standby.role, Role::Active);
    }

    #[test]
    fn a_standby_alone_takes_over_after_its_patience_and_a_returning_primary_stands_down() {
        let (mut standby, sent) = responder(ME, true);
        for k in 0..2 {
            standby.on_state(&state(k, 0), k);
        }
        assert!(sent.commands().is_empty(), "patient for takeover_after = 3 states");
        standby.on_state(&state(2, 0), 2);
        assert_eq!(sent.commands().len(), 1);
        // A primary that finds the plant bound to another stands by instead of fighting.
        let (mut primary, primary_sent) = responder(OTHER, false);
        primary.on_state(&state(0, ME), 0);
        assert!(primary_sent.commands().is_empty());
        assert_eq!((primary.role, primary.counts.stand_downs), (Role::Standby, 1));
    }

    #[test]
    fn the_lockstep_line_s_drops_are_counted_over_every_run() {
        let (mut r, _) = responder(ME, false);
        r.lockstep_line = Some(LinkEmulator::new(0, 0, 1.0, 7));
        for k in 0..5 {
            r.on_state(&state(k, 0), 10 + k);
        }
        assert_eq!(r.lockstep_drops(), 5);
        let config = ControllerAgentConfig::new(
            Keys::new("slidewire", "arm1").unwrap(),
            ControllerKind::AnfsmcAs.law(),
        );
        let served = super::super::serve(&config, &scenario()).unwrap();
        r.start_run(0x333, served, &scenario(), Some(LinkEmulator::new(0, 0, 1.0, 7)));
        r.on_state(&state_of(0x333, 0), 20);
        assert_eq!(r.lockstep_drops(), 6, "the first run's five are not forgotten");
    }

    #[test]
    fn the_last_telemetry_is_the_last_one_queued_not_one_dropped() {
        let (mut r, sent) = responder(ME, false);
        r.on_state(&state(0, 0), 1);
        assert_eq!(r.counts.last_telemetry_k, Some(0));
        sent.1.store(true, Ordering::Relaxed);
        r.on_state(&state(1, ME), 2);
        assert_eq!((sent.commands().len(), sent.telemetry().len()), (2, 1));
        assert_eq!(r.counts.last_telemetry_k, Some(0), "k = 1's telemetry was dropped");
    }

    #[test]
    fn an_over_long_state_is_malformed_not_unauthenticated() {
        let key = slidewire_protocol::AuthKey::from_bytes([7; slidewire_protocol::auth::KEY_LEN]);
        let sealer = Sealer::new(key, "slidewire/arm1/state");
        let (mut r, sent) = responder(ME, false);
        r.auth = Some(sealer.clone());
        let long = vec![0u8; MessageKind::State.max_len() + 1];
        let tag = sealer.tag(&long);
        assert!(!r.authenticate(&long, Some(&tag)));
        assert!(!r.authenticate(&long, None));
        assert_eq!((r.counts.rejected, r.alarms.unauthenticated.count), (2, 0));
        let real = state(0, 0);
        assert!(!r.authenticate(&real, None), "untagged");
        assert_eq!((r.counts.rejected, r.alarms.unauthenticated.count), (3, 1));
        let tag = sealer.tag(&real);
        assert!(r.authenticate(&real, Some(&tag)));
        r.on_state(&real, 1);
        assert_eq!(sent.commands().len(), 1, "a tagged state is answered");
    }

    /// State `k` of [`state`]'s trajectory with `q` moved by `dq` (a forgery).
    fn forged(k: u64, dq: f64) -> Vec<u8> {
        let mut s: StateSample = decode(&state(k, ME)).unwrap();
        s.q_rad[0] += dq;
        encode(&s).unwrap()
    }

    #[test]
    fn states_that_cannot_be_this_run_s_are_refused_and_the_real_ones_answered_as_without_them() {
        let (mut clean, clean_sent) = responder(ME, false);
        let (mut r, sent) = responder(ME, false);
        for k in 0..40 {
            clean.on_state(&state(k, ME), k);
            match k {
                // One period ahead of the real state, 0.5 rad off: impossible motion.
                10 => r.on_state(&forged(11, 0.5), k),
                // The same k as the real state just answered, 1 µrad off: a second source.
                20 => {
                    r.on_state(&state(k, ME), k);
                    r.on_state(&forged(20, 1e-6), k);
                    continue;
                }
                // Far ahead of the run: a jump.
                30 => r.on_state(&state(30_000, ME), k),
                // A forger feeding on its own forgeries: 1 to 100 periods ahead, 0.5 rad more
                // each (impossible motion within LOSS_BURST of the last state, a jump beyond).
                35 => (1..=100u64).for_each(|n| r.on_state(&forged(k + n, 0.5 * n as f64), k)),
                _ => {}
            }
            r.on_state(&state(k, ME), k);
        }
        let a = r.alarms;
        assert_eq!(
            (a.jumps.count, a.impossible_motion.count, a.second_source.count, r.counts.rejected),
            (2 + 100 - LOSS_BURST, LOSS_BURST, 1, 103)
        );
        // Nothing forged reached the law: the same commands, to the bit, as without them.
        let (cmds, clean_cmds) = (sent.commands(), clean_sent.commands());
        assert_eq!(cmds.iter().map(|c| c.k).collect::<Vec<_>>(), (0..40).collect::<Vec<_>>());
        for (c, d) in cmds.iter().zip(&clean_cmds) {
            assert_eq!((c.k, torque(c)), (d.k, torque(d)));
        }
        // A republish (other send time and binding, the same state) is still answered again.
        let mut again: StateSample = decode(&state(39, ME)).unwrap();
        (again.send_time_ns, again.bound_controller) = (12_345, 0);
        r.on_state(&encode(&again).unwrap(), 99);
        assert_eq!((sent.commands().len(), r.counts.repeats, r.counts.rejected), (41, 1, 103));
    }

    #[test]
    fn implausible_torques_are_counted_and_their_end_noticed() {
        use slidewire_plant::Vec2;
        let (mut r, _) = responder(ME, false);
        let z = Vec2::zeros();
        let out = |t: f64| ControlOutput::new(Vec2::new(t, 0.0), z, z, z, 0.0);
        r.check_output(0, &out(10.0));
        r.check_output(1, &out(2e6));
        r.check_output(2, &out(f64::NAN));
        assert_eq!((r.counts.implausible_commands, r.implausible_streak), (2, 2));
        r.check_output(3, &out(-1e6));
        assert_eq!((r.counts.implausible_commands, r.implausible_streak), (2, 0));
    }

    #[test]
    fn a_standby_that_joined_late_adopts_the_active_memory_from_its_telemetry() {
        let (mut active, active_sent) = responder(OTHER, false);
        let (mut late, late_sent) = responder(ME, true);
        let (mut deaf, _) = responder(ME + 1, true);
        for k in 0..300 {
            let bytes = state(k, OTHER);
            active.on_state(&bytes, k);
            if k >= 100 {
                late.on_state(&bytes, k);
                deaf.on_state(&bytes, k);
            }
            // The active controller's telemetry trails its commands by a sample or two.
            if k >= 102 {
                let t = active_sent.telemetry()[(k - 2) as usize].clone();
                late.on_peer_telemetry(&t);
            }
        }
        assert_eq!(late.counts.adoptions, 1, "adopted once, in step since");
        assert!(late_sent.commands().is_empty());
        let own = active_sent.commands()[299].clone();
        let adopted = late.last_cmd.clone().unwrap();
        assert_eq!((adopted.k, torque(&adopted)), (299, torque(&own)), "the active one's own");
        let drifted = deaf.last_cmd.clone().unwrap();
        assert_ne!(torque(&drifted), torque(&own), "without it, b̂ and ζ from a later start");
        // Telemetry of a controller it does not follow, or of itself, is ignored.
        let mut foreign = active_sent.telemetry()[298].clone();
        foreign.controller_id = 0x9999;
        foreign.b_hat = Some([1.0, 2.0, 3.0]);
        late.on_peer_telemetry(&foreign);
        assert_eq!(late.counts.adoptions, 1);
    }
}
