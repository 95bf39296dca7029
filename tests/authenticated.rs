//! End-to-end authentication against a forger on the peer-to-peer deployment (issue 18 §1):
//! real `slidewire plant` and `slidewire controller` processes holding the robot's key
//! (`--auth-key`), peers with no router and no access control, and a forger that reaches both
//! agents' ports and knows everything PROTOCOL.md says: it copies the live run id, sample number
//! and bound controller into a forged command for every state, forges the next state with the
//! arm 0.5 rad off, and once a state 10⁸ samples ahead, without a tag, with a tag of another
//! key, or with the robot's key on another robot's key expression. Not one is applied or
//! answered, and every one is counted.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may unwrap

mod common;

use std::path::Path;

use std::time::Duration;

use common::*;
use slidewire_protocol::session::SessionOptions;
use slidewire_protocol::{
    AuthKey, ControllerTelemetry, Keys, PlantTelemetry, StateSample, decode, encode,
};
use zenoh::qos::CongestionControl;
use zenoh::sample::Locality;

/// States answered with forgeries: from 1 s to 4 s of the run.
const FORGED: std::ops::Range<u64> = 1_000..4_000;
/// The state after which one state 10⁸ samples ahead is forged as well.
const FAR_AHEAD_AT: u64 = 2_000;

/// What the forger sent.
#[derive(Debug, Default)]
struct Forged {
    commands: u64,
    states: u64,
}

/// The attachment of forgery number `n`: none, a tag of a key the forger holds (another
/// robot's, say), or the real tag it just read off the bus with the live state.
fn forged_tag(
    n: u64,
    wrong: &AuthKey,
    key_expr: &str,
    payload: &[u8],
    copied: Option<&[u8]>,
) -> Option<Vec<u8>> {
    match n % 3 {
        0 => None,
        1 => Some(wrong.tag(key_expr, payload).to_vec()),
        // (Without keys nothing is tagged: then another made-up tag.)
        _ => Some(copied.map_or_else(|| wrong.tag("", payload).to_vec(), <[u8]>::to_vec)),
    }
}

/// Forges from the live states until `FORGED.end`; then, if the agents hold the robot's key
/// (`keyed`), waits until their telemetry has counted every forgery as refused.
async fn forge(keys: Keys, endpoints: Vec<String>, keyed: bool) -> Forged {
    let forger = slidewire::harness::session::open_session(&SessionOptions::connecting(endpoints))
        .await
        .unwrap();
    let publisher = |key: String| {
        let forger = forger.clone();
        async move {
            forger
                .declare_publisher(key)
                .allowed_destination(Locality::Remote)
                .congestion_control(CongestionControl::Block)
                .await
                .unwrap()
        }
    };
    let commands = publisher(keys.command()).await;
    let states = publisher(keys.state()).await;
    let live = forger.declare_subscriber(keys.state()).await.unwrap();
    // The newest telemetry only (a full FIFO would stall zenoh's receive path for the states).
    let newest = || zenoh::handlers::RingChannel::new(1);
    let plant_telemetry =
        forger.declare_subscriber(keys.plant_telemetry()).with(newest()).await.unwrap();
    let controller_telemetry =
        forger.declare_subscriber(keys.controller_telemetry()).with(newest()).await.unwrap();
    // The plant waits for a "dashboard": the forger is listening from the first state.
    let _token = forger
        .liveliness()
        .declare_token(slidewire_protocol::keys::dashboard_alive(keys.prefix(), "forger"))
        .await
        .unwrap();
    let wrong = AuthKey::generate().unwrap();
    let mut sent = Forged::default();
    // Forgery number `n` of one kind, with its attachment.
    let forged = |publisher: &zenoh::pubsub::Publisher<'static>,
                  n: u64,
                  bytes: Vec<u8>,
                  copied: Option<&[u8]>| {
        let tag = forged_tag(n, &wrong, publisher.key_expr().as_str(), &bytes, copied);
        (bytes, tag)
    };
    while let Ok(sample) = live.recv_async().await {
        let Ok(s) = decode::<StateSample>(&sample.payload().to_bytes()) else { continue };
        let copied = sample.attachment().map(|a| a.to_bytes().into_owned());
        let copied = copied.as_deref();
        if s.k >= FORGED.end {
            break;
        }
        if !FORGED.contains(&s.k) {
            continue;
        }
        // The bound controller's id, as every state says it.
        let command = forged_answer(&s, [50.0, -50.0], 0x5eed);
        put(&commands, forged(&commands, sent.commands, encode(&command).unwrap(), copied)).await;
        sent.commands += 1;
        let k = s.k + 1;
        let mut next = StateSample { k, t_s: k as f64 * 1e-3, ..s.clone() };
        next.q_rad[0] += 0.5;
        put(&states, forged(&states, sent.states, encode(&next).unwrap(), copied)).await;
        sent.states += 1;
        if s.k == FAR_AHEAD_AT {
            let k = s.k + 100_000_000;
            let far = StateSample { k, t_s: k as f64 * 1e-3, ..s };
            put(&states, forged(&states, sent.states, encode(&far).unwrap(), copied)).await;
            sent.states += 1;
        }
    }
    // Every forgery reached its target and was refused while the run went on: the agents'
    // own running counts say so (bounded waits, on their telemetry).
    if !keyed {
        let _ = forger.close().await;
        return sent;
    }
    let wait = Duration::from_secs(60);
    tokio::time::timeout(wait, async {
        while let Ok(t) = plant_telemetry.recv_async().await {
            if decode::<PlantTelemetry>(&t.payload().to_bytes())
                .is_ok_and(|t| t.rejected.unauthenticated == sent.commands)
            {
                break;
            }
        }
    })
    .await
    .expect("the plant never counted every forged command");
    tokio::time::timeout(wait, async {
        while let Ok(t) = controller_telemetry.recv_async().await {
            if decode::<ControllerTelemetry>(&t.payload().to_bytes())
                .is_ok_and(|t| t.states_rejected == sent.states)
            {
                break;
            }
        }
    })
    .await
    .expect("the controller never counted every forged state");
    let _ = forger.close().await;
    sent
}

