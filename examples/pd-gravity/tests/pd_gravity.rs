//! `pd-gravity` through slidewire, as a user's crate runs it: offline, as two real processes
//! in lockstep (bit-identical to the offline run), in a sweep beside ANFSMC, in a recording
//! with its own signals, with its parameter table checked by field.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may unwrap

#[path = "../../../tests/common/process.rs"]
mod process;
#[path = "../../../tests/common/rerun_sdk.rs"]
mod rerun_sdk;

use std::process::Command;
use std::time::Duration;

use process::{Agent, applied_torques, assert_bit_identical, temp_dir};
use slidewire::sim::scenario::Scenario;
use slidewire::sim::studies::{RunSpec, run_offline};
use slidewire::sweep::{SweepOptions, SweepRun, grid::SpanList, run_sweep};
use slidewire_controller::ParamSet;

const BIN: &str = env!("CARGO_BIN_EXE_pd-gravity");

fn pd_gravity(args: &[&str]) -> std::process::Output {
    Command::new(BIN).args(args).env("RUST_LOG", "warn").output().unwrap()
}

/// The offline run of `samples` samples: its applied torques and its report.
fn offline(samples: usize) -> (Vec<[f64; 2]>, slidewire::sim::studies::RunReport) {
    let laws = pd_gravity::registry();
    let spec = RunSpec::new(laws.get("pd-gravity").unwrap(), None);
    let scenario = Scenario::paper().with_duration(samples as f64 * 1e-3);
    let mut torques = Vec::new();
    let report = run_offline(&spec, &scenario, &ParamSet::defaults(), 0, &mut |s| {
        torques.push([s.tau_applied_nm[0], s.tau_applied_nm[1]]);
        // The law's own signals are G0(q) of the state it was given.
        let g = slidewire_plant::ArmParams::PAPER_NOMINAL.gravity(&s.x.q);
        assert_eq!(s.control.signals.as_slice(), [g[0], g[1]], "k = {}", s.k);
    })
    .unwrap();
    (torques, report)
}

#[test]
fn the_offline_run_tracks_the_papers_reference() {
    let (_, report) = offline(10_000);
    assert_eq!(report.controller.name(), "pd-gravity");
    assert_eq!(report.name, "pd_gravity");
    assert!(report.fixed_time_bounds.is_none(), "a PD law has no fixed-time bound");
    // A PD law against the paper's disturbance: bounded, not zero, error (measured: about
    // 3·10⁻² rad on joint 1 after the transient with the default gains).
    for j in 0..2 {
        let e = report.max_abs_e_after_2s[j].unwrap();
        assert!(e > 0.0 && e < 0.1, "joint {j}: max |e| after 2 s = {e}");
    }
}

