//! The link's delay as configured, measured: 64-byte TCP round trips through `slidewire-link` at
//! delays D from 0 to 50 ms each way, beside a direct TCP echo (the best raw round trip: blocking
//! sockets, TCP_NODELAY, one thread each side, measured before, between and after the link rows
//! and the best run kept).
//!
//! Targets (issue 17): `p50(RTT_D) − p50(RTT_0) − 2·D` within ±50 µs and the same at p99 within
//! ±200 µs, for D from 100 µs to 50 ms; the relay at D = 0 at most 2× the direct echo (p50).
//! The link's own release lateness (from its `LinkStats`) is printed beside each row: on a VM,
//! most of what the round trip adds beyond 2·D is the endpoints (and the link's readers)
//! waking up after an idle D, which a second table shows with busy-polling endpoints. Then the
//! spin sweep at D = 1 ms: how late a release is with the sleep alone and with each spin, and
//! the CPU the process burns for it. Then the relay at D = 0 with each `--poll`
//! ([`LinkConfig::poll`]: one thread busy-polls both sockets), each row beside a direct echo.
//!
//! `cargo bench -p slidewire-link --bench link` (`-- --quick`: 100 round trips per row;
//! `-- --poll-only`: the poll rows alone).

#![allow(clippy::unwrap_used, clippy::expect_used)] // a benchmark may unwrap

use std::io::{Read as _, Write as _};
use std::net::{TcpListener, TcpStream};
use std::time::{Duration, Instant};

use slidewire_link::{DEFAULT_SPIN, Direction, LinkConfig, LinkHandle, spawn};

const MSG: usize = 64;

/// Reads exactly `buf.len()` bytes: blocking, or (`poll`) spinning on a non-blocking socket.
fn read_all(s: &mut TcpStream, buf: &mut [u8], poll: bool) -> std::io::Result<()> {
    if !poll {
        return s.read_exact(buf);
    }
    let mut got = 0;
    while got < buf.len() {
        match s.read(&mut buf[got..]) {
            Ok(0) => return Err(std::io::ErrorKind::UnexpectedEof.into()),
            Ok(n) => got += n,
            Err(e) if e.kind() == std::io::ErrorKind::WouldBlock => std::hint::spin_loop(),
            Err(e) => return Err(e),
        }
    }
    Ok(())
}

/// An echo server on a free port (`poll`: busy-polling); returns its address.
fn echo_server_polling(poll: bool) -> String {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let addr = listener.local_addr().unwrap().to_string();
    std::thread::spawn(move || {
        for socket in listener.incoming() {
            let Ok(mut s) = socket else { continue };
            std::thread::spawn(move || {
                s.set_nodelay(true).unwrap();
                s.set_nonblocking(poll).unwrap();
                let mut buf = [0u8; MSG];
                while read_all(&mut s, &mut buf, poll).is_ok() {
                    if s.write_all(&buf).is_err() {
                        break;
                    }
                }
            });
        }
    });
    addr
}

/// A blocking echo server on a free port; returns its address.
fn echo_server() -> String {
    echo_server_polling(false)
}

/// `n` round trips (after 20 unmeasured) to `addr`, sorted.
fn round_trips(addr: &str, n: usize) -> Vec<Duration> {
    round_trips_polling(addr, n, false)
}

/// [`round_trips`], the client busy-polling when `poll`.
fn round_trips_polling(addr: &str, n: usize, poll: bool) -> Vec<Duration> {
    let mut s = TcpStream::connect(addr).unwrap();
    s.set_nodelay(true).unwrap();
    s.set_nonblocking(poll).unwrap();
    let mut buf = [7u8; MSG];
    let mut out = Vec::with_capacity(n);
    for i in 0..n + 20 {
        let t = Instant::now();
        s.write_all(&buf).unwrap();
        read_all(&mut s, &mut buf, poll).unwrap();
        if i >= 20 {
            out.push(t.elapsed());
        }
    }
    out.sort();
    out
}

fn pct(sorted: &[Duration], q: f64) -> Duration {
    sorted[((sorted.len() - 1) as f64 * q).round() as usize]
}

fn us(d: Duration) -> f64 {
    d.as_secs_f64() * 1e6
}

/// User + system CPU time of this process so far (Linux: `/proc/self/stat`, in clock ticks of
/// 10 ms; `None` elsewhere).
fn cpu_time() -> Option<Duration> {
    let stat = std::fs::read_to_string("/proc/self/stat").ok()?;
    let after = stat.rsplit_once(')')?.1;
    let fields: Vec<&str> = after.split_whitespace().collect();
    let ticks: u64 = fields.get(11)?.parse::<u64>().ok()? + fields.get(12)?.parse::<u64>().ok()?;
    Some(Duration::from_millis(ticks * 10))
}

