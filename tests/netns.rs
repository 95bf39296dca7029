//! Three hosts on one machine: the network namespaces `robot` (10.77.0.1), `compute`
//! (10.77.0.2) and `ops` (10.77.0.3), each with its own network stack and one veth into a
//! bridge that lives in a fourth namespace, so nothing here touches the machine's own network
//! and no packet leaves for another host. Every agent is a separate `slidewire` process started
//! in its host's namespace, talking TCP across the bridge, with the shipped `config/` files
//! unchanged (their addresses are these hosts').
//!
//! Needs root and iproute2: without them each test prints `SKIPPED … needs root` and passes,
//! except in CI, where `.ci/run` sets `SLIDEWIRE_REQUIRE` and a skip fails
//! (`tests/common/needs.rs`). Namespaces and processes are removed when a test ends, passed or
//! failed (a guard's `Drop` runs during the panic's unwinding).

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may unwrap

mod common;

use std::path::{Path, PathBuf};
use std::time::Duration;

use common::hosts::{HOSTS, Hosts};
use common::secure::{secure_config, write_certificates};
use common::{applied_torques, assert_bit_identical, config, offline_torques, temp_dir};
use slidewire_controller::ControllerKind;

fn path(p: &Path) -> &str {
    p.to_str().expect("temporary paths are UTF-8")
}

/// What a lockstep run across hosts must show: the plant's torques are the offline run's bit
/// for bit, the plant measured non-zero delays, and the dashboard recorded every sample of
/// every stream without a gap.
struct Expect<'a> {
    robot: &'a str,
    kind: ControllerKind,
    samples: usize,
    trace: PathBuf,
    json: PathBuf,
}

fn check_plant(e: &Expect<'_>) -> serde_json::Value {
    let torques = applied_torques(&e.trace);
    assert_bit_identical(
        &torques,
        &offline_torques(e.kind, None, e.samples),
        &format!("{} across hosts", e.robot),
    );
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&e.json).unwrap()).unwrap();
    let n = &report["network"];
    let rtt = n["rtt_us"]["p50_us"].as_f64().unwrap();
    assert!(rtt > 0.0, "{}: rtt p50 {rtt} µs", e.robot);
    assert_eq!(
        n["rejected"].as_object().map(|r| r.values().filter_map(|v| v.as_u64()).sum()),
        Some(0u64)
    );
    report
}

fn plant_args<'a>(
    cfg: &'a str,
    robot: &'a str,
    duration: &'a str,
    trace: &'a Path,
    json: &'a Path,
) -> Vec<&'a str> {
    vec![
        "plant",
        "--zenoh-config",
        cfg,
        "--robot",
        robot,
        "--duration",
        duration,
        "--wait-for-dashboard",
        "--trace",
        path(trace),
        "--json",
        path(json),
    ]
}

/// `slidewire controller` with a configuration file, for `robot`, running `kind`.
fn controller_args<'a>(
    cfg: &'a str,
    robot: &'a str,
    kind: &'a str,
    wait_for_dashboard: bool,
) -> Vec<&'a str> {
    let mut args =
        vec!["controller", "--zenoh-config", cfg, "--robot", robot, "--controller", kind];
    if wait_for_dashboard {
        args.push("--wait-for-dashboard");
    }
    args
}

/// Deployment (c): the router in `ops`, two robots' plants in `robot`, their controllers in
/// `compute`, one dashboard in `ops`, all clients of the router (`config/router/`).
#[test]
fn several_robots_through_a_router_across_three_hosts() {
    let Some(hosts) = Hosts::build("r") else { return };
    let dir = temp_dir("netns-router");
    let _router = hosts.spawn(
        "ops",
        &["router", "--zenoh-config", &config("router/router.json5")],
        &dir.join("router.log"),
    );
    let rrd = dir.join("rec.rrd");
    let mut dashboard = hosts.spawn(
        "ops",
        &["dashboard", "--zenoh-config", &config("router/dashboard.json5"), "--rrd", path(&rrd)],
        &dir.join("dashboard.log"),
    );
    let samples = 2000;
    let robots = [("arm1", ControllerKind::Anfsmc), ("arm2", ControllerKind::Sfsmc)];
    let mut plants = Vec::new();
    let mut expects = Vec::new();
    for (robot, kind) in robots {
        let e = Expect {
            robot,
            kind,
            samples,
            trace: dir.join(format!("{robot}.csv")),
            json: dir.join(format!("{robot}.json")),
        };
        let cfg = config("router/plant.json5");
        plants.push(hosts.spawn(
            "robot",
            &plant_args(&cfg, robot, "2", &e.trace, &e.json),
            &dir.join(format!("plant-{robot}.log")),
        ));
        expects.push(e);
    }
    let mut controllers = Vec::new();
    for (robot, kind) in robots {
        controllers.push(hosts.spawn(
            "compute",
            &controller_args(&config("router/controller.json5"), robot, kind.as_str(), true),
            &dir.join(format!("controller-{robot}.log")),
        ));
    }
    for p in &mut plants {
        assert!(p.wait(Duration::from_secs(120)), "a plant failed (logs in {})", dir.display());
    }
    for c in &mut controllers {
        assert!(c.wait(Duration::from_secs(30)), "a controller failed");
    }
    dashboard.interrupt();
    for e in &expects {
        check_plant(e);
        dashboard.assert_recorded(e.robot, samples);
    }
    assert!(dashboard.wait(Duration::from_secs(60)));
    assert!(rrd.exists());
    let _ = std::fs::remove_dir_all(&dir);
}

