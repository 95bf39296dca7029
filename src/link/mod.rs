//! A link emulator, because there is no `netem` here: a TCP relay between Zenoh agents that
//! delays, jitters, rate-limits and stalls the bytes it carries, so what is tested is Zenoh's
//! own transport under a bad link.
//!
//! An agent connects to the link's listening address with an ordinary endpoint; for every
//! connection it accepts, the link opens one to `upstream` (a router or a listening peer) and
//! relays both directions. **Up** is from the accepting side towards upstream, **down** the
//! reverse; each has its own [`Direction`].
//!
//! # Semantics
//!
//! Each direction reads its socket in chunks (whatever one read returns, at most
//! [`READ_CHUNK_BYTES`]), stamps chunk `i` (`n_i` bytes) on arrival `a_i` and releases it to the
//! other socket at `r_i` (module [`schedule`]):
//!
//! ```text
//! f_i = max(a_i, f_{i−1}) + 8·n_i / R          serialisation at rate R (none: f_i = a_i)
//! r_i = max(r_{i−1}, f_i + d + j_i) + s_i      j_i ~ U[0, J],  s_i = S with probability P
//! ```
//!
//! - **Rate** `R`: a wire that sends one chunk at a time: a chunk starts serialising when it
//!   arrives or when the previous one has finished, whichever is later, and takes `8·n/R`
//!   (rounded up to a nanosecond). Bulk throughput is therefore at most `R`.
//! - **Delay** `d` and **jitter** `J`: a propagation delay of `d + U[0, J]` per chunk. TCP
//!   delivers in order, so a chunk never overtakes the one before it: `r_i ≥ r_{i−1}`. The delay
//!   a chunk sees is `D_i = r_i − f_i`; its distribution depends on the traffic:
//!   - sparse traffic (gaps between chunks longer than `J`, no stall pending): exactly `d + U[0, J]`;
//!   - periodic chunks `g` apart: `D − d = max_{k ≥ 0} (j_{i−k} − k·g)`, so
//!     `P(D − d ≤ x) = ∏_{k = 0}^{⌈(J − x)/g⌉ − 1} (x + k·g)/J` for `0 ≤ x ≤ J`, which is
//!     above the uniform's `x/J`: later chunks are pushed back by earlier ones;
//!   - back to back (`g → 0`, a burst of `m` chunks): `D − d` is the maximum of `m` uniform
//!     draws, `P(D − d ≤ x) = (x/J)^m`, and the delay creeps towards `d + J`.
//! - **Stall** `P:S`: with probability `P` per chunk, the chunk is held `S` longer, and every
//!   chunk behind it waits (head-of-line blocking): what a retransmission timeout after a lost
//!   segment looks like to the application above TCP. This is loss as TCP shows it.
//! - **Seeds**: connection `c` (0, 1, … in accepting order) and direction `up`/`down` draw their
//!   jitter from `stream_seed(seed, "link/c/dir/jitter")` and their stalls from
//!   `stream_seed(seed, "link/c/dir/stall")`: the same seed and the same chunks give the same
//!   delays and stalls, and turning jitter on does not move the stalls.
//! - **Timers**: the writer sleeps until `r_i` with tokio's timer, which never wakes early and
//!   rounds up to its 1 ms tick: a chunk leaves at `r_i` plus up to about a millisecond (plus
//!   scheduling on a loaded machine). The configured delay is a strict lower bound.
//! - **Backlog**: a direction holds at most [`LinkConfig::backlog_bytes`] bytes read and not yet
//!   written ([`DEFAULT_BACKLOG_BYTES`], 4 MiB, by default); when it is full the link stops
//!   reading that socket, the kernel's buffers fill and TCP's flow control slows the sender.
//!   To emulate a rate `R` with delay `d` without throttling below `R`, the backlog must hold
//!   `R·d` (the bandwidth-delay product: 4 MiB is 1 Gbit/s × 33 ms).
//! - **Closing**: end of stream on one side is passed on (a half close) once everything before
//!   it has been released; an error on either socket closes the whole connection.
//!
//! | file | what |
//! |---|---|
//! | `schedule.rs` | the release times (pure: no clock, no I/O) |
//! | `relay.rs` | accepting, connecting upstream, the two directions of a connection |
//! | `parse.rs` | endpoints, times, rates and stalls from the command line |
//! | `command.rs` | `slidewire link`: [`LinkArgs`] and [`run`] |

