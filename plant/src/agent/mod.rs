//! The plant agent: the simulated arm behind a Zenoh session.
//!
//! Thin shell around [`Plant`](crate::Plant), [`CommandGate`](crate::supervisor::CommandGate) and [`Watchdog`](crate::supervisor::Watchdog): it publishes
//! [`StateSample`](slidewire_protocol::StateSample)s, receives [`Command`](slidewire_protocol::Command)s, applies them, and
//! publishes [`PlantTelemetry`](slidewire_protocol::PlantTelemetry). Key expressions come from
//! [`Keys`](slidewire_protocol::Keys). Two loop modes:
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
//! Zenoh's synchronous API throughout (no async runtime is needed). Zenoh's receive callback
//! stamps each command on arrival. In lockstep [`PlantAgentConfig::lockstep_wait`] says who
//! runs the loop: by default ([`LoopWait::CallbackSpin`]) the callback runs it and the calling
//! thread spins beside it, watching for timeouts (with [`LoopWait::Callback`] it sleeps between
//! its checks); with the other policies the callback queues each command ([`Inbox`], bounded,
//! drops counted) and the calling thread takes it from the queue, spinning, parking, or
//! spinning for a bounded time learned from the recent round trips and then parking. In real
//! time the calling thread paces the loop and drains the queue once per period. Telemetry goes
//! out through a publisher thread of its own ([`TelemetryQueue`]), never in front of the next
//! state.
//!
//! [`TelemetryQueue`]: slidewire_protocol::session::TelemetryQueue
//!
//! | file | concern |
//! |---|---|
//! | `config.rs` | [`PlantAgentConfig`], [`Timing`] |
//! | `handshake.rs` | run description, liveliness, waiting for the controller |
//! | `loop_state.rs` | what one sample does, shared by both loops |
//! | `lockstep.rs` | the lockstep loop |
//! | `realtime.rs` | the real-time loop |
//! | `clock.rs` | clock-offset estimate ([`ClockSync`]) |
//! | `delay.rs` | delay percentiles ([`DelayHistogram`]) |
//! | `report.rs` | [`PlantRunReport`], [`NetworkReport`], [`PlantRecord`] |

mod clock;
mod config;
mod delay;
mod handshake;
mod lockstep;
mod loop_state;
mod realtime;
mod report;

use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::Duration;

use slidewire_protocol::session::{
    Inbox, LoopWait, TelemetryThread, WaitPolicy, now_unix_ns, panic_message,
};
use slidewire_protocol::{AgentKind, EndReason, LoopMode, fresh_id, id_hex};
use tracing::{info, warn};
use zenoh::Wait as _;

pub use clock::{ClockSync, Exchange};
pub use config::{PlantAgentConfig, Timing};
pub use delay::DelayHistogram;
pub use report::{NetworkReport, PlantRecord, PlantRunReport, RecordSink};

use crate::PlantError;
use handshake::{announce, wait_for_controller};
use lockstep::{Arrival, Lockstep, run_lockstep, take_state};
use loop_state::{LoopState, declare_publishers};
use realtime::run_real_time;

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
        "no controller for robot `{robot}` appeared within {waited:?}. This plant: {reach}. If no controller runs, start `slidewire controller --robot {robot}`"
    )]
    NoController {
        /// Robot id.
        robot: String,
        /// How long we waited.
        waited: Duration,
        /// What the plant's session reached, and which side to check.
        reach: String,
    },
    /// Lockstep: no command with a torque from any controller for the give-up time.
    #[error(
        "no command with a torque from any controller of robot `{robot}` for {silent:?} (since k = {since_k}; {timeouts} lockstep timeouts): the controller is gone, giving up. Start a controller (`slidewire controller --robot {robot}`) and then the plant again, or raise --give-up"
    )]
    ControllerGone {
        /// Robot id.
        robot: String,
        /// How long no command came.
        silent: Duration,
        /// The first sample without a command.
        since_k: u64,
        /// Lockstep timeouts of the run.
        timeouts: u64,
    },
    /// A message could not be encoded.
    #[error(transparent)]
    Encode(#[from] slidewire_protocol::wire::EncodeError),
    /// The configuration cannot be run or described on the wire.
    #[error("the plant cannot run this scenario: {0}")]
    Scenario(String),
    /// Real time: the run ended without a single period run on a controller's command.
    #[error(
        "no controller's command was applied in any of the {periods} periods of robot `{robot}`'s run (all ran on the safe torque). This plant: {reach}. Start `slidewire controller --robot {robot}` before the run ends, or check that it connects to this plant"
    )]
    NoCommandApplied {
        /// Robot id.
        robot: String,
        /// Periods run.
        periods: u64,
        /// What the plant's session reached.
        reach: String,
    },
    /// A thread of the loop panicked (a user's plant model or record sink, or a bug).
    #[error("the plant's loop panicked: {0}")]
    Panicked(String),
}

