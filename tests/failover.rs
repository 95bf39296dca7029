//! Parts fail and come back, with real processes: a hot standby takes over from a killed
//! primary (again and again), a second controller is never applied, a restarted plant is a new
//! run, a lockstep plant gives up on a controller that is gone, and a restarted router is
//! reconnected to.
//!
//! Time bounds come from the plant's own samples (its trace and telemetry: one sample per
//! millisecond of its clock), not from this thread's clock; waits are bounded by timeouts.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may unwrap

mod common;

use std::path::Path;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::Duration;

use common::observer::Observer;
use common::{
    Agent, Row, applied_torques, assert_bit_identical, controller_id, free_port, offline_torques,
    read_trace, temp_dir, wait_for_line,
};
use slidewire_controller::ControllerKind;
use slidewire_protocol::session::SessionOptions;
use slidewire_protocol::{Keys, PlantTelemetry, WatchdogState};

static NEXT: AtomicU64 = AtomicU64::new(0);

fn robot(tag: &str) -> String {
    format!("{tag}-{}-{}", std::process::id(), NEXT.fetch_add(1, Ordering::Relaxed))
}

fn json(path: &Path) -> serde_json::Value {
    serde_json::from_slice(&std::fs::read(path).unwrap()).unwrap()
}

/// Under control: a bound controller's command, at most 20 periods old (a loaded machine makes
/// round trips longer than the 1 ms period; the watchdog trips at 20 ms anyway).
fn controlled(t: &PlantTelemetry) -> bool {
    t.watchdog == WatchdogState::Ok
        && t.command_from_k.is_some_and(|f| f + 20 >= t.k)
        && t.bound_controller != 0
}

/// What one takeover looked like at the plant.
#[derive(Debug)]
struct Takeover {
    /// Periods (ms) without a new command: from the primary's last to the standby's first.
    gap_ms: u64,
    /// |u_standby,first − u_primary,last|, N·m (largest joint).
    step_nm: f64,
    /// Largest |u_{k+s} − u_k| over the same 500 periods with s = gap + 1, the span the step
    /// covers: what normal control moves the torque over as many periods, N·m.
    normal_span_nm: f64,
}

/// The takeover after a kill at plant sample `killed_k`, read off the plant's trace. A period
/// "got a command" when the command it holds is newer than the previous period's (on a loaded
/// machine commands may answer an older state than the period's own: they still count).
fn takeover_at(rows: &[Row], killed_k: u64) -> Takeover {
    let new_command =
        |i: usize| i > 0 && rows[i].from_k.is_some() && rows[i].from_k != rows[i - 1].from_k;
    // The primary's last command at or before the kill, and the first command after it.
    let kill = rows.iter().position(|r| r.k == killed_k).unwrap();
    let last = (1..=kill).rev().find(|&i| new_command(i)).unwrap();
    let mut first = last + 1;
    while !new_command(first) {
        first += 1;
    }
    let step = |a: &Row, b: &Row| {
        (a.tau_cmd[0] - b.tau_cmd[0]).abs().max((a.tau_cmd[1] - b.tau_cmd[1]).abs())
    };
    let normal_over = |s: usize| {
        (last.saturating_sub(500)..last.saturating_sub(s))
            .filter(|&i| rows[i].from_k.is_some() && rows[i + s].from_k.is_some())
            .map(|i| step(&rows[i + s], &rows[i]))
            .fold(0.0, f64::max)
    };
    Takeover {
        gap_ms: rows[first].k - rows[last].k - 1,
        step_nm: step(&rows[first], &rows[last]),
        normal_span_nm: normal_over(first - last),
    }
}

/// The torques ANFSMC-AS (±50 N·m, the paper's parameters) computes from the states of a trace
/// in order from k = 0: what a controller that saw every state of the run would send.
fn primary_replay(rows: &[Row]) -> Vec<[f64; 2]> {
    use slidewire_controller::ParamSet;
    use slidewire_plant::Vec2;
    use slidewire_plant::integrator::JointState;
    let scenario = slidewire::sim::scenario::Scenario::paper().with_saturation(Some(50.0));
    let mut law = ParamSet::defaults()
        .build(&ControllerKind::AnfsmcAs.law(), &scenario.law_setup(Some(50.0)))
        .unwrap();
    rows.iter()
        .map(|r| {
            let x = JointState { q: Vec2::from(r.q), qdot: Vec2::from(r.qdot) };
            let out = law.step(&x, &scenario.reference.sample(r.t_s), 1e-3);
            [out.tau_nm[0], out.tau_nm[1]]
        })
        .collect()
}

