//! Recordings checked with Rerun's own tools: the `rerun` CLI (`rrd verify`, `rrd optimize`) and
//! the Python reader of `rerun-sdk==0.36.3`, installed here into a virtual environment under the
//! target directory on first use.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may unwrap

mod common;

use std::process::Command;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::{Duration, Instant};

use slidewire::harness::pair::{agent_configs, start_dashboard, start_pair};
use slidewire::sim::scenario::Scenario;
use slidewire_controller::{ControllerKind, ParamSet, Registry};
use slidewire_dashboard::Output;
use slidewire_dashboard::agent::Expected;
use slidewire_protocol::session::SessionOptions;
use slidewire_protocol::{Keys, LoopMode, PROTOCOL_VERSION, PlantTelemetry, decode};

use common::rerun_sdk::python_bin;
use common::{Agent, inspect, temp_dir};

fn rerun_cli(args: &[&str]) -> std::process::Output {
    Command::new(python_bin().join("rerun")).args(args).output().unwrap()
}

/// Runs `slidewire ARGS --rrd RRD --json JSON`, which must succeed.
fn slidewire_writes(args: &[&str], rrd: &std::path::Path, json: &std::path::Path) {
    let out = Command::new(env!("CARGO_BIN_EXE_slidewire"))
        .args(args)
        .arg("--rrd")
        .arg(rrd)
        .arg("--json")
        .arg(json)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
}

fn close(a: f64, b: f64) -> bool {
    (a - b).abs() <= 1e-9 * a.abs().max(b.abs()).max(1e-12)
}

/// Rows of a phase-plane trajectory are kept at least this many samples apart (the dashboard's
/// `phase::MAX_SKIP`).
const PHASE_MAX_SKIP: u64 = 50;

/// The phase planes of `robot` in a recording of `samples` samples: both trajectories from the
/// first sample to (nearly) the last, decimated; both surfaces on the curve s = 0 of the
/// controller the run description names, through the origin.
fn assert_phase_planes(seen: &serde_json::Value, robot: &str, samples: u64) {
    let props = &seen["robots"][robot]["properties"]["controller"];
    let law = Registry::paper().get(props["controller"].as_str().unwrap()).unwrap();
    let params: toml::Table = toml::from_str(props["parameters_toml"].as_str().unwrap()).unwrap();
    let curve = law.surface(&law.params(Some(&params)).unwrap()).unwrap();
    for j in 1..=2 {
        let t = &seen["entities"][format!("/{robot}/phase/joint{j}/trajectory")];
        let rows = t["rows"].as_u64().unwrap();
        assert!(rows >= samples / PHASE_MAX_SKIP && rows <= samples, "{robot} joint {j}: {t}");
        assert_eq!(t["first_sample"], 0, "{robot} joint {j}: {t}");
        assert!(t["last_sample"].as_u64().unwrap() + PHASE_MAX_SKIP >= samples, "{t}");
        let surface = seen["surfaces"][format!("/{robot}/phase/joint{j}/surface")]
            .as_array()
            .unwrap_or_else(|| panic!("{robot}: no surface for joint {j}"));
        assert!(surface.len() >= 20, "{robot} joint {j}: {} points", surface.len());
        let mut through_origin = false;
        for p in surface {
            let (e, edot) = (p[0].as_f64().unwrap(), p[1].as_f64().unwrap());
            let on = curve.edot_on_surface(j - 1, e);
            // Logged as f32.
            assert!((edot - on).abs() <= 1e-5 * (1.0 + on.abs()), "{robot} {j}: {e} {edot} {on}");
            through_origin |= e == 0.0 && edot == 0.0;
        }
        assert!(through_origin, "{robot} joint {j}: the surface misses the origin");
    }
}

