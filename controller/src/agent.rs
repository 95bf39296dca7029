//! The controller agent: one control law behind a Zenoh session.
//!
//! It learns the scenario from the plant's run description (control period, actuator limit,
//! loop mode), then answers every [`StateSample`] with a [`Command`] and publishes
//! [`ControllerTelemetry`]. The law runs inline in zenoh's receive callback (no thread hop) when
//! no latency is injected.
//!
//! Latency injection (see [`slidewire_protocol::inject`]):
//! - lockstep: the inbound and outbound emulation act together as one delay line on the states
//!   the law sees, counted in samples; every state still gets an immediate answer (carrying the
//!   torque computed from the state `d` samples older, or none yet), so the plant's lockstep wait
//!   completes. The plant thus applies at `k` the command computed from state `k − d`.
//! - real time: states wait in the inbound emulator and commands in the outbound one, released
//!   by a pump thread at their wall-clock due times.

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use slidewire_plant::ArmParams;
use slidewire_plant::integrator::JointState;
use slidewire_protocol::inject::{LinkEmulator, LinkSpec, stream_seed};
use slidewire_protocol::session::{
    declare_info_queryable, declare_loop_publisher, declare_telemetry_publisher, fetch_run_info,
    now_unix_ns,
};
use slidewire_protocol::{
    AgentKind, Command, ControllerTelemetry, Keys, LoopMode, PROTOCOL_VERSION, RunInfo,
    ScenarioInfo, StateSample, decode, encode_into,
};
use tracing::{debug, info, warn};
use zenoh::Wait as _;
use zenoh::sample::SampleKind;

use crate::laws::{ControlOutput, Controller, ControllerKind};
use crate::params::{ControllerParams, ParamError};
use crate::reference::Reference;

/// Everything the controller agent needs.
#[derive(Clone, Debug)]
pub struct ControllerAgentConfig {
    /// Keys of this robot.
    pub keys: Keys,
    /// Which law.
    pub kind: ControllerKind,
    /// Its parameters.
    pub params: ControllerParams,
    /// The nominal model the law uses.
    pub nominal: ArmParams,
    /// The reference to track.
    pub reference: Reference,
    /// Emulation of the state direction (inbound).
    pub inject_in: LinkSpec,
    /// Emulation of the command direction (outbound).
    pub inject_out: LinkSpec,
    /// Seed of the emulation.
    pub seed: u64,
    /// Publish [`ControllerTelemetry`] for every state.
    pub telemetry: bool,
    /// How long to wait for the plant's run description before giving up.
    pub wait_for_plant: Duration,
    /// Stop when the plant's liveliness token goes away (after it was seen).
    pub exit_when_plant_leaves: bool,
    /// Wait for a dashboard's liveliness token before answering states (so that it records the
    /// controller's telemetry from the first sample).
    pub wait_for_dashboard: bool,
}

impl ControllerAgentConfig {
    /// Defaults for `keys` and `kind`: the paper's parameters and reference, no injection.
    pub fn new(keys: Keys, kind: ControllerKind) -> Self {
        Self {
            keys,
            kind,
            params: ControllerParams::default(),
            nominal: ArmParams::PAPER_NOMINAL,
            reference: Reference::Paper,
            inject_in: LinkSpec::default(),
            inject_out: LinkSpec::default(),
            seed: 0,
            telemetry: true,
            wait_for_plant: Duration::from_secs(30),
            exit_when_plant_leaves: true,
            wait_for_dashboard: false,
        }
    }
}

/// What a controller run produced.
#[derive(Clone, Debug, Default)]
pub struct ControllerRunReport {
    /// States the law was stepped with.
    pub steps: u64,
    /// Samples received on the state key.
    pub states_received: u64,
    /// State samples refused (malformed, other version, other robot, non-finite).
    pub states_rejected: u64,
    /// Commands published.
    pub commands_sent: u64,
    /// Messages the injector dropped.
    pub injected_drops: u64,
    /// The law's output at the last state.
    pub last_output: Option<ControlOutput>,
    /// The plant's scenario as it described it.
    pub scenario: Option<ScenarioInfo>,
}

/// The controller agent failed.
#[derive(Debug, thiserror::Error)]
pub enum ControllerAgentError {
    /// The law could not be built.
    #[error(transparent)]
    Params(#[from] ParamError),
    /// A zenoh declaration failed.
    #[error("zenoh: {0}")]
    Zenoh(String),
    /// No plant answered.
    #[error(
        "no plant for robot `{robot}` answered within {waited:?}; start `slidewire plant --robot {robot}` and connect this controller to it"
    )]
    NoPlant {
        /// Robot id.
        robot: String,
        /// How long we waited.
        waited: Duration,
    },
}