/// The same router deployment in real time: the loop tracks across hosts and the recording has
/// every sample.
#[test]
fn a_real_time_loop_tracks_across_three_hosts() {
    let Some(hosts) = Hosts::build("t") else { return };
    let dir = temp_dir("netns-realtime");
    let _router = hosts.spawn(
        "ops",
        &["router", "--zenoh-config", &config("router/router.json5")],
        &dir.join("router.log"),
    );
    let rrd = dir.join("rec.rrd");
    let mut dashboard = hosts.spawn(
        "ops",
        &["dashboard", "--zenoh-config", &config("router/dashboard.json5"), "--rrd", path(&rrd)],
        &dir.join("dashboard.log"),
    );
    let (trace, json) = (dir.join("trace.csv"), dir.join("plant.json"));
    let cfg = config("router/plant.json5");
    let mut args = plant_args(&cfg, "arm1", "3", &trace, &json);
    args.extend(["--realtime", "--timing", "hybrid"]);
    let mut plant = hosts.spawn("robot", &args, &dir.join("plant.log"));
    let mut controller = hosts.spawn(
        "compute",
        &controller_args(&config("router/controller.json5"), "arm1", "anfsmc", true),
        &dir.join("controller.log"),
    );
    assert!(plant.wait(Duration::from_secs(120)), "the plant failed (logs in {})", dir.display());
    assert!(controller.wait(Duration::from_secs(30)));
    dashboard.interrupt();
    let report: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(&json).unwrap()).unwrap();
    let run = &report["runs"][0];
    // Tracking: the paper's figure for ANFSMC after 2 s is ~1e-4 rad offline; a real-time
    // loop across a bridge has a command one period late at times, which the bound allows.
    for j in 0..2 {
        let e = run["max_abs_e_after_2s"][j].as_f64().unwrap();
        assert!(e < 5e-3, "joint {}: max |e| after 2 s = {e} rad", j + 1);
    }
    let n = &report["network"];
    assert!(n["rtt_us"]["p50_us"].as_f64().unwrap() > 0.0);
    // Real time drops rather than queues (a late state is worth nothing): on a loaded machine
    // the dashboard's copy may have gaps, which it counts. Every state was recorded or counted.
    let line = dashboard.line_with("arm1/state:", Duration::from_secs(60));
    let fields: Vec<u64> =
        line.split(|c: char| !c.is_ascii_digit()).filter_map(|w| w.parse().ok()).collect();
    assert!(fields.len() >= 3, "{line}");
    assert_eq!(fields[fields.len() - 3] + fields[fields.len() - 2], 3000, "{line}");
    assert_eq!(fields[fields.len() - 1], 0, "out of order: {line}");
    assert!(dashboard.wait(Duration::from_secs(60)));
    let _ = std::fs::remove_dir_all(&dir);
}