/// A layout of the file frames the arm to ±1.1·(l1 + l2) and the torque views around the
/// actuator limit `limit` (1.2× applied, 3× commanded), and shows the phase planes' history.
fn assert_layout(seen: &serde_json::Value, robot: &str, reach_m: f64, limit: Option<f64>) {
    let layouts = seen["layouts"].as_array().unwrap();
    let framed = layouts.iter().any(|views| {
        let view = |name: &str, origin: &str| {
            views.as_array().unwrap().iter().find(|v| v["name"] == name && v["origin"] == origin)
        };
        let r = reach_m * 1.1;
        let arm = view(&format!("{robot}: arm"), &format!("/{robot}/arm"));
        let bounds = arm.map(|v| v["bounds"].clone()).unwrap_or_default();
        let range = |name: &str| {
            view(name, &format!("/{robot}"))
                .and_then(|v| v["y_range"].as_array().map(|a| a[1].as_f64().unwrap()))
        };
        (bounds[0][1].as_f64().unwrap_or(0.0) - r).abs() < 1e-9
            && (bounds[1][0].as_f64().unwrap_or(0.0) + r).abs() < 1e-9
            && range("applied torque τ (N·m)") == limit.map(|l| l * 1.2)
            && range("commanded torque u (N·m)") == limit.map(|l| l * 3.0)
            && (1..=2).all(|j| {
                view(
                    &format!("{robot}: phase plane (e{j}, ė{j}), s{j} = 0"),
                    &format!("/{robot}/phase/joint{j}"),
                )
                .is_some_and(|v| v["history"] == true)
            })
    });
    assert!(framed, "no layout frames {robot} (reach {reach_m} m, limit {limit:?}): {layouts:?}");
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
    // The arm (the paper's links, 1 m and 0.8 m) and the torques framed, the phase planes.
    assert_layout(&seen, "arm1", 1.8, Some(50.0));
    assert_phase_planes(&seen, "arm1", 10_000);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn offline_runs_record_through_the_same_code() {
    let dir = temp_dir("rec-offline");
    let rrd = dir.join("compare.rrd");
    let json = dir.join("compare.json");
    slidewire_writes(&["compare", "--duration", "2"], &rrd, &json);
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
    // The same views as a networked recording: each run's own surface, and its framing.
    for name in &names {
        assert_phase_planes(&seen, name, 2000);
        let limit = report["runs"].as_array().unwrap().iter().find(|r| r["name"] == *name).unwrap()
            ["saturation"]
            .as_f64();
        assert_layout(&seen, name, 1.8, limit);
    }
    let _ = std::fs::remove_dir_all(dir);
}

/// `python/examples/recording_into_pandas.py` (Rerun 0.36's dataframe API, run with the pinned
/// SDK) reads a run's recording into a table of q, e, s, b̂, τ per sample that is the run: every
/// sample once, in order, its IAE and final b̂ those of the run's `--json`.
#[test]
fn the_python_example_reads_a_recording_into_a_table_of_the_run() {
    let dir = temp_dir("rec-table");
    let (rrd, json, csv) = (dir.join("run.rrd"), dir.join("run.json"), dir.join("table.csv"));
    let args = ["simulate", "-c", "anfsmc-as", "--saturation", "50", "--duration", "2"];
    slidewire_writes(&args, &rrd, &json);
    let example = std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("python/examples/recording_into_pandas.py");
    let out = Command::new(python_bin().join("python"))
        .arg(&example)
        .arg(&rrd)
        .arg("--csv")
        .arg(&csv)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    assert!(String::from_utf8_lossy(&out.stdout).starts_with("2000 samples, 0..1999"));
    let text = std::fs::read_to_string(&csv).unwrap();
    let mut lines = text.lines();
    assert_eq!(
        lines.next().unwrap(),
        "sample,t_s,q1,q2,e1,e2,s1,s2,b_hat0,b_hat1,b_hat2,tau1,tau2"
    );
    let rows: Vec<Vec<f64>> =
        lines.map(|l| l.split(',').map(|v| v.parse().unwrap()).collect()).collect();
    assert_eq!(rows.len(), 2000);
    for (k, row) in rows.iter().enumerate() {
        assert_eq!(row[0], k as f64, "one row per sample, in order");
        assert!(row.iter().all(|v| v.is_finite()), "sample {k}: {row:?}");
        assert!(
            row[11].abs() <= 50.0 && row[12].abs() <= 50.0,
            "sample {k}: τ within the actuator"
        );
    }
    let report: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let run = &report["runs"][0];
    for j in 0..2 {
        let iae = rows.iter().map(|r| r[4 + j].abs()).sum::<f64>() / rows.len() as f64;
        let reported = run["iae"][j].as_f64().unwrap();
        assert!(close(iae, reported), "IAE{}: table {iae} vs report {reported}", j + 1);
    }
    for i in 0..3 {
        assert_eq!(rows[1999][8 + i], run["final_b_hat"][i].as_f64().unwrap(), "b̂{i}");
    }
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
            agent_configs(&scenario, &keys, kind.law(), ParamSet::defaults(), LoopMode::Lockstep);
        plant.wait_for_dashboard = true;
        plant.record = true;
        controller.wait_for_dashboard = true;
        let h = start_pair(plant, controller, Arc::new(AtomicBool::new(false))).await.unwrap();
        endpoints.extend(h.plant_endpoints.iter().cloned());
        endpoints.extend(h.controller_endpoints.iter().cloned());
        handles.push(h);
    }
    let dashboard = start_dashboard(
        endpoints,
        &prefix,
        Output::File(rrd.clone()),
        "two robots",
        &Registry::paper(),
    )
    .await
    .unwrap();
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
        run_end: true,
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
        // Each robot's phase planes carry its own controller's surface.
        assert_phase_planes(&seen, robot, 3000);
        // Each robot's recorded errors give that robot's own metrics.
        let metrics = slidewire::harness::sink::metrics_of(&outcome.plant.records, &scenario);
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

/// An ANFSMC lockstep pair of `duration_s` on its own robot and prefix (named by `tag`), both
/// agents waiting for a dashboard; stopped early when `stop` is set.
struct RecordedPair {
    dir: std::path::PathBuf,
    robot: String,
    prefix: String,
    keys: Keys,
    handle: slidewire::harness::pair::PairHandle,
}

async fn recorded_pair(tag: &str, duration_s: f64, stop: Arc<AtomicBool>) -> RecordedPair {
    let dir = temp_dir(&format!("rec-{tag}"));
    let scenario = Scenario::paper().with_duration(duration_s);
    let robot = format!("{tag}-{}", NEXT.fetch_add(1, Ordering::Relaxed));
    let prefix = format!("slidewire-{tag}-{}", std::process::id());
    let keys = Keys::new(&prefix, &robot).unwrap();
    let (mut plant, mut controller) = agent_configs(
        &scenario,
        &keys,
        ControllerKind::Anfsmc.law(),
        ParamSet::defaults(),
        LoopMode::Lockstep,
    );
    plant.wait_for_dashboard = true;
    controller.wait_for_dashboard = true;
    let handle = start_pair(plant, controller, stop).await.unwrap();
    RecordedPair { dir, robot, prefix, keys, handle }
}

/// A run id in a message is a claim: states of made-up runs, forged into the bus while a real
/// run is recorded, start no new recording. The dashboard holds them, asks the plant, refuses
/// them when the plant's run description names its own run, counts them and notes each in the
/// recording's events; the real run is recorded whole into the one file.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn states_of_a_run_the_plant_does_not_confirm_start_no_new_recording() {
    use slidewire_protocol::{StateSample, encode, fresh_id};
    let RecordedPair { dir, robot, prefix, keys, handle } =
        recorded_pair("forged-run", 2.0, Arc::new(AtomicBool::new(false))).await;
    let rrd = dir.join("forged.rrd");
    // The forger reads the live states through the plant and is connected to by the dashboard.
    let forger = slidewire::harness::session::open_session(&SessionOptions {
        listen: vec!["tcp/127.0.0.1:0".into()],
        connect: handle.plant_endpoints.clone(),
        ..SessionOptions::default()
    })
    .await
    .unwrap();
    let mut endpoints = handle.plant_endpoints.clone();
    endpoints.extend(handle.controller_endpoints.iter().cloned());
    endpoints.extend(slidewire::harness::session::locators(&forger).await);
    let states = forger.declare_subscriber(keys.state()).await.unwrap();
    let publisher = forger.declare_publisher(keys.state()).await.unwrap();
    let dashboard = start_dashboard(
        endpoints,
        &prefix,
        Output::File(rrd.clone()),
        "forged",
        &Registry::paper(),
    )
    .await
    .unwrap();
    let live = common::observer::live_state(&states, 200).await;
    drop(states);
    const FORGED: u64 = 5;
    for _ in 0..FORGED {
        let forged = StateSample { run_id: fresh_id(), ..live.clone() };
        publisher.put(encode(&forged).unwrap()).await.unwrap();
    }
    // States of the live run no run reaches (one at k = u64::MAX wrapped the dashboard's count
    // round and it counted for ever): refused, counted, recorded nowhere.
    const BEYOND: u64 = 2;
    for k in [u64::MAX, slidewire_protocol::sequence::MAX_INDEX + 1] {
        publisher.put(encode(&StateSample { k, ..live.clone() }).unwrap()).await.unwrap();
    }
    let outcome =
        tokio::time::timeout(Duration::from_secs(120), handle.join()).await.unwrap().unwrap();
    assert_eq!(outcome.controller.steps, 2_000);
    let (recording, report) = dashboard
        .finish(vec![Expected {
            robot: robot.clone(),
            state: Some(1999),
            command: Some(1999),
            controller_telemetry: Some(1999),
            plant_telemetry: Some(1999),
            run_end: true,
        }])
        .await
        .unwrap();
    assert!(report.earlier_recordings.is_empty(), "a forged run id started a new recording");
    assert_eq!(report.unconfirmed_run_messages, FORGED, "every forged state refused and counted");
    assert_eq!(report.malformed, BEYOND, "{report:?}");
    let acc = &recording.accounting[robot.as_str()];
    assert_eq!((acc.state.received, acc.gaps()), (2000, 0));
    assert!(rerun_cli(&["rrd", "verify", rrd.to_str().unwrap()]).status.success());
    let seen = inspect(&rrd, &[&robot]);
    assert_eq!(seen["entities"][format!("/{robot}/joints/q")]["rows"], 2000);
    let events = seen["robots"][robot.as_str()]["events"].as_array().unwrap();
    let refusals =
        events.iter().filter(|e| e.as_str().unwrap().contains("refused 1 message")).count();
    assert_eq!(refusals as u64, FORGED, "each forged run noted in the recording: {events:?}");
    // Asked whenever an agent appears, and answered over every route of this peer-to-peer bus,
    // each agent is still introduced once.
    for agent in ["plant joined", "controller joined"] {
        let n = events.iter().filter(|e| e.as_str().unwrap().starts_with(agent)).count();
        assert_eq!(n, 1, "{agent}: {events:?}");
    }
    let _ = forger.close().await;
    let _ = std::fs::remove_dir_all(dir);
}

