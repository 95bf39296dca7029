//! The test vectors of PROTOCOL.md: `protocol/vectors/v5.json` holds, for every message kind, payloads
//! with what they decode to, and payloads a receiver must refuse with the reason it refuses them.
//! This test checks the committed file against the Rust codec (every valid vector decodes to its
//! message and re-encodes to its bytes; every invalid one is refused for its reason), checks
//! the annotated example in PROTOCOL.md against it, and runs the Python codec's own test over the
//! same file (`python/tests/test_wire.py`, on `python/slidewire/wire.py`), so the spec, the Rust codec and a codec
//! written from the spec alone agree byte for byte.
//!
//! The vectors are built here; regenerate deliberately (a protocol change, which bumps the
//! version): `SLIDEWIRE_BLESS_VECTORS=1 cargo test --release -p slidewire-protocol --test vectors`.

#![allow(clippy::unwrap_used, clippy::expect_used, missing_docs)] // tests may unwrap

use std::path::PathBuf;
use std::process::Command as Process;

use serde::Serialize;
use serde_json::{Value, json};
use slidewire_protocol::wire::{MAX_LOOP_MESSAGE_LEN, MessageKind};
use slidewire_protocol::*;

const BLESS_VAR: &str = "SLIDEWIRE_BLESS_VECTORS";

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

fn vectors_path() -> PathBuf {
    root().join("vectors/v5.json")
}

fn hex(bytes: &[u8]) -> String {
    bytes.iter().map(|b| format!("{b:02x}")).collect()
}

fn unhex(text: &str) -> Vec<u8> {
    (0..text.len()).step_by(2).map(|i| u8::from_str_radix(&text[i..i + 2], 16).unwrap()).collect()
}

fn state() -> StateSample {
    StateSample {
        robot: "arm1".into(),
        run_id: u64::MAX,
        k: 300,
        t_s: 0.3,
        q_rad: [1.0, -1.5],
        qdot_rad_s: [0.125, 3.0e-9],
        tau_applied_prev_nm: [-50.0, 12.5],
        bound_controller: 0x8000_0000_0000_0001,
        send_time_ns: 1_765_000_000_123_456_789,
    }
}

fn command() -> Command {
    Command {
        robot: "arm1".into(),
        run_id: 1,
        controller_id: 127,
        k: 300,
        computed_from_k: 298,
        torque_nm: Some([1234.5, -0.001]),
        state_send_time_ns: 1,
        recv_time_ns: 200,
        send_time_ns: 40_000,
    }
}

fn controller_telemetry() -> ControllerTelemetry {
    ControllerTelemetry {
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
    }
}

fn plant_telemetry() -> PlantTelemetry {
    PlantTelemetry {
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
            unauthenticated: 13,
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
    }
}

fn plant_info() -> RunInfo {
    RunInfo {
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
        parameters_toml: String::new(),
        started_time_ns: 5,
        software_version: "0.1.0".into(),
    }
}

fn controller_info() -> RunInfo {
    RunInfo {
        agent: AgentKind::Controller,
        run_id: 0,
        instance_id: 0x0123_4567_89ab_cdef,
        scenario: None,
        controller: Some("anfsmc-as".into()),
        parameters_toml: "zeta = 1.0\n# ζ of eq. (74)\n".into(),
        ..plant_info()
    }
}

/// One valid vector: its name, kind, bytes and message as JSON.
fn valid<M: WireMessage + Serialize>(name: &str, m: &M) -> Value {
    let bytes = encode(m).unwrap();
    json!({"name": name, "kind": kind_name(M::KIND), "hex": hex(&bytes),
        "message": serde_json::to_value(m).unwrap()})
}

fn kind_name(kind: MessageKind) -> &'static str {
    match kind {
        MessageKind::State => "StateSample",
        MessageKind::Command => "Command",
        MessageKind::ControllerTelemetry => "ControllerTelemetry",
        MessageKind::PlantTelemetry => "PlantTelemetry",
        MessageKind::RunInfo => "RunInfo",
        MessageKind::RunEnd => "RunEnd",
    }
}

/// One authentication vector: the tag a holder of `key` attaches to `payload` on `key_expr`.
fn auth(name: &str, key: &[u8; 32], key_expr: &str, payload: &[u8]) -> Value {
    let tag = AuthKey::from_bytes(*key).tag(key_expr, payload);
    json!({"name": name, "key": hex(key), "key_expr": key_expr, "payload": hex(payload),
        "tag": hex(&tag)})
}

