//! The I/O of the link. Accepting runs on the caller's tokio runtime; each accepted connection
//! is relayed by OS threads on blocking sockets: per direction a **reader** that stamps each
//! chunk as it arrives and schedules it ([`Schedule`]), and a **release thread** that sleeps
//! until the chunk is due and writes it ([`wait_until`]). An ideal direction (no delay, jitter,
//! rate or stall) has no release thread: its reader writes each chunk as it reads it.
//!
//! Why threads, not tokio's timer: tokio's timer wheel has a 1 ms tick and rounds every deadline
//! up to it, so every chunk left up to a millisecond late (measured: +1.1 ms per direction,
//! docs/performance.md). A release thread sleeps with the kernel's high-resolution timer, its
//! timer slack set to 1 ns, and spins the last [`LinkConfig::spin`] before each deadline.

use std::io::{self, Read as _, Write as _};
use std::net::{Shutdown, SocketAddr, TcpStream, ToSocketAddrs as _};
use std::sync::atomic::{AtomicBool, Ordering};
use std::sync::mpsc::{Receiver, Sender, channel};
use std::sync::{Arc, Condvar, Mutex};
use std::thread::JoinHandle;
use std::time::{Duration, Instant};

use slidewire_protocol::inject::stream_seed;
use tokio::net::TcpListener;
use tracing::{debug, info, trace, warn};

use crate::arrival::StampedReader;
use crate::config::{LinkConfig, READ_CHUNK_BYTES};
use crate::schedule::Schedule;
use crate::stats::{Counters, DirectionCounters};

/// How long connecting upstream may take before the accepted connection is given up.
const CONNECT_TIMEOUT: Duration = Duration::from_secs(10);

/// The sockets of every open connection, so that stopping the link (or dropping its accept
/// task) closes them all and their threads end.
#[derive(Default)]
struct Open {
    /// Set when the link stops: release threads stop waiting for their chunks' due times.
    closing: AtomicBool,
    sockets: Mutex<Vec<(u64, TcpStream)>>,
    threads: Mutex<Vec<JoinHandle<()>>>,
}

impl Open {
    /// Sets `closing` and closes every socket registered; a connection registering its
    /// sockets after this finds `closing` set under the same lock and does not start (see
    /// [`connection`]), so none is left open.
    fn shutdown_all(&self) {
        let sockets = self.sockets.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        self.closing.store(true, Ordering::Relaxed);
        for (_, s) in sockets.iter() {
            let _ = s.shutdown(Shutdown::Both);
        }
    }

    fn forget(&self, index: u64) {
        if let Ok(mut sockets) = self.sockets.lock() {
            sockets.retain(|(i, _)| *i != index);
        }
    }

    fn take_threads(&self) -> Vec<JoinHandle<()>> {
        self.threads.lock().map(|mut t| std::mem::take(&mut *t)).unwrap_or_default()
    }
}

/// Closes every connection when the accept task ends, however it ends (stopped or aborted).
struct CloseOnDrop(Arc<Open>);

impl Drop for CloseOnDrop {
    fn drop(&mut self) {
        self.0.shutdown_all();
    }
}