/// A plant run that failed, with what it had done until then.
///
/// `report` holds every figure of the samples run before the failure (`None` only when the run
/// failed before its loop started: a refused configuration, no controller in time), so a failed
/// run keeps its record: the CLI writes it to `--json` with the error beside it.
#[derive(Debug, thiserror::Error)]
#[error("{error}")]
pub struct PlantRunFailed {
    /// Why the run failed.
    pub error: PlantAgentError,
    /// The run up to the failure.
    pub report: Option<Box<PlantRunReport>>,
}

impl From<PlantAgentError> for PlantRunFailed {
    fn from(error: PlantAgentError) -> Self {
        Self { error, report: None }
    }
}

pub(super) fn zerr(e: impl std::fmt::Display) -> PlantAgentError {
    PlantAgentError::Zenoh(e.to_string())
}

/// Refuses, before anything is declared, a configuration the loop cannot run or whose run
/// description a controller would refuse as implausible (so the reason is told here, once).
fn check_config(config: &PlantAgentConfig, run_id: u64) -> Result<(), PlantAgentError> {
    config.plant.validate()?;
    // A fixed injected delay (both directions) of the whole run or more: no command could ever
    // answer a state, and the run would be the safe torque throughout.
    let period = config.period();
    let (out, inn) =
        (config.inject_out.delay.samples(period), config.inject_in.delay.samples(period));
    let round_trip = out.saturating_add(inn);
    if round_trip >= config.samples && config.inject_in_trace.is_none() {
        return Err(PlantAgentError::Scenario(format!(
            "an injected delay of {round_trip} samples (states {}, commands {}) is not shorter \
             than the run ({} samples): no command could ever reach the plant; give delays \
             below {} samples in all or a longer --duration",
            config.inject_out.delay, config.inject_in.delay, config.samples, config.samples
        )));
    }
    if config.safe_torque == crate::SafeTorque::GravityHold && config.nominal.is_none() {
        return Err(PlantAgentError::Scenario(
            "the gravity-hold safe torque needs a nominal model".into(),
        ));
    }
    let info = handshake::run_info(config, run_id);
    slidewire_protocol::plausible::check_run_info(&info, config.keys.robot(), AgentKind::Plant)
        .map_err(|e| PlantAgentError::Scenario(format!("its run description: {e}")))
}

/// Capacity of the command hand-off queue; beyond it, samples are dropped (counted in the
/// report's `command_queue_drops`), so zenoh's receive thread never blocks on the plant.
const COMMAND_QUEUE: usize = 1024;

/// Runs the plant agent on `session` until `config.samples` samples are done or `stop` is set.
///
/// Blocks the calling thread (run it on a dedicated thread from async code).
pub fn run_plant(
    session: &zenoh::Session,
    config: &PlantAgentConfig,
    stop: &AtomicBool,
) -> Result<PlantRunReport, PlantRunFailed> {
    run_plant_into(session, config, stop, None)
}

