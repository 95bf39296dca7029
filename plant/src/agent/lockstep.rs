//! The lockstep loop: publish state `k`, wait (bounded by `lockstep_timeout`) for the command
//! that answers it, apply it over `[t_k, t_{k+1})`, advance. With no injected delay this is the
//! offline loop to the bit; a timeout applies the safe torque for that sample and unbinds the
//! controller. When no command with a torque has answered a sample for `lockstep_give_up`, the
//! controller is gone: the run ends with [`PlantAgentError::ControllerGone`] instead of waiting
//! one timeout per sample for the rest of it.
//!
//! A command without a torque answering the awaited sample ("nothing reached me yet": a
//! controller's emulated delay line filling) closes it on the safe torque, as the offline loop
//! runs the samples before the first delayed command, but it binds nobody and feeds neither
//! clock: a bound controller that answers only that for `lockstep_timeout` is unbound as if it
//! were silent (a hot standby takes over), and after `lockstep_give_up` the run gives up. Only
//! the answer to the awaited sample counts: a duplicate answer to an earlier one feeds nothing.
//!
//! When the bound controller's liveliness token vanishes while the plant waits for its
//! command, the plant publishes the awaited state again (now saying nobody is bound), so that
//! a hot standby that takes over answers it at once.

use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use slidewire_protocol::WatchdogState;
use slidewire_protocol::session::{Inbox, Recv, attachment_of, hold};
use tracing::warn;
use zenoh::Wait as _;

use super::loop_state::LoopState;
use super::{PlantAgentConfig, PlantAgentError};
use crate::Vec2;
use crate::supervisor::ValidCommand;

/// Takes the loop state back for the report, also from a driver a panic poisoned (what the
/// loop had counted until then is still there).
pub(super) fn take_state(driver: &Mutex<Lockstep>) -> Result<LoopState, PlantAgentError> {
    driver
        .lock()
        .unwrap_or_else(std::sync::PoisonError::into_inner)
        .state
        .take()
        .ok_or_else(|| PlantAgentError::Zenoh("the lockstep state was lost".into()))
}

/// The lockstep loop, driven by command arrivals: whoever receives the command that answers the
/// current sample (the plant's thread from its inbox, or zenoh's callback with
/// `LoopWait::Callback`) closes the sample, integrates, and publishes the next state;
/// [`run_lockstep`] applies the safe torque when a command is overdue.
pub(super) struct Lockstep {
    pub(super) state: Option<LoopState>,
    /// The state sample whose command we wait for.
    pub(super) awaiting: Option<u64>,
    pub(super) tick: u64,
    pub(super) tau_prev: Vec2,
    pub(super) done: bool,
    pub(super) error: Option<PlantAgentError>,
    /// When a command with a torque last answered the awaited sample (or the loop started),
    /// and the first sample after it.
    pub(super) torque_at: (Instant, u64),
}

impl Lockstep {
    pub(super) fn new(state: LoopState) -> Self {
        Self {
            state: Some(state),
            awaiting: None,
            tick: 0,
            tau_prev: Vec2::zeros(),
            done: false,
            error: None,
            torque_at: (Instant::now(), 0),
        }
    }

    /// Follows the controllers' liveliness; if the bound one left while we wait for its
    /// command, publishes the awaited state again for whoever takes over.
    pub(super) fn watch_controllers(&mut self) {
        let Some(st) = self.state.as_mut() else { return };
        if st.watch_controllers()
            && self.awaiting == Some(self.tick)
            && st.out_link.is_ideal()
            && let Err(e) = st.publish_state(self.tick, self.tau_prev)
        {
            self.fail(e);
        }
    }

    pub(super) fn matching(&self) -> Option<bool> {
        let st = self.state.as_ref()?;
        st.pubs.state.matching_status().wait().ok().map(|m| m.matching())
    }

    pub(super) fn fail(&mut self, e: PlantAgentError) {
        if let Some(st) = self.state.as_mut() {
            st.mark_end();
        }
        self.error = Some(e);
        self.done = true;
    }

    /// Integrates the current sample with the command that answered it (or none), and moves
    /// to the next one.
    pub(super) fn close_tick(
        &mut self,
        cmd: Option<(ValidCommand, u64)>,
        timed_out: bool,
    ) -> Result<(), PlantAgentError> {
        let Some(st) = self.state.as_mut() else { return Ok(()) };
        let k = self.tick;
        if let Some((c, arrival)) = &cmd {
            st.account(c, *arrival);
        }
        let held = st.deliver_lockstep(k, cmd.map(|(c, _)| c));
        let held = if timed_out { None } else { held };
        self.tau_prev = st.step(held.as_ref(), WatchdogState::Ok, None)?;
        self.tick += 1;
        Ok(())
    }