/// Accepts until `stop` fires (or is dropped), then closes every connection, waits for their
/// threads and returns.
pub(crate) async fn accept_loop(
    listener: TcpListener,
    config: Arc<LinkConfig>,
    counters: Arc<Counters>,
    mut stop: tokio::sync::oneshot::Receiver<()>,
) {
    let open = Arc::new(Open::default());
    let guard = CloseOnDrop(Arc::clone(&open));
    let mut index: u64 = 0;
    loop {
        tokio::select! {
            _ = &mut stop => break,
            accepted = listener.accept() => match accepted {
                Ok((socket, peer)) => {
                    counters.connections.fetch_add(1, Ordering::Relaxed);
                    let socket = match socket.into_std().and_then(|s| {
                        s.set_nonblocking(false)?;
                        Ok(s)
                    }) {
                        Ok(s) => s,
                        Err(e) => {
                            warn!("connection {index} from {peer}: {e}");
                            continue;
                        }
                    };
                    let (config, counters, open2) =
                        (Arc::clone(&config), Arc::clone(&counters), Arc::clone(&open));
                    let spawned = std::thread::Builder::new()
                        .name(format!("link-{index}"))
                        .spawn(move || connection(socket, peer, index, &config, &counters, &open2));
                    match spawned {
                        Ok(handle) => {
                            if let Ok(mut threads) = open.threads.lock() {
                                threads.retain(|t| !t.is_finished());
                                threads.push(handle);
                            }
                        }
                        Err(e) => warn!("connection {index}: cannot start its thread: {e}"),
                    }
                    index += 1;
                }
                // A failed accept (e.g. out of file descriptors) concerns that one client.
                Err(e) => warn!("accepting a connection failed: {e}"),
            },
        }
    }
    drop(listener);
    open.shutdown_all();
    let threads = open.take_threads();
    let _ = tokio::task::spawn_blocking(move || {
        for t in threads {
            let _ = t.join();
        }
    })
    .await;
    drop(guard);
}

/// One accepted connection: connect upstream, relay both directions until both have ended or
/// either fails.
fn connection(
    downstream: TcpStream,
    peer: SocketAddr,
    index: u64,
    config: &LinkConfig,
    counters: &Counters,
    open: &Open,
) {
    let upstream = match connect(&config.upstream) {
        Ok(s) => s,
        Err(e) => {
            counters.upstream_failures.fetch_add(1, Ordering::Relaxed);
            warn!("connection {index} from {peer}: cannot reach upstream {}: {e}", config.upstream);
            return;
        }
    };
    // Each chunk is released when due: Nagle's algorithm would hold small ones back.
    for s in [&downstream, &upstream] {
        if let Err(e) = s.set_nodelay(true) {
            debug!("connection {index}: cannot set TCP_NODELAY: {e}");
        }
    }
    let clones = (|| {
        let mut sockets = open.sockets.lock().map_err(|_| io::Error::other("poisoned"))?;
        // The link stopped while this connection was connecting upstream: its sockets would
        // miss the shutdown (and an ideal direction has no other stop).
        if open.closing.load(Ordering::Relaxed) {
            return Err(io::Error::new(io::ErrorKind::Interrupted, "the link is closing"));
        }
        sockets.push((index, downstream.try_clone()?));
        sockets.push((index, upstream.try_clone()?));
        Ok::<_, io::Error>((downstream.try_clone()?, upstream.try_clone()?))
    })();
    let (down_write, up_write) = match clones {
        Ok(c) => c,
        Err(e) if e.kind() == io::ErrorKind::Interrupted => {
            info!("connection {index} from {peer} not relayed: {e}");
            open.forget(index);
            return;
        }
        Err(e) => {
            warn!("connection {index}: cannot share its sockets between threads: {e}");
            open.forget(index);
            return;
        }
    };
    info!("connection {index} from {peer} relayed to {}", config.upstream);
    counters.open.fetch_add(1, Ordering::Relaxed);
    let origin = Instant::now();
    let failed = AtomicBool::new(false);
    let stop = Stop { link: &open.closing, connection: &failed };
    // Why the connection closed: the first direction to fail (the other then ends with "the
    // link is closing", which is not why).
    let first_error: std::sync::OnceLock<String> = std::sync::OnceLock::new();
    let close_all = |why: &io::Error| {
        let _ = first_error.set(format!("{why}"));
        failed.store(true, Ordering::Relaxed);
        let _ = downstream.shutdown(Shutdown::Both);
        let _ = upstream.shutdown(Shutdown::Both);
    };
    let schedules = [("up", &config.up), ("down", &config.down)].map(|(name, dir)| {
        Schedule::new(
            dir,
            seed(config, index, &format!("{name}/jitter")),
            seed(config, index, &format!("{name}/stall")),
        )
    });
    let [up_schedule, down_schedule] = schedules;
    let results = if polled(config) {
        counters.polled.fetch_add(1, Ordering::Relaxed);
        let r = relay_polled(&downstream, &upstream, config, counters, stop);
        if let Err(e) = &r {
            close_all(e);
        }
        vec![r]
    } else {
        std::thread::scope(|scope| {
            let mut handles = Vec::new();
            for (name, from, to, schedule, c) in [
                ("up", &downstream, up_write, up_schedule, &counters.up),
                ("down", &upstream, down_write, down_schedule, &counters.down),
            ] {
                let close_all = &close_all;
                let spawned = std::thread::Builder::new()
                    .name(format!("link-{index}-{name}"))
                    .spawn_scoped(scope, move || {
                        let release = format!("link-{index}-{name}-release");
                        let r = pipe(from, to, schedule, config, origin, c, release, stop);
                        if let Err(e) = &r {
                            close_all(e);
                        }
                        r
                    });
                handles.push(spawned);
            }
            handles
                .into_iter()
                .map(|h| match h {
                    Ok(h) => {
                        h.join().unwrap_or_else(|_| Err(io::Error::other("its thread panicked")))
                    }
                    Err(e) => {
                        close_all(&e);
                        Err(e)
                    }
                })
                .collect::<Vec<_>>()
        })
    };
    counters.open.fetch_sub(1, Ordering::Relaxed);
    open.forget(index);
    let why = first_error
        .get()
        .cloned()
        .or_else(|| results.into_iter().find_map(Result::err).map(|e| e.to_string()));
    match why {
        None => info!("connection {index} closed"),
        Some(e) => info!("connection {index} closed: {e}"),
    }
}