async fn put(publisher: &zenoh::pubsub::Publisher<'_>, (bytes, tag): (Vec<u8>, Option<Vec<u8>>)) {
    let put = publisher.put(bytes);
    match tag {
        Some(tag) => put.attachment(tag).await,
        None => put.await,
    }
    .unwrap();
}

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
    plant_log: std::path::PathBuf,
    controller_log: std::path::PathBuf,
}

/// A real-time run (6 s, ANFSMC-AS, ±50 N·m) of a plant and a controller as peers (the
/// controller listens too, as in deployment (b)), both with the robot's key if `keyed`, attacked
/// by the forger.
async fn attack(tag: &str, keyed: bool) -> Attacked {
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
        "--listen",
        "tcp/127.0.0.1:0",
        "--wait-for-dashboard",
        "--trace",
        &trace_s,
        "--json",
        &report_s,
    ];
    args.extend(&auth);
    let mut plant = Agent::spawn_logging(&args, "warn", Some(&plant_log));
    let plant_endpoint = plant.endpoint();
    let controller_endpoint = format!("tcp/127.0.0.1:{}", free_port());
    let mut args = vec![
        "controller",
        "--robot",
        &robot,
        "-c",
        "anfsmc-as",
        "--listen",
        &controller_endpoint,
        "--connect",
        &plant_endpoint,
    ];
    args.extend(&auth);
    let mut controller =
        Agent::spawn_logging(&args, "warn,slidewire_controller=info", Some(&controller_log));
    let real = u64::from_str_radix(&controller_id(&controller_log), 16).unwrap();
    let keys = Keys::new(slidewire_protocol::keys::DEFAULT_PREFIX, &robot).unwrap();
    let sent = forge(keys, vec![plant_endpoint, controller_endpoint], keyed).await;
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
    Attacked { sent, real, rows, report, summary, e_max, plant_log, controller_log }
}

/// The forger's torque, held over a period.
fn forged_torque(r: &Row) -> bool {
    r.tau_cmd == [50.0, -50.0]
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn without_keys_the_same_forger_steers_the_arm() {
    // The attack works where nothing authenticates (so the keyed test below can fail).
    let a = attack("auth-none", false).await;
    let steered = a.rows.iter().filter(|r| forged_torque(r)).count();
    println!("forged torques applied in {steered} periods");
    assert!(steered > 100, "{steered}");
    assert!(a.e_max > 5e-3, "{}", a.e_max);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_forger_on_the_peer_to_peer_bus_gets_nothing_applied_and_nothing_answered() {
    let a = attack("auth-p2p", true);
    let Attacked { sent, real, rows, report, summary, e_max, plant_log, controller_log } = a.await;
    // Nothing but the robot's controller was applied, and never the forger's torque.
    assert_eq!(rows.len(), 6_000);
    let applied: Vec<_> = rows.iter().filter_map(|r| r.controller).collect();
    assert!(applied.iter().all(|&c| c == real), "a command of another sender was applied");
    // Every other period ran on the counted safe torque (a loaded machine's watchdog trips).
    let safe = report["network"]["safe_torque_periods"].as_u64().unwrap();
    assert_eq!(applied.len() as u64 + safe, 6_000, "applied + safe-torque periods");
    assert!(applied.len() > 3_000, "the controller was applied in {} periods", applied.len());
    assert!(!rows.iter().any(forged_torque));
    // (It forged for nearly every state: a state the plant's publisher dropped towards it,
    // it could not answer.)
    assert!(sent.commands > (FORGED.end - FORGED.start) * 9 / 10, "{sent:?}");
    // Every forged command was refused as unauthenticated, and nothing else was refused.
    let network = &report["network"];
    assert_eq!(network["rejected"]["unauthenticated"], sent.commands, "{network}");
    assert_eq!(network["messages_rejected"], sent.commands, "{network}");
    // Every forged state was refused unread; every real one answered.
    assert_eq!(summary_count(&summary, "second source; "), sent.states, "{summary}");
    assert_eq!(summary_count(&summary, "received, "), sent.states, "rejected: {summary}");
    let (steps, missed) =
        (summary_count(&summary, "missed, "), summary_count(&summary, "rejected, "));
    assert_eq!(steps + missed, 6_000, "law steps and missed states: {summary}");
    // The arm tracks as it does unattacked.
    assert!(e_max < 5e-3, "max |e| after 2 s = {e_max} rad");
    // Loud at the default log level.
    assert!(log_says(&plant_log, "unauthenticated command"), "{}", plant_log.display());
    assert!(log_says(&controller_log, "unauthenticated state"), "{}", controller_log.display());
}