/// The relay at D = 0 for each `--poll`, each row beside a direct echo measured just before it;
/// the ratio is to the best echo of the section or `best_echo` (the run's best), whichever is
/// faster.
fn poll_rows(rt: &tokio::runtime::Runtime, echo: &str, per_row: usize, best_echo: Duration) {
    println!(
        "\nthe relay at D = 0 with a poll (one thread busy-polls both sockets for that long after\n\
         each byte), each row beside a direct echo; CPU: this process (client, echo and link)"
    );
    // Long enough rows for the CPU figures (read in 10 ms ticks).
    let n = per_row * 25;
    let polls_us = [0u64, 20, 50, 200, 1_000];
    let mut rows = Vec::new();
    for &poll_us in &polls_us {
        let (echo_rtt, echo_cpu) = with_cpu(|| round_trips(echo, n));
        let link = link_polling(rt, echo, Duration::from_micros(poll_us));
        let addr = link.local_addr().to_string();
        let (rtt, cpu) = with_cpu(|| round_trips(&addr, n));
        rt.block_on(link.shutdown());
        rows.push((poll_us, echo_rtt, echo_cpu, rtt, cpu));
    }
    let best = rows.iter().map(|r| pct(&r.1, 0.5)).min().unwrap_or(best_echo).min(best_echo);
    println!("best direct echo p50 {:.1} µs", us(best));
    println!(
        "{:>8} {:>11} {:>11} {:>7} {:>12} {:>7} | {:>18} {:>7}",
        "poll",
        "RTT p50 µs",
        "RTT p99 µs",
        "CPU %",
        "÷ best echo",
        "÷ echo",
        "echo p50/p99 µs",
        "CPU %"
    );
    for (poll_us, echo_rtt, echo_cpu, rtt, cpu) in rows {
        let p50 = us(pct(&rtt, 0.5));
        println!(
            "{:>8} {:>11.1} {:>11.1} {:>7} {:>11.2}× {:>6.2}× | {:>8.1}/{:<9.1} {:>7}",
            format!("{poll_us}µs"),
            p50,
            us(pct(&rtt, 0.99)),
            cpu,
            p50 / us(best),
            p50 / us(pct(&echo_rtt, 0.5)),
            us(pct(&echo_rtt, 0.5)),
            us(pct(&echo_rtt, 0.99)),
            echo_cpu,
        );
    }
}

/// `f()` and the CPU this process burnt meanwhile, in percent of one core ("—" where unknown).
fn with_cpu<T>(f: impl FnOnce() -> T) -> (T, String) {
    let (t0, c0) = (Instant::now(), cpu_time());
    let out = f();
    let (wall, c1) = (t0.elapsed(), cpu_time());
    let cpu = match (c0, c1) {
        (Some(a), Some(b)) => format!("{:.1}", 100.0 * (b - a).as_secs_f64() / wall.as_secs_f64()),
        _ => "—".to_owned(),
    };
    (out, cpu)
}

/// An ideal link to `upstream` that busy-polls for `poll`.
fn link_polling(rt: &tokio::runtime::Runtime, upstream: &str, poll: Duration) -> LinkHandle {
    let mut config = LinkConfig::new("127.0.0.1:0", upstream);
    config.poll = poll;
    rt.block_on(spawn(config)).unwrap()
}

fn link_to(
    rt: &tokio::runtime::Runtime,
    upstream: &str,
    delay: Duration,
    spin: Duration,
) -> LinkHandle {
    let mut config = LinkConfig::new("127.0.0.1:0", upstream);
    config = config.both(Direction { delay, ..Direction::default() });
    config.spin = spin;
    rt.block_on(spawn(config)).unwrap()
}

