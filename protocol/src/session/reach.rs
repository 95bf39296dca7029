//! What a session reaches, and start-up waits that say what they wait for.
//!
//! On two hosts the usual failure is a wrong address or port: the agent waits for a peer that
//! is never going to answer. [`Reach`] describes the session (its mode, where it listens, what
//! it dials, what it is connected to) and [`StartupWait`] logs, at once and then every few
//! seconds, which peer is still missing together with that description, so the log points at
//! the side to fix. zenoh's own connection errors are logged by zenoh at `warn` (slidewire's
//! default log filter shows them).

use std::time::{Duration, Instant};

use tracing::{info, warn};
use zenoh::Wait as _;

/// How often a start-up wait repeats what it still waits for.
pub const WAIT_REPORT_EVERY: Duration = Duration::from_secs(5);

/// A session's mode, endpoints and connections at one moment.
#[derive(Clone, Debug, Default, PartialEq, Eq)]
pub struct Reach {
    /// `peer`, `client` or `router`.
    pub mode: String,
    /// Endpoints it listens on (as bound: `tcp/127.0.0.1:41235`).
    pub listening: Vec<String>,
    /// Endpoints its configuration dials (`connect/endpoints`).
    pub dialling: Vec<String>,
    /// Routers it has a session with (short zenoh ids).
    pub routers: Vec<String>,
    /// Peers it has a session with (short zenoh ids).
    pub peers: Vec<String>,
}

impl Reach {
    /// What `session` reaches now.
    pub fn of(session: &zenoh::Session) -> Self {
        let config = session.config();
        let mode = config.get_typed::<String>("mode").unwrap_or_else(|_| "peer".to_owned());
        let dialling = config
            .get_typed::<serde_json::Value>("connect/endpoints")
            .map(|v| endpoints_for(&v, &mode))
            .unwrap_or_default();
        let info = session.info();
        let short = |z: zenoh::session::ZenohId| {
            let s = z.to_string();
            s.chars().take(8).collect::<String>()
        };
        Self {
            listening: info.locators().wait().iter().map(ToString::to_string).collect(),
            dialling,
            routers: info.routers_zid().wait().map(short).collect(),
            peers: info.peers_zid().wait().map(short).collect(),
            mode,
        }
    }

    /// Whether it has a session with any other node.
    pub fn connected(&self) -> bool {
        !(self.routers.is_empty() && self.peers.is_empty())
    }

    /// What to check when the peer an agent waits for does not show up: which side looks
    /// wrong, from what this session reaches. With `probe`, each dialled endpoint that is not
    /// obviously connected is tried with a plain TCP connection (500 ms at most each), and the
    /// operating system's answer (`Connection refused`, a timeout, `No route to host`) is
    /// quoted: zenoh itself reports such failures only at debug level.
    pub fn hint(&self, probe: bool) -> String {
        let probed = |eps: &[String]| -> String {
            eps.iter()
                .map(|e| if probe { format!("{e} ({})", probe_tcp(e)) } else { e.clone() })
                .collect::<Vec<_>>()
                .join(", ")
        };
        if self.connected() {
            let mut hint = "this session is connected, so the peer is not among the nodes it \
                            reaches: check that it runs with the same --prefix and --robot, and \
                            (through a router) that the router's access control lets it publish"
                .to_owned();
            if probe && !self.dialling.is_empty() {
                hint.push_str(&format!("; dialled: {}", probed(&self.dialling)));
            }
            return hint;
        }
        match (self.dialling.is_empty(), self.listening.is_empty()) {
            (false, _) => format!(
                "nothing answered at {}: check that the peer (or router) listens there and that \
                 this host reaches that address and port",
                probed(&self.dialling)
            ),
            (true, false) => format!(
                "nobody has connected to {}: the peer must dial one of these endpoints with \
                 --connect (check its address and port)",
                self.listening.join(", ")
            ),
            (true, true) => "this session neither listens nor dials: give --listen or \
                             --connect (or a --zenoh-config file that does)"
                .to_owned(),
        }
    }
}

/// Tries a TCP connection to a `tcp/` or `tls/` endpoint: `accepts TCP connections`, or the
/// operating system's error.
fn probe_tcp(endpoint: &str) -> String {
    let Some((proto, rest)) = endpoint.split_once('/') else {
        return "not an endpoint".to_owned();
    };
    if !matches!(proto, "tcp" | "tls") {
        return format!("{proto} not probed");
    }
    let addr = rest.split(['?', '#']).next().unwrap_or(rest);
    let addrs = match std::net::ToSocketAddrs::to_socket_addrs(addr) {
        Ok(a) => a.collect::<Vec<_>>(),
        Err(e) => return format!("cannot resolve {addr}: {e}"),
    };
    let mut last = format!("{addr} resolves to no address");
    for a in addrs {
        match std::net::TcpStream::connect_timeout(&a, Duration::from_millis(500)) {
            Ok(_) => return "accepts TCP connections".to_owned(),
            Err(e) => last = e.to_string(),
        }
    }
    last
}

impl std::fmt::Display for Reach {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let list = |v: &[String]| if v.is_empty() { "nothing".to_owned() } else { v.join(", ") };
        write!(
            f,
            "{} session listening on {}, dialling {}; connected to {} router(s) [{}] and {} peer(s) [{}]",
            self.mode,
            list(&self.listening),
            list(&self.dialling),
            self.routers.len(),
            self.routers.join(", "),
            self.peers.len(),
            self.peers.join(", "),
        )
    }
}

