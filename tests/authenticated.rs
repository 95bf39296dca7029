//! End-to-end authentication against a forger on the peer-to-peer deployment (issue 18 §1):
//! real `slidewire plant` and `slidewire controller` processes holding the robot's key
//! (`--auth-key`), peers with no router and no access control, and a forger that reaches both
//! agents' ports and knows everything PROTOCOL.md says (`tests/common/forger.rs`): it copies the
//! live run id, sample number and bound controller into a forged command for every state, forges
//! the next state with the arm 0.5 rad off, and once a state 10⁸ samples ahead, without a tag,
//! with a tag of another key, or with the real tag copied off the bus. Not one is applied or
//! answered, and every one is counted: on loopback, and across the namespace hosts with the
//! shipped files of deployment (b) and a dashboard whose recording shows the attack.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may unwrap

mod common;

use std::path::{Path, PathBuf};
use std::time::Duration;

use common::forger::{self, FORGED, Forged};
use common::hosts::Hosts;
use common::*;
use slidewire_protocol::{AuthKey, Keys};

fn robot(tag: &str) -> String {
    format!("{tag}-{}", std::process::id())
}

fn summary_count(line: &str, after: &str) -> u64 {
    let at = line.find(after).unwrap_or_else(|| panic!("no `{after}` in {line}")) + after.len();
    line[at..].split_whitespace().next().unwrap().parse().unwrap()
}

fn log_says(log: &Path, text: &str) -> bool {
    std::fs::read_to_string(log).unwrap_or_default().contains(text)
}

/// One attacked run at a time: two real-time plants, two controllers and two forgers on a
/// 2-core machine would measure the machine, not the authentication.
static SERIAL: tokio::sync::Mutex<()> = tokio::sync::Mutex::const_new(());

/// Where an attacked run runs.
#[derive(Clone, Copy)]
enum Place<'a> {
    /// On this machine's loopback, the forger inside the test.
    Loopback,
    /// Deployment (b) with its shipped files (`config/two-hosts/`) on the namespace hosts: the
    /// plant on `robot`, the controller on `compute`, a dashboard recording on `ops`, and the
    /// forger a process of its own on `ops`.
    Hosts(&'a Hosts),
}

/// What one attacked run left.
struct Attacked {
    sent: Forged,
    /// The real controller's id.
    real: u64,
    rows: Vec<Row>,
    /// The plant's `--json` report.
    report: serde_json::Value,
    /// The controller's summary line.
    summary: String,
    /// max |e| over t ≥ 2 s, rad.
    e_max: f64,
    plant_log: PathBuf,
    controller_log: PathBuf,
    /// The dashboard's recording (on the hosts only).
    rrd: Option<PathBuf>,
}

