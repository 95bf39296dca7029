//! What the plant agent is told: loop mode, timeouts, pacing, injection, recording.

use std::time::Duration;

use serde::Serialize;
use std::sync::Arc;

use slidewire_protocol::inject::{DelayTrace, LinkSpec};
use slidewire_protocol::session::LoopWait;
use slidewire_protocol::{AuthKey, Keys, LoopMode};

use crate::{ArmParams, PlantConfig, PlantEntry, SafeTorque};

/// How the real-time loop waits for each period's deadline.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
pub enum Timing {
    /// `thread::sleep` until the deadline: no CPU cost, late by the OS wake-up latency.
    Sleep,
    /// Sleep until `spin_margin` before the deadline, then spin.
    Hybrid,
    /// Spin the whole period: the least jitter, one core busy. The default: the only strategy
    /// that met ≤ 0.1 % deadline misses and ≤ 100 µs p99 lateness on our 2-core machines.
    #[default]
    Spin,
}

/// Everything the plant agent needs.
#[derive(Clone, Debug)]
pub struct PlantAgentConfig {
    /// Keys of this robot.
    pub keys: Keys,
    /// The plant's configuration: the arm, period, sub-steps, actuator limit (the plant's: the
    /// controller learns it), disturbance and initial state.
    pub plant: PlantConfig,
    /// Which plant serves the run, built from `plant` (default: the paper's simulated arm; a
    /// user's simulator or robot driver from a [`Plants`](crate::Plants) registry).
    pub model: PlantEntry,
    /// Nominal model, for the gravity-hold safe torque (required by it).
    pub nominal: Option<ArmParams>,
    /// Samples to run (`duration / period`).
    pub samples: u64,
    /// Loop pacing.
    pub mode: LoopMode,
    /// Torque applied without a valid command.
    pub safe_torque: SafeTorque,
    /// Lockstep: how long to wait for each command.
    pub lockstep_timeout: Duration,
    /// Lockstep: no command at all for this long (over consecutive timeouts) ends the run
    /// with an error: the controller is gone.
    pub lockstep_give_up: Duration,
    /// Lockstep: who runs the loop and how it waits for each command (see [`LoopWait`];
    /// docs/performance.md has the measurements behind the default, [`LoopWait::CallbackSpin`]).
    /// A lab of several robots in lockstep ([`run_plants`](super::run_plants)) runs a robot
    /// asking for `CallbackSpin` with [`LoopWait::Adaptive`]: one spinning thread per robot
    /// would hold every core of the host.
    pub lockstep_wait: LoopWait,
    /// Real time: no valid command for this long trips the watchdog.
    pub watchdog_timeout: Duration,
    /// Real time: a period starting later than this after its deadline is a deadline miss.
    pub deadline_tolerance: Duration,
    /// Real time: how to wait for deadlines.
    pub timing: Timing,
    /// Real time, hybrid timing: spin this long before each deadline.
    pub spin_margin: Duration,
    /// Real time: run the pacing thread in `SCHED_FIFO` at this priority (1–99), as a robot's
    /// control loop runs (ros2_control's default is 50), so ordinary threads cannot delay its
    /// wake-ups, and every other thread of the process (zenoh's among them: the loop's messages
    /// pass them) one below it. Needs root, `CAP_SYS_NICE` or `ulimit -r`; refused, the loop
    /// says so and runs in the ordinary class. `None` (the default): the ordinary class. A lab
    /// takes its first robot's.
    pub rt_priority: Option<u8>,
    /// Send each state at once (express, the default): the lowest latency, for one robot and
    /// for a lab's robots alike (see
    /// [`declare_loop_publisher`](slidewire_protocol::session::declare_loop_publisher)). A
    /// real-time lab's pacing thread sends a tick's states in one burst, all but the last
    /// batched, so they leave together in one zenoh batch. `false`: every state batched.
    pub express: bool,
    /// Wait this long for a controller before starting (then start anyway in real time, fail
    /// in lockstep).
    pub wait_for_controller: Duration,
    /// Also wait (as long) for a dashboard, so that it records from the first sample.
    pub wait_for_dashboard: bool,
    /// Emulation of the state direction (outbound).
    pub inject_out: LinkSpec,
    /// Emulation of the command direction (inbound).
    pub inject_in: LinkSpec,
    /// Lockstep: replay this delay trace on the command direction instead of `inject_in`
    /// (period `k` applies the command of the state the trace names).
    pub inject_in_trace: Option<Arc<DelayTrace>>,
    /// Seed of the emulation.
    pub seed: u64,
    /// Publish [`PlantTelemetry`](slidewire_protocol::PlantTelemetry) every period.
    pub telemetry: bool,
    /// Keep every sample in the report's `records` (tests, short runs: a day at 1 kHz would be
    /// gigabytes). Off by default: long runs stream their samples to a
    /// [`RecordSink`](super::RecordSink) instead.
    pub record: bool,
    /// Free-form scenario description for the run info (JSON text).
    pub details_json: String,
    /// The whole scenario as TOML (`ScenarioInfo::scenario_toml`; empty: the paper's).
    pub scenario_toml: String,
    /// Log progress this often.
    pub progress_every: Duration,
    /// The robot's authentication key (PROTOCOL.md, "Authentication"): every message the
    /// plant publishes carries its tag, and only commands tagged with it are applied. None:
    /// messages go out untagged and commands are not authenticated (then only a router's
    /// access control decides who may send them).
    pub auth: Option<AuthKey>,
}

impl PlantAgentConfig {
    /// Defaults for `keys` and a plant configuration, running `samples` samples.
    pub fn new(keys: Keys, plant: PlantConfig, samples: u64) -> Self {
        Self {
            keys,
            plant,
            model: PlantEntry::default(),
            nominal: Some(ArmParams::PAPER_NOMINAL),
            samples,
            mode: LoopMode::Lockstep,
            safe_torque: SafeTorque::Zero,
            lockstep_timeout: Duration::from_millis(500),
            lockstep_give_up: Duration::from_secs(5),
            lockstep_wait: LoopWait::CallbackSpin,
            watchdog_timeout: Duration::from_millis(20),
            deadline_tolerance: Duration::from_micros(100),
            timing: Timing::Spin,
            spin_margin: Duration::from_micros(200),
            rt_priority: None,
            express: true,
            wait_for_controller: Duration::from_secs(30),
            wait_for_dashboard: false,
            inject_out: LinkSpec::default(),
            inject_in: LinkSpec::default(),
            inject_in_trace: None,
            seed: 0,
            telemetry: true,
            record: false,
            details_json: String::from("{}"),
            scenario_toml: String::new(),
            progress_every: Duration::from_secs(1),
            auth: None,
        }
    }

    /// The safe torque at `q` (zero for gravity hold without a nominal model, which
    /// `run_plant` refuses before the run).
    pub(crate) fn safe_torque_at(&self, q: &crate::Vec2) -> crate::Vec2 {
        self.nominal.map_or_else(crate::Vec2::zeros, |n| self.safe_torque.torque(&n, q))
    }

    pub(crate) fn period(&self) -> Duration {
        Duration::from_secs_f64(self.plant.control_period_s)
    }
}
