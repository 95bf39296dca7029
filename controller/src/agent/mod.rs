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
//!   by a pump thread at their wall-clock due times.//!
//! | file | concern |
//! |---|---|
//! | `config.rs` | [`ControllerAgentConfig`] |
//! | `handshake.rs` | waiting for the plant's run description |
//! | `respond.rs` | state in, law step, command and telemetry out |
//! | `injection.rs` | real-time latency injection (pump thread) |
//! | `report.rs` | [`ControllerRunReport`] |

mod config;
mod handshake;
mod injection;
mod report;
mod respond;

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use slidewire_protocol::inject::{LinkEmulator, stream_seed};
use slidewire_protocol::session::{
    declare_info_queryable, declare_loop_publisher, declare_telemetry_publisher, now_unix_ns,
};
use slidewire_protocol::{AgentKind, LoopMode, PROTOCOL_VERSION, RunInfo};
use tracing::{info, warn};
use zenoh::Wait as _;
use zenoh::sample::SampleKind;

pub use config::ControllerAgentConfig;
pub use report::ControllerRunReport;

use crate::params::ParamError;
use handshake::wait_for_plant;
use injection::pump_real_time;
use respond::Responder;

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
    let core = Arc::new(Mutex::new(Responder {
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