/// Whether the link's connections are relayed by one busy-polling thread: a poll was asked
/// for, on Linux, and both directions are ideal.
pub(crate) fn polled(config: &LinkConfig) -> bool {
    cfg!(target_os = "linux")
        && !config.poll.is_zero()
        && [&config.up, &config.down].into_iter().all(|d| Schedule::new(d, 0, 0).is_ideal())
}

/// An ideal connection with [`LinkConfig::poll`]: one thread busy-polls both sockets
/// ([`crate::poll`]).
#[cfg(target_os = "linux")]
fn relay_polled(
    downstream: &TcpStream,
    upstream: &TcpStream,
    config: &LinkConfig,
    counters: &Counters,
    stop: Stop<'_>,
) -> io::Result<()> {
    crate::poll::relay(downstream, upstream, config.poll, counters, &|| stop.is_set())
}

#[cfg(not(target_os = "linux"))]
fn relay_polled(
    _: &TcpStream,
    _: &TcpStream,
    _: &LinkConfig,
    _: &Counters,
    _: Stop<'_>,
) -> io::Result<()> {
    Err(io::Error::new(io::ErrorKind::Unsupported, "a poll is used on Linux only"))
}

/// Connects to `HOST:PORT`, trying each address it resolves to.
fn connect(addr: &str) -> io::Result<TcpStream> {
    let mut last = io::Error::new(io::ErrorKind::NotFound, "the address resolves to nothing");
    for a in addr.to_socket_addrs()? {
        match TcpStream::connect_timeout(&a, CONNECT_TIMEOUT) {
            Ok(s) => return Ok(s),
            Err(e) => last = e,
        }
    }
    Err(last)
}

fn seed(config: &LinkConfig, index: u64, stream: &str) -> u64 {
    stream_seed(config.seed, &format!("link/{index}/{stream}"))
}

/// Whether the link is stopping or the connection has failed: chunks still waiting are dropped.
#[derive(Clone, Copy)]
struct Stop<'a> {
    link: &'a AtomicBool,
    connection: &'a AtomicBool,
}

impl Stop<'_> {
    fn is_set(&self) -> bool {
        self.link.load(Ordering::Relaxed) || self.connection.load(Ordering::Relaxed)
    }
}

/// A chunk on its way: its bytes and when it leaves.
struct Chunk {
    bytes: Vec<u8>,
    due: Instant,
}

