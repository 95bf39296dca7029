//! PD + gravity compensation on the nominal model, a law of a user's own crate:
//!
//! ```text
//! τ = G0(q) − Kp e − Kd ė,    e = q − q_d,  ė = q̇ − q̇_d
//! ```
//!
//! [`registry`] is the paper's six laws plus this one, under the name `pd-gravity`; the binary
//! of this crate hands it to slidewire's command line, so every command runs it with
//! `-c pd-gravity` and reads its gains from the `[pd_gravity]` table of `--params`. [`plants`]
//! adds a plant of its own ([`payload`]: the arm picking up a payload), `--plant payload`.

pub mod payload;

use serde::{Deserialize, Serialize};
use slidewire_controller::{
    ControlOutput, Controller, JointState, LawEntry, LawParams, ParamError, ReferenceSample,
    Registry,
};
use slidewire_plant::{ArmParams, Plants, Vec2};

/// The gains (the `[pd_gravity]` table of a `--params` file).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct PdGravityParams {
    /// Diagonal of `Kp`, N·m/rad, ≥ 0. Default `[600, 600]`.
    pub kp: [f64; 2],
    /// Diagonal of `Kd`, N·m·s/rad, ≥ 0. Default `[150, 150]`.
    pub kd: [f64; 2],
}

impl Default for PdGravityParams {
    fn default() -> Self {
        Self { kp: [600.0, 600.0], kd: [150.0, 150.0] }
    }
}

impl LawParams for PdGravityParams {
    fn validate(&self, table: &str) -> Result<(), ParamError> {
        for (name, gains) in [("kp", self.kp), ("kd", self.kd)] {
            if let Some(g) = gains.iter().find(|g| !(g.is_finite() && **g >= 0.0)) {
                return Err(ParamError::new(
                    format!("{table}.{name}"),
                    g,
                    "must be finite and ≥ 0",
                ));
            }
        }
        Ok(())
    }
}

/// The law: no memory, so `reset` has nothing to do.
pub struct PdGravity {
    gains: PdGravityParams,
    nominal: ArmParams,
}

impl Controller for PdGravity {
    fn name(&self) -> &str {
        "pd-gravity"
    }

    fn step(&mut self, x: &JointState, r: &ReferenceSample, _dt_s: f64) -> ControlOutput {
        let (e, edot) = (x.q - r.q, x.qdot - r.qdot);
        let g = self.nominal.gravity(&x.q);
        let kp = Vec2::from(self.gains.kp);
        let kd = Vec2::from(self.gains.kd);
        let tau = g - kp.component_mul(&e) - kd.component_mul(&edot);
        // s: the PD "surface" ė + Kd⁻¹Kp e is not this law's; record e as its variable.
        ControlOutput::new(tau, e, edot, e, 0.0).with_signals(&[g[0], g[1]])
    }

    fn reset(&mut self) {}

    /// No memory: a hot standby running it needs nothing from the active one.
    fn adopt(&mut self, _reported: &ControlOutput) -> bool {
        true
    }

    fn signal_names(&self) -> Vec<String> {
        vec!["gravity_1".into(), "gravity_2".into()]
    }
}

/// The paper's simulated arm and [`payload`]'s arm picking up a payload (`--plant payload`).
pub fn plants() -> Plants {
    Plants::paper().register(payload::entry())
}

/// The paper's six laws and `pd-gravity`.
pub fn registry() -> Registry {
    let mut laws = Registry::paper();
    laws.register(
        LawEntry::new("pd-gravity", "PD + gravity compensation on the nominal model", |p, s| {
            Ok(PdGravity { gains: p, nominal: s.nominal()? })
        })
        .title("PD+G"),
    );
    laws
}
