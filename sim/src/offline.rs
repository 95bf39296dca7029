//! The closed loop run in-process: the same plant and controller cores the agents wire to Zenoh,
//! called directly, sample by sample.
//!
//! The command path between them is the lockstep plant agent's, not a model of it: a
//! [`LinkEmulator`] counting samples, seeded with `stream_seed(seed, "plant/in")` as the plant
//! seeds its inbound link, and the plant's hold rule ([`CommandPath`]). So an offline run with an
//! injected delay, jitter and loss applies the same torques, bit for bit, as the networked
//! lockstep plant with the same `--inject-in-*` and `--seed` (`tests/sweep.rs` checks it).

use std::ops::ControlFlow;
use std::sync::Arc;
use std::time::Duration;

use slidewire_controller::{ControlOutput, Controller, ReferenceSample};
use slidewire_plant::integrator::JointState;
use slidewire_plant::{PlantEntry, PlantError, Vec2, saturate};
use slidewire_protocol::inject::{
    DelayTrace, LinkEmulator, LinkSpec, MissPattern, Span, TraceReplay, stream_seed,
};

use crate::metrics::{Metrics, MetricsAccumulator};
use crate::scenario::{Scenario, ScenarioError};

/// One sample of a closed-loop run.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct LoopSample {
    /// Sample index `k`.
    pub k: u64,
    /// `t_k`, s.
    pub t_s: f64,
    /// Joint state at `t_k`.
    pub x: JointState,
    /// Reference at `t_k`.
    pub reference: ReferenceSample,
    /// What the controller computed from this state.
    pub control: ControlOutput,
    /// The command the actuator held over `[t_k, t_{k+1})`: `u(k − d)` for a loop delayed by
    /// `d` samples, or the safe torque when no command is due yet, N·m.
    pub tau_cmd_nm: Vec2,
    /// The state whose command `tau_cmd` is (`None`: the safe torque), as the plant's
    /// `command_from_k`.
    pub command_from_k: Option<u64>,
    /// `sat(tau_cmd)`, N·m.
    pub tau_applied_nm: Vec2,
    /// Whether `tau_cmd` is the safe torque.
    pub safe_torque: bool,
}

/// Summary of a finished run.
#[derive(Clone, Debug, PartialEq)]
pub struct RunOutcome {
    /// Eqs. (89)–(91) and the rest.
    pub metrics: Metrics,
    /// `b̂` the controller used at the last sample (adaptive laws).
    pub final_b_hat: Option<[f64; 3]>,
    /// `ζ` the controller used at the last sample (ANFSMC-AS).
    pub final_zeta: Option<[f64; 2]>,
    /// The names of the law's own signals (`LoopSample::control.signals`, in order).
    pub signal_names: Vec<String>,
}

