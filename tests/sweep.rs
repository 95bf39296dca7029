//! The robustness sweep: repeatable cells, the offline command path against the networked
//! lockstep plant (bit for bit, with delay, jitter and loss), miss patterns, delay-trace
//! replay, and the `sweep --json` schema. Nothing here depends on timing.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may unwrap

mod common;

use std::collections::BTreeSet;
use std::ops::ControlFlow;
use std::sync::Arc;
use std::time::Duration;

use common::pair::{configs, pair};
use slidewire::harness::pair::PairOutcome;
use slidewire::harness::sink::{TRACE_HEADER, trace_row};
use slidewire::sim::offline::{CommandPath, LoopSample};
use slidewire::sim::scenario::Scenario;
use slidewire::sim::studies::{RunSpec, run_offline, run_offline_with};
use slidewire::sweep::cell::{Cell, run_cell};
use slidewire::sweep::criterion::Stop;
use slidewire::sweep::grid::sweep_spec;
use slidewire_controller::{ControllerKind, ParamSet};
use slidewire_protocol::LoopMode;
use slidewire_protocol::inject::{
    Admission, DelayTrace, LinkEmulator, LinkSpec, MissPattern, Span, stream_seed,
};

fn samples(spec: &RunSpec, scenario: &Scenario, path: &CommandPath) -> Vec<LoopSample> {
    let mut out = Vec::new();
    run_offline_with(spec, scenario, &ParamSet::defaults(), path, &mut |s| {
        out.push(*s);
        ControlFlow::Continue(())
    })
    .unwrap();
    out
}

fn bits(v: &[f64; 2]) -> [u64; 2] {
    [v[0].to_bits(), v[1].to_bits()]
}

fn applied(s: &[LoopSample]) -> Vec<[u64; 2]> {
    s.iter().map(|s| bits(&s.tau_applied_nm.into())).collect()
}

/// A cell with delay, jitter and loss.
fn noisy(kind: ControllerKind, seed: u64) -> Cell {
    Cell { jitter: 3, loss: 0.1, seed: Some(seed), ..Cell::delayed(sweep_spec(kind.law()), 2) }
}

#[test]
fn a_cell_is_repeatable_to_the_bit_and_its_seed_matters() {
    let scenario = Scenario::paper().with_duration(3.0);
    let params = ParamSet::defaults();
    let run = |seed| {
        let r = run_cell(
            &noisy(ControllerKind::Anfsmc, seed),
            &scenario,
            &params,
            Stop::AtDivergence,
            true,
        )
        .unwrap();
        (applied(&r.trace), r.report.clone(), r.verdict.clone())
    };
    let a = run(7);
    assert_eq!(a, run(7), "same seed, same run");
    assert_ne!(a.0, run(8).0, "another seed, another delay sequence");
}

#[test]
fn a_zero_injection_cell_is_the_plain_offline_run() {
    let scenario = Scenario::paper().with_duration(2.0);
    let params = ParamSet::defaults();
    for kind in [ControllerKind::AnfsmcAs, ControllerKind::Fntsmc] {
        let spec = sweep_spec(kind.law());
        let mut plain = Vec::new();
        let report = run_offline(&spec, &scenario, &params, 0, &mut |s| plain.push(*s)).unwrap();
        let cell = run_cell(&Cell::delayed(spec, 0), &scenario, &params, Stop::AtDivergence, true)
            .unwrap();
        assert_eq!(applied(&cell.trace), applied(&plain), "{kind}");
        assert_eq!(cell.report, report, "{kind}");
    }
}

