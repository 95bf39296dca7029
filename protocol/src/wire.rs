//! The envelope: every payload on the wire is
//!
//! ```text
//! offset 0  2 bytes  magic "SW" (0x53 0x57)
//! offset 2  1 byte   protocol version (PROTOCOL_VERSION)
//! offset 3  1 byte   message kind (MessageKind)
//! offset 4  …        the message, postcard-encoded
//! ```
//!
//! Decoding never panics: truncated input, garbage, another version, another kind, trailing
//! bytes and non-canonical encodings are all [`DecodeError`] values.
//!
//! **One valid byte encoding per message.** postcard writes integers as LEB128 varints and
//! accepts overlong ones on input (`0x80 0x00` for 0); slidewire does not: a body is valid only
//! if it is byte for byte what [`encode`] writes for the decoded value, so a message has exactly
//! one encoding and two agents that agree on a value agree on its bytes. Varint limits: `u64`
//! fields take at most 10 bytes, `u32` at most 5, `u16` at most 3 (postcard's own limits); a
//! value that needs more is [`DecodeError::Malformed`], a value written longer than it needs is
//! [`DecodeError::NonCanonical`]. Both count as *malformed* in the agents' rejection counters.

use serde::Serialize;
use serde::de::DeserializeOwned;

use crate::messages::{Command, ControllerTelemetry, PlantTelemetry, RunEnd, RunInfo, StateSample};

/// The envelope's magic bytes.
pub const MAGIC: [u8; 2] = *b"SW";
/// The protocol version this crate speaks. Bumped on any incompatible change of a message.
pub const PROTOCOL_VERSION: u8 = 5;
/// Length of the envelope header, bytes.
pub const HEADER_LEN: usize = 4;

/// The kind byte of the envelope.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash)]
#[repr(u8)]
pub enum MessageKind {
    /// [`StateSample`].
    State = 1,
    /// [`Command`].
    Command = 2,
    /// [`ControllerTelemetry`].
    ControllerTelemetry = 3,
    /// [`PlantTelemetry`].
    PlantTelemetry = 4,
    /// [`RunInfo`].
    RunInfo = 5,
    /// [`RunEnd`].
    RunEnd = 6,
}

/// Longest loop message (kinds 1–4 and 6), bytes with the envelope. The largest a valid one can be is
/// a `ControllerTelemetry` with a 64-byte robot id and eight 32-byte signals, about 650 bytes.
pub const MAX_LOOP_MESSAGE_LEN: usize = 1024;
/// Longest `RunInfo`, bytes with the envelope: a scenario of
/// [`MAX_SCENARIO_TOML`](crate::plausible::MAX_SCENARIO_TOML) and 1 MiB for the rest.
pub const MAX_RUN_INFO_LEN: usize = crate::plausible::MAX_SCENARIO_TOML + (1 << 20);

impl MessageKind {
    /// The longest payload of this kind a receiver decodes (longer ones are refused unread).
    pub const fn max_len(self) -> usize {
        match self {
            Self::RunInfo => MAX_RUN_INFO_LEN,
            _ => MAX_LOOP_MESSAGE_LEN,
        }
    }

    fn from_byte(b: u8) -> Option<Self> {
        Some(match b {
            1 => Self::State,
            2 => Self::Command,
            3 => Self::ControllerTelemetry,
            4 => Self::PlantTelemetry,
            5 => Self::RunInfo,
            6 => Self::RunEnd,
            _ => return None,
        })
    }
}

/// A message type that can cross the wire.
pub trait WireMessage: Serialize + DeserializeOwned {
    /// Its kind byte.
    const KIND: MessageKind;
}

impl WireMessage for StateSample {
    const KIND: MessageKind = MessageKind::State;
}
impl WireMessage for Command {
    const KIND: MessageKind = MessageKind::Command;
}
impl WireMessage for ControllerTelemetry {
    const KIND: MessageKind = MessageKind::ControllerTelemetry;
}
impl WireMessage for PlantTelemetry {
    const KIND: MessageKind = MessageKind::PlantTelemetry;
}
impl WireMessage for RunInfo {
    const KIND: MessageKind = MessageKind::RunInfo;
}
impl WireMessage for RunEnd {
    const KIND: MessageKind = MessageKind::RunEnd;
}

