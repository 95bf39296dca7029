//! Helpers shared by the integration tests: `slidewire` child processes, scratch directories,
//! and the pieces of the machine some tests need ([`needs`]).

#![allow(dead_code, clippy::unwrap_used, clippy::expect_used)] // not every test uses every helper

pub mod forger;
pub mod hosts;
pub mod needs;
pub mod observer;
pub mod pair;
pub mod process;
pub mod rerun_sdk;
pub mod secure;

pub use process::*;

impl Agent {
    /// Starts `slidewire <args>` with warnings-only logs.
    pub fn spawn(args: &[&str]) -> Self {
        Self::spawn_logging(args, "warn", None)
    }

    /// Starts `slidewire <args>` with `RUST_LOG=rust_log`, its log (stderr) into `log` if given.
    pub fn spawn_logging(args: &[&str], rust_log: &str, log: Option<&std::path::Path>) -> Self {
        Self::spawn_program(env!("CARGO_BIN_EXE_slidewire").as_ref(), args, rust_log, log)
    }
}

/// What `tests/python/check_recording.py` (Rerun's own reader, in the pinned SDK) reports about
/// a recording: entities with their distinct samples, and per robot its metrics, properties
/// and events.
pub fn inspect(rrd: &std::path::Path, robots: &[&str]) -> serde_json::Value {
    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/python/check_recording.py");
    let out = std::process::Command::new(rerun_sdk::python_bin().join("python"))
        .arg(script)
        .arg(rrd)
        .args(robots)
        .output()
        .unwrap();
    assert!(out.status.success(), "reader failed: {}", String::from_utf8_lossy(&out.stderr));
    serde_json::from_slice(&out.stdout).unwrap()
}

/// A shipped configuration file (`config/<rel>`).
pub fn config(rel: &str) -> String {
    std::path::Path::new(env!("CARGO_MANIFEST_DIR"))
        .join("config")
        .join(rel)
        .to_string_lossy()
        .into_owned()
}

/// What a forger who reads the bus sends for the live state `s`: a command answering it with
/// `torque`, copying its robot, run, sample number and bound controller (or `fallback_id` when
/// nobody is bound yet), as PROTOCOL.md lets anyone build one.
pub fn forged_answer(
    s: &slidewire_protocol::StateSample,
    torque: [f64; 2],
    fallback_id: u64,
) -> slidewire_protocol::Command {
    slidewire_protocol::Command {
        robot: s.robot.clone(),
        run_id: s.run_id,
        controller_id: if s.bound_controller == 0 { fallback_id } else { s.bound_controller },
        k: s.k,
        computed_from_k: s.k,
        torque_nm: Some(torque),
        state_send_time_ns: s.send_time_ns,
        recv_time_ns: s.send_time_ns,
        send_time_ns: s.send_time_ns,
    }
}

/// What a naive forger sends for the live state `s`: [`forged_answer`] with a made-up run id
/// and controller id.
pub fn naive_answer(
    s: &slidewire_protocol::StateSample,
    torque: [f64; 2],
) -> slidewire_protocol::Command {
    let ids = (slidewire_protocol::fresh_id(), slidewire_protocol::fresh_id());
    slidewire_protocol::Command {
        run_id: ids.0,
        controller_id: ids.1,
        ..forged_answer(s, torque, 0)
    }
}

/// The applied torques of the offline run of the paper's scenario, `samples` long.
pub fn offline_torques(
    kind: slidewire_controller::ControllerKind,
    saturation: Option<f64>,
    samples: usize,
) -> Vec<[f64; 2]> {
    let mut out = Vec::new();
    let scenario = slidewire::sim::scenario::Scenario::paper()
        .with_saturation(saturation)
        .with_duration(samples as f64 * 1e-3);
    slidewire::sim::studies::run_offline(
        &slidewire::sim::studies::RunSpec::new(kind.law(), saturation),
        &scenario,
        &slidewire_controller::ParamSet::defaults(),
        0,
        &mut |s| out.push([s.tau_applied_nm[0], s.tau_applied_nm[1]]),
    )
    .unwrap();
    out
}

// The shape of every `--json` report (README, "JSON reports"), shared by the tests that check it.

/// The top-level keys of every report.
pub const REPORT_KEYS: [&str; 10] = [
    "schema",
    "command",
    "scenario",
    "runs",
    "network",
    "robots",
    "recording",
    "sweep",
    "interrupted",
    "error",
];

/// The keys of `scenario`.
pub const SCENARIO_KEYS: [&str; 13] = [
    "duration_s",
    "control_period_s",
    "substeps",
    "actuator_limit_nm",
    "safe_torque",
    "settling_tolerance_rad",
    "initial",
    "arm",
    "nominal",
    "disturbance",
    "reference",
    "samples",
    "parameters",
];

/// The keys of every entry of `runs`.
pub const RUN_KEYS: [&str; 18] = [
    "name",
    "controller",
    "saturation",
    "plant",
    "samples",
    "iae",
    "eci",
    "aice",
    "settling_time",
    "settling_tolerance_rad",
    "max_abs_e_after_1s",
    "max_abs_e_after_2s",
    "max_abs_tau",
    "final_b_hat",
    "final_zeta",
    "delay_samples",
    "fixed_time_bounds",
    "cell",
];