/// One payload a receiver expecting `expected` refuses for `reason`.
fn invalid(name: &str, expected: MessageKind, bytes: &[u8], reason: &str, why: &str) -> Value {
    json!({"name": name, "expected": kind_name(expected), "hex": hex(bytes), "error": reason,
        "why": why})
}

/// A body written field by field, for the payloads no encoder writes.
#[derive(Default)]
struct Body(Vec<u8>);

impl Body {
    fn header(kind: u8) -> Self {
        Self(vec![b'S', b'W', PROTOCOL_VERSION, kind])
    }
    fn raw(mut self, bytes: &[u8]) -> Self {
        self.0.extend_from_slice(bytes);
        self
    }
    fn varint(mut self, mut v: u64) -> Self {
        loop {
            let b = (v & 0x7f) as u8;
            v >>= 7;
            if v == 0 {
                self.0.push(b);
                return self;
            }
            self.0.push(b | 0x80);
        }
    }
    fn string(self, s: &str) -> Self {
        self.varint(s.len() as u64).raw(s.as_bytes())
    }
    fn f64s(mut self, n: usize) -> Self {
        for _ in 0..n {
            self.0.extend_from_slice(&0.0f64.to_le_bytes());
        }
        self
    }
}

/// A `StateSample` of robot "a", run 1, every number 0, with `k` given as raw bytes.
fn state_with_k(k: &[u8]) -> Vec<u8> {
    Body::header(1).string("a").varint(1).raw(k).f64s(7).varint(0).varint(0).0
}

fn build() -> Value {
    let state_bytes = encode(&state()).unwrap();
    let command_bytes = encode(&command()).unwrap();
    let mut bad_magic = state_bytes.clone();
    bad_magic[1] = b'X';
    let mut old_version = state_bytes.clone();
    old_version[2] = PROTOCOL_VERSION - 1;
    let mut trailing = state_bytes.clone();
    trailing.push(0);
    let long_robot = "a".repeat(MAX_LOOP_MESSAGE_LEN);
    let too_long = Body::header(1).string(&long_robot).varint(1).varint(0).f64s(7).raw(&[0, 0]).0;
    let mut torque_tag = command_bytes.clone();
    // robot (5 bytes), run_id, controller_id, k (2), computed_from_k (2): the option tag follows.
    let tag_at = 4 + 5 + 1 + 1 + 2 + 2;
    assert_eq!(torque_tag[tag_at], 1);
    torque_tag[tag_at] = 2;
    let run_info_start =
        |agent: u8| Body::header(5).raw(&[PROTOCOL_VERSION]).string("a").raw(&[agent]);
    json!({
        "protocol_version": PROTOCOL_VERSION,
        "about": "Test vectors of the slidewire wire protocol (protocol/PROTOCOL.md, \"Test vectors\"). `valid`: payloads and the message each decodes to (JSON: structs as objects with the field names, arrays as lists, None as null, enums by variant name); encoding the message gives exactly the payload. `invalid`: payloads a receiver expecting `expected` must refuse, with the reason (`error`) it refuses them for. `auth`: the authentication tag (the zenoh attachment) a holder of `key` sends with `payload` on `key_expr` (PROTOCOL.md, \"Authentication\").",
        "valid": [
            valid("state-sample", &state()),
            valid("command", &command()),
            valid("command-without-torque", &Command { torque_nm: None, computed_from_k: 300, ..command() }),
            valid("controller-telemetry", &controller_telemetry()),
            valid("controller-telemetry-paper-law", &ControllerTelemetry { zeta: Some([0.006, -0.006]), signals: vec![], ..controller_telemetry() }),
            valid("plant-telemetry", &plant_telemetry()),
            valid("plant-telemetry-safe-torque", &PlantTelemetry {
                command_from_k: None, watchdog: WatchdogState::Ok, rtt_us: None, one_way_cmd_us: None,
                clock_offset_us: None, period_lateness_us: Some(12.25), rtt_summary: None,
                ..plant_telemetry()
            }),
            valid("run-info-plant", &plant_info()),
            valid("run-info-controller", &controller_info()),
            valid("run-end", &RunEnd { robot: "arm1".into(), run_id: 0x0123_4567_89ab_cdef, states: 3_001, samples: 3_000, reason: EndReason::Interrupted }),
        ],
        "auth": [
            auth("state-sample-tag", &[0x42; 32], "slidewire/arm1/state", &state_bytes),
            auth("command-tag", &[0x42; 32], "slidewire/arm1/cmd", &command_bytes),
            auth("command-tag-other-prefix", &[0x42; 32], "lab/slidewire/arm1/cmd", &command_bytes),
        ],
        "invalid": [
            invalid("too-short", MessageKind::State, &state_bytes[..3], "too_short", "3 bytes: shorter than the envelope"),
            invalid("bad-magic", MessageKind::State, &bad_magic, "bad_magic", "\"SX\" instead of \"SW\""),
            invalid("version-4", MessageKind::State, &old_version, "version_mismatch", "a version 4 envelope"),
            invalid("unknown-kind", MessageKind::State, &[b'S', b'W', PROTOCOL_VERSION, 9], "unknown_kind", "kind 9"),
            invalid("command-on-the-state-key", MessageKind::State, &command_bytes, "wrong_kind", "a Command where a StateSample is expected"),
            invalid("state-too-long", MessageKind::State, &too_long, "too_long", "a 1024-byte robot id makes it longer than any loop message may be (checked before the body is read)"),
            invalid("truncated", MessageKind::Command, &command_bytes[..command_bytes.len() - 3], "malformed", "the last 3 bytes are missing"),
            invalid("trailing-byte", MessageKind::State, &trailing, "trailing_bytes", "one byte after the body"),
            invalid("overlong-varint", MessageKind::State, &state_with_k(&[0x80, 0x00]), "non_canonical", "k = 0 written in two bytes (80 00)"),
            invalid("overlong-varint-9", MessageKind::State, &state_with_k(&[0x89, 0x00]), "non_canonical", "k = 9 written in two bytes (89 00)"),
            invalid("u64-overflow-last-byte", MessageKind::State, &state_with_k(&[0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0xff, 0x02]), "malformed", "a tenth varint byte above 1 overflows a u64"),
            invalid("u64-eleven-bytes", MessageKind::State, &state_with_k(&[0x80, 0x80, 0x80, 0x80, 0x80, 0x80, 0x80, 0x80, 0x80, 0x80, 0x00]), "malformed", "a varint of 11 bytes"),
            invalid("option-tag-2", MessageKind::Command, &torque_tag, "malformed", "the torque's option tag is 2"),
            invalid("enum-index-3", MessageKind::RunInfo, &run_info_start(3).varint(1).varint(1).raw(&[0, 0]).string("").varint(0).string("").0, "malformed", "agent 3: there are three agents"),
            invalid("u32-overflow", MessageKind::RunInfo, &run_info_start(0).varint(1).varint(1).raw(&[1]).f64s(2).raw(&[0xff, 0xff, 0xff, 0xff, 0x10]).0, "malformed", "substeps: a fifth varint byte above 0x0f overflows a u32"),
            invalid("robot-not-utf8", MessageKind::State, &Body::header(1).varint(2).raw(&[0xc3, 0x28]).varint(1).varint(0).f64s(7).raw(&[0, 0]).0, "malformed", "the robot id is not UTF-8"),
        ],
    })
}