/// [`run_plant`], handing every sample to `sink` as it happens.
///
/// However the loop ends, its figures are kept: a failure in it (the controller gone, a zenoh
/// error, a panic of the plant model or the sink, a real-time run in which no command was ever
/// applied) returns [`PlantRunFailed`] with the report up to its last sample, and `sink` has
/// seen every sample run.
pub fn run_plant_into(
    session: &zenoh::Session,
    config: &PlantAgentConfig,
    stop: &AtomicBool,
    sink: Option<Box<dyn RecordSink>>,
) -> Result<PlantRunReport, PlantRunFailed> {
    run_plant_in(session, config, stop, sink, None)
}

/// [`run_plant_into`], its telemetry published by `telemetry` (a lockstep lab's thread) where
/// given, else by a thread of its own.
fn run_plant_in(
    session: &zenoh::Session,
    config: &PlantAgentConfig,
    stop: &AtomicBool,
    sink: Option<Box<dyn RecordSink>>,
    telemetry: Option<&TelemetryThread>,
) -> Result<PlantRunReport, PlantRunFailed> {
    let mut robot = Robot::declare(session, config, sink, telemetry)?;
    let found = wait_for_controller(session, config, &|| robot.matching(), stop)?;
    if !found && config.mode == LoopMode::Lockstep {
        if stop.load(Ordering::Relaxed) {
            let dropped = robot.inbox.dropped();
            return Ok(take_state(&robot.driver)?.finish(EndReason::Interrupted, dropped));
        }
        return Err(PlantRunFailed::from(PlantAgentError::NoController {
            robot: config.keys.robot().to_owned(),
            waited: config.wait_for_controller,
            reach: slidewire_protocol::session::StartupWait::diagnosis(session),
        }));
    }
    robot.starting(found, stop);
    // A panic in the loop (a user's plant model or sink) must not take the run's figures with
    // it: the state is taken back from the (then poisoned) driver below.
    let ended = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| match config.mode {
        LoopMode::Lockstep => {
            let inbox = robot.policy.is_some().then_some(&mut robot.inbox);
            run_lockstep(&robot.driver, config, inbox, stop)
        }
        LoopMode::RealTime => {
            run_robots_real_time(&mut [&mut robot], stop).pop().unwrap_or(Ok(true))
        }
    }))
    .unwrap_or_else(|payload| Err(PlantAgentError::Panicked(panic_message(&*payload))));
    robot.finish(session, ended)
}

/// The lockstep robots of a lab that ask for [`LoopWait::CallbackSpin`] wait
/// [`LoopWait::Adaptive`] instead (one thread spinning beside each robot's callback would hold
/// every core of the host); returns how many were changed.
fn lab_waits<'a>(robots: impl Iterator<Item = &'a mut PlantAgentConfig>) -> usize {
    let mut changed = 0;
    for config in robots.filter(|c| c.lockstep_wait.spins_beside()) {
        config.lockstep_wait = LoopWait::Adaptive;
        changed += 1;
    }
    changed
}

