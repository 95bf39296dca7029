//! The agents' zenoh plumbing: connection options turned into a zenoh
//! [`Config`](zenoh::Config), the publishers of the loop and of telemetry, run descriptions,
//! the callback-to-thread hand-off ([`inbox`]), the telemetry publisher thread
//! ([`telemetry`]) and start-up waits that say what they miss ([`reach`]).
//!
//! Multicast scouting is off unless asked for (`multicast_scouting`), whatever a configuration
//! file says: agents find each other through explicit `listen`/`connect` endpoints (and zenoh's
//! gossip among connected peers).

use std::path::PathBuf;

pub mod inbox;
pub mod priority;
pub mod reach;
pub mod telemetry;

pub use inbox::{Inbox, InboxSender, LoopWait, Recv, WaitPolicy, hold};
pub use reach::{Reach, StartupWait};
pub use telemetry::{TelemetryCounts, TelemetryQueue, TelemetryThread};

/// The zenoh role of a session.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Mode {
    /// Peer-to-peer (zenoh's default).
    Peer,
    /// Client of a router.
    Client,
    /// A router other agents connect to.
    Router,
}

impl Mode {
    fn as_json5(&self) -> &'static str {
        match self {
            Self::Peer => "\"peer\"",
            Self::Client => "\"client\"",
            Self::Router => "\"router\"",
        }
    }
}

/// How an agent opens its zenoh session.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct SessionOptions {
    /// A standard zenoh JSON5 configuration file; the options below override it.
    pub config_file: Option<PathBuf>,
    /// Session mode (default: the file's, else peer).
    pub mode: Option<Mode>,
    /// Endpoints to listen on, e.g. `tcp/127.0.0.1:7447` (default: the file's, else none).
    pub listen: Vec<String>,
    /// Endpoints to connect to.
    pub connect: Vec<String>,
    /// Turn multicast scouting on (off by default).
    pub multicast_scouting: bool,
    /// Use zenoh's low-latency transport (`transport/unicast/lowlatency`, with QoS off): no
    /// per-priority queues and no fragmentation (messages must stay below 64 KiB; slidewire's
    /// are below 2 KiB). Used on a link only when both ends enable it; otherwise the link falls
    /// back to the default transport. Experimental: with zenoh 1.10 we saw it deadlock on
    /// undeclaration with twenty sessions in one process, so it is off by default.
    pub low_latency: bool,
}

/// The options do not make a valid zenoh configuration.
#[derive(Debug, thiserror::Error)]
pub enum SessionConfigError {
    /// The configuration file could not be read or parsed.
    #[error("cannot load zenoh configuration {path}: {message}")]
    File {
        /// Its path.
        path: String,
        /// zenoh's message.
        message: String,
    },
    /// An endpoint or setting was refused.
    #[error("invalid zenoh setting `{key}` = {value}: {message}")]
    Setting {
        /// Configuration key.
        key: String,
        /// The value.
        value: String,
        /// zenoh's message.
        message: String,
    },
}

fn json5_list(items: &[String]) -> String {
    let quoted: Vec<String> = items.iter().map(|e| format!("{e:?}")).collect();
    format!("[{}]", quoted.join(","))
}

impl SessionOptions {
    /// Options that listen on `endpoint`.
    pub fn listening(endpoint: impl Into<String>) -> Self {
        Self { listen: vec![endpoint.into()], ..Self::default() }
    }

    /// Options that connect to `endpoints` and do not listen.
    pub fn connecting(endpoints: impl IntoIterator<Item = impl Into<String>>) -> Self {
        Self { connect: endpoints.into_iter().map(Into::into).collect(), ..Self::default() }
    }

    /// The zenoh configuration.
    pub fn to_config(&self) -> Result<zenoh::Config, SessionConfigError> {
        let mut config = match &self.config_file {
            Some(path) => zenoh::Config::from_file(path).map_err(|e| SessionConfigError::File {
                path: path.display().to_string(),
                message: e.to_string(),
            })?,
            None => zenoh::Config::default(),
        };
        let mut set = |key: &str, value: String| {
            config.insert_json5(key, &value).map_err(|e| SessionConfigError::Setting {
                key: key.to_owned(),
                value: value.clone(),
                message: e.to_string(),
            })
        };
        if let Some(mode) = self.mode {
            set("mode", mode.as_json5().to_owned())?;
        }
        if !self.listen.is_empty() {
            set("listen/endpoints", json5_list(&self.listen))?;
        } else if self.config_file.is_none() {
            // An agent listens only where it is told to: a zenoh peer would otherwise listen on
            // every interface (`tcp/[::]:0`) even when it was only asked to connect.
            set("listen/endpoints", "[]".to_owned())?;
        }
        if !self.connect.is_empty() {
            set("connect/endpoints", json5_list(&self.connect))?;
        }
        set("scouting/multicast/enabled", self.multicast_scouting.to_string())?;
        if self.low_latency {
            set("transport/unicast/qos/enabled", "false".to_owned())?;
            set("transport/unicast/lowlatency", "true".to_owned())?;
        }
        if self.config_file.is_none() {
            // Deeper transmit queues than zenoh's default (2 batches per priority): express
            // messages take a batch each, so two queued messages already made a 1 kHz stream
            // drop samples whenever a sending thread was descheduled for a few milliseconds.
            // 16 batches ride out 16 ms. (With a configuration file, its settings rule.)
            set(
                "transport/link/tx/queue/size",
                "{control: 16, real_time: 16, interactive_high: 16, interactive_low: 16, data_high: 16, data: 16, data_low: 16, background: 16}".to_owned(),
            )?;
        }
        Ok(config)
    }
}

