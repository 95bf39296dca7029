//! The messages of protocol version 3. Field order is the wire order (postcard encodes structs
//! as their fields in declaration order); `PROTOCOL.md` gives the byte layout.
//!
//! Timestamps (`*_time_ns`) are nanoseconds since the Unix epoch on the clock of the agent that
//! took them; delays between hosts are estimated with a clock-offset estimate (see
//! [`Command`]). Simulated time (`t_s`) is `k · control_period_s`.
//!
//! Identities: every plant start is a new run with a fresh random `run_id` (never 0), carried
//! by every message of that run; every controller process has a fresh random `controller_id`
//! (never 0). The plant binds to one controller per run and says which in every state
//! (`bound_controller`, 0 when none): that is how a hot standby knows it is not the active one,
//! and how two controllers for one robot are detected and never both applied. Ids come from
//! [`fresh_id`].

use serde::{Deserialize, Serialize};

/// The plant's state at sample `k`, published once per control period on
/// `<prefix>/<robot>/state`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct StateSample {
    /// Robot id (the `<robot>` of the key expression).
    pub robot: String,
    /// The run this sample belongs to (new at every plant start).
    pub run_id: u64,
    /// Sample index `k` (from 0 in every run).
    pub k: u64,
    /// Simulated time `t_k`, s.
    pub t_s: f64,
    /// Joint positions `q(t_k)`, rad.
    pub q_rad: [f64; 2],
    /// Joint velocities `q̇(t_k)`, rad/s.
    pub qdot_rad_s: [f64; 2],
    /// Torque the actuator applied over the previous period `[t_{k−1}, t_k)`, N·m.
    pub tau_applied_prev_nm: [f64; 2],
    /// The controller whose commands the plant applies (0: none bound yet, or the bound one
    /// is gone).
    pub bound_controller: u64,
    /// Plant clock when this sample was sent, ns since the Unix epoch.
    pub send_time_ns: u64,
}

/// The controller's answer to [`StateSample`] `k`, on `<prefix>/<robot>/cmd`.
///
/// The plant computes, with `t1 = state_send_time_ns`, `t2 = recv_time_ns`,
/// `t3 = send_time_ns` (controller clock) and `t4` its own arrival time:
/// round trip `(t4 − t1) − (t3 − t2)`, clock offset `((t2 − t1) + (t3 − t4)) / 2`, and one-way
/// delays `t2 − t1 − offset` (state) and `t4 − t3 + offset` (command).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Command {
    /// Robot id.
    pub robot: String,
    /// The run of the state this answers.
    pub run_id: u64,
    /// The sending controller's id.
    pub controller_id: u64,
    /// The state sample this answers.
    pub k: u64,
    /// The state sample the torque was computed from: `k` normally, older when a lockstep delay
    /// is injected at the controller.
    pub computed_from_k: u64,
    /// The torque command `u`, N·m (not saturated; the plant owns the actuator limit).
    /// `None` when the controller has no command yet (a delayed lockstep loop's first samples).
    pub torque_nm: Option<[f64; 2]>,
    /// `send_time_ns` of the state sample `k`, echoed (plant clock).
    pub state_send_time_ns: u64,
    /// Controller clock when state `k` arrived, ns since the Unix epoch.
    pub recv_time_ns: u64,
    /// Controller clock when this command was sent, ns since the Unix epoch.
    pub send_time_ns: u64,
}