/// Runs one plant per configuration on `session`, every robot of a lab from one process, and
/// returns each robot's run in the order given (each as [`run_plant_into`] returns it).
///
/// In real time one pacing thread (the calling one) runs them all, closing each robot's period
/// in turn at every tick: one sleep and one spin per period for the whole lab. Every robot
/// must then have the same control period and timing (those of the first; a robot that
/// differs is refused, the others run). In lockstep each robot's loop has a thread of its own.
/// A robot that asks for [`LoopWait::CallbackSpin`] in a lockstep lab waits
/// [`LoopWait::Adaptive`] (logged). Robots of one process must be of one mode. Each robot has
/// its own keys, run id,
/// controller, command queue, watchdog, counts and sink; a robot whose plant fails ends alone.
/// Each robot's states go out as its configuration says ([`PlantAgentConfig::express`]):
/// express by default, as one robot's (batched, zenoh held them back for up to a millisecond
/// under load, and 1–5 % of a lab's commands came late; docs/performance.md); in real time a
/// tick's states leave in one burst (one zenoh batch per link, the last state express). The
/// robots of a lab share one telemetry thread.
pub fn run_plants(
    session: &zenoh::Session,
    mut robots: Vec<(PlantAgentConfig, Option<Box<dyn RecordSink>>)>,
    stop: &AtomicBool,
) -> Vec<Result<PlantRunReport, PlantRunFailed>> {
    let Some(mode) = robots.first().map(|(c, _)| c.mode) else { return Vec::new() };
    let n = robots.len();
    if n > 1 && mode == LoopMode::Lockstep {
        let spinning = lab_waits(robots.iter_mut().map(|(c, _)| c));
        if spinning > 0 {
            info!(
                "{spinning} of {n} robots asked for --wait callback-spin: a lab in lockstep waits \
                 adaptive instead (one spinning thread per robot would hold every core)"
            );
        }
    }
    if robots.iter().any(|(c, _)| c.mode != mode) {
        return robots
            .iter()
            .map(|_| {
                Err(PlantRunFailed::from(PlantAgentError::Scenario(
                    "the robots of one plant process run in one mode (all lockstep or all real \
                     time)"
                        .into(),
                )))
            })
            .collect();
    }
    if robots.len() == 1
        && let Some((config, sink)) = robots.pop()
    {
        return vec![run_plant_into(session, &config, stop, sink)];
    }
    // One telemetry thread for the lab (one per robot woke eight times as often).
    let telemetry = TelemetryThread::for_lab("plant");
    if mode == LoopMode::Lockstep {
        let telemetry = telemetry.as_ref();
        return std::thread::scope(|scope| {
            let runs: Vec<_> = robots
                .into_iter()
                .map(|(config, sink)| {
                    scope.spawn(move || run_plant_in(session, &config, stop, sink, telemetry))
                })
                .collect();
            runs.into_iter()
                .map(|run| {
                    run.join().unwrap_or_else(|payload| {
                        Err(PlantAgentError::Panicked(panic_message(&*payload)).into())
                    })
                })
                .collect()
        });
    }
    let (period, timing) = (robots[0].0.period(), robots[0].0.timing);
    // Each robot declared (or refused), in the given order.
    let mut declared: Vec<Result<Robot, PlantRunFailed>> = robots
        .into_iter()
        .map(|(config, sink)| {
            if config.period() != period || config.timing != timing {
                return Err(PlantAgentError::Scenario(format!(
                    "robot `{}` runs at {:?} with {:?} timing, the first robot of this plant \
                     process at {period:?} with {timing:?}: one pacing thread paces them all",
                    config.keys.robot(),
                    config.period(),
                    config.timing
                ))
                .into());
            }
            Robot::declare(session, &config, sink, telemetry.as_ref())
        })
        .collect();
    for robot in declared.iter_mut().filter_map(|r| r.as_mut().ok()) {
        let found = wait_for_controller(session, &robot.config, &|| robot.matching(), stop);
        match found {
            Ok(found) => robot.starting(found, stop),
            Err(e) => robot.refused = Some(e),
        }
    }
    // The robots that start, in their order; the loop's ends come back in the same order.
    let mut ready: Vec<&mut Robot> = declared
        .iter_mut()
        .filter_map(|r| r.as_mut().ok())
        .filter(|r| r.refused.is_none())
        .collect();
    let count = ready.len();
    let ended = std::panic::catch_unwind(std::panic::AssertUnwindSafe(|| {
        run_robots_real_time(&mut ready, stop)
    }))
    .unwrap_or_else(|payload| {
        let why = panic_message(&*payload);
        (0..count).map(|_| Err(PlantAgentError::Panicked(why.clone()))).collect()
    });
    let mut ended = ended.into_iter();
    declared
        .into_iter()
        .map(|robot| {
            let mut robot = robot?;
            let end = match robot.refused.take() {
                Some(e) => Err(e),
                None => ended.next().unwrap_or(Ok(true)),
            };
            robot.finish(session, end)
        })
        .collect()
}

