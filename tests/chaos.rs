//! Chaos, and the books balance. A real-time plant, a primary and a standby controller, a
//! dashboard and a router, all real processes; the controllers, the dashboard and the router are
//! killed (SIGKILL) and restarted at random (seeded) times, and the plant's link to the router
//! stalls now and then (`slidewire link --stall`). At the end the books of the three agents
//! reconcile exactly:
//!
//! - the plant: every sample is a command applied (whose controller, from which state) or a
//!   counted safe-torque period; nothing was applied from two controllers at once (every change
//!   of the controller applied is a counted binding, and a killed controller is never applied
//!   once a controller started after its death has been); bindings and unbindings balance;
//! - the dashboard: every sample missing from its recording is a counted loss, and the file
//!   (read back with Rerun's own reader) holds exactly the samples it counts;
//! - the controllers: no controller is applied for more states than it sent commands;
//! - no counter of any telemetry stream ever went backwards.
//!
//! Bounded: a 40 s run by default (about two minutes in all); `SLIDEWIRE_CHAOS_SECONDS` runs
//! longer and `SLIDEWIRE_CHAOS_SEED` draws another schedule (the run prints its seed and every
//! fault). Time between faults is the plant's own (its telemetry's `k`); an outage's length is
//! the fault itself, not a synchronisation.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may unwrap

mod common;

use std::collections::{BTreeMap, BTreeSet};
use std::path::PathBuf;
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::{Arc, Mutex};
use std::time::{Duration, Instant};

use common::{Agent, controller_id, free_port, inspect, read_trace, temp_dir};
use slidewire_protocol::inject::SplitMix64;
use slidewire_protocol::session::{Mode, SessionOptions};
use slidewire_protocol::{ControllerTelemetry, Keys, PlantTelemetry, RejectCounts, decode};

/// The plant's run, s, unless `SLIDEWIRE_CHAOS_SECONDS` says otherwise.
const DEFAULT_SECONDS: u64 = 60;
/// The schedule's seed, unless `SLIDEWIRE_CHAOS_SEED` says otherwise.
const DEFAULT_SEED: u64 = 19;
/// No fault in the run's first and last seconds: the books are read from agents that saw the
/// end of the run.
const QUIET_START_S: f64 = 2.0;
const QUIET_END_S: f64 = 8.0;

fn env_u64(name: &str, default: u64) -> u64 {
    std::env::var(name).ok().and_then(|v| v.parse().ok()).unwrap_or(default)
}

/// One fault of the schedule.
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord)]
enum Fault {
    /// SIGKILL one controller (either), restart it after a pause.
    OneController,
    /// SIGKILL both, restart both: the arm is on the safe torque meanwhile.
    BothControllers,
    /// SIGKILL the dashboard, start a new one (a new file).
    Dashboard,
    /// SIGKILL the router, restart it on the same port after an outage.
    Router,
}

impl Fault {
    const ALL: [Self; 4] =
        [Self::OneController, Self::BothControllers, Self::Dashboard, Self::Router];

    /// The `n`-th fault: the first four are every kind once, in a random order; then each is
    /// drawn (a controller most often, both of them least).
    fn nth(n: usize, first: &[Self; 4], r: &mut SplitMix64) -> Self {
        first.get(n).copied().unwrap_or_else(|| Self::draw(r))
    }

    fn draw(r: &mut SplitMix64) -> Self {
        match r.up_to(19) {
            0..=7 => Self::OneController,
            8..=9 => Self::BothControllers,
            10..=14 => Self::Dashboard,
            _ => Self::Router,
        }
    }
}

/// A controller process and what the books need of it.
struct Controller {
    agent: Agent,
    log: PathBuf,
    id: u64,
    /// Faults before it started, and (once killed) before it died.
    born: usize,
    died: Option<usize>,
}

impl Controller {
    /// Its id, from its log's line once it found the plant (bounded wait).
    fn learn_id(&mut self) {
        self.id = u64::from_str_radix(&controller_id(&self.log), 16).unwrap();
    }
}

/// Every telemetry message the test's own session heard.
#[derive(Default)]
struct Heard {
    plant: Vec<PlantTelemetry>,
    controllers: Vec<ControllerTelemetry>,
}

struct Run {
    dir: PathBuf,
    robot: String,
    router_ep: String,
    spawned: usize,
}

