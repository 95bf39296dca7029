//! Plant and controller as two real `slidewire` processes talking over Zenoh on loopback, as in
//! the README's two-terminal form.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may unwrap

mod common;

use std::collections::BTreeSet;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use common::observer::Observer;
use common::{Agent, applied_torques, assert_bit_identical, offline_torques, temp_dir};

use slidewire_controller::ControllerKind;
use slidewire_protocol::{Keys, PlantTelemetry, WatchdogState};

static NEXT: AtomicU64 = AtomicU64::new(0);

fn robot(tag: &str) -> String {
    format!("{tag}-{}-{}", std::process::id(), NEXT.fetch_add(1, Ordering::Relaxed))
}

/// The shape every `--json` report shares (README, "JSON reports"; `cli_output.rs` checks the
/// other commands against the same keys).
fn check_report_shape(v: &serde_json::Value) {
    let keys = |v: &serde_json::Value| -> BTreeSet<String> {
        v.as_object().expect("an object").keys().cloned().collect()
    };
    let set = |k: &[&str]| -> BTreeSet<String> { k.iter().map(|s| (*s).to_owned()).collect() };
    assert_eq!(keys(v), set(&common::REPORT_KEYS));
    assert_eq!(v["schema"], "slidewire.report/2");
    assert_eq!(keys(&v["scenario"]), set(&common::SCENARIO_KEYS));
    for r in v["runs"].as_array().unwrap() {
        assert_eq!(keys(r), set(&common::RUN_KEYS));
    }
}

#[test]
fn two_processes_in_lockstep_give_exactly_the_offline_torques() {
    let dir = temp_dir("proc-lockstep");
    for (kind, saturation) in
        [(ControllerKind::Anfsmc, None), (ControllerKind::AnfsmcAs, Some(50.0))]
    {
        let robot = robot("procs");
        let trace = dir.join(format!("{robot}.csv"));
        let mut plant_args =
            vec!["plant", "--robot", &robot, "--listen", "tcp/127.0.0.1:0", "--trace"];
        let trace_s = trace.to_string_lossy().into_owned();
        plant_args.push(&trace_s);
        let sat = saturation.map(|s| s.to_string());
        if let Some(s) = &sat {
            plant_args.extend(["--saturation", s]);
        }
        let mut plant = Agent::spawn(&plant_args);
        let endpoint = plant.endpoint();
        let _controller = Agent::spawn(&[
            "controller",
            "--robot",
            &robot,
            "-c",
            kind.as_str(),
            "--connect",
            &endpoint,
        ]);
        assert!(plant.wait(Duration::from_secs(120)), "the plant failed");
        let offline = offline_torques(kind, saturation, 10_000);
        assert_bit_identical(&applied_torques(&trace), &offline, kind.as_str());
    }
    let _ = std::fs::remove_dir_all(dir);
}

/// Deployment (c) through `slidewire router --runtime one-worker`: the router's zenoh runs on
/// one worker (no transmit thread of its own, seen in `/proc`), and a lockstep loop of two
/// client processes through it gives exactly the offline torques.
#[test]
fn a_loop_through_a_one_worker_router_gives_exactly_the_offline_torques() {
    let dir = temp_dir("proc-one-worker-router");
    let mut router =
        Agent::spawn(&["router", "--listen", "tcp/127.0.0.1:0", "--runtime", "one-worker"]);
    let router_ep = router.endpoint();
    let threads: Vec<String> = std::fs::read_dir(format!("/proc/{}/task", router.child.id()))
        .unwrap()
        .filter_map(|t| std::fs::read_to_string(t.ok()?.path().join("comm")).ok())
        .map(|name| name.trim().to_owned())
        .collect();
    assert!(threads.iter().any(|t| t.starts_with("rx-")), "{threads:?}");
    assert!(!threads.iter().any(|t| t.starts_with("tx-")), "a transmit thread: {threads:?}");
    let robot = robot("oneworker");
    let trace = dir.join("trace.csv");
    let trace_s = trace.to_string_lossy().into_owned();
    let client = ["--mode", "client", "--connect", router_ep.as_str()];
    let mut plant_args = vec!["plant", "--robot", &robot, "--trace", &trace_s];
    plant_args.extend(client);
    let mut plant = Agent::spawn(&plant_args);
    let mut controller_args = vec!["controller", "--robot", &robot, "-c", "anfsmc"];
    controller_args.extend(client);
    let _controller = Agent::spawn(&controller_args);
    assert!(plant.wait(Duration::from_secs(120)), "the plant failed");
    let offline = offline_torques(ControllerKind::Anfsmc, None, 10_000);
    assert_bit_identical(&applied_torques(&trace), &offline, "anfsmc through the router");
    router.kill();
    let _ = std::fs::remove_dir_all(dir);
}

