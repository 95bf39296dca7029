//! Network benchmark: the closed loop over Zenoh against raw ping/pongs, in one run.
//!
//! `cargo bench --bench network` measures, side by side on loopback, with two processes each:
//!
//! 1. raw TCP ping/pong (the floor);
//! 2. raw Zenoh ping/pong, both sides blocking on their subscriber;
//! 3. raw Zenoh ping/pong, the ping side spinning on its subscriber, the pong side answering in
//!    zenoh's callback or from a blocking receive (the best of these is the reference);
//! 4. slidewire's lockstep closed loop (`slidewire plant` + `slidewire controller`),
//!    its round trip and its throughput over the 10 s scenario, for the ways each agent can
//!    wait (`--wait callback-spin|adaptive|spin|park|callback`), and the in-process demo;
//! 5. slidewire's real-time loop at 1 kHz, per timing strategy: late commands, deadline misses,
//!    period lateness;
//! 6. the dashboard recording 10 robot/controller pairs at 1 kHz: gaps, CPU, bytes per
//!    robot-second, memory over time;
//! 7. (`cpu`, only when named) the CPU each agent burns: lockstep at the default and with the
//!    plant in the callback alone or parked (per step and percent of a core), real time at
//!    1 kHz per timing strategy;
//! 8. (`lab`) a lab on one host: 8 robots at 1 kHz with their controllers and a dashboard, from
//!    one plant process (`--robots`, spinning; then sleeping in `SCHED_FIFO`, with the
//!    dashboard at its priority and at `--nice 19`, express and `--batched`, and spinning the
//!    last 400 µs of each period) and one
//!    controller process (in `SCHED_FIFO` beside a plant in it), beside a plant and a controller process per robot: deadline misses,
//!    late commands and round trips per robot, CPU per kind of agent, the recording's gaps;
//! 9. (`router`) deployment (c): the default loop with both agents clients of `slidewire
//!    router` (`--runtime zenoh`, then `one-worker`), beside raw zenoh ping/pongs through the
//!    same router, and the ratios; then ABBA pairs of the fastest raw row's kind and the loop,
//!    the ratios of their medians and the median of the pairs' ratios;
//! 10. the cost of end-to-end authentication (`--auth-key`, PROTOCOL.md "Authentication"): the
//!     default lockstep loop without and with the robot's key, in alternating pairs (ABBA), the
//!     ratio of their medians and the median of the pairs' ratios (target: within 5 %).
//!
//! Payloads of the raw ping/pongs have the sizes of slidewire's state and command messages.
//! Filters: `cargo bench --bench network -- raw loop realtime lab router dashboard cpu auth` (any subset;
//! `cpu` and `auth` run only when named; `SLIDEWIRE_BENCH_AUTH_PAIRS` pairs, default 12;
//! `SLIDEWIRE_BENCH_ROUTER_PAIRS` ABBA pairs through the router after its rows, default 4, 0 for none).
//! Durations: `SLIDEWIRE_BENCH_RT_S` (real time, default 60), `SLIDEWIRE_BENCH_DASH_S`
//! (dashboard, default 60), `SLIDEWIRE_BENCH_LAB_S` (lab, default 10) and
//! `SLIDEWIRE_BENCH_LAB_ROBOTS` (default 8); `SLIDEWIRE_BENCH_LAB_ROWS=3,4` runs only those rows
//! of the lab (numbered from 1 as printed). `SLIDEWIRE_BENCH_LOW_LATENCY=1` runs the raw ping/pongs and the
//! closed loop on zenoh's experimental low-latency transport; `SLIDEWIRE_BENCH_NO_FOOTER=1`
//! records the dashboard run without the RRD footer.

#![allow(missing_docs, clippy::unwrap_used, clippy::expect_used)] // a benchmark binary

use std::io::{BufRead, BufReader, Read, Write};
use std::net::{TcpListener, TcpStream};
use std::process::{Child, Command, Stdio};
use std::sync::mpsc::channel;
use std::time::{Duration, Instant};

use slidewire_plant::agent::DelayHistogram;
use slidewire_protocol::session::SessionOptions;
use zenoh::Wait as _;
use zenoh::qos::{CongestionControl, Priority};

const ROUND_TRIPS: usize = 20_000;
const WARM_UP: usize = 2_000;

/// Round trips of one raw ping/pong: each in µs, and the wall time of the measured ones.
struct RoundTrips {
    rtt_us: Vec<f64>,
    wall: Duration,
}

impl RoundTrips {
    /// Round trips per second over the measured count (the raw rate the loop is held to).
    fn per_s(&self) -> f64 {
        self.rtt_us.len() as f64 / self.wall.as_secs_f64()
    }
}

/// p50/p90/p99/max with the estimator the agents use (the same HDR histogram), so raw rows
/// and loop rows compare like with like.
fn percentiles(r: &RoundTrips) -> (f64, f64, f64, f64) {
    let mut h = DelayHistogram::default();
    for us in &r.rtt_us {
        h.record_ns(us * 1e3);
    }
    let s = h.summary();
    (s.p50_us, s.p90_us, s.p99_us, s.max_us)
}

fn row(name: &str, rtt_us: (f64, f64, f64, f64), per_s: f64, steal: f64) {
    println!(
        "{name:<58} {:>9.1} {:>9.1} {:>9.1} {:>9.1} {per_s:>10.0} {steal:>8.1}",
        rtt_us.0, rtt_us.1, rtt_us.2, rtt_us.3
    );
}

/// The header of [`row`]'s table.
fn header() {
    println!(
        "{:<58} {:>9} {:>9} {:>9} {:>9} {:>10} {:>8}",
        "", "p50", "p90", "p99", "max", "per s", "steal %"
    );
}

/// The best raw zenoh figures of a run, each taken from whichever raw row is best at it (the
/// strictest reference): the lowest p50, the lowest p99, the highest rate; and the row whose
/// p50 was lowest (its index in the rows given).
struct BestRaw {
    p50: f64,
    p99: f64,
    rate: f64,
    fastest: usize,
}

/// A raw zenoh ping/pong row: its name, whether the ping spins, the pong answers in zenoh's
/// callback, both run on the loop agents' one-worker runtime.
type RawRow<'a> = (&'a str, bool, bool, bool);

/// Runs one raw ping/pong of `row`'s kind, `via` a router or peer to peer.
fn raw_zenoh(
    size: usize,
    &(_, spin, pong_callback, tuned): &RawRow<'_>,
    via: Option<&str>,
) -> RoundTrips {
    if tuned {
        zenoh_ping_on_loop_runtime(size, spin, pong_callback, via)
    } else {
        zenoh_ping(size, spin, pong_callback, 0, via)
    }
}

