//! The secure deployment of `config/secure/` with real processes: a TLS router with
//! user/password authentication and access control, plant and controller as clients, and an
//! intruder. The shipped configuration files are used as they are, with only their paths,
//! passwords and port rewritten to this test's own (certificates are generated here, with rcgen:
//! no private key is committed).

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may unwrap

mod common;

use std::path::{Path, PathBuf};
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use common::forger::NAIVE_EVERY;
use common::secure::{secure_config, write_certificates};
use common::{
    Agent, applied_torques, assert_bit_identical, forged_answer, free_port, naive_answer,
    offline_torques, temp_dir,
};
use slidewire_controller::ControllerKind;
use slidewire_protocol::{Command, Keys, StateSample, decode, encode, fresh_id, id_hex};

static NEXT: AtomicU64 = AtomicU64::new(0);

/// Log filter of the router: zenoh's access control logs every decision at trace level.
const ROUTER_LOG: &str = "warn,zenoh::net::routing::interceptor::access_control=trace";

/// The secure setup of one test: certificates, credentials, the shipped configurations
/// rewritten for this directory, and the router process.
struct Secure {
    dir: PathBuf,
    router: Agent,
    router_log: PathBuf,
    port: String,
    passwords: [(String, String); 3],
}

const AGENTS: [&str; 3] = ["plant", "controller", "dashboard"];

/// Which router runs the secure configuration.
enum Router<'a> {
    /// `slidewire router`.
    Slidewire,
    /// `zenohd -c` (1.10.2), this binary.
    Zenohd(&'a Path),
}

impl Secure {
    fn start(tag: &str, mtls: bool) -> Self {
        Self::start_with(tag, mtls, &Router::Slidewire)
    }

    fn start_with(tag: &str, mtls: bool, which: &Router<'_>) -> Self {
        let dir = temp_dir(&format!("secure-{tag}"));
        write_certificates(&dir, if mtls { &AGENTS } else { &[] }, "127.0.0.1");
        let passwords = AGENTS.map(|a| (a.to_owned(), id_hex(fresh_id())));
        let dictionary: String = passwords.iter().map(|(u, p)| format!("{u}:{p}\n")).collect();
        std::fs::write(dir.join("credentials.txt"), dictionary).unwrap();
        // `slidewire router` says where it listens (port 0: the system picks); zenohd does not
        // print it, so it gets a free port.
        let listen_port = match which {
            Router::Slidewire => 0,
            Router::Zenohd(_) => free_port(),
        };
        let mut router = secure_config(&dir, "router", None, mtls)
            .replace("127.0.0.1:7447", &format!("127.0.0.1:{listen_port}"));
        if mtls {
            router = router.replace("enable_mtls: false", "enable_mtls: true");
        }
        std::fs::write(dir.join("router.json5"), router).unwrap();
        let router_log = dir.join("router.log");
        let config = dir.join("router.json5");
        let (router, port) = match which {
            Router::Slidewire => {
                let router = Agent::spawn_logging(
                    &["router", "--zenoh-config", config.to_str().unwrap()],
                    ROUTER_LOG,
                    Some(&router_log),
                );
                let endpoint = router.endpoint();
                assert!(endpoint.starts_with("tls/127.0.0.1:"), "{endpoint}");
                let port = endpoint.rsplit_once(':').unwrap().1.to_owned();
                (router, port)
            }
            Router::Zenohd(zenohd) => {
                let router = Agent::spawn_program(
                    zenohd,
                    &["-c", config.to_str().unwrap()],
                    ROUTER_LOG,
                    Some(&router_log),
                );
                // Ready when its port accepts connections (bounded wait).
                let deadline = Instant::now() + Duration::from_secs(30);
                while std::net::TcpStream::connect(("127.0.0.1", listen_port)).is_err() {
                    assert!(Instant::now() < deadline, "zenohd never listened on {listen_port}");
                    std::thread::sleep(Duration::from_millis(20));
                }
                (router, listen_port.to_string())
            }
        };
        let s = Self { dir, router, router_log, port, passwords };
        for (i, agent) in AGENTS.iter().enumerate() {
            let text = secure_config(&s.dir, agent, Some(&s.passwords[i].1), mtls)
                .replace("127.0.0.1:7447", &format!("127.0.0.1:{}", s.port));
            std::fs::write(s.dir.join(format!("{agent}.json5")), text).unwrap();
        }
        s
    }