mod command;
mod parse;
mod relay;
pub mod schedule;

use std::fmt;
use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

pub use command::{LinkArgs, run};
pub use parse::{parse_endpoint, parse_rate, parse_stall, parse_time};

/// The most one read takes from a socket (one chunk at most).
pub const READ_CHUNK_BYTES: usize = 64 * 1024;

/// Default [`LinkConfig::backlog_bytes`]: 4 MiB per direction.
pub const DEFAULT_BACKLOG_BYTES: usize = 4 * 1024 * 1024;

/// A rate limit.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Rate {
    /// No limit.
    #[default]
    Unlimited,
    /// Bits per second (≥ 1).
    BitsPerSecond(u64),
}

impl Rate {
    /// How long `bytes` take on the wire, `8·bytes / R`, rounded up to a nanosecond.
    pub fn serialisation(&self, bytes: usize) -> Duration {
        match *self {
            Self::Unlimited | Self::BitsPerSecond(0) => Duration::ZERO,
            Self::BitsPerSecond(bps) => {
                let bits = 8 * bytes as u128;
                let ns = (bits * 1_000_000_000).div_ceil(u128::from(bps));
                Duration::from_nanos(u64::try_from(ns).unwrap_or(u64::MAX))
            }
        }
    }
}

impl fmt::Display for Rate {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        match self {
            Self::Unlimited => f.write_str("unlimited"),
            Self::BitsPerSecond(b) => write!(f, "{} kbit/s", *b as f64 / 1e3),
        }
    }
}

/// Stalls: with `probability` per chunk, the direction holds for `duration`.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Stall {
    /// Probability per chunk, in `[0, 1]`. Default 0.
    pub probability: f64,
    /// How long a stall holds. Default 0.
    pub duration: Duration,
}

impl Stall {
    /// No stalls.
    pub const NONE: Self = Self { probability: 0.0, duration: Duration::ZERO };
}

/// What one direction of the link does to its bytes (the defaults: nothing).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Direction {
    /// Fixed delay `d`.
    pub delay: Duration,
    /// Extra delay drawn from `U[0, J]` per chunk.
    pub jitter: Duration,
    /// Serialisation rate `R`.
    pub rate: Rate,
    /// Stalls `P:S`.
    pub stall: Stall,
}

impl fmt::Display for Direction {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(
            f,
            "delay {:?} + U[0, {:?}], rate {}, stall {}:{:?}",
            self.delay, self.jitter, self.rate, self.stall.probability, self.stall.duration
        )
    }
}

/// A link: where it listens, where it relays to and what it does each way.
#[derive(Clone, Debug)]
pub struct LinkConfig {
    /// Address to listen on, `HOST:PORT` (port 0: any free port; [`LinkHandle::local_addr`]
    /// says which).
    pub listen: String,
    /// Address each accepted connection is relayed to, `HOST:PORT`.
    pub upstream: String,
    /// From the accepting side towards upstream.
    pub up: Direction,
    /// From upstream towards the accepting side.
    pub down: Direction,
    /// Seed of the jitter and stall draws.
    pub seed: u64,
    /// Most bytes one direction holds before it stops reading (at least
    /// [`READ_CHUNK_BYTES`]). Default [`DEFAULT_BACKLOG_BYTES`].
    pub backlog_bytes: usize,
}

impl LinkConfig {
    /// An ideal link from `listen` to `upstream`.
    pub fn new(listen: impl Into<String>, upstream: impl Into<String>) -> Self {
        Self {
            listen: listen.into(),
            upstream: upstream.into(),
            up: Direction::default(),
            down: Direction::default(),
            seed: 0,
            backlog_bytes: DEFAULT_BACKLOG_BYTES,
        }
    }