/// A lockstep run of ANFSMC with one file per agent (`[plant, controller, dashboard]`), each
/// agent on its host of `on`, checked by [`check_plant`] and [`Agent::assert_recorded`].
fn lockstep_with_files(hosts: &Hosts, tag: &str, files: [String; 3], on: [&str; 3]) {
    let [plant_cfg, controller_cfg, dashboard_cfg] = files;
    let dir = temp_dir(tag);
    let rrd = dir.join("rec.rrd");
    let mut dashboard = hosts.spawn(
        on[2],
        &["dashboard", "--zenoh-config", &dashboard_cfg, "--rrd", path(&rrd)],
        &dir.join("dashboard.log"),
    );
    let e = Expect {
        robot: "arm1",
        kind: ControllerKind::Anfsmc,
        samples: 2000,
        trace: dir.join("trace.csv"),
        json: dir.join("plant.json"),
    };
    let mut plant = hosts.spawn(
        on[0],
        &plant_args(&plant_cfg, "arm1", "2", &e.trace, &e.json),
        &dir.join("plant.log"),
    );
    let mut controller = hosts.spawn(
        on[1],
        &controller_args(&controller_cfg, "arm1", "anfsmc", true),
        &dir.join("controller.log"),
    );
    assert!(plant.wait(Duration::from_secs(120)), "the plant failed (logs in {})", dir.display());
    assert!(controller.wait(Duration::from_secs(30)));
    dashboard.interrupt();
    check_plant(&e);
    dashboard.assert_recorded("arm1", e.samples);
    assert!(dashboard.wait(Duration::from_secs(60)));
    let _ = std::fs::remove_dir_all(&dir);
}

/// Deployment (b): plant and controller on two hosts peer to peer (no router), the dashboard on
/// a third dialling both (`config/two-hosts/`).
#[test]
fn plant_and_controller_peer_to_peer_on_two_hosts() {
    let Some(hosts) = Hosts::build("p") else { return };
    let files = [
        config("two-hosts/plant.json5"),
        config("two-hosts/controller.json5"),
        config("two-hosts/dashboard.json5"),
    ];
    lockstep_with_files(&hosts, "netns-p2p", files, ["robot", "compute", "ops"]);
}

/// Deployment (a): all three agents on one host over its loopback (`config/single-host/`), in
/// a namespace so its fixed ports are free.
#[test]
fn the_single_host_files_run_the_loop() {
    let Some(hosts) = Hosts::build("s") else { return };
    let files = [
        config("single-host/plant.json5"),
        config("single-host/controller.json5"),
        config("single-host/dashboard.json5"),
    ];
    lockstep_with_files(&hosts, "netns-single", files, ["robot", "robot", "robot"]);
}

/// A wrong port across hosts: the controller's start-up says what it waits for, where it
/// dials, and that nothing answers there; it does not blame itself.
#[test]
fn a_wrong_port_is_reported_with_the_endpoint_that_does_not_answer() {
    let Some(hosts) = Hosts::build("w") else { return };
    let dir = temp_dir("netns-wrong-port");
    let cfg = config("two-hosts/plant.json5");
    let (trace, json) = (dir.join("trace.csv"), dir.join("plant.json"));
    let _plant =
        hosts.spawn("robot", &plant_args(&cfg, "arm1", "2", &trace, &json), &dir.join("plant.log"));
    let log = dir.join("controller.log");
    let mut controller = hosts.spawn(
        "compute",
        &[
            "controller",
            "--zenoh-config",
            &config("two-hosts/controller.json5"),
            "--connect",
            "tcp/10.77.0.1:7499",
            "--robot",
            "arm1",
            "--wait-for-plant",
            "6s",
        ],
        &log,
    );
    assert!(
        !controller.wait(Duration::from_secs(60)),
        "the controller found a plant on a wrong port"
    );
    let text = std::fs::read_to_string(&log).unwrap();
    assert!(text.contains("waiting for the plant of robot `arm1`"), "{text}");
    assert!(text.contains("still waiting for the plant"), "{text}");
    assert!(text.contains("nothing answered at tcp/10.77.0.1:7499"), "{text}");
    assert!(text.contains("no plant answered within 6s"), "{text}");
    let _ = std::fs::remove_dir_all(&dir);
}