fn zerr(e: impl std::fmt::Display) -> ControllerAgentError {
    ControllerAgentError::Zenoh(e.to_string())
}

/// Everything the receive path needs, behind one lock (uncontended: one state at a time).
struct Core {
    robot: String,
    law: Box<dyn Controller>,
    reference: Reference,
    dt_s: f64,
    telemetry: bool,
    cmd_pub: zenoh::pubsub::Publisher<'static>,
    telemetry_pub: zenoh::pubsub::Publisher<'static>,
    buf: Vec<u8>,
    /// Lockstep delay line of states (in samples), if any.
    lockstep_line: Option<LinkEmulator<StateSample>>,
    last_output: Option<ControlOutput>,
    steps: u64,
    rejected: u64,
    sent: u64,
}

/// A computed command, before it is sent.
struct Outgoing {
    cmd: Command,
    telemetry: Option<ControllerTelemetry>,
}

impl Core {
    /// Steps the law with `state`, returning the command and telemetry.
    fn compute(&mut self, state: &StateSample, answers: &StateSample, recv_ns: u64) -> Outgoing {
        let started = Instant::now();
        let x = JointState { q: state.q_rad.into(), qdot: state.qdot_rad_s.into() };
        let r = self.reference.sample(state.t_s);
        let out = self.law.step(&x, &r, self.dt_s);
        let compute_ns = u64::try_from(started.elapsed().as_nanos()).unwrap_or(u64::MAX);
        self.steps += 1;
        self.last_output = Some(out);
        let telemetry = self.telemetry.then(|| ControllerTelemetry {
            robot: self.robot.clone(),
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
        });
        Outgoing {
            cmd: self.answer(answers, Some(state.k), Some(out.tau_nm.into()), recv_ns),
            telemetry,
        }
    }

    fn answer(
        &self,
        answers: &StateSample,
        from_k: Option<u64>,
        torque: Option<[f64; 2]>,
        recv_ns: u64,
    ) -> Command {
        Command {
            robot: self.robot.clone(),
            k: answers.k,
            computed_from_k: from_k.unwrap_or(answers.k),
            torque_nm: torque,
            state_send_time_ns: answers.send_time_ns,
            recv_time_ns: recv_ns,
            send_time_ns: 0,
        }
    }

    fn send(&mut self, mut out: Outgoing) {
        if out.cmd.send_time_ns == 0 {
            out.cmd.send_time_ns = now_unix_ns();
        }
        if encode_into(&out.cmd, &mut self.buf).is_ok() {
            match self.cmd_pub.put(self.buf.as_slice()).wait() {
                Ok(()) => self.sent += 1,
                Err(e) => warn!("command publish failed: {e}"),
            }
        }
        if let Some(t) = out.telemetry
            && encode_into(&t, &mut self.buf).is_ok()
            && let Err(e) = self.telemetry_pub.put(self.buf.as_slice()).wait()
        {
            debug!("telemetry publish failed: {e}");
        }
    }

    /// Decodes and checks a state sample.
    fn accept(&mut self, bytes: &[u8]) -> Option<StateSample> {
        match decode::<StateSample>(bytes) {
            Ok(s)
                if s.robot == self.robot
                    && s.q_rad.iter().chain(&s.qdot_rad_s).all(|v| v.is_finite()) =>
            {
                Some(s)
            }
            Ok(s) => {
                self.rejected += 1;
                debug!(robot = %s.robot, k = s.k, "rejected state: wrong robot or non-finite");
                None
            }
            Err(e) => {
                self.rejected += 1;
                debug!("rejected state: {e}");
                None
            }
        }
    }

