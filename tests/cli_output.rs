//! What the `slidewire` binary writes besides its tables: the `--json` report, one shape for
//! every command (README, "JSON reports"; the plant's is checked in `processes.rs`), and logs
//! without colour codes when stderr is not a terminal.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may unwrap

mod common;

use std::collections::BTreeSet;
use std::process::{Command, Output, Stdio};

use common::{REPORT_KEYS, RUN_KEYS, SCENARIO_KEYS, temp_dir};

fn keys(v: &serde_json::Value) -> BTreeSet<&str> {
    v.as_object().expect("an object").keys().map(String::as_str).collect()
}

fn set(keys: &[&'static str]) -> BTreeSet<&'static str> {
    keys.iter().copied().collect()
}

fn slidewire(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_slidewire")).args(args).stdin(Stdio::null()).output().unwrap()
}

/// Runs `slidewire <args> --json <file>` and returns the report.
fn report(args: &[&str], json: &std::path::Path) -> serde_json::Value {
    let mut all = args.to_vec();
    let json_s = json.to_string_lossy().into_owned();
    all.extend(["--json", &json_s]);
    let out = slidewire(&all);
    assert!(out.status.success(), "{args:?}: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&std::fs::read(json).unwrap()).unwrap()
}

/// Checks the shape every command shares; returns the runs.
fn check_shape<'a>(v: &'a serde_json::Value, command: &str) -> &'a [serde_json::Value] {
    assert_eq!(keys(v), set(&REPORT_KEYS), "{command}");
    assert_eq!(v["schema"], "slidewire.report/2", "{command}");
    assert_eq!(v["command"], command);
    assert_eq!(keys(&v["scenario"]), set(&SCENARIO_KEYS), "{command}");
    assert!(v["interrupted"].is_boolean(), "{command}");
    let runs = v["runs"].as_array().unwrap();
    assert!(!runs.is_empty(), "{command}");
    for r in runs {
        assert_eq!(keys(r), set(&RUN_KEYS), "{command}: run {}", r["name"]);
        assert_eq!(r["samples"], v["scenario"]["samples"], "{command}: run {}", r["name"]);
    }
    runs
}

#[test]
fn simulate_compare_and_demo_write_one_report_shape() {
    let dir = temp_dir("json-shape");
    let robot = format!("shape-{}", std::process::id());
    let simulate = report(
        &["simulate", "-c", "anfsmc-as", "--saturation", "50", "--duration", "0.5"],
        &dir.join("simulate.json"),
    );
    let compare = report(&["compare", "--duration", "0.5"], &dir.join("compare.json"));
    let demo = report(
        &["demo", "-c", "anfsmc", "--no-dashboard", "--duration", "0.5", "--robot", &robot],
        &dir.join("demo.json"),
    );

    let runs = check_shape(&simulate, "simulate");
    assert_eq!(runs.len(), 1);
    assert_eq!(runs[0]["name"], "anfsmc_as");
    assert_eq!(runs[0]["controller"], "anfsmc-as");
    assert_eq!(runs[0]["saturation"], 50.0);
    assert_eq!(check_shape(&compare, "compare").len(), 7);
    for offline in [&simulate, &compare] {
        assert!(offline["network"].is_null() && offline["recording"].is_null());
        assert_eq!(offline["interrupted"], false);
        assert!(offline["scenario"]["parameters"]["anfsmc"].is_object());
    }
    let runs = check_shape(&demo, "demo");
    assert_eq!(runs.len(), 1);
    assert_eq!(runs[0]["name"], "anfsmc");
    assert_eq!(demo["network"]["mode"], "lockstep");
    assert_eq!(demo["network"]["offline_bit_identical"], true);
    assert!(demo["recording"].is_null(), "--no-dashboard records nothing");
    assert_eq!(demo["interrupted"], false);
    // The demo's run is the offline one, so its metrics are the same numbers.
    let offline = compare["runs"].as_array().unwrap().iter().find(|r| r["name"] == "anfsmc");
    assert_eq!(offline.unwrap()["iae"], runs[0]["iae"]);
    let _ = std::fs::remove_dir_all(dir);
}

#[test]
fn logs_written_to_a_pipe_carry_no_colour_codes() {
    let robot = format!("nocolour-{}", std::process::id());
    let out = Command::new(env!("CARGO_BIN_EXE_slidewire"))
        .args(["demo", "-c", "anfsmc", "--no-dashboard", "--duration", "0.05", "--robot", &robot])
        .env("RUST_LOG", "info")
        .env_remove("NO_COLOR")
        .stdin(Stdio::null())
        .stdout(Stdio::piped())
        .stderr(Stdio::piped())
        .output()
        .unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "{stderr}");
    assert!(stderr.contains("INFO"), "the agents log at info: {stderr}");
    assert!(!out.stderr.windows(2).any(|w| w == b"\x1b["), "ANSI escapes on a pipe: {stderr:?}");
}