    /// The same [`Direction`] both ways.
    pub fn both(mut self, direction: Direction) -> Self {
        self.up = direction;
        self.down = direction;
        self
    }
}

/// Why a link did not start.
#[derive(Debug, thiserror::Error)]
pub enum LinkError {
    /// The listening socket could not be bound.
    #[error("cannot listen on {addr}: {source}")]
    Bind {
        /// The address asked for.
        addr: String,
        /// Why.
        source: std::io::Error,
    },
    /// A value of the configuration is out of range.
    #[error("{0}")]
    Config(String),
}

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
struct DirectionCounters {
    bytes: AtomicU64,
    chunks: AtomicU64,
    stalls: AtomicU64,
    max_backlog_bytes: AtomicU64,
}

impl DirectionCounters {
    fn snapshot(&self) -> DirectionStats {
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
struct Counters {
    connections: AtomicU64,
    open: AtomicU64,
    upstream_failures: AtomicU64,
    up: DirectionCounters,
    down: DirectionCounters,
}

/// A running link; dropping it (or [`shutdown`](Self::shutdown)) closes the listener and every
/// connection.
#[derive(Debug)]
pub struct LinkHandle {
    local_addr: SocketAddr,
    counters: Arc<Counters>,
    stop: Option<tokio::sync::oneshot::Sender<()>>,
    task: tokio::task::JoinHandle<()>,
}

impl LinkHandle {
    /// The address the link listens on (the port chosen when asked for 0).
    pub fn local_addr(&self) -> SocketAddr {
        self.local_addr
    }

    /// The counters now.
    pub fn stats(&self) -> LinkStats {
        let c = &self.counters;
        LinkStats {
            connections: c.connections.load(Ordering::Relaxed),
            open: c.open.load(Ordering::Relaxed),
            upstream_failures: c.upstream_failures.load(Ordering::Relaxed),
            up: c.up.snapshot(),
            down: c.down.snapshot(),
        }
    }

    /// Closes the listener and every connection (and waits until they are closed); returns the
    /// final counters.
    pub async fn shutdown(mut self) -> LinkStats {
        if let Some(stop) = self.stop.take() {
            let _ = stop.send(());
        }
        let _ = (&mut self.task).await;
        self.stats()
    }
}

impl Drop for LinkHandle {
    fn drop(&mut self) {
        self.task.abort();
    }
}

/// Binds `config.listen` and relays every connection it accepts to `config.upstream`, on the
/// current tokio runtime, until the handle is shut down or dropped.
pub async fn spawn(config: LinkConfig) -> Result<LinkHandle, LinkError> {
    for (name, d) in [("up", &config.up), ("down", &config.down)] {
        if !(0.0..=1.0).contains(&d.stall.probability) {
            return Err(LinkError::Config(format!(
                "{name}: stall probability {} is not in [0, 1]",
                d.stall.probability
            )));
        }
    }
    if config.backlog_bytes < READ_CHUNK_BYTES || u32::try_from(config.backlog_bytes).is_err() {
        return Err(LinkError::Config(format!(
            "backlog of {} bytes: give between {READ_CHUNK_BYTES} and {} bytes",
            config.backlog_bytes,
            u32::MAX
        )));
    }
    let listener = tokio::net::TcpListener::bind(&config.listen)
        .await
        .map_err(|source| LinkError::Bind { addr: config.listen.clone(), source })?;
    let local_addr = listener
        .local_addr()
        .map_err(|source| LinkError::Bind { addr: config.listen.clone(), source })?;
    let counters = Arc::new(Counters::default());
    let (stop, stopped) = tokio::sync::oneshot::channel();
    let task = tokio::spawn(relay::accept_loop(
        listener,
        Arc::new(config),
        Arc::clone(&counters),
        stopped,
    ));
    Ok(LinkHandle { local_addr, counters, stop: Some(stop), task })
}
