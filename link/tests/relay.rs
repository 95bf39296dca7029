//! The link emulator as a library, alone: bytes arrive complete and in order, delays never fall
//! below the configured one, a rate limits throughput, stalls follow the seed, and an
//! unreachable upstream is counted. (A real Zenoh loop through the link, and the `slidewire link`
//! command, are tested in the workspace's `tests/link.rs`.)
//!
//! Every wait has a timeout; readiness is by message. Bounds that depend on the machine (how late
//! a delay may be, how far below the rate a transfer may fall) are loose enough for a loaded
//! 2-core machine; the bounds the emulator guarantees (never early, never above the rate) are
//! exact.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may unwrap

use std::time::{Duration, Instant};

use slidewire_link::{Direction, LinkConfig, LinkHandle, LinkStats, Rate, Stall, spawn};
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::mpsc;

const MS: Duration = Duration::from_millis(1);

/// Upper bound of any single step of a test.
const STEP: Duration = Duration::from_secs(60);

/// Held by the tests that measure time and by those that load the machine (bulk transfers, a
/// busy-polling link), so that this file's own tests do not load each other's measurements.
static ONE_AT_A_TIME: tokio::sync::Mutex<()> = tokio::sync::Mutex::const_new(());

async fn timed<T>(what: &str, f: impl Future<Output = T>) -> T {
    tokio::time::timeout(STEP, f).await.unwrap_or_else(|_| panic!("{what}: no end within {STEP:?}"))
}

/// An upstream listener on a free loopback port.
async fn upstream() -> (TcpListener, String) {
    let listener = TcpListener::bind("127.0.0.1:0").await.unwrap();
    let addr = listener.local_addr().unwrap().to_string();
    (listener, addr)
}

async fn link(config: LinkConfig) -> LinkHandle {
    spawn(config).await.unwrap()
}

/// Byte `i` of a stream named `seed`: a pattern that never repeats with the chunk sizes.
fn pattern(seed: u64, i: u64) -> u8 {
    ((i ^ seed).wrapping_mul(0x9E37_79B9_7F4A_7C15) >> 56) as u8
}

/// Writes `len` bytes of `pattern(seed, ·)` in chunks of 1 to 7919 bytes.
async fn write_pattern(w: &mut (impl AsyncWriteExt + Unpin), seed: u64, len: u64) {
    let mut i = 0u64;
    let mut size = 1u64;
    while i < len {
        let n = size.min(len - i);
        let chunk: Vec<u8> = (i..i + n).map(|k| pattern(seed, k)).collect();
        w.write_all(&chunk).await.unwrap();
        i += n;
        size = size * 31 % 7919 + 1;
    }
}

/// Reads to the end and checks every byte against `pattern(seed, ·)`; returns the count.
async fn check_pattern(r: &mut (impl AsyncReadExt + Unpin), seed: u64) -> u64 {
    let mut buf = vec![0u8; 50_000];
    let mut i = 0u64;
    loop {
        let n = r.read(&mut buf).await.unwrap();
        if n == 0 {
            return i;
        }
        for &b in &buf[..n] {
            assert_eq!(b, pattern(seed, i), "byte {i}");
            i += 1;
        }
    }
}