/// Bytes that are not a valid message of the expected kind and version.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum DecodeError {
    /// Shorter than the envelope header.
    #[error("message too short: {len} bytes, the envelope header alone is {HEADER_LEN}")]
    TooShort {
        /// Length received.
        len: usize,
    },
    /// The first two bytes are not "SW": not a slidewire message.
    #[error("not a slidewire message (bad magic {found:02x?})")]
    BadMagic {
        /// The bytes found.
        found: [u8; 2],
    },
    /// Another protocol version: the peer must be upgraded (or this agent).
    #[error(
        "protocol version mismatch: peer speaks v{found}, this agent speaks v{expected}; run the same slidewire version on both sides"
    )]
    VersionMismatch {
        /// Version in the envelope.
        found: u8,
        /// [`PROTOCOL_VERSION`].
        expected: u8,
    },
    /// A kind byte this version does not know.
    #[error("unknown message kind {0}")]
    UnknownKind(u8),
    /// A valid message, but not of the kind expected on this key.
    #[error("expected a {expected:?} message, got {found:?}")]
    WrongKind {
        /// What the caller expected.
        expected: MessageKind,
        /// What the envelope says.
        found: MessageKind,
    },
    /// The body does not decode as the message (truncated or corrupted).
    #[error("malformed {kind:?} body: {reason}")]
    Malformed {
        /// Declared kind.
        kind: MessageKind,
        /// postcard's reason.
        reason: String,
    },
    /// Longer than any valid message of its kind ([`MessageKind::max_len`]).
    #[error("{kind:?} message of {len} bytes, longer than the {max} any valid one can be")]
    TooLong {
        /// Declared kind.
        kind: MessageKind,
        /// Length received.
        len: usize,
        /// [`MessageKind::max_len`].
        max: usize,
    },
    /// The body decoded, but not from its one canonical encoding (an overlong varint, say).
    #[error("non-canonical {kind:?} encoding (an overlong varint or similar); re-encode it")]
    NonCanonical {
        /// Declared kind.
        kind: MessageKind,
    },
    /// The body decoded but bytes are left over.
    #[error("{extra} unexpected trailing bytes after a {kind:?} message")]
    TrailingBytes {
        /// Declared kind.
        kind: MessageKind,
        /// Left-over bytes.
        extra: usize,
    },
}

/// A message could not be encoded (only possible for values postcard cannot represent).
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("cannot encode a {kind:?} message: {reason}")]
pub struct EncodeError {
    /// Kind being encoded.
    pub kind: MessageKind,
    /// postcard's reason.
    pub reason: String,
}

/// Encodes `msg` with its envelope into `buf` (cleared first; reuse it to avoid allocating).
pub fn encode_into<M: WireMessage>(msg: &M, buf: &mut Vec<u8>) -> Result<(), EncodeError> {
    buf.clear();
    buf.extend_from_slice(&MAGIC);
    buf.push(PROTOCOL_VERSION);
    buf.push(M::KIND as u8);
    let taken = std::mem::take(buf);
    match postcard::to_extend(msg, taken) {
        Ok(full) if full.len() > M::KIND.max_len() => Err(EncodeError {
            kind: M::KIND,
            reason: format!(
                "{} bytes, longer than the {} a receiver decodes (a robot id or a scenario too long?)",
                full.len(),
                M::KIND.max_len()
            ),
        }),
        Ok(full) => {
            *buf = full;
            Ok(())
        }
        Err(e) => Err(EncodeError { kind: M::KIND, reason: e.to_string() }),
    }
}

/// Encodes `msg` with its envelope.
pub fn encode<M: WireMessage>(msg: &M) -> Result<Vec<u8>, EncodeError> {
    let mut buf = Vec::with_capacity(128);
    encode_into(msg, &mut buf)?;
    Ok(buf)
}

