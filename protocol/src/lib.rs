//! The slidewire wire protocol: the single source of truth for what crosses the network between
//! the plant, controller and dashboard agents. Wire format: `PROTOCOL.md`.
//!
//! | module | what |
//! |---|---|
//! | [`messages`] | the message types (state, command, telemetry, run description) |
//! | [`wire`] | the versioned envelope: `encode` / `decode`, never panicking on bad bytes |
//! | [`keys`] | every Zenoh key expression, built from a prefix and a robot id |
//! | [`inject`] | deterministic link emulation (delay, jitter, loss) for robustness tests |
//! | [`plausible`] | what a decoded message must also be: bounded, consistent with its key and time |
//! | [`auth`] | end-to-end message authentication: a robot's key, the MAC tag (keyed BLAKE2b) of each message |
//! | [`sequence`] | counting a numbered stream: received, late, duplicate, lost (every loss counter) |
//! | `session` | (feature `zenoh`) connection options → zenoh configuration |
//!
//! This crate has no I/O and depends on nothing else of slidewire; zenoh is only used by the
//! optional `session` module.

pub mod auth;
pub mod inject;
pub mod keys;
pub mod messages;
pub mod plausible;
pub mod sequence;
#[cfg(feature = "zenoh")]
pub mod session;
pub mod throttle;
pub mod wire;

pub use auth::{AuthError, AuthKey, Sealer, Unread};
pub use keys::{KeyError, Keys};
pub use messages::{
    AgentKind, Command, ControllerTelemetry, DelaySummary, EndReason, LoopMode, PlantTelemetry,
    RejectCounts, RunEnd, RunInfo, ScenarioInfo, Signal, StateSample, WatchdogState, fresh_id,
    id_hex,
};
pub use wire::{
    DecodeError, MessageKind, PROTOCOL_VERSION, WireMessage, decode, encode, encode_into,
};

/// Nanoseconds since the Unix epoch on this host's clock: the timestamps of the protocol
/// (`*_time_ns`). Saturates at `u64::MAX`, and reads 0 before 1970.
pub fn now_unix_ns() -> u64 {
    std::time::SystemTime::now()
        .duration_since(std::time::UNIX_EPOCH)
        .map_or(0, |d| d.as_nanos().min(u128::from(u64::MAX)) as u64)
}