/// The secure deployment of `config/secure/` across the three hosts: a TLS router with
/// passwords and access control in `ops`, the agents its clients, the dashboard recording. The
/// shipped files are used with only their certificate paths, passwords and router address
/// rewritten (the certificate is made here for 10.77.0.3).
///
/// With the dashboard on, the controller sends its telemetry right after each command, so the
/// next state arrives while it still writes: that is what broke the published zenoh-link-tls
/// 1.10.2 (zenoh issue #2557, a data race in its stream; the session closed 25–2000 samples
/// in, every run). The workspace patches that crate (third_party/zenoh-link-tls); this test
/// is the regression test of the patch.
#[test]
fn the_secure_deployment_runs_across_three_hosts() {
    let Some(hosts) = Hosts::build("x") else { return };
    let dir = temp_dir("netns-secure");
    let router_ip = HOSTS[2].1;
    write_certificates(&dir, &[], router_ip);
    let agents = ["plant", "controller", "dashboard"];
    let passwords = agents.map(|a| (a, format!("{a}-{}", std::process::id())));
    let dictionary: String = passwords.iter().map(|(u, p)| format!("{u}:{p}\n")).collect();
    std::fs::write(dir.join("credentials.txt"), dictionary).unwrap();
    let at_router = |text: String| text.replace("127.0.0.1:7447", &format!("{router_ip}:7447"));
    std::fs::write(dir.join("router.json5"), at_router(secure_config(&dir, "router", None, false)))
        .unwrap();
    for (agent, password) in &passwords {
        let text = at_router(secure_config(&dir, agent, Some(password), false));
        std::fs::write(dir.join(format!("{agent}.json5")), text).unwrap();
    }
    let cfg = |agent: &str| path(&dir.join(format!("{agent}.json5"))).to_owned();
    let _router = hosts.spawn_logging(
        "ops",
        &["router", "--zenoh-config", &cfg("router")],
        &dir.join("router.log"),
        "info",
    );
    let files = [cfg("plant"), cfg("controller"), cfg("dashboard")];
    lockstep_with_files(&hosts, "netns-secure-run", files, ["robot", "compute", "ops"]);
    let _ = std::fs::remove_dir_all(&dir);
}

/// The link emulator between the robot host and the router: the plant dials `slidewire link`
/// on its own host, which relays to the router on `ops` with 5 ms each way. The plant's
/// measured round trip rises by about twice the delay, and the lockstep run stays the offline
/// run bit for bit.
#[test]
fn the_link_emulator_adds_its_delay_across_hosts() {
    let Some(hosts) = Hosts::build("l") else { return };
    let dir = temp_dir("netns-link");
    let _router = hosts.spawn(
        "ops",
        &["router", "--zenoh-config", &config("router/router.json5")],
        &dir.join("router.log"),
    );
    let mut link = hosts.spawn(
        "robot",
        &[
            "link",
            "--listen",
            "tcp/127.0.0.1:7450",
            "--upstream",
            "tcp/10.77.0.3:7447",
            "--delay",
            "5ms",
        ],
        &dir.join("link.log"),
    );
    link.line_with("link listening on", Duration::from_secs(30));
    let median_rtt_us = |tag: &str, via_link: bool| {
        let e = Expect {
            robot: "arm1",
            kind: ControllerKind::Anfsmc,
            samples: 1000,
            trace: dir.join(format!("{tag}.csv")),
            json: dir.join(format!("{tag}.json")),
        };
        let cfg = config("router/plant.json5");
        let mut args = plant_args(&cfg, "arm1", "1", &e.trace, &e.json);
        args.retain(|a| *a != "--wait-for-dashboard");
        if via_link {
            args.extend(["--connect", "tcp/127.0.0.1:7450"]);
        }
        let mut plant = hosts.spawn("robot", &args, &dir.join(format!("plant-{tag}.log")));
        let mut controller = hosts.spawn(
            "compute",
            &controller_args(&config("router/controller.json5"), "arm1", "anfsmc", false),
            &dir.join(format!("controller-{tag}.log")),
        );
        assert!(
            plant.wait(Duration::from_secs(120)),
            "{tag}: the plant failed ({})",
            dir.display()
        );
        assert!(controller.wait(Duration::from_secs(30)));
        check_plant(&e)["network"]["rtt_us"]["p50_us"].as_f64().unwrap()
    };
    let direct = median_rtt_us("direct", false);
    let through = median_rtt_us("link", true);
    let rise_ms = (through - direct) / 1e3;
    println!(
        "round-trip median across hosts: {direct:.0} µs direct, {through:.0} µs through a 5 ms link (+{rise_ms:.2} ms)"
    );
    // Twice the delay. These are the medians of two separate loop runs across hosts, beside the
    // other tests of this binary on two cores: the agents' own wake-ups after each 5 ms idle
    // add to it (CI read 9.91 and 11.57 ms), so only "about 2·D, and not short of it by more
    // than a millisecond" is asserted here; the link's release precision is asserted side by
    // side in `link/tests/relay.rs` (within well under a timer tick).
    assert!((9.0..=18.0).contains(&rise_ms), "rise {rise_ms:.2} ms for 2 × 5 ms");
    link.interrupt();
    let stats = link.line_with("link stats:", Duration::from_secs(30));
    assert!(stats.contains("connections"), "{stats}");
    let _ = std::fs::remove_dir_all(&dir);
}
