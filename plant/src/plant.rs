//! The simulated arm: configuration, reset, one control period at a time.
//!
//! Discrete-time convention (interpretation doc): at sample `k` (`t_k = k·T`) the plant exposes
//! `q(t_k)`, `q̇(t_k)`; the controller answers `u(k)`; the plant holds `sat(u(k))` (eq. 3)
//! constant over `[t_k, t_{k+1})` and integrates eq. (83) plus the disturbance of eq. (84) with
//! `substeps` classic RK4 steps of `T / substeps`.

use serde::{Deserialize, Serialize};

use crate::integrator::{JointState, rk4_step};
use crate::model::ArmParamError;
use crate::{ArmParams, Disturbance, Vec2, saturate};

/// Control period of Section 4, s (the controller runs at 1 kHz).
pub const PAPER_CONTROL_PERIOD_S: f64 = 1e-3;
/// RK4 sub-steps per control period (0.1 ms steps), interpretation doc.
pub const PAPER_SUBSTEPS: u32 = 10;
/// Initial joint positions of Section 4, rad.
pub const PAPER_Q0_RAD: [f64; 2] = [1.0, 1.5];
/// Initial joint velocities of Section 4, rad/s.
pub const PAPER_QDOT0_RAD_S: [f64; 2] = [0.0, 0.0];
/// Actuator limit of the saturation study (Section 4.4), N·m per joint.
pub const PAPER_TORQUE_LIMIT_NM: f64 = 50.0;

/// Everything the plant needs to simulate the arm.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlantConfig {
    /// Parameters of the simulated (true) arm. Default: [`ArmParams::PAPER_TRUE`].
    pub arm: ArmParams,
    /// Control period `T`, s: the torque is held for this long. Must be > 0. Default: 1 ms.
    pub control_period_s: f64,
    /// RK4 sub-steps per control period. Must be ≥ 1. Default: 10.
    pub substeps: u32,
    /// Symmetric actuator limit of eq. (3), N·m; `None` is an ideal actuator. Must be > 0.
    /// Default: `None` (the ±50 N·m study sets `Some(50.0)`).
    pub torque_limit_nm: Option<f64>,
    /// External disturbance. Default: eq. (84).
    pub disturbance: Disturbance,
    /// Initial joint positions, rad. Default: (1.0, 1.5).
    pub q0_rad: [f64; 2],
    /// Initial joint velocities, rad/s. Default: (0, 0).
    pub qdot0_rad_s: [f64; 2],
}

impl Default for PlantConfig {
    fn default() -> Self {
        Self {
            arm: ArmParams::PAPER_TRUE,
            control_period_s: PAPER_CONTROL_PERIOD_S,
            substeps: PAPER_SUBSTEPS,
            torque_limit_nm: None,
            disturbance: Disturbance::PAPER,
            q0_rad: PAPER_Q0_RAD,
            qdot0_rad_s: PAPER_QDOT0_RAD_S,
        }
    }
}

impl PlantConfig {
    /// Checks every field; the error names the field and the rule.
    pub fn validate(&self) -> Result<(), PlantError> {
        self.arm.validate()?;
        let bad = |name: &'static str, value: f64, rule: &'static str| {
            Err(PlantError::InvalidConfig { name, value, rule })
        };
        if !(self.control_period_s.is_finite() && self.control_period_s > 0.0) {
            return bad("control_period_s", self.control_period_s, "must be finite and > 0");
        }
        if self.substeps == 0 {
            return bad("substeps", 0.0, "must be ≥ 1");
        }
        if let Some(limit) = self.torque_limit_nm
            && !(limit.is_finite() && limit > 0.0)
        {
            return bad("torque_limit_nm", limit, "must be finite and > 0 (or absent)");
        }
        for (name, v) in [("q0_rad", self.q0_rad), ("qdot0_rad_s", self.qdot0_rad_s)] {
            if let Some(x) = v.iter().find(|x| !x.is_finite()) {
                return bad(name, *x, "must be finite");
            }
        }
        Ok(())
    }

    /// Time of sample `k`, s: `t_k = k·T` (computed, never accumulated, so every agent that
    /// knows `k` gets the same bits).
    #[inline]
    pub fn sample_time_s(&self, k: u64) -> f64 {
        k as f64 * self.control_period_s
    }
}

