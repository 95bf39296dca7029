//! The link's counters: live atomics its tasks bump, and the snapshots users read.

use std::fmt;
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use hdrhistogram::Histogram;

/// Counters of one direction, summed over connections.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct DirectionStats {
    /// Bytes written onward.
    pub bytes: u64,
    /// Chunks written onward.
    pub chunks: u64,
    /// Chunks that drew a stall.
    pub stalls: u64,
    /// Largest backlog (bytes read, not yet written) of any one connection.
    pub max_backlog_bytes: u64,
    /// How late delayed chunks left: the start of their write after their release time
    /// (chunks of an ideal direction are written as read and not counted).
    pub release_late: Lateness,
}

/// How late releases were, from an HDR histogram of nanoseconds (3 significant digits).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct Lateness {
    /// Releases measured.
    pub count: u64,
    /// Median.
    pub p50: Duration,
    /// 99th percentile.
    pub p99: Duration,
    /// Largest.
    pub max: Duration,
}

impl fmt::Display for Lateness {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "released late by p50 {:?} / p99 {:?} / max {:?}", self.p50, self.p99, self.max)
    }
}

impl fmt::Display for DirectionStats {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} B in {} chunks, {} stalls, max backlog {} B",
            self.bytes, self.chunks, self.stalls, self.max_backlog_bytes
        )?;
        if self.release_late.count > 0 {
            write!(f, ", {}", self.release_late)?;
        }
        Ok(())
    }
}

/// What the link has done so far.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct LinkStats {
    /// Connections accepted.
    pub connections: u64,
    /// Connections open now.
    pub open: u64,
    /// Accepted connections closed because upstream could not be reached.
    pub upstream_failures: u64,
    /// Connections relayed by one busy-polling thread ([`LinkConfig::poll`](crate::LinkConfig::poll)).
    pub polled: u64,
    /// Towards upstream.
    pub up: DirectionStats,
    /// From upstream.
    pub down: DirectionStats,
}

impl fmt::Display for LinkStats {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} connections ({} open, {} upstream failures",
            self.connections, self.open, self.upstream_failures
        )?;
        if self.polled > 0 {
            write!(f, ", {} polled", self.polled)?;
        }
        write!(f, "); up {}; down {}", self.up, self.down)
    }
}

#[derive(Debug, Default)]
pub(crate) struct DirectionCounters {
    pub(crate) bytes: AtomicU64,
    pub(crate) chunks: AtomicU64,
    pub(crate) stalls: AtomicU64,
    pub(crate) max_backlog_bytes: AtomicU64,
    /// Nanoseconds; `None` if the histogram could not be made (it always can with 3 digits).
    late_ns: Mutex<Option<Histogram<u64>>>,
}

impl DirectionCounters {
    /// One release, `late` after its time.
    pub(crate) fn released_late(&self, late: Duration) {
        let Ok(mut h) = self.late_ns.lock() else { return };
        if h.is_none() {
            *h = Histogram::new(3).ok();
        }
        if let Some(h) = h.as_mut() {
            h.saturating_record(u64::try_from(late.as_nanos()).unwrap_or(u64::MAX));
        }
    }

    fn lateness(&self) -> Lateness {
        let Ok(h) = self.late_ns.lock() else { return Lateness::default() };
        let Some(h) = h.as_ref().filter(|h| !h.is_empty()) else { return Lateness::default() };
        Lateness {
            count: h.len(),
            p50: Duration::from_nanos(h.value_at_quantile(0.5)),
            p99: Duration::from_nanos(h.value_at_quantile(0.99)),
            max: Duration::from_nanos(h.max()),
        }
    }

    pub(crate) fn snapshot(&self) -> DirectionStats {
        DirectionStats {
            release_late: self.lateness(),
            bytes: self.bytes.load(Ordering::Relaxed),
            chunks: self.chunks.load(Ordering::Relaxed),
            stalls: self.stalls.load(Ordering::Relaxed),
            max_backlog_bytes: self.max_backlog_bytes.load(Ordering::Relaxed),
        }
    }
}

/// The live counters of a link, shared by its tasks.
#[derive(Debug, Default)]
pub(crate) struct Counters {
    pub(crate) connections: AtomicU64,
    pub(crate) open: AtomicU64,
    pub(crate) upstream_failures: AtomicU64,
    pub(crate) polled: AtomicU64,
    pub(crate) up: DirectionCounters,
    pub(crate) down: DirectionCounters,
}