/// Sends `len` bytes each way through a link of `config` (both ends half-close after their
/// last byte) and checks every byte arrives in order; returns the link's counters.
async fn transfer_both_ways(config: LinkConfig, len: u64) -> LinkStats {
    let (listener, up_addr) = upstream().await;
    let link = link(LinkConfig { upstream: up_addr, ..config }).await;
    let server = tokio::spawn(async move {
        let (socket, _) = listener.accept().await.unwrap();
        let (mut r, mut w) = socket.into_split();
        let send = async {
            write_pattern(&mut w, 2, len).await;
            w.shutdown().await.unwrap();
        };
        let (_, got) = tokio::join!(send, check_pattern(&mut r, 1));
        got
    });
    let client = TcpStream::connect(link.local_addr()).await.unwrap();
    let (mut r, mut w) = client.into_split();
    let send = async {
        write_pattern(&mut w, 1, len).await;
        w.shutdown().await.unwrap();
    };
    let (_, down) =
        timed("the transfer", async { tokio::join!(send, check_pattern(&mut r, 2)) }).await;
    let up = timed("the upstream side", server).await.unwrap();
    assert_eq!((up, down), (len, len));
    let s = timed("the link's shutdown", link.shutdown()).await;
    assert_eq!((s.connections, s.upstream_failures), (1, 0));
    assert_eq!((s.up.bytes, s.down.bytes), (len, len));
    s
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_byte_stream_arrives_complete_and_in_order_both_ways_within_the_backlog() {
    let _alone = ONE_AT_A_TIME.lock().await;
    const BACKLOG: usize = 64 * 1024;
    let jittery = Direction { delay: MS, jitter: 2 * MS, ..Direction::default() };
    let mut config = LinkConfig::new("127.0.0.1:0", "").both(jittery);
    config.backlog_bytes = BACKLOG;
    config.seed = 3;
    // A poll is for ideal links only: this one is relayed by a reader and a release thread
    // per direction.
    config.poll = Duration::from_micros(200);
    let s = transfer_both_ways(config, 4_000_000).await;
    assert_eq!(s.polled, 0, "{s}");
    for d in [s.up, s.down] {
        assert!(d.max_backlog_bytes <= BACKLOG as u64, "backlog bound: {s}");
        assert_eq!(d.stalls, 0);
    }
}

/// `--poll`: one thread relays both directions of an ideal connection, busy-polling; bytes
/// still arrive complete and in order, ends are passed on, and a direction whose receiver does
/// not read holds its bytes without stopping the other direction.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_polled_connection_relays_both_ways_and_one_full_direction_does_not_stop_the_other() {
    let _alone = ONE_AT_A_TIME.lock().await;
    let mut config = LinkConfig::new("127.0.0.1:0", "");
    config.poll = Duration::from_micros(200);
    let s = transfer_both_ways(config.clone(), 4_000_000).await;
    assert_eq!(s.polled, 1, "the connection was relayed by the polling thread: {s}");

    // Upstream reads nothing while the client floods it with far more than the sockets'
    // buffers hold (tens of MiB even on a host tuned for bulk transfers), so the link's up half
    // soon holds bytes it cannot write; meanwhile upstream's pings must keep coming through the
    // down half. The pings go on until the client's socket has been found full (after 1 MiB) and
    // 100 more pings have passed: the upstream socket's buffers fill within about a millisecond
    // of that, and a link stuck on the full direction stops the pings (it did, 10 times of 10).
    const FLOOD: usize = 256 << 20;
    let (listener, up_addr) = upstream().await;
    let link = link(LinkConfig { upstream: up_addr, ..config }).await;
    let client = TcpStream::connect(link.local_addr()).await.unwrap();
    let (mut server, _) = timed("the relayed connection", listener.accept()).await.unwrap();
    let (mut client_r, client_w) = client.into_split();
    let full = std::sync::Arc::new(std::sync::atomic::AtomicBool::new(false));
    let flood = tokio::spawn({
        let full = std::sync::Arc::clone(&full);
        async move {
            let block = vec![7u8; 1 << 16];
            let mut sent = 0;
            while sent < FLOOD {
                match client_w.try_write(&block[..block.len().min(FLOOD - sent)]) {
                    Ok(n) => sent += n,
                    Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => {
                        full.store(sent >= 1 << 20, std::sync::atomic::Ordering::Relaxed);
                        client_w.writable().await.unwrap();
                    }
                    Err(e) => panic!("{e}"),
                }
            }
            client_w
        }
    });
    let mut pings_after_full = 0;
    timed("the other direction's pings", async {
        while pings_after_full < 100 {
            let was_full = full.load(std::sync::atomic::Ordering::Relaxed);
            server.write_all(b"ping").await.unwrap();
            let mut answer = [0u8; 4];
            client_r.read_exact(&mut answer).await.unwrap();
            assert_eq!(&answer, b"ping");
            pings_after_full += u32::from(was_full);
        }
    })
    .await;
    assert!(!flood.is_finished(), "the flood should be held back by the unread upstream");
    // Now upstream reads: everything arrives.
    let mut buf = vec![0u8; 1 << 20];
    let mut got = 0;
    timed("the flood", async {
        while got < FLOOD {
            let n = server.read(&mut buf).await.unwrap();
            assert!(n > 0, "upstream's stream ended after {got} of {FLOOD} bytes");
            got += n;
        }
    })
    .await;
    let _client_w = timed("the flood's end", flood).await.unwrap();
    let pings = link.stats().down.bytes;
    let s = timed("the link's shutdown", link.shutdown()).await;
    assert_eq!((s.up.bytes, s.down.bytes), (FLOOD as u64, pings));
    assert!(pings >= 400, "{pings} bytes of pings");
    assert_eq!((s.connections, s.polled), (1, 1));
}

/// Message size of the lockstep exchanges.
const MSG: usize = 64;