impl Run {
    fn client<'a>(&'a self, args: &mut Vec<&'a str>) {
        args.extend(["--mode", "client", "--connect", self.router_ep.as_str()]);
    }

    fn router(&self) -> Agent {
        let router = Agent::spawn(&["router", "--listen", &self.router_ep]);
        router.endpoint();
        router
    }

    fn controller(&mut self, standby: bool, faults: usize) -> Controller {
        let log = self.dir.join(format!("controller-{}.log", self.spawned));
        self.spawned += 1;
        let mut args =
            vec!["controller", "--robot", &self.robot, "-c", "anfsmc-as", "--plant-grace", "20s"];
        if standby {
            args.push("--standby");
        }
        self.client(&mut args);
        let agent = Agent::spawn_logging(&args, "warn,slidewire_controller=info", Some(&log));
        Controller { agent, log, id: 0, born: faults, died: None }
    }

    /// A controller started mid-run (it finds the plant at once), with its id.
    fn controller_now(&mut self, standby: bool, faults: usize) -> Controller {
        let mut c = self.controller(standby, faults);
        c.learn_id();
        c
    }

    fn dashboard(&self, n: usize) -> (Agent, PathBuf) {
        let rrd = self.dir.join(format!("rec-{n}.rrd"));
        let mut args = vec!["dashboard", "--robot", &self.robot, "--rrd", rrd.to_str().unwrap()];
        self.client(&mut args);
        let log = self.dir.join(format!("dashboard-{n}.log"));
        (Agent::spawn_logging(&args, "warn", Some(&log)), rrd)
    }
}

/// Waits until the plant's telemetry reached sample `k` (its own clock); 60 s at most.
fn until_k(latest: &AtomicU64, k: u64) {
    let deadline = Instant::now() + Duration::from_secs(60);
    while latest.load(Ordering::Relaxed) < k {
        assert!(Instant::now() < deadline, "no plant telemetry up to k = {k} within 60 s");
        std::thread::sleep(Duration::from_millis(5));
    }
}

fn pause(r: &mut SplitMix64, lo_s: f64, hi_s: f64) {
    std::thread::sleep(Duration::from_secs_f64(lo_s + (hi_s - lo_s) * r.next_f64()));
}

/// The number in `line` right before `what` (`… 12 commands sent, …`).
fn count_before(line: &str, what: &str) -> u64 {
    let head = &line[..line.find(what).unwrap_or_else(|| panic!("no `{what}` in {line}"))];
    head.split_whitespace().last().unwrap().trim_matches(['(', ',']).parse().unwrap()
}

fn rejected(c: &RejectCounts) -> [u64; 9] {
    [
        c.malformed,
        c.wrong_version,
        c.wrong_robot,
        c.non_finite,
        c.implausible,
        c.stale,
        c.future,
        c.foreign_controller,
        c.wrong_run,
    ]
}

/// Every running total of plant telemetry, in one list.
fn plant_counters(t: &PlantTelemetry) -> Vec<(&'static str, u64)> {
    let mut c = vec![
        ("deadline_misses", t.deadline_misses),
        ("late_commands", t.late_commands),
        ("timeouts", t.timeouts),
        ("watchdog_trips", t.watchdog_trips),
        ("commands_missed", t.commands_missed),
        ("command_queue_drops", t.command_queue_drops),
    ];
    c.extend(
        [
            "malformed",
            "version",
            "robot",
            "non_finite",
            "implausible",
            "stale",
            "future",
            "foreign",
            "run",
        ]
        .into_iter()
        .zip(rejected(&t.rejected)),
    );
    c
}