/// A run stopped early (Ctrl-C) has no missing tail: the plant ends its telemetry with its
/// run's end, and the dashboard counts each of the plant's streams up to where the plant says
/// it ended, not to the run's described length (it counted the 8 000 unrun samples of each as
/// gaps), and notes the end in the recording's events.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_run_stopped_early_is_recorded_without_a_missing_tail() {
    let stop = Arc::new(AtomicBool::new(false));
    let RecordedPair { dir, robot, prefix, keys, handle } =
        recorded_pair("stopped", 10.0, stop.clone()).await;
    let rrd = dir.join("stopped.rrd");
    let mut endpoints = handle.plant_endpoints.clone();
    endpoints.extend(handle.controller_endpoints.iter().cloned());
    let dashboard = start_dashboard(
        endpoints,
        &prefix,
        Output::File(rrd.clone()),
        "stopped",
        &Registry::paper(),
    )
    .await
    .unwrap();
    // Stop the plant (as its Ctrl-C does) once its own telemetry passed k = 2000.
    let observer = slidewire::harness::session::open_session(&SessionOptions::connecting(
        handle.plant_endpoints.clone(),
    ))
    .await
    .unwrap();
    let telemetry = observer.declare_subscriber(keys.plant_telemetry()).await.unwrap();
    loop {
        let s =
            telemetry.recv_timeout(Duration::from_secs(30)).unwrap().expect("no plant telemetry");
        if decode::<PlantTelemetry>(&s.payload().to_bytes()).is_ok_and(|t| t.k >= 2000) {
            break;
        }
    }
    stop.store(true, Ordering::Relaxed);
    let outcome =
        tokio::time::timeout(Duration::from_secs(120), handle.join()).await.unwrap().unwrap();
    let net = &outcome.plant.network;
    assert!(outcome.plant.interrupted);
    let samples = net.samples_run;
    assert!((2000..10_000).contains(&samples), "stopped at {samples}");
    let states = net.last_state_k.unwrap() + 1;
    let (recording, report) = dashboard
        .finish(vec![Expected {
            robot: robot.clone(),
            state: net.last_state_k,
            plant_telemetry: Some(samples - 1),
            run_end: true,
            ..Expected::default()
        }])
        .await
        .unwrap();
    let acc = &recording.accounting[robot.as_str()];
    assert_eq!(acc.run_samples, Some(10_000));
    assert_eq!(
        acc.run_end,
        Some(slidewire_dashboard::recorder::RunEndCounts {
            states,
            samples,
            reason: slidewire_protocol::EndReason::Interrupted
        })
    );
    assert_eq!((acc.state.received, acc.state.gaps), (states, 0), "{report:?}");
    assert_eq!((acc.plant_telemetry.received, acc.plant_telemetry.gaps), (samples, 0));
    assert_eq!(acc.gaps(), 0, "{acc:?}");
    assert_eq!(report.malformed, 0);
    let seen = inspect(&rrd, &[&robot]);
    let events = seen["robots"][robot.as_str()]["events"].as_array().unwrap();
    let said = format!("the plant's run interrupted after {samples} of 10000 samples");
    assert!(events.iter().any(|e| e.as_str().unwrap().starts_with(&said)), "{said}: {events:?}");
    let _ = observer.close().await;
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
    let observer =
        slidewire::harness::session::open_session(&SessionOptions::connecting([plant_ep.clone()]))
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