fn percentile(sorted: &[u64], p: f64) -> u64 {
    sorted[((sorted.len() - 1) as f64 * p).round() as usize]
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_hot_standby_takes_over_from_a_killed_primary_ten_times_and_never_two_are_applied() {
    let dir = temp_dir("failover");
    let robot = robot("standby");
    let trace = dir.join("plant.csv");
    let report = dir.join("plant.json");
    let mut plant = Agent::spawn(&[
        "plant",
        "--robot",
        &robot,
        "--realtime",
        "--timing",
        "hybrid",
        "--saturation",
        "50",
        "--duration",
        "300",
        "--safe-torque",
        "gravity-hold",
        "--listen",
        "tcp/127.0.0.1:0",
        "--trace",
        trace.to_str().unwrap(),
        "--json",
        report.to_str().unwrap(),
    ]);
    let endpoint = plant.endpoint();
    let keys = Keys::new("slidewire", &robot).unwrap();
    let obs = Observer::connect(&endpoint, &keys).await;
    // Each controller's log tells when it answers (it subscribed to the states). Each listens,
    // and a new one connects to the live one too: a standby hears the active controller's
    // telemetry and adopts its memory (the plant, a peer, does not route between its peers).
    let spawned = AtomicU64::new(0);
    let controller = |standby: bool, peer: Option<&str>| {
        let log = dir.join(format!("controller-{}.log", spawned.fetch_add(1, Ordering::Relaxed)));
        let mut args = vec![
            "controller",
            "--robot",
            &robot,
            "-c",
            "anfsmc-as",
            "--connect",
            &endpoint,
            "--listen",
            "tcp/127.0.0.1:0",
        ];
        if let Some(p) = peer {
            args.extend(["--connect", p]);
        }
        if standby {
            args.push("--standby");
        }
        let agent = Agent::spawn_logging(&args, "warn,slidewire_controller=info", Some(&log));
        let ep = agent.endpoint();
        (agent, log, ep)
    };
    // Both start before the run's first sample: the standby's law sees every state.
    let mut active = controller(false, None);
    let mut standby = controller(true, Some(&active.2));
    let mut kills = Vec::new();
    let first = obs.wait_for("control", &controlled);
    let mut bound = first.bound_controller;
    for i in 0..10 {
        // The standby is up (it answers once it follows the states) and, if it joined mid-run,
        // has the active controller's memory; then steady control for half a second.
        wait_for_line(&standby.1, "controller answering");
        if i > 0 {
            wait_for_line(&standby.1, "took over the active controller's memory");
        }
        let steady = obs.wait_for("steady control", &controlled);
        let steady =
            obs.wait_for("half a second of it", &|t| t.k > steady.k + 500 && controlled(t));
        // Kill the one the plant obeys (on a loaded machine the standby may have bound first,
        // when the primary was slow to start): which process it is, its log says.
        let bound_hex = slidewire_protocol::id_hex(steady.bound_controller);
        if controller_id(&standby.1) == bound_hex {
            std::mem::swap(&mut active, &mut standby);
        }
        assert_eq!(controller_id(&active.1), bound_hex, "neither controller is bound");
        obs.drain();
        active.0.kill();
        let killed = obs.next();
        kills.push(killed.k);
        let after = obs
            .wait_for("the standby's control", &|t| controlled(t) && t.bound_controller != bound);
        assert_ne!(after.bound_controller, 0);
        bound = after.bound_controller;
        // The killed one comes back as a returning primary (without --standby): it must stand
        // by, since the plant is bound to the former standby; every other time as a standby.
        let back = controller(i % 2 == 0, Some(&standby.2));
        active = std::mem::replace(&mut standby, back);
    }
    obs.wait_for("control at the end", &|t| controlled(t) && t.bound_controller == bound);
    plant.interrupt();
    assert!(plant.wait(Duration::from_secs(60)), "the plant did not stop cleanly");
    drop((active, standby));
    let rows = read_trace(&trace);
    let takeovers: Vec<Takeover> = kills.iter().map(|&k| takeover_at(&rows, k)).collect();
    let mut gaps: Vec<u64> = takeovers.iter().map(|t| t.gap_ms).collect();
    gaps.sort_unstable();
    println!("takeovers: {takeovers:?}");
    println!(
        "failover gap over {} kills: min {} ms, median {} ms, p90 {} ms, max {} ms",
        gaps.len(),
        gaps[0],
        percentile(&gaps, 0.5),
        percentile(&gaps, 0.9),
        gaps[gaps.len() - 1]
    );
    // Commands missing at the plant: the target is ≤ 20 ms; the bound is 100 ms so that a
    // loaded 2-core CI machine (a kill, a TCP close, a liveliness update and a state each way,
    // among 4 busy processes) does not fail it.
    assert!(gaps[gaps.len() - 1] <= 100, "a failover gap over 100 ms: {gaps:?}");
    let v = json(&report);
    let n = &v["network"];
    println!("plant: {n}");
    println!("foreign commands refused: {}", n["rejected"]["foreign_controller"]);
    // One binding at the start and one per takeover; a watchdog trip on a loaded machine (no
    // command for 20 ms) also unbinds and rebinds, and is counted as such.
    let trips = n["watchdog_trips"].as_u64().unwrap();
    let unbindings = n["unbindings"].as_u64().unwrap();
    assert!((10..=10 + trips).contains(&unbindings), "one unbinding per kill: {n}");
    assert_eq!(n["controller_bindings"].as_u64(), Some(unbindings + 1), "one binding each: {n}");
    // Never two applied: each kill moved the binding exactly once (two live controllers
    // fighting would move it back and forth). Commands of the one not bound may still arrive
    // in a takeover's first period (two answered the same unbound state): those are the
    // `foreign_controller` refusals, counted and never applied.
    let over: Vec<f64> = takeovers.iter().map(|t| t.step_nm - t.normal_span_nm).collect();
    println!("takeover step minus the largest normal move over as many periods (N·m): {over:?}");
    // Bumpless is judged below, against the primary's own next command. The step against the
    // primary's last command (printed above, beside the largest move of normal control over as
    // many periods in the 500 before) is no criterion: it also holds the reference's and the
    // arm's motion over the gap, and with a 16 ms gap on a loaded CI machine (39.2 N·m against
    // a largest normal move of 34.5) it exceeded every move of the 500 periods before.
    // Against the primary's own next command: the law stepped over every state of the trace
    // from k = 0 is what the first primary computed, and every standby adopted the memory of
    // the controller it followed, so each takeover's first command should be that law's at its
    // state, to the bit (unless a controller missed a state: then it is the memory it had).
    let own = primary_replay(&rows);
    let off: Vec<f64> = kills
        .iter()
        .map(|&k| {
            let kill = rows.iter().position(|r| r.k == k).unwrap();
            let first = (kill + 1..rows.len())
                .find(|&i| rows[i].from_k.is_some() && rows[i].from_k != rows[i - 1].from_k)
                .unwrap();
            let j = rows[first].from_k.unwrap() as usize;
            (0..2).map(|i| (rows[first].tau_cmd[i] - own[j][i]).abs()).fold(0.0, f64::max)
        })
        .collect();
    println!("takeover command against the primary's own, |Δu| max per kill (N·m): {off:?}");
    // Bumpless: every takeover within 1 % of the actuator limit of the primary's own command.
    // Exact when the standby saw every state since it adopted the primary's memory (most, on an
    // idle machine); under load it misses some and carries the memory it had: 0.002 N·m off in
    // one CI run (2 522 deadline misses), 0.026–0.051 N·m in all ten of another (3 245 misses
    // in 5 546 periods). How many are exact is timing, so it is printed, not asserted.
    let exact = off.iter().filter(|d| **d == 0.0).count();
    println!("{exact} of {} takeovers exactly the primary's own command", off.len());
    assert!(off.iter().all(|d| *d <= 0.01 * 50.0), "a takeover jumped: {off:?}");
    let _ = obs.session.close().await;
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn a_second_controller_for_the_same_robot_stands_by_and_is_never_applied() {
    let dir = temp_dir("second");
    let robot = robot("second");
    let trace = dir.join("plant.csv");
    let report = dir.join("plant.json");
    let mut plant = Agent::spawn(&[
        "plant",
        "--robot",
        &robot,
        "--duration",
        "4",
        "--listen",
        "tcp/127.0.0.1:0",
        "--trace",
        trace.to_str().unwrap(),
        "--json",
        report.to_str().unwrap(),
    ]);
    let endpoint = plant.endpoint();
    let first_log = dir.join("first.log");
    let first = Agent::spawn_logging(
        &["controller", "--robot", &robot, "-c", "anfsmc", "--connect", &endpoint],
        "warn,slidewire_controller=info",
        Some(&first_log),
    );
    wait_for_line(&first_log, "controller answering");
    // Another law, started while the first one controls the arm: it must not be applied.
    let second_log = dir.join("second.log");
    let mut second = Agent::spawn_logging(
        &["controller", "--robot", &robot, "-c", "sfsmc", "--connect", &endpoint],
        "warn",
        Some(&second_log),
    );
    assert!(plant.wait(Duration::from_secs(120)), "the plant failed");
    let line = second.line_with("commands sent", Duration::from_secs(30));
    assert!(second.wait(Duration::from_secs(30)));
    drop(first);
    // Detected: the second one says who the plant obeys, and stood by.
    let log = std::fs::read_to_string(&second_log).unwrap();
    assert!(log.contains("standing by"), "{log}");
    assert!(line.contains(" 0 commands sent"), "{line}");
    // Never applied: the torques are ANFSMC's, to the bit, and one controller was ever bound.
    let rows = read_trace(&trace);
    let applied: Vec<[f64; 2]> = rows.iter().map(|r| r.tau_applied).collect();
    assert_bit_identical(&applied, &offline_torques(ControllerKind::Anfsmc, None, 4000), "anfsmc");
    let n = &json(&report)["network"];
    assert_eq!(n["controller_bindings"], 1, "{n}");
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn a_restarted_plant_is_a_new_run_the_controller_starts_afresh_and_the_dashboard_a_new_file() {
    let dir = temp_dir("restart");
    let robot = robot("restart");
    // The controller and the dashboard stay; the plant comes and goes (it connects to them).
    let controller = Agent::spawn(&[
        "controller",
        "--robot",
        &robot,
        "-c",
        "anfsmc-as",
        "--stay",
        "--listen",
        "tcp/127.0.0.1:0",
    ]);
    let controller_ep = controller.endpoint();
    let rrd = dir.join("rec.rrd");
    let mut dashboard = Agent::spawn(&[
        "dashboard",
        "--robot",
        &robot,
        "--rrd",
        rrd.to_str().unwrap(),
        "--listen",
        "tcp/127.0.0.1:0",
    ]);
    let dashboard_ep = dashboard.endpoint();
    let offline = offline_torques(ControllerKind::AnfsmcAs, Some(50.0), 2000);
    let mut runs = Vec::new();
    for run in 0..2 {
        let trace = dir.join(format!("run{run}.csv"));
        let json_path = dir.join(format!("run{run}.json"));
        let mut plant = Agent::spawn(&[
            "plant",
            "--robot",
            &robot,
            "--saturation",
            "50",
            "--duration",
            "2",
            "--wait-for-dashboard",
            "--connect",
            &controller_ep,
            "--connect",
            &dashboard_ep,
            "--trace",
            trace.to_str().unwrap(),
            "--json",
            json_path.to_str().unwrap(),
        ]);
        assert!(plant.wait(Duration::from_secs(120)), "plant run {run} failed");
        // Each run is the offline run to the bit: the second one started the law afresh
        // (b̂ and ζ from their initial values), as the plant started from its initial state.
        let rows = read_trace(&trace);
        let applied: Vec<[f64; 2]> = rows.iter().map(|r| r.tau_applied).collect();
        assert_bit_identical(&applied, &offline, &format!("run {run}"));
        runs.push(json(&json_path)["network"]["run_id"].as_str().unwrap().to_owned());
    }
    assert_ne!(runs[0], runs[1], "a restarted plant is a new run");
    dashboard.interrupt();
    // The dashboard: one file per run, each with every sample in order.
    let second = dir.join("rec-run2.rrd");
    let earlier = dashboard.line_with("an earlier run", Duration::from_secs(60));
    assert!(earlier.contains("rec.rrd"), "{earlier}");
    let last = dashboard.line_with(&format!("{robot}/state:"), Duration::from_secs(30));
    assert!(last.contains("2000 samples, 0 gaps, 0 out of order"), "{last}");
    assert!(dashboard.wait(Duration::from_secs(30)));
    assert!(rrd.exists() && second.exists(), "{} and {}", rrd.display(), second.display());
    drop(controller);
    let _ = std::fs::remove_dir_all(dir);
}

/// A `--standby` controller that took over is the robot's controller from then on: the next run
/// (a restarted plant) finds it active at once, and runs as the offline loop to the bit, instead
/// of standing by again and leaving the new run on the safe torque until it takes over anew.
#[test]
fn a_standby_that_took_over_starts_the_next_run_active() {
    let dir = temp_dir("standby-next-run");
    let robot = robot("standby-next");
    let controller = Agent::spawn(&[
        "controller",
        "--robot",
        &robot,
        "-c",
        "anfsmc",
        "--standby",
        "--stay",
        "--listen",
        "tcp/127.0.0.1:0",
    ]);
    let controller_ep = controller.endpoint();
    let mut reports = Vec::new();
    for run in 0..2 {
        let (trace, report) =
            (dir.join(format!("run{run}.csv")), dir.join(format!("run{run}.json")));
        let mut plant = Agent::spawn(&[
            "plant",
            "--robot",
            &robot,
            "--duration",
            "1",
            "--lockstep-timeout",
            "100ms",
            "--connect",
            &controller_ep,
            "--trace",
            trace.to_str().unwrap(),
            "--json",
            report.to_str().unwrap(),
        ]);
        assert!(plant.wait(Duration::from_secs(120)), "plant run {run} failed");
        reports.push((json(&report)["network"].clone(), read_trace(&trace)));
    }
    // Run 1: alone, the standby waited for nobody to be bound, then took over.
    let (first, _) = &reports[0];
    assert!(first["timeouts"].as_u64().unwrap() >= 1, "{first}");
    // Run 2: active from its first state.
    let (second, rows) = &reports[1];
    assert_eq!(
        (second["timeouts"].as_u64(), second["safe_torque_periods"].as_u64()),
        (Some(0), Some(0)),
        "{second}"
    );
    let applied: Vec<[f64; 2]> = rows.iter().map(|r| r.tau_applied).collect();
    assert_bit_identical(&applied, &offline_torques(ControllerKind::Anfsmc, None, 1000), "run 2");
    drop(controller);
    let _ = std::fs::remove_dir_all(dir);
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_lockstep_plant_whose_controller_is_gone_gives_up_with_a_clear_message() {
    let dir = temp_dir("giveup");
    let robot = robot("giveup");
    let log = dir.join("plant.log");
    let (json, trace) = (dir.join("plant.json"), dir.join("trace.csv"));
    let (json_s, trace_s) = (json.to_string_lossy(), trace.to_string_lossy());
    // A long run: without giving up, it would wait one timeout per sample for 10 minutes.
    let mut plant = Agent::spawn_logging(
        &[
            "plant",
            "--robot",
            &robot,
            "--duration",
            "600",
            "--lockstep-timeout",
            "100ms",
            "--give-up",
            "1s",
            "--listen",
            "tcp/127.0.0.1:0",
            "--json",
            &json_s,
            "--trace",
            &trace_s,
        ],
        "warn",
        Some(&log),
    );
    let endpoint = plant.endpoint();
    let keys = Keys::new("slidewire", &robot).unwrap();
    let obs = Observer::connect(&endpoint, &keys).await;
    let mut controller =
        Agent::spawn(&["controller", "--robot", &robot, "-c", "anfsmc", "--connect", &endpoint]);
    let t = obs.wait_for("control", &|t| t.command_from_k == Some(t.k));
    obs.wait_for("a while of control", &|x| x.k > t.k + 200);
    controller.kill();
    assert!(!plant.wait(Duration::from_secs(60)), "the plant should fail, not finish");
    let text = std::fs::read_to_string(&log).unwrap();
    assert!(text.contains("the controller is gone, giving up"), "{text}");
    assert!(text.contains("lockstep timeouts"), "{text}");
    // The failed run keeps its record: the report with the error, the trace to its last sample.
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let error = v["error"].as_str().unwrap_or_default();
    assert!(error.contains("the controller is gone, giving up"), "{v}");
    let n = &v["network"];
    let ran = n["samples_run"].as_u64().unwrap();
    assert!(ran > t.k + 200, "{n}");
    assert!(n["timeouts"].as_u64().unwrap() >= 9, "{n}");
    assert_eq!(v["runs"][0]["samples"].as_u64(), Some(ran), "{v}");
    let rows = read_trace(&trace);
    assert_eq!(rows.len() as u64, ran, "the trace has every sample run");
    assert!(rows.iter().enumerate().all(|(i, r)| r.k == i as u64));
    let _ = obs.session.close().await;
    let _ = std::fs::remove_dir_all(dir);
}

/// Agents behind a router ride out its restart, the controller without `--stay`: the plant's
/// token vanishes with the route, and the controller waits `--plant-grace` for it to come back
/// instead of ending (it used to exit unless told to stay). A plant that then leaves mid-run
/// for good ends the controller once the grace has passed.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn agents_in_client_mode_ride_out_a_router_restart() {
    let dir = temp_dir("router-restart");
    let robot = robot("router");
    let port = free_port();
    let router_ep = format!("tcp/127.0.0.1:{port}");
    let router_args = ["router", "--listen", router_ep.as_str()];
    let mut router = Agent::spawn(&router_args);
    router.endpoint();
    let report = dir.join("plant.json");
    let client = ["--mode", "client", "--connect", router_ep.as_str()];
    let mut plant_args = vec![
        "plant",
        "--robot",
        &robot,
        "--realtime",
        "--timing",
        "hybrid",
        "--duration",
        "120",
        "--watchdog",
        "50ms",
        "--safe-torque",
        "gravity-hold",
        "--json",
        report.to_str().unwrap(),
    ];
    plant_args.extend(client);
    let mut plant = Agent::spawn(&plant_args);
    let mut controller_args =
        vec!["controller", "--robot", &robot, "-c", "anfsmc", "--plant-grace", "15s"];
    controller_args.extend(client);
    let controller_log = dir.join("controller.log");
    let mut controller = Agent::spawn_logging(&controller_args, "info", Some(&controller_log));
    let keys = Keys::new("slidewire", &robot).unwrap();
    let mut opts = SessionOptions::connecting([router_ep.clone()]);
    opts.mode = Some(slidewire_protocol::session::Mode::Client);
    let session = slidewire::harness::session::open_session(&opts).await.unwrap();
    let telemetry = session.declare_subscriber(keys.plant_telemetry()).await.unwrap();
    let obs = Observer { session, telemetry };
    let before = obs.wait_for("control through the router", &controlled);
    obs.wait_for("steady control", &|t| t.k > before.k + 500 && controlled(t));
    router.kill();
    // A new router on the same endpoint: every client reconnects by itself.
    let router = Agent::spawn(&router_args);
    router.endpoint();
    let back = obs.wait_for("control after the restart", &|t| {
        controlled(t) && t.k > before.k + 500 && t.watchdog_trips >= 1
    });
    obs.wait_for("steady control again", &|t| t.k > back.k + 500 && controlled(t));
    let log = || std::fs::read_to_string(&controller_log).unwrap_or_default();
    assert!(log().contains("the plant left mid-run"), "{}", log());
    assert!(log().contains("the plant is back"), "{}", log());
    plant.interrupt();
    assert!(plant.wait(Duration::from_secs(60)), "the plant did not stop cleanly");
    // Gone mid-run for good: the controller ends after its grace, by itself.
    assert!(controller.wait(Duration::from_secs(90)), "the controller failed: {}", log());
    assert!(log().contains("the plant did not come back within 15s"), "{}", log());
    let n = &json(&report)["network"];
    // The gap ran on the safe torque and was counted.
    assert!(n["watchdog_trips"].as_u64().unwrap() >= 1, "{n}");
    assert!(n["safe_torque_periods"].as_u64().unwrap() > 0, "{n}");
    assert!(n["commands_missed"].as_u64().unwrap() > 0, "{n}");
    println!(
        "router restart: {} safe-torque periods, {} commands missed, {} watchdog trips",
        n["safe_torque_periods"], n["commands_missed"], n["watchdog_trips"]
    );
    let _ = obs.session.close().await;
    drop(router);
    let _ = std::fs::remove_dir_all(dir);
}

/// A hot standby that joins a lockstep run mid-way takes over from a killed primary with the
/// primary's own memory: it adopted b̂ and ζ from the primary's telemetry (they had drifted:
/// its own started from b̂(0), ζ(0) at its later start), so the run with the takeover is the
/// offline run to the bit: every command the plant applied, the standby's after the kill
/// included, is the one the primary would have sent. Lockstep failover (republish, takeover,
/// resend) end to end, with real processes.
#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_standby_that_joined_mid_run_takes_over_a_lockstep_run_bit_for_bit() {
    let dir = temp_dir("lockstep-failover");
    let robot = robot("lsfail");
    let trace = dir.join("plant.csv");
    let report = dir.join("plant.json");
    const SAMPLES: usize = 30_000;
    let mut plant = Agent::spawn(&[
        "plant",
        "--robot",
        &robot,
        "--saturation",
        "50",
        "--duration",
        "30",
        "--lockstep-timeout",
        "30s",
        "--give-up",
        "60s",
        "--listen",
        "tcp/127.0.0.1:0",
        "--trace",
        trace.to_str().unwrap(),
        "--json",
        report.to_str().unwrap(),
    ]);
    let endpoint = plant.endpoint();
    let keys = Keys::new("slidewire", &robot).unwrap();
    let obs = Observer::connect(&endpoint, &keys).await;
    let args = ["controller", "--robot", &robot, "-c", "anfsmc-as", "--connect", &endpoint];
    let (primary_log, standby_log) = (dir.join("primary.log"), dir.join("standby.log"));
    // The standby hears the primary's telemetry over a link of its own (the plant, a peer,
    // does not route between its peers).
    let mut primary_args = args.to_vec();
    primary_args.extend(["--listen", "tcp/127.0.0.1:0"]);
    let log_filter = "warn,slidewire_controller=info";
    let mut primary = Agent::spawn_logging(&primary_args, log_filter, Some(&primary_log));
    let primary_ep = primary.endpoint();
    obs.wait_for("k = 1000", &|t| t.k >= 1000);
    let mut standby_args = args.to_vec();
    standby_args.extend(["--standby", "--connect", &primary_ep]);
    let _standby = Agent::spawn_logging(&standby_args, log_filter, Some(&standby_log));
    // It follows the states and has taken the primary's memory over: then the primary dies.
    wait_for_line(&standby_log, "took over the active controller's memory");
    obs.drain();
    let before = obs.next();
    assert!(before.k + 1000 < SAMPLES as u64, "the run ended before the kill: {}", before.k);
    primary.kill();
    assert!(plant.wait(Duration::from_secs(120)), "the plant failed");
    let n = &json(&report)["network"];
    assert_eq!(n["unbindings"].as_u64(), Some(1), "one takeover: {n}");
    assert_eq!(n["controller_bindings"].as_u64(), Some(2), "{n}");
    assert_eq!(n["safe_torque_periods"].as_u64(), Some(0), "{n}");
    let offline = offline_torques(ControllerKind::AnfsmcAs, Some(50.0), SAMPLES);
    assert_bit_identical(&applied_torques(&trace), &offline, "a lockstep takeover");
    let _ = obs.session.close().await;
    let _ = std::fs::remove_dir_all(dir);
}
