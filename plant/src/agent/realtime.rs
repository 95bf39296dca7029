//! The real-time loop: every control period of wall clock, integrate the period that just
//! ended with the newest valid command (zero-order hold), then publish the next state. Late
//! commands are held and counted; no valid command for `watchdog_timeout` trips the watchdog.
//!
//! One pacing thread runs every robot of the plant process ([`run_real_time`] takes a slice):
//! at each tick it closes each robot's period in turn, so a lab of robots costs one sleep and
//! one spin per period, not one per robot. A tick first latches every robot's command (takes
//! the commands that arrived and decides the one held over the period: the deadline's event,
//! where a real arm's driver writes its torques), and each robot's lateness (and so its
//! deadline misses) is measured at its own latch, not when the tick began; then it integrates
//! every robot's period and builds its next state, then sends the states, then the telemetry:
//! no robot's integration (5–9 µs here) or send (a zenoh put, tens of µs at its tail) makes
//! the next robot's deadline late. The tick's states go out in
//! one burst ([`send_burst`]): all but the last batched, the last express, so each link carries
//! them in one zenoh batch, sent at once.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use slidewire_protocol::session::priority::{realtime_thread, realtime_threads};
use slidewire_protocol::session::{Inbox, attachment_of, now_unix_ns};
use tracing::{info, warn};

use super::PlantAgentError;
use super::config::Timing;
use super::lockstep::Arrival;
use super::loop_state::{Integrated, LoopState};
use crate::Vec2;
use crate::supervisor::{ValidCommand, Watchdog, WatchdogEvent};
use slidewire_protocol::{StateSample, WatchdogState};

/// Feeds `watchdog` with `cmd`, taken in period `k` at `now` (ns since the loop's origin), and
/// logs a recovery. Only a command with a torque feeds it: "no command yet" answers prove a
/// controller is alive, not that the arm is controlled.
fn feed(watchdog: &mut Watchdog, state: &LoopState, cmd: &ValidCommand, k: u64, now: u64) {
    if cmd.torque_nm.is_some() && watchdog.feed(cmd.k, now) == Some(WatchdogEvent::Recovered) {
        info!(robot = state.config.keys.robot(), k, "commands are back: watchdog recovered");
    }
}

/// One robot of the pacing thread: its loop state, its command queue, and what the loop
/// carries from one period to the next.
pub(super) struct Robot<'a> {
    pub(super) state: &'a mut LoopState,
    pub(super) commands: &'a Inbox<Arrival>,
    watchdog: Watchdog,
    tau_prev: Vec2,
    /// Why this robot's loop stopped early (its plant failed, or zenoh refused a state); the
    /// other robots go on.
    pub(super) failed: Option<PlantAgentError>,
    pending: Option<Pending>,
    /// What [`Self::latch`] leaves for [`Self::advance`]: the emulator time of the latch (ns
    /// since the loop's origin) and the period's lateness in µs.
    latched: Option<(u64, f64)>,
    /// The states this tick sends (the one just built, or those the outbound emulator
    /// releases), staged for [`send_burst`].
    outbox: Vec<StateSample>,
}

impl<'a> Robot<'a> {
    pub(super) fn new(state: &'a mut LoopState, commands: &'a Inbox<Arrival>) -> Self {
        let watchdog_ns =
            u64::try_from(state.config.watchdog_timeout.as_nanos()).unwrap_or(u64::MAX);
        Self {
            state,
            commands,
            watchdog: Watchdog::new(watchdog_ns, 0),
            tau_prev: Vec2::zeros(),
            failed: None,
            pending: None,
            latched: None,
            outbox: Vec::with_capacity(4),
        }
    }

    fn running(&self, k: u64) -> bool {
        self.failed.is_none() && k < self.state.config.samples
    }