/// Bytes read and not yet written, with room for one more read at most `limit` (a semaphore of
/// bytes: the reader reserves a read's worth before reading and gives back what it did not
/// read; the release thread gives back what it wrote). Between two reads what is reserved is
/// exactly what is held.
struct Backlog {
    reserved: Mutex<(usize, bool)>,
    room: Condvar,
    limit: usize,
}

impl Backlog {
    /// Waits for room for a read; `false` once the release side has closed.
    fn reserve(&self) -> bool {
        let Ok(mut state) = self.reserved.lock() else { return false };
        while !state.1 && state.0 + READ_CHUNK_BYTES > self.limit {
            state = match self.room.wait(state) {
                Ok(s) => s,
                Err(_) => return false,
            };
        }
        if state.1 {
            return false;
        }
        state.0 += READ_CHUNK_BYTES;
        true
    }

    /// Gives back `bytes`; returns what stays reserved.
    fn give_back(&self, bytes: usize) -> usize {
        let left = self.reserved.lock().map_or(0, |mut state| {
            state.0 = state.0.saturating_sub(bytes);
            state.0
        });
        self.room.notify_one();
        left
    }

    fn close(&self) {
        if let Ok(mut state) = self.reserved.lock() {
            state.1 = true;
        }
        self.room.notify_all();
    }
}

/// One direction: read, stamp, schedule; an ideal direction writes each chunk at once, any
/// other hands it to its release thread. End of stream is passed on (a half close) after every
/// chunk before it has been released.
#[allow(clippy::too_many_arguments)]
fn pipe(
    from: &TcpStream,
    to: TcpStream,
    mut schedule: Schedule,
    config: &LinkConfig,
    origin: Instant,
    counters: &DirectionCounters,
    release_name: String,
    stop: Stop<'_>,
) -> io::Result<()> {
    let mut buf = vec![0u8; READ_CHUNK_BYTES];
    if schedule.is_ideal() {
        let mut to = to;
        loop {
            let n = (&mut &*from).read(&mut buf)?;
            if n == 0 {
                return to.shutdown(Shutdown::Write);
            }
            counters.max_backlog_bytes.fetch_max(n as u64, Ordering::Relaxed);
            to.write_all(&buf[..n])?;
            counters.bytes.fetch_add(n as u64, Ordering::Relaxed);
            counters.chunks.fetch_add(1, Ordering::Relaxed);
        }
    }
    let backlog = Backlog {
        reserved: Mutex::new((0, false)),
        room: Condvar::new(),
        limit: config.backlog_bytes,
    };
    let spin = config.spin;
    std::thread::scope(|scope| {
        let (tx, rx) = channel::<Option<Chunk>>();
        let backlog = &backlog;
        let release =
            std::thread::Builder::new().name(release_name).spawn_scoped(scope, move || {
                let r = release_loop(rx, to, spin, stop, backlog, counters);
                backlog.close();
                r
            })?;
        let read = read_loop(from, &mut buf, &tx, &mut schedule, origin, backlog, counters);
        // The release thread ends at `None` (end of stream) or when the channel closes.
        drop(tx);
        let released =
            release.join().unwrap_or_else(|_| Err(io::Error::other("release thread panicked")));
        read.and(released)
    })
}

