//! Property test of the plant's command gate: random and mutated commands (valid bytes changed
//! one byte at a time, forged ids, absurd torques) never panic it, and whatever it accepts is a
//! command it may apply: this robot, this run, the bound controller, a finite torque within
//! the plausible bound, answering a state already published.
//!
//! Cases: `SLIDEWIRE_FUZZ_CASES` (default 100 000, what CI runs), as the protocol's decoders.

#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)] // tests may unwrap

use proptest::prelude::*;
use proptest::test_runner::{Config, FileFailurePersistence};
use slidewire_plant::supervisor::CommandGate;
use slidewire_protocol::plausible::MAX_ABS_TORQUE_NM;
use slidewire_protocol::{Command, decode, encode};

const RUN: u64 = 0x5eed;
const BOUND: u64 = 0xb0b;

fn config() -> Config {
    let cases =
        std::env::var("SLIDEWIRE_FUZZ_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(100_000);
    Config {
        cases,
        failure_persistence: Some(Box::new(FileFailurePersistence::Off)),
        ..Config::default()
    }
}

fn torque() -> impl Strategy<Value = f64> {
    prop_oneof![
        any::<f64>(),
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(MAX_ABS_TORQUE_NM),
        Just(-MAX_ABS_TORQUE_NM * 1.000_001),
        -2000.0..2000.0f64
    ]
}

fn command() -> impl Strategy<Value = Command> {
    let run = prop_oneof![Just(RUN), any::<u64>()];
    let ctrl = prop_oneof![Just(BOUND), any::<u64>()];
    let robot = prop_oneof![Just("arm1".to_owned()), "[a-z0-9]{0,6}"];
    (robot, run, ctrl, 0..200u64, 0..200u64, proptest::option::of([torque(), torque()])).prop_map(
        |(robot, run_id, controller_id, k, from, torque_nm)| Command {
            robot,
            run_id,
            controller_id,
            k,
            computed_from_k: from,
            torque_nm,
            state_send_time_ns: 1,
            recv_time_ns: 2,
            send_time_ns: 3,
        },
    )
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn the_gate_accepts_only_what_the_plant_may_apply(
        c in command(),
        flip in proptest::option::of((any::<usize>(), 1..=255u8)),
        published in 0..200u64,
    ) {
        let mut gate = CommandGate::new("arm1", RUN);
        // Bind the controller first, as a run does (with a torque: nothing else binds).
        let first = Command {
            robot: "arm1".into(),
            run_id: RUN,
            controller_id: BOUND,
            k: 0,
            computed_from_k: 0,
            torque_nm: Some([0.0, 0.0]),
            state_send_time_ns: 0,
            recv_time_ns: 0,
            send_time_ns: 0,
        };
        prop_assert!(gate.check(&encode(&first).unwrap(), Some(0)).is_ok());
        let mut bytes = encode(&c).unwrap();
        if let Some((i, b)) = flip {
            let n = bytes.len();
            bytes[i % n] ^= b;
        }
        if let Ok(v) = gate.check(&bytes, Some(published)) {
            let sent: Command = decode(&bytes).unwrap();
            prop_assert_eq!(sent.robot.as_str(), "arm1");
            prop_assert_eq!(sent.run_id, RUN);
            prop_assert_eq!(v.controller_id, BOUND);
            prop_assert!(v.k <= published && v.computed_from_k <= v.k);
            if let Some(t) = v.torque_nm {
                prop_assert!(t.iter().all(|x| x.is_finite() && x.abs() <= MAX_ABS_TORQUE_NM));
            }
        }
        let r = gate.rejected();
        prop_assert_eq!(r.total() + gate.accepted(), 2, "every command is counted once");
    }
}