/// The controller's internal signals at one sample, on `<prefix>/<robot>/telemetry/controller`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ControllerTelemetry {
    /// Robot id.
    pub robot: String,
    /// The run of the state these signals were computed from.
    pub run_id: u64,
    /// The sending controller's id.
    pub controller_id: u64,
    /// The state sample these signals were computed from.
    pub k: u64,
    /// Its simulated time, s.
    pub t_s: f64,
    /// Reference position `q_d(t_k)`, rad.
    pub q_ref_rad: [f64; 2],
    /// Reference velocity `q̇_d(t_k)`, rad/s.
    pub qdot_ref_rad_s: [f64; 2],
    /// Position error `e = q − q_d`, rad.
    pub e_rad: [f64; 2],
    /// Velocity error `ė`, rad/s.
    pub edot_rad_s: [f64; 2],
    /// Sliding variable `s`.
    pub s: [f64; 2],
    /// Switching gain `η` (or the law's equivalent).
    pub eta: f64,
    /// Adaptive estimates `(b̂0, b̂1, b̂2)`, for the adaptive laws.
    pub b_hat: Option<[f64; 3]>,
    /// Compensator state `ζ`, for ANFSMC-AS.
    pub zeta: Option<[f64; 2]>,
    /// Compensation torque `τ_sa`, N·m.
    pub tau_sa_nm: [f64; 2],
    /// Saturation error `Δu = u − sat(u)` the compensator used, N·m.
    pub delta_u_nm: Option<[f64; 2]>,
    /// The unsaturated torque command `u`, N·m.
    pub tau_cmd_nm: [f64; 2],
    /// Time the control law took, ns.
    pub compute_time_ns: u64,
    /// States of this run the controller never received: gaps in `k` (cumulative).
    pub states_missed: u64,
    /// States refused: malformed, implausible, stale, of an unconfirmed run (cumulative).
    pub states_rejected: u64,
    /// States the hand-off queue dropped (cumulative).
    pub state_queue_drops: u64,
    /// The law's own signals at this sample (a user's law; empty for the paper's laws), at most
    /// [`MAX_SIGNALS`](crate::plausible::MAX_SIGNALS), each name one key chunk.
    pub signals: Vec<Signal>,
}

/// One named signal of a law (`ControllerTelemetry::signals`), recorded as
/// `<robot>/controller/signals/<name>`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Signal {
    /// Its name: 1 to [`MAX_SIGNAL_NAME`](crate::plausible::MAX_SIGNAL_NAME) bytes of
    /// `[A-Za-z0-9_-]`.
    pub name: String,
    /// Its value at this sample.
    pub value: f64,
}

/// The plant's watchdog.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum WatchdogState {
    /// Valid commands arrive; the commanded torque is applied.
    #[default]
    Ok,
    /// No valid command arrived in time; the safe torque is applied.
    Tripped,
}

/// Messages the plant refused, by reason (cumulative counts).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct RejectCounts {
    /// Not decodable: truncated, garbage, bad magic, trailing bytes, unknown kind.
    pub malformed: u64,
    /// Encoded by a peer of another protocol version.
    pub wrong_version: u64,
    /// For another robot id.
    pub wrong_robot: u64,
    /// NaN or infinite torque.
    pub non_finite: u64,
    /// A finite torque beyond [`MAX_ABS_TORQUE_NM`](crate::plausible::MAX_ABS_TORQUE_NM).
    pub implausible: u64,
    /// Answering a state older than the newest command already accepted.
    pub stale: u64,
    /// Answering a state the plant has not published yet.
    pub future: u64,
    /// From a controller other than the one the plant is bound to.
    pub foreign_controller: u64,
    /// Answering a state of another run (an earlier plant start, or a forgery).
    pub wrong_run: u64,
    /// Without the robot's authentication tag, or with a wrong one, where the plant holds the
    /// robot's key ([`auth`](crate::auth)): checked first, before the message is decoded.
    pub unauthenticated: u64,
}

/// `0 malformed, 0 other version, …`: every reason, in the order of the fields.
impl std::fmt::Display for RejectCounts {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        for (i, (n, label)) in self.by_reason().into_iter().zip(Self::LABELS).enumerate() {
            write!(f, "{}{n} {label}", if i == 0 { "" } else { ", " })?;
        }
        Ok(())
    }
}

impl RejectCounts {
    /// The reasons as [`Display`](std::fmt::Display) names them, in the order of the fields.
    const LABELS: [&'static str; 10] = [
        "malformed",
        "other version",
        "other robot",
        "non-finite",
        "implausible",
        "stale",
        "future",
        "foreign controller",
        "other run",
        "unauthenticated",
    ];

    /// The counts, in the order of the fields.
    fn by_reason(&self) -> [u64; 10] {
        [
            self.malformed,
            self.wrong_version,
            self.wrong_robot,
            self.non_finite,
            self.implausible,
            self.stale,
            self.future,
            self.foreign_controller,
            self.wrong_run,
            self.unauthenticated,
        ]
    }

    /// All rejected messages (saturating: counts read from the network can be anything).
    pub fn total(&self) -> u64 {
        self.by_reason().into_iter().fold(0u64, u64::saturating_add)
    }
}