/// A real-time plant (hybrid timing, 3 s) of `robots` (`--robot ID` or `--robots IDS`) that
/// listens on a free port and writes its report to `json`.
fn real_time_plant(robots: &[&str], json: &str) -> Agent {
    let mut args = vec!["plant"];
    args.extend_from_slice(robots);
    args.extend([
        "--realtime",
        "--timing",
        "hybrid",
        "--duration",
        "3",
        "--listen",
        "tcp/127.0.0.1:0",
        "--json",
        json,
    ]);
    Agent::spawn(&args)
}

#[test]
fn two_processes_in_real_time_track_and_measure_the_delay() {
    let dir = temp_dir("proc-realtime");
    let robot = robot("rt");
    let json = dir.join("plant.json");
    let json_s = json.to_string_lossy().into_owned();
    let mut plant = real_time_plant(&["--robot", &robot], &json_s);
    let endpoint = plant.endpoint();
    let _controller =
        Agent::spawn(&["controller", "--robot", &robot, "-c", "anfsmc", "--connect", &endpoint]);
    assert!(plant.wait(Duration::from_secs(60)), "the plant failed");
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    check_report_shape(&v);
    assert_eq!(v["command"], "plant");
    assert_eq!(v["interrupted"], false);
    // What the plant cannot know is null; the controller's kind it asked the controller.
    assert!(v["scenario"]["parameters"].is_null() && v["recording"].is_null());
    let runs = v["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 1);
    let m = &runs[0];
    assert_eq!(m["name"], "anfsmc");
    assert_eq!(m["controller"], "anfsmc");
    assert!(m["saturation"].is_null() && m["fixed_time_bounds"].is_null());
    assert_eq!(m["samples"], 3000);
    assert_eq!(v["scenario"]["samples"], 3000);
    // It tracks: bounded error after the transient.
    for j in 0..2 {
        let e = m["max_abs_e_after_2s"][j].as_f64().unwrap();
        assert!(e < 0.02, "joint {j}: max |e| after 2 s = {e}");
    }
    let n = &v["network"];
    assert_eq!(n["mode"], "real_time");
    for key in ["rtt_us", "one_way_state_us", "one_way_cmd_us"] {
        let p50 = n[key]["p50_us"].as_f64().unwrap();
        let p99 = n[key]["p99_us"].as_f64().unwrap();
        assert!(p50 > 0.0 && p99 < 50_000.0, "{key}: p50 {p50} µs, p99 {p99} µs");
    }
    assert!(
        n["rtt_us"]["count"].as_u64().unwrap() > 2500,
        "delay measured on (almost) every loop: {n}"
    );
    let _ = std::fs::remove_dir_all(dir);
}

/// A lab from two processes: one plant serving three robots (`--robots`) and one controller
/// process answering all three. In lockstep every robot's run is the offline run to the bit
/// (its metrics, computed from the plant's samples, equal the offline ones exactly); each robot
/// has its own run, controller and counts in the report.
#[test]
fn one_plant_and_one_controller_process_serve_a_lab_in_lockstep_to_the_bit() {
    let dir = temp_dir("proc-lab-lockstep");
    let tag = robot("lab");
    let ids: Vec<String> = (0..3).map(|i| format!("{tag}-{i}")).collect();
    let list = ids.join(",");
    let json = dir.join("plant.json");
    let json_s = json.to_string_lossy().into_owned();
    let mut plant = Agent::spawn(&[
        "plant",
        "--robots",
        &list,
        "--duration",
        "2",
        "--listen",
        "tcp/127.0.0.1:0",
        "--json",
        &json_s,
    ]);
    let endpoint = plant.endpoint();
    let mut controllers =
        Agent::spawn(&["controller", "--robots", &list, "-c", "anfsmc-as", "--connect", &endpoint]);
    assert!(plant.wait(Duration::from_secs(120)), "the plant failed");
    assert!(controllers.wait(Duration::from_secs(60)), "the controller process failed");
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    check_report_shape(&v);
    assert!(v["network"].is_null() && v["error"].is_null(), "{v}");
    let offline = slidewire::sim::studies::run_offline(
        &slidewire::sim::studies::RunSpec::new(ControllerKind::AnfsmcAs.law(), None),
        &slidewire::sim::scenario::Scenario::paper().with_duration(2.0),
        &slidewire_controller::ParamSet::defaults(),
        0,
        &mut |_| {},
    )
    .unwrap();
    let robots = v["robots"].as_array().expect("one entry per robot");
    assert_eq!(robots.len(), 3);
    let mut controller_ids = BTreeSet::new();
    for (i, r) in robots.iter().enumerate() {
        assert_eq!(r["robot"], ids[i].as_str());
        assert!(r["error"].is_null(), "{r}");
        let n = &r["network"];
        assert_eq!(n["mode"], "lockstep");
        assert_eq!(n["samples_run"], 2000);
        assert_eq!(n["controller_bindings"], 1, "{n}");
        assert_eq!((n["timeouts"].as_u64(), n["messages_rejected"].as_u64()), (Some(0), Some(0)));
        // The lab's one telemetry thread published every robot's every period, in full.
        let t = &n["telemetry"];
        assert_eq!((t["published"].as_u64(), t["dropped"].as_u64()), (Some(2000), Some(0)), "{t}");
        controller_ids.insert(n["bound_controller"].as_str().unwrap().to_owned());
        let run = &v["runs"][r["run"].as_u64().unwrap() as usize];
        assert_eq!(run["controller"], "anfsmc-as");
        for (key, offline) in [("iae", offline.iae), ("eci", offline.eci), ("aice", offline.aice)] {
            let got: Vec<f64> =
                run[key].as_array().unwrap().iter().map(|x| x.as_f64().unwrap()).collect();
            assert_eq!(got, offline.to_vec(), "robot {}: {key}", ids[i]);
        }
    }
    assert_eq!(controller_ids.len(), 3, "each robot has a controller of its own");
    let _ = std::fs::remove_dir_all(dir);
}

/// The same lab in real time: one pacing thread serves the three robots, each tracks, each is
/// measured on its own (delay, deadline misses), and the controller process answers all three.
#[test]
fn one_plant_process_paces_a_lab_in_real_time() {
    let dir = temp_dir("proc-lab-realtime");
    let tag = robot("labrt");
    let ids: Vec<String> = (0..3).map(|i| format!("{tag}-{i}")).collect();
    let list = ids.join(",");
    let json = dir.join("plant.json");
    let json_s = json.to_string_lossy().into_owned();
    let mut plant = real_time_plant(&["--robots", &list], &json_s);
    let endpoint = plant.endpoint();
    let _controllers =
        Agent::spawn(&["controller", "--robots", &list, "-c", "anfsmc", "--connect", &endpoint]);
    assert!(plant.wait(Duration::from_secs(60)), "the plant failed");
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    check_report_shape(&v);
    let robots = v["robots"].as_array().expect("one entry per robot");
    assert_eq!(robots.len(), 3);
    for (i, r) in robots.iter().enumerate() {
        assert_eq!(r["robot"], ids[i].as_str());
        let n = &r["network"];
        assert_eq!(n["mode"], "real_time");
        assert_eq!(n["samples_run"], 3000);
        assert_eq!(n["period_lateness_us"]["count"], 3000, "each period of each robot measured");
        assert!(n["rtt_us"]["count"].as_u64().unwrap() > 2500, "robot {}: {n}", ids[i]);
        let run = &v["runs"][r["run"].as_u64().unwrap() as usize];
        for j in 0..2 {
            let e = run["max_abs_e_after_2s"][j].as_f64().unwrap();
            assert!(e < 0.02, "robot {} joint {j}: max |e| after 2 s = {e}", ids[i]);
        }
    }
    let _ = std::fs::remove_dir_all(dir);
}

/// Each thread of process `pid` as (scheduling policy, real-time priority), from
/// `/proc/PID/task/*/stat` (fields 41 and 40); `None` once the process has gone.
fn thread_classes(pid: u32) -> Option<Vec<(u32, u32)>> {
    let mut classes = Vec::new();
    for task in std::fs::read_dir(format!("/proc/{pid}/task")).ok()? {
        let stat = std::fs::read_to_string(task.ok()?.path().join("stat")).ok()?;
        // The fields after the command's name (which may hold spaces), from field 3.
        let fields: Vec<&str> = stat.rsplit_once(')')?.1.split_whitespace().collect();
        classes.push((fields.get(38)?.parse().ok()?, fields.get(37)?.parse().ok()?));
    }
    Some(classes)
}

/// `--rt-priority`: a real-time plant's pacing thread in `SCHED_FIFO` at N and every other
/// thread of it (zenoh's receive and transmit threads among them) at N − 1, set by the plant's
/// library (`PlantAgentConfig::rt_priority`, so a user's crate gets the same); a controller's
/// every thread at its own N. Seen from outside, in `/proc`, while the loop runs; the loop
/// still tracks.
#[test]
fn rt_priority_puts_every_thread_of_the_loop_in_sched_fifo() {
    let test = "rt_priority_puts_every_thread_of_the_loop_in_sched_fifo";
    if !common::needs::needs(test, common::needs::Piece::Root, common::needs::is_root()) {
        return;
    }
    const FIFO: u32 = 1;
    let dir = temp_dir("proc-rt-priority");
    let robot = robot("rtprio");
    let json = dir.join("plant.json");
    let json_s = json.to_string_lossy().into_owned();
    let mut plant = real_time_plant(&["--robot", &robot, "--rt-priority", "20"], &json_s);
    let endpoint = plant.endpoint();
    let controller = Agent::spawn(&[
        "controller",
        "--robot",
        &robot,
        "-c",
        "anfsmc",
        "--rt-priority",
        "19",
        "--connect",
        &endpoint,
    ]);
    // The plant sets its classes when its loop starts; both are looked at until then (the run
    // lasts 3 s), bounded.
    let deadline = Instant::now() + Duration::from_secs(60);
    let (mut seen_plant, mut seen_controller) = (None, None);
    while seen_plant.is_none() || seen_controller.is_none() {
        assert!(
            Instant::now() < deadline,
            "not every thread in SCHED_FIFO within 60 s: plant {:?}, controller {:?}",
            thread_classes(plant.child.id()),
            thread_classes(controller.child.id())
        );
        let p = thread_classes(plant.child.id()).expect("the plant ended before its loop ran");
        let pacing = p.iter().filter(|&&c| c == (FIFO, 20)).count();
        if pacing >= 1 && p.iter().all(|&c| c == (FIFO, 20) || c == (FIFO, 19)) {
            seen_plant = Some(p);
        }
        let c = thread_classes(controller.child.id()).expect("the controller ended");
        if c.iter().all(|&c| c == (FIFO, 19)) {
            seen_controller = Some(c);
        }
        // A poll's interval, not a synchronisation: the condition decides, the deadline bounds.
        std::thread::sleep(Duration::from_millis(5));
    }
    let p = seen_plant.unwrap();
    assert!(p.iter().filter(|&&c| c == (FIFO, 19)).count() >= 2, "zenoh's threads: {p:?}");
    assert!(seen_controller.unwrap().len() >= 3, "the controller's zenoh threads too");
    assert!(plant.wait(Duration::from_secs(60)), "the plant failed");
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    for j in 0..2 {
        let e = v["runs"][0]["max_abs_e_after_2s"][j].as_f64().unwrap();
        assert!(e < 0.02, "joint {j}: max |e| after 2 s = {e}");
    }
    let _ = std::fs::remove_dir_all(dir);
}

/// A robot named twice is refused before anything starts, with what to fix.
#[test]
fn a_lab_names_each_robot_once() {
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_slidewire"))
        .args(["plant", "--robots", "a,b,a", "--listen", "tcp/127.0.0.1:0"])
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("--robots names `a` twice"), "{err}");
}

