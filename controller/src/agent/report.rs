//! What a controller run produced.

use slidewire_protocol::ScenarioInfo;
use slidewire_protocol::session::telemetry::TelemetryCounts;

use crate::laws::ControlOutput;

/// What a controller run produced.
#[derive(Clone, Debug, Default)]
pub struct ControllerRunReport {
    /// States the law was stepped with.
    pub steps: u64,
    /// Samples received on the state key.
    pub states_received: u64,
    /// State samples refused (malformed, other version, other robot, non-finite).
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
