//! What a link does: where it listens and relays to, and each direction's delay, jitter, rate
//! and stalls.

use std::fmt;
use std::time::Duration;

/// The most one read takes from a socket (one chunk at most).
pub const READ_CHUNK_BYTES: usize = 64 * 1024;

/// Default [`LinkConfig::spin`]: how long before each release the release thread stops
/// sleeping and spins. Measured on a 2-core VM (`link/benches/link.rs`, docs/performance.md):
/// the release itself is within 2 µs of its time with or without the spin (timer slack 1 ns),
/// but a core kept awake writes and wakes the receiver sooner: at 1 ms each way the round trip
/// exceeded 2·D by 51–75 µs (p50) with this spin and by 119–150 µs with none, for 15–17 % of a
/// core instead of 11 %.
pub const DEFAULT_SPIN: Duration = Duration::from_micros(100);

/// The longest [`LinkConfig::spin`]: 10 ms (a spin keeps a core busy; beyond a timer's
/// precision it buys nothing).
pub const MAX_SPIN: Duration = Duration::from_millis(10);

/// The longest [`LinkConfig::poll`]: 10 ms, as [`MAX_SPIN`] (a poll keeps a core busy too).
pub const MAX_POLL: Duration = MAX_SPIN;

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
    /// Address to listen on, `HOST:PORT` (port 0: any free port; [`LinkHandle::local_addr`](crate::LinkHandle::local_addr)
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
    /// How long before each release its thread spins instead of sleeping (0: sleep only, the
    /// kernel's timer then decides how late a chunk leaves). Default [`DEFAULT_SPIN`].
    pub spin: Duration,
    /// How long an ideal connection (no delay, jitter, rate or stall either way) busy-polls its
    /// sockets after its last byte before it blocks (0, the default: it blocks at once, a
    /// thread per direction). With a poll one thread relays both directions and a loop that
    /// answers within it never waits for the link to wake up, for a core busy per connection
    /// while traffic flows; Linux only (elsewhere, or with any delay, jitter, rate or stall,
    /// it is ignored with a warning). At most [`MAX_POLL`].
    pub poll: Duration,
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
            spin: DEFAULT_SPIN,
            poll: Duration::ZERO,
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
