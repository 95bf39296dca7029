//! Recordings checked with Rerun's own tools: the `rerun` CLI (`rrd verify`, `rrd optimize`) and
//! the Python reader of `rerun-sdk==0.36.3`, installed here into a virtual environment under the
//! target directory on first use.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may unwrap

mod common;

use std::path::{Path, PathBuf};
use std::process::Command;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::{Arc, OnceLock};
use std::time::{Duration, Instant};

use slidewire::demo::{agent_configs, start_dashboard, start_pair};
use slidewire::scenario::Scenario;
use slidewire_controller::{ControllerKind, ControllerParams};
use slidewire_dashboard::Output;
use slidewire_dashboard::agent::Expected;
use slidewire_protocol::session::SessionOptions;
use slidewire_protocol::{Keys, LoopMode, PROTOCOL_VERSION, PlantTelemetry, decode};

use common::{Agent, temp_dir};

/// The pinned Rerun Python SDK (it ships the `rerun` CLI and the reader).
const RERUN_SDK: &str = "rerun-sdk[datafusion]==0.36.3";

/// The virtual environment's `bin/` directory, created and filled once.
fn python_bin() -> &'static Path {
    static BIN: OnceLock<PathBuf> = OnceLock::new();
    BIN.get_or_init(|| {
        let venv = Path::new(env!("CARGO_TARGET_TMPDIR")).join("rerun-sdk-0.36.3");
        let bin = venv.join("bin");
        let marker = venv.join(".installed");
        if !marker.exists() {
            let ok = Command::new("python3")
                .arg("-m")
                .arg("venv")
                .arg(&venv)
                .status()
                .unwrap()
                .success();
            assert!(ok, "python3 -m venv failed");
            let ok = Command::new(bin.join("python"))
                .args(["-m", "pip", "install", "--quiet", "--disable-pip-version-check", RERUN_SDK])
                .status()
                .unwrap()
                .success();
            assert!(ok, "pip install {RERUN_SDK} failed");
            std::fs::write(&marker, RERUN_SDK).unwrap();
        }
        bin
    })
}

fn rerun_cli(args: &[&str]) -> std::process::Output {
    Command::new(python_bin().join("rerun")).args(args).output().unwrap()
}