/// The software Vulkan driver the headless viewer renders with (Debian: `mesa-vulkan-drivers`,
/// lavapipe).
fn has_software_vulkan() -> bool {
    std::fs::read_dir("/usr/share/vulkan/icd.d").is_ok_and(|d| {
        d.filter_map(Result::ok).any(|f| f.file_name().to_string_lossy().starts_with("lvp_icd"))
    })
}

/// The real Rerun viewer of `rerun-sdk==0.36.3`, headless on software Vulkan, renders a short
/// demo recording: its screenshot shows the arm whole inside its view, both phase planes with
/// their trajectory and surface, and the torque plots spread over their height after the first
/// samples' spike (not flattened by it).
#[test]
fn the_demo_recording_renders_framed_in_the_rerun_viewer() {
    if !common::needs::needs(
        "the viewer screenshot test",
        common::needs::Piece::Vulkan,
        has_software_vulkan(),
    ) {
        return;
    }
    let dir = temp_dir("rec-viewer");
    let rrd = dir.join("demo.rrd");
    let png = dir.join("demo.png");
    // Two seconds: the viewer takes its screenshot a few frames after start, before a longer
    // file has finished loading.
    let out = Command::new(env!("CARGO_BIN_EXE_slidewire"))
        .args(["demo", "--controller", "anfsmc-as", "--saturation", "50", "--duration", "2"])
        .arg("--rrd")
        .arg(&rrd)
        .env("RUST_LOG", "warn")
        .output()
        .unwrap();
    assert!(out.status.success(), "demo failed: {}", String::from_utf8_lossy(&out.stderr));
    let started = Instant::now();
    let mut viewer = Command::new(python_bin().join("rerun"))
        .arg(&rrd)
        .args(["--new", "--bind", "127.0.0.1", "--headless", "--renderer", "vulkan"])
        .args(["--window-size", "1600x900", "--screenshot-to"])
        .arg(&png)
        // No analytics (CI), no notifications over the views (warnings are toasts), no state
        // or configuration from the user's home.
        .env("CI", "1")
        .env("RUST_LOG", "error")
        .env("HOME", &dir)
        .env("XDG_RUNTIME_DIR", &dir)
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    let status = loop {
        if let Some(status) = viewer.try_wait().unwrap() {
            break status;
        }
        if started.elapsed() > Duration::from_secs(300) {
            let _ = viewer.kill();
            panic!("the viewer took over 300 s to take its screenshot");
        }
        std::thread::sleep(Duration::from_millis(100));
    };
    let output = viewer.wait_with_output().unwrap();
    assert!(
        status.success() && png.exists(),
        "rerun --headless --screenshot-to failed ({status}): {}{}",
        String::from_utf8_lossy(&output.stdout),
        String::from_utf8_lossy(&output.stderr)
    );
    eprintln!("screenshot in {:.1} s", started.elapsed().as_secs_f64());

    // Regions of the layout (fractions of the window; the top row: arm, phase planes; the
    // grid's first row: tracking, errors, applied, commanded torque, s), inside their views.
    const BLUE: [u8; 3] = [31, 119, 180];
    const ORANGE: [u8; 3] = [255, 127, 14];
    let regions = serde_json::json!({
        "arm": {"box": [0.02, 0.12, 0.31, 0.43], "colors": {"arm": [255, 160, 40]}},
        "phase1": {"box": [0.35, 0.12, 0.65, 0.43],
                   "colors": {"trajectory": BLUE, "surface": [220, 220, 220]}},
        "phase2": {"box": [0.68, 0.12, 0.98, 0.43],
                   "colors": {"trajectory": ORANGE, "surface": [220, 220, 220]}},
        "tracking": {"box": [0.01, 0.50, 0.19, 0.68], "colors": {"q1": BLUE, "q2": ORANGE}},
        // The later part of each torque view: after the first samples' spike.
        "applied": {"box": [0.50, 0.50, 0.59, 0.68], "colors": {"j1": BLUE, "j2": ORANGE}},
        "commanded": {"box": [0.70, 0.50, 0.79, 0.68],
                      "colors": {"j1": [44, 160, 44], "j2": [214, 39, 40]}},
    });
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/python/check_screenshot.py");
    let out = Command::new(python_bin().join("python"))
        .arg(script)
        .arg(&png)
        .arg(regions.to_string())
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let shot: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    let region = |name: &str| &shot["regions"][name];
    let pixels =
        |name: &str, color: &str| region(name)["colors"][color]["pixels"].as_u64().unwrap();
    let bbox = |name: &str, color: &str| -> Vec<f64> {
        let b = &region(name)["colors"][color]["bbox"];
        b.as_array()
            .unwrap_or_else(|| panic!("{name}: no {color} pixels: {shot}"))
            .iter()
            .map(|v| v.as_f64().unwrap())
            .collect()
    };
    for name in ["arm", "phase1", "phase2", "tracking", "applied", "commanded"] {
        let r = region(name);
        assert!(
            r["background"] != serde_json::json!([255, 255, 255])
                && r["foreground"].as_u64().unwrap() * 500 > r["pixels"].as_u64().unwrap(),
            "{name} is blank: {r}"
        );
    }
    // The arm is drawn, whole: it touches no edge of its region.
    assert!(pixels("arm", "arm") > 500, "{shot}");
    let b = bbox("arm", "arm");
    assert!(b[0] > 0.02 && b[1] > 0.02 && b[2] < 0.98 && b[3] < 0.98, "arm cut off: {b:?}");
    // Both phase planes: a trajectory and a surface.
    for name in ["phase1", "phase2"] {
        assert!(pixels(name, "trajectory") > 500, "{name}: {shot}");
        assert!(pixels(name, "surface") > 200, "{name}: {shot}");
    }
    // Tracking and both torque views show both joints, spread over their height.
    for name in ["tracking", "applied", "commanded"] {
        let colors: Vec<String> =
            region(name)["colors"].as_object().unwrap().keys().cloned().collect();
        for c in &colors {
            assert!(pixels(name, c) > 200, "{name} {c}: {shot}");
        }
        let spread = colors
            .iter()
            .map(|c| {
                let b = bbox(name, c);
                b[3] - b[1]
            })
            .fold(0.0, f64::max);
        // Flattened by the first samples' ±1 000 N·m (the old automatic range), the later
        // commands of a few tens of N·m spread over a few percent of the height; around the
        // limit, over a quarter or more (the screenshot may come before the whole file loaded,
        // so the region's time span varies).
        assert!(spread > 0.15, "{name} is flattened: {spread}: {shot}");
    }
    let _ = std::fs::remove_dir_all(dir);
}
