//! An ideal connection relayed by one thread that busy-polls both its sockets
//! ([`LinkConfig::poll`](crate::LinkConfig::poll)).
//!
//! A blocked reader wakes tens of µs after its bytes came in on a VM (a halted vCPU, the
//! scheduler), and a relay in a request/answer loop pays two such wake-ups a round trip (one per
//! direction) on top of the endpoints' own: measured on this project's 2-core VM, the relay at
//! D = 0 read 56–91 µs a round trip against a direct echo's 4–38 µs (docs/performance.md). With
//! a poll the connection's one thread reads both sockets without blocking and writes what it
//! read at once; only after `poll` without a byte either way does it block (`poll(2)` on both
//! sockets) until either is ready. A loop that answers within `poll` never waits for the relay
//! to wake up, for one core busy per connection while traffic flows.
//!
//! Same semantics as the two threads of an ideal connection: bytes are written as read, in
//! order; end of stream is passed on (a half close) once everything before it is written; an
//! error on either socket ends the connection. A direction whose receiver is slow holds its
//! unwritten bytes (one read's worth at most) and reads no more until they are written, while
//! the other direction goes on.

use std::io::{self, Read as _, Write as _};
use std::net::{Shutdown, TcpStream};
use std::os::fd::AsFd as _;
use std::sync::atomic::Ordering;
use std::time::{Duration, Instant};

use nix::poll::{PollFd, PollFlags, PollTimeout};

use crate::config::READ_CHUNK_BYTES;
use crate::stats::{Counters, DirectionCounters};

/// The longest block in `poll(2)`: how soon a stopping link is seen (its sockets are also shut
/// down, which wakes the block at once).
const STOP_POLL_MS: u16 = 20;

/// Relays `downstream` ⇄ `upstream` until both directions have ended (`Ok`), either fails, or
/// `stopped()` (an error).
pub(crate) fn relay(
    downstream: &TcpStream,
    upstream: &TcpStream,
    poll: Duration,
    counters: &Counters,
    stopped: &dyn Fn() -> bool,
) -> io::Result<()> {
    downstream.set_nonblocking(true)?;
    upstream.set_nonblocking(true)?;
    let mut halves = [
        Half::new(downstream, upstream, &counters.up),
        Half::new(upstream, downstream, &counters.down),
    ];
    let mut last_moved = Instant::now();
    loop {
        let mut moved = false;
        for half in &mut halves {
            moved |= half.step()?;
        }
        if halves.iter().all(|h| h.closed) {
            return Ok(());
        }
        if moved {
            last_moved = Instant::now();
            continue;
        }
        if stopped() {
            return Err(io::Error::new(io::ErrorKind::Interrupted, "the link is closing"));
        }
        if last_moved.elapsed() < poll {
            std::hint::spin_loop();
            continue;
        }
        wait(&halves)?;
    }
}

/// Blocks until a socket either half waits for is ready (or [`STOP_POLL_MS`] has passed).
fn wait(halves: &[Half<'_>; 2]) -> io::Result<()> {
    let mut fds: Vec<PollFd<'_>> = halves
        .iter()
        .filter_map(Half::interest)
        .map(|(socket, events)| PollFd::new(socket.as_fd(), events))
        .collect();
    match nix::poll::poll(&mut fds, PollTimeout::from(STOP_POLL_MS)) {
        Ok(_) | Err(nix::errno::Errno::EINTR) => Ok(()),
        Err(e) => Err(io::Error::from(e)),
    }
}

/// One direction: bytes read from `from` and not yet written to `to` are `buf[start..end]`.
struct Half<'a> {
    from: &'a TcpStream,
    to: &'a TcpStream,
    buf: Vec<u8>,
    start: usize,
    end: usize,
    /// `from` has ended.
    eof: bool,
    /// The end has been passed on to `to`.
    closed: bool,
    counters: &'a DirectionCounters,
}

impl<'a> Half<'a> {
    fn new(from: &'a TcpStream, to: &'a TcpStream, counters: &'a DirectionCounters) -> Self {
        Self {
            from,
            to,
            buf: vec![0; READ_CHUNK_BYTES],
            start: 0,
            end: 0,
            eof: false,
            closed: false,
            counters,
        }
    }

    /// Moves what it can without blocking: reads a chunk if nothing is held, writes what is
    /// held, passes the end on; whether anything happened.
    fn step(&mut self) -> io::Result<bool> {
        let mut moved = false;
        if self.start == self.end && !self.eof {
            match (&mut &*self.from).read(&mut self.buf) {
                Ok(0) => {
                    self.eof = true;
                    moved = true;
                }
                Ok(n) => {
                    (self.start, self.end) = (0, n);
                    self.counters.max_backlog_bytes.fetch_max(n as u64, Ordering::Relaxed);
                    moved = true;
                }
                Err(e) if not_ready(&e) => {}
                Err(e) => return Err(e),
            }
        }
        while self.start < self.end {
            match (&mut &*self.to).write(&self.buf[self.start..self.end]) {
                Ok(0) => return Err(io::ErrorKind::WriteZero.into()),
                Ok(n) => {
                    self.start += n;
                    self.counters.bytes.fetch_add(n as u64, Ordering::Relaxed);
                    if self.start == self.end {
                        self.counters.chunks.fetch_add(1, Ordering::Relaxed);
                    }
                    moved = true;
                }
                Err(e) if not_ready(&e) => break,
                Err(e) => return Err(e),
            }
        }
        if self.eof && self.start == self.end && !self.closed {
            self.to.shutdown(Shutdown::Write)?;
            self.closed = true;
            moved = true;
        }
        Ok(moved)
    }

    /// What this half waits for: room in `to` while it holds bytes, else bytes from `from`.
    fn interest(&self) -> Option<(&'a TcpStream, PollFlags)> {
        if self.closed {
            None
        } else if self.start < self.end {
            Some((self.to, PollFlags::POLLOUT))
        } else {
            Some((self.from, PollFlags::POLLIN))
        }
    }
}

fn not_ready(e: &io::Error) -> bool {
    matches!(e.kind(), io::ErrorKind::WouldBlock | io::ErrorKind::Interrupted)
}