fn main() {
    let quick = std::env::args().any(|a| a == "--quick");
    let per_row = if quick { 100 } else { 400 };
    let rt =
        tokio::runtime::Builder::new_multi_thread().worker_threads(1).enable_all().build().unwrap();
    let echo = echo_server();
    if std::env::args().any(|a| a == "--poll-only") {
        poll_rows(&rt, &echo, per_row, Duration::MAX);
        return;
    }
    let mut direct = Vec::new();
    direct.push(round_trips(&echo, per_row));

    let delays_us: [u64; 10] = [0, 100, 200, 500, 1_000, 2_000, 5_000, 10_000, 20_000, 50_000];
    let mut rows = Vec::new();
    for (i, &d_us) in delays_us.iter().enumerate() {
        let d = Duration::from_micros(d_us);
        // At most ~20 s per row.
        let n =
            if d.is_zero() { per_row } else { per_row.min((10_000_000 / d_us) as usize).max(100) };
        let link = link_to(&rt, &echo, d, DEFAULT_SPIN);
        let addr = link.local_addr().to_string();
        let rtt = round_trips(&addr, n);
        let stats = rt.block_on(link.shutdown());
        rows.push((d, rtt, stats.up.release_late, stats.down.release_late));
        if i == delays_us.len() / 2 {
            direct.push(round_trips(&echo, per_row));
        }
    }
    direct.push(round_trips(&echo, per_row));
    let best = direct.iter().min_by_key(|r| pct(r, 0.5)).unwrap();
    let (zero50, zero99) = (pct(&rows[0].1, 0.5), pct(&rows[0].1, 0.99));

    println!("link delay as configured (64-byte TCP round trips, spin {:?})", DEFAULT_SPIN);
    println!(
        "direct echo p50 {:.1} µs / p99 {:.1} µs (best of {} runs: p50 {:?})",
        us(pct(best, 0.5)),
        us(pct(best, 0.99)),
        direct.len(),
        direct.iter().map(|r| format!("{:.1}", us(pct(r, 0.5)))).collect::<Vec<_>>()
    );
    let ratio = us(zero50) / us(pct(best, 0.5));
    println!(
        "relay at D = 0: p50 {:.1} µs, p99 {:.1} µs: {ratio:.2}× the direct echo (target ≤ 2×): {}",
        us(zero50),
        us(zero99),
        if ratio <= 2.0 { "met" } else { "NOT met" }
    );
    println!(
        "{:>8} {:>5} {:>11} {:>11} {:>16} {:>16} {:>8} | {:>22}",
        "D",
        "n",
        "RTT p50 µs",
        "RTT p99 µs",
        "p50−p50₀−2D µs",
        "p99−p99₀−2D µs",
        "targets",
        "link's release late p50/p99 µs (up, down)"
    );
    let mut all_met = ratio <= 2.0;
    for (d, rtt, up, down) in &rows {
        let e50 = us(pct(rtt, 0.5)) - us(zero50) - 2.0 * us(*d);
        let e99 = us(pct(rtt, 0.99)) - us(zero99) - 2.0 * us(*d);
        let met = d.is_zero() || (e50.abs() <= 50.0 && e99.abs() <= 200.0);
        all_met &= met;
        let verdict = if d.is_zero() {
            "—"
        } else if met {
            "met"
        } else {
            "NOT met"
        };
        println!(
            "{:>8} {:>5} {:>11.1} {:>11.1} {:>16.1} {:>16.1} {:>8} | {:>6.1}/{:<6.1} {:>6.1}/{:<6.1}",
            format!("{d:?}"),
            rtt.len(),
            us(pct(rtt, 0.5)),
            us(pct(rtt, 0.99)),
            e50,
            e99,
            verdict,
            us(up.p50),
            us(up.p99),
            us(down.p50),
            us(down.p99),
        );
    }
    println!("all targets: {}", if all_met { "met" } else { "NOT met" });

    poll_rows(&rt, &echo, per_row, pct(best, 0.5));

    println!(
        "\nthe same with busy-polling endpoints (no wake-up of the client or the echo after an idle D;\n\
         what remains is the link: its release and its readers' wake-ups)"
    );
    let polling_echo = echo_server_polling(true);
    let direct_polling = round_trips_polling(&polling_echo, per_row, true);
    println!(
        "direct echo p50 {:.1} µs / p99 {:.1} µs",
        us(pct(&direct_polling, 0.5)),
        us(pct(&direct_polling, 0.99))
    );
    let mut base = None;
    for d_us in [0u64, 100, 1_000, 10_000, 50_000] {
        let d = Duration::from_micros(d_us);
        let n =
            if d.is_zero() { per_row } else { per_row.min((10_000_000 / d_us) as usize).max(100) };
        let link = link_to(&rt, &polling_echo, d, DEFAULT_SPIN);
        let rtt = round_trips_polling(&link.local_addr().to_string(), n, true);
        rt.block_on(link.shutdown());
        let (p50, p99) = (us(pct(&rtt, 0.5)), us(pct(&rtt, 0.99)));
        let (b50, b99) = *base.get_or_insert((p50, p99));
        println!(
            "{:>8} p50 {:>10.1} µs p99 {:>10.1} µs   p50−p50₀−2D {:>7.1} µs   p99−p99₀−2D {:>7.1} µs",
            format!("{d:?}"),
            p50,
            p99,
            p50 - b50 - 2.0 * us(d),
            p99 - b99 - 2.0 * us(d)
        );
    }

    println!("\nspin at D = 1 ms: how late a release is, and the CPU it costs");
    println!(
        "{:>8} {:>16} {:>16} {:>12} | {:>26}",
        "spin",
        "p50−p50₀−2D µs",
        "p99−p99₀−2D µs",
        "CPU % core",
        "link's release late p50/p99/max µs"
    );
    for spin_us in [0u64, 20, 50, 100, 200] {
        let link = link_to(&rt, &echo, Duration::from_millis(1), Duration::from_micros(spin_us));
        let addr = link.local_addr().to_string();
        let (rtt, cpu) = with_cpu(|| round_trips(&addr, per_row));
        let late = rt.block_on(link.shutdown()).up.release_late;
        println!(
            "{:>8} {:>16.1} {:>16.1} {:>12} | {:>8.1}/{:.1}/{:.1} ({} releases)",
            format!("{spin_us}µs"),
            us(pct(&rtt, 0.5)) - us(zero50) - 2_000.0,
            us(pct(&rtt, 0.99)) - us(zero99) - 2_000.0,
            cpu,
            us(late.p50),
            us(late.p99),
            us(late.max),
            late.count
        );
    }
}