    /// Latches period `k`'s command (its deadline was `deadline`): takes the commands that
    /// arrived, decides the one held over the period, feeds and checks the watchdog. This is the
    /// period's deadline event, where a real arm's driver writes its torques, and the robot's
    /// lateness (and so its deadline misses) is measured here; [`Self::advance`] then
    /// integrates the period.
    fn latch(&mut self, k: u64, deadline: Instant, origin: Instant, origin_unix_ns: u64) {
        let state = &mut *self.state;
        let late = Instant::now().saturating_duration_since(deadline);
        state.lateness.record_ns(late.as_nanos() as f64);
        if late > state.config.deadline_tolerance {
            state.net.deadline_misses += 1;
        }
        let now = nanos_since(origin);
        // Every command that arrived during the period that just ended.
        while let Some((sample, arrival)) = self.commands.try_recv() {
            let tag = attachment_of(&sample);
            let Some(cmd) = state.admit(&sample.payload().to_bytes(), tag.as_deref()) else {
                continue;
            };
            if state.in_link.is_ideal() {
                state.account(&cmd, arrival);
                feed(&mut self.watchdog, state, &cmd, k, now);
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
            feed(&mut self.watchdog, state, &cmd, k, now);
            if cmd.torque_nm.is_some()
                && state.held.is_none_or(|h| cmd.computed_from_k >= h.computed_from_k)
            {
                state.held = Some(cmd);
            }
        }
        if self.watchdog.check(now) == Some(WatchdogEvent::Tripped) {
            state.net.watchdog_trips += 1;
            warn!(
                robot = state.config.keys.robot(),
                k,
                "no valid command for {:?}: watchdog tripped, safe torque",
                state.config.watchdog_timeout
            );
            state.unbind("the watchdog tripped");
        }
        // The command for period k answers state k; an older one applied (held) is late. A
        // period on the safe torque applies none: it is a safe-torque period, not also a late
        // command (before, every period after a controller died counted as both).
        if self.watchdog.state() == WatchdogState::Ok && state.held.is_some_and(|h| h.k != k) {
            state.net.late_commands += 1;
        }
        state.watch_controllers();
        self.latched = Some((now, late.as_secs_f64() * 1e6));
    }

    /// Integrates period `k` with the command [`Self::latch`] held and builds state `k + 1`
    /// (staged by [`Self::stage`]).
    fn advance(&mut self, k: u64) -> Result<(), PlantAgentError> {
        let Some((now, lateness_us)) = self.latched.take() else { return Ok(()) };
        let state = &mut *self.state;
        let held = state.held;
        let done = state.integrate(held.as_ref(), self.watchdog.state())?;
        self.tau_prev = done.record.tau_applied_nm;
        let next =
            (k + 1 < state.config.samples).then(|| (now, state.current_state(self.tau_prev)));
        self.pending = Some(Pending { done, lateness_us, next });
        Ok(())
    }

    /// Stages the state [`Self::advance`] built, and what the emulator releases with it,
    /// for [`send_burst`] (the tick's third pass).
    fn stage(&mut self) {
        if let Some((now, msg)) = self.pending.as_mut().and_then(|p| p.next.take()) {
            self.state.stage_state(now, msg, &mut self.outbox);
        }
    }

    /// Publishes the telemetry of the period just closed (the tick's last pass).
    fn tell(&mut self) -> Result<(), PlantAgentError> {
        match self.pending.take() {
            Some(p) => self.state.tell(&p.done, Some(p.lateness_us)),
            None => Ok(()),
        }
    }
}

/// What a tick's first pass leaves for the next ones.
struct Pending {
    done: Integrated,
    lateness_us: f64,
    /// The next state and the emulator time it was built at, `None` after the last period.
    next: Option<(u64, StateSample)>,
}

/// Waits for `deadline` with the configured timing, sending emulated states as they fall due.
fn wait_until(
    robots: &mut [Robot<'_>],
    deadline: Instant,
    origin: Instant,
    (timing, margin): (Timing, Duration),
) {
    loop {
        let now = Instant::now();
        if now >= deadline {
            return;
        }
        let mut until = deadline;
        let mut released = false;
        for robot in robots.iter_mut().filter(|r| r.failed.is_none()) {
            if let Some(due_ns) = robot.state.out_link.next_due() {
                let due = origin + Duration::from_nanos(due_ns);
                if due <= now {
                    if let Err(e) = robot.state.release_states(nanos_since(origin)) {
                        robot.failed = Some(e);
                    }
                    released = true;
                } else {
                    until = until.min(due);
                }
            }
        }
        if released {
            continue;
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

/// Runs the real-time loop of every robot in `robots` on the calling thread, one tick per
/// control period (every robot has the same period and timing: `run_plants` checks it). Returns
/// whether `stop` ended the run early; a robot that fails keeps its error in
/// [`Robot::failed`] and the others go on.
pub(super) fn run_real_time(robots: &mut [Robot<'_>], stop: &AtomicBool) -> bool {
    let Some(first) = robots.first() else { return false };
    let config = &first.state.config;
    let (period, pacing) = (config.period(), (config.timing, config.spin_margin));
    if let Some(priority) = config.rt_priority {
        apply_rt_priority(priority);
    }
    let samples = robots.iter().map(|r| r.state.config.samples).max().unwrap_or(0);
    for robot in robots.iter_mut() {
        robot.state.start_clock();
    }
    // Emulator time: ns since `origin`; arrival stamps are Unix ns, so keep both origins.
    let origin = Instant::now();
    let origin_unix_ns = now_unix_ns();
    let start = origin + Duration::from_millis(1);
    // Tick 0: the initial states.
    wait_until(robots, start, origin, pacing);
    for robot in robots.iter_mut() {
        if let Err(e) = robot.state.publish_state(nanos_since(origin), robot.tau_prev) {
            robot.failed = Some(e);
        }
    }
    for k in 0..samples {
        // Tick k + 1 closes period k.
        let deadline = start + period.mul_f64((k + 1) as f64);
        wait_until(robots, deadline, origin, pacing);
        if stop.load(Ordering::Relaxed) {
            return true;
        }
        // Every robot's command latched first (a few µs each), then every period integrated:
        // the eighth robot's deadline does not wait for seven integrations.
        for robot in robots.iter_mut().filter(|r| r.running(k)) {
            robot.latch(k, deadline, origin, origin_unix_ns);
        }
        for robot in robots.iter_mut().filter(|r| r.running(k)) {
            if let Err(e) = robot.advance(k) {
                robot.failed = Some(e);
            }
        }
        send_burst(robots);
        for robot in robots.iter_mut().filter(|r| r.failed.is_none()) {
            if let Err(e) = robot.tell() {
                robot.failed = Some(e);
            }
        }
    }
    false
}

/// Sends the states of a tick, every robot's, in one burst: each but the last batched in
/// zenoh, the last express. An express message takes the batch it joins out at once, so each
/// link carries the tick's states in one batch (one write, one wake-up of the receiver, one
/// of the link's 16 queued batches) instead of one each, and none waits for zenoh's batching
/// timer (up to a millisecond). One robot's burst is its one state, express.
fn send_burst(robots: &mut [Robot<'_>]) {
    for robot in robots.iter_mut().filter(|r| r.failed.is_none()) {
        robot.stage();
    }
    let mut left: usize = robots.iter().map(|r| r.outbox.len()).sum();
    for robot in robots.iter_mut() {
        for msg in robot.outbox.drain(..) {
            left -= 1;
            if robot.failed.is_none()
                && let Err(e) = robot.state.send_state_followed(msg, left > 0)
            {
                robot.failed = Some(e);
            }
        }
    }
}

/// Puts the calling (pacing) thread in the `SCHED_FIFO` class at `priority` (1–99), so that no
/// ordinary thread (a zenoh worker, a controller on the same core) delays its wake-ups, and
/// every other thread of the process one below it: a state and its command also pass zenoh's
/// receive and transmit threads and the telemetry thread, which in the ordinary class wait
/// behind any thread on their core (docs/performance.md, "A lab on one host"). Refused without
/// the right (root, `CAP_SYS_NICE`, or `ulimit -r` at least `priority`): then it says so and
/// the loop runs in the ordinary class.
fn apply_rt_priority(priority: u8) {
    let others = priority.saturating_sub(1).max(1);
    match realtime_thread(priority).and_then(|()| realtime_threads(others)) {
        Ok(n) => info!(
            priority,
            others = n,
            "pacing thread in SCHED_FIFO, the plant's other threads at {others}"
        ),
        Err(e) => warn!(priority, "{e}; the loop runs in the ordinary class"),
    }
}