/// Percentiles of a delay distribution, µs.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct DelaySummary {
    /// Number of measurements.
    pub count: u64,
    /// Median, µs.
    pub p50_us: f64,
    /// 90th percentile, µs.
    pub p90_us: f64,
    /// 99th percentile, µs.
    pub p99_us: f64,
    /// Maximum, µs.
    pub max_us: f64,
}

/// The plant's view of one control period, on `<prefix>/<robot>/telemetry/plant`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct PlantTelemetry {
    /// Robot id.
    pub robot: String,
    /// The run.
    pub run_id: u64,
    /// Sample index `k` of the period `[t_k, t_{k+1})` this describes.
    pub k: u64,
    /// `t_k`, s.
    pub t_s: f64,
    /// The torque command held over the period (the safe torque when tripped), N·m.
    pub tau_cmd_nm: [f64; 2],
    /// The torque the actuator applied, `sat(tau_cmd)`, N·m.
    pub tau_applied_nm: [f64; 2],
    /// The state sample the applied command was computed from (`None`: safe torque).
    pub command_from_k: Option<u64>,
    /// Watchdog state during this period.
    pub watchdog: WatchdogState,
    /// Round trip of this period's command, µs (`None` if none arrived this period).
    pub rtt_us: Option<f64>,
    /// Estimated one-way delay plant → controller of that exchange, µs.
    pub one_way_state_us: Option<f64>,
    /// Estimated one-way delay controller → plant, µs.
    pub one_way_cmd_us: Option<f64>,
    /// Current controller-minus-plant clock offset estimate, µs.
    pub clock_offset_us: Option<f64>,
    /// How late this period started against its wall-clock deadline, µs (real-time mode).
    pub period_lateness_us: Option<f64>,
    /// Periods that started more than the tolerance after their deadline (cumulative).
    pub deadline_misses: u64,
    /// Periods whose newest command did not answer the previous state (cumulative, real-time).
    pub late_commands: u64,
    /// Lockstep waits that timed out (cumulative).
    pub timeouts: u64,
    /// Watchdog trips (cumulative).
    pub watchdog_trips: u64,
    /// Rejected messages by reason (cumulative).
    pub rejected: RejectCounts,
    /// The controller the plant is bound to: the only one whose commands it accepts (0: none).
    /// Not always the one whose torque this period applied: an unbound controller's last
    /// command is held until the watchdog trips, and a command through an emulated link can
    /// come from the controller bound before.
    pub bound_controller: u64,
    /// Published states whose command never arrived: gaps in the `k` of accepted commands
    /// (cumulative).
    pub commands_missed: u64,
    /// Commands the hand-off queue dropped (cumulative).
    pub command_queue_drops: u64,
    /// Round-trip percentiles so far, sent on every 1000th sample (once a second of simulated
    /// time at 1 kHz; more often in wall time when lockstep runs faster than real time).
    pub rtt_summary: Option<DelaySummary>,
}

/// Why a plant's run ended (a [`RunEnd`]).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
pub enum EndReason {
    /// Every sample of the scenario ran.
    Completed,
    /// Stopped early on request (a signal: Ctrl-C, SIGTERM).
    Interrupted,
    /// Stopped early by a fault (the controller gone, a non-finite state, a failed publish).
    Failed,
}

/// The end of a plant's run: the last message on `<prefix>/<robot>/telemetry/plant`, after the
/// run's last [`PlantTelemetry`], so that a receiver knows where each of the plant's streams
/// ended. A run cut short (Ctrl-C) then has no "missing" tail: its samples were never run. A
/// plant that dies without sending it (SIGKILL, a crash) leaves its receivers to guess.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunEnd {
    /// Robot id.
    pub robot: String,
    /// The run that ended.
    pub run_id: u64,
    /// States published: `…/state` carried `k = 0 … states − 1` (a state an emulated link
    /// still held at the end was never sent; one the emulator dropped was).
    pub states: u64,
    /// Periods run: `…/telemetry/plant` carried `k = 0 … samples − 1`.
    pub samples: u64,
    /// Why it ended.
    pub reason: EndReason,
}

/// How the plant paces the loop.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub enum LoopMode {
    /// The plant advances only when the command for the current sample has arrived.
    #[default]
    Lockstep,
    /// The plant advances on a wall-clock period and holds the newest valid command.
    RealTime,
}