fn read_loop(
    from: &TcpStream,
    buf: &mut [u8],
    tx: &Sender<Option<Chunk>>,
    schedule: &mut Schedule,
    origin: Instant,
    backlog: &Backlog,
    counters: &DirectionCounters,
) -> io::Result<()> {
    // Each chunk is due its delay after its bytes arrived (the kernel's stamp), not after this
    // thread woke up to read them.
    let reader = StampedReader::new(from);
    if !reader.kernel_stamps() {
        debug!("no kernel receive stamps: chunks are stamped when read");
    }
    // Arrival stamps never go back (the kernel's follow the wall clock, which may step).
    let mut last = origin;
    loop {
        if !backlog.reserve() {
            // The release side closed (its socket failed): nothing more can be delivered.
            return Ok(());
        }
        let (n, now) = match reader.read(from, buf) {
            Ok(read) => read,
            Err(e) => {
                backlog.give_back(READ_CHUNK_BYTES);
                return Err(e);
            }
        };
        let now = now.max(last);
        last = now;
        // The reader is between reads: what stays reserved is what is held, this chunk included.
        let in_flight = backlog.give_back(READ_CHUNK_BYTES - n);
        if n == 0 {
            let _ = tx.send(None);
            return Ok(());
        }
        let release = schedule.release(now.duration_since(origin), n);
        if release.stalled {
            counters.stalls.fetch_add(1, Ordering::Relaxed);
        }
        counters.max_backlog_bytes.fetch_max(in_flight as u64, Ordering::Relaxed);
        trace!(bytes = n, stalled = release.stalled, "chunk in");
        let chunk = Chunk { bytes: buf[..n].to_vec(), due: origin + release.at };
        if tx.send(Some(chunk)).is_err() {
            return Ok(());
        }
    }
}

fn release_loop(
    rx: Receiver<Option<Chunk>>,
    mut to: TcpStream,
    spin: Duration,
    stop: Stop<'_>,
    backlog: &Backlog,
    counters: &DirectionCounters,
) -> io::Result<()> {
    precise_sleeps();
    while let Ok(Some(chunk)) = rx.recv() {
        if !wait_until(chunk.due, spin, &|| stop.is_set()) {
            return Err(io::Error::new(io::ErrorKind::Interrupted, "the link is closing"));
        }
        counters.released_late(Instant::now().saturating_duration_since(chunk.due));
        to.write_all(&chunk.bytes)?;
        let n = chunk.bytes.len();
        backlog.give_back(n);
        counters.bytes.fetch_add(n as u64, Ordering::Relaxed);
        counters.chunks.fetch_add(1, Ordering::Relaxed);
    }
    to.shutdown(Shutdown::Write)
}

/// The longest single sleep of a release thread: how soon it sees that the link is stopping.
const STOP_POLL: Duration = Duration::from_millis(20);

/// Returns `true` at `due` or just after, never before: sleeps (the kernel's high-resolution
/// timer) until `spin` before it, then spins. Returns `false` as soon as `stopped()` is seen
/// (checked at least every [`STOP_POLL`]).
pub(crate) fn wait_until(due: Instant, spin: Duration, stopped: &dyn Fn() -> bool) -> bool {
    loop {
        let now = Instant::now();
        let Some(left) = due.checked_duration_since(now).filter(|l| !l.is_zero()) else {
            return true;
        };
        if stopped() {
            return false;
        }
        if left > spin {
            std::thread::sleep((left - spin).min(STOP_POLL));
        } else {
            std::hint::spin_loop();
        }
    }
}

/// Linux: a sleeping thread wakes up to its timer slack (50 µs by default) after its deadline;
/// this thread's is set to 1 ns. Elsewhere the spin covers what the sleep overshoots.
fn precise_sleeps() {
    #[cfg(target_os = "linux")]
    if let Err(e) = rustix::thread::set_current_timer_slack(std::num::NonZeroU64::new(1)) {
        debug!("cannot set the release thread's timer slack: {e}");
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_release_is_never_early_and_a_stop_ends_the_wait() {
        for spin in [Duration::ZERO, Duration::from_micros(100)] {
            for ahead_us in [0, 30, 300, 3_000] {
                let due = Instant::now() + Duration::from_micros(ahead_us);
                assert!(wait_until(due, spin, &|| false));
                assert!(Instant::now() >= due, "spin {spin:?}, {ahead_us} µs ahead");
            }
        }
        let t = Instant::now();
        assert!(!wait_until(t + Duration::from_secs(3600), Duration::ZERO, &|| true));
        assert!(t.elapsed() < Duration::from_secs(60), "a stop is seen at once");
    }
}
