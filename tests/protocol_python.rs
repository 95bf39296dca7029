//! PROTOCOL.md is precise enough for another language: the dependency-free Python decoder in
//! `protocol/python/` reads what the Rust encoder writes, field for field.

#![allow(clippy::unwrap_used, clippy::expect_used)] // tests may unwrap

use std::process::Command as Process;

use slidewire_protocol::messages::ScenarioInfo;
use slidewire_protocol::*;

#[test]
fn the_python_decoder_reads_every_message_the_rust_encoder_writes() {
    let dir = std::env::temp_dir().join(format!("slidewire-pywire-{}", std::process::id()));
    std::fs::create_dir_all(&dir).unwrap();
    let messages: Vec<(Vec<u8>, serde_json::Value)> = vec![
        {
            let m = StateSample {
                robot: "arm1".into(),
                run_id: u64::MAX,
                k: 300,
                t_s: 0.3,
                q_rad: [1.0, -1.5],
                qdot_rad_s: [0.125, 3.0e-9],
                tau_applied_prev_nm: [-50.0, 12.5],
                bound_controller: 0x8000_0000_0000_0001,
                send_time_ns: 1_765_000_000_123_456_789,
            };
            (
                encode(&m).unwrap(),
                serde_json::json!({"kind": "StateSample", "message": {
                "robot": "arm1", "run_id": u64::MAX, "k": 300, "t_s": 0.3, "q_rad": [1.0, -1.5], "qdot_rad_s": [0.125, 3.0e-9],
                "tau_applied_prev_nm": [-50.0, 12.5], "bound_controller": 0x8000_0000_0000_0001u64,
                "send_time_ns": 1_765_000_000_123_456_789u64}}),
            )
        },
        {
            let m = Command {
                robot: "arm1".into(),
                run_id: 1,
                controller_id: 127,
                k: 300,
                computed_from_k: 298,
                torque_nm: Some([1234.5, -0.001]),
                state_send_time_ns: 1,
                recv_time_ns: 200,
                send_time_ns: 40_000,
            };
            (
                encode(&m).unwrap(),
                serde_json::json!({"kind": "Command", "message": {
                "robot": "arm1", "run_id": 1, "controller_id": 127, "k": 300, "computed_from_k": 298, "torque_nm": [1234.5, -0.001],
                "state_send_time_ns": 1, "recv_time_ns": 200, "send_time_ns": 40_000}}),
            )
        },
        {
            let m = ControllerTelemetry {
                robot: "r".into(),
                run_id: 128,
                controller_id: 16_384,
                k: 7,
                t_s: 0.007,
                q_ref_rad: [0.2, 2.0],
                qdot_ref_rad_s: [0.01, -0.02],
                e_rad: [0.8, -0.5],
                edot_rad_s: [0.0, 1.0],
                s: [1.4, -0.75],
                eta: 12.5,
                b_hat: Some([0.1, 0.2, 0.3]),
                zeta: None,
                tau_sa_nm: [-0.003, 0.0],
                delta_u_nm: Some([950.0, -1200.0]),
                tau_cmd_nm: [1000.0, -1250.0],
                compute_time_ns: 310,
                states_missed: 4,
                states_rejected: 5,
                state_queue_drops: 6,
                signals: vec![
                    Signal { name: "integral_1".into(), value: -0.25 },
                    Signal { name: "kp-eff".into(), value: 300.0 },
                ],
            };
            (
                encode(&m).unwrap(),
                serde_json::json!({"kind": "ControllerTelemetry", "message": {
                "robot": "r", "run_id": 128, "controller_id": 16_384, "k": 7, "t_s": 0.007, "q_ref_rad": [0.2, 2.0], "qdot_ref_rad_s": [0.01, -0.02],
                "e_rad": [0.8, -0.5], "edot_rad_s": [0.0, 1.0], "s": [1.4, -0.75], "eta": 12.5,
                "b_hat": [0.1, 0.2, 0.3], "zeta": null, "tau_sa_nm": [-0.003, 0.0], "delta_u_nm": [950.0, -1200.0],
                "tau_cmd_nm": [1000.0, -1250.0], "compute_time_ns": 310, "states_missed": 4,
                "states_rejected": 5, "state_queue_drops": 6,
                "signals": [{"name": "integral_1", "value": -0.25}, {"name": "kp-eff", "value": 300.0}]}}),
            )
        },
        {
            let m = PlantTelemetry {
                robot: "arm1".into(),
                run_id: 2,
                k: 9999,
                t_s: 9.999,
                tau_cmd_nm: [1.0, 2.0],
                tau_applied_nm: [1.0, 2.0],
                command_from_k: Some(9998),
                watchdog: WatchdogState::Tripped,
                rtt_us: Some(61.5),
                one_way_state_us: None,
                one_way_cmd_us: Some(30.0),
                clock_offset_us: Some(-0.5),
                period_lateness_us: None,
                deadline_misses: 3,
                late_commands: 200,
                timeouts: 1,
                watchdog_trips: 1,
                rejected: RejectCounts {
                    malformed: 1,
                    wrong_version: 2,
                    wrong_robot: 3,
                    non_finite: 4,
                    implausible: 7,
                    stale: 5,
                    future: 600,
                    foreign_controller: 8,
                    wrong_run: 9,
                },
                bound_controller: 10,
                commands_missed: 11,
                command_queue_drops: 12,
                rtt_summary: Some(DelaySummary {
                    count: 10,
                    p50_us: 60.0,
                    p90_us: 80.0,
                    p99_us: 120.0,
                    max_us: 900.0,
                }),
            };
            (
                encode(&m).unwrap(),
                serde_json::json!({"kind": "PlantTelemetry", "message": {
                "robot": "arm1", "run_id": 2, "k": 9999, "t_s": 9.999, "tau_cmd_nm": [1.0, 2.0], "tau_applied_nm": [1.0, 2.0],
                "command_from_k": 9998, "watchdog": "Tripped", "rtt_us": 61.5, "one_way_state_us": null,
                "one_way_cmd_us": 30.0, "clock_offset_us": -0.5, "period_lateness_us": null, "deadline_misses": 3,
                "late_commands": 200, "timeouts": 1, "watchdog_trips": 1,
                "rejected": {"malformed": 1, "wrong_version": 2, "wrong_robot": 3, "non_finite": 4, "implausible": 7,
                    "stale": 5, "future": 600, "foreign_controller": 8, "wrong_run": 9},
                "bound_controller": 10, "commands_missed": 11, "command_queue_drops": 12,
                "rtt_summary": {"count": 10, "p50_us": 60.0, "p90_us": 80.0, "p99_us": 120.0, "max_us": 900.0}}}),
            )
        },
        {
            let m = RunInfo {
                protocol_version: PROTOCOL_VERSION,
                robot: "arm1".into(),
                agent: AgentKind::Plant,
                run_id: 3,
                instance_id: 3,
                scenario: Some(ScenarioInfo {
                    duration_s: 10.0,
                    control_period_s: 0.001,
                    substeps: 10,
                    torque_limit_nm: Some(50.0),
                    q0_rad: [1.0, 1.5],
                    qdot0_rad_s: [0.0, 0.0],
                    mode: LoopMode::RealTime,
                    details_json: "{\"disturbance\":\"paper\"}".into(),
                    scenario_toml: "[plant]\nsubsteps = 10\n".into(),
                }),
                controller: None,
                parameters_toml: "ζ = 1".into(),
                started_time_ns: 5,
                software_version: "0.1.0".into(),
            };
            (
                encode(&m).unwrap(),
                serde_json::json!({"kind": "RunInfo", "message": {
                "protocol_version": PROTOCOL_VERSION, "robot": "arm1", "agent": "Plant", "run_id": 3, "instance_id": 3,
                "scenario": {"duration_s": 10.0, "control_period_s": 0.001, "substeps": 10, "torque_limit_nm": 50.0,
                    "q0_rad": [1.0, 1.5], "qdot0_rad_s": [0.0, 0.0], "mode": "RealTime",
                    "details_json": "{\"disturbance\":\"paper\"}", "scenario_toml": "[plant]\nsubsteps = 10\n"},
                "controller": null, "parameters_toml": "ζ = 1", "started_time_ns": 5, "software_version": "0.1.0"}}),
            )
        },
    ];
    let mut paths = Vec::new();
    for (i, (bytes, _)) in messages.iter().enumerate() {
        let p = dir.join(format!("{i}.bin"));
        std::fs::write(&p, bytes).unwrap();
        paths.push(p);
    }
    // And two payloads it must refuse.
    let truncated = dir.join("truncated.bin");
    std::fs::write(&truncated, &messages[1].0[..messages[1].0.len() - 3]).unwrap();
    let mut other = messages[0].0.clone();
    other[2] = 7;
    let other_version = dir.join("other.bin");
    std::fs::write(&other_version, other).unwrap();

    let script = concat!(env!("CARGO_MANIFEST_DIR"), "/protocol/python/slidewire_wire.py");
    let out = Process::new("python3")
        .arg(script)
        .args(&paths)
        .arg(&truncated)
        .arg(&other_version)
        .output()
        .unwrap();
    assert!(out.status.success(), "{}", String::from_utf8_lossy(&out.stderr));
    let decoded: Vec<serde_json::Value> = serde_json::from_slice(&out.stdout).unwrap();
    for (i, (_, expected)) in messages.iter().enumerate() {
        assert_eq!(&decoded[i], expected, "message {i}");
    }
    assert!(decoded[messages.len()]["error"].as_str().unwrap().contains("truncated"));
    assert!(decoded[messages.len() + 1]["error"].as_str().unwrap().contains("protocol version 7"));
    let _ = std::fs::remove_dir_all(dir);
}