/// The refusal reason of a decode error, as the vectors name it.
fn reason(e: &DecodeError) -> &'static str {
    match e {
        DecodeError::TooShort { .. } => "too_short",
        DecodeError::BadMagic { .. } => "bad_magic",
        DecodeError::VersionMismatch { .. } => "version_mismatch",
        DecodeError::UnknownKind(_) => "unknown_kind",
        DecodeError::WrongKind { .. } => "wrong_kind",
        DecodeError::TooLong { .. } => "too_long",
        DecodeError::Malformed { .. } => "malformed",
        DecodeError::NonCanonical { .. } => "non_canonical",
        DecodeError::TrailingBytes { .. } => "trailing_bytes",
    }
}

/// Decodes `bytes` as `kind`, returning the message as JSON and its re-encoding.
fn decode_as(kind: &str, bytes: &[u8]) -> Result<(Value, Vec<u8>), DecodeError> {
    fn go<M: WireMessage + Serialize>(bytes: &[u8]) -> Result<(Value, Vec<u8>), DecodeError> {
        let m: M = decode(bytes)?;
        Ok((serde_json::to_value(&m).unwrap(), encode(&m).unwrap()))
    }
    match kind {
        "StateSample" => go::<StateSample>(bytes),
        "Command" => go::<Command>(bytes),
        "ControllerTelemetry" => go::<ControllerTelemetry>(bytes),
        "PlantTelemetry" => go::<PlantTelemetry>(bytes),
        "RunInfo" => go::<RunInfo>(bytes),
        "RunEnd" => go::<RunEnd>(bytes),
        other => panic!("unknown kind {other} in the vectors"),
    }
}