    fn path(&self, agent: &str) -> String {
        self.dir.join(format!("{agent}.json5")).display().to_string()
    }

    /// A zenoh session of this test process from an agent's configuration, edited by `edit`.
    async fn session_as(
        &self,
        agent: &str,
        edit: impl FnOnce(&mut zenoh::Config),
    ) -> zenoh::Result<zenoh::Session> {
        let mut config = zenoh::Config::from_file(self.path(agent)).unwrap();
        // Try once: a refused login fails at once instead of retrying for 10 s.
        config.insert_json5("connect/timeout_ms", "0").unwrap();
        edit(&mut config);
        zenoh::open(config).await
    }

    /// Lines of the router's log that say a put on `key` was refused.
    /// The router's own WARN lines (src/refusals.rs, shown at the default level) that contain
    /// every one of `words`.
    fn warnings(&self, words: &[&str]) -> Vec<String> {
        let log = std::fs::read_to_string(&self.router_log).unwrap_or_default();
        log.lines()
            .filter(|l| l.contains("WARN") && l.contains("slidewire::router"))
            .filter(|l| words.iter().all(|w| l.contains(w)))
            .map(str::to_owned)
            .collect()
    }

    fn refused_puts(&self, key: &str) -> usize {
        let log = std::fs::read_to_string(&self.router_log).unwrap_or_default();
        log.lines()
            .filter(|l| l.contains("is unauthorized to Put (ingress)") && l.contains(key))
            .count()
    }
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn the_secure_setup_runs_the_loop_and_no_intruder_command_is_ever_applied() {
    let secure = Secure::start(&format!("loop-{}", NEXT.fetch_add(1, Ordering::Relaxed)), false);
    let robot = format!("secure{}", std::process::id());
    let keys = Keys::new("slidewire", &robot).unwrap();

    // No credentials: the router refuses the session.
    let anonymous = secure
        .session_as("dashboard", |c| {
            c.insert_json5("transport/auth/usrpwd", "{}").unwrap();
        })
        .await;
    assert!(anonymous.is_err(), "a session without credentials connected");
    // A wrong password: refused too.
    let wrong = secure
        .session_as("dashboard", |c| {
            c.insert_json5("transport/auth/usrpwd/password", "\"guess\"").unwrap();
        })
        .await;
    assert!(wrong.is_err(), "a session with a wrong password connected");
    // A user the router does not know: refused.
    let stranger = secure
        .session_as("dashboard", |c| {
            c.insert_json5("transport/auth/usrpwd/user", "\"mallory\"").unwrap();
        })
        .await;
    assert!(stranger.is_err(), "a session of an unknown user connected");
    // Plain TCP to the TLS port: no session either.
    let plain = secure
        .session_as("dashboard", |c| {
            c.insert_json5("transport/link/protocols", "[\"tcp\"]").unwrap();
            c.insert_json5("connect/endpoints", &format!("[\"tcp/127.0.0.1:{}\"]", secure.port))
                .unwrap();
        })
        .await;
    assert!(plain.is_err(), "a plain TCP session connected");

    // The loop, through the router, with the dashboard recording: its subscription makes the
    // controller send telemetry after every command, so reads and writes overlap on the TLS
    // links (what the zenoh-link-tls patch of third_party/ is for).
    let samples = 4000usize;
    let rrd = secure.dir.join("rec.rrd");
    let mut dashboard = Agent::spawn(&[
        "dashboard",
        "--zenoh-config",
        &secure.path("dashboard"),
        "--robot",
        &robot,
        "--rrd",
        rrd.to_str().unwrap(),
    ]);
    let trace = secure.dir.join("trace.csv");
    let json = secure.dir.join("plant.json");
    let mut plant = Agent::spawn(&[
        "plant",
        "--zenoh-config",
        &secure.path("plant"),
        "--robot",
        &robot,
        "--duration",
        &(samples as f64 * 1e-3).to_string(),
        "--wait-for-dashboard",
        "--trace",
        trace.to_str().unwrap(),
        "--json",
        json.to_str().unwrap(),
    ]);
    let _controller = Agent::spawn(&[
        "controller",
        "--zenoh-config",
        &secure.path("controller"),
        "--robot",
        &robot,
        "-c",
        "anfsmc",
        "--wait-for-dashboard",
    ]);

    // The intruder: logged in with the dashboard's credentials (it may watch everything), a
    // third process that forges a command for every live state, copying its run, its sample
    // number and the bound controller's id.
    let intruder = secure.session_as("dashboard", |_| {}).await.expect("the dashboard logs in");
    let states = intruder.declare_subscriber(keys.state()).await.unwrap();
    let publisher = intruder.declare_publisher(keys.command()).await.unwrap();
    let mut forged = 0u64;
    let mut bound_seen = 0;
    let deadline = Instant::now() + Duration::from_secs(120);
    while let Ok(Ok(sample)) =
        tokio::time::timeout(Duration::from_secs(5), states.recv_async()).await
    {
        let s: StateSample = decode(&sample.payload().to_bytes()).unwrap();
        bound_seen = bound_seen.max(s.bound_controller);
        let cmd = forged_answer(&s, [40.0, 40.0], 7);
        publisher.put(encode(&cmd).unwrap()).await.unwrap();
        forged += 1;
        // And the naive forger: made-up run and controller ids, every tenth state.
        if s.k.is_multiple_of(NAIVE_EVERY) {
            let naive = naive_answer(&s, [40.0, 40.0]);
            publisher.put(encode(&naive).unwrap()).await.unwrap();
            forged += 1;
        }
        if s.k + 1 == samples as u64 || Instant::now() > deadline {
            break;
        }
    }
    assert!(plant.wait(Duration::from_secs(120)), "the plant failed");
    assert!(forged >= samples as u64 / 2, "the intruder saw the live states: {forged} forged");
    assert_ne!(bound_seen, 0, "the intruder copied a real controller id");

    // Not one forged command reached the plant: it received exactly one command per state
    // (the controller's), refused none, and its torques are the offline run's to the bit.
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let n = &v["network"];
    assert_eq!(n["messages_received"], samples as u64, "{n}");
    assert_eq!(n["messages_rejected"], 0, "{n}");
    assert_eq!(n["controller_bindings"], 1, "{n}");
    let offline = offline_torques(ControllerKind::Anfsmc, None, samples);
    assert_bit_identical(&applied_torques(&trace), &offline, "through the secure router");
    // Every attempt is in the router's log (the last ones may still be on their way to the
    // router when the plant is done: wait for them, 30 s at most).
    let deadline = Instant::now() + Duration::from_secs(30);
    while (secure.refused_puts(&keys.command()) as u64) < forged && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(50));
    }
    let refused = secure.refused_puts(&keys.command());
    println!(
        "intruder: {forged} forged commands sent, {refused} refused puts on {} in the router's log, 0 applied (plant: {} received, {} rejected)",
        keys.command(),
        n["messages_received"],
        n["messages_rejected"]
    );
    let _ = intruder.close().await;
    // The dashboard recorded the whole run: every state, command and telemetry sample.
    dashboard.interrupt();
    dashboard.assert_recorded(&robot, samples);
    assert!(dashboard.wait(Duration::from_secs(60)), "the dashboard failed");
    assert!(
        refused as u64 >= forged,
        "the router logged {refused} refused puts on {} for {forged} attempts",
        keys.command()
    );
    // At the default level too (issue 18 §3): the router's own WARN lines name the login and
    // the key of the refused puts, and the refused logins above.
    let command = keys.command();
    let puts = secure.warnings(&["refused:", "dashboard", "Put (ingress)", &command]);
    assert!(
        !puts.is_empty(),
        "no WARN of the refused puts on {command} naming the dashboard login"
    );
    // The refused login names its user and where it came from (third_party/zenoh-transport).
    let logins = secure.warnings(&[
        "refused a login of user \"dashboard\" from tls/127.0.0.1:",
        "Invalid password",
    ]);
    assert!(!logins.is_empty(), "no WARN of the refused login with a wrong password");
    let strangers = secure
        .warnings(&["refused a login of user \"mallory\" from tls/127.0.0.1:", "Invalid user"]);
    assert!(!strangers.is_empty(), "no WARN of the refused login of an unknown user");
    println!("router: {}\nrouter: {}\nrouter: {}", puts[0], logins[0], strangers[0]);
    drop(secure.router);
    let _ = std::fs::remove_dir_all(&secure.dir);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn mutual_tls_refuses_a_client_without_a_certificate() {
    let secure = Secure::start(&format!("mtls-{}", NEXT.fetch_add(1, Ordering::Relaxed)), true);
    // With its certificate (and its credentials), the dashboard logs in.
    let ok = secure.session_as("dashboard", |_| {}).await;
    assert!(ok.is_ok(), "the dashboard with its certificate was refused: {:?}", ok.err());
    // The right password but no client certificate: refused.
    let no_cert = secure
        .session_as("dashboard", |c| {
            c.insert_json5("transport/link/tls/enable_mtls", "false").unwrap();
        })
        .await;
    assert!(no_cert.is_err(), "a client without a certificate connected under mTLS");
    if let Ok(s) = ok {
        let _ = s.close().await;
    }
    drop(secure.router);
    let _ = std::fs::remove_dir_all(&secure.dir);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn zenohd_works_in_place_of_slidewire_router() {
    let Some(zenohd) = common::needs::on_path("zenohd") else {
        common::needs::needs(
            "zenohd_works_in_place_of_slidewire_router",
            common::needs::Piece::Zenohd,
            false,
        );
        return;
    };
    let version = std::process::Command::new(&zenohd).arg("--version").output().unwrap();
    let version = String::from_utf8_lossy(&version.stdout).into_owned();
    println!("zenohd: {}", version.trim());
    let tag = format!("zenohd-{}", NEXT.fetch_add(1, Ordering::Relaxed));
    let secure = Secure::start_with(&tag, false, &Router::Zenohd(&zenohd));
    let robot = format!("zenohd{}", std::process::id());
    let samples = 2000usize;
    let trace = secure.dir.join("trace.csv");
    let json = secure.dir.join("plant.json");
    let mut plant = Agent::spawn(&[
        "plant",
        "--zenoh-config",
        &secure.path("plant"),
        "--robot",
        &robot,
        "--duration",
        &(samples as f64 * 1e-3).to_string(),
        "--trace",
        trace.to_str().unwrap(),
        "--json",
        json.to_str().unwrap(),
    ]);
    let _controller = Agent::spawn(&[
        "controller",
        "--zenoh-config",
        &secure.path("controller"),
        "--robot",
        &robot,
        "-c",
        "anfsmc",
    ]);
    // Its access control refuses the dashboard's puts, too (the plant would count this garbage
    // as malformed).
    let dashboard = secure.session_as("dashboard", |_| {}).await.expect("the dashboard logs in");
    let keys = Keys::new("slidewire", &robot).unwrap();
    let states = dashboard.declare_subscriber(keys.state()).await.unwrap();
    let first = tokio::time::timeout(Duration::from_secs(60), states.recv_async()).await;
    assert!(matches!(first, Ok(Ok(_))), "the dashboard saw no state through zenohd");
    for _ in 0..100 {
        dashboard.put(keys.command(), vec![0u8; 8]).await.unwrap();
    }
    assert!(plant.wait(Duration::from_secs(120)), "the plant failed through zenohd");
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(v["network"]["messages_received"], samples as u64, "{}", v["network"]);
    assert_eq!(v["network"]["messages_rejected"], 0, "{}", v["network"]);
    let offline = offline_torques(ControllerKind::Anfsmc, None, samples);
    assert_bit_identical(&applied_torques(&trace), &offline, "through zenohd");
    let _ = dashboard.close().await;
    drop(secure.router);
    let _ = std::fs::remove_dir_all(&secure.dir);
}

/// `slidewire secure init --robots A,B`: what it writes runs the loop of robot A through the
/// router with mutual TLS, and keeps every other login off A's keys. Robot B's plant login
/// forges A's states and commands; a client with A's controller password but B's controller
/// certificate forges A's commands; both copy everything from A's live states, which a
/// dashboard login reads for them. The router drops every forgery: the plant receives only
/// its controller's commands, and the torques are the offline run's to the bit.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn secure_init_keeps_every_login_to_its_own_robot() {
    use slidewire_protocol::session::SessionOptions;
    let dir = temp_dir(&format!("secure-init-{}", NEXT.fetch_add(1, Ordering::Relaxed)));
    let out = dir.join("deployment");
    let _ = std::fs::remove_dir_all(&out);
    let (a, b) = (format!("a{}", std::process::id()), format!("b{}", std::process::id()));
    let port = free_port();
    let init = |out: &Path| {
        std::process::Command::new(env!("CARGO_BIN_EXE_slidewire"))
            .args(["secure", "init", "--robots", &format!("{a},{b}"), "--out"])
            .arg(out)
            .args(["--listen", &format!("tls/127.0.0.1:{port}")])
            .output()
            .unwrap()
    };
    let made = init(&out);
    assert!(made.status.success(), "{}", String::from_utf8_lossy(&made.stderr));
    // Nothing is overwritten.
    let again = init(&out);
    assert!(!again.status.success());
    assert!(String::from_utf8_lossy(&again.stderr).contains("nothing is overwritten"));
    // A directory whose parent is missing is told as such (not "it must not exist yet").
    let orphan = init(&out.join("no-such-parent").join("d"));
    assert!(!orphan.status.success());
    assert!(
        String::from_utf8_lossy(&orphan.stderr).contains("its parent directory does not exist"),
        "{}",
        String::from_utf8_lossy(&orphan.stderr)
    );
    // Every secret is its owner's alone.
    #[cfg(unix)]
    {
        use std::os::unix::fs::PermissionsExt as _;
        let mode = |p: &Path| std::fs::metadata(p).unwrap().permissions().mode() & 0o777;
        for d in [out.clone(), out.join(&a), out.join(&b)] {
            assert_eq!(mode(&d), 0o700, "{}", d.display());
            for f in std::fs::read_dir(&d).unwrap().map(|e| e.unwrap().path()) {
                let name = f.file_name().unwrap().to_string_lossy().into_owned();
                if name.ends_with(".key") || name.ends_with(".json5") || name == "credentials.txt" {
                    assert_eq!(mode(&f), 0o600, "{}", f.display());
                }
            }
        }
    }
    let file = |p: &[&str]| p.iter().fold(out.clone(), |d, s| d.join(s)).display().to_string();
    // A's controller password with B's controller certificate.
    let mixed = dir.join("mixed.json5");
    let text = std::fs::read_to_string(file(&[&a, "controller.json5"])).unwrap();
    let stolen = text
        .replace(&file(&[&a, "controller.crt"]), &file(&[&b, "controller.crt"]))
        .replace(&file(&[&a, "controller.key"]), &file(&[&b, "controller.key"]));
    assert_ne!(stolen, text);
    std::fs::write(&mixed, stolen).unwrap();

    let router_log = dir.join("router.log");
    let router = Agent::spawn_logging(
        &["router", "--zenoh-config", &file(&["router.json5"])],
        ROUTER_LOG,
        Some(&router_log),
    );
    assert_eq!(router.endpoint(), format!("tls/127.0.0.1:{port}"));
    let session = |path: String| async move {
        let options =
            SessionOptions { config_file: Some(path.into()), ..SessionOptions::default() };
        slidewire::harness::session::open_session(&options).await.unwrap()
    };
    let keys = Keys::new("slidewire", &a).unwrap();
    // The watcher (a dashboard login): reads A's states, and counts forgeries that get through.
    let watcher = session(file(&["dashboard.json5"])).await;
    let states = watcher.declare_subscriber(keys.state()).await.unwrap();
    let through = std::sync::Arc::new(AtomicU64::new(0));
    let _commands = {
        let through = through.clone();
        watcher
            .declare_subscriber(keys.command())
            .callback(move |s| {
                if decode::<Command>(&s.payload().to_bytes())
                    .is_ok_and(|c| c.torque_nm == Some([40.0, 40.0]))
                {
                    through.fetch_add(1, Ordering::Relaxed);
                }
            })
            .await
            .unwrap()
    };
    let _token = watcher
        .liveliness()
        .declare_token(slidewire_protocol::keys::dashboard_alive("slidewire", "watcher"))
        .await
        .unwrap();
    let b_plant = session(file(&[&b, "plant.json5"])).await;
    let thief = session(mixed.display().to_string()).await;
    let forged_states = b_plant.declare_publisher(keys.state()).await.unwrap();
    let forgers = [
        b_plant.declare_publisher(keys.command()).await.unwrap(),
        thief.declare_publisher(keys.command()).await.unwrap(),
    ];

    let samples = 3000usize;
    let (trace, json) = (dir.join("trace.csv"), dir.join("plant.json"));
    let auth = file(&[&a, "auth.key"]);
    let mut plant = Agent::spawn(&[
        "plant",
        "--zenoh-config",
        &file(&[&a, "plant.json5"]),
        "--robot",
        &a,
        "--duration",
        &(samples as f64 * 1e-3).to_string(),
        "--wait-for-dashboard",
        "--trace",
        trace.to_str().unwrap(),
        "--json",
        json.to_str().unwrap(),
        "--auth-key",
        &auth,
    ]);
    let controller = Agent::spawn(&[
        "controller",
        "--zenoh-config",
        &file(&[&a, "controller.json5"]),
        "--robot",
        &a,
        "-c",
        "anfsmc",
        "--auth-key",
        &auth,
    ]);
    let mut forged = 0u64;
    while let Ok(Ok(sample)) =
        tokio::time::timeout(Duration::from_secs(10), states.recv_async()).await
    {
        let s: StateSample = decode(&sample.payload().to_bytes()).unwrap();
        let cmd = forged_answer(&s, [40.0, 40.0], 7);
        for p in &forgers {
            p.put(encode(&cmd).unwrap()).await.unwrap();
            forged += 1;
            // And the naive forger's made-up run and controller ids, every tenth state.
            if s.k.is_multiple_of(NAIVE_EVERY) {
                p.put(encode(&naive_answer(&s, [40.0, 40.0])).unwrap()).await.unwrap();
                forged += 1;
            }
        }
        let mut next = StateSample { k: s.k + 1, ..s.clone() };
        next.q_rad[0] += 0.5;
        forged_states.put(encode(&next).unwrap()).await.unwrap();
        if s.k + 1 == samples as u64 {
            break;
        }
    }
    assert!(plant.wait(Duration::from_secs(120)), "the plant failed");
    let summary = controller.line_with("states received", Duration::from_secs(60));
    assert!(forged >= samples as u64, "the forgers saw the live states: {forged} forged");
    // Nothing forged passed the router: the plant received only its controller's commands and
    // refused none, the controller refused no state, and the watcher saw no forged command.
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let n = &v["network"];
    assert_eq!(n["messages_received"], samples as u64, "{n}");
    assert_eq!(n["messages_rejected"], 0, "{n}");
    assert!(summary.contains(&format!("{samples} states received, 0 rejected")), "{summary}");
    assert_eq!(through.load(Ordering::Relaxed), 0, "forged commands reached a subscriber");
    let offline = offline_torques(ControllerKind::Anfsmc, None, samples);
    assert_bit_identical(&applied_torques(&trace), &offline, "secure init's deployment");
    let refused = |key: &str| {
        std::fs::read_to_string(&router_log)
            .unwrap_or_default()
            .lines()
            .filter(|l| l.contains("is unauthorized to Put (ingress)") && l.contains(key))
            .count()
    };
    println!(
        "{forged} forged commands and {samples} forged states from robot {b}'s plant login and from {a}'s controller password with {b}'s certificate: 0 through; the router's log has {} refused puts on {} and {} on {}",
        refused(&keys.command()),
        keys.command(),
        refused(&keys.state()),
        keys.state()
    );
    let _ = (watcher.close().await, b_plant.close().await, thief.close().await);
    drop(router);
    let _ = std::fs::remove_dir_all(&dir);
}