/// What the plant exposes at sample `k`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct PlantState {
    /// Sample index `k`.
    pub k: u64,
    /// Simulated time `t_k = k·T`, s.
    pub t_s: f64,
    /// Joint positions `q(t_k)`, rad.
    pub q: Vec2,
    /// Joint velocities `q̇(t_k)`, rad/s.
    pub qdot: Vec2,
}

/// The torque of one control period: what was asked and what the actuator gave.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Actuation {
    /// The commanded torque `u`, N·m.
    pub commanded: Vec2,
    /// The applied torque `sat(u)` of eq. (3), N·m.
    pub applied: Vec2,
}

/// Errors of the plant core.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
pub enum PlantError {
    /// The arm's physical parameters are invalid.
    #[error(transparent)]
    InvalidArm(#[from] ArmParamError),
    /// A configuration field is invalid.
    #[error("invalid plant configuration `{name}` = {value}: {rule}")]
    InvalidConfig {
        /// Field name.
        name: &'static str,
        /// Rejected value.
        value: f64,
        /// The rule it breaks.
        rule: &'static str,
    },
    /// A command with a NaN or infinite component was given to the actuator.
    #[error("non-finite torque command at sample {k}: {tau_nm:?}")]
    NonFiniteCommand {
        /// Sample index.
        k: u64,
        /// The command.
        tau_nm: [f64; 2],
    },
    /// A plant of a user's own failed (a driver fault, an emergency stop, a lost device).
    #[error("the plant failed: {0}")]
    Device(String),
    /// Integration produced a NaN or infinite state; the plant stops at the last finite state.
    #[error(
        "the simulated state became non-finite during sample {k} (t = {t_s} s); last finite q = {q:?}, q̇ = {qdot:?}"
    )]
    NonFiniteState {
        /// Sample index whose integration failed.
        k: u64,
        /// Its time, s.
        t_s: f64,
        /// Last finite positions.
        q: [f64; 2],
        /// Last finite velocities.
        qdot: [f64; 2],
    },
}

/// The simulated 2-link arm of Section 4: the paper's implementation of the [`Plant`](crate::Plant)
/// trait.
#[derive(Clone, Debug)]
pub struct SimulatedArm {
    config: PlantConfig,
    k: u64,
    x: JointState,
    failed: Option<PlantError>,
}

impl SimulatedArm {
    /// A plant at the configured initial state (`k = 0`).
    pub fn new(config: PlantConfig) -> Result<Self, PlantError> {
        config.validate()?;
        let x = JointState { q: config.q0_rad.into(), qdot: config.qdot0_rad_s.into() };
        Ok(Self { config, k: 0, x, failed: None })
    }

    /// Back to the initial state and `k = 0`.
    pub fn reset(&mut self) {
        self.k = 0;
        self.x = JointState { q: self.config.q0_rad.into(), qdot: self.config.qdot0_rad_s.into() };
        self.failed = None;
    }

    /// The configuration this plant runs.
    pub fn config(&self) -> &PlantConfig {
        &self.config
    }

    /// The state at the current sample.
    pub fn state(&self) -> PlantState {
        PlantState {
            k: self.k,
            t_s: self.config.sample_time_s(self.k),
            q: self.x.q,
            qdot: self.x.qdot,
        }
    }

