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
//! - **Timers**: each delayed direction has a release thread that sleeps until `r_i` with the
//!   kernel's high-resolution timer (Linux: timer slack 1 ns) and spins the last
//!   [`LinkConfig::spin`] ([`DEFAULT_SPIN`]) before it, so a chunk leaves at `r_i` plus the
//!   time of a write (plus scheduling on a loaded machine; `link/benches/link.rs` measures it).
//!   A release is never early against its chunk's arrival stamp, so the configured delay is a
//!   lower bound, with one exception: the stamp is the kernel's receive time (wall clock)
//!   carried over to the monotonic clock, so a step of the wall clock (up to 1 s, beyond which
//!   a stamp is not believed) between a chunk's arrival and its read moves its release by that
//!   step. An ideal direction has no release thread: its reader writes each chunk as it reads it.
//! - **Poll** ([`LinkConfig::poll`], `--poll`): a connection ideal both ways can instead be
//!   relayed by one thread that busy-polls both sockets for that long after each byte before it
//!   blocks, so a request/answer loop does not pay the link's wake-ups (module `poll`).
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
//! | `config.rs` | [`LinkConfig`]: what each direction does ([`Direction`], [`Rate`], [`Stall`]) |
//! | `schedule.rs` | the release times (pure: no clock, no I/O) |
//! | `relay.rs` | accepting, connecting upstream, the reader and release threads of each direction |
//! | `poll.rs` | the busy-polling relay of an ideal connection (`--poll`) |
//! | `handle.rs` | [`spawn`] a link, its [`LinkHandle`] |
//! | `stats.rs` | [`LinkStats`]: the counters |
//! | `parse.rs` | endpoints, times, rates and stalls from the command line |
//! | `command.rs` | `slidewire link`: [`LinkArgs`] and [`run`] |

mod arrival;
mod command;
mod config;
mod handle;
mod parse;
#[cfg(target_os = "linux")]
mod poll;
mod relay;
pub mod schedule;
mod stats;

pub use command::{LinkArgs, run};
pub use config::{
    DEFAULT_BACKLOG_BYTES, DEFAULT_SPIN, Direction, LinkConfig, LinkError, MAX_POLL, MAX_SPIN,
    READ_CHUNK_BYTES, Rate, Stall,
};
pub use handle::{LinkHandle, spawn};
pub use parse::{parse_endpoint, parse_poll, parse_rate, parse_spin, parse_stall, parse_time};
pub use stats::{DirectionStats, Lateness, LinkStats};