/// The zenoh runtime a loop agent (plant, controller) asks for: every zenoh task of the process
/// (receiving, transmitting, accepting, connecting) on one worker thread, in place of zenoh's
/// default of five thread pools (two receive workers, one each for transmit, accept and
/// connect). With the default, every received message woke two or three threads (the pool
/// whose reactor owns the socket, then a receive worker) and every sent one the transmit
/// thread: 4–5 context switches a step per agent. With one worker, a message that arrives is
/// read, handed to the loop (or answered in the callback) and the answer written by the thread
/// that was woken for it. Measured with the default lockstep loop on this 2-core VM: p50
/// 70–77 µs → 42–48 µs, steps/s 10–11 k → 16–18 k (docs/performance.md). A user's own
/// `ZENOH_RUNTIME` wins ([`loop_runtime`]).
pub const LOOP_RUNTIME: &str =
    "(rx: (worker_threads: 1), acc: (handover: rx), net: (handover: rx), tx: (handover: rx))";

/// The zenoh runtime of a controller process answering several robots (`controller --robots`):
/// [`LOOP_RUNTIME`] with the transmit pool on a thread of its own. One worker that also
/// transmits cannot free a batch while it runs the callbacks of a burst (a tick's states of every
/// robot): when a link's queue filled, each command waited zenoh's `wait_before_drop` (1 ms)
/// for a batch only that same thread could free, and was then dropped. Measured with 8 robots
/// and a dashboard on this 2-core VM: the dashboard missed 1 000 commands per robot in 10 s on
/// [`LOOP_RUNTIME`], 52 on this one (docs/performance.md, "A lab on one host").
pub const BURST_RUNTIME: &str =
    "(rx: (worker_threads: 1), acc: (handover: rx), net: (handover: rx))";

/// The environment variable zenoh reads its runtime configuration from (once, at its first use).
pub const ZENOH_RUNTIME_ENV: &str = "ZENOH_RUNTIME";

/// The `ZENOH_RUNTIME` a loop agent should run with: `None` when the user set one (it is kept),
/// else [`LOOP_RUNTIME`], or [`BURST_RUNTIME`] for an agent that answers bursts of messages
/// in its callbacks (a controller of several robots). The caller sets it before zenoh or any
/// other thread starts.
pub fn loop_runtime(answers_bursts: bool) -> Option<&'static str> {
    let runtime = if answers_bursts { BURST_RUNTIME } else { LOOP_RUNTIME };
    std::env::var_os(ZENOH_RUNTIME_ENV).is_none().then_some(runtime)
}

/// A publisher for the loop's own messages (states, commands): at the real-time priority,
/// dropped rather than blocking the loop when a link is congested. `express`: each message is
/// sent at once in a batch of its own, the lowest latency for one robot's stream (lockstep p50
/// 43–45 µs against 44–51 µs batched, here) and for a lab's: batched, zenoh holds messages back
/// under load (up to its 1 ms batching time limit), and 1–5 % of a lab's commands came late at
/// 1 kHz against 0.1–0.2 % express (docs/performance.md, "A lab on one host"). Express messages
/// take a batch each: on 2026-12-18 that cost a dashboard 114–577 of 320 000 samples in 10 s
/// lab runs (a link's 16 batches held two ticks of 8 robots); on 2026-12-24 none were lost.
pub fn declare_loop_publisher(
    session: &zenoh::Session,
    key: String,
    express: bool,
) -> Result<zenoh::pubsub::Publisher<'static>, String> {
    use zenoh::Wait as _;
    session
        .declare_publisher(key)
        .express(express)
        .priority(zenoh::qos::Priority::RealTime)
        .congestion_control(zenoh::qos::CongestionControl::Drop)
        .wait()
        .map_err(|e| e.to_string())
}

/// A publisher for telemetry: default priority and batching, dropped when congested (the loop
/// never waits for an observer).
pub fn declare_telemetry_publisher(
    session: &zenoh::Session,
    key: String,
) -> Result<zenoh::pubsub::Publisher<'static>, String> {
    use zenoh::Wait as _;
    session
        .declare_publisher(key)
        .congestion_control(zenoh::qos::CongestionControl::Drop)
        .wait()
        .map_err(|e| e.to_string())
}