/// A real-time plant that ran its whole scenario without ever applying a command did not run
/// the experiment it was asked for: it exits non-zero, and still writes its report (every period
/// counted as safe torque) and its trace.
#[test]
fn a_real_time_plant_that_never_applied_a_command_fails_with_its_record() {
    let dir = temp_dir("proc-nocommand");
    let (json, trace) = (dir.join("plant.json"), dir.join("trace.csv"));
    let (json_s, trace_s) = (json.to_string_lossy(), trace.to_string_lossy());
    let robot = robot("nocmd");
    let mut plant = Agent::spawn(&[
        "plant",
        "--robot",
        &robot,
        "--realtime",
        "--duration",
        "0.3",
        "--wait-for-controller",
        "10ms",
        "--listen",
        "tcp/127.0.0.1:0",
        "--json",
        &json_s,
        "--trace",
        &trace_s,
    ]);
    assert!(!plant.wait(Duration::from_secs(60)), "a run without any command exited 0");
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    check_report_shape(&v);
    let error = v["error"].as_str().unwrap_or_default();
    assert!(error.contains("no controller's command was applied in any of the 300 periods"), "{v}");
    let n = &v["network"];
    assert_eq!(
        (n["samples_run"].as_u64(), n["safe_torque_periods"].as_u64()),
        (Some(300), Some(300))
    );
    assert_eq!(v["runs"][0]["samples"], 300);
    let rows = common::read_trace(&trace);
    assert_eq!(rows.len(), 300);
    assert!(rows.iter().all(|r| r.from_k.is_none()));
    let _ = std::fs::remove_dir_all(dir);
}

