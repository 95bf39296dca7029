//! What the controller agent is told: the law, its parameters, injection, waits.

use std::time::Duration;

use slidewire_protocol::Keys;
use slidewire_protocol::inject::LinkSpec;
use slidewire_protocol::session::LoopWait;

use crate::registry::{Law, ParamSet};

/// Everything the controller agent needs.
#[derive(Clone, Debug)]
pub struct ControllerAgentConfig {
    /// Keys of this robot.
    pub keys: Keys,
    /// Which law (from a [`Registry`](crate::registry::Registry): the paper's or a user's).
    pub law: Law,
    /// The parameter tables (`--params`); the law uses its own.
    pub params: ParamSet,
    /// Emulation of the state direction (inbound).
    pub inject_in: LinkSpec,
    /// Emulation of the command direction (outbound).
    pub inject_out: LinkSpec,
    /// Seed of the emulation.
    pub seed: u64,
    /// Publish [`ControllerTelemetry`](slidewire_protocol::ControllerTelemetry) for every state.
    pub telemetry: bool,
    /// How long to wait for the plant's run description before giving up.
    pub wait_for_plant: Duration,
    /// Stop when the plant's liveliness token goes away (after it was seen): at once when the
    /// plant's run was complete, after [`plant_grace`](Self::plant_grace) when it left mid-run.
    pub exit_when_plant_leaves: bool,
    /// How long a plant that left mid-run (a router restart, a network cut: its token vanishes
    /// with the route) may take to come back before the controller ends. A plant back within
    /// it is served, its run continued or a new one.
    pub plant_grace: Duration,
    /// Who answers the states: zenoh's receive callback ([`LoopWait::Callback`], the default:
    /// the fastest answer in every benchmark run of `README.md`, Speed, once the plant no longer
    /// waits in its own callback), or a thread of the controller's own waiting as the policy
    /// says.
    pub wait: LoopWait,
    /// Wait for a dashboard's liveliness token before answering states (so that it records the
    /// controller's telemetry from the first sample).
    pub wait_for_dashboard: bool,
    /// Start as a hot standby: follow the states, keep the law warm, publish nothing until the
    /// active controller is gone (see the receive path's roles).
    pub standby: bool,
    /// A standby that never saw a controller bound (started alone) takes over after this many
    /// states in a row say none is; one that followed a controller takes over as soon as the
    /// plant releases it.
    pub takeover_after: u32,
    /// The robot's authentication key (PROTOCOL.md, "Authentication"): every message the
    /// controller publishes carries its tag, and only states, run descriptions and (standing
    /// by) controller telemetry tagged with it are believed. None: nothing is tagged or checked.
    pub auth: Option<slidewire_protocol::AuthKey>,
    /// Send each command at once (express, the default): the lowest latency, for one robot and
    /// for a lab's robots alike (see
    /// [`declare_loop_publisher`](slidewire_protocol::session::declare_loop_publisher)). A
    /// real-time lab's answering thread ([`run_controllers`](super::run_controllers)) sends
    /// the commands of the states that came together in one burst, all but the last batched.
    /// `false`: every command batched.
    pub express: bool,
}

impl ControllerAgentConfig {
    /// Defaults for `keys` and `law`: the law's own parameters, no injection. (The nominal model,
    /// the reference and the actuator limit are the plant's: the agent reads them from the
    /// scenario of the plant's run description.)
    pub fn new(keys: Keys, law: Law) -> Self {
        Self {
            keys,
            law,
            params: ParamSet::defaults(),
            inject_in: LinkSpec::default(),
            inject_out: LinkSpec::default(),
            seed: 0,
            telemetry: true,
            wait_for_plant: Duration::from_secs(30),
            exit_when_plant_leaves: true,
            plant_grace: Duration::from_secs(30),
            wait_for_dashboard: false,
            wait: LoopWait::Callback,
            standby: false,
            takeover_after: 5,
            auth: None,
            express: true,
        }
    }
}