/// Which agent published a [`RunInfo`].
#[derive(Clone, Copy, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
pub enum AgentKind {
    /// The plant agent.
    Plant,
    /// The controller agent.
    Controller,
    /// The dashboard agent.
    Dashboard,
}

/// What the plant simulates (the scenario part of a [`RunInfo`]).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct ScenarioInfo {
    /// Run length, s.
    pub duration_s: f64,
    /// Control period, s.
    pub control_period_s: f64,
    /// RK4 sub-steps per period.
    pub substeps: u32,
    /// Actuator limit, N·m (`None`: ideal actuator).
    pub torque_limit_nm: Option<f64>,
    /// Initial positions, rad.
    pub q0_rad: [f64; 2],
    /// Initial velocities, rad/s.
    pub qdot0_rad_s: [f64; 2],
    /// Loop pacing.
    pub mode: LoopMode,
    /// Free-form description: disturbance, reference, safe torque, watchdog (JSON text).
    pub details_json: String,
    /// The whole scenario as the plant runs it, as a `slidewire scenario` TOML file (arm,
    /// nominal model, disturbance, reference, initial state, period, actuator): a controller on
    /// another host builds its law and its reference from it. Empty: the paper's scenario.
    pub scenario_toml: String,
}

impl ScenarioInfo {
    /// The run's samples, `round(duration_s / control_period_s)` (`u64::MAX` when that is not a
    /// number: no state's `k` is then beyond the run). What a controller checks a state's `k`
    /// against.
    pub fn samples(&self) -> u64 {
        let n = (self.duration_s / self.control_period_s).round();
        if n.is_finite() && n >= 0.0 { n as u64 } else { u64::MAX }
    }
}

/// A run description an agent answers on `<prefix>/<robot>/info/<agent>` so that late joiners
/// (a dashboard started mid-run) learn what is running.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct RunInfo {
    /// The sender's protocol version (also in the envelope; repeated for humans).
    pub protocol_version: u8,
    /// Robot id.
    pub robot: String,
    /// Which agent answers.
    pub agent: AgentKind,
    /// The plant's current run (0 from the other agents).
    pub run_id: u64,
    /// The answering agent's own id (a controller's `controller_id`; the plant's is its
    /// `run_id`; a dashboard's is random).
    pub instance_id: u64,
    /// The scenario (plant) — `None` from the controller.
    pub scenario: Option<ScenarioInfo>,
    /// Controller kind (`anfsmc-as`, …) — `None` from the plant.
    pub controller: Option<String>,
    /// Effective controller parameters as TOML text (empty from the plant).
    pub parameters_toml: String,
    /// When the agent started, ns since the Unix epoch.
    pub started_time_ns: u64,
    /// slidewire version of the sender.
    pub software_version: String,
}

/// A fresh random id, never 0: a run id or an agent's instance id.
///
/// From the standard library's per-process random hasher keys (seeded by the operating
/// system), mixed with the clock and a counter, so two calls in one process differ too.
pub fn fresh_id() -> u64 {
    use std::hash::{BuildHasher, Hasher};
    use std::sync::atomic::{AtomicU64, Ordering};
    static CALLS: AtomicU64 = AtomicU64::new(0);
    let mut h = std::collections::hash_map::RandomState::new().build_hasher();
    h.write_u64(CALLS.fetch_add(1, Ordering::Relaxed));
    let now = std::time::SystemTime::now().duration_since(std::time::UNIX_EPOCH);
    h.write_u128(now.map_or(0, |d| d.as_nanos()));
    h.write_u32(std::process::id());
    h.finish().max(1)
}

/// An id as it appears in logs and key expressions: 16 lowercase hex digits.
pub fn id_hex(id: u64) -> String {
    format!("{id:016x}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_total_of_counts_read_from_the_wire_saturates() {
        let c = RejectCounts { malformed: 2, stale: 3, ..RejectCounts::default() };
        assert_eq!(c.total(), 5);
        let forged = RejectCounts { malformed: u64::MAX, wrong_run: 7, ..RejectCounts::default() };
        assert_eq!(forged.total(), u64::MAX);
        assert_eq!(
            c.to_string(),
            "2 malformed, 0 other version, 0 other robot, 0 non-finite, 0 implausible, 3 stale, 0 future, 0 foreign controller, 0 other run, 0 unauthenticated"
        );
    }
}