    /// Applies `sat(tau_cmd)` over one control period and advances to sample `k + 1`.
    ///
    /// A non-finite command is refused (the state does not move). A non-finite state after
    /// integration is an error; the plant keeps its last finite state and refuses further steps
    /// until [`Plant::reset`](Self::reset).
    pub fn step(&mut self, tau_cmd_nm: Vec2) -> Result<Actuation, PlantError> {
        if let Some(err) = &self.failed {
            return Err(err.clone());
        }
        if !tau_cmd_nm.iter().all(|x| x.is_finite()) {
            return Err(PlantError::NonFiniteCommand { k: self.k, tau_nm: tau_cmd_nm.into() });
        }
        let applied = saturate(&tau_cmd_nm, self.config.torque_limit_nm);
        let arm = self.config.arm;
        let disturbance = self.config.disturbance;
        let accel = |t: f64, q: &Vec2, qdot: &Vec2| {
            arm.forward_dynamics(q, qdot, &(applied + disturbance.torque(t)))
        };
        let t_k = self.config.sample_time_s(self.k);
        let h = self.config.control_period_s / f64::from(self.config.substeps);
        let mut x = self.x;
        for j in 0..self.config.substeps {
            x = rk4_step(&accel, t_k + f64::from(j) * h, &x, h);
        }
        if !(x.q.iter().chain(x.qdot.iter()).all(|v| v.is_finite())) {
            let err = PlantError::NonFiniteState {
                k: self.k,
                t_s: t_k,
                q: self.x.q.into(),
                qdot: self.x.qdot.into(),
            };
            self.failed = Some(err.clone());
            return Err(err);
        }
        self.x = x;
        self.k += 1;
        Ok(Actuation { commanded: tau_cmd_nm, applied })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn free_config() -> PlantConfig {
        PlantConfig { disturbance: Disturbance::None, ..PlantConfig::default() }
    }

    #[test]
    fn unforced_arm_conserves_energy() {
        // τ = 0, τ_d = 0: the arm swings under gravity for 10 s; RK4 at 0.1 ms keeps the
        // energy within a tight bound.
        let mut plant = SimulatedArm::new(free_config()).unwrap();
        let arm = plant.config().arm;
        let s0 = plant.state();
        let e0 = arm.energy(&s0.q, &s0.qdot);
        let mut max_drift: f64 = 0.0;
        let mut max_speed: f64 = 0.0;
        for _ in 0..10_000 {
            plant.step(Vec2::zeros()).unwrap();
            let s = plant.state();
            max_drift = max_drift.max((arm.energy(&s.q, &s.qdot) - e0).abs());
            max_speed = max_speed.max(s.qdot.norm());
        }
        assert!(max_speed > 1.0, "the arm should actually move (max |q̇| = {max_speed})");
        assert!(max_drift < 1e-8 * (1.0 + e0.abs()), "energy drift {max_drift} J (E0 = {e0} J)");
    }

    #[test]
    fn step_applies_saturation_and_reports_both_torques() {
        let mut plant = SimulatedArm::new(PlantConfig {
            torque_limit_nm: Some(50.0),
            ..PlantConfig::default()
        })
        .unwrap();
        let act = plant.step(Vec2::new(1000.0, -20.0)).unwrap();
        assert_eq!(act.commanded, Vec2::new(1000.0, -20.0));
        assert_eq!(act.applied, Vec2::new(50.0, -20.0));
        assert_eq!(plant.state().k, 1);
        assert_eq!(plant.state().t_s, 1e-3);
    }

    #[test]
    fn reset_returns_to_the_initial_state_and_is_deterministic() {
        let mut plant = SimulatedArm::new(PlantConfig::default()).unwrap();
        let s0 = plant.state();
        let run = |p: &mut SimulatedArm| {
            for k in 0..500 {
                p.step(Vec2::new(crate::math::sin(k as f64), 3.0)).unwrap();
            }
            p.state()
        };
        let first = run(&mut plant);
        plant.reset();
        assert_eq!(plant.state(), s0);
        assert_eq!(run(&mut plant), first);
    }

    #[test]
    fn non_finite_command_is_refused_without_moving() {
        let mut plant = SimulatedArm::new(PlantConfig::default()).unwrap();
        let before = plant.state();
        let err = plant.step(Vec2::new(f64::NAN, 0.0)).unwrap_err();
        assert!(matches!(err, PlantError::NonFiniteCommand { k: 0, .. }));
        assert_eq!(plant.state(), before);
        assert!(plant.step(Vec2::zeros()).is_ok());
    }

    #[test]
    fn non_finite_state_is_an_error_not_a_silent_nan() {
        let mut plant = SimulatedArm::new(PlantConfig::default()).unwrap();
        // A finite but absurd torque makes the integration overflow.
        let err = plant.step(Vec2::new(1e307, -1e307)).unwrap_err();
        assert!(matches!(err, PlantError::NonFiniteState { k: 0, .. }), "{err}");
        assert!(plant.state().q.iter().all(|x| x.is_finite()));
        assert!(plant.step(Vec2::zeros()).is_err(), "a failed plant must not continue");
        plant.reset();
        assert!(plant.step(Vec2::zeros()).is_ok());
    }

    #[test]
    fn invalid_configuration_is_rejected_with_the_field_name() {
        let err =
            SimulatedArm::new(PlantConfig { substeps: 0, ..PlantConfig::default() }).unwrap_err();
        assert!(err.to_string().contains("substeps"), "{err}");
        let err = SimulatedArm::new(PlantConfig {
            torque_limit_nm: Some(-5.0),
            ..PlantConfig::default()
        })
        .unwrap_err();
        assert!(err.to_string().contains("torque_limit_nm"), "{err}");
    }
}
