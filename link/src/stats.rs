//! The link's counters: live atomics its tasks bump, and the snapshots users read.

use std::fmt;
use std::sync::atomic::{AtomicU64, Ordering};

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
}

impl fmt::Display for DirectionStats {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} B in {} chunks, {} stalls, max backlog {} B",
            self.bytes, self.chunks, self.stalls, self.max_backlog_bytes
        )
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
    /// Towards upstream.
    pub up: DirectionStats,
    /// From upstream.
    pub down: DirectionStats,
}

impl fmt::Display for LinkStats {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "{} connections ({} open, {} upstream failures); up {}; down {}",
            self.connections, self.open, self.upstream_failures, self.up, self.down
        )
    }
}

#[derive(Debug, Default)]
pub(crate) struct DirectionCounters {
    pub(crate) bytes: AtomicU64,
    pub(crate) chunks: AtomicU64,
    pub(crate) stalls: AtomicU64,
    pub(crate) max_backlog_bytes: AtomicU64,
}

impl DirectionCounters {
    pub(crate) fn snapshot(&self) -> DirectionStats {
        DirectionStats {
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
    pub(crate) up: DirectionCounters,
    pub(crate) down: DirectionCounters,
}