/// `connect/endpoints` as the configuration holds it: a list, or a list per mode; an entry is
/// an endpoint or `{strategy, locators: [...]}`.
fn endpoints_for(value: &serde_json::Value, mode: &str) -> Vec<String> {
    fn flatten(v: &serde_json::Value, out: &mut Vec<String>) {
        match v {
            serde_json::Value::String(s) => out.push(s.clone()),
            serde_json::Value::Array(items) => items.iter().for_each(|i| flatten(i, out)),
            serde_json::Value::Object(map) => {
                if let Some(l) = map.get("locators") {
                    flatten(l, out);
                }
            }
            _ => {}
        }
    }
    let mut out = Vec::new();
    match value {
        serde_json::Value::Object(per_mode) if !per_mode.contains_key("locators") => {
            if let Some(v) = per_mode.get(mode) {
                flatten(v, &mut out);
            }
        }
        other => flatten(other, &mut out),
    }
    out
}

/// A start-up wait that reports what it is missing: once when it starts (info), then every
/// [`WAIT_REPORT_EVERY`] (warn), each time with the session's [`Reach`] and a hint.
#[derive(Debug)]
pub struct StartupWait {
    agent: &'static str,
    robot: String,
    started: Instant,
    next_report: Option<Instant>,
}

impl StartupWait {
    /// A wait of `agent` (`plant`, `controller`, …) for robot `robot`, starting now.
    pub fn new(agent: &'static str, robot: &str) -> Self {
        Self { agent, robot: robot.to_owned(), started: Instant::now(), next_report: None }
    }

    /// How long it has waited.
    pub fn waited(&self) -> Duration {
        self.started.elapsed()
    }

    /// Reports `missing` (e.g. `["a controller (token <prefix>/arm1/alive/controller/*)"]`)
    /// if a report is due. Cheap when none is.
    pub fn report(&mut self, session: &zenoh::Session, missing: &[String]) {
        let now = Instant::now();
        if missing.is_empty() || self.next_report.is_some_and(|t| now < t) {
            return;
        }
        let first = self.next_report.is_none();
        self.next_report = Some(now + WAIT_REPORT_EVERY);
        let reach = Reach::of(session);
        let what = missing.join(" and ");
        if first {
            info!(robot = %self.robot, "{} waiting for {what}; {reach}", self.agent);
        } else {
            warn!(
                robot = %self.robot,
                "{} still waiting for {what} after {:.0?}; {reach}; {}",
                self.agent,
                self.waited(),
                reach.hint(true)
            );
        }
    }

    /// The sentence an error ends with when the wait gives up: what this session reached and
    /// what to check.
    pub fn diagnosis(session: &zenoh::Session) -> String {
        let reach = Reach::of(session);
        format!("{reach}; {}", reach.hint(true))
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn endpoints_are_read_from_lists_per_mode_and_strategies() {
        let v = serde_json::json!(["tcp/a:1", {"strategy": "allOf", "locators": ["tcp/b:2"]}]);
        assert_eq!(endpoints_for(&v, "peer"), ["tcp/a:1", "tcp/b:2"]);
        let v = serde_json::json!({"peer": ["tcp/p:1"], "client": ["tcp/c:1"]});
        assert_eq!(endpoints_for(&v, "client"), ["tcp/c:1"]);
        assert!(endpoints_for(&v, "router").is_empty());
    }

    #[test]
    fn the_hint_blames_the_side_that_looks_wrong() {
        let dialling = Reach { dialling: vec!["tcp/10.0.0.1:7447".into()], ..Reach::default() };
        assert!(dialling.hint(false).contains("nothing answered at tcp/10.0.0.1:7447"));
        let listening = Reach { listening: vec!["tcp/0.0.0.0:7447".into()], ..Reach::default() };
        assert!(listening.hint(false).contains("the peer must dial"));
        assert!(Reach::default().hint(false).contains("neither listens nor dials"));
        let connected = Reach { peers: vec!["1a2b3c4d".into()], ..Reach::default() };
        assert!(connected.hint(false).contains("same --prefix and --robot"));
    }

    #[test]
    fn a_probe_quotes_the_operating_system() {
        let listener = std::net::TcpListener::bind("127.0.0.1:0").unwrap();
        let port = listener.local_addr().unwrap().port();
        assert_eq!(probe_tcp(&format!("tcp/127.0.0.1:{port}")), "accepts TCP connections");
        drop(listener);
        let refused = probe_tcp(&format!("tcp/127.0.0.1:{port}"));
        assert!(refused.contains("refused"), "{refused}");
        assert_eq!(probe_tcp("udp/127.0.0.1:1"), "udp not probed");
    }

    #[test]
    fn a_session_reports_its_endpoints() {
        let mut config = zenoh::Config::default();
        config.insert_json5("listen/endpoints", r#"["tcp/127.0.0.1:0"]"#).unwrap_or_default();
        config.insert_json5("connect/endpoints", r#"["tcp/127.0.0.1:9"]"#).unwrap_or_default();
        config.insert_json5("scouting/multicast/enabled", "false").unwrap_or_default();
        let Ok(session) = zenoh::open(config).wait() else { panic!("cannot open a session") };
        let reach = Reach::of(&session);
        assert_eq!(reach.mode, "peer");
        assert_eq!(reach.dialling, ["tcp/127.0.0.1:9"]);
        assert_eq!(reach.listening.len(), 1, "{reach}");
        assert!(!reach.connected(), "{reach}");
        assert!(reach.to_string().starts_with("peer session listening on tcp/127.0.0.1:"));
    }
}
