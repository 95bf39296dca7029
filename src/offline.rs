//! The closed loop run in-process: the same plant and controller cores the agents wire to Zenoh,
//! called directly, sample by sample.

use std::collections::VecDeque;

use slidewire_controller::{ControlOutput, Controller, ReferenceSample};
use slidewire_plant::integrator::JointState;
use slidewire_plant::{Plant, PlantError, Vec2, saturate};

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
}

/// Runs `controller` on `scenario` with the command delayed by `delay_samples` samples, calling
/// `on_sample` for every sample in order.
pub fn run_closed_loop(
    scenario: &Scenario,
    controller: &mut dyn Controller,
    delay_samples: usize,
    on_sample: &mut dyn FnMut(&LoopSample),
) -> Result<RunOutcome, RunError> {
    scenario.validate()?;
    let mut plant = Plant::new(scenario.plant.clone())?;
    let dt = scenario.plant.control_period_s;
    let limit = scenario.plant.torque_limit_nm;
    let mut metrics = MetricsAccumulator::new(scenario.settling_tolerance_rad);
    let mut pending: VecDeque<Vec2> = VecDeque::with_capacity(delay_samples + 1);
    let mut last: Option<ControlOutput> = None;
    for _ in 0..scenario.samples() {
        let state = plant.state();
        let x = JointState { q: state.q, qdot: state.qdot };
        let reference = scenario.reference.sample(state.t_s);
        let control = controller.step(&x, &reference, dt);
        pending.push_back(control.tau_nm);
        let (tau_cmd, safe) = if pending.len() > delay_samples {
            (pending.pop_front().unwrap_or_else(Vec2::zeros), false)
        } else {
            (scenario.safe_torque.torque(&scenario.nominal, &x.q), true)
        };
        let tau_applied = saturate(&tau_cmd, limit);
        metrics.push(state.t_s, &control.e, &tau_applied);
        on_sample(&LoopSample {
            k: state.k,
            t_s: state.t_s,
            x,
            reference,
            control,
            tau_cmd_nm: tau_cmd,
            tau_applied_nm: tau_applied,
            safe_torque: safe,
        });
        plant.step(tau_cmd)?;
        last = Some(control);
    }
    Ok(RunOutcome {
        metrics: metrics.finish(),
        final_b_hat: last.and_then(|c| c.b_hat),
        final_zeta: last.and_then(|c| c.zeta).map(Into::into),
    })
}
