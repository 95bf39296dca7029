//! Real-time latency injection on the controller's side: states and commands held in
//! wall-clock emulators and released by a pump thread.

use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use slidewire_protocol::StateSample;
use slidewire_protocol::inject::{LinkEmulator, LinkSpec, stream_seed};
use slidewire_protocol::session::{Inbox, Recv, attachment_of, now_unix_ns};

use super::Arrival;
use super::respond::{Outgoing, Responder};

/// Real-time injection: holds states and commands in wall-clock emulators and releases them
/// when due. Returns the number of dropped messages.
pub(super) fn pump_real_time(
    core: &Mutex<Responder>,
    arrivals: &mut Inbox<Arrival>,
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
        match arrivals.recv_until(Instant::now() + wait.min(Duration::from_millis(20))) {
            Recv::Message((sample, arrival)) => {
                let Ok(mut c) = core.lock() else { break };
                let bytes = sample.payload().to_bytes();
                if c.authenticate(&bytes, attachment_of(&sample).as_deref())
                    && let Some(s) = c.admit(&bytes, arrival)
                {
                    let _ = states.push(now_ns(), s);
                }
            }
            Recv::Timeout => {}
            // The state subscription closed: no state will come again.
            Recv::Disconnected => break,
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
