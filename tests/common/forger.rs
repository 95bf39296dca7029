//! The forger of the attack tests (issue 18): written from PROTOCOL.md, it reads the live states
//! of a robot and forges, for every state from 1 s to 4 s of the run, a command answering it
//! (copying its run id, sample number and bound controller) and the next state with the arm
//! 0.5 rad off, and once a state 10⁸ samples ahead; for every tenth state also a naive command
//! with a made-up run id and controller id. Its attachments cycle through none, a tag of
//! another key, and the real tag copied off the bus with the live state.
//!
//! It runs inside a test ([`forge`]) or as a process of its own on another network host
//! ([`main`], the `forger_process` entry of `tests/authenticated.rs`).

use std::time::Duration;

use slidewire_protocol::session::SessionOptions;
use slidewire_protocol::{
    AuthKey, ControllerTelemetry, Keys, PlantTelemetry, StateSample, decode, encode,
};
use zenoh::qos::CongestionControl;
use zenoh::sample::Locality;

use super::{forged_answer, naive_answer};

/// States answered with forgeries: from 1 s to 4 s of the run.
pub const FORGED: std::ops::Range<u64> = 1_000..4_000;
/// The state after which one state 10⁸ samples ahead is forged as well.
pub const FAR_AHEAD_AT: u64 = 2_000;

/// What the forger sent.
#[derive(Debug, Default)]
pub struct Forged {
    /// Commands, the naive ones included.
    pub commands: u64,
    /// Of those, naive: made-up run and controller ids.
    pub naive: u64,
    pub states: u64,
}

/// States between two naive commands.
pub const NAIVE_EVERY: u64 = 10;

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
/// (`keyed`), waits until their telemetry has counted every forgery as refused. Once it listens
/// it calls `ready`, and with `as_dashboard` holds a dashboard's token (a plant started with
/// `--wait-for-dashboard` then starts for it: the forger sees the run from its first state).
pub async fn forge(
    keys: Keys,
    endpoints: Vec<String>,
    keyed: bool,
    as_dashboard: bool,
    ready: impl FnOnce(),
) -> Forged {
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
    let _token = if as_dashboard {
        let token = slidewire_protocol::keys::dashboard_alive(keys.prefix(), "forger");
        Some(forger.liveliness().declare_token(token).await.unwrap())
    } else {
        None
    };
    ready();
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
        if s.k.is_multiple_of(NAIVE_EVERY) {
            let naive = naive_answer(&s, [50.0, -50.0]);
            put(&commands, forged(&commands, sent.commands, encode(&naive).unwrap(), copied)).await;
            sent.commands += 1;
            sent.naive += 1;
        }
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

/// What [`main`] reads its orders from: `<robot>;<endpoint>,<endpoint>…;<keyed: 0 or 1>`.
pub const ORDERS: &str = "SLIDEWIRE_FORGER";

/// The line [`main`] prints when done: `forger sent <commands> commands (<naive> naive) and
/// <states> states`.
pub const DONE: &str = "forger sent ";

/// The line [`main`] prints once it listens to the robot's states.
pub const READY: &str = "forger listening";

/// `ORDERS` for a forger of `robot` (default prefix) dialling `endpoints`.
pub fn orders(robot: &str, endpoints: &[&str], keyed: bool) -> String {
    format!("{ORDERS}={robot};{};{}", endpoints.join(","), u8::from(keyed))
}

/// The forger as a process of its own: follows [`ORDERS`], then prints [`DONE`] with its counts.
pub async fn main() {
    let orders = std::env::var(ORDERS).expect("the forger's orders");
    let mut parts = orders.split(';');
    let (Some(robot), Some(endpoints), Some(keyed)) = (parts.next(), parts.next(), parts.next())
    else {
        panic!("orders `{orders}` are not robot;endpoints;keyed")
    };
    let keys = Keys::new(slidewire_protocol::keys::DEFAULT_PREFIX, robot).unwrap();
    let endpoints = endpoints.split(',').map(str::to_owned).collect();
    let ready = || println!("{READY}");
    let sent = forge(keys, endpoints, keyed == "1", false, ready).await;
    println!("{DONE}{} commands ({} naive) and {} states", sent.commands, sent.naive, sent.states);
}

/// The counts of [`main`]'s [`DONE`] line.
pub fn parse_done(line: &str) -> Forged {
    let numbers: Vec<u64> =
        line.split_whitespace().filter_map(|w| w.trim_start_matches('(').parse().ok()).collect();
    match numbers[..] {
        [commands, naive, states] => Forged { commands, naive, states },
        _ => panic!("not a forger's count: {line}"),
    }
}