    /// Publishes states until one is actually sent (and awaits its command) or the run ends.
    pub(super) fn open_tick(&mut self) -> Result<(), PlantAgentError> {
        loop {
            let Some(st) = self.state.as_mut() else { return Ok(()) };
            if self.tick >= st.config.samples {
                st.mark_end();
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

    pub(super) fn on_command(&mut self, sample: &zenoh::sample::Sample, arrival: u64) {
        if self.done {
            return;
        }
        let Some(st) = self.state.as_mut() else { return };
        let tag = attachment_of(sample);
        let Some(cmd) = st.admit(&sample.payload().to_bytes(), tag.as_deref()) else { return };
        if Some(cmd.k) != self.awaiting {
            return;
        }
        let now = Instant::now();
        let torque = cmd.torque_nm.is_some();
        if torque {
            self.torque_at = (now, cmd.k + 1);
        }
        self.awaiting = None;
        if let Err(e) = self.close_tick(Some((cmd, arrival)), false).and_then(|()| self.open_tick())
        {
            self.fail(e);
            return;
        }
        if !torque {
            self.check_silence(now, false);
        }
    }

    /// How long no command with a torque answered the awaited sample, at `now` (plus the wait
    /// that just timed out, if `timed_out`): unbinds the controller past the lockstep timeout,
    /// gives up past the give-up time. Returns whether the run gave up.
    fn check_silence(&mut self, now: Instant, timed_out: bool) -> bool {
        let Some(st) = self.state.as_mut() else { return false };
        let (since, from_k) = self.torque_at;
        let wait = if timed_out { st.config.lockstep_timeout } else { Duration::ZERO };
        let silent = now.duration_since(since).max(wait);
        if silent >= st.config.lockstep_give_up {
            let e = PlantAgentError::ControllerGone {
                robot: st.config.keys.robot().to_owned(),
                silent,
                since_k: from_k,
                timeouts: st.net.timeouts,
            };
            self.fail(e);
            return true;
        }
        if !timed_out && silent >= st.config.lockstep_timeout && st.gate.bound().is_some() {
            st.unbind("it answered without a torque for the lockstep timeout");
        }
        false
    }

    pub(super) fn on_timeout(&mut self) {
        let Some(st) = self.state.as_mut() else { return };
        st.net.timeouts += 1;
        if self.check_silence(Instant::now(), true) {
            return;
        }
        let Some(st) = self.state.as_mut() else { return };
        warn!(
            robot = st.config.keys.robot(),
            k = self.tick,
            "no command within {:?}: safe torque",
            st.config.lockstep_timeout
        );
        st.unbind("no command within the lockstep timeout");
        self.awaiting = None;
        if let Err(e) = self.close_tick(None, true).and_then(|()| self.open_tick()) {
            self.fail(e);
        }
    }
}

/// A received command: zenoh's sample and its arrival time (Unix ns, stamped in the callback).
pub(super) type Arrival = (zenoh::sample::Sample, u64);

/// Starts the lockstep loop and watches it: applies the safe torque when a command is overdue,
/// stops on `stop`. With an `inbox` (every policy but [`LoopWait::Callback`] and
/// [`LoopWait::CallbackSpin`]), the calling thread takes the commands from it and runs the loop
/// itself; without, zenoh's callback runs the loop and this thread only watches, sleeping
/// between its checks or, with [`LoopWait::CallbackSpin`], spinning. Returns whether it was
/// interrupted.
///
/// [`LoopWait::Callback`]: slidewire_protocol::session::inbox::LoopWait::Callback
/// [`LoopWait::CallbackSpin`]: slidewire_protocol::session::inbox::LoopWait::CallbackSpin
pub(super) fn run_lockstep(
    driver: &Mutex<Lockstep>,
    config: &PlantAgentConfig,
    mut inbox: Option<&mut Inbox<Arrival>>,
    stop: &AtomicBool,
) -> Result<bool, PlantAgentError> {
    // Poisoned: zenoh's callback (`LoopWait::Callback`) panicked while running the loop.
    let lock = || {
        driver.lock().map_err(|_| {
            PlantAgentError::Panicked(
                "in zenoh's receive callback (its message is in the log above)".into(),
            )
        })
    };
    {
        let mut d = lock()?;
        if let Some(st) = d.state.as_mut() {
            st.start_clock();
        }
        // The silence clock starts with the loop, not with the wait for a controller.
        d.torque_at = (Instant::now(), d.tick);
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
        match inbox.as_deref_mut() {
            None if config.lockstep_wait.spins_beside() => hold(next_check, stop),
            None => std::thread::sleep(next_check.saturating_duration_since(Instant::now())),
            Some(inbox) => {
                match inbox.recv_until(next_check) {
                    Recv::Message((sample, arrival)) => {
                        let mut d = lock()?;
                        d.on_command(&sample, arrival);
                        // Between checks, keep answering (a flood of refused commands still
                        // reaches the checks below, and so the timeout, once per `check`).
                        if !d.done && Instant::now() < next_check {
                            continue;
                        }
                    }
                    Recv::Timeout => {}
                    Recv::Disconnected => {
                        return Err(PlantAgentError::Zenoh(
                            "the command subscription closed under the running loop".into(),
                        ));
                    }
                }
            }
        }
        next_check = Instant::now() + check;
        let mut d = lock()?;
        d.watch_controllers();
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
