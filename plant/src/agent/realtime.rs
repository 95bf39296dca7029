//! The real-time loop: every control period of wall clock, integrate the period that just
//! ended with the newest valid command (zero-order hold), then publish the next state. Late
//! commands are held and counted; no valid command for `watchdog_timeout` trips the watchdog.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use slidewire_protocol::session::{Inbox, attachment_of, now_unix_ns};
use tracing::{info, warn};

use super::PlantAgentError;
use super::config::Timing;
use super::lockstep::Arrival;
use super::loop_state::LoopState;
use crate::Vec2;
use crate::supervisor::{Watchdog, WatchdogEvent};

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

pub(super) fn run_real_time(
    state: &mut LoopState,
    commands: &Inbox<Arrival>,
    stop: &AtomicBool,
) -> Result<bool, PlantAgentError> {
    state.start_clock();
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
        while let Some((sample, arrival)) = commands.try_recv() {
            let tag = attachment_of(&sample);
            let Some(cmd) = state.admit(&sample.payload().to_bytes(), tag.as_deref()) else {
                continue;
            };
            if state.in_link.is_ideal() {
                state.account(&cmd, arrival);
                // Only a fresh command with a torque feeds the watchdog: "no command yet"
                // answers prove a controller is alive, not that the arm is controlled.
                if cmd.torque_nm.is_some()
                    && watchdog.feed(cmd.k, now) == Some(WatchdogEvent::Recovered)
                {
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
            if cmd.torque_nm.is_some()
                && watchdog.feed(cmd.k, now) == Some(WatchdogEvent::Recovered)
            {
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
            state.unbind("the watchdog tripped");
        }
        state.watch_controllers();
        let held = state.held;
        let lateness_us = late.as_secs_f64() * 1e6;
        tau_prev = state.step(held.as_ref(), watchdog.state(), Some(lateness_us))?;
        if k + 1 < config.samples {
            state.publish_state(now, tau_prev)?;
        }
    }
    Ok(false)
}
