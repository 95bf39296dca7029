//! How a dashboard is told to stop, and when a stopping dashboard has drained: every expected
//! sample of every stream recorded, or [`DRAIN_TIMEOUT`] passed.

use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use crate::recorder::Recorder;

/// How long a stopping dashboard waits for expected samples still in flight.
pub const DRAIN_TIMEOUT: Duration = Duration::from_secs(5);

/// The last sample index a stopping dashboard waits for, per stream of one robot (`None`:
/// nothing expected on that stream).
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Expected {
    /// Robot id.
    pub robot: String,
    /// `…/state`.
    pub state: Option<u64>,
    /// `…/cmd`.
    pub command: Option<u64>,
    /// `…/telemetry/controller`.
    pub controller_telemetry: Option<u64>,
    /// `…/telemetry/plant`.
    pub plant_telemetry: Option<u64>,
    /// The plant's end of the run ([`RunEnd`](slidewire_protocol::RunEnd)), which it sends
    /// after its last telemetry.
    pub run_end: bool,
}

/// How a dashboard is told to stop.
#[derive(Debug, Default)]
pub struct DashboardControl {
    stop: AtomicBool,
    expect: Mutex<Vec<Expected>>,
}

impl DashboardControl {
    /// Stop now (what is already queued is still recorded).
    pub fn stop(&self) {
        self.stop.store(true, Ordering::Relaxed);
    }

    /// Stop once every stream of every robot has been recorded up to its expected sample (or
    /// after `DRAIN_TIMEOUT`): nothing in flight is lost.
    pub fn stop_after(&self, expect: Vec<Expected>) {
        if let Ok(mut e) = self.expect.lock() {
            *e = expect;
        }
        self.stop();
    }

    /// A stop was asked for.
    pub(super) fn stopping(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }

    /// Every expected sample is in the recording (always, after a plain [`stop`](Self::stop)).
    pub(super) fn drained(&self, recorder: &Recorder) -> bool {
        let Ok(expect) = self.expect.lock() else { return true };
        let acc = recorder.accounting();
        let reached = |s: &crate::recorder::StreamCount, k: Option<u64>| {
            k.is_none_or(|k| s.last_k().is_some_and(|l| l >= k))
        };
        expect.iter().all(|e| {
            acc.get(&e.robot).is_some_and(|a| {
                reached(&a.state, e.state)
                    && reached(&a.command, e.command)
                    && reached(&a.controller_telemetry, e.controller_telemetry)
                    && reached(&a.plant_telemetry, e.plant_telemetry)
                    && (!e.run_end || a.run_end.is_some())
            })
        })
    }
}