/// No counter of `stream` (messages in order of `k`) goes down from one message to the next.
fn assert_running_totals<T>(
    stream: &[T],
    what: &str,
    counters: impl Fn(&T) -> Vec<(&'static str, u64)>,
) {
    for w in stream.windows(2) {
        for ((name, a), (_, b)) in counters(&w[0]).into_iter().zip(counters(&w[1])) {
            assert!(b >= a, "{what}: `{name}` went back from {a} to {b}");
        }
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn under_chaos_the_books_of_plant_controllers_and_dashboard_balance() {
    let seconds = env_u64("SLIDEWIRE_CHAOS_SECONDS", DEFAULT_SECONDS);
    let seed = env_u64("SLIDEWIRE_CHAOS_SEED", DEFAULT_SEED);
    println!("chaos: {seconds} s, seed {seed} (SLIDEWIRE_CHAOS_SECONDS, SLIDEWIRE_CHAOS_SEED)");
    let samples = seconds * 1000;
    let mut draws = SplitMix64::new(seed);
    let dir = temp_dir("chaos");
    let robot = format!("chaos-{}", std::process::id());
    let mut run = Run {
        dir: dir.clone(),
        robot: robot.clone(),
        router_ep: format!("tcp/127.0.0.1:{}", free_port()),
        spawned: 0,
    };
    let mut router = run.router();
    // The plant reaches the router through the link emulator, which stalls either direction
    // for 100 ms on one chunk in 4000 (about every 2 s at 1 kHz): the watchdog trips on it.
    let link_log = dir.join("link.log");
    let mut link = Agent::spawn_logging(
        &[
            "link",
            "--listen",
            "tcp/127.0.0.1:0",
            "--upstream",
            &run.router_ep,
            "--stall",
            "0.00025:100ms",
            "--seed",
            &seed.to_string(),
            "--stats-every",
            "0",
        ],
        "info",
        Some(&link_log),
    );
    let link_ep = link.endpoint();

    // The test's own session, through the router: every telemetry message it hears.
    let keys = Keys::new("slidewire", &robot).unwrap();
    let mut opts = SessionOptions::connecting([run.router_ep.clone()]);
    opts.mode = Some(Mode::Client);
    let session = slidewire::harness::session::open_session(&opts).await.unwrap();
    let heard = Arc::new(Mutex::new(Heard::default()));
    let latest_k = Arc::new(AtomicU64::new(0));
    let (h, k) = (heard.clone(), latest_k.clone());
    let _plant_sub = session
        .declare_subscriber(keys.plant_telemetry())
        .callback(move |s| {
            if let Ok(t) = decode::<PlantTelemetry>(&s.payload().to_bytes()) {
                k.fetch_max(t.k, Ordering::Relaxed);
                h.lock().unwrap().plant.push(t);
            }
        })
        .await
        .unwrap();
    let h = heard.clone();
    let _controller_sub = session
        .declare_subscriber(keys.controller_telemetry())
        .callback(move |s| {
            if let Ok(t) = decode::<ControllerTelemetry>(&s.payload().to_bytes()) {
                h.lock().unwrap().controllers.push(t);
            }
        })
        .await
        .unwrap();

    let mut controllers = vec![run.controller(false, 0), run.controller(true, 0)];
    let mut dashboards = vec![run.dashboard(0)];
    let trace = dir.join("plant.csv");
    let report = dir.join("plant.json");
    let mut plant_args = vec![
        "plant",
        "--robot",
        &robot,
        "--realtime",
        "--timing",
        "hybrid",
        "--saturation",
        "50",
        "--safe-torque",
        "gravity-hold",
        "--trace",
        trace.to_str().unwrap(),
        "--json",
        report.to_str().unwrap(),
        "--mode",
        "client",
        "--connect",
        &link_ep,
    ];
    let duration = seconds.to_string();
    plant_args.extend(["--duration", &duration]);
    let mut plant = Agent::spawn_logging(&plant_args, "warn", Some(&dir.join("plant.log")));
    for c in &mut controllers {
        c.learn_id();
    }

    // The faults, each at a random time of the plant's clock.
    let mut faults: Vec<(u64, Fault)> = Vec::new();
    let mut first = Fault::ALL;
    for i in (1..first.len()).rev() {
        first.swap(i, draws.up_to(i as u64) as usize);
    }
    let mut at_k = (QUIET_START_S * 1000.0) as u64;
    loop {
        at_k += 2000 + draws.up_to(4000);
        if at_k + (QUIET_END_S * 1000.0) as u64 > samples {
            break;
        }
        until_k(&latest_k, at_k);
        let fault = Fault::nth(faults.len(), &first, &mut draws);
        println!("k ≈ {at_k}: {fault:?}");
        faults.push((at_k, fault));
        let n = faults.len();
        match fault {
            Fault::OneController => {
                let which = draws.up_to(1) as usize;
                controllers[which].agent.kill();
                controllers[which].died = Some(n);
                pause(&mut draws, 0.0, 1.5);
                // Back as a standby, or as a returning primary (which must stand by as well,
                // the plant being bound to the other one by then).
                let standby = draws.up_to(1) == 0;
                let back = run.controller_now(standby, n);
                let dead = std::mem::replace(&mut controllers[which], back);
                controllers.push(dead);
            }
            Fault::BothControllers => {
                for which in 0..2 {
                    controllers[which].agent.kill();
                    controllers[which].died = Some(n);
                }
                pause(&mut draws, 0.2, 1.0);
                for which in 0..2 {
                    let back = run.controller_now(which == 1, n);
                    let dead = std::mem::replace(&mut controllers[which], back);
                    controllers.push(dead);
                }
            }
            Fault::Dashboard => {
                dashboards.last_mut().unwrap().0.kill();
                pause(&mut draws, 0.0, 1.0);
                dashboards.push(run.dashboard(dashboards.len()));
            }
            Fault::Router => {
                router.kill();
                pause(&mut draws, 0.2, 2.0);
                router = run.router();
            }
        }
    }
    assert!(plant.wait(Duration::from_secs(seconds + 180)), "the plant failed");
    let wrote = plant.line_with("dropped by the writer", Duration::from_secs(10));
    // The controllers alive at the end see the run complete and end by themselves.
    let mut summaries = BTreeMap::new();
    for c in &mut controllers[..2] {
        let line = c.agent.line_with("commands sent", Duration::from_secs(90));
        assert!(c.agent.wait(Duration::from_secs(30)), "a controller failed: {}", c.log.display());
        summaries.insert(c.id, line);
    }
    let (dashboard, rrd) = dashboards.last_mut().unwrap();
    dashboard.interrupt();
    let mut streams = BTreeMap::new();
    for stream in ["state", "cmd", "telemetry/controller", "telemetry/plant"] {
        let line = dashboard.line_with(&format!("{robot}/{stream}:"), Duration::from_secs(60));
        println!("{line}");
        streams.insert(stream, line);
    }
    assert!(dashboard.wait(Duration::from_secs(60)), "the dashboard failed");
    let rrd = rrd.clone();
    link.interrupt();
    let link_stats = link.line_with("link stats:", Duration::from_secs(30));
    assert!(link.wait(Duration::from_secs(30)));
    drop(router);
    let heard = std::mem::take(&mut *heard.lock().unwrap());
    let _ = session.close().await;

    // ---- The plant's books.
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    let net = &v["network"];
    println!("plant: {net}");
    let num = |key: &str| net[key].as_u64().unwrap_or_else(|| panic!("no `{key}`: {net}"));
    assert!(v["error"].is_null(), "{v}");
    assert_eq!(num("samples_run"), samples, "{net}");
    assert!(wrote.contains(&format!("({samples} samples, 0 dropped by the writer)")), "{wrote}");
    let rows = read_trace(&trace);
    assert_eq!(rows.len() as u64, samples, "the trace has every sample");
    let mut safe = 0;
    for (i, r) in rows.iter().enumerate() {
        assert_eq!(r.k, i as u64, "the trace's samples in order");
        match (r.from_k, r.controller) {
            (Some(from), Some(_)) => assert!(from <= r.k, "k = {}: a command from the future", r.k),
            (None, None) => safe += 1,
            other => panic!("k = {}: a command without its controller or state: {other:?}", r.k),
        }
    }
    assert_eq!(safe, num("safe_torque_periods"), "every safe-torque period is counted");
    assert_eq!(num("messages_sent"), samples, "each state sent once: {net}");
    // Whose commands were applied: only the controllers started here, each change of the one
    // applied a counted binding, and bindings and unbindings balance.
    let by_id: BTreeMap<u64, &Controller> = controllers.iter().map(|c| (c.id, c)).collect();
    let applied: Vec<(usize, u64, u64)> =
        rows.iter().enumerate().filter_map(|(i, r)| Some((i, r.controller?, r.from_k?))).collect();
    for (i, id, _) in &applied {
        assert!(by_id.contains_key(id), "k = {i}: applied a command of {id:016x}, not ours");
    }
    let changes = applied.windows(2).filter(|w| w[0].1 != w[1].1).count() as u64;
    let (bindings, unbindings) = (num("controller_bindings"), num("unbindings"));
    assert!(changes < bindings, "{changes} changes of controller, {bindings} bindings");
    let bound_at_end = u64::from(net["bound_controller"].is_string());
    assert_eq!(bindings, unbindings + bound_at_end, "bindings and unbindings balance: {net}");
    // A killed controller is never applied once one started after its death has been.
    let span = |id: u64| {
        let mine = applied.iter().filter(|a| a.1 == id).map(|a| a.0);
        (mine.clone().min(), mine.max())
    };
    for dead in controllers.iter().filter(|c| c.died.is_some()) {
        for later in controllers.iter().filter(|c| c.born >= dead.died.unwrap_or(usize::MAX)) {
            if let ((_, Some(last_dead)), (Some(first_later), _)) = (span(dead.id), span(later.id))
            {
                assert!(
                    last_dead < first_later,
                    "{:016x} (killed) applied at k = {last_dead}, after {:016x} (started later) at k = {first_later}",
                    dead.id,
                    later.id
                );
            }
        }
    }
    // The controllers that saw the end: applied for no more states than they sent commands.
    for (id, line) in &summaries {
        let answered: BTreeSet<u64> = applied.iter().filter(|a| a.1 == *id).map(|a| a.2).collect();
        let sent = count_before(line, "commands sent");
        assert!(
            answered.len() as u64 <= sent,
            "{id:016x}: applied from {} states, sent {sent}: {line}",
            answered.len()
        );
    }

    // ---- No counter went backwards (telemetry in order of k; a copy heard twice is equal).
    let mut plant_heard = heard.plant.clone();
    plant_heard.sort_by_key(|t| t.k);
    assert!(plant_heard.len() as u64 > samples / 2, "heard {} plant messages", plant_heard.len());
    assert_running_totals(&plant_heard, "plant telemetry", plant_counters);
    let last = plant_heard.last().unwrap();
    for ((name, live), end) in plant_counters(last).into_iter().zip([
        num("deadline_misses"),
        num("late_commands"),
        num("timeouts"),
        num("watchdog_trips"),
        num("commands_missed"),
        num("command_queue_drops"),
    ]) {
        assert!(end >= live, "`{name}`: {live} live, {end} in the report");
    }
    let mut per_controller: BTreeMap<u64, Vec<ControllerTelemetry>> = BTreeMap::new();
    for t in heard.controllers {
        per_controller.entry(t.controller_id).or_default().push(t);
    }
    for (id, stream) in &mut per_controller {
        stream.sort_by_key(|t| t.k);
        assert_running_totals(stream, &format!("telemetry of {id:016x}"), |t| {
            vec![
                ("states_missed", t.states_missed),
                ("states_rejected", t.states_rejected),
                ("state_queue_drops", t.state_queue_drops),
            ]
        });
    }

    // ---- The dashboard's books: every sample of the plant's streams recorded or counted lost,
    // and the file holds what it counts.
    let count = |stream: &str, what: &str| count_before(&streams[stream], what);
    for stream in ["state", "telemetry/plant"] {
        let (got, lost) = (count(stream, "samples"), count(stream, "gaps"));
        assert_eq!(got + lost, samples, "{}", streams[stream]);
    }
    let seen = inspect(&rrd, &[&robot]);
    let entities = &seen["entities"];
    for (entity, stream) in [("joints/q", "state"), ("joints/tau_applied", "telemetry/plant")] {
        let e = &entities[format!("/{robot}/{entity}")];
        assert_eq!(e["distinct_samples"].as_u64(), Some(count(stream, "samples")), "{entity}: {e}");
    }
    // The killed dashboards' files (cut short, no footer) still read, each with samples of
    // this run only.
    for (_, file) in &dashboards[..dashboards.len() - 1] {
        let e = &inspect(file, &[&robot])["entities"][format!("/{robot}/joints/q")];
        if let Some(last) = e["last_sample"].as_u64() {
            assert!(last < samples, "{}: {e}", file.display());
        }
    }

    // ---- The figures (docs/robustness.md, "Chaos").
    let kinds: BTreeMap<Fault, usize> = faults.iter().fold(BTreeMap::new(), |mut m, (_, f)| {
        *m.entry(*f).or_default() += 1;
        m
    });
    println!(
        "faults: {kinds:?} over {seconds} s (seed {seed}); controllers started: {}",
        controllers.len()
    );
    println!(
        "plant: {} applied, {safe} safe-torque periods, {} watchdog trips, {bindings} bindings, {unbindings} unbindings, {} commands missed, {} foreign refused",
        applied.len(),
        num("watchdog_trips"),
        num("commands_missed"),
        net["rejected"]["foreign_controller"],
    );
    println!("dashboards: {}; the last one: {}", dashboards.len(), streams["state"]);
    println!("{link_stats}");
    assert!(kinds.len() == Fault::ALL.len(), "every kind of fault at least once: {kinds:?}");
    let (up, down) = link_stats.split_once("; down ").unwrap();
    let stalls = count_before(up, "stalls") + count_before(down, "stalls");
    assert!(stalls > 0, "the link never stalled: {link_stats}");
    if std::env::var_os("SLIDEWIRE_CHAOS_KEEP").is_some() {
        println!("the run's logs, trace, report and recordings: {}", dir.display());
    } else {
        let _ = std::fs::remove_dir_all(dir);
    }
}
