//! The controller agent: one control law behind a Zenoh session.
//!
//! It learns the scenario from the plant's run description (the whole scenario file: nominal
//! model, reference, control period, actuator limit; and the loop mode), builds its law for it
//! or refuses it with the reason (`serve`), then answers every
//! [`StateSample`](slidewire_protocol::StateSample) with a [`Command`](slidewire_protocol::Command)
//! and publishes [`ControllerTelemetry`].
//!
//! Latency injection (see [`slidewire_protocol::inject`]):
//! - lockstep: the inbound and outbound emulation act together as one delay line on the states
//!   the law sees, counted in samples; every state still gets an immediate answer (carrying the
//!   torque computed from the state `d` samples older, or none yet), so the plant's lockstep wait
//!   completes. The plant thus applies at `k` the command computed from state `k − d`.
//! - real time: states wait in the inbound emulator and commands in the outbound one, released
//!   by a pump thread at their wall-clock due times.
//!
//! By default zenoh's receive callback answers each state inline (decode, law, command); with
//! another [`LoopWait`](slidewire_protocol::session::LoopWait) the callback stamps and queues the state ([`Inbox`]) and this thread
//! answers, spinning and/or parking as the policy says. Telemetry goes out through a publisher
//! thread of its own ([`TelemetryQueue`]), after the command.
//!
//! | file | concern |
//! |---|---|
//! | `config.rs` | [`ControllerAgentConfig`] |
//! | `handshake.rs` | waiting for the plant's run description |
//! | `respond.rs` | state in, law step, command and telemetry out; roles (active, standby) |
//! | `supervise.rs` | the plant's liveliness, new runs (restarted plant) |
//! | `injection.rs` | real-time latency injection (pump thread) |
//! | `lab.rs` | a lab's answering thread: one process's robots answered in bursts |
//! | `report.rs` | [`ControllerRunReport`] |

mod config;
mod handshake;
mod injection;
mod lab;
mod report;
mod respond;
mod supervise;

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use slidewire_protocol::keys::controller_id_of;
use slidewire_protocol::plausible::check_signals;
use slidewire_protocol::session::{
    Inbox, Recv, TelemetryQueue, TelemetryThread, WaitPolicy, attachment_of,
    declare_info_queryable, declare_loop_publisher, declare_telemetry_publisher, now_unix_ns,
    spawned_or_warn,
};
use slidewire_protocol::{
    AgentKind, ControllerTelemetry, LoopMode, MessageKind, PROTOCOL_VERSION, RunInfo, ScenarioInfo,
    Sealer, decode, fresh_id, id_hex,
};
use tracing::{error, info};
use zenoh::Wait as _;
use zenoh::sample::SampleKind;

pub use config::ControllerAgentConfig;
pub use report::ControllerRunReport;

use crate::params::{ParamError, ParamFileError};
use crate::reference::Reference;
use crate::scenario::{DescribedPlant, Scenario};
use handshake::{wait_for_command_subscriber, wait_for_dashboard, wait_for_plant};
use injection::pump_real_time;
use respond::{Responder, ResponderSetup, ZenohOutbox};
use supervise::{Supervisor, lockstep_line};

/// The controller agent failed.
#[derive(Debug, thiserror::Error)]
pub enum ControllerAgentError {
    /// The law could not be built.
    #[error(transparent)]
    Params(#[from] ParamError),
    /// The law's parameters could not be used.
    #[error(transparent)]
    ParamFile(#[from] ParamFileError),
    /// The law names signals that cannot be recorded.
    #[error("law `{law}`: {reason}")]
    Signals {
        /// The law.
        law: String,
        /// What is wrong with its signal names.
        reason: String,
    },
    /// A zenoh declaration failed.
    #[error("zenoh: {0}")]
    Zenoh(String),
    /// The plant's scenario cannot be served by this law.
    #[error("law `{law}` cannot serve the scenario of robot `{robot}`'s plant: {reason}")]
    Unservable {
        /// Robot id.
        robot: String,
        /// The law.
        law: String,
        /// Why (the scenario's field, or what the law needs).
        reason: String,
    },
    /// A restarted plant runs in another loop mode than the injection was wired for.
    #[error(
        "the plant of robot `{robot}` restarted in {now:?} mode, but this controller's latency injection was set up for {was:?}: restart the controller"
    )]
    ModeChanged {
        /// Robot id.
        robot: String,
        /// The first run's mode.
        was: LoopMode,
        /// The new run's mode.
        now: LoopMode,
    },
    /// No plant answered.
    #[error(
        "no plant answered within {waited:?}: missing {missing}. This controller: {reach}. If no plant runs, start `slidewire plant --robot {robot}`"
    )]
    NoPlant {
        /// Robot id.
        robot: String,
        /// How long we waited.
        waited: Duration,
        /// What was waited for (and the plants of other robots seen).
        missing: String,
        /// What the controller's session reached, and which side to check.
        reach: String,
    },
    /// The controller's thread panicked (a user's law, or a bug).
    #[error("the controller of robot `{robot}` panicked: {why}")]
    Panicked {
        /// Robot id.
        robot: String,
        /// The panic's message.
        why: String,
    },
}