/// Runs and prints the raw zenoh ping/pongs `rows`, `via` a router or peer to peer, and
/// returns their best figures.
fn raw_zenoh_rows(size: usize, rows: &[RawRow<'_>], via: Option<&str>) -> BestRaw {
    let mut best = BestRaw { p50: f64::INFINITY, p99: f64::INFINITY, rate: 0.0, fastest: 0 };
    for (i, raw) in rows.iter().enumerate() {
        let (r, st) = with_steal(|| raw_zenoh(size, raw, via));
        let p = percentiles(&r);
        row(raw.0, p, r.per_s(), st);
        if p.0 < best.p50 {
            best.fastest = i;
        }
        best.p50 = best.p50.min(p.0);
        best.p99 = best.p99.min(p.2);
        best.rate = best.rate.max(r.per_s());
    }
    best
}

/// `runs` against `reference` (each a list of (p50, p99, per s)): the median of each figure
/// over each list and their ratio, printed as `p50 a / b µs = r×, p99 …, per s …`.
fn median_ratios(runs: &[[f64; 3]], reference: &[[f64; 3]]) -> String {
    let (a, b) = (medians(runs), medians(reference));
    format!(
        "p50 {:.1} / {:.1} µs = {:.3}×, p99 {:.1} / {:.1} µs = {:.3}×, per s {:.0} / {:.0} = {:.3}×",
        a[0],
        b[0],
        a[0] / b[0],
        a[1],
        b[1],
        a[1] / b[1],
        a[2],
        b[2],
        a[2] / b[2],
    )
}

/// The same lists taken pair by pair: in ABBA order the i-th run of each side ran beside the
/// i-th of the other, so each pair's ratio cancels what the machine did over both (the loop's
/// runs fall in one of two modes, ~27 or ~35 µs, and how many of each a side drew moves the
/// ratio of the medians by up to 25 %). Prints, for each figure, the median of the pairs'
/// ratios, a distribution-free interval of at least 95 % for it ([`median_interval`]) and in
/// how many pairs `runs` read higher.
fn paired_ratios(runs: &[[f64; 3]], reference: &[[f64; 3]]) -> String {
    let n = runs.len().min(reference.len());
    let figure = |(i, name): (usize, &str)| {
        let mut ratios: Vec<f64> = (0..n).map(|k| runs[k][i] / reference[k][i]).collect();
        ratios.sort_by(f64::total_cmp);
        let higher = ratios.iter().filter(|r| **r > 1.0).count();
        let interval = match median_interval(&ratios) {
            Some((lo, hi, coverage)) => format!(" [{lo:.3}, {hi:.3}] at {:.0} %", coverage * 100.0),
            None => String::from(" (too few pairs for an interval)"),
        };
        format!("{name} {:.3}×{interval}, higher in {higher} of {n}", median(ratios))
    };
    [(0, "p50"), (1, "p99"), (2, "per s")].map(figure).join("; ")
}

/// The sign test's interval for the median of `sorted` (ascending): the `j`-th smallest and
/// the `j`-th largest, for the largest `j` at which the median lies outside them with chance at
/// most 2.5 % on each side (Binomial(n, ½)); with its coverage. `None` with fewer than 6 values.
fn median_interval(sorted: &[f64]) -> Option<(f64, f64, f64)> {
    let n = sorted.len();
    // P(X < j) for X ~ Binomial(n, 1/2), j = 0, 1, 2, …; each P(X = j) from its logarithm (0.5^n
    // underflows from n = 1075).
    let mut below = 0.0;
    let mut ln_term = n as f64 * 0.5f64.ln(); // ln P(X = 0)
    let mut j = 0;
    while j < n / 2 && below + ln_term.exp() <= 0.025 {
        below += ln_term.exp();
        ln_term += ((n - j) as f64 / (j + 1) as f64).ln();
        j += 1;
    }
    (j > 0).then(|| (sorted[j - 1], sorted[n - j], 1.0 - 2.0 * below))
}

/// The median of each of (p50, p99, per s) over `runs`.
fn medians(runs: &[[f64; 3]]) -> [f64; 3] {
    [0, 1, 2].map(|i| median(runs.iter().map(|r| r[i]).collect()))
}

/// The median of `v` (NaN if empty).
fn median(mut v: Vec<f64>) -> f64 {
    v.sort_by(f64::total_cmp);
    let n = v.len();
    if n == 0 {
        f64::NAN
    } else if n % 2 == 1 {
        v[n / 2]
    } else {
        (v[n / 2 - 1] + v[n / 2]) / 2.0
    }
}

/// The received samples and the sequence gaps over every stream of a dashboard's accounting
/// (its lines `<robot>/<stream>: N samples, G gaps, …`).
fn accounting_totals(accounting: &str) -> (u64, u64) {
    let field = |l: &str, i: usize, suffix: &str| {
        l.split(": ").nth(1)?.split(", ").nth(i)?.strip_suffix(suffix)?.parse::<u64>().ok()
    };
    let received = accounting.lines().filter_map(|l| field(l, 0, " samples")).sum();
    let gaps = accounting.lines().filter_map(|l| field(l, 1, " gaps")).sum();
    (received, gaps)
}

fn self_exe() -> std::path::PathBuf {
    std::env::current_exe().unwrap()
}

/// A raw ping/pong with both processes on the loop agents' zenoh runtime
/// (`slidewire_protocol::session::LOOP_RUNTIME`): the ping runs in a child of its own, since zenoh
/// reads its runtime configuration once per process.
fn zenoh_ping_on_loop_runtime(
    size: usize,
    spin: bool,
    pong_callback: bool,
    via: Option<&str>,
) -> RoundTrips {
    let mut child = Command::new(self_exe())
        .args(["__role", "zenoh-ping", &size.to_string()])
        .arg(if spin { "spin" } else { "block" })
        .arg(if pong_callback { "callback" } else { "block" })
        .args(via)
        .env(
            slidewire_protocol::session::ZENOH_RUNTIME_ENV,
            slidewire_protocol::session::LOOP_RUNTIME,
        )
        .stdout(Stdio::piped())
        .spawn()
        .unwrap();
    let line = first_line(&mut child);
    assert!(child.wait().unwrap().success(), "the ping child failed");
    let mut fields = line.split_whitespace();
    let wall = Duration::from_nanos(fields.next().unwrap().parse().unwrap());
    RoundTrips { rtt_us: fields.map(|v| v.parse().unwrap()).collect(), wall }
}

fn spawn_role(args: &[&str]) -> Child {
    Command::new(self_exe()).arg("__role").args(args).stdout(Stdio::piped()).spawn().unwrap()
}

fn first_line(child: &mut Child) -> String {
    let mut line = String::new();
    BufReader::new(child.stdout.as_mut().unwrap()).read_line(&mut line).unwrap();
    line.trim().to_owned()
}

// ---------------------------------------------------------------- raw TCP

fn tcp_pong(port: u16, size: usize) {
    let mut s = TcpStream::connect(("127.0.0.1", port)).unwrap();
    s.set_nodelay(true).unwrap();
    let mut buf = vec![0u8; size];
    while s.read_exact(&mut buf).is_ok() {
        if s.write_all(&buf).is_err() {
            break;
        }
    }
}

fn tcp_ping(size: usize) -> RoundTrips {
    let listener = TcpListener::bind("127.0.0.1:0").unwrap();
    let port = listener.local_addr().unwrap().port();
    let mut child = spawn_role(&["tcp-pong", &port.to_string(), &size.to_string()]);
    let (mut s, _) = listener.accept().unwrap();
    s.set_nodelay(true).unwrap();
    let mut buf = vec![7u8; size];
    let mut out = Vec::with_capacity(ROUND_TRIPS);
    let mut measured_from = Instant::now();
    for i in 0..WARM_UP + ROUND_TRIPS {
        if i == WARM_UP {
            measured_from = Instant::now();
        }
        let t = Instant::now();
        s.write_all(&buf).unwrap();
        s.read_exact(&mut buf).unwrap();
        if i >= WARM_UP {
            out.push(t.elapsed().as_secs_f64() * 1e6);
        }
    }
    let wall = measured_from.elapsed();
    drop(s);
    let _ = child.wait();
    RoundTrips { rtt_us: out, wall }
}

// ---------------------------------------------------------------- raw Zenoh

/// The raw ping/pongs use the same zenoh configuration as slidewire's agents (`LOW_LATENCY`
/// switches both to zenoh's experimental low-latency transport).
fn zenoh_session(opts: &SessionOptions) -> zenoh::Session {
    let opts = SessionOptions { low_latency: low_latency(), ..opts.clone() };
    zenoh::open(opts.to_config().unwrap()).wait().unwrap()
}

fn low_latency() -> bool {
    std::env::var("SLIDEWIRE_BENCH_LOW_LATENCY").is_ok_and(|v| v == "1")
}

/// The session of a raw ping or pong: `via` a router's endpoint, a client of it (as the agents
/// of a routed deployment are); else a peer that connects to `endpoint` (or listens, `None`).
fn raw_session(endpoint: Option<&str>, via: Option<&str>) -> zenoh::Session {
    let opts = match (via, endpoint) {
        (Some(router), _) => SessionOptions {
            mode: Some(slidewire_protocol::session::Mode::Client),
            ..SessionOptions::connecting([router.to_owned()])
        },
        (None, Some(endpoint)) => SessionOptions::connecting([endpoint.to_owned()]),
        (None, None) => SessionOptions::listening("tcp/127.0.0.1:0"),
    };
    zenoh_session(&opts)
}

/// Pong: answers every ping, in zenoh's callback (`callback`) or from a blocking receive, with
/// the ping's attachment if it has one; `via`: through that router.
fn zenoh_pong(endpoint: &str, id: &str, callback: bool, via: Option<&str>) {
    let session = raw_session(Some(endpoint), via);
    let publisher = session
        .declare_publisher(format!("bench/{id}/pong"))
        .express(true)
        .priority(Priority::RealTime)
        .congestion_control(CongestionControl::Drop)
        .wait()
        .unwrap();
    if callback {
        let _sub = session
            .declare_subscriber(format!("bench/{id}/ping"))
            .callback(move |s| answer(&publisher, &s))
            .wait()
            .unwrap();
        println!("ready");
        std::thread::park();
    } else {
        let sub = session.declare_subscriber(format!("bench/{id}/ping")).wait().unwrap();
        println!("ready");
        while let Ok(s) = sub.recv() {
            answer(&publisher, &s);
        }
    }
}

fn answer(publisher: &zenoh::pubsub::Publisher<'_>, s: &zenoh::sample::Sample) {
    let put = publisher.put(s.payload().to_bytes().into_owned());
    let _ = match s.attachment() {
        Some(a) => put.attachment(a.to_bytes().into_owned()).wait(),
        None => put.wait(),
    };
}

/// Ping: `spin` polls a channel fed by zenoh's callback; otherwise blocks on the subscriber.
/// With `attachment`, every ping carries a zenoh attachment of that many bytes (an
/// authentication tag's place), which the pong sends back.
/// `via`: ping and pong are clients of that router (four TCP hops a round trip).
fn zenoh_ping(
    size: usize,
    spin: bool,
    pong_callback: bool,
    attachment: usize,
    via: Option<&str>,
) -> RoundTrips {
    let session = raw_session(None, via);
    let endpoint = match via {
        Some(router) => router.to_owned(),
        None => session.info().locators().wait()[0].to_string(),
    };
    let id = format!("{}-{spin}-{pong_callback}-{attachment}", std::process::id());
    let publisher = session
        .declare_publisher(format!("bench/{id}/ping"))
        .express(true)
        .priority(Priority::RealTime)
        .congestion_control(CongestionControl::Drop)
        .wait()
        .unwrap();
    let (tx, rx) = channel::<()>();
    let fifo = if spin {
        let sub = session
            .declare_subscriber(format!("bench/{id}/pong"))
            .callback(move |_| {
                let _ = tx.send(());
            })
            .wait()
            .unwrap();
        std::mem::forget(sub);
        None
    } else {
        Some(session.declare_subscriber(format!("bench/{id}/pong")).wait().unwrap())
    };
    let mut args =
        vec!["zenoh-pong", &endpoint, &id, if pong_callback { "callback" } else { "block" }];
    args.extend(via);
    let mut child = spawn_role(&args);
    assert_eq!(first_line(&mut child), "ready");
    while !publisher.matching_status().wait().unwrap().matching() {
        std::thread::sleep(Duration::from_millis(5));
    }
    let payload = vec![3u8; size];
    let mut out = Vec::with_capacity(ROUND_TRIPS);
    let mut lost = 0;
    let mut measured_from = Instant::now();
    for i in 0..WARM_UP + ROUND_TRIPS {
        if i == WARM_UP {
            measured_from = Instant::now();
        }
        let t = Instant::now();
        let put = publisher.put(payload.clone());
        if attachment > 0 {
            put.attachment(vec![7u8; attachment]).wait().unwrap();
        } else {
            put.wait().unwrap();
        }
        let got = match &fifo {
            Some(sub) => sub.recv_timeout(Duration::from_secs(1)).ok().flatten().is_some(),
            None => loop {
                match rx.try_recv() {
                    Ok(()) => break true,
                    Err(_) if t.elapsed() > Duration::from_secs(1) => break false,
                    Err(_) => std::hint::spin_loop(),
                }
            },
        };
        if !got {
            lost += 1;
            continue;
        }
        if i >= WARM_UP {
            out.push(t.elapsed().as_secs_f64() * 1e6);
        }
    }
    let wall = measured_from.elapsed();
    assert!(lost < 10, "{lost} pings lost");
    let _ = child.kill();
    let _ = child.wait();
    RoundTrips { rtt_us: out, wall }
}

// ---------------------------------------------------------------- slidewire agents

struct Agent(Child);

impl Drop for Agent {
    fn drop(&mut self) {
        let _ = self.0.kill();
        let _ = self.0.wait();
    }
}

/// `ZENOH_RUNTIME` for zenoh's own default runtime (the agents otherwise run on
/// `slidewire_protocol::session::LOOP_RUNTIME`).
const ZENOH_DEFAULT_RUNTIME: &str = "()";

fn slidewire(
    args: &[&str],
    zenoh_runtime: Option<&str>,
) -> (Agent, std::sync::mpsc::Receiver<String>) {
    let mut command = Command::new(env!("CARGO_BIN_EXE_slidewire"));
    command.args(args).env("RUST_LOG", "error").stdout(Stdio::piped());
    if let Some(runtime) = zenoh_runtime {
        command.env(slidewire_protocol::session::ZENOH_RUNTIME_ENV, runtime);
    }
    let mut child = command.spawn().unwrap();
    let stdout = child.stdout.take().unwrap();
    let (tx, rx) = channel();
    std::thread::spawn(move || {
        for line in BufReader::new(stdout).lines().map_while(Result::ok) {
            let _ = tx.send(line);
        }
    });
    (Agent(child), rx)
}

fn endpoint(lines: &std::sync::mpsc::Receiver<String>) -> String {
    loop {
        let line = lines.recv_timeout(Duration::from_secs(30)).expect("no endpoint");
        if let Some((_, ep)) = line.split_once("listening on ") {
            return ep.trim().to_owned();
        }
    }
}

/// Runs a plant (with `plant_args`) and a controller (with `controller_args`); returns the
/// plant's JSON report.
fn run_loop(plant_args: &[&str], controller_args: &[&str]) -> serde_json::Value {
    run_loop_on(plant_args, controller_args, None)
}

/// A started loop: the plant and the controller, and where the plant writes its report.
struct StartedLoop {
    plant: Agent,
    controller: Agent,
    json: std::path::PathBuf,
}

impl StartedLoop {
    /// Starts a plant (with `plant_args`) and a controller (with `controller_args`), both with
    /// `ZENOH_RUNTIME` set to `zenoh_runtime` (`None`: theirs); `tag` names the run's files.
    fn start(
        plant_args: &[&str],
        controller_args: &[&str],
        zenoh_runtime: Option<&str>,
        tag: &str,
    ) -> Self {
        Self::start_via(plant_args, controller_args, zenoh_runtime, tag, None)
    }

    /// [`Self::start`]; `via` a router's endpoint: both agents are its clients (deployment (c)),
    /// else the controller connects to the plant.
    fn start_via(
        plant_args: &[&str],
        controller_args: &[&str],
        zenoh_runtime: Option<&str>,
        tag: &str,
        via: Option<&str>,
    ) -> Self {
        let json =
            std::env::temp_dir().join(format!("slidewire-bench-{tag}{}.json", std::process::id()));
        let json_s = json.to_string_lossy().into_owned();
        let robot = format!("bench{tag}{}", std::process::id());
        let session: Vec<&str> = match via {
            Some(router) => vec!["--mode", "client", "--connect", router],
            None => vec!["--listen", "tcp/127.0.0.1:0"],
        };
        let mut args = vec!["plant", "--robot", &robot, "--json", &json_s];
        args.extend_from_slice(&session);
        args.extend_from_slice(plant_args);
        let (plant, lines) = slidewire(&args, zenoh_runtime);
        let ep = match via {
            Some(router) => router.to_owned(),
            None => endpoint(&lines),
        };
        let mut args = vec!["controller", "--robot", &robot, "-c", "anfsmc-as", "--connect", &ep];
        if via.is_some() {
            args.extend_from_slice(&["--mode", "client"]);
        }
        args.extend_from_slice(controller_args);
        let (controller, _) = slidewire(&args, zenoh_runtime);
        Self { plant, controller, json }
    }

    /// The plant's report, once it has exited (successfully).
    fn report(mut self) -> serde_json::Value {
        let status = self.plant.0.wait().unwrap();
        assert!(status.success(), "plant failed");
        let v = serde_json::from_slice(&std::fs::read(&self.json).unwrap()).unwrap();
        let _ = std::fs::remove_file(&self.json);
        v
    }
}

/// [`run_loop`] with both agents' `ZENOH_RUNTIME` set to `zenoh_runtime` (`None`: theirs).
fn run_loop_on(
    plant_args: &[&str],
    controller_args: &[&str],
    zenoh_runtime: Option<&str>,
) -> serde_json::Value {
    StartedLoop::start(plant_args, controller_args, zenoh_runtime, "").report()
}

/// A loop run with the CPU its two agents burned: the plant's report, and each agent's share of
/// a core (CPU time over wall time, both from `/proc/<pid>/stat`, sampled every 10 ms from 1 s
/// after the start, when the sessions are open, to the plant's last sample before it exits).
fn run_loop_cpu(plant_args: &[&str], controller_args: &[&str]) -> (serde_json::Value, f64, f64) {
    let mut run = StartedLoop::start(plant_args, controller_args, None, "cpu");
    let (plant_pid, controller_pid) = (run.plant.0.id(), run.controller.0.id());
    let sample = || {
        let (p, c) = (proc_stat(plant_pid)?, proc_stat(controller_pid)?);
        Some((Instant::now(), p.0, c.0))
    };
    std::thread::sleep(Duration::from_secs(1));
    let first = sample();
    let mut last = first;
    while run.plant.0.try_wait().unwrap().is_none() {
        if let Some(s) = sample() {
            last = Some(s);
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let v = run.report();
    match (first, last) {
        (Some((t0, p0, c0)), Some((t1, p1, c1))) if t1 > t0 => {
            let wall = (t1 - t0).as_secs_f64();
            (v, 100.0 * (p1 - p0) / wall, 100.0 * (c1 - c0) / wall)
        }
        _ => (v, f64::NAN, f64::NAN),
    }
}

/// What each agent burns at the default settings and at the settings that save the core.
fn bench_cpu() {
    println!("\n## CPU per agent (percent of one core; lockstep also µs of CPU per step)");
    println!(
        "{:<52} {:>9} {:>9} {:>10} {:>12} {:>12}",
        "", "p50 µs", "p99 µs", "steps/s", "plant", "controller"
    );
    let lockstep: [(&str, &[&str]); 4] = [
        ("lockstep, default (plant callback-spin)", &[]),
        ("lockstep, plant --wait adaptive", &["--wait", "adaptive"]),
        ("lockstep, plant --wait callback (saves the core)", &["--wait", "callback"]),
        ("lockstep, plant --wait park (saves the core)", &["--wait", "park"]),
    ];
    for (name, plant_args) in lockstep {
        let mut args = vec!["--duration", "60"];
        args.extend_from_slice(plant_args);
        let (v, p, c) = run_loop_cpu(&args, &[]);
        let n = &v["network"];
        let steps = n["steps_per_s"].as_f64().unwrap();
        let per_step = |pct: f64| pct / 100.0 / steps * 1e6;
        println!(
            "{name:<52} {:>9.1} {:>9.1} {steps:>10.0} {:>5.0}% {:>4.1} µs {:>5.0}% {:>4.1} µs",
            n["rtt_us"]["p50_us"].as_f64().unwrap(),
            n["rtt_us"]["p99_us"].as_f64().unwrap(),
            p,
            per_step(p),
            c,
            per_step(c),
        );
    }
    for timing in ["spin", "hybrid", "sleep"] {
        let name = format!("real time 1 kHz, --timing {timing}");
        let (v, p, c) = run_loop_cpu(&["--realtime", "--timing", timing, "--duration", "10"], &[]);
        let n = &v["network"];
        println!(
            "{name:<52} {:>9.1} {:>9.1} {:>10} {:>11.0}% {:>11.0}%   late {} miss {}",
            n["rtt_us"]["p50_us"].as_f64().unwrap(),
            n["rtt_us"]["p99_us"].as_f64().unwrap(),
            "1000",
            p,
            c,
            n["late_commands"],
            n["deadline_misses"],
        );
    }
}

/// CPU time of the whole machine from `/proc/stat`: (steal, total) in ticks. Steal is time the
/// hypervisor gave our virtual CPUs to someone else: the noise these figures suffer from.
fn cpu_ticks() -> Option<(u64, u64)> {
    let stat = std::fs::read_to_string("/proc/stat").ok()?;
    let cpu = stat.lines().next()?.strip_prefix("cpu ")?;
    let v: Vec<u64> = cpu.split_whitespace().filter_map(|x| x.parse().ok()).collect();
    Some((*v.get(7)?, v.iter().take(8).sum()))
}

/// Runs `f` and returns its result with the share of CPU time stolen meanwhile, in percent.
fn with_steal<T>(f: impl FnOnce() -> T) -> (T, f64) {
    let before = cpu_ticks();
    let out = f();
    let steal = match (before, cpu_ticks()) {
        (Some((s0, t0)), Some((s1, t1))) if t1 > t0 => 100.0 * (s1 - s0) as f64 / (t1 - t0) as f64,
        _ => f64::NAN,
    };
    (out, steal)
}

fn summary(v: &serde_json::Value) -> (f64, f64, f64, f64) {
    let f = |k: &str| v[k].as_f64().unwrap_or(f64::NAN);
    (f("p50_us"), f("p90_us"), f("p99_us"), f("max_us"))
}

/// Runs `slidewire demo` (plant, controller and their sessions in one process, no dashboard,
/// the same ideal actuator as the two-process rows); returns its JSON report.
fn run_demo() -> serde_json::Value {
    let json =
        std::env::temp_dir().join(format!("slidewire-bench-demo-{}.json", std::process::id()));
    let robot = format!("benchdemo{}", std::process::id());
    let status = Command::new(env!("CARGO_BIN_EXE_slidewire"))
        .args(["demo", "-c", "anfsmc-as", "--no-saturation", "--no-dashboard", "--robot", &robot])
        .arg("--json")
        .arg(&json)
        .env("RUST_LOG", "error")
        .stdout(Stdio::null())
        .status()
        .unwrap();
    assert!(status.success(), "demo failed");
    let v = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let _ = std::fs::remove_file(json);
    v
}

// ---------------------------------------------------------------- dashboard

fn proc_stat(pid: u32) -> Option<(f64, u64)> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    let fields: Vec<&str> = stat.rsplit_once(')')?.1.split_whitespace().collect();
    let ticks: f64 = fields.get(11)?.parse::<f64>().ok()? + fields.get(12)?.parse::<f64>().ok()?;
    let status = std::fs::read_to_string(format!("/proc/{pid}/status")).ok()?;
    let rss_kb = status
        .lines()
        .find(|l| l.starts_with("VmRSS:"))?
        .split_whitespace()
        .nth(1)?
        .parse()
        .ok()?;
    Some((ticks / 100.0, rss_kb))
}

/// Role: the message streams of `robots` robot/controller pairs at 1 kHz for `seconds`,
/// published from one session: every tick, each robot's state, command, controller and plant
/// telemetry (taken from an offline ANFSMC run, with the robot's id and increasing `k`).
/// Prints its endpoint, waits for a dashboard, runs, prints `done`.
fn run_load(robots: usize, seconds: u64) {
    use slidewire::sim::scenario::Scenario;
    use slidewire::sim::studies::{RunSpec, run_offline};
    use slidewire_controller::{ControllerKind, ParamSet};
    use slidewire_dashboard::offline::sample_messages;
    use slidewire_protocol::{Command, Keys, encode};
    let session = zenoh_session(&SessionOptions::listening("tcp/127.0.0.1:0"));
    println!("listening on {}", session.info().locators().wait()[0]);
    let mut trace = Vec::new();
    run_offline(
        &RunSpec::new(ControllerKind::Anfsmc.law(), None),
        &Scenario::paper(),
        &ParamSet::defaults(),
        0,
        &mut |s| trace.push(*s),
    )
    .unwrap();
    let pubs: Vec<_> = (0..robots)
        .map(|i| {
            let keys = Keys::new("benchdash", &format!("r{i}")).unwrap();
            let p = |k: String| {
                session
                    .declare_publisher(k)
                    .congestion_control(CongestionControl::Drop)
                    .wait()
                    .unwrap()
            };
            (
                format!("r{i}"),
                [
                    p(keys.state()),
                    p(keys.command()),
                    p(keys.controller_telemetry()),
                    p(keys.plant_telemetry()),
                ],
            )
        })
        .collect();
    let dash = session
        .liveliness()
        .declare_subscriber("benchdash/_dashboard/*/alive")
        .history(true)
        .wait()
        .unwrap();
    let _ = dash.recv();
    std::thread::sleep(Duration::from_millis(200));
    let start = Instant::now();
    let n = seconds * 1000;
    let mut late = 0u64;
    for k in 0..n {
        let deadline = start + Duration::from_millis(k);
        while Instant::now() < deadline {
            std::thread::sleep(Duration::from_micros(100));
        }
        if Instant::now() > deadline + Duration::from_millis(1) {
            late += 1;
        }
        let s = &trace[(k % trace.len() as u64) as usize];
        let mut s = *s;
        s.k = k;
        s.t_s = k as f64 * 1e-3;
        for (robot, p) in &pubs {
            let (state, ctrl, plant) = sample_messages(robot, &s, [0.0; 2], &[]);
            let cmd = Command {
                robot: robot.clone(),
                run_id: state.run_id,
                controller_id: ctrl.controller_id,
                k,
                computed_from_k: k,
                torque_nm: Some(s.control.tau_nm.into()),
                state_send_time_ns: 1,
                recv_time_ns: 2,
                send_time_ns: 3,
            };
            p[0].put(encode(&state).unwrap()).wait().unwrap();
            p[1].put(encode(&cmd).unwrap()).wait().unwrap();
            p[2].put(encode(&ctrl).unwrap()).wait().unwrap();
            p[3].put(encode(&plant).unwrap()).wait().unwrap();
        }
    }
    println!("done {late}");
}

fn bench_dashboard(robots: usize, seconds: u64) {
    println!(
        "\n## dashboard: the streams of {robots} robot/controller pairs at 1 kHz for {seconds} s (one load process; dashboard in its own)"
    );
    let dir = std::env::temp_dir().join(format!("slidewire-bench-dash-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let rrd = dir.join("bench.rrd");
    let mut load = spawn_role(&["load", &robots.to_string(), &seconds.to_string()]);
    let mut out = BufReader::new(load.stdout.take().unwrap());
    let mut line = String::new();
    out.read_line(&mut line).unwrap();
    let ep = line.trim().split_once("listening on ").unwrap().1.to_owned();
    let (dash, lines) = slidewire(
        &["dashboard", "--rrd", rrd.to_str().unwrap(), "--prefix", "benchdash", "--connect", &ep],
        None,
    );
    let dash_pid = dash.0.id();
    let start = proc_stat(dash_pid).unwrap_or((0.0, 0));
    let t0 = Instant::now();
    let mut rss = Vec::new();
    let (tx, rx) = channel();
    std::thread::spawn(move || {
        let mut line = String::new();
        let _ = out.read_line(&mut line);
        let _ = tx.send(line);
    });
    let done = loop {
        match rx.recv_timeout(Duration::from_secs(5)) {
            Ok(l) => break l,
            Err(_) => {
                if let Some((_, r)) = proc_stat(dash_pid) {
                    rss.push((t0.elapsed().as_secs(), r));
                }
            }
        }
    };
    let end = proc_stat(dash_pid).unwrap_or((0.0, 0));
    let wall = t0.elapsed().as_secs_f64();
    let _ = load.wait();
    // Let the last samples arrive, then close the recording.
    std::thread::sleep(Duration::from_millis(500));
    let _ = Command::new("kill").args(["-INT", &dash_pid.to_string()]).status();
    let mut dash = dash;
    let _ = dash.0.wait();
    let mut accounting = String::new();
    while let Ok(l) = lines.try_recv() {
        accounting.push_str(&l);
        accounting.push('\n');
    }
    let (received, gaps) = accounting_totals(&accounting);
    let bytes = std::fs::metadata(&rrd).map_or(0, |m| m.len());
    println!("load generator: {}", done.trim());
    println!("messages recorded: {received} of {}", robots as u64 * 4 * seconds * 1000);
    println!("sequence gaps over all robots and streams: {gaps}");
    println!("dashboard CPU: {:.1} % of one core", 100.0 * (end.0 - start.0) / wall);
    println!(
        "recording: {bytes} bytes, {:.0} bytes per robot-second",
        bytes as f64 / (robots as f64 * seconds as f64)
    );
    println!(
        "dashboard RSS over time (s: MiB): {}",
        rss.iter()
            .map(|(t, r)| format!("{t}: {:.0}", *r as f64 / 1024.0))
            .collect::<Vec<_>>()
            .join(", ")
    );
    if let Some(l) = accounting.lines().find(|l| l.contains("dropped")) {
        println!("{l}");
    }
    let _ = std::fs::remove_dir_all(dir);
}

// ---------------------------------------------------------------- a lab on one host

/// The CPU time of `pid` in seconds (user + system, `/proc/<pid>/stat`), if it still runs.
fn cpu_s(pid: u32) -> Option<f64> {
    let stat = std::fs::read_to_string(format!("/proc/{pid}/stat")).ok()?;
    let fields: Vec<&str> = stat.rsplit_once(')')?.1.split_whitespace().collect();
    let ticks: f64 = fields.get(11)?.parse::<f64>().ok()? + fields.get(12)?.parse::<f64>().ok()?;
    Some(ticks / 100.0)
}

/// One lab run: `robots` simulated robots at 1 kHz for `seconds`, the plant side `plant_args`
/// (one process serving all with `--robots`, or one process each), the controllers in one
/// process (`--robots`) or one each, and a dashboard recording them all. Prints each robot's
/// deadline misses, late commands and round trip, each kind of agent's CPU (percent of one
/// core, from 1 s after the start to the end), and the recording's gaps.
fn bench_lab_run(
    name: &str,
    robots: usize,
    seconds: u64,
    plant_args: &[&str],
    one_process: bool,
    dash_args: &[&str],
) {
    let tag = format!("lab{}", std::process::id());
    let dir = std::env::temp_dir().join(format!("slidewire-bench-{tag}"));
    std::fs::create_dir_all(&dir).unwrap();
    let ids: Vec<String> = (1..=robots).map(|i| format!("r{i}")).collect();
    let list = ids.join(",");
    let rrd = dir.join("lab.rrd");
    let mut args = vec!["dashboard", "--prefix", &tag, "--rrd", rrd.to_str().unwrap(), "--listen"];
    args.extend_from_slice(&["tcp/127.0.0.1:0"]);
    args.extend_from_slice(dash_args);
    let (dash, dash_lines) = slidewire(&args, None);
    let dash_ep = endpoint(&dash_lines);
    let duration = seconds.to_string();
    let common = ["--prefix", &tag, "--realtime", "--duration", &duration, "--wait-for-dashboard"];
    let mut plants = Vec::new();
    let mut jsons = Vec::new();
    let mut plant_eps = Vec::new();
    let groups: Vec<(String, String)> = if one_process {
        vec![("robots".into(), list.clone())]
    } else {
        ids.iter().map(|r| ("robot".into(), r.clone())).collect()
    };
    for (i, (flag, who)) in groups.iter().enumerate() {
        let json = dir.join(format!("plant{i}.json"));
        let json_s = json.to_string_lossy().into_owned();
        let flag = format!("--{flag}");
        let mut args = vec!["plant", &flag, who, "--listen", "tcp/127.0.0.1:0"];
        args.extend_from_slice(&["--connect", &dash_ep, "--json", &json_s]);
        args.extend_from_slice(&common);
        args.extend_from_slice(plant_args);
        let (plant, lines) = slidewire(&args, None);
        plant_eps.push(endpoint(&lines));
        plants.push(plant);
        jsons.push(json);
    }
    let mut controllers = Vec::new();
    for (i, (flag, who)) in groups.iter().enumerate() {
        let flag = format!("--{flag}");
        let mut args = vec![
            "controller",
            &flag,
            who,
            "--prefix",
            &tag,
            "-c",
            "anfsmc-as",
            "--connect",
            &plant_eps[i],
            "--connect",
            &dash_ep,
        ];
        // Batched plants, batched controllers; a plant in SCHED_FIFO, its controller one below.
        if plant_args.contains(&"--batched") {
            args.push("--batched");
        }
        if plant_args.contains(&"--rt-priority") {
            args.extend_from_slice(&["--rt-priority", "49"]);
        }
        controllers.push(slidewire(&args, None).0);
    }
    let pids = |agents: &[Agent]| agents.iter().map(|a| a.0.id()).collect::<Vec<_>>();
    let (plant_pids, controller_pids, dash_pid) = (pids(&plants), pids(&controllers), dash.0.id());
    let cpu = |pids: &[u32]| pids.iter().filter_map(|p| cpu_s(*p)).sum::<f64>();
    std::thread::sleep(Duration::from_secs(1));
    let t0 = Instant::now();
    let first = (cpu(&plant_pids), cpu(&controller_pids), cpu(&[dash_pid]));
    let mut last = (first, t0);
    while plants.iter_mut().any(|p| p.0.try_wait().unwrap().is_none()) {
        let now = (cpu(&plant_pids), cpu(&controller_pids), cpu(&[dash_pid]));
        // Only while every plant still runs: the sum must cover the same processes.
        if plants.iter_mut().all(|p| p.0.try_wait().unwrap().is_none()) {
            last = (now, Instant::now());
        }
        std::thread::sleep(Duration::from_millis(10));
    }
    let wall = (last.1 - t0).as_secs_f64();
    let pct = |a: f64, b: f64| 100.0 * (b - a) / wall;
    let (plant_cpu, controller_cpu) = (pct(first.0, last.0.0), pct(first.1, last.0.1));
    for c in &mut controllers {
        let _ = c.0.wait();
    }
    let _ = Command::new("kill").args(["-INT", &dash_pid.to_string()]).status();
    let mut dash = dash;
    let _ = dash.0.wait();
    let dash_cpu = pct(first.2, last.0.2);
    let accounting: Vec<String> = dash_lines.try_iter().collect();
    let (recorded, gaps) = accounting_totals(&accounting.join("\n"));
    // Each robot's network figures, from its plant's report.
    let mut rows = Vec::new();
    for json in &jsons {
        let v: serde_json::Value = serde_json::from_slice(&std::fs::read(json).unwrap()).unwrap();
        match v["robots"].as_array() {
            Some(robots) => {
                rows.extend(robots.iter().map(|r| (r["robot"].clone(), r["network"].clone())))
            }
            None => rows.push((serde_json::Value::Null, v["network"].clone())),
        }
    }
    println!("\n### {name}");
    println!(
        "{:<8} {:>8} {:>9} {:>9} {:>10} {:>10} {:>13}",
        "robot", "periods", "misses", "late", "rtt p50", "rtt p99", "lateness p99"
    );
    let (mut worst_miss, mut worst_late) = (0.0f64, 0.0f64);
    for (i, (robot, n)) in rows.iter().enumerate() {
        let periods = n["samples_run"].as_f64().unwrap_or(0.0).max(1.0);
        let miss = 100.0 * n["deadline_misses"].as_f64().unwrap_or(f64::NAN) / periods;
        let late = 100.0 * n["late_commands"].as_f64().unwrap_or(f64::NAN) / periods;
        worst_miss = worst_miss.max(miss);
        worst_late = worst_late.max(late);
        println!(
            "{:<8} {:>8} {:>8.2}% {:>8.2}% {:>8.0}µs {:>8.0}µs {:>11.0}µs",
            robot.as_str().map_or_else(|| ids[i].clone(), str::to_owned),
            periods,
            miss,
            late,
            n["rtt_us"]["p50_us"].as_f64().unwrap_or(f64::NAN),
            n["rtt_us"]["p99_us"].as_f64().unwrap_or(f64::NAN),
            n["period_lateness_us"]["p99_us"].as_f64().unwrap_or(f64::NAN)
        );
    }
    let target = |ok: bool| if ok { "met" } else { "NOT met" };
    println!(
        "worst robot: {worst_miss:.2} % deadline misses (target ≤ 0.1 %: {}), {worst_late:.2} % late commands (target ≤ 0.5 %: {})",
        target(worst_miss <= 0.1),
        target(worst_late <= 0.5)
    );
    println!(
        "CPU (percent of one core): plants {plant_cpu:.0} %, controllers {controller_cpu:.0} %, dashboard {dash_cpu:.0} % ({} plant and {} controller process(es))",
        plant_pids.len(),
        controller_pids.len()
    );
    println!(
        "dashboard: {recorded} messages recorded of {} sent, {gaps} sequence gaps",
        robots as u64 * 4 * seconds * 1000
    );
    let _ = std::fs::remove_dir_all(dir);
}

/// `robots` robots at 1 kHz on this host: one plant process serving all (spinning to its
/// deadlines, the default; and sleeping in `SCHED_FIFO`, which saves the core), one controller
/// process for all, beside one plant and one controller process per robot.
fn bench_lab(robots: usize, seconds: u64) {
    println!(
        "\n## a lab on one host: {robots} robots at 1 kHz for {seconds} s with their controllers (ANFSMC-AS) and a dashboard recording them all"
    );
    let hybrid_fifo: &[&str] = &["--timing", "hybrid", "--rt-priority", "50"];
    let hybrid_fifo_batched: &[&str] = &["--timing", "hybrid", "--rt-priority", "50", "--batched"];
    let hybrid_fifo_margin: &[&str] =
        &["--timing", "hybrid", "--rt-priority", "50", "--spin-margin", "400us"];
    let runs: [(&str, &[&str], bool, &[&str]); 6] = [
        ("one plant process (--timing spin), one controller process", &[], true, &[]),
        (
            "one plant process (--timing hybrid --rt-priority 50), one controller process (--rt-priority 49)",
            hybrid_fifo,
            true,
            &[],
        ),
        ("the same, the dashboard at --nice 19", hybrid_fifo, true, &["--nice", "19"]),
        (
            "the same, batched (plant and controller --batched)",
            hybrid_fifo_batched,
            true,
            &["--nice", "19"],
        ),
        (
            "the dashboard at --nice 19, the plant spinning the last 400 µs (--spin-margin 400us)",
            hybrid_fifo_margin,
            true,
            &["--nice", "19"],
        ),
        (
            "a plant and a controller process per robot (--timing hybrid)",
            &["--timing", "hybrid"],
            false,
            &[],
        ),
    ];
    // `SLIDEWIRE_BENCH_LAB_ROWS=3,4`: only those rows (numbered from 1, in the order above).
    let rows: Option<Vec<usize>> = std::env::var("SLIDEWIRE_BENCH_LAB_ROWS")
        .ok()
        .map(|v| v.split(',').filter_map(|r| r.trim().parse().ok()).collect());
    for (i, (name, plant_args, one_process, dash_args)) in runs.into_iter().enumerate() {
        if rows.as_ref().is_some_and(|r| !r.contains(&(i + 1))) {
            continue;
        }
        let ((), steal) =
            with_steal(|| bench_lab_run(name, robots, seconds, plant_args, one_process, dash_args));
        println!("host steal during the run: {steal:.1} %");
    }
}

// ---------------------------------------------------------------- through a router

/// Deployment (c): the default lockstep loop with both agents clients of `slidewire router`
/// (four TCP hops a round trip), beside raw zenoh ping/pongs whose two sides are clients of the
/// same router, in the same run; the ratios to the best raw row (targets as on loopback).
/// Then `pairs` ABBA pairs of the fastest raw row's kind and the loop, through the same
/// router, and the ratios of their medians: through a third process on two cores one run
/// moves by tens of µs, and the best of four raw rows against one run of the loop compares a
/// lucky draw with an ordinary one.
fn bench_router(size: usize, pairs: usize) {
    for runtime in ["zenoh", "one-worker"] {
        bench_router_on(size, pairs, runtime);
    }
}

/// [`bench_router`] through a router with `--runtime runtime`.
fn bench_router_on(size: usize, pairs: usize, runtime: &str) {
    println!(
        "\n## through `slidewire router --runtime {runtime}` on loopback: both sides its clients, {ROUND_TRIPS} round trips after {WARM_UP} (µs)"
    );
    let (router, lines) =
        slidewire(&["router", "--listen", "tcp/127.0.0.1:0", "--runtime", runtime], None);
    let via = endpoint(&lines);
    header();
    let rows: [RawRow<'_>; 4] = [
        ("raw zenoh via router, both sides blocking", false, false, false),
        ("raw zenoh via router, ping spins, pong blocking", true, false, false),
        ("raw zenoh via router, ping spins, pong in callback, one-worker", true, true, true),
        ("raw zenoh via router, ping spins, pong blocking, one-worker", true, false, true),
    ];
    let best = raw_zenoh_rows(size, &rows, Some(&via));
    let name = "slidewire lockstep via router, default";
    let the_loop = || {
        let (v, st) =
            with_steal(|| StartedLoop::start_via(&[], &[], None, "router", Some(&via)).report());
        let rtt = summary(&v["network"]["rtt_us"]);
        let steps = v["network"]["steps_per_s"].as_f64().unwrap();
        row(name, rtt, steps, st);
        [rtt.0, rtt.2, steps]
    };
    let [p50, p99, steps] = the_loop();
    println!(
        "best raw zenoh via router: p50 {:.1} µs, p99 {:.1} µs, {:.0} round trips/s",
        best.p50, best.p99, best.rate
    );
    println!(
        "{name}: vs best raw p50 {:.2}×, p99 {:.2}× (targets ≤ 1.2×, ≤ 1.5×); steps/s {:.2}× its round trips/s (target ≥ 0.8)",
        p50 / best.p50,
        p99 / best.p99,
        steps / best.rate
    );
    if pairs == 0 {
        return;
    }
    let fastest = &rows[best.fastest];
    println!("\n{pairs} ABBA pairs: `{}` (the fastest raw row above) and the loop", fastest.0);
    header();
    let (mut raw_runs, mut loop_runs) = (Vec::new(), Vec::new());
    for i in 0..pairs * 2 {
        // A B B A A B B A …: a drift of the machine weighs on both alike.
        if matches!(i % 4, 1 | 2) {
            loop_runs.push(the_loop());
        } else {
            let (r, st) = with_steal(|| raw_zenoh(size, fastest, Some(&via)));
            let p = percentiles(&r);
            row(fastest.0, p, r.per_s(), st);
            raw_runs.push([p.0, p.2, r.per_s()]);
        }
    }
    println!(
        "{name} / raw, medians of {pairs} pairs: {} (targets ≤ 1.2×, ≤ 1.5×, ≥ 0.8×)",
        median_ratios(&loop_runs, &raw_runs)
    );
    println!("{name} / raw, pair by pair: {}", paired_ratios(&loop_runs, &raw_runs));
    drop(router);
}

/// The default lockstep loop without and with the robot's key, `pairs` times in ABBA order
/// (so a drift of the machine over the run weighs on both alike), each beside a raw zenoh
/// ping/pong (ping spinning, pong blocking) without and with an attachment of a tag's size;
/// prints every run and the ratios of the medians.
fn bench_auth(pairs: usize, size: usize) {
    let key = std::env::temp_dir().join(format!("slidewire-bench-{}.key", std::process::id()));
    let _ = std::fs::remove_file(&key);
    slidewire_protocol::AuthKey::generate().unwrap().save(&key, "bench").unwrap();
    let key_s = key.to_string_lossy().into_owned();
    let keyed: [&str; 2] = ["--auth-key", &key_s];
    println!(
        "\n## end-to-end authentication: without / with --auth-key, {pairs} ABBA pairs (µs; payload {size} B)"
    );
    header();
    // (p50, p99, per s) of: raw without, raw with, loop without, loop with.
    let mut runs: [Vec<[f64; 3]>; 4] = Default::default();
    for i in 0..pairs * 2 {
        // A B B A A B B A …
        let authenticated = matches!(i % 4, 1 | 2);
        let tag = if authenticated { slidewire_protocol::auth::TAG_LEN } else { 0 };
        let (raw, st) = with_steal(|| zenoh_ping(size, true, false, tag, None));
        let p = percentiles(&raw);
        let name = format!("raw zenoh, ping spins, pong blocking, {tag} B attachment");
        row(&name, p, raw.per_s(), st);
        runs[usize::from(authenticated)].push([p.0, p.2, raw.per_s()]);
        let args: &[&str] = if authenticated { &keyed } else { &[] };
        let (v, st) = with_steal(|| run_loop(args, args));
        let rtt = summary(&v["network"]["rtt_us"]);
        let steps = v["network"]["steps_per_s"].as_f64().unwrap();
        let name =
            if authenticated { "default loop, with the key" } else { "default loop, no key" };
        row(name, rtt, steps, st);
        runs[2 + usize::from(authenticated)].push([rtt.0, rtt.2, steps]);
    }
    let _ = std::fs::remove_file(&key);
    let ratios = |what: &str, without: &[[f64; 3]], with: &[[f64; 3]], target: &str| {
        let r = median_ratios(with, without);
        println!("{what}, with vs without (medians of {pairs} each): {r}{target}");
        let r = paired_ratios(with, without);
        println!("{what}, with vs without, pair by pair: {r}{target}");
    };
    ratios("raw zenoh, a tag-sized attachment", &runs[0], &runs[1], "");
    ratios(
        "the loop, the robot's key",
        &runs[2],
        &runs[3],
        " (target: round trip within 5 %, ≤ 1.05×)",
    );
}

fn env_secs(name: &str, default: u64) -> u64 {
    std::env::var(name).ok().and_then(|v| v.parse().ok()).unwrap_or(default)
}

fn main() {
    let args: Vec<String> = std::env::args().skip(1).collect();
    if args.first().map(String::as_str) == Some("__role") {
        match args[1].as_str() {
            "tcp-pong" => tcp_pong(args[2].parse().unwrap(), args[3].parse().unwrap()),
            "zenoh-pong" => zenoh_pong(
                &args[2],
                &args[3],
                args[4] == "callback",
                args.get(5).map(String::as_str),
            ),
            "zenoh-ping" => {
                let r = zenoh_ping(
                    args[2].parse().unwrap(),
                    args[3] == "spin",
                    args[4] == "callback",
                    0,
                    args.get(5).map(String::as_str),
                );
                let rtts: Vec<String> = r.rtt_us.iter().map(|v| format!("{v:.3}")).collect();
                println!("{} {}", r.wall.as_nanos(), rtts.join(" "));
            }
            "load" => run_load(args[2].parse().unwrap(), args[3].parse().unwrap()),
            _ => unreachable!(),
        }
        return;
    }
    let filters: Vec<&str> =
        args.iter().map(String::as_str).filter(|a| !a.starts_with('-')).collect();
    let wanted = |name: &str| filters.is_empty() || filters.contains(&name);
    // Message sizes of the closed loop (envelope included).
    let state_size = 4 + 1 + 5 + 8 + 32 + 16 + 9; // robot "benchNNNNN" ≈ 10 B; k, t, q, q̇, τ, time
    let size = state_size.max(64);

    if wanted("raw") || wanted("loop") {
        println!(
            "## round trips on loopback, {ROUND_TRIPS} each after {WARM_UP} warm-up, payload {size} B (µs, one HDR estimator for every row)"
        );
        header();
        let (tcp, st) = with_steal(|| tcp_ping(size));
        row("raw TCP ping/pong (the machine's wake-up floor)", percentiles(&tcp), tcp.per_s(), st);
        let best = raw_zenoh_rows(
            size,
            &[
                ("raw zenoh, both sides blocking", false, false, false),
                ("raw zenoh, ping spins, pong in callback", true, true, false),
                ("raw zenoh, ping spins, pong blocking", true, false, false),
                ("raw zenoh, both blocking, one-worker runtime", false, false, true),
                ("raw zenoh, ping spins, pong in callback, one-worker runtime", true, true, true),
                ("raw zenoh, ping spins, pong blocking, one-worker runtime", true, false, true),
            ],
            None,
        );
        let (best_p50, best_p99, best_rate) = (best.p50, best.p99, best.rate);
        println!(
            "best raw zenoh: p50 {best_p50:.1} µs, p99 {best_p99:.1} µs, {best_rate:.0} round trips/s (each the best of the raw zenoh rows)"
        );
        if wanted("loop") {
            let variants: [(&str, &[&str], &[&str]); 7] = [
                (
                    "slidewire lockstep, default (plant callback-spin / controller callback)",
                    &[],
                    &[],
                ),
                (
                    "slidewire lockstep, plant adaptive / controller callback",
                    &["--wait", "adaptive"],
                    &[],
                ),
                (
                    "slidewire lockstep, plant adaptive / controller adaptive",
                    &["--wait", "adaptive"],
                    &["--wait", "adaptive"],
                ),
                (
                    "slidewire lockstep, plant spin / controller callback",
                    &["--wait", "spin"],
                    &["--wait", "callback"],
                ),
                (
                    "slidewire lockstep, plant callback / controller callback",
                    &["--wait", "callback"],
                    &["--wait", "callback"],
                ),
                (
                    "slidewire lockstep, plant park / controller park",
                    &["--wait", "park"],
                    &["--wait", "park"],
                ),
                (
                    "slidewire lockstep, plant spin / controller spin",
                    &["--wait", "spin"],
                    &["--wait", "spin"],
                ),
            ];
            let mut loops = Vec::new();
            for (name, plant_args, controller_args) in variants {
                let (v, st) = with_steal(|| run_loop(plant_args, controller_args));
                let rtt = summary(&v["network"]["rtt_us"]);
                let steps = v["network"]["steps_per_s"].as_f64().unwrap();
                row(name, rtt, steps, st);
                loops.push((name, rtt, steps));
            }
            // The default, on zenoh's own runtime (what the agents ran on before).
            let name = "slidewire lockstep, default, zenoh's default runtime";
            let (v, st) = with_steal(|| run_loop_on(&[], &[], Some(ZENOH_DEFAULT_RUNTIME)));
            let rtt = summary(&v["network"]["rtt_us"]);
            let steps = v["network"]["steps_per_s"].as_f64().unwrap();
            row(name, rtt, steps, st);
            loops.push((name, rtt, steps));
            let (demo, st) = with_steal(run_demo);
            let demo_steps = demo["network"]["steps_per_s"].as_f64().unwrap();
            row(
                "slidewire demo (three agents in one process)",
                summary(&demo["network"]["rtt_us"]),
                demo_steps,
                st,
            );
            println!();
            for (name, rtt, steps) in &loops {
                println!(
                    "{name}: vs best raw zenoh p50 {:.2}×, p99 {:.2}× (targets ≤ 1.2×, ≤ 1.5×); steps/s {:.2}× its round trips/s (target ≥ 0.8); p50 {:.2}× raw TCP",
                    rtt.0 / best_p50,
                    rtt.2 / best_p99,
                    steps / best_rate,
                    rtt.0 / percentiles(&tcp).0,
                );
            }
            println!(
                "demo: {demo_steps:.0} steps/s; the two-process default {:.0} steps/s is {:.2}× it (target ≤ 1.5×)",
                loops[0].2,
                loops[0].2 / demo_steps
            );
        }
    }
    if wanted("realtime") {
        let secs = env_secs("SLIDEWIRE_BENCH_RT_S", 60);
        println!("\n## real time 1 kHz, {secs} s, two processes (deadline tolerance 100 µs)");
        println!(
            "{:<10} {:>12} {:>14} {:>15} {:>10} {:>10} {:>10} {:>8}",
            "timing",
            "late cmds",
            "deadline miss",
            "lateness p50",
            "p99",
            "max",
            "rtt p99",
            "steal %"
        );
        for timing in ["sleep", "hybrid", "spin"] {
            let d = secs.to_string();
            let (v, steal) =
                with_steal(|| run_loop(&["--realtime", "--timing", timing, "--duration", &d], &[]));
            let n = &v["network"];
            let samples = (secs * 1000) as f64;
            let l = summary(&n["period_lateness_us"]);
            println!(
                "{timing:<10} {:>6} ({:.2}%) {:>7} ({:.2}%) {:>12.1} µs {:>7.1} µs {:>7.1} µs {:>7.1} µs {steal:>8.1}",
                n["late_commands"],
                100.0 * n["late_commands"].as_f64().unwrap() / samples,
                n["deadline_misses"],
                100.0 * n["deadline_misses"].as_f64().unwrap() / samples,
                l.0,
                l.2,
                l.3,
                n["rtt_us"]["p99_us"].as_f64().unwrap()
            );
        }
    }
    if filters.contains(&"cpu") {
        bench_cpu();
    }
    if filters.contains(&"auth") {
        bench_auth(env_secs("SLIDEWIRE_BENCH_AUTH_PAIRS", 12) as usize, size);
    }
    if wanted("router") {
        bench_router(size, env_secs("SLIDEWIRE_BENCH_ROUTER_PAIRS", 4) as usize);
    }
    if wanted("lab") {
        bench_lab(
            env_secs("SLIDEWIRE_BENCH_LAB_ROBOTS", 8) as usize,
            env_secs("SLIDEWIRE_BENCH_LAB_S", 10),
        );
    }
    if wanted("dashboard") {
        let ((), steal) =
            with_steal(|| bench_dashboard(10, env_secs("SLIDEWIRE_BENCH_DASH_S", 60)));
        println!("host steal during the dashboard run: {steal:.1} %");
    }
}