    /// The whole receive path without real-time injection.
    fn on_state(&mut self, bytes: &[u8], recv_ns: u64) {
        let Some(state) = self.accept(bytes) else { return };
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

/// Waits for the plant's run description.
fn wait_for_plant(
    session: &zenoh::Session,
    config: &ControllerAgentConfig,
    stop: &AtomicBool,
) -> Result<Option<ScenarioInfo>, ControllerAgentError> {
    let deadline = Instant::now() + config.wait_for_plant;
    let mut logged = false;
    while Instant::now() < deadline && !stop.load(Ordering::Relaxed) {
        let replies = fetch_run_info(
            session,
            &config.keys.info(AgentKind::Plant),
            Duration::from_millis(500),
        )
        .map_err(ControllerAgentError::Zenoh)?;
        for reply in replies {
            match reply {
                Ok(RunInfo { scenario: Some(s), .. }) => return Ok(Some(s)),
                Ok(_) => {}
                Err(e) => warn!(
                    robot = config.keys.robot(),
                    "the plant's run description is unreadable: {e}"
                ),
            }
        }
        if !logged {
            info!(robot = config.keys.robot(), "waiting for the plant");
            logged = true;
        }
        // fetch_run_info returns at once when nobody answers: pace the retries.
        std::thread::sleep(Duration::from_millis(50));
    }
    Ok(None)
}

/// Runs the controller agent on `session` until `stop` is set or (with
/// `exit_when_plant_leaves`) the plant goes away.
///
/// Blocks the calling thread.
pub fn run_controller(
    session: &zenoh::Session,
    config: &ControllerAgentConfig,
    stop: &AtomicBool,
) -> Result<ControllerRunReport, ControllerAgentError> {
    let keys = &config.keys;
    let info = RunInfo {
        protocol_version: PROTOCOL_VERSION,
        robot: keys.robot().to_owned(),
        agent: AgentKind::Controller,
        scenario: None,
        controller: Some(config.kind.as_str().to_owned()),
        parameters_toml: config.params.to_toml_string_for(config.kind),
        started_time_ns: now_unix_ns(),
        software_version: env!("CARGO_PKG_VERSION").to_owned(),
    };
    let _info = declare_info_queryable(session, keys.info(AgentKind::Controller), &info)
        .map_err(ControllerAgentError::Zenoh)?;
    let Some(scenario) = wait_for_plant(session, config, stop)? else {
        if stop.load(Ordering::Relaxed) {
            return Ok(ControllerRunReport::default());
        }
        return Err(ControllerAgentError::NoPlant {
            robot: keys.robot().to_owned(),
            waited: config.wait_for_plant,
        });
    };
    let law = config.params.build(config.kind, config.nominal, scenario.torque_limit_nm)?;
    info!(
        robot = keys.robot(),
        controller = config.kind.as_str(),
        mode = ?scenario.mode,
        period_s = scenario.control_period_s,
        limit_nm = ?scenario.torque_limit_nm,
        "controller running"
    );
    let cmd_pub =
        declare_loop_publisher(session, keys.command()).map_err(ControllerAgentError::Zenoh)?;
    let telemetry_pub = declare_telemetry_publisher(session, keys.controller_telemetry())
        .map_err(ControllerAgentError::Zenoh)?;
    if config.wait_for_dashboard {
        let dashboards = session
            .liveliness()
            .declare_subscriber(slidewire_protocol::keys::dashboard_alive(keys.prefix(), "*"))
            .history(true)
            .wait()
            .map_err(zerr)?;
        let deadline = Instant::now() + config.wait_for_plant;
        loop {
            match dashboards.recv_timeout(Duration::from_millis(50)) {
                Ok(Some(s)) if s.kind() == SampleKind::Put => break,
                _ if stop.load(Ordering::Relaxed) => return Ok(ControllerRunReport::default()),
                _ if Instant::now() >= deadline => {
                    warn!(robot = keys.robot(), "no dashboard appeared; running without one");
                    break;
                }
                _ => {}
            }
        }
    }
    // The plant subscribes to commands before it answers queries: wait until that
    // subscription has reached us, so the first command is not lost.
    let deadline = Instant::now() + Duration::from_secs(5);
    while !cmd_pub.matching_status().wait().map_err(zerr)?.matching() && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(2));
    }
    let period = Duration::from_secs_f64(scenario.control_period_s);
    let injected = !(config.inject_in.is_ideal() && config.inject_out.is_ideal());
    let lockstep_line = (injected && scenario.mode == LoopMode::Lockstep).then(|| {
        LinkEmulator::in_samples_series(
            &config.inject_in,
            &config.inject_out,
            period,
            stream_seed(config.seed, "controller"),
        )
    });
    let core = Arc::new(Mutex::new(Core {
        robot: keys.robot().to_owned(),
        law,
        reference: config.reference,
        dt_s: scenario.control_period_s,
        telemetry: config.telemetry,
        cmd_pub,
        telemetry_pub,
        buf: Vec::with_capacity(256),
        lockstep_line,
        last_output: None,
        steps: 0,
        rejected: 0,
        sent: 0,
    }));
    let received = Arc::new(AtomicU64::new(0));
    let real_time_injection = injected && scenario.mode == LoopMode::RealTime;
    let (pump_tx, pump_rx) = std::sync::mpsc::channel::<(Vec<u8>, u64)>();
    let sub = {
        let core = core.clone();
        let received = received.clone();
        session
            .declare_subscriber(keys.state())
            .callback(move |sample| {
                let recv_ns = now_unix_ns();
                received.fetch_add(1, Ordering::Relaxed);
                let bytes = sample.payload().to_bytes();
                if real_time_injection {
                    let _ = pump_tx.send((bytes.into_owned(), recv_ns));
                } else if let Ok(mut core) = core.lock() {
                    core.on_state(&bytes, recv_ns);
                }
            })
            .wait()
            .map_err(zerr)?
    };
    // Alive means ready: the state subscription is declared before the token, so a plant that
    // sees the token knows its first state will be heard.
    let _token = session
        .liveliness()
        .declare_token(keys.alive(AgentKind::Controller))
        .wait()
        .map_err(zerr)?;
    let mut drops = 0;
    let plant_alive = session
        .liveliness()
        .declare_subscriber(keys.alive(AgentKind::Plant))
        .history(true)
        .wait()
        .map_err(zerr)?;
    let pump = real_time_injection.then(|| {
        let core = core.clone();
        let (inject_in, inject_out, seed) = (config.inject_in, config.inject_out, config.seed);
        let stop_pump = Arc::new(AtomicBool::new(false));
        let flag = stop_pump.clone();
        let handle =
            std::thread::Builder::new().name("controller-injection".into()).spawn(move || {
                pump_real_time(&core, &pump_rx, &inject_in, &inject_out, period, seed, &flag)
            });
        (handle, stop_pump)
    });
    let mut plant_seen = false;
    while !stop.load(Ordering::Relaxed) {
        match plant_alive.recv_timeout(Duration::from_millis(50)) {
            Ok(Some(s)) if s.kind() == SampleKind::Put => plant_seen = true,
            Ok(Some(_)) => {
                info!(robot = keys.robot(), "the plant left");
                if config.exit_when_plant_leaves && plant_seen {
                    break;
                }
            }
            Ok(None) => {}
            Err(_) => break,
        }
    }
    drop(sub);
    if let Some((handle, flag)) = pump {
        flag.store(true, Ordering::Relaxed);
        if let Ok(Ok(d)) = handle.map(|h| h.join()) {
            drops += d;
        }
    }
    let core =
        core.lock().map_err(|_| ControllerAgentError::Zenoh("controller state poisoned".into()))?;
    drops += core.lockstep_line.as_ref().map_or(0, LinkEmulator::dropped);
    Ok(ControllerRunReport {
        steps: core.steps,
        states_received: received.load(Ordering::Relaxed),
        states_rejected: core.rejected,
        commands_sent: core.sent,
        injected_drops: drops,
        last_output: core.last_output,
        scenario: Some(scenario),
    })
}