// A law may produce exactly as many signals as the wire carries.
const _: () = assert!(crate::laws::MAX_SIGNALS == slidewire_protocol::plausible::MAX_SIGNALS);

/// What the controller serves on one run of the plant: the law built for the plant's scenario,
/// its checked signal names, and the reference it tracks.
pub(super) struct Served {
    pub(super) law: Box<dyn crate::Controller>,
    pub(super) signal_names: Vec<String>,
    pub(super) reference: Reference,
}

/// Reads the scenario of the plant's run description and builds the law for it; a scenario
/// that contradicts the description's own fields, or that the law cannot serve (it needs a
/// nominal model the scenario lacks, say), is refused with the reason.
pub(super) fn serve(
    config: &ControllerAgentConfig,
    info: &ScenarioInfo,
) -> Result<Served, ControllerAgentError> {
    let refuse = |reason: String| ControllerAgentError::Unservable {
        robot: config.keys.robot().to_owned(),
        law: config.law.name().to_owned(),
        reason,
    };
    let scenario = plant_scenario(info).map_err(refuse)?;
    let setup = scenario.law_setup(info.torque_limit_nm);
    let law = config.params.build(&config.law, &setup).map_err(|e| refuse(e.to_string()))?;
    let signal_names = checked_signal_names(law.as_ref())?;
    Ok(Served { law, signal_names, reference: scenario.reference })
}

/// The scenario a run description carries, checked against the description's own fields.
fn plant_scenario(info: &ScenarioInfo) -> Result<Scenario, String> {
    let plant = DescribedPlant {
        control_period_s: info.control_period_s,
        substeps: info.substeps,
        torque_limit_nm: info.torque_limit_nm,
        q0_rad: info.q0_rad,
        qdot0_rad_s: info.qdot0_rad_s,
    };
    Scenario::described(&info.scenario_toml, &plant)
}

/// The law's signal names, checked as the dashboard will check them.
pub(super) fn checked_signal_names(
    law: &dyn crate::Controller,
) -> Result<Vec<String>, ControllerAgentError> {
    let names = law.signal_names();
    let probe: Vec<slidewire_protocol::Signal> =
        names.iter().map(|n| slidewire_protocol::Signal { name: n.clone(), value: 0.0 }).collect();
    slidewire_protocol::plausible::check_signals(&probe).map_err(|e| {
        ControllerAgentError::Signals { law: law.name().to_owned(), reason: e.to_string() }
    })?;
    Ok(names)
}

/// A received state: zenoh's sample and its arrival time (Unix ns, stamped in the callback).
type Arrival = (zenoh::sample::Sample, u64);

/// Capacity of the state hand-off queue; beyond it, states are dropped (counted in the
/// report's `state_queue_drops`), so zenoh's receive thread never blocks on the law.
const STATE_QUEUE: usize = 1024;

/// How often the answering thread looks at the plant's liveliness and the stop flag.
const LIVELINESS_POLL: Duration = Duration::from_millis(20);

pub(super) fn zerr(e: impl std::fmt::Display) -> ControllerAgentError {
    ControllerAgentError::Zenoh(e.to_string())
}