/// Sends `count` messages through `link` one at a time (the next once the echo of the previous
/// is back) to an echo server at its upstream; returns each message's one-way delays (up, down)
/// measured on this process's clock.
async fn ping_pong(
    link: &LinkHandle,
    listener: TcpListener,
    count: usize,
) -> Vec<(Duration, Duration)> {
    let (stamps_tx, mut stamps) = mpsc::unbounded_channel::<(Instant, Instant)>();
    let server = tokio::spawn(async move {
        let (mut socket, _) = listener.accept().await.unwrap();
        let mut buf = [0u8; MSG];
        while socket.read_exact(&mut buf).await.is_ok() {
            let arrived = Instant::now();
            let sent = Instant::now();
            socket.write_all(&buf).await.unwrap();
            if stamps_tx.send((arrived, sent)).is_err() {
                break;
            }
        }
    });
    let mut client = TcpStream::connect(link.local_addr()).await.unwrap();
    client.set_nodelay(true).unwrap();
    let mut delays = Vec::with_capacity(count);
    for k in 0..count {
        let msg = [k as u8; MSG];
        let sent = Instant::now();
        client.write_all(&msg).await.unwrap();
        let mut back = [0u8; MSG];
        timed("an echo", client.read_exact(&mut back)).await.unwrap();
        let back_at = Instant::now();
        assert_eq!(back, msg);
        let (arrived, echoed) = timed("a stamp", stamps.recv()).await.unwrap();
        delays.push((arrived - sent, back_at - echoed));
    }
    drop(client);
    timed("the echo server", server).await.unwrap();
    delays
}