/// A trace that cannot be written (a full disk: `/dev/full`) fails the plant, but its report is
/// still written, with every figure of the run and the failure in `error` (before, the failure
/// ended the command before the report, and the run's figures were lost).
#[test]
fn a_trace_the_disk_refuses_fails_the_plant_after_its_report() {
    let dir = temp_dir("proc-fulltrace");
    let json = dir.join("plant.json");
    let json_s = json.to_string_lossy();
    let robot = robot("fulltrace");
    let mut plant = Agent::spawn(&[
        "plant",
        "--robot",
        &robot,
        "--duration",
        "0.5",
        "--listen",
        "tcp/127.0.0.1:0",
        "--json",
        &json_s,
        "--trace",
        "/dev/full",
    ]);
    let endpoint = plant.endpoint();
    let _controller =
        Agent::spawn(&["controller", "--robot", &robot, "-c", "anfsmc", "--connect", &endpoint]);
    assert!(!plant.wait(Duration::from_secs(120)), "a run whose trace was lost exited 0");
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    check_report_shape(&v);
    let error = v["error"].as_str().unwrap_or_default();
    assert!(error.starts_with("writing --trace /dev/full"), "{v}");
    assert_eq!(
        (v["runs"][0]["samples"].as_u64(), v["network"]["samples_run"].as_u64()),
        (Some(500), Some(500))
    );
    assert!(v["runs"][0]["iae"][0].as_f64().is_some_and(f64::is_finite), "{v}");
    let _ = std::fs::remove_dir_all(dir);
}