/// Runs one controller per configuration on `session`, every robot's controller from one
/// process (`slidewire controller --robots`), each on a thread of its own, and returns each
/// run in the order given (as [`run_controller`] returns it). One session serves them all:
/// in a lab whose robots share a plant process, the states of a tick arrive together and one
/// zenoh wake-up answers them all. Each controller has its own id, law, counts and telemetry.
/// Each robot's commands go out as its configuration says ([`ControllerAgentConfig::express`]):
/// express by default, as one robot's (docs/performance.md, "A lab on one host").
///
/// In real time, the robots that answer in zenoh's callback (`--wait callback`, the default,
/// or `callback-spin`) and inject no latency are answered by one thread for the process
/// instead, which sends the commands of the states that arrived together in one burst: one
/// zenoh batch per link, the last command express (see `lab.rs`).
pub fn run_controllers(
    session: &zenoh::Session,
    configs: &[ControllerAgentConfig],
    stop: &AtomicBool,
) -> Vec<Result<ControllerRunReport, ControllerAgentError>> {
    let lab_stop = AtomicBool::new(false);
    let (queue, inbox) = lab::lab_queue(configs.len());
    // One telemetry thread for the lab (one per robot woke eight times as often).
    let telemetry = (configs.len() > 1).then(|| TelemetryThread::for_lab("controller")).flatten();
    let telemetry = telemetry.as_ref();
    std::thread::scope(|scope| {
        let lab_thread = (configs.len() > 1)
            .then(|| {
                std::thread::Builder::new()
                    .name("controller-lab".into())
                    .spawn_scoped(scope, || lab::run_lab(inbox, &lab_stop))
            })
            .and_then(|spawned| {
                let instead = "each robot answers in zenoh's callback";
                spawned_or_warn(spawned, "the lab's answering thread", instead)
            });
        let lab = lab_thread.is_some().then_some(&queue);
        let runs: Vec<_> = configs
            .iter()
            .map(|config| {
                let run = move || run_controller_in(session, config, stop, lab, telemetry);
                (config, scope.spawn(run))
            })
            .collect();
        let reports: Vec<_> = runs
            .into_iter()
            .map(|(config, run)| {
                run.join().unwrap_or_else(|payload| {
                    let why = slidewire_protocol::session::panic_message(&*payload);
                    Err(ControllerAgentError::Panicked {
                        robot: config.keys.robot().to_owned(),
                        why,
                    })
                })
            })
            .collect();
        lab_stop.store(true, Ordering::Relaxed);
        if let Some(Err(payload)) = lab_thread.map(std::thread::ScopedJoinHandle::join) {
            let why = slidewire_protocol::session::panic_message(&*payload);
            error!("the lab's answering thread panicked: {why}");
        }
        reports
    })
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
    run_controller_in(session, config, stop, None, None)
}

