//! What the controller's main thread watches while states are answered: the plant's
//! liveliness (a plant that leaves ends the run unless told to stay; a plant that comes back
//! is a new run) and runs to confirm (states of an unknown run id are answered only once the
//! plant's run description confirms it; then the law starts afresh).

use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use slidewire_protocol::inject::{LinkEmulator, stream_seed};
use slidewire_protocol::session::hold;
use slidewire_protocol::{LoopMode, ScenarioInfo, StateSample, id_hex};
use tracing::{info, warn};
use zenoh::handlers::FifoChannelHandler;
use zenoh::sample::{Sample, SampleKind};

use super::handshake::{PlantRun, fetch_plant_run};
use super::respond::Responder;
use super::{ControllerAgentConfig, ControllerAgentError};

/// How long a run the plant did not confirm is refused before it is asked about again.
const REFUSED_RUN_RETRY: Duration = Duration::from_secs(1);

/// The lockstep delay line of a run's states, when a lockstep delay is injected.
pub(super) fn lockstep_line(
    config: &ControllerAgentConfig,
    scenario: &ScenarioInfo,
) -> Option<LinkEmulator<StateSample>> {
    let injected = !(config.inject_in.is_ideal() && config.inject_out.is_ideal());
    (injected && scenario.mode == LoopMode::Lockstep).then(|| {
        LinkEmulator::in_samples_series(
            &config.inject_in,
            &config.inject_out,
            Duration::from_secs_f64(scenario.control_period_s),
            stream_seed(config.seed, "controller"),
        )
    })
}

/// The main thread's watch.
pub(super) struct Supervisor<'a> {
    pub(super) session: &'a zenoh::Session,
    pub(super) config: &'a ControllerAgentConfig,
    pub(super) core: Arc<Mutex<Responder>>,
    pub(super) plant_alive: zenoh::pubsub::Subscriber<FifoChannelHandler<Sample>>,
    /// The mode of the first run: the answering wiring was chosen for it.
    pub(super) mode: LoopMode,
    pub(super) scenario: ScenarioInfo,
    plant_seen: bool,
    refused: Option<(u64, Instant)>,
    /// When the plant left mid-run (it has [`plant_grace`](ControllerAgentConfig::plant_grace)
    /// to come back).
    left_at: Option<Instant>,
}

impl<'a> Supervisor<'a> {
    pub(super) fn new(
        session: &'a zenoh::Session,
        config: &'a ControllerAgentConfig,
        core: Arc<Mutex<Responder>>,
        plant_alive: zenoh::pubsub::Subscriber<FifoChannelHandler<Sample>>,
        scenario: ScenarioInfo,
    ) -> Self {
        Self {
            session,
            config,
            core,
            plant_alive,
            mode: scenario.mode,
            scenario,
            plant_seen: false,
            refused: None,
            left_at: None,
        }
    }