#[test]
fn two_processes_in_lockstep_are_the_offline_run_to_the_bit() {
    let dir = temp_dir("pd-gravity-lockstep");
    let robot = format!("pdg-{}", std::process::id());
    let trace = dir.join("trace.csv");
    let trace_s = trace.to_string_lossy().into_owned();
    let mut plant = Agent::spawn_program(
        BIN.as_ref(),
        &[
            "plant",
            "--robot",
            &robot,
            "--listen",
            "tcp/127.0.0.1:0",
            "--duration",
            "3",
            "--trace",
            &trace_s,
        ],
        "warn",
        None,
    );
    let endpoint = plant.endpoint();
    let _controller = Agent::spawn_program(
        BIN.as_ref(),
        &["controller", "--robot", &robot, "-c", "pd-gravity", "--connect", &endpoint],
        "warn",
        None,
    );
    assert!(plant.wait(Duration::from_secs(120)), "the plant failed");
    let (offline, _) = offline(3000);
    assert_bit_identical(&applied_torques(&trace), &offline, "pd-gravity");
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn a_sweep_finds_its_delay_margin_beside_anfsmcs() {
    let laws = pd_gravity::registry();
    let opts = SweepOptions {
        controllers: laws.parse_list("pd-gravity,anfsmc").unwrap(),
        laws: laws.clone(),
        delays: SpanList::parse("0,2,5").unwrap(),
        duration_s: Some(4.0),
        ..SweepOptions::default()
    };
    let SweepRun { cells, report, .. } = run_sweep(&opts).unwrap();
    assert_eq!(cells.len(), 6);
    let names: Vec<&str> = report.margins.iter().map(|m| m.controller.name()).collect();
    assert_eq!(names, ["pd-gravity", "anfsmc"]);
    for m in &report.margins {
        // Both hold the undelayed loop: a delay margin of at least 0 samples, found by search.
        assert!(m.delay.search.value.is_some(), "{}: {:?}", m.name, m.delay);
        assert!(!m.delay.search.probes.is_empty(), "{}: no search", m.name);
    }
}

#[test]
fn its_recording_holds_its_own_signals() {
    let dir = temp_dir("pd-gravity-rrd");
    let rrd = dir.join("pd.rrd");
    let out = pd_gravity(&[
        "simulate",
        "-c",
        "pd-gravity",
        "--duration",
        "1",
        "--rrd",
        rrd.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/../../tests/python/check_recording.py");
    let out = Command::new(rerun_sdk::python_bin().join("python"))
        .arg(script)
        .arg(&rrd)
        .arg("pd_gravity")
        .output()
        .unwrap();
    assert!(out.status.success(), "reader failed: {}", String::from_utf8_lossy(&out.stderr));
    let seen: serde_json::Value = serde_json::from_slice(&out.stdout).unwrap();
    for j in 1..=2 {
        let e = &seen["entities"][format!("/pd_gravity/controller/signals/gravity_{j}")];
        assert_eq!(e["rows"], 1000, "gravity_{j}: {e}");
    }
    assert_eq!(seen["entities"]["/pd_gravity/joints/q"]["rows"], 1000);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn every_command_knows_the_law_and_its_parameter_table() {
    let out = pd_gravity(&["laws"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("pd-gravity") && text.contains("anfsmc-as"), "{text}");
    let out = pd_gravity(&["params"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("[pd_gravity]") && text.contains("[anfsmc_as"), "{text}");
    let dir = temp_dir("pd-gravity-params");
    let bad = dir.join("bad.toml");
    for (file, field) in
        [("[pd_gravity]\nkp = [1.0, -2.0]\n", "pd_gravity.kp"), ("[pd_gravity]\nki = 1.0\n", "ki")]
    {
        std::fs::write(&bad, file).unwrap();
        let out = pd_gravity(&["simulate", "-c", "pd-gravity", "--params", bad.to_str().unwrap()]);
        let err = String::from_utf8_lossy(&out.stderr);
        assert!(!out.status.success() && err.contains(field), "{file:?}: {err}");
    }
    let out = pd_gravity(&["simulate", "-c", "pid"]);
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success() && err.contains("pd-gravity"), "{err}");
    let _ = std::fs::remove_dir_all(dir);
}

/// The offline run of a paper law on `plant` for `samples` samples: its applied torques.
fn offline_on(plant: &str, law: &str, samples: usize) -> Vec<[f64; 2]> {
    let spec = RunSpec::new(pd_gravity::registry().get(law).unwrap(), None)
        .on(pd_gravity::plants().get(plant).unwrap());
    let scenario = Scenario::paper().with_duration(samples as f64 * 1e-3);
    let mut torques = Vec::new();
    run_offline(&spec, &scenario, &ParamSet::defaults(), 0, &mut |s| {
        torques.push([s.tau_applied_nm[0], s.tau_applied_nm[1]]);
    })
    .unwrap();
    torques
}

#[test]
fn a_paper_law_serves_its_own_plant_across_processes_to_the_bit() {
    // The payload arm behind the same plant agent (protocol, run identity, trace) as the
    // paper's arm: two real processes in lockstep give the offline run on that plant.
    let dir = temp_dir("pd-gravity-payload");
    let robot = format!("pdp-{}", std::process::id());
    let trace = dir.join("trace.csv");
    let trace_s = trace.to_string_lossy().into_owned();
    let mut plant = Agent::spawn_program(
        BIN.as_ref(),
        &[
            "plant",
            "--plant",
            "payload",
            "--robot",
            &robot,
            "--listen",
            "tcp/127.0.0.1:0",
            "--duration",
            "4",
            "--trace",
            &trace_s,
        ],
        "warn",
        None,
    );
    let endpoint = plant.endpoint();
    let _controller = Agent::spawn_program(
        BIN.as_ref(),
        &["controller", "--robot", &robot, "-c", "anfsmc", "--connect", &endpoint],
        "warn",
        None,
    );
    assert!(plant.wait(Duration::from_secs(120)), "the plant failed");
    let on_payload = offline_on("payload", "anfsmc", 4000);
    assert_bit_identical(&applied_torques(&trace), &on_payload, "anfsmc on the payload arm");
    // The same arm until the pickup at 3 s, another one after it.
    let on_arm = offline_on("arm", "anfsmc", 4000);
    let pickup = (pd_gravity::payload::PICKUP_S * 1e3) as usize;
    assert_eq!(on_payload[..=pickup], on_arm[..=pickup]);
    assert_ne!(on_payload[pickup + 1..], on_arm[pickup + 1..]);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn its_plant_is_listed_and_named_in_reports() {
    let out = pd_gravity(&["plants"]);
    let text = String::from_utf8_lossy(&out.stdout);
    assert!(text.contains("arm") && text.contains("payload"), "{text}");
    let dir = temp_dir("pd-gravity-plant-json");
    let json = dir.join("run.json");
    let out = pd_gravity(&[
        "simulate",
        "-c",
        "anfsmc",
        "--plant",
        "payload",
        "--json",
        json.to_str().unwrap(),
    ]);
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(v["runs"][0]["plant"], "payload");
    // ANFSMC adapts to the payload it does not know: still within 0.01 rad after 2 s.
    for j in 0..2 {
        let e = v["runs"][0]["max_abs_e_after_2s"][j].as_f64().unwrap();
        assert!(e < 1e-2, "joint {j}: max |e| after 2 s = {e}");
    }
    let out = pd_gravity(&["simulate", "-c", "anfsmc", "--plant", "crane"]);
    assert!(!out.status.success());
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(stderr.contains("--plant") && stderr.contains("payload"), "{stderr}");
    let _ = std::fs::remove_dir_all(dir);
}