/// A run could not complete.
#[derive(Debug, thiserror::Error)]
pub enum RunError {
    /// The scenario is invalid.
    #[error(transparent)]
    Scenario(#[from] ScenarioError),
    /// The plant failed (non-finite state or command).
    #[error("the plant failed")]
    Plant(#[from] PlantError),
    /// The command path cannot run this scenario (a bad loss probability, a delay trace shorter
    /// than the run).
    #[error("command path: {0}")]
    Path(String),
}

/// How commands travel from the controller to the actuator: an emulated link (delay, jitter,
/// loss, all in samples) with a deadline-miss pattern in front of it, or the replay of a
/// measured delay trace.
///
/// Each sample `k`, the controller's command for state `k` is missed (dropped before the link)
/// if `misses` says so, else offered to the link at time `k`; every command due at `k` then
/// reaches the plant, which holds the newest (highest `from_k`) it has received, as both the
/// lockstep and the real-time plant agent do; before any command it applies the safe torque.
/// With a `trace`, the link and the misses are not used: period `k` applies the command of
/// the state the trace names ([`TraceReplay`]).
#[derive(Clone, Debug, Default, PartialEq)]
pub struct CommandPath {
    /// Delay, jitter (uniform in `[delay, delay + jitter]`) and loss of the command direction,
    /// as the plant's `--inject-in-*` (times are rounded to control samples).
    pub link: LinkSpec,
    /// Seed of jitter and loss: the plant's `--seed`.
    pub seed: u64,
    /// Deadline misses.
    pub misses: MissPattern,
    /// A measured delay trace to replay instead.
    pub trace: Option<Arc<DelayTrace>>,
}

impl CommandPath {
    /// A constant delay of `d` samples: the emulator with delay `d`, no jitter, no loss.
    pub fn delay(samples: usize) -> Self {
        let delay = if samples == 0 { Span::Zero } else { Span::Samples(samples as u64) };
        Self { link: LinkSpec { delay, ..LinkSpec::default() }, ..Self::default() }
    }

    /// The replay of `trace`.
    pub fn replay(trace: Arc<DelayTrace>) -> Self {
        Self { trace: Some(trace), ..Self::default() }
    }

    /// The constant part of the delay, samples of `period_s`.
    pub fn delay_samples(&self, period_s: f64) -> usize {
        usize::try_from(self.link.delay.samples(Duration::from_secs_f64(period_s)))
            .unwrap_or(usize::MAX)
    }
}

/// A command on its way: the state it answers and its torque.
#[derive(Clone, Copy, Debug)]
struct Sent {
    from_k: u64,
    tau_nm: Vec2,
}

/// The running command path of one run.
enum PathState {
    Link { link: LinkEmulator<Sent>, misses: MissPattern, held: Option<Sent> },
    Replay(TraceReplay<Sent>),
}

impl PathState {
    fn new(path: &CommandPath, period_s: f64, samples: u64) -> Result<Self, RunError> {
        if let Some(trace) = &path.trace {
            if (trace.len() as u64) < samples {
                return Err(RunError::Path(format!(
                    "the delay trace has {} periods, the run {samples}: shorten the run (--duration)",
                    trace.len()
                )));
            }
            return Ok(Self::Replay(TraceReplay::new(trace.clone())));
        }
        path.link.validate().map_err(RunError::Path)?;
        let delay = path.delay_samples(period_s) as u64;
        if delay >= samples {
            return Err(RunError::Path(format!(
                "a command delay of {delay} samples is not shorter than the run ({samples} \
                 samples): no command would ever reach the plant; give a delay below {samples} \
                 samples or a longer --duration"
            )));
        }
        let period = Duration::from_secs_f64(period_s);
        Ok(Self::Link {
            link: LinkEmulator::in_samples(&path.link, period, stream_seed(path.seed, "plant/in")),
            misses: path.misses,
            held: None,
        })
    }

    /// Offers the command of state `k` and returns what the actuator holds over period `k`.
    fn step(&mut self, k: u64, tau_nm: Vec2) -> Option<Sent> {
        let sent = Sent { from_k: k, tau_nm };
        match self {
            Self::Link { link, misses, held } => {
                if !misses.is_missed(k) {
                    if link.is_ideal() {
                        *held = Some(sent);
                    } else {
                        let _ = link.push(k, sent);
                    }
                }
                while let Some(c) = link.pop_due(k) {
                    if held.is_none_or(|h| c.from_k >= h.from_k) {
                        *held = Some(c);
                    }
                }
                *held
            }
            Self::Replay(replay) => {
                replay.offer(k, sent);
                replay.applied(k).copied()
            }
        }
    }
}

/// Runs `controller` on `scenario` with the command delayed by `delay_samples` samples, calling
/// `on_sample` for every sample in order.
pub fn run_closed_loop(
    scenario: &Scenario,
    controller: &mut dyn Controller,
    delay_samples: usize,
    on_sample: &mut dyn FnMut(&LoopSample),
) -> Result<RunOutcome, RunError> {
    let (arm, path) = (PlantEntry::simulated_arm(), CommandPath::delay(delay_samples));
    run_closed_loop_with(scenario, &arm, controller, &path, &mut |s| {
        on_sample(s);
        ControlFlow::Continue(())
    })
}

/// Runs `controller` on `scenario` over the command `path`, calling `on_sample` for every
/// sample in order; `on_sample` breaking ends the run after that sample (the outcome's metrics
/// then cover the samples run).
pub fn run_closed_loop_with(
    scenario: &Scenario,
    plant: &PlantEntry,
    controller: &mut dyn Controller,
    path: &CommandPath,
    on_sample: &mut dyn FnMut(&LoopSample) -> ControlFlow<()>,
) -> Result<RunOutcome, RunError> {
    scenario.validate()?;
    let mut plant = plant.build(&scenario.plant)?;
    let dt = scenario.plant.control_period_s;
    let limit = scenario.plant.torque_limit_nm;
    let mut metrics = MetricsAccumulator::new(scenario.settling_tolerance_rad);
    let mut commands = PathState::new(path, dt, scenario.samples())?;
    let mut last: Option<ControlOutput> = None;
    for _ in 0..scenario.samples() {
        let state = plant.state();
        let x = JointState { q: state.q, qdot: state.qdot };
        let reference = scenario.reference.sample(state.t_s);
        let control = controller.step(&x, &reference, dt);
        let held = commands.step(state.k, control.tau_nm);
        let tau_cmd = match held {
            Some(c) => c.tau_nm,
            // Gravity hold without a nominal model is refused by `validate` above.
            None => {
                scenario.nominal.map_or_else(Vec2::zeros, |n| scenario.safe_torque.torque(&n, &x.q))
            }
        };
        let tau_applied = saturate(&tau_cmd, limit);
        metrics.push(state.t_s, &control.e, &tau_applied);
        let flow = on_sample(&LoopSample {
            k: state.k,
            t_s: state.t_s,
            x,
            reference,
            control,
            tau_cmd_nm: tau_cmd,
            command_from_k: held.map(|c| c.from_k),
            tau_applied_nm: tau_applied,
            safe_torque: held.is_none(),
        });
        last = Some(control);
        if flow.is_break() {
            break;
        }
        plant.step(tau_applied)?;
    }
    Ok(RunOutcome {
        metrics: metrics.finish(),
        final_b_hat: last.and_then(|c| c.b_hat),
        final_zeta: last.and_then(|c| c.zeta).map(Into::into),
        signal_names: controller.signal_names(),
    })
}