    fn lock(&self) -> Result<std::sync::MutexGuard<'_, Responder>, ControllerAgentError> {
        self.core
            .lock()
            .map_err(|_| ControllerAgentError::Zenoh("controller state poisoned".into()))
    }

    /// Returns at `stop` or when the run should end (the plant left, unless told to stay),
    /// looking every `poll`: between looks this thread blocks on the plant's liveliness, or,
    /// with `spin` ([`LoopWait::CallbackSpin`]), spins (yielding) so that the receive threads
    /// answering in zenoh's callback wake on a running core.
    ///
    /// [`LoopWait::CallbackSpin`]: slidewire_protocol::session::inbox::LoopWait::CallbackSpin
    pub(super) fn watch(
        &mut self,
        poll: Duration,
        spin: bool,
        stop: &AtomicBool,
    ) -> Result<(), ControllerAgentError> {
        while !stop.load(Ordering::Relaxed) {
            let wait = if spin {
                hold(Instant::now() + poll, stop);
                None
            } else {
                Some(poll)
            };
            if self.check(wait)? {
                break;
            }
        }
        Ok(())
    }

    /// One look (waiting at most `wait` for a liveliness change, or none): returns whether
    /// the run should end.
    pub(super) fn check(&mut self, wait: Option<Duration>) -> Result<bool, ControllerAgentError> {
        let event = match wait {
            Some(d) => self.plant_alive.recv_timeout(d),
            None => self.plant_alive.try_recv(),
        };
        match event {
            Ok(Some(s)) if s.kind() == SampleKind::Put => {
                self.plant_seen = true;
                if self.left_at.take().is_some() {
                    info!(robot = self.config.keys.robot(), "the plant is back");
                }
                // A plant (re)started, or came back: learn its run before its first state.
                self.follow_plant(None)?;
            }
            Ok(Some(_)) => {
                let robot = self.config.keys.robot();
                if !(self.config.exit_when_plant_leaves && self.plant_seen) {
                    info!(robot, "the plant left");
                } else if self.lock()?.run_complete() {
                    info!(robot, "the plant left at the end of its run");
                    return Ok(true);
                } else {
                    warn!(
                        robot,
                        "the plant left mid-run: waiting up to {:?} for it to come back (--plant-grace)",
                        self.config.plant_grace
                    );
                    self.left_at = Some(Instant::now());
                }
            }
            Ok(None) => {}
            Err(_) => return Ok(true),
        }
        if let Some(at) = self.left_at
            && at.elapsed() >= self.config.plant_grace
        {
            warn!(
                robot = self.config.keys.robot(),
                "the plant did not come back within {:?}: ending", self.config.plant_grace
            );
            return Ok(true);
        }
        let pending = self.lock()?.pending_run();
        if let Some(run) = pending {
            self.follow_plant(Some(run))?;
        }
        Ok(false)
    }

    /// Asks the plant for its run; starts it if it is new (and, with `expected`, only if it is
    /// that one: otherwise the states claiming it are refused).
    fn follow_plant(&mut self, expected: Option<u64>) -> Result<(), ControllerAgentError> {
        let robot = self.config.keys.robot();
        if let (Some(run), Some((refused, at))) = (expected, self.refused)
            && run == refused
            && at.elapsed() < REFUSED_RUN_RETRY
        {
            self.lock()?.refuse_pending(run);
            return Ok(());
        }
        let current = self.lock()?.run_id;
        let answer = fetch_plant_run(self.session, self.config)?;
        match (answer, expected) {
            (Some(run), _) if run.run_id == current => {
                if let Some(e) = expected {
                    self.refuse(e, "the plant says its run is still the current one");
                }
            }
            (Some(run), Some(e)) if run.run_id != e => {
                self.refuse(e, &format!("the plant's run is {}", id_hex(run.run_id)));
            }
            (Some(run), _) => self.start(run)?,
            (None, Some(e)) => self.refuse(e, "no plant run description answered"),
            (None, None) => warn!(robot, "a plant appeared but gave no run description"),
        }
        Ok(())
    }

    fn refuse(&mut self, run: u64, why: &str) {
        warn!(
            robot = self.config.keys.robot(),
            "refusing states of run {}: {why} (forged, or a plant that is gone)",
            id_hex(run)
        );
        self.refused = Some((run, Instant::now()));
        if let Ok(mut c) = self.core.lock() {
            c.refuse_pending(run);
        }
    }

    /// Starts the plant's new run: re-reads its scenario, builds the law afresh.
    fn start(&mut self, run: PlantRun) -> Result<(), ControllerAgentError> {
        let injected = !(self.config.inject_in.is_ideal() && self.config.inject_out.is_ideal());
        if injected && run.scenario.mode != self.mode {
            return Err(ControllerAgentError::ModeChanged {
                robot: self.config.keys.robot().to_owned(),
                was: self.mode,
                now: run.scenario.mode,
            });
        }
        let c = self.config;
        let served = super::serve(c, &run.scenario)?;
        let line = lockstep_line(c, &run.scenario);
        info!(
            robot = c.keys.robot(),
            mode = ?run.scenario.mode,
            period_s = run.scenario.control_period_s,
            limit_nm = ?run.scenario.torque_limit_nm,
            "new run {}: scenario re-read, law reset to its initial state",
            id_hex(run.run_id)
        );
        self.lock()?.start_run(run.run_id, served, &run.scenario, line);
        self.scenario = run.scenario;
        Ok(())
    }
}