#[test]
fn a_constant_delay_applies_u_of_k_minus_d_and_the_safe_torque_before() {
    let scenario = Scenario::paper().with_duration(1.0);
    let spec = sweep_spec(ControllerKind::Fntsmc.law());
    for d in [0usize, 1, 5] {
        let s = samples(&spec, &scenario, &CommandPath::delay(d));
        for (k, x) in s.iter().enumerate() {
            if k < d {
                assert!(x.safe_torque && x.command_from_k.is_none(), "d = {d}, k = {k}");
                assert_eq!(bits(&x.tau_cmd_nm.into()), [0, 0], "zero safe torque");
            } else {
                assert_eq!(x.command_from_k, Some((k - d) as u64));
                assert_eq!(bits(&x.tau_cmd_nm.into()), bits(&s[k - d].control.tau_nm.into()));
            }
        }
    }
}

#[test]
fn misses_hold_the_last_command_for_the_last_m_samples_of_every_window() {
    let scenario = Scenario::paper().with_duration(1.0);
    let spec = sweep_spec(ControllerKind::Anfsmc.law());
    let misses = MissPattern::new(3, 10).unwrap();
    let s = samples(&spec, &scenario, &CommandPath { misses, ..CommandPath::default() });
    let mut stale = 0;
    for (k, x) in s.iter().enumerate() {
        let k = k as u64;
        let expected = if misses.is_missed(k) { k - k % 10 + 6 } else { k };
        assert_eq!(x.command_from_k, Some(expected), "k = {k}");
        stale += u64::from(x.command_from_k != Some(k));
    }
    assert_eq!(stale, 3 * 100, "3 per window of 10, over 1000 samples");
}

#[test]
fn a_replayed_trace_applies_exactly_the_commands_it_names() {
    let scenario = Scenario::paper().with_duration(0.5);
    let spec = sweep_spec(ControllerKind::Sfsmc.law());
    // Safe torque first, then delays 0..4 cycling, a safe-torque gap, and a long hold.
    let from: Vec<Option<u64>> = (0..500u64)
        .map(|k| match k {
            0..=2 => None,
            100..=109 => None,
            200..=299 => Some(199),
            _ => Some(k - k % 5),
        })
        .collect();
    let trace = Arc::new(DelayTrace::new(from.clone()).unwrap());
    let s = samples(&spec, &scenario, &CommandPath::replay(trace));
    let applied_from: Vec<Option<u64>> = s.iter().map(|x| x.command_from_k).collect();
    assert_eq!(applied_from, from);
    for x in &s {
        match x.command_from_k {
            Some(f) => {
                assert_eq!(bits(&x.tau_cmd_nm.into()), bits(&s[f as usize].control.tau_nm.into()))
            }
            None => assert!(x.safe_torque),
        }
    }
    // A trace shorter than the run is refused, not padded.
    let short = Arc::new(DelayTrace::new(vec![None; 10]).unwrap());
    assert!(
        run_offline_with(
            &spec,
            &scenario,
            &ParamSet::defaults(),
            &CommandPath::replay(short),
            &mut |_| ControlFlow::Continue(())
        )
        .is_err()
    );
}

