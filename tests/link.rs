//! The link emulator (`slidewire link`) under a real Zenoh loop: the loop through it sees the
//! delay in its round trip and stays bit-identical to the offline loop; the command refuses bad
//! values. (The relay alone is tested in `link/tests/relay.rs`.)

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may unwrap

mod common;

use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use common::{Agent, applied_torques, assert_bit_identical, offline_torques, temp_dir};
use slidewire_controller::ControllerKind;

static NEXT: AtomicU64 = AtomicU64::new(0);

/// One lockstep run of `samples` periods, the controller listening, the plant connecting to
/// `through(controller endpoint)`; returns the plant's round-trip median (µs) and its torques.
fn lockstep_run(
    tag: &str,
    samples: u64,
    through: impl FnOnce(&str) -> String,
) -> (f64, Vec<[f64; 2]>) {
    let dir = temp_dir(tag);
    let robot = format!("{tag}-{}-{}", std::process::id(), NEXT.fetch_add(1, Ordering::Relaxed));
    let (trace, json) = (dir.join("trace.csv"), dir.join("plant.json"));
    let controller = Agent::spawn(&[
        "controller",
        "--robot",
        &robot,
        "-c",
        "anfsmc",
        "--listen",
        "tcp/127.0.0.1:0",
    ]);
    let endpoint = through(&controller.endpoint());
    let duration = (samples as f64 * 1e-3).to_string();
    let mut plant = Agent::spawn(&[
        "plant",
        "--robot",
        &robot,
        "--duration",
        &duration,
        "--connect",
        &endpoint,
        "--trace",
        &trace.to_string_lossy(),
        "--json",
        &json.to_string_lossy(),
    ]);
    assert!(plant.wait(Duration::from_secs(120)), "{tag}: the plant failed");
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let rtt = &v["network"]["rtt_us"];
    println!("{tag}: round trip (µs) {rtt}");
    assert!(rtt["count"].as_u64().unwrap() >= samples * 9 / 10, "{tag}: {rtt}");
    let torques = applied_torques(&trace);
    let _ = std::fs::remove_dir_all(dir);
    (rtt["p50_us"].as_f64().unwrap(), torques)
}

#[test]
fn a_zenoh_loop_through_the_link_sees_twice_the_delay_and_stays_bit_identical() {
    const SAMPLES: u64 = 1000;
    const DELAY_MS: f64 = 5.0;
    let offline = offline_torques(ControllerKind::Anfsmc, None, SAMPLES as usize);
    let (direct, torques) = lockstep_run("link-direct", SAMPLES, str::to_owned);
    assert_bit_identical(&torques, &offline, "direct");
    let mut link = None;
    let (through, torques) = lockstep_run("link-5ms", SAMPLES, |controller| {
        let agent = Agent::spawn_logging(
            &["link", "--listen", "tcp/127.0.0.1:0", "--upstream", controller, "--delay", "5ms"],
            "warn",
            None,
        );
        let endpoint = agent.endpoint();
        link = Some(agent);
        endpoint
    });
    assert_bit_identical(&torques, &offline, "through the link");
    let rise_ms = (through - direct) / 1e3;
    println!(
        "round-trip median: {direct:.0} µs direct, {through:.0} µs through the link (+{rise_ms:.2} ms)"
    );
    // Each state and each command waits at least the delay: the median round trip is at least
    // twice it. At most 2 × delay + 10 ms: a tick of tokio's timer each way and the scheduling
    // of a loaded machine.
    assert!(through >= 2.0 * DELAY_MS * 1e3, "median {through} µs below 2 × {DELAY_MS} ms");
    assert!(rise_ms <= 2.0 * DELAY_MS + 10.0, "round trip rose by {rise_ms} ms");
    let mut link = link.unwrap();
    link.interrupt();
    let stats = link.line_with("link stats:", Duration::from_secs(30));
    assert!(link.wait(Duration::from_secs(30)), "the link exits cleanly on SIGINT");
    println!("{stats}");
    assert!(stats.contains(" connections (") && !stats.contains(": 0 connections"), "{stats}");
}

#[test]
fn the_command_refuses_bad_values_with_what_to_write_instead() {
    for (flag, value, hint) in [
        ("--rate", "10mbps", "10mbit"),
        ("--delay", "5", "give a time with a unit"),
        ("--stall", "0.1", "PROBABILITY:DURATION"),
        ("--up-stall", "2:10ms", "not in [0, 1]"),
        ("--listen", "udp/127.0.0.1:0", "the link relays TCP"),
    ] {
        let mut args = vec!["link", "--upstream", "tcp/127.0.0.1:9", flag, value];
        if flag != "--listen" {
            args.extend(["--listen", "tcp/127.0.0.1:0"]);
        }
        let out = std::process::Command::new(env!("CARGO_BIN_EXE_slidewire"))
            .args(&args)
            .output()
            .unwrap();
        let stderr = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success(), "{flag} {value} was accepted");
        assert!(stderr.contains(hint), "{flag} {value}: {stderr}");
    }
}
