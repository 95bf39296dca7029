//! A scenario: the plant configuration, the reference, the nominal model the controllers know,
//! and how long to run. [`Scenario::paper`] is Section 4 as fixed by the interpretation doc.

use serde::Serialize;
use slidewire_controller::Reference;
use slidewire_plant::{ArmParams, PlantConfig, SafeTorque};

use crate::metrics::SETTLING_TOLERANCE_RAD;

/// Duration of the paper's simulations, s.
pub const PAPER_DURATION_S: f64 = 10.0;
/// The longest run a scenario may ask for, s: a day. (Longer runs are a typo until the
/// per-sample records are streamed to disk instead of kept.)
pub const MAX_DURATION_S: f64 = 86_400.0;

/// What one run simulates (independent of the controller).
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct Scenario {
    /// The simulated arm, its integration and actuator.
    pub plant: PlantConfig,
    /// The nominal model given to the controllers (`M0`, `C0`, `G0`). Default: Section 4.
    pub nominal: ArmParams,
    /// Desired trajectory. Default: eq. (85).
    pub reference: Reference,
    /// Run length, s. The run has `round(duration / T)` samples.
    pub duration_s: f64,
    /// What the actuator applies when it has no command (before the first command of a
    /// delayed loop, on a watchdog trip). Default: zero.
    pub safe_torque: SafeTorque,
    /// Tolerance of the settling-time metric, rad. Default 1e-3.
    pub settling_tolerance_rad: f64,
}

impl Scenario {
    /// Section 4: 10 s, 1 kHz control, 10 RK4 sub-steps, eq. (84) disturbance, no saturation.
    pub fn paper() -> Self {
        Self {
            plant: PlantConfig::default(),
            nominal: ArmParams::PAPER_NOMINAL,
            reference: Reference::Paper,
            duration_s: PAPER_DURATION_S,
            safe_torque: SafeTorque::Zero,
            settling_tolerance_rad: SETTLING_TOLERANCE_RAD,
        }
    }

    /// The same scenario with another actuator limit (N·m, `None` = ideal actuator).
    pub fn with_saturation(mut self, limit_nm: Option<f64>) -> Self {
        self.plant.torque_limit_nm = limit_nm;
        self
    }

    /// The same scenario with another duration.
    pub fn with_duration(mut self, duration_s: f64) -> Self {
        self.duration_s = duration_s;
        self
    }

    /// Number of control samples `N = round(duration / T)`.
    pub fn samples(&self) -> u64 {
        let n = (self.duration_s / self.plant.control_period_s).round();
        if n.is_finite() && n > 0.0 { n as u64 } else { 0 }
    }

    /// Checks the plant configuration and the run length.
    pub fn validate(&self) -> Result<(), ScenarioError> {
        self.plant.validate().map_err(|e| ScenarioError(e.to_string()))?;
        self.nominal.validate().map_err(|e| ScenarioError(format!("nominal model: {e}")))?;
        if !(self.duration_s.is_finite() && self.duration_s <= MAX_DURATION_S) {
            return Err(ScenarioError(format!(
                "duration {} s: give a run length of at most {MAX_DURATION_S} s (a day)",
                self.duration_s
            )));
        }
        if self.samples() == 0 {
            return Err(ScenarioError(format!(
                "duration {} s is shorter than one control period ({} s)",
                self.duration_s, self.plant.control_period_s
            )));
        }
        if !(self.settling_tolerance_rad.is_finite() && self.settling_tolerance_rad > 0.0) {
            return Err(ScenarioError("settling tolerance must be finite and > 0".into()));
        }
        Ok(())
    }
}

/// The scenario cannot be run.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("invalid scenario: {0}")]
pub struct ScenarioError(pub String);