/// Real-time injection: holds states and commands in wall-clock emulators and releases them
/// when due. Returns the number of dropped messages.
fn pump_real_time(
    core: &Mutex<Core>,
    arrivals: &std::sync::mpsc::Receiver<(Vec<u8>, u64)>,
    inject_in: &LinkSpec,
    inject_out: &LinkSpec,
    period: Duration,
    seed: u64,
    stop: &AtomicBool,
) -> u64 {
    let origin = Instant::now();
    let now_ns = || u64::try_from(origin.elapsed().as_nanos()).unwrap_or(u64::MAX);
    // A held state counts as arriving when released, a held command as sent when computed:
    // emulated delay is network delay in the plant's round-trip figures.
    let mut states: LinkEmulator<StateSample> =
        LinkEmulator::in_nanos(inject_in, period, stream_seed(seed, "controller/in"));
    let mut commands: LinkEmulator<Outgoing> =
        LinkEmulator::in_nanos(inject_out, period, stream_seed(seed, "controller/out"));
    while !stop.load(Ordering::Relaxed) {
        let now = now_ns();
        let next = [states.next_due(), commands.next_due()].into_iter().flatten().min();
        let wait =
            next.map_or(Duration::from_millis(20), |d| Duration::from_nanos(d.saturating_sub(now)));
        match arrivals.recv_timeout(wait.min(Duration::from_millis(20))) {
            Ok((bytes, _arrival)) => {
                let Ok(mut c) = core.lock() else { break };
                if let Some(s) = c.accept(&bytes) {
                    let _ = states.push(now_ns(), s);
                }
            }
            Err(std::sync::mpsc::RecvTimeoutError::Timeout) => {}
            Err(std::sync::mpsc::RecvTimeoutError::Disconnected) => break,
        }
        let now = now_ns();
        let Ok(mut c) = core.lock() else { break };
        while let Some(s) = states.pop_due(now) {
            let released = now_unix_ns();
            let mut out = c.compute(&s, &s, released);
            out.cmd.send_time_ns = now_unix_ns();
            let _ = commands.push(now, out);
        }
        while let Some(out) = commands.pop_due(now) {
            c.send(out);
        }
    }
    states.dropped() + commands.dropped()
}