/// A controller that joins a real-time run at k ≈ 500 has missed nothing before it: its
/// `states_missed` counts the states of the run it should have had since its first one (it
/// reported the whole head as missed before).
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_controller_that_joins_late_has_not_missed_the_states_before_it() {
    let robot = robot("latejoin");
    let mut plant = Agent::spawn(&[
        "plant",
        "--robot",
        &robot,
        "--realtime",
        "--duration",
        "2",
        "--wait-for-controller",
        "10ms",
        "--listen",
        "tcp/127.0.0.1:0",
    ]);
    let endpoint = plant.endpoint();
    let observer = Observer::connect(&endpoint, &Keys::new("slidewire", &robot).unwrap()).await;
    observer.wait_for("k = 500", &|t| t.k >= 500);
    let controller =
        Agent::spawn(&["controller", "--robot", &robot, "-c", "anfsmc", "--connect", &endpoint]);
    assert!(plant.wait(Duration::from_secs(60)), "the plant failed");
    let summary = controller.line_with("states received", Duration::from_secs(60));
    // "controller <id>: N states received, R rejected, M missed, …"
    let count = |what: &str| -> u64 {
        let at = summary.find(what).unwrap_or_else(|| panic!("no `{what}` in {summary}"));
        summary[..at].trim_end().rsplit(' ').next().unwrap().parse().unwrap()
    };
    let (received, missed) = (count(" states received"), count(" missed"));
    assert!(received > 0 && received < 1600, "{summary}");
    assert!(missed < 20, "a late join counted as missed states: {summary}");
    let _ = observer.session.close().await;
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn killing_the_controller_trips_the_watchdog_and_a_new_one_resumes_control() {
    let robot = robot("watchdog");
    let watchdog_ms = 50;
    let mut plant = Agent::spawn(&[
        "plant",
        "--robot",
        &robot,
        "--realtime",
        "--timing",
        "hybrid",
        "--duration",
        "120",
        "--watchdog",
        &format!("{watchdog_ms}ms"),
        "--safe-torque",
        "gravity-hold",
        "--listen",
        "tcp/127.0.0.1:0",
    ]);
    let endpoint = plant.endpoint();
    let obs = Observer::connect(&endpoint, &Keys::new("slidewire", &robot).unwrap()).await;
    let next = || obs.next();
    let wait_for = |what: &str, f: &dyn Fn(&PlantTelemetry) -> bool| obs.wait_for(what, f);
    let mut controller =
        Agent::spawn(&["controller", "--robot", &robot, "-c", "anfsmc", "--connect", &endpoint]);
    let controlled =
        |t: &PlantTelemetry| t.watchdog == WatchdogState::Ok && t.command_from_k.is_some();
    let first = wait_for("control", &controlled);
    // Under control for a while.
    wait_for("steady control", &|t| t.k > first.k + 500 && controlled(t));
    obs.drain();
    controller.kill();
    let killed_at = next();
    let tripped = wait_for("the watchdog", &|t| t.watchdog == WatchdogState::Tripped);
    let trip_after_ms = (tripped.k - killed_at.k) as f64;
    assert!(
        trip_after_ms <= watchdog_ms as f64 + 20.0,
        "tripped {trip_after_ms} ms after the kill (watchdog {watchdog_ms} ms)"
    );
    assert_eq!(tripped.command_from_k, None, "safe torque while tripped");
    assert!(
        tripped.tau_cmd_nm.iter().any(|t| t.abs() > 0.1),
        "gravity hold is not zero: {:?}",
        tripped.tau_cmd_nm
    );
    assert_eq!(tripped.watchdog_trips, 1);
    // A new controller process takes over.
    let _controller =
        Agent::spawn(&["controller", "--robot", &robot, "-c", "anfsmc", "--connect", &endpoint]);
    let resumed = wait_for("control again", &controlled);
    assert!(resumed.k > tripped.k);
    wait_for("steady control again", &|t| t.k > resumed.k + 200 && controlled(t));
    plant.interrupt();
    assert!(plant.wait(Duration::from_secs(30)), "the plant did not stop cleanly on SIGINT");
    let _ = obs.session.close().await;
}

/// The plant's peak resident memory (VmHWM, kB) while `slidewire plant` runs `duration_s` of
/// lockstep against a controller, polled from /proc until the process exits.
fn plant_peak_kb(duration_s: u32) -> u64 {
    let robot = robot("memory");
    let mut plant = Agent::spawn(&[
        "plant",
        "--robot",
        &robot,
        "--duration",
        &duration_s.to_string(),
        "--listen",
        "tcp/127.0.0.1:0",
    ]);
    let endpoint = plant.endpoint();
    let _controller =
        Agent::spawn(&["controller", "--robot", &robot, "-c", "anfsmc", "--connect", &endpoint]);
    let status = format!("/proc/{}/status", plant.child.id());
    let mut peak = 0;
    let deadline = Instant::now() + Duration::from_secs(600);
    while plant.child.try_wait().unwrap().is_none() {
        assert!(Instant::now() < deadline, "the plant did not finish");
        let text = std::fs::read_to_string(&status).unwrap_or_default();
        if let Some(kb) = text
            .lines()
            .find_map(|l| l.strip_prefix("VmHWM:"))
            .and_then(|v| v.trim().trim_end_matches("kB").trim().parse::<u64>().ok())
        {
            peak = peak.max(kb);
        }
        std::thread::sleep(Duration::from_millis(50));
    }
    assert!(plant.wait(Duration::from_secs(5)));
    peak
}

#[test]
fn a_long_run_keeps_no_per_sample_records() {
    // Kept records would be ~100 bytes per sample: 90 000 more samples, ≈ 9 MB more memory.
    // Streamed metrics keep the plant's peak the same whatever the run's length.
    let short = plant_peak_kb(10);
    let long = plant_peak_kb(100);
    println!("plant peak RSS: 10 s run {short} kB, 100 s run {long} kB");
    assert!(long < short + 4_000, "memory grows with the run: {short} kB → {long} kB");
}