/// One robot of a plant process, declared on the session: its loop state (behind the lockstep
/// driver), command subscription and queue, liveliness token and run description.
struct Robot {
    config: PlantAgentConfig,
    driver: Arc<Mutex<Lockstep>>,
    inbox: Inbox<Arrival>,
    /// How the loop waits on the queue; `None`: zenoh's callback runs the loop (lockstep).
    policy: Option<WaitPolicy>,
    subscription: Option<zenoh::pubsub::Subscriber<()>>,
    _announced: (zenoh::liveliness::LivelinessToken, zenoh::query::Queryable<()>),
    /// Why the robot did not start (its wait for a controller failed).
    refused: Option<PlantAgentError>,
}

impl Robot {
    /// Checks `config`, declares the robot's publishers, subscription, token and description;
    /// its telemetry is published by `telemetry` (a lab's), or by a thread of its own.
    fn declare(
        session: &zenoh::Session,
        config: &PlantAgentConfig,
        sink: Option<Box<dyn RecordSink>>,
        telemetry: Option<&TelemetryThread>,
    ) -> Result<Self, PlantRunFailed> {
        let keys = &config.keys;
        let run_id = fresh_id();
        check_config(config, run_id)?;
        info!(robot = keys.robot(), "run {}", id_hex(run_id));
        let sending = (config.express, config.mode == LoopMode::RealTime);
        let pubs = declare_publishers(session, keys, config.auth.as_ref(), sending, telemetry)?;
        let received = Arc::new(AtomicU64::new(0));
        // zenoh's callback only stamps and queues (or, with `LoopWait::Callback` in lockstep,
        // runs the loop itself); the queue's drops are counted in the report.
        let policy = match config.mode {
            LoopMode::Lockstep => config.lockstep_wait.policy(),
            // The real-time loop drains the queue once per period: it never waits on it.
            LoopMode::RealTime => Some(WaitPolicy::Park),
        };
        let (tx, inbox) = Inbox::<Arrival>::bounded(COMMAND_QUEUE, policy.unwrap_or_default());
        let controllers = session
            .liveliness()
            .declare_subscriber(keys.alive_controllers())
            .history(true)
            .wait()
            .map_err(zerr)?;
        let mut state = LoopState::new(
            config.clone(),
            pubs,
            received.clone(),
            run_id,
            controllers,
            inbox.drop_counter(),
        )?;
        state.sink = sink;
        let driver = Arc::new(Mutex::new(Lockstep::new(state)));
        let subscription = {
            let driver = driver.clone();
            let in_callback = policy.is_none();
            session
                .declare_subscriber(keys.command())
                .callback(move |sample| {
                    let arrival = now_unix_ns();
                    received.fetch_add(1, Ordering::Relaxed);
                    if !in_callback {
                        tx.offer((sample, arrival));
                    } else if let Ok(mut d) = driver.lock() {
                        d.on_command(&sample, arrival);
                    }
                })
                .wait()
                .map_err(zerr)?
        };
        let announced = announce(session, config, run_id)?;
        Ok(Self {
            config: config.clone(),
            driver,
            inbox,
            policy,
            subscription: Some(subscription),
            _announced: announced,
            refused: None,
        })
    }

    /// Whether the robot's state publisher has a matching subscriber.
    fn matching(&self) -> bool {
        self.driver.lock().ok().and_then(|d| d.matching()).unwrap_or(false)
    }