/// Publishes `payload`, with its authentication tag as the attachment where `sealer` is the
/// robot's key on this publisher's key expression (PROTOCOL.md, "Authentication").
pub fn put_tagged(
    publisher: &zenoh::pubsub::Publisher<'_>,
    payload: impl Into<zenoh::bytes::ZBytes> + AsRef<[u8]>,
    sealer: Option<&crate::Sealer>,
) -> zenoh::Result<()> {
    use zenoh::Wait as _;
    match sealer {
        Some(s) => {
            let tag = s.tag(payload.as_ref());
            publisher.put(payload).attachment(&tag[..]).wait()
        }
        None => publisher.put(payload).wait(),
    }
}

/// A sample's attachment (its authentication tag, if the sender holds a key).
pub fn attachment_of(sample: &zenoh::sample::Sample) -> Option<std::borrow::Cow<'_, [u8]>> {
    sample.attachment().map(zenoh::bytes::ZBytes::to_bytes)
}

pub use crate::now_unix_ns;

/// The text of a caught panic's payload (an agent's thread, a user's law or plant model), for
/// the error that reports it.
pub fn panic_message(payload: &(dyn std::any::Any + Send)) -> String {
    payload
        .downcast_ref::<&str>()
        .map(|s| (*s).to_owned())
        .or_else(|| payload.downcast_ref::<String>().cloned())
        .unwrap_or_else(|| "(a panic without a message)".to_owned())
}

/// A lab's shared thread as spawned, or `None` after a warning that names `what` could not be
/// started and what runs `instead`: a shared thread saves a lab's wake-ups, and a host that
/// refuses one more thread still runs every loop without it.
pub fn spawned_or_warn<T>(spawned: std::io::Result<T>, what: &str, instead: &str) -> Option<T> {
    spawned.map_err(|e| tracing::warn!("could not start {what} ({e}): {instead}")).ok()
}

/// Answers queries on `key` with `info` (a late joiner's `get` of the run description), tagged
/// with `auth` (the robot's key) if given.
pub fn declare_info_queryable(
    session: &zenoh::Session,
    key: String,
    info: &crate::RunInfo,
    auth: Option<&crate::AuthKey>,
) -> Result<zenoh::query::Queryable<()>, String> {
    use zenoh::Wait as _;
    let bytes = crate::encode(info).map_err(|e| e.to_string())?;
    let tag = auth.map(|k| k.tag(&key, &bytes));
    let reply_key = key.clone();
    session
        .declare_queryable(key)
        .callback(move |query| {
            // Reply on our own key (not the query's, which may be a wildcard): replies of
            // several agents to `…/info/*` must not be consolidated into one.
            let reply = query.reply(reply_key.clone(), bytes.clone());
            let _ = match &tag {
                Some(tag) => reply.attachment(&tag[..]).wait(),
                None => reply.wait(),
            };
        })
        .wait()
        .map_err(|e| e.to_string())
}

/// A reply to a run-description query that was refused.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum InfoRefused {
    /// It does not decode.
    #[error(transparent)]
    Decode(#[from] crate::DecodeError),
    /// It is not authenticated by the robot's key.
    #[error("unauthenticated run description on {key}: {error}")]
    Unauthenticated {
        /// The reply's key expression.
        key: String,
        /// Why.
        error: crate::AuthError,
    },
}

/// Asks for the run descriptions on `selector` (e.g. `<prefix>/<robot>/info/*`), waiting at
/// most `timeout`. With `auth` (the robot's key), a reply must carry its tag. Replies that do
/// not decode or authenticate are returned as errors (for the caller to count or log).
pub fn fetch_run_info(
    session: &zenoh::Session,
    selector: &str,
    timeout: std::time::Duration,
    auth: Option<&crate::AuthKey>,
) -> Result<Vec<Result<crate::RunInfo, InfoRefused>>, String> {
    use zenoh::Wait as _;
    // Every matching queryable answers (the plant's and the controller's), not only the "best".
    let replies = session
        .get(selector)
        .target(zenoh::query::QueryTarget::All)
        .consolidation(zenoh::query::ConsolidationMode::None)
        .timeout(timeout)
        .wait()
        .map_err(|e| e.to_string())?;
    let deadline = std::time::Instant::now() + timeout;
    let mut out = Vec::new();
    loop {
        let left = deadline.saturating_duration_since(std::time::Instant::now());
        match replies.recv_timeout(left) {
            Ok(Some(reply)) => {
                if let Ok(sample) = reply.result() {
                    let payload = sample.payload().to_bytes();
                    let verdict = match auth {
                        Some(key) => key
                            .verify(
                                sample.key_expr().as_str(),
                                &payload,
                                attachment_of(sample).as_deref(),
                            )
                            .map_err(|error| InfoRefused::Unauthenticated {
                                key: sample.key_expr().as_str().to_owned(),
                                error,
                            }),
                        None => Ok(()),
                    };
                    out.push(verdict.and_then(|()| Ok(crate::decode::<crate::RunInfo>(&payload)?)));
                }
            }
            // Timeout, or every replier answered (the channel closes).
            Ok(None) | Err(_) => return Ok(out),
        }
    }
}