/// Reads the envelope header: the version must be ours and the kind known.
pub fn peek_kind(bytes: &[u8]) -> Result<MessageKind, DecodeError> {
    if bytes.len() < HEADER_LEN {
        return Err(DecodeError::TooShort { len: bytes.len() });
    }
    if bytes[0..2] != MAGIC {
        return Err(DecodeError::BadMagic { found: [bytes[0], bytes[1]] });
    }
    if bytes[2] != PROTOCOL_VERSION {
        return Err(DecodeError::VersionMismatch { found: bytes[2], expected: PROTOCOL_VERSION });
    }
    MessageKind::from_byte(bytes[3]).ok_or(DecodeError::UnknownKind(bytes[3]))
}

/// Decodes a message of type `M`, checking magic, version, kind and that nothing is left over.
pub fn decode<M: WireMessage>(bytes: &[u8]) -> Result<M, DecodeError> {
    let kind = peek_kind(bytes)?;
    if kind != M::KIND {
        return Err(DecodeError::WrongKind { expected: M::KIND, found: kind });
    }
    if bytes.len() > kind.max_len() {
        return Err(DecodeError::TooLong { kind, len: bytes.len(), max: kind.max_len() });
    }
    let body = &bytes[HEADER_LEN..];
    let msg = match postcard::take_from_bytes::<M>(body) {
        Ok((msg, [])) => msg,
        Ok((_, rest)) => return Err(DecodeError::TrailingBytes { kind, extra: rest.len() }),
        Err(e) => return Err(DecodeError::Malformed { kind, reason: e.to_string() }),
    };
    // The canonical check: re-encode and compare (a few hundred ns for our messages).
    match postcard::to_extend(&msg, Vec::with_capacity(body.len())) {
        Ok(canonical) if canonical == body => Ok(msg),
        _ => Err(DecodeError::NonCanonical { kind }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::messages::*;

    fn state() -> StateSample {
        StateSample {
            robot: "arm1".into(),
            run_id: u64::MAX,
            k: 42,
            t_s: 0.042,
            q_rad: [1.0, -1.5],
            qdot_rad_s: [0.25, f64::MIN_POSITIVE],
            tau_applied_prev_nm: [-50.0, 12.5],
            bound_controller: 0x1234_5678_9abc_def0,
            send_time_ns: 1_765_000_000_123_456_789,
        }
    }

    fn command() -> Command {
        Command {
            robot: "arm1".into(),
            run_id: 1,
            controller_id: u64::MAX - 1,
            k: 42,
            computed_from_k: 40,
            torque_nm: Some([1234.5, -0.001]),
            state_send_time_ns: 1,
            recv_time_ns: 2,
            send_time_ns: u64::MAX,
        }
    }

    fn controller_telemetry() -> ControllerTelemetry {
        ControllerTelemetry {
            robot: "arm-2_b".into(),
            run_id: 3,
            controller_id: 4,
            k: 7,
            t_s: 0.007,
            q_ref_rad: [0.2, 2.0],
            qdot_ref_rad_s: [0.01, -0.02],
            e_rad: [0.8, -0.5],
            edot_rad_s: [0.0, 0.0],
            s: [1.4, -0.75],
            eta: 12.5,
            b_hat: Some([0.1, 0.2, 0.3]),
            zeta: Some([0.006, 0.006]),
            tau_sa_nm: [-0.003, -0.003],
            delta_u_nm: Some([950.0, -1200.0]),
            tau_cmd_nm: [1000.0, -1250.0],
            compute_time_ns: 310,
            states_missed: 1,
            states_rejected: 2,
            state_queue_drops: 3,
            signals: vec![Signal { name: "integral_1".into(), value: -0.25 }],
        }
    }

    fn plant_telemetry() -> PlantTelemetry {
        PlantTelemetry {
            robot: "arm1".into(),
            run_id: 77,
            k: 9999,
            t_s: 9.999,
            tau_cmd_nm: [1.0, 2.0],
            tau_applied_nm: [1.0, 2.0],
            command_from_k: Some(9998),
            watchdog: WatchdogState::Tripped,
            rtt_us: Some(61.5),
            one_way_state_us: Some(30.0),
            one_way_cmd_us: None,
            clock_offset_us: Some(-0.5),
            period_lateness_us: Some(3.25),
            deadline_misses: 3,
            late_commands: 2,
            timeouts: 1,
            watchdog_trips: 1,
            rejected: RejectCounts {
                malformed: 1,
                wrong_version: 2,
                wrong_robot: 3,
                non_finite: 4,
                implausible: 5,
                stale: 6,
                future: 7,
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

    fn run_info() -> RunInfo {
        RunInfo {
            protocol_version: PROTOCOL_VERSION,
            robot: "arm1".into(),
            agent: AgentKind::Controller,
            run_id: 0,
            instance_id: 99,
            scenario: Some(ScenarioInfo {
                duration_s: 10.0,
                control_period_s: 1e-3,
                substeps: 10,
                torque_limit_nm: Some(50.0),
                q0_rad: [1.0, 1.5],
                qdot0_rad_s: [0.0, 0.0],
                mode: LoopMode::RealTime,
                details_json: "{\"disturbance\":\"paper\"}".into(),
                scenario_toml: String::new(),
            }),
            controller: Some("anfsmc-as".into()),
            parameters_toml: "[anfsmc_as.compensator]\nka = 0.5\n".into(),
            started_time_ns: 5,
            software_version: "0.1.0".into(),
        }
    }

    fn round_trip<M: WireMessage + PartialEq + std::fmt::Debug>(msg: &M) -> Vec<u8> {
        let bytes = encode(msg).unwrap();
        assert_eq!(&bytes[..2], b"SW");
        assert_eq!(bytes[2], PROTOCOL_VERSION);
        assert_eq!(bytes[3], M::KIND as u8);
        let back: M = decode(&bytes).unwrap();
        assert_eq!(&back, msg);
        bytes
    }

    #[test]
    fn every_message_round_trips() {
        round_trip(&state());
        round_trip(&command());
        round_trip(&Command { torque_nm: None, ..command() });
        round_trip(&controller_telemetry());
        round_trip(&ControllerTelemetry {
            b_hat: None,
            zeta: None,
            delta_u_nm: None,
            ..controller_telemetry()
        });
        round_trip(&plant_telemetry());
        round_trip(&run_info());
        round_trip(&RunInfo {
            scenario: None,
            controller: None,
            agent: AgentKind::Plant,
            ..run_info()
        });
        round_trip(&run_end());
    }

    fn run_end() -> RunEnd {
        RunEnd {
            robot: "arm1".into(),
            run_id: 9,
            states: 3_001,
            samples: 3_000,
            reason: EndReason::Interrupted,
        }
    }

    #[test]
    fn floats_cross_the_wire_bit_for_bit() {
        let mut s = state();
        s.q_rad = [f64::from_bits(0x3ff0_0000_0000_0001), -0.0];
        let back: StateSample = decode(&encode(&s).unwrap()).unwrap();
        assert_eq!(back.q_rad[0].to_bits(), s.q_rad[0].to_bits());
        assert_eq!(back.q_rad[1].to_bits(), (-0.0f64).to_bits());
    }

    /// Every proper prefix of `msg`'s encoding fails to decode as `M` (its own type, so the
    /// header is right and the body decoder is what refuses).
    fn assert_truncations_fail<M: WireMessage + std::fmt::Debug>(msg: &M) {
        let bytes = encode(msg).unwrap();
        for n in 0..bytes.len() {
            let r = decode::<M>(&bytes[..n]);
            assert!(r.is_err(), "{:?}: truncation to {n} bytes decoded: {r:?}", M::KIND);
            if n >= HEADER_LEN {
                assert!(
                    matches!(r, Err(DecodeError::Malformed { .. })),
                    "{:?}: truncation to {n} bytes: {r:?}",
                    M::KIND
                );
            }
        }
    }

    #[test]
    fn every_truncation_is_an_error() {
        assert_truncations_fail(&run_end());
        assert_truncations_fail(&state());
        assert_truncations_fail(&command());
        assert_truncations_fail(&controller_telemetry());
        assert_truncations_fail(&plant_telemetry());
        assert_truncations_fail(&run_info());
    }

    #[test]
    fn overlong_varints_are_refused() {
        // k = 42 is one varint byte (0x2a); written as two (0xaa 0x00) it still means 42 to
        // postcard, but it is not the canonical encoding.
        let good = encode(&command()).unwrap();
        let robot_len = 1 + "arm1".len();
        // run_id 1 is one varint byte, controller_id u64::MAX − 1 ten.
        let k_at = HEADER_LEN + robot_len + 1 + 10;
        assert_eq!(good[k_at], 42);
        let mut overlong = good[..k_at].to_vec();
        overlong.extend_from_slice(&[0xaa, 0x00]);
        overlong.extend_from_slice(&good[k_at + 1..]);
        assert_eq!(
            postcard::from_bytes::<Command>(&overlong[HEADER_LEN..]).map(|c| c.k),
            Ok(42),
            "postcard itself accepts it"
        );
        assert_eq!(
            decode::<Command>(&overlong),
            Err(DecodeError::NonCanonical { kind: MessageKind::Command })
        );
        // A varint longer than a u64 allows is malformed, not merely non-canonical.
        let mut too_long = good[..k_at].to_vec();
        too_long.extend_from_slice(&[0xff; 11]);
        too_long.extend_from_slice(&good[k_at + 1..]);
        assert!(matches!(decode::<Command>(&too_long), Err(DecodeError::Malformed { .. })));
    }

    #[test]
    fn random_bytes_never_panic_and_rarely_decode() {
        // A fixed-seed xorshift: deterministic garbage of every length up to 256.
        let mut x: u64 = 0x9E37_79B9_7F4A_7C15;
        let mut next = || {
            x ^= x << 13;
            x ^= x >> 7;
            x ^= x << 17;
            x
        };
        let mut decoded = 0;
        for len in 0..256 {
            for _ in 0..40 {
                let bytes: Vec<u8> = (0..len).map(|_| next() as u8).collect();
                decoded += usize::from(decode::<Command>(&bytes).is_ok());
                decoded += usize::from(decode::<StateSample>(&bytes).is_ok());
                // Garbage behind a valid header exercises the body decoder.
                let mut framed = vec![b'S', b'W', PROTOCOL_VERSION, MessageKind::Command as u8];
                framed.extend_from_slice(&bytes);
                let _ = decode::<Command>(&framed);
            }
        }
        assert_eq!(decoded, 0, "random bytes decoded as a message");
    }

    #[test]
    fn header_errors_are_specific() {
        let good = encode(&command()).unwrap();
        assert_eq!(decode::<Command>(&good[..3]), Err(DecodeError::TooShort { len: 3 }));
        let mut bad = good.clone();
        bad[0] = b'X';
        assert!(matches!(decode::<Command>(&bad), Err(DecodeError::BadMagic { .. })));
        let mut other = good.clone();
        other[2] = PROTOCOL_VERSION + 1;
        let err = decode::<Command>(&other).unwrap_err();
        assert_eq!(
            err,
            DecodeError::VersionMismatch {
                found: PROTOCOL_VERSION + 1,
                expected: PROTOCOL_VERSION
            }
        );
        assert!(err.to_string().contains("same slidewire version"));
        let mut unknown = good.clone();
        unknown[3] = 200;
        assert_eq!(decode::<Command>(&unknown), Err(DecodeError::UnknownKind(200)));
        assert!(matches!(decode::<StateSample>(&good), Err(DecodeError::WrongKind { .. })));
        let mut long = good.clone();
        long.push(0);
        assert!(matches!(
            decode::<Command>(&long),
            Err(DecodeError::TrailingBytes { extra: 1, .. })
        ));
    }

    #[test]
    fn encode_into_reuses_the_buffer() {
        let mut buf = Vec::new();
        encode_into(&state(), &mut buf).unwrap();
        let first = buf.clone();
        encode_into(&state(), &mut buf).unwrap();
        assert_eq!(buf, first);
    }
}