fn committed() -> Value {
    let built = serde_json::to_string_pretty(&build()).unwrap() + "\n";
    let path = vectors_path();
    if std::env::var_os(BLESS_VAR).is_some() {
        std::fs::create_dir_all(path.parent().unwrap()).unwrap();
        std::fs::write(&path, &built).unwrap();
    }
    let file = std::fs::read_to_string(&path).unwrap_or_default();
    assert!(
        file == built,
        "{} differs from the vectors this codec builds: a change of the wire format must bump \
         the protocol version; regenerate deliberately with {BLESS_VAR}=1 cargo test --release \
         -p slidewire-protocol --test vectors",
        path.display()
    );
    serde_json::from_str(&file).unwrap()
}

#[test]
fn every_vector_is_what_the_rust_codec_reads_and_writes() {
    let v = committed();
    let valid = v["valid"].as_array().unwrap();
    let kinds: std::collections::BTreeSet<_> =
        valid.iter().map(|x| x["kind"].as_str().unwrap()).collect();
    assert_eq!(kinds.len(), 6, "a vector for every message kind: {kinds:?}");
    for x in valid {
        let bytes = unhex(x["hex"].as_str().unwrap());
        let (msg, again) = decode_as(x["kind"].as_str().unwrap(), &bytes)
            .unwrap_or_else(|e| panic!("{}: {e}", x["name"]));
        assert_eq!(msg, x["message"], "{}", x["name"]);
        assert_eq!(again, bytes, "{}: re-encoded", x["name"]);
    }
    let mut reasons = std::collections::BTreeSet::new();
    for x in v["invalid"].as_array().unwrap() {
        let bytes = unhex(x["hex"].as_str().unwrap());
        let got = decode_as(x["expected"].as_str().unwrap(), &bytes);
        let e = got.expect_err(x["name"].as_str().unwrap());
        assert_eq!(reason(&e), x["error"], "{}: {e}", x["name"]);
        reasons.insert(reason(&e));
    }
    assert_eq!(reasons.len(), 9, "every refusal of the codec has a vector: {reasons:?}");
}

#[test]
fn every_auth_vector_is_the_tag_the_rust_code_attaches_and_checks() {
    let v = committed();
    let vectors = v["auth"].as_array().unwrap();
    assert!(vectors.len() >= 3);
    for x in vectors {
        let key: [u8; 32] = unhex(x["key"].as_str().unwrap()).try_into().unwrap();
        let key = AuthKey::from_bytes(key);
        let (expr, payload) =
            (x["key_expr"].as_str().unwrap(), unhex(x["payload"].as_str().unwrap()));
        let tag = unhex(x["tag"].as_str().unwrap());
        assert_eq!(key.tag(expr, &payload).to_vec(), tag, "{}", x["name"]);
        assert_eq!(key.verify(expr, &payload, Some(&tag)), Ok(()), "{}", x["name"]);
    }
}

/// The hex bytes of PROTOCOL.md's annotated example (the code block after the marker line):
/// every line's leading two-digit hex tokens.
fn annotated_example(doc: &str, marker: &str) -> Vec<u8> {
    let at = doc.find(marker).unwrap_or_else(|| panic!("PROTOCOL.md has no `{marker}`"));
    let block = doc[at..].split("```").nth(1).unwrap();
    let mut bytes = Vec::new();
    for line in block.lines().skip(1) {
        for token in line.split_whitespace() {
            match u8::from_str_radix(token, 16) {
                Ok(b) if token.len() == 2 => bytes.push(b),
                _ => break,
            }
        }
    }
    bytes
}

#[test]
fn protocol_md_shows_the_state_vector_byte_by_byte() {
    let v = committed();
    let doc = std::fs::read_to_string(root().join("PROTOCOL.md")).unwrap();
    let state =
        v["valid"].as_array().unwrap().iter().find(|x| x["name"] == "state-sample").unwrap();
    assert_eq!(
        hex(&annotated_example(&doc, "<!-- vector: state-sample -->")),
        state["hex"].as_str().unwrap()
    );
}

#[test]
fn the_python_codec_agrees_with_every_vector() {
    committed();
    let test = root().join("../python/tests/test_wire.py");
    let out = Process::new("python3")
        .arg(&test)
        .arg("-v")
        .output()
        .unwrap_or_else(|e| panic!("python3 (the README's requirement) does not run: {e}"));
    let log = String::from_utf8_lossy(&out.stderr);
    eprintln!("{log}");
    assert!(out.status.success(), "{} failed:\n{log}", test.display());
    assert!(log.contains("OK"), "{log}");
}
