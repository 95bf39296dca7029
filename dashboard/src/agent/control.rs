//! How a dashboard is told to stop, and when a stopping dashboard has drained: every expected
//! sample recorded, or [`DRAIN_TIMEOUT`] passed.

use std::sync::Mutex;
use std::sync::atomic::{AtomicBool, Ordering};
use std::time::Duration;

use crate::recorder::Recorder;

/// How long a stopping dashboard waits for expected samples still in flight.
pub const DRAIN_TIMEOUT: Duration = Duration::from_secs(5);

/// How a dashboard is told to stop.
#[derive(Debug, Default)]
pub struct DashboardControl {
    stop: AtomicBool,
    expect: Mutex<Vec<(String, u64)>>,
}

impl DashboardControl {
    /// Stop now (what is already queued is still recorded).
    pub fn stop(&self) {
        self.stop.store(true, Ordering::Relaxed);
    }

    /// Stop once every `(robot, k)` has been recorded up to sample `k` on its state and plant
    /// telemetry streams (or after `DRAIN_TIMEOUT`): nothing in flight is lost.
    pub fn stop_after(&self, expect: Vec<(String, u64)>) {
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
        expect.iter().all(|(robot, k)| {
            acc.get(robot).is_some_and(|a| {
                a.state.last_k().is_some_and(|l| l >= *k)
                    && a.plant_telemetry.last_k().is_some_and(|l| l >= *k)
            })
        })
    }
}