fn trace_csv(outcome: &PairOutcome) -> String {
    let mut csv = TRACE_HEADER.to_owned();
    for r in &outcome.plant.records {
        csv += &trace_row(r);
    }
    csv
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn an_injected_cell_equals_the_networked_lockstep_plant_bit_for_bit() {
    // Delay 2, jitter 3 (reordering), loss 0.1: every corner of the hold rule.
    let scenario = Scenario::paper().with_duration(2.0);
    let kind = ControllerKind::Fntsmc;
    let seed = 11;
    let (mut plant, controller) = configs("sweep-cell", kind, &scenario, LoopMode::Lockstep);
    plant.inject_in = LinkSpec { delay: Span::Samples(2), jitter: Span::Samples(3), loss: 0.1 };
    plant.seed = seed;
    let outcome = pair(plant, controller).await;
    assert_eq!(outcome.plant.network.timeouts, 0);
    assert!(outcome.plant.network.injected_drops > 100, "losses happened");
    let cell =
        run_cell(&noisy(kind, seed), &scenario, &ParamSet::defaults(), Stop::AtDivergence, true)
            .unwrap();
    let networked: Vec<[u64; 2]> =
        outcome.plant.records.iter().map(|r| bits(&r.tau_applied_nm.into())).collect();
    assert_eq!(networked, applied(&cell.trace));
    let from_net: Vec<Option<u64>> =
        outcome.plant.records.iter().map(|r| r.command_from_k).collect();
    let from_cell: Vec<Option<u64>> = cell.trace.iter().map(|s| s.command_from_k).collect();
    assert_eq!(from_net, from_cell);
    // Jitter reordered commands (the plant's own emulator, replayed: a command due after a
    // newer one), and the older ones were not applied after newer ones.
    let mut link = LinkEmulator::<()>::in_samples(
        &LinkSpec { delay: Span::Samples(2), jitter: Span::Samples(3), loss: 0.1 },
        Duration::from_millis(1),
        stream_seed(seed, "plant/in"),
    );
    let due: Vec<u64> = (0..2000)
        .filter_map(|k| match link.push(k, ()) {
            Admission::Due(d) => Some(d),
            Admission::Dropped => None,
        })
        .collect();
    assert!(due.windows(2).any(|w| w[1] < w[0]), "some commands overtook others");
    assert!(from_cell.windows(2).all(|w| w[0] <= w[1] || w[0].is_none()));
}

#[tokio::test(flavor = "multi_thread", worker_threads = 2)]
async fn a_real_time_trace_replayed_offline_and_by_the_plant_reproduces_its_commands() {
    // Whatever delays this real-time run happens to have, the replay applies the same
    // `command_from_k` in every period.
    let scenario = Scenario::paper().with_duration(1.0);
    let kind = ControllerKind::Anfsmc;
    let (plant, controller) = configs("sweep-rt", kind, &scenario, LoopMode::RealTime);
    let rt = pair(plant, controller).await;
    let csv = trace_csv(&rt);
    let trace = Arc::new(DelayTrace::parse_csv(&csv).unwrap());
    let from_rt: Vec<Option<u64>> = rt.plant.records.iter().map(|r| r.command_from_k).collect();
    assert_eq!(trace.applied(), from_rt.as_slice());
    let spec = sweep_spec(kind.law());
    let offline = samples(&spec, &scenario, &CommandPath::replay(trace.clone()));
    let from_offline: Vec<Option<u64>> = offline.iter().map(|s| s.command_from_k).collect();
    assert_eq!(from_offline, from_rt, "offline replay");

    // The lockstep plant replaying the same trace: the same commands, and the offline
    // replay's torques bit for bit (in lockstep the controller steps on every state, as
    // offline).
    let (mut plant, controller) = configs("sweep-replay", kind, &scenario, LoopMode::Lockstep);
    plant.inject_in_trace = Some(trace);
    let replayed = pair(plant, controller).await;
    let from_plant: Vec<Option<u64>> =
        replayed.plant.records.iter().map(|r| r.command_from_k).collect();
    assert_eq!(from_plant, from_rt, "lockstep plant replay");
    let torques: Vec<[u64; 2]> =
        replayed.plant.records.iter().map(|r| bits(&r.tau_applied_nm.into())).collect();
    assert_eq!(torques, applied(&offline));
}

fn keys_of(v: &serde_json::Value) -> BTreeSet<&str> {
    v.as_object().expect("an object").keys().map(String::as_str).collect()
}

#[test]
fn sweep_json_follows_the_report_schema() {
    let dir = common::temp_dir("sweep-json");
    let json = dir.join("sweep.json");
    let plots = dir.join("plots");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_slidewire"))
        .args(["sweep", "--controllers", "anftsmc,fntsmc", "--delays", "0,5ms", "--jitter", "0,2"])
        .args(["--misses", "0,5/100", "--seeds", "2", "--duration", "3"])
        .arg("--json")
        .arg(&json)
        .arg("--plots")
        .arg(&plots)
        .stdin(std::process::Stdio::null())
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("Margins (bounded tracking"), "{stdout}");
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let set = |k: &[&'static str]| k.iter().copied().collect::<BTreeSet<_>>();
    assert_eq!(keys_of(&v), set(&common::REPORT_KEYS));
    assert_eq!(v["schema"], "slidewire.report/2");
    assert_eq!(v["command"], "sweep");
    assert_eq!(keys_of(&v["scenario"]), set(&common::SCENARIO_KEYS));
    let runs = v["runs"].as_array().unwrap();
    // Per controller: delays {0, 5} × jitters {0, 2} × misses {0, 5/100}; jittered cells twice.
    assert_eq!(runs.len(), 2 * (2 * 2 + 2 * 2 * 2));
    for r in runs {
        assert_eq!(keys_of(r), set(&common::RUN_KEYS));
        let cell = &r["cell"];
        for k in ["label", "backend", "delay_samples", "jitter_samples", "loss", "misses", "seed"] {
            assert!(cell.get(k).is_some(), "cell key {k}");
        }
        assert!(cell["bounded"].is_boolean() && cell["verdict"].is_string());
        assert_eq!(cell["seed"].is_null(), cell["jitter_samples"] == 0);
    }
    let sweep = &v["sweep"];
    assert_eq!(sweep["criterion"]["bound_rad"], 0.3);
    let margins = sweep["margins"].as_array().unwrap();
    assert_eq!(margins.len(), 2);
    for m in margins {
        for kind in ["delay", "jitter", "misses"] {
            let k = keys_of(&m[kind]);
            for key in [
                "kind",
                "value",
                "limit",
                "at_limit",
                "probes",
                "violations",
                "checked",
                "runs",
                "note",
            ] {
                assert!(k.contains(key), "{kind}: {key}");
            }
        }
    }
    assert!(plots.join("sweep_iae_vs_delay.png").is_file());
    assert!(plots.join("sweep_delay_jitter_map.png").is_file());

    // Every other command has the keys too, null.
    let sim = dir.join("simulate.json");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_slidewire"))
        .args(["simulate", "-c", "fntsmc", "--duration", "0.2", "--json"])
        .arg(&sim)
        .output()
        .unwrap();
    assert!(out.status.success());
    let s: serde_json::Value = serde_json::from_slice(&std::fs::read(&sim).unwrap()).unwrap();
    assert_eq!(keys_of(&s), keys_of(&v));
    assert!(s["sweep"].is_null() && s["runs"][0]["cell"].is_null());
}

#[test]
fn a_bad_delay_trace_is_refused_with_its_line() {
    let dir = common::temp_dir("sweep-bad-trace");
    let file = dir.join("trace.csv");
    std::fs::write(
        &file,
        format!("{TRACE_HEADER}0,0,0,0,0,0,0,0,0,0,,\n1,0,0,0,0,0,0,0,0,0,5,1\n"),
    )
    .unwrap();
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_slidewire"))
        .args(["simulate", "-c", "anfsmc", "--duration", "0.002", "--delay-trace"])
        .arg(&file)
        .output()
        .unwrap();
    assert!(!out.status.success());
    let err = String::from_utf8_lossy(&out.stderr);
    assert!(err.contains("line 3") && err.contains("command_from_k = 5"), "{err}");
}

/// `--realtime`: cells run for real through the link emulator. The link's 5 ms show in the
/// measured delays (in the plant's samples: a plant that falls behind its deadlines on a
/// loaded machine counts fewer of them for the same wall-clock delay, so the bound is loose),
/// and the lockstep replay of the measured delays applies the same commands at the same
/// periods, so its IAE is the real run's up to the states the real controller skipped.
#[test]
fn real_time_cells_run_through_the_link_beside_their_lockstep_predictions() {
    let dir = common::temp_dir("sweep-realtime");
    let json = dir.join("sweep.json");
    let out = std::process::Command::new(env!("CARGO_BIN_EXE_slidewire"))
        .args(["sweep", "--controllers", "anfsmc", "--delays", "0,5ms", "--no-margins"])
        .args(["--realtime", "--duration", "3", "--json"])
        .arg(&json)
        .stdin(std::process::Stdio::null())
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let stdout = String::from_utf8_lossy(&out.stdout);
    assert!(stdout.contains("real time through `slidewire link`"), "{stdout}");
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    let cells = v["sweep"]["realtime"].as_array().unwrap();
    assert_eq!(cells.len(), 2);
    let p50 = |c: &serde_json::Value| c["measured"]["p50"].as_u64().unwrap();
    assert_eq!(
        (cells[0]["delay_samples"].as_u64(), cells[1]["delay_samples"].as_u64()),
        (Some(0), Some(5))
    );
    assert!(
        p50(&cells[1]) >= p50(&cells[0]) + 3,
        "{} vs {}",
        cells[1]["measured"],
        cells[0]["measured"]
    );
    for c in cells {
        for run in ["real", "lockstep_at_median", "replay"] {
            assert_eq!(c[run]["verdict"], "bounded", "{run}: {}", c[run]);
        }
        let iae = |run: &str, j: usize| c[run]["iae"][j].as_f64().unwrap();
        for j in 0..2 {
            let (real, replay) = (iae("real", j), iae("replay", j));
            assert!(
                (real - replay).abs() <= 0.05 * real,
                "joint {j}: real {real}, replay {replay}"
            );
        }
    }
    let _ = std::fs::remove_dir_all(&dir);
}

/// A signal during `--realtime`'s real cells stops them and keeps everything else: the grid's
/// lockstep cells are printed and written, the cell it cut short is left out (it said nothing
/// of the cell), and the report says `interrupted` (before, the cut-short run's delays were
/// replayed over the whole run, which failed with an error about `--duration`, and the whole
/// sweep was lost).
#[test]
fn a_signal_during_the_real_cells_keeps_the_lockstep_sweep() {
    let dir = common::temp_dir("sweep-realtime-signal");
    let (json, log) = (dir.join("sweep.json"), dir.join("sweep.log"));
    let json_arg = json.to_str().unwrap().to_owned();
    let mut sweep = common::Agent::spawn_logging(
        &[
            "sweep",
            "--controllers",
            "anfsmc",
            "--delays",
            "0,5ms",
            "--no-margins",
            "--realtime",
            "--duration",
            "10",
            "--json",
            &json_arg,
        ],
        "info",
        Some(&log),
    );
    // Readiness by message: the first real cell has started (bounded wait on the log).
    let deadline = std::time::Instant::now() + std::time::Duration::from_secs(120);
    while !std::fs::read_to_string(&log).unwrap_or_default().contains("real-time cell 1/2") {
        assert!(std::time::Instant::now() < deadline, "no real cell started");
        std::thread::sleep(std::time::Duration::from_millis(20));
    }
    sweep.interrupt();
    assert!(
        sweep.wait(std::time::Duration::from_secs(60)),
        "{}",
        std::fs::read_to_string(&log).unwrap()
    );
    let v: serde_json::Value = serde_json::from_slice(&std::fs::read(&json).unwrap()).unwrap();
    assert_eq!(v["interrupted"], true);
    assert_eq!(v["error"], serde_json::Value::Null);
    let runs = v["runs"].as_array().unwrap();
    assert_eq!(runs.len(), 2, "the grid's two lockstep cells");
    assert!(runs.iter().all(|r| r["cell"]["verdict"] == "bounded"), "{runs:?}");
    assert!(v["sweep"]["realtime"].as_array().unwrap().len() < 2);
    let text = std::fs::read_to_string(&log).unwrap();
    assert!(text.contains("real-time cells ran to their end"), "{text}");
    let _ = std::fs::remove_dir_all(&dir);
}