/// [`run_controller`], its real-time states answered by a lab's thread where `lab` is given
/// and the robot answers in zenoh's callback without injection, its telemetry published by
/// `telemetry` where given ([`run_controllers`]).
fn run_controller_in(
    session: &zenoh::Session,
    config: &ControllerAgentConfig,
    stop: &AtomicBool,
    lab: Option<&lab::LabQueue>,
    telemetry: Option<&TelemetryThread>,
) -> Result<ControllerRunReport, ControllerAgentError> {
    let keys = &config.keys;
    let controller_id = fresh_id();
    let info = RunInfo {
        protocol_version: PROTOCOL_VERSION,
        robot: keys.robot().to_owned(),
        agent: AgentKind::Controller,
        run_id: 0,
        instance_id: controller_id,
        scenario: None,
        controller: Some(config.law.name().to_owned()),
        parameters_toml: config.params.effective_toml(&config.law)?,
        started_time_ns: now_unix_ns(),
        software_version: env!("CARGO_PKG_VERSION").to_owned(),
    };
    let auth = config.auth.as_ref();
    let _info = declare_info_queryable(session, keys.info(AgentKind::Controller), &info, auth)
        .map_err(ControllerAgentError::Zenoh)?;
    let Some(plant) = wait_for_plant(session, config, stop)? else {
        if stop.load(Ordering::Relaxed) {
            return Ok(ControllerRunReport::default());
        }
        return Err(ControllerAgentError::NoPlant {
            robot: keys.robot().to_owned(),
            waited: config.wait_for_plant,
            missing: handshake::missing_plant(session, config),
            reach: slidewire_protocol::session::StartupWait::diagnosis(session),
        });
    };
    let scenario = plant.scenario.clone();
    let Served { law, signal_names, reference } = serve(config, &scenario)?;
    info!(
        robot = keys.robot(),
        controller = config.law.name(),
        id = id_hex(controller_id),
        role = if config.standby { "standby" } else { "primary" },
        run = id_hex(plant.run_id),
        mode = ?scenario.mode,
        period_s = scenario.control_period_s,
        limit_nm = ?scenario.torque_limit_nm,
        "controller running"
    );
    let cmd_pub = declare_loop_publisher(session, keys.command(), config.express)
        .map_err(ControllerAgentError::Zenoh)?;
    let telemetry_pub = declare_telemetry_publisher(session, keys.controller_telemetry())
        .map_err(ControllerAgentError::Zenoh)?;
    if config.wait_for_dashboard && !wait_for_dashboard(session, config, stop)? {
        return Ok(ControllerRunReport::default());
    }
    wait_for_command_subscriber(&cmd_pub)?;
    let period = Duration::from_secs_f64(scenario.control_period_s);
    let injected = !(config.inject_in.is_ideal() && config.inject_out.is_ideal());
    let real_time_injection = injected && scenario.mode == LoopMode::RealTime;
    let wait = config.wait;
    // Who answers: the injection pump (real-time injection), this thread (an inbox policy), or
    // zenoh's callback.
    let policy = if real_time_injection { Some(WaitPolicy::Park) } else { wait.policy() };
    let lab = lab.filter(|_| policy.is_none() && scenario.mode == LoopMode::RealTime).cloned();
    let (tx, mut inbox) = Inbox::<Arrival>::bounded(STATE_QUEUE, policy.unwrap_or_default());
    let standing_by = Arc::new(AtomicBool::new(config.standby));
    // A lab's burst sends all but its last command batched (`lab.rs`).
    let commands_followed = match &lab {
        Some(_) if config.express => Some(
            declare_loop_publisher(session, keys.command(), false)
                .map_err(ControllerAgentError::Zenoh)?,
        ),
        _ => None,
    };
    let out = ZenohOutbox {
        commands: cmd_pub,
        commands_followed,
        telemetry: TelemetryQueue::on(telemetry, "controller", telemetry_pub, auth)
            .map_err(zerr)?,
        buf: Vec::with_capacity(256),
        sealer: auth.map(|k| Sealer::new(k.clone(), keys.command())),
    };
    let core = Arc::new(Mutex::new(Responder::new(
        ResponderSetup {
            robot: keys.robot().to_owned(),
            controller_id,
            run_id: plant.run_id,
            served: Served { law, signal_names, reference },
            lockstep_line: lockstep_line(config, &scenario),
            scenario: scenario.clone(),
            telemetry: config.telemetry,
            standby: config.standby,
            takeover_after: config.takeover_after,
            queue_drops: inbox.drop_counter(),
            standing_by: standing_by.clone(),
            auth: auth.map(|k| Sealer::new(k.clone(), keys.state())),
        },
        Box::new(out),
    )));
    let received = Arc::new(AtomicU64::new(0));
    let answered_by_lab = lab.is_some();
    let sub = {
        let core = core.clone();
        let received = received.clone();
        let drops = inbox.drop_counter();
        session
            .declare_subscriber(keys.state())
            .callback(move |sample| {
                let recv_ns = now_unix_ns();
                received.fetch_add(1, Ordering::Relaxed);
                if let Some(lab) = &lab {
                    lab.offer(&core, sample, recv_ns, &drops);
                } else if policy.is_some() {
                    tx.offer((sample, recv_ns));
                } else if let Ok(mut core) = core.lock() {
                    core.on_sample(&sample, recv_ns);
                }
            })
            .wait()
            .map_err(zerr)?
    };
    // A standby keeps the active controller's memory from its telemetry (decoded here, outside
    // the lock, and only while standing by: an active controller's own echo costs a load).
    let _peers = {
        let core = core.clone();
        let robot = keys.robot().to_owned();
        let sealer = auth.map(|k| Sealer::new(k.clone(), keys.controller_telemetry()));
        session
            .declare_subscriber(keys.controller_telemetry())
            .callback(move |sample| {
                if !standing_by.load(Ordering::Relaxed) {
                    return;
                }
                let payload = sample.payload().to_bytes();
                // Only the robot's own controllers' memory is adopted.
                if let Some(s) = &sealer
                    && s.check(
                        MessageKind::ControllerTelemetry,
                        &payload,
                        attachment_of(&sample).as_deref(),
                    )
                    .is_err()
                {
                    return;
                }
                let Ok(t) = decode::<ControllerTelemetry>(&payload) else {
                    return;
                };
                if t.robot == robot
                    && check_signals(&t.signals).is_ok()
                    && let Ok(mut c) = core.lock()
                {
                    c.on_peer_telemetry(&t);
                }
            })
            .wait()
            .map_err(zerr)?
    };
    // A standby takes over the moment the controller it follows loses its token.
    let _controllers = {
        let core = core.clone();
        session
            .liveliness()
            .declare_subscriber(keys.alive_controllers())
            .callback(move |s| {
                if s.kind() == SampleKind::Delete
                    && let Some(id) = controller_id_of(s.key_expr().as_str())
                    && id != controller_id
                    && let Ok(mut c) = core.lock()
                {
                    c.bound_controller_left(id);
                }
            })
            .wait()
            .map_err(zerr)?
    };
    // Alive means ready: the state subscription is declared before the token, so a plant that
    // sees the token knows its first state will be heard.
    let _token = session
        .liveliness()
        .declare_token(keys.alive_controller(controller_id))
        .wait()
        .map_err(zerr)?;
    let plant_alive = session
        .liveliness()
        .declare_subscriber(keys.alive_plant())
        .history(true)
        .wait()
        .map_err(zerr)?;
    info!(robot = keys.robot(), wait = wait.as_str(), "controller answering");
    let mut watch = Supervisor::new(session, config, core.clone(), plant_alive, scenario);
    let (mut drops, mut queue_drops) = (0, 0);
    if real_time_injection {
        let core = core.clone();
        let (inject_in, inject_out, seed) = (config.inject_in, config.inject_out, config.seed);
        let stop_pump = Arc::new(AtomicBool::new(false));
        let flag = stop_pump.clone();
        let handle =
            std::thread::Builder::new().name("controller-injection".into()).spawn(move || {
                let d =
                    pump_real_time(&core, &mut inbox, &inject_in, &inject_out, period, seed, &flag);
                (d, inbox.dropped())
            });
        let watched = watch.watch(LIVELINESS_POLL, false, stop);
        stop_pump.store(true, Ordering::Relaxed);
        if let Ok(Ok((d, q))) = handle.map(|h| h.join()) {
            drops += d;
            queue_drops += q;
        }
        watched?;
    } else if policy.is_some() {
        // This thread answers: between states it checks the plant's liveliness and `stop`.
        let mut next_check = Instant::now() + LIVELINESS_POLL;
        let lock = || {
            core.lock().map_err(|_| ControllerAgentError::Zenoh("controller state poisoned".into()))
        };
        while !stop.load(Ordering::Relaxed) {
            match inbox.recv_until(next_check) {
                Recv::Message((sample, recv_ns)) => {
                    lock()?.on_sample(&sample, recv_ns);
                    if Instant::now() < next_check {
                        continue;
                    }
                }
                Recv::Timeout => {}
                // The state subscription closed: no state will come again.
                Recv::Disconnected => break,
            }
            next_check = Instant::now() + LIVELINESS_POLL;
            if watch.check(None)? {
                break;
            }
        }
        queue_drops += inbox.dropped();
    } else {
        // zenoh's callback answers, or a lab's thread (which no thread spins beside).
        watch.watch(LIVELINESS_POLL, wait.spins_beside() && !answered_by_lab, stop)?;
        queue_drops += inbox.dropped();
    }
    drop(sub);
    let scenario = watch.scenario.clone();
    drop(watch);
    let mut core =
        core.lock().map_err(|_| ControllerAgentError::Zenoh("controller state poisoned".into()))?;
    drops += core.lockstep_drops();
    let telemetry = core.out.finish();
    // The run is over: its states still missing are missed.
    core.states.close(None);
    let states_missed = core.states_missed();
    let n = core.counts;
    Ok(ControllerRunReport {
        controller_id: id_hex(controller_id),
        steps: n.steps,
        shadow_steps: n.shadow_steps,
        states_missed,
        states_repeated: n.repeats,
        takeovers: n.takeovers,
        stand_downs: n.stand_downs,
        memory_adoptions: n.adoptions,
        implausible_commands: n.implausible_commands,
        states_jumping_ahead: core.alarms.jumps.count,
        states_impossible_motion: core.alarms.impossible_motion.count,
        states_second_source: core.alarms.second_source.count,
        states_unauthenticated: core.alarms.unauthenticated.count,
        runs: n.runs,
        last_command_k: n.last_command_k,
        last_telemetry_k: n.last_telemetry_k,
        states_received: received.load(Ordering::Relaxed),
        states_rejected: n.rejected,
        commands_sent: n.sent,
        injected_drops: drops,
        state_queue_drops: queue_drops,
        telemetry,
        last_output: core.last_output,
        scenario: Some(scenario),
    })
}
