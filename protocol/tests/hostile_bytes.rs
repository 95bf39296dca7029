//! Property tests: every decoder and every plausibility check, fed random and mutated bytes,
//! never panics and never accepts a malformed message.
//!
//! "Accepted" means [`decode`] returned a message; a malformed input is one that is not the
//! canonical encoding of the message it decodes to. So the property is: whatever decodes,
//! re-encodes to exactly the input. Plausibility checks must simply return, whatever the value.
//!
//! Cases per property: `SLIDEWIRE_FUZZ_CASES` (default 100 000, what CI runs; the README's
//! "Hostile input" shows a longer run for use outside CI).

#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)] // tests may unwrap

use proptest::prelude::*;
use proptest::test_runner::{Config, FileFailurePersistence};
use slidewire_protocol::plausible::{check_run_end, check_run_info, check_state, check_torque};
use slidewire_protocol::wire::{HEADER_LEN, MAGIC};
use slidewire_protocol::*;

fn config() -> Config {
    let cases =
        std::env::var("SLIDEWIRE_FUZZ_CASES").ok().and_then(|v| v.parse().ok()).unwrap_or(100_000);
    Config {
        cases,
        failure_persistence: Some(Box::new(FileFailurePersistence::Off)),
        ..Config::default()
    }
}

fn f64_any() -> impl Strategy<Value = f64> {
    prop_oneof![
        any::<f64>(),
        Just(f64::NAN),
        Just(f64::INFINITY),
        Just(-0.0),
        -10.0..10.0f64,
        Just(1e300)
    ]
}

fn pair() -> impl Strategy<Value = [f64; 2]> {
    [f64_any(), f64_any()]
}

fn robot() -> impl Strategy<Value = String> {
    prop_oneof![Just("arm1".to_owned()), "[a-z0-9_-]{0,12}", any::<String>()]
}

fn state() -> impl Strategy<Value = StateSample> {
    let ids = (any::<u64>(), any::<u64>());
    (robot(), ids, any::<u64>(), f64_any(), pair(), pair(), pair(), any::<u64>()).prop_map(
        |(
            robot,
            (run_id, bound_controller),
            k,
            t_s,
            q_rad,
            qdot_rad_s,
            tau_applied_prev_nm,
            send_time_ns,
        )| StateSample {
            robot,
            run_id,
            k,
            t_s,
            q_rad,
            qdot_rad_s,
            tau_applied_prev_nm,
            bound_controller,
            send_time_ns,
        },
    )
}

fn command() -> impl Strategy<Value = Command> {
    let ids = (any::<u64>(), any::<u64>());
    (robot(), ids, any::<u64>(), any::<u64>(), proptest::option::of(pair()), any::<[u64; 3]>())
        .prop_map(|(robot, (run_id, controller_id), k, computed_from_k, torque_nm, t)| Command {
            robot,
            run_id,
            controller_id,
            k,
            computed_from_k,
            torque_nm,
            state_send_time_ns: t[0],
            recv_time_ns: t[1],
            send_time_ns: t[2],
        })
}

/// A byte-level mutation of a valid encoding: flip, set, insert, delete or truncate.
#[derive(Clone, Debug)]
enum Mutation {
    Flip(usize, u8),
    Set(usize, u8),
    Insert(usize, u8),
    Delete(usize),
    Truncate(usize),
}

fn mutations() -> impl Strategy<Value = Vec<Mutation>> {
    let one = prop_oneof![
        (any::<usize>(), 1..=255u8).prop_map(|(i, b)| Mutation::Flip(i, b)),
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Mutation::Set(i, b)),
        (any::<usize>(), any::<u8>()).prop_map(|(i, b)| Mutation::Insert(i, b)),
        any::<usize>().prop_map(Mutation::Delete),
        any::<usize>().prop_map(Mutation::Truncate),
    ];
    proptest::collection::vec(one, 1..4)
}

fn mutate(mut bytes: Vec<u8>, ms: &[Mutation]) -> Vec<u8> {
    for m in ms {
        let n = bytes.len().max(1);
        match *m {
            Mutation::Flip(i, b) if !bytes.is_empty() => bytes[i % n] ^= b,
            Mutation::Set(i, b) if !bytes.is_empty() => bytes[i % n] = b,
            Mutation::Insert(i, b) => bytes.insert(i % (bytes.len() + 1), b),
            Mutation::Delete(i) if !bytes.is_empty() => {
                bytes.remove(i % n);
            }
            Mutation::Truncate(i) => bytes.truncate(i % (bytes.len() + 1)),
            _ => {}
        }
    }
    bytes
}

/// The property every decoder must have on `bytes`.
fn decodes_only_canonically<M: WireMessage>(bytes: &[u8]) -> Result<Option<M>, TestCaseError> {
    match decode::<M>(bytes) {
        Ok(msg) => {
            let again = encode(&msg).map_err(|e| TestCaseError::fail(e.to_string()))?;
            prop_assert_eq!(again.as_slice(), bytes, "accepted a non-canonical encoding");
            Ok(Some(msg))
        }
        Err(_) => Ok(None),
    }
}