fn median(mut v: Vec<Duration>) -> Duration {
    v.sort();
    v[v.len() / 2]
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn delay_is_a_strict_lower_bound_and_the_median_is_near_delay_plus_half_the_jitter() {
    let _alone = ONE_AT_A_TIME.lock().await;
    let (listener, up_addr) = upstream().await;
    let up = Direction { delay: 20 * MS, jitter: 4 * MS, ..Direction::default() };
    let down = Direction { delay: 10 * MS, jitter: 2 * MS, ..Direction::default() };
    let mut config = LinkConfig::new("127.0.0.1:0", up_addr);
    (config.up, config.down, config.seed) = (up, down, 11);
    let link = link(config).await;
    let delays = ping_pong(&link, listener, 60).await;
    for (name, dir, d) in [
        ("up", up, delays.iter().map(|x| x.0).collect::<Vec<_>>()),
        ("down", down, delays.iter().map(|x| x.1).collect::<Vec<_>>()),
    ] {
        let min = *d.iter().min().unwrap();
        let max = *d.iter().max().unwrap();
        let med = median(d.clone());
        println!(
            "{name}: delay {:?} + U[0, {:?}]: min {min:?}, median {med:?}, max {max:?}",
            dir.delay, dir.jitter
        );
        // Never early: every message waited at least the configured delay.
        assert!(min >= dir.delay, "{name}: a message arrived after {min:?} < {:?}", dir.delay);
        // Sparse traffic: delay + U[0, J], median delay + J/2; 4 ms of scheduling on a loaded
        // machine.
        let bound = dir.delay + dir.jitter / 2 + 4 * MS;
        assert!(med <= bound, "{name}: median {med:?} > {bound:?}");
        // The jitter is there: 60 uniform draws on [0, J] span more than J/2 (seeded: they do),
        // and a late release can only shrink that by its lateness.
        assert!(max - min >= dir.jitter / 2 - MS, "{name}: spread {:?}", max - min);
    }
    let s = link.shutdown().await;
    assert_eq!((s.up.chunks, s.down.chunks), (60, 60), "one chunk per message: {s}");
}

/// The delay as configured, not rounded up to a timer tick: a fixed delay each way (no jitter),
/// sparse traffic, and the median one-way delay within 400 µs of it. tokio's 1 ms timer, which
/// the link used before, made it 1.1 ms late per direction at the median.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_fixed_delay_is_held_to_well_under_a_timer_tick() {
    let _alone = ONE_AT_A_TIME.lock().await;
    let (listener, up_addr) = upstream().await;
    let up = Direction { delay: Duration::from_micros(300), ..Direction::default() };
    let down = Direction { delay: 2 * MS, ..Direction::default() };
    let mut config = LinkConfig::new("127.0.0.1:0", up_addr);
    (config.up, config.down) = (up, down);
    let link = link(config).await;
    let delays = ping_pong(&link, listener, 200).await;
    for (name, dir, d) in [
        ("up", up, delays.iter().map(|x| x.0).collect::<Vec<_>>()),
        ("down", down, delays.iter().map(|x| x.1).collect::<Vec<_>>()),
    ] {
        let min = *d.iter().min().unwrap();
        let med = median(d.clone());
        println!("{name}: delay {:?}: min {min:?}, median {med:?}", dir.delay);
        assert!(min >= dir.delay, "{name}: a message arrived after {min:?} < {:?}", dir.delay);
        let late = med - dir.delay;
        assert!(late <= Duration::from_micros(400), "{name}: median {late:?} late");
    }
    link.shutdown().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_rate_limits_a_bulk_transfer_each_way() {
    let _alone = ONE_AT_A_TIME.lock().await;
    const UP_BITS: u64 = 10_000_000;
    const DOWN_BITS: u64 = 4_000_000;
    // Two seconds each way at the rate.
    const UP_LEN: u64 = 2 * UP_BITS / 8;
    const DOWN_LEN: u64 = 2 * DOWN_BITS / 8;
    let (listener, up_addr) = upstream().await;
    let mut config = LinkConfig::new("127.0.0.1:0", up_addr);
    config.up.rate = Rate::BitsPerSecond(UP_BITS);
    config.down.rate = Rate::BitsPerSecond(DOWN_BITS);
    let link = link(config).await;
    let start = Instant::now();
    let server = tokio::spawn(async move {
        let (socket, _) = listener.accept().await.unwrap();
        let (mut r, mut w) = socket.into_split();
        let send = async {
            write_pattern(&mut w, 4, DOWN_LEN).await;
            w.shutdown().await.unwrap();
        };
        let (_, got) = tokio::join!(send, check_pattern(&mut r, 3));
        (got, start.elapsed())
    });
    let client = TcpStream::connect(link.local_addr()).await.unwrap();
    let (mut r, mut w) = client.into_split();
    let send = async {
        write_pattern(&mut w, 3, UP_LEN).await;
        w.shutdown().await.unwrap();
    };
    let (_, down) =
        timed("the transfer", async { tokio::join!(send, check_pattern(&mut r, 4)) }).await;
    let down_time = start.elapsed();
    let (up, up_time) = timed("the upstream side", server).await.unwrap();
    assert_eq!((up, down), (UP_LEN, DOWN_LEN));
    for (name, rate, len, time) in
        [("up", UP_BITS, UP_LEN, up_time), ("down", DOWN_BITS, DOWN_LEN, down_time)]
    {
        let measured = (len * 8) as f64 / time.as_secs_f64();
        println!(
            "{name}: {len} B in {time:?}: {:.3} Mbit/s of {:.3}",
            measured / 1e6,
            rate as f64 / 1e6
        );
        // Never above the rate (the serialisation model guarantees it); at least 80 % of it
        // (the wire is idle only while the link waits for the sender or the timer).
        assert!(measured <= rate as f64, "{name}: {measured} bit/s above {rate}");
        assert!(measured >= 0.8 * rate as f64, "{name}: {measured} bit/s below 80 % of {rate}");
    }
}

async fn stall_run(stall: Stall, seed: u64) -> LinkStats {
    let (listener, up_addr) = upstream().await;
    let mut config =
        LinkConfig::new("127.0.0.1:0", up_addr).both(Direction { stall, ..Direction::default() });
    config.seed = seed;
    let link = link(config).await;
    let delays = ping_pong(&link, listener, 200).await;
    let s = link.shutdown().await;
    assert_eq!((s.up.chunks, s.down.chunks), (200, 200), "one chunk per message: {s}");
    if s.up.stalls > 0 {
        let longest = delays.iter().map(|d| d.0).max().unwrap();
        assert!(longest >= stall.duration, "a stalled message waits the stall: {longest:?}");
    }
    s
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn stalls_follow_the_seed_and_probability_zero_gives_none() {
    let stall = Stall { probability: 0.05, duration: 5 * MS };
    let a = stall_run(stall, 7).await;
    let b = stall_run(stall, 7).await;
    println!(
        "seed 7, P = 0.05 over 200 chunks each way: up {} stalls, down {}",
        a.up.stalls, a.down.stalls
    );
    assert_eq!((a.up.stalls, a.down.stalls), (b.up.stalls, b.down.stalls));
    assert!(a.up.stalls > 0 && a.down.stalls > 0, "P = 0.05 over 200 chunks stalls: {a}");
    let none = stall_run(Stall { probability: 0.0, duration: 5 * MS }, 7).await;
    assert_eq!((none.up.stalls, none.down.stalls), (0, 0));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_poll_beyond_ten_milliseconds_is_refused() {
    let mut config = LinkConfig::new("127.0.0.1:0", "127.0.0.1:9");
    config.poll = slidewire_link::MAX_POLL + Duration::from_nanos(1);
    let Err(e) = spawn(config).await else { panic!("a poll beyond 10 ms was accepted") };
    let e = e.to_string();
    assert!(e.contains("a poll of") && e.contains("at most 10ms"), "{e}");
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_unreachable_upstream_closes_the_connection_and_is_counted() {
    let (listener, up_addr) = upstream().await;
    drop(listener);
    let link = link(LinkConfig::new("127.0.0.1:0", up_addr)).await;
    let mut client = TcpStream::connect(link.local_addr()).await.unwrap();
    let mut buf = [0u8; 1];
    // Closed (end of stream or reset), not left hanging.
    let got = timed("the close", client.read(&mut buf)).await;
    assert!(matches!(got, Ok(0) | Err(_)), "{got:?}");
    let s = link.shutdown().await;
    assert_eq!((s.connections, s.upstream_failures, s.open), (1, 1, 0));
}
