//! NFSMC, Section 3.1 of Sai et al.: nonsingular fixed-time sliding mode control with a known
//! bound of the lumped uncertainty, eqs. (17)–(31).
//!
//! ```text
//! τ  = −τ0 + τ1 + τ2                                                      (25)
//! τ0 = C1 M0 Ḟ(e) ė + β C2 M0 D^{β−1}(e) ė − C0 q̇ − G0 − M0 q̈_d           (26)
//! τ1 = −Kp Sig^{v1}(s) − Kd Sig^{v2}(s)                                    (27)
//! τ2 = −sign(s) η                                                          (28)
//! η  = 1/(1−σ) exp(‖M0⁻¹‖^ε − 1) (b0 + b1‖q‖ + b2‖q̇‖² + σ‖τ1 − τ0‖)       (29)
//! ```
//!
//! | symbol | field | Table 1 (interpretation doc item 5) |
//! |---|---|---|
//! | b0, b1, b2 | [`NfsmcParams::b`] | 9.5, 2.2, 2.8 (the second "b1" is b2) |
//! | the rest | [`NfsmcParams::design`] | see [`super::nfsm`] |

use serde::{Deserialize, Serialize};
use slidewire_plant::ArmParams;
use slidewire_plant::integrator::JointState;

use super::nfsm::{Nfsm, NfsmDesign};
use super::{ControlOutput, Controller, ControllerKind};
use crate::params::LawParams;
use crate::params::{Check, ParamError};
use crate::reference::ReferenceSample;

/// Known bounds (b0, b1, b2) of eq. (32), Table 1.
pub const B_KNOWN: [f64; 3] = [9.5, 2.2, 2.8];

/// Parameters of NFSMC.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NfsmcParams {
    /// Shared design constants (Table 1).
    pub design: NfsmDesign,
    /// Known bounds (b0, b1, b2) of the lumped uncertainty, eq. (32). Each > 0.
    /// Default (9.5, 2.2, 2.8).
    pub b: [f64; 3],
}

impl Default for NfsmcParams {
    fn default() -> Self {
        Self { design: NfsmDesign::default(), b: B_KNOWN }
    }
}

impl LawParams for NfsmcParams {
    /// Checks every rule; `prefix` is the TOML path of this table.
    fn validate(&self, prefix: &str) -> Result<(), ParamError> {
        self.design.validate(&format!("{prefix}.design"))?;
        Check::new(prefix).positive_diag("b", &self.b, "positive constants of eq. 32")
    }
}

/// The NFSMC law of eqs. (25)–(29). It has no memory.
#[derive(Clone, Debug)]
pub struct Nfsmc {
    nfsm: Nfsm,
    b: [f64; 3],
}

impl Nfsmc {
    /// Validates `params` and precomputes the constants.
    pub fn new(params: NfsmcParams, nominal: ArmParams) -> Result<Self, ParamError> {
        params.validate("nfsmc")?;
        Ok(Self { nfsm: Nfsm::new(&params.design, nominal), b: params.b })
    }
}

impl Controller for Nfsmc {
    fn name(&self) -> &str {
        ControllerKind::Nfsmc.as_str()
    }

    fn step(&mut self, x: &JointState, r: &ReferenceSample, _dt_s: f64) -> ControlOutput {
        let t = self.nfsm.terms(x, r);
        let eta = self.nfsm.eta(&self.b, x, &t); // (29)
        let tau2 = self.nfsm.switching_torque(&t.sv.s, eta); // (28)
        ControlOutput::new(-t.tau0 + t.tau1 + tau2, t.sv.e, t.sv.edot, t.sv.s, eta) // (25)
    }

    fn reset(&mut self) {}

    /// No memory: nothing to take over.
    fn adopt(&mut self, _reported: &ControlOutput) -> bool {
        true
    }
}