/// A real-time run (6 s, ANFSMC-AS, ±50 N·m) of a plant and a controller as peers (the
/// controller listens too, as in deployment (b)), both with the robot's key if `keyed`, attacked
/// by the forger, at `place`.
async fn attack(tag: &str, keyed: bool, place: Place<'_>) -> Attacked {
    let _one_at_a_time = SERIAL.lock().await;
    let dir = temp_dir(tag);
    let robot = robot(tag);
    let key = dir.join(format!("{robot}.key"));
    let _ = std::fs::remove_file(&key);
    AuthKey::generate().unwrap().save(&key, &format!("robot {robot}")).unwrap();
    let key_s = key.to_string_lossy().into_owned();
    let auth = if keyed { vec!["--auth-key", key_s.as_str()] } else { vec![] };
    let (trace, report) = (dir.join("plant.csv"), dir.join("plant.json"));
    let (plant_log, controller_log) = (dir.join("plant.log"), dir.join("controller.log"));
    let (trace_s, report_s) =
        (trace.to_string_lossy().into_owned(), report.to_string_lossy().into_owned());
    let plant_cfg = config("two-hosts/plant.json5");
    let controller_cfg = config("two-hosts/controller.json5");
    let rrd = dir.join("rec.rrd");
    let mut args = vec![
        "plant",
        "--robot",
        &robot,
        "--realtime",
        "--timing",
        "hybrid",
        "--duration",
        "6",
        "--saturation",
        "50",
        "--wait-for-dashboard",
        "--trace",
        &trace_s,
        "--json",
        &report_s,
    ];
    args.extend(&auth);
    let (mut plant, endpoints) = match place {
        Place::Loopback => {
            args.extend(["--listen", "tcp/127.0.0.1:0"]);
            let plant = Agent::spawn_logging(&args, "warn", Some(&plant_log));
            let endpoint = plant.endpoint();
            (plant, vec![endpoint, format!("tcp/127.0.0.1:{}", free_port())])
        }
        Place::Hosts(hosts) => {
            args.extend(["--zenoh-config", plant_cfg.as_str()]);
            let plant = hosts.spawn_logging("robot", &args, &plant_log, "warn");
            // The ports of the shipped files (config/two-hosts/).
            let endpoints = vec!["tcp/10.77.0.1:7447".to_owned(), "tcp/10.77.0.2:7448".to_owned()];
            (plant, endpoints)
        }
    };
    let mut args = vec!["controller", "--robot", &robot, "-c", "anfsmc-as"];
    args.extend(&auth);
    let controller_log_filter = "warn,slidewire_controller=info";
    let mut controller = match place {
        Place::Loopback => {
            args.extend(["--listen", &endpoints[1], "--connect", &endpoints[0]]);
            Agent::spawn_logging(&args, controller_log_filter, Some(&controller_log))
        }
        Place::Hosts(hosts) => {
            args.extend(["--zenoh-config", controller_cfg.as_str()]);
            hosts.spawn_logging("compute", &args, &controller_log, controller_log_filter)
        }
    };
    let real = u64::from_str_radix(&controller_id(&controller_log), 16).unwrap();
    let mut dashboard = None;
    let sent = match place {
        Place::Loopback => {
            // The forger is the plant's "dashboard": the run starts once it listens.
            let keys = Keys::new(slidewire_protocol::keys::DEFAULT_PREFIX, &robot).unwrap();
            forger::forge(keys, endpoints, keyed, true, || ()).await
        }
        Place::Hosts(hosts) => {
            // This test binary again, as the forger's process, on the ops host.
            let me = std::env::current_exe().unwrap();
            let endpoints: Vec<&str> = endpoints.iter().map(String::as_str).collect();
            let orders = forger::orders(&robot, &endpoints, keyed);
            let forger_log = dir.join("forger.log");
            let mut forger = hosts.spawn_program(
                "ops",
                Path::new("env"),
                &[
                    &orders,
                    me.to_str().unwrap(),
                    "forger_process",
                    "--exact",
                    "--ignored",
                    "--nocapture",
                ],
                &forger_log,
            );
            forger.line_with(forger::READY, Duration::from_secs(60));
            // The real dashboard, last: the plant starts for it, with the forger listening.
            dashboard = Some(hosts.spawn(
                "ops",
                &[
                    "dashboard",
                    "--zenoh-config",
                    &config("two-hosts/dashboard.json5"),
                    "--robot",
                    &robot,
                    "--rrd",
                    rrd.to_str().unwrap(),
                ],
                &dir.join("dashboard.log"),
            ));
            let done = forger.line_with(forger::DONE, Duration::from_secs(120));
            assert!(
                forger.wait(Duration::from_secs(30)),
                "the forger failed: {}",
                forger_log.display()
            );
            forger::parse_done(&done)
        }
    };
    assert!(plant.wait(Duration::from_secs(60)), "the plant failed: {}", plant_log.display());
    let summary = controller.line_with("states received", Duration::from_secs(60));
    assert!(controller.wait(Duration::from_secs(30)), "the controller failed");
    let rows = read_trace(&trace);
    let reference = slidewire::sim::scenario::Scenario::paper().reference;
    let e_max = rows
        .iter()
        .filter(|r| r.t_s >= 2.0)
        .map(|r| {
            let q_d = reference.sample(r.t_s).q;
            (r.q[0] - q_d[0]).abs().max((r.q[1] - q_d[1]).abs())
        })
        .fold(0.0, f64::max);
    let report: serde_json::Value =
        serde_json::from_slice(&std::fs::read(&report).unwrap()).unwrap();
    let worst = rows
        .iter()
        .filter(|r| r.t_s >= 2.0)
        .max_by(|a, b| {
            let e = |r: &Row| {
                let q_d = reference.sample(r.t_s).q;
                (r.q[0] - q_d[0]).abs().max((r.q[1] - q_d[1]).abs())
            };
            e(a).total_cmp(&e(b))
        })
        .map(|r| r.k);
    let n = &report["network"];
    println!(
        "{tag}: forged {sent:?}; max |e| after 2 s: {e_max:.2e} rad (k = {worst:?}); late commands {}, deadline misses {}, watchdog trips {}; controller: {summary}",
        n["late_commands"], n["deadline_misses"], n["watchdog_trips"]
    );
    let rrd = dashboard.map(|mut dashboard| {
        dashboard.interrupt();
        assert!(dashboard.wait(Duration::from_secs(60)), "the dashboard failed");
        rrd
    });
    Attacked { sent, real, rows, report, summary, e_max, plant_log, controller_log, rrd }
}

/// The forger's torque, held over a period.
fn forged_torque(r: &Row) -> bool {
    r.tau_cmd == [50.0, -50.0]
}