    /// Says the loop starts (with the safe torque, in real time, if no controller is there).
    fn starting(&self, found: bool, stop: &AtomicBool) {
        let config = &self.config;
        if !found && !stop.load(Ordering::Relaxed) {
            warn!(robot = config.keys.robot(), "no controller yet; starting with the safe torque");
        }
        info!(
            robot = config.keys.robot(),
            mode = ?config.mode,
            samples = config.samples,
            lockstep_wait = config.lockstep_wait.as_str(),
            "plant running"
        );
    }

    /// Ends the robot's run as its loop `ended` (interrupted or not, or failed): the report up
    /// to its last sample, with the error if any.
    fn finish(
        mut self,
        session: &zenoh::Session,
        ended: Result<bool, PlantAgentError>,
    ) -> Result<PlantRunReport, PlantRunFailed> {
        drop(self.subscription.take());
        let reason = match ended {
            Ok(true) => EndReason::Interrupted,
            Ok(false) => EndReason::Completed,
            Err(_) => EndReason::Failed,
        };
        let report = take_state(&self.driver)?.finish(reason, self.inbox.dropped());
        let config = &self.config;
        let error = match ended {
            Err(error) => Some(error),
            Ok(interrupted) => {
                let periods = report.network.samples_run;
                let applied = periods - report.network.safe_torque_periods.min(periods);
                (config.mode == LoopMode::RealTime && !interrupted && periods > 0 && applied == 0)
                    .then(|| PlantAgentError::NoCommandApplied {
                        robot: config.keys.robot().to_owned(),
                        periods,
                        reach: slidewire_protocol::session::StartupWait::diagnosis(session),
                    })
            }
        };
        match error {
            None => Ok(report),
            Some(error) => Err(PlantRunFailed { error, report: Some(Box::new(report)) }),
        }
    }
}

/// The real-time loop of `robots` on this thread; each robot's end in their order.
fn run_robots_real_time(
    robots: &mut [&mut Robot],
    stop: &AtomicBool,
) -> Vec<Result<bool, PlantAgentError>> {
    if stop.load(Ordering::Relaxed) {
        return robots.iter().map(|_| Ok(true)).collect();
    }
    let mut guards = Vec::with_capacity(robots.len());
    for robot in robots.iter() {
        match robot.driver.lock() {
            Ok(guard) => guards.push(guard),
            Err(_) => {
                let poisoned = "the plant state was poisoned before the loop";
                return robots
                    .iter()
                    .map(|_| Err(PlantAgentError::Panicked(poisoned.into())))
                    .collect();
            }
        }
    }
    let mut states = Vec::with_capacity(guards.len());
    for guard in guards.iter_mut() {
        match guard.state.as_mut() {
            Some(state) => states.push(state),
            None => {
                return robots
                    .iter()
                    .map(|_| Err(PlantAgentError::Zenoh("the plant state was lost".into())))
                    .collect();
            }
        }
    }
    let mut looped: Vec<realtime::Robot> = states
        .into_iter()
        .zip(robots.iter())
        .map(|(state, robot)| realtime::Robot::new(state, &robot.inbox))
        .collect();
    let interrupted = run_real_time(&mut looped, stop);
    looped
        .into_iter()
        .map(|r| match r.failed {
            Some(e) => Err(e),
            None => Ok(interrupted),
        })
        .collect()
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_lab_in_lockstep_spins_no_thread_per_robot() {
        let config = || {
            let keys = slidewire_protocol::Keys::new("slidewire", "arm1").unwrap();
            PlantAgentConfig::new(keys, crate::PlantConfig::default(), 10)
        };
        assert_eq!(config().lockstep_wait, LoopWait::CallbackSpin, "the default");
        let mut robots = [LoopWait::CallbackSpin, LoopWait::Park, LoopWait::CallbackSpin]
            .map(|w| PlantAgentConfig { lockstep_wait: w, ..config() });
        assert_eq!(lab_waits(robots.iter_mut()), 2);
        let waits = robots.map(|c| c.lockstep_wait);
        assert_eq!(waits, [LoopWait::Adaptive, LoopWait::Park, LoopWait::Adaptive]);
    }
}