/// Random bytes behind a valid header of `kind` (so the body decoder is exercised).
fn framed(kind: MessageKind, body: &[u8]) -> Vec<u8> {
    let mut v = MAGIC.to_vec();
    v.push(PROTOCOL_VERSION);
    v.push(kind as u8);
    v.extend_from_slice(body);
    v
}

proptest! {
    #![proptest_config(config())]

    #[test]
    fn random_bytes_never_decode_as_anything_malformed(
        body in proptest::collection::vec(any::<u8>(), 0..160),
        raw in any::<bool>(),
    ) {
        let bytes = |kind| if raw { body.clone() } else { framed(kind, &body) };
        if let Some(s) = decodes_only_canonically::<StateSample>(&bytes(MessageKind::State))? {
            let _ = check_state(&s, "arm1", 1e-3);
        }
        if let Some(c) = decodes_only_canonically::<Command>(&bytes(MessageKind::Command))? {
            let _ = check_torque(c.torque_nm);
        }
        decodes_only_canonically::<ControllerTelemetry>(&bytes(MessageKind::ControllerTelemetry))?;
        decodes_only_canonically::<PlantTelemetry>(&bytes(MessageKind::PlantTelemetry))?;
        if let Some(i) = decodes_only_canonically::<RunInfo>(&bytes(MessageKind::RunInfo))? {
            let _ = check_run_info(&i, "arm1", AgentKind::Plant);
        }
        if let Some(e) = decodes_only_canonically::<RunEnd>(&bytes(MessageKind::RunEnd))? {
            let _ = check_run_end(&e, "arm1", Some(10_000));
        }
    }

    #[test]
    fn mutated_states_are_canonical_or_refused(s in state(), ms in mutations()) {
        let good = encode(&s).unwrap();
        let back = decodes_only_canonically::<StateSample>(&good)?.unwrap();
        prop_assert_eq!(encode(&back).unwrap(), good.clone(), "round trip, bit for bit");
        let bad = mutate(good, &ms);
        if let Some(m) = decodes_only_canonically::<StateSample>(&bad)? {
            // Whatever decodes is then judged for plausibility, which never panics and
            // accepts only bounded, finite, on-time states.
            if check_state(&m, "arm1", 1e-3).is_ok() {
                prop_assert!(m.q_rad.iter().chain(&m.qdot_rad_s).all(|v| v.is_finite()));
                prop_assert!(m.qdot_rad_s.iter().all(|v| v.abs() <= plausible::MAX_ABS_QDOT_RAD_S));
                prop_assert_eq!(m.robot.as_str(), "arm1");
            }
        }
    }

    #[test]
    fn mutated_commands_are_canonical_or_refused(c in command(), ms in mutations()) {
        let good = encode(&c).unwrap();
        prop_assert!(decodes_only_canonically::<Command>(&good)?.is_some());
        let bad = mutate(good, &ms);
        if let Some(m) = decodes_only_canonically::<Command>(&bad)?
            && check_torque(m.torque_nm).is_ok()
        {
            prop_assert!(m.torque_nm.iter().flatten().all(|t| t.is_finite()));
        }
    }

    #[test]
    fn mutated_run_descriptions_are_canonical_or_refused(
        period in f64_any(),
        substeps in any::<u32>(),
        limit in proptest::option::of(f64_any()),
        text in any::<String>(),
        ms in mutations(),
    ) {
        let info = RunInfo {
            protocol_version: PROTOCOL_VERSION,
            robot: "arm1".into(),
            agent: AgentKind::Plant,
            run_id: 7,
            instance_id: 7,
            scenario: Some(ScenarioInfo {
                duration_s: 10.0,
                control_period_s: period,
                substeps,
                torque_limit_nm: limit,
                q0_rad: [1.0, 1.5],
                qdot0_rad_s: [0.0, 0.0],
                mode: LoopMode::Lockstep,
                details_json: text,
                scenario_toml: String::new(),
            }),
            controller: None,
            parameters_toml: String::new(),
            started_time_ns: 1,
            software_version: "0.1.0".into(),
        };
        let good = encode(&info).unwrap();
        prop_assert!(decodes_only_canonically::<RunInfo>(&good)?.is_some());
        let bad = mutate(good, &ms);
        if let Some(m) = decodes_only_canonically::<RunInfo>(&bad)?
            && check_run_info(&m, "arm1", AgentKind::Plant).is_ok()
        {
            let s = m.scenario.unwrap();
            prop_assert!(s.control_period_s > 0.0 && s.control_period_s <= 1.0);
            prop_assert!(s.substeps >= 1);
            prop_assert!(m.run_id != 0 && m.instance_id != 0);
        }
    }
}

#[test]
fn the_header_length_is_what_the_framing_assumes() {
    assert_eq!(framed(MessageKind::State, &[]).len(), HEADER_LEN);
}