/// What `tests/python/check_recording.py` reports about a file.
fn inspect(rrd: &Path, robots: &[&str]) -> serde_json::Value {
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/python/check_recording.py");
    let out = Command::new(python_bin().join("python"))
        .arg(script)
        .arg(rrd)
        .args(robots)
        .output()
        .unwrap();
    assert!(out.status.success(), "reader failed: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1e-12)
}

/// Every entity of a robot that must hold one row per sample, for a lockstep run.
fn documented_entities(robot: &str, adaptive: bool, compensator: bool) -> Vec<String> {
    let mut v: Vec<String> =
        ["q", "q_ref", "qdot", "qdot_ref", "e", "edot", "tau_cmd", "tau_applied"]
            .iter()
            .map(|s| format!("/{robot}/joints/{s}"))
            .collect();
    let mut more = vec![
        "controller/s",
        "controller/eta",
        "controller/compute_time_us",
        "network/delay_us",
        "network/clock_offset_us",
        "arm/links",
        "arm/reference",
    ];
    if adaptive {
        more.push("controller/b_hat");
    }
    if compensator {
        more.extend(["controller/zeta", "controller/tau_sa", "controller/delta_u"]);
    }
    v.extend(more.iter().map(|s| format!("/{robot}/{s}")));
    v
}

#[test]
fn the_demo_recording_passes_rerun_verify_and_holds_every_signal_of_every_sample() {
    let dir = temp_dir("rec-demo");
    let rrd = dir.join("demo.rrd");
    let json = dir.join("demo.json");
    let out = Command::new(env!("CARGO_BIN_EXE_slidewire"))
        .args(["demo", "--controller", "anfsmc-as", "--saturation", "50", "--rrd"])
        .arg(&rrd)
        .arg("--json")
        .arg(&json)
        .env("RUST_LOG", "warn")
        .output()
        .unwrap();
    assert!(out.status.success(), "demo failed: {}", String::from_utf8_lossy(&out.stderr));
    let verify = rerun_cli(&["rrd", "verify", rrd.to_str().unwrap()]);
    assert!(
        verify.status.success(),
        "rerun rrd verify: {}{}",
        String::from_utf8_lossy(&verify.stdout),
        String::from_utf8_lossy(&verify.stderr)
    );

    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    // Zero gaps on loopback, and the accounting is in the JSON.
    let acc = &report["recording"]["accounting"]["arm1"];
    for stream in ["state", "command", "controller_telemetry", "plant_telemetry"] {
        assert_eq!(acc[stream]["received"], 10_000, "{stream}");
        assert_eq!(acc[stream]["gaps"], 0, "{stream}");
    }
    assert_eq!(report["network"]["offline_bit_identical"], true);

    let seen = inspect(&rrd, &["arm1"]);
    for entity in documented_entities("arm1", true, true) {
        let e = &seen["entities"][&entity];
        assert_eq!(e["rows"], 10_000, "{entity}: {e}");
        assert_eq!(e["distinct_samples"], 10_000, "{entity}");
        assert_eq!(
            (e["first_sample"].as_u64(), e["last_sample"].as_u64()),
            (Some(0), Some(9999)),
            "{entity}"
        );
    }
    // The recorded signals reproduce the JSON metrics (IAE from e, ECI and AICE from the
    // applied torque).
    let run = &report["runs"][0];
    let m = &seen["robots"]["arm1"]["metrics"];
    for key in ["iae", "eci", "aice"] {
        for j in 0..2 {
            let (a, b) = (m[key][j].as_f64().unwrap(), run[key][j].as_f64().unwrap());
            assert!(close(a, b), "{key}[{j}]: recording {a} vs report {b}");
        }
    }
    // Run description and events.
    let props = &seen["robots"]["arm1"]["properties"];
    assert_eq!(props["controller"]["controller"], "anfsmc-as", "{props}");
    assert!(
        props["plant"]["scenario_json"].as_str().unwrap().contains("\"torque_limit_nm\":50"),
        "{props}"
    );
    assert_eq!(props["plant"]["protocol_version"], PROTOCOL_VERSION.to_string());
    assert!(
        seen["entities"]["/arm1/events"]["rows"].as_u64().unwrap() >= 2,
        "agents joining are events"
    );
    assert!(seen["entities"]["/dashboard/accounting"]["rows"].as_u64().unwrap() >= 1);
    // The default layout travels in the file, and every series has its name.
    assert!(seen["blueprints"].as_u64().unwrap() >= 1, "no blueprint in the recording");
    assert!(
        seen["static"].as_array().unwrap().iter().any(|e| e == "/arm1/joints/q"),
        "series styles"
    );
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn offline_runs_record_through_the_same_code() {
    let dir = temp_dir("rec-offline");
    let rrd = dir.join("compare.rrd");
    let json = dir.join("compare.json");
    let out = Command::new(env!("CARGO_BIN_EXE_slidewire"))
        .args(["compare", "--duration", "2", "--rrd"])
        .arg(&rrd)
        .arg("--json")
        .arg(&json)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(rerun_cli(&["rrd", "verify", rrd.to_str().unwrap()]).status.success());
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let names: Vec<&str> =
        report["runs"].as_array().unwrap().iter().map(|r| r["name"].as_str().unwrap()).collect();
    let seen = inspect(&rrd, &names);
    for run in report["runs"].as_array().unwrap() {
        let name = run["name"].as_str().unwrap();
        assert_eq!(seen["entities"][format!("/{name}/joints/e")]["rows"], 2000, "{name}");
        let m = &seen["robots"][name]["metrics"];
        for key in ["iae", "eci", "aice"] {
            for j in 0..2 {
                let (a, b) = (m[key][j].as_f64().unwrap(), run[key][j].as_f64().unwrap());
                assert!(close(a, b), "{name} {key}[{j}]: recording {a} vs report {b}");
            }
        }
    }
    // Offline recordings have no network entities; the plant's status is logged on change only.
    assert!(seen["entities"].get("/anfsmc/network/delay_us").is_none());
    assert_eq!(seen["entities"]["/anfsmc/plant/status"]["rows"], 1);
    let _ = std::fs::remove_dir_all(dir);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn two_robots_are_recorded_into_one_file_without_mixing() {
    let dir = temp_dir("rec-two");
    let rrd = dir.join("two.rrd");
    let scenario = Scenario::paper().with_duration(3.0);
    let n = NEXT.fetch_add(1, Ordering::Relaxed);
    let (a, b) = (format!("left-{n}"), format!("right-{n}"));
    let prefix = format!("slidewire-two-{}", std::process::id());
    let mut handles = Vec::new();
    let mut endpoints = Vec::new();
    for (robot, kind) in [(&a, ControllerKind::Anfsmc), (&b, ControllerKind::Sfsmc)] {
        let keys = Keys::new(&prefix, robot).unwrap();
        let (mut plant, mut controller) =
            agent_configs(&scenario, &keys, kind, ControllerParams::default(), LoopMode::Lockstep);
        plant.wait_for_dashboard = true;
        plant.record = true;
        controller.wait_for_dashboard = true;
        let h = start_pair(plant, controller, Arc::new(AtomicBool::new(false))).await.unwrap();
        endpoints.extend(h.plant_endpoints.iter().cloned());
        endpoints.extend(h.controller_endpoints.iter().cloned());
        handles.push(h);
    }
    let dashboard =
        start_dashboard(endpoints, &prefix, Output::File(rrd.clone()), "two robots").await.unwrap();
    let mut outcomes = Vec::new();
    for h in handles {
        outcomes
            .push(tokio::time::timeout(Duration::from_secs(120), h.join()).await.unwrap().unwrap());
    }
    // Every stream of both robots, up to the last sample.
    let all = |robot: &String| Expected {
        robot: robot.clone(),
        state: Some(2999),
        command: Some(2999),
        controller_telemetry: Some(2999),
        plant_telemetry: Some(2999),
    };
    let (recording, _) = dashboard.finish(vec![all(&a), all(&b)]).await.unwrap();
    for robot in [&a, &b] {
        let acc = &recording.accounting[robot.as_str()];
        assert_eq!((acc.state.received, acc.gaps()), (3000, 0), "{robot}");
    }
    assert!(rerun_cli(&["rrd", "verify", rrd.to_str().unwrap()]).status.success());
    let seen = inspect(&rrd, &[&a, &b]);
    for ((robot, kind), outcome) in [(&a, "anfsmc"), (&b, "sfsmc")].into_iter().zip(&outcomes) {
        assert_eq!(seen["robots"][robot.as_str()]["properties"]["controller"]["controller"], kind);
        for entity in documented_entities(robot, kind == "anfsmc", false) {
            assert_eq!(seen["entities"][&entity]["rows"], 3000, "{entity}");
        }
        // Each robot's recorded errors give that robot's own metrics.
        let metrics = slidewire::agents::metrics_of(&outcome.plant.records, &scenario);
        let m = &seen["robots"][robot.as_str()]["metrics"];
        for j in 0..2 {
            assert!(close(m["iae"][j].as_f64().unwrap(), metrics.iae[j]), "{robot} iae[{j}]");
            assert!(close(m["eci"][j].as_f64().unwrap(), metrics.eci[j]), "{robot} eci[{j}]");
        }
    }
    // SFSMC has no adaptive estimates: nothing of ANFSMC's leaked into it.
    assert!(seen["entities"].get(format!("/{b}/controller/b_hat")).is_none());
    let _ = std::fs::remove_dir_all(dir);
}

static NEXT: AtomicU64 = AtomicU64::new(0);

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_dashboard_killed_mid_run_leaves_a_file_readable_up_to_its_last_flush() {
    let dir = temp_dir("rec-kill");
    let rrd = dir.join("killed.rrd");
    let robot = format!("killed-{}", std::process::id());
    let plant = Agent::spawn(&[
        "plant",
        "--robot",
        &robot,
        "--realtime",
        "--timing",
        "hybrid",
        "--duration",
        "60",
        "--wait-for-dashboard",
        "--listen",
        "tcp/127.0.0.1:0",
    ]);
    let plant_ep = plant.endpoint();
    let controller = Agent::spawn(&[
        "controller",
        "--robot",
        &robot,
        "--wait-for-dashboard",
        "--connect",
        &plant_ep,
        "--listen",
        "tcp/127.0.0.1:0",
    ]);
    let controller_ep = controller.endpoint();
    let mut dashboard = Agent::spawn(&[
        "dashboard",
        "--robot",
        &robot,
        "--rrd",
        rrd.to_str().unwrap(),
        "--connect",
        &plant_ep,
        "--connect",
        &controller_ep,
    ]);
    // Watch the plant's progress (readiness by message), kill the dashboard after 3.5 s of run.
    let observer = slidewire::agents::open_session(&SessionOptions::connecting([plant_ep.clone()]))
        .await
        .unwrap();
    let keys = Keys::new("slidewire", &robot).unwrap();
    let telemetry = observer.declare_subscriber(keys.plant_telemetry()).await.unwrap();
    let deadline = Instant::now() + Duration::from_secs(60);
    let killed_at_k = loop {
        let s =
            telemetry.recv_timeout(Duration::from_secs(30)).unwrap().expect("no plant telemetry");
        let t = decode::<PlantTelemetry>(&s.payload().to_bytes()).unwrap();
        if t.k >= 3500 {
            break t.k;
        }
        assert!(Instant::now() < deadline);
    };
    dashboard.kill();
    // Where the plant was when the dashboard died, from the plant's own telemetry (not this
    // thread's clock, which a loaded machine may have descheduled): the first message after
    // the queue is drained was published after the kill, so its k bounds what was recorded.
    while let Ok(Some(_)) = telemetry.try_recv() {}
    let after_kill_k = {
        let s =
            telemetry.recv_timeout(Duration::from_secs(30)).unwrap().expect("no plant telemetry");
        decode::<PlantTelemetry>(&s.payload().to_bytes()).unwrap().k
    };
    // No footer: strict verification fails, the lenient one and the reader work.
    let path = rrd.to_str().unwrap();
    assert!(rerun_cli(&["rrd", "verify", "--check-footers=false", path]).status.success());
    let seen = inspect(&rrd, &[&robot]);
    let q = &seen["entities"][format!("/{robot}/joints/q")];
    let rows = q["rows"].as_u64().unwrap();
    // Flushed at least once a second: at most ~1 s (plus delivery) is lost, and what is there
    // is every sample from the first, without holes. Nothing after the kill: at most the
    // plant's k then (+ 20 samples for telemetry still in flight when it was drained).
    assert!(
        rows + 1500 >= killed_at_k && rows <= after_kill_k + 20,
        "{rows} rows, kill seen at k = {killed_at_k}, first k after it {after_kill_k}"
    );
    assert_eq!(q["first_sample"], 0);
    assert_eq!(q["distinct_samples"].as_u64(), Some(rows), "{q}");
    assert_eq!(q["last_sample"].as_u64(), Some(rows - 1), "holes: {q}");
    // The documented repair gives a file that passes strict verification.
    let fixed = dir.join("fixed.rrd");
    let optimize = rerun_cli(&["rrd", "optimize", path, "-o", fixed.to_str().unwrap()]);
    assert!(optimize.status.success(), "{}", String::from_utf8_lossy(&optimize.stderr));
    assert!(rerun_cli(&["rrd", "verify", fixed.to_str().unwrap()]).status.success());
    drop((plant, controller));
    let _ = observer.close().await;
    let _ = std::fs::remove_dir_all(dir);
}
