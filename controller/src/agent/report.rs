//! What a controller run produced.

use slidewire_protocol::ScenarioInfo;
use slidewire_protocol::session::telemetry::TelemetryCounts;

use crate::laws::ControlOutput;

/// What a controller run produced.
#[derive(Clone, Debug, Default)]
pub struct ControllerRunReport {
    /// This controller's id (16 hex digits).
    pub controller_id: String,
    /// States the law was stepped with (published or shadowed).
    pub steps: u64,
    /// States a standby stepped its law with without publishing (shadow commands).
    pub shadow_steps: u64,
    /// States never received, over every run served: indices of a run's states, from the first
    /// one this controller received, that never came (a reordered state came: it is refused,
    /// not missed). PROTOCOL.md has the definition.
    pub states_missed: u64,
    /// A state `k` received again (the plant republished it): answered again, not re-stepped.
    pub states_repeated: u64,
    /// Times this controller became active from standby.
    pub takeovers: u64,
    /// Times it stood by because the plant was bound to another controller.
    pub stand_downs: u64,
    /// Times, standing by, it took over the active controller's memory (b̂, ζ) from its
    /// telemetry because its own had drifted from it (once, for a standby that joined mid-run).
    pub memory_adoptions: u64,
    /// Torques its law computed beyond the plausibility bound, which the plant refuses (a warning
    /// in its log, and again when they are plausible again).
    pub implausible_commands: u64,
    /// States refused (within `states_rejected`) because they cannot be this run's: a `k`
    /// beyond the run or further ahead than lost states explain.
    pub states_jumping_ahead: u64,
    /// … a change of `q` or `q̇` since the last state that no plausible acceleration allows.
    pub states_impossible_motion: u64,
    /// … another state than the one already received for the same `k` (a second source).
    pub states_second_source: u64,
    /// … without the robot's authentication tag, or with a wrong one (where the controller
    /// holds the robot's key): never decoded.
    pub states_unauthenticated: u64,
    /// Runs served (a restarted plant starts a new one).
    pub runs: u64,
    /// `k` of the last command published (what a recording of the run should end with).
    pub last_command_k: Option<u64>,
    /// `k` of the last telemetry message queued.
    pub last_telemetry_k: Option<u64>,
    /// Samples received on the state key.
    pub states_received: u64,
    /// State samples refused (malformed, other version, other robot, implausible, out of
    /// order, of an unconfirmed run).
    pub states_rejected: u64,
    /// Commands published.
    pub commands_sent: u64,
    /// Messages the injector dropped.
    pub injected_drops: u64,
    /// States dropped by the hand-off queue between zenoh's callback and the law (full).
    pub state_queue_drops: u64,
    /// The controller's telemetry: published, dropped (queue full), failed.
    pub telemetry: TelemetryCounts,
    /// The law's output at the last state.
    pub last_output: Option<ControlOutput>,
    /// The plant's scenario as it described it.
    pub scenario: Option<ScenarioInfo>,
}