/// What a keyed run must show: nothing forged applied or answered, every forgery counted and
/// warned of, the arm tracking as it does unattacked.
fn assert_nothing_got_through(a: &Attacked) {
    let Attacked { sent, real, rows, report, summary, e_max, plant_log, controller_log, .. } = a;
    // Nothing but the robot's controller was applied, and never the forger's torque.
    assert_eq!(rows.len(), 6_000);
    let applied: Vec<_> = rows.iter().filter_map(|r| r.controller).collect();
    assert!(applied.iter().all(|c| c == real), "a command of another sender was applied");
    // Every other period ran on the counted safe torque (a loaded machine's watchdog trips).
    let safe = report["network"]["safe_torque_periods"].as_u64().unwrap();
    assert_eq!(applied.len() as u64 + safe, 6_000, "applied + safe-torque periods");
    assert!(applied.len() > 3_000, "the controller was applied in {} periods", applied.len());
    assert!(!rows.iter().any(forged_torque));
    // (It forged for nearly every state: a state the plant's publisher dropped towards it,
    // it could not answer.)
    assert!(sent.commands > (FORGED.end - FORGED.start) * 9 / 10, "{sent:?}");
    assert!(sent.naive > 0, "{sent:?}");
    // The report names the law of the robot's controller, learned from its tagged answer.
    assert_eq!(report["runs"][0]["controller"], "anfsmc-as", "{report}");
    // Every forged command was refused as unauthenticated, and nothing else was refused.
    let network = &report["network"];
    assert_eq!(network["rejected"]["unauthenticated"], sent.commands, "{network}");
    assert_eq!(network["messages_rejected"], sent.commands, "{network}");
    // Every forged state was refused unread; every real one answered.
    assert_eq!(summary_count(summary, "second source; "), sent.states, "{summary}");
    assert_eq!(summary_count(summary, "received, "), sent.states, "rejected: {summary}");
    let (steps, missed) =
        (summary_count(summary, "missed, "), summary_count(summary, "rejected, "));
    assert_eq!(steps + missed, 6_000, "law steps and missed states: {summary}");
    // The arm tracks as it does unattacked.
    assert!(*e_max < 5e-3, "max |e| after 2 s = {e_max} rad");
    // Loud at the default log level.
    assert!(log_says(plant_log, "unauthenticated command"), "{}", plant_log.display());
    assert!(log_says(controller_log, "unauthenticated state"), "{}", controller_log.display());
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn without_keys_the_same_forger_steers_the_arm() {
    // The attack works where nothing authenticates (so the keyed test below can fail).
    let a = attack("auth-none", false, Place::Loopback).await;
    let steered = a.rows.iter().filter(|r| forged_torque(r)).count();
    println!("forged torques applied in {steered} periods");
    assert!(steered > 100, "{steered}");
    assert!(a.e_max > 5e-3, "{}", a.e_max);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_forger_on_the_peer_to_peer_bus_gets_nothing_applied_and_nothing_answered() {
    assert_nothing_got_through(&attack("auth-p2p", true, Place::Loopback).await);
}

/// Deployment (b) as shipped (`config/two-hosts/`, each robot's key added), on three hosts: a
/// forger on the operators' host dials the plant's and the controller's ports. Nothing it sends
/// is applied or answered, and the dashboard's recording shows the attack: the plant's refused
/// commands and the controller's refused states are its events.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_forger_on_another_host_gets_nothing_applied_peer_to_peer() {
    let Some(hosts) = Hosts::build("f") else { return };
    let a = attack("auth-hosts", true, Place::Hosts(&hosts)).await;
    assert_nothing_got_through(&a);
    let rrd = a.rrd.as_deref().unwrap();
    let robot = robot("auth-hosts");
    let seen = inspect(rrd, &[&robot]);
    let events: Vec<&str> = seen["robots"][robot.as_str()]["events"]
        .as_array()
        .unwrap()
        .iter()
        .filter_map(|e| e.as_str())
        .collect();
    // The plant's refusals and the controller's, each to the last forgery (the forger stopped
    // when their telemetry had counted them all, seconds before the run's end).
    let said =
        |what: &str, total: &str| events.iter().any(|e| e.contains(what) && e.contains(total));
    let commands = format!("{} unauthenticated", a.sent.commands);
    assert!(said("command(s) rejected", &commands), "no event with {commands}: {events:?}");
    let controller = format!("controller {:016x} refused", a.real);
    let states = format!("(total {})", a.sent.states);
    assert!(said(&controller, &states), "no event of {controller} … {states}: {events:?}");
    let refusals: Vec<_> =
        events.iter().filter(|e| e.contains("rejected") || e.contains("refused")).collect();
    println!("the recording's {} events; its refusals: {refusals:#?}", events.len());
}

/// Not a test: the forger's process of
/// [`a_forger_on_another_host_gets_nothing_applied_peer_to_peer`], which starts this binary
/// with `--ignored --exact forger_process` on another network host.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
#[ignore = "the forger process of a_forger_on_another_host_gets_nothing_applied_peer_to_peer"]
async fn forger_process() {
    forger::main().await;
}
