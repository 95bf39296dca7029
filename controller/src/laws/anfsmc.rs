//! ANFSMC, Section 3.2 of Sai et al.: NFSMC whose uncertainty bound is estimated online,
//! eqs. (60)–(62).
//!
//! ```text
//! τ    = −τ0 + τ1 + τ_a2                                                  (62)
//! τ_a2 = −sign(s) η_a                                                     (60)
//! η_a  = 1/(1−σ) exp(‖M0⁻¹‖^ε − 1) (b̂0 + b̂1‖q‖ + b̂2‖q̇‖² + σ‖τ1 − τ0‖)
//! d/dt b̂0 = μ0‖s‖,  d/dt b̂1 = μ1‖s‖‖q‖,  d/dt b̂2 = μ2‖s‖‖q̇‖²              (61)
//! ```
//!
//! `τ0`, `τ1` as in [`super::nfsmc`]. The adaptive law is integrated once per control period
//! by explicit Euler (interpretation doc item 6): `b̂(k+1) = b̂(k) + T·ḃ̂(k)`.
//!
//! | symbol | field | Table 1 (item 6) |
//! |---|---|---|
//! | μ0, μ1, μ2 | [`AnfsmcParams::mu`] | 0.67 (Table 1's "adaptive constant λ") |
//! | b̂(0) | [`AnfsmcParams::b_hat_init`] | 0, 0, 0 |

use serde::{Deserialize, Serialize};
use slidewire_plant::integrator::JointState;
use slidewire_plant::{ArmParams, Vec2};

use super::nfsm::{Nfsm, NfsmDesign, NfsmTerms};
use super::{ControlOutput, Controller, ControllerKind};
use crate::params::LawParams;
use crate::params::{Check, ParamError};
use crate::reference::ReferenceSample;

/// Adaptation gains μ0 = μ1 = μ2, Table 1 ("adaptive constant λ = 0.67").
pub const MU: [f64; 3] = [0.67, 0.67, 0.67];
/// Initial estimates b̂(0), Section 4.2.
pub const B_HAT_INIT: [f64; 3] = [0.0, 0.0, 0.0];

/// Parameters of ANFSMC.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AnfsmcParams {
    /// Shared design constants (Table 1).
    pub design: NfsmDesign,
    /// Adaptation gains (μ0, μ1, μ2) of eq. (61). Each > 0. Default 0.67.
    pub mu: [f64; 3],
    /// Initial estimates (b̂0, b̂1, b̂2). Each ≥ 0. Default 0.
    pub b_hat_init: [f64; 3],
}

impl Default for AnfsmcParams {
    fn default() -> Self {
        Self { design: NfsmDesign::default(), mu: MU, b_hat_init: B_HAT_INIT }
    }
}

impl LawParams for AnfsmcParams {
    /// Checks every rule; `prefix` is the TOML path of this table.
    fn validate(&self, prefix: &str) -> Result<(), ParamError> {
        self.design.validate(&format!("{prefix}.design"))?;
        let c = Check::new(prefix);
        c.positive_diag("mu", &self.mu, "positive gains of eq. 61")?;
        c.non_negative("b_hat_init", &self.b_hat_init, "estimates of positive bounds")
    }
}

/// The ANFSMC law of eqs. (60)–(62). Memory: `b̂`.
#[derive(Clone, Debug)]
pub struct Anfsmc {
    nfsm: Nfsm,
    mu: [f64; 3],
    b_hat_init: [f64; 3],
    /// `b̂(k)`.
    b_hat: [f64; 3],
}

/// The ANFSMC torque at one sample, before the memory advances (shared with ANFSMC-AS).
#[derive(Clone, Copy, Debug)]
pub(crate) struct AnfsmcTorque {
    pub(crate) terms: NfsmTerms,
    pub(crate) eta: f64,
    /// `−τ0 + τ1 + τ_a2` (or `+τ0`, see `anfsmc_as::Tau0Sign`).
    pub(crate) tau2: Vec2,
}

impl Anfsmc {
    /// Validates `params` and precomputes the constants.
    pub fn new(params: AnfsmcParams, nominal: ArmParams) -> Result<Self, ParamError> {
        params.validate("anfsmc")?;
        Ok(Self::from_valid(&params, nominal))
    }

    pub(crate) fn from_valid(params: &AnfsmcParams, nominal: ArmParams) -> Self {
        Self {
            nfsm: Nfsm::new(&params.design, nominal),
            mu: params.mu,
            b_hat_init: params.b_hat_init,
            b_hat: params.b_hat_init,
        }
    }

    /// The current estimates `b̂(k)`.
    pub fn b_hat(&self) -> [f64; 3] {
        self.b_hat
    }

    /// `s`, `τ0`, `τ1`, `η_a` and `τ_a2` from `b̂(k)`, eqs. (60), (62).
    #[inline]
    pub(crate) fn torque_terms(&self, x: &JointState, r: &ReferenceSample) -> AnfsmcTorque {
        let terms = self.nfsm.terms(x, r);
        let eta = self.nfsm.eta(&self.b_hat, x, &terms);
        let tau2 = self.nfsm.switching_torque(&terms.sv.s, eta);
        AnfsmcTorque { terms, eta, tau2 }
    }

    /// `b̂(k+1) = b̂(k) + T·μ∘(‖s‖, ‖s‖‖q‖, ‖s‖‖q̇‖²)`, eq. (61) by explicit Euler.
    #[inline]
    pub(crate) fn adapt(&mut self, x: &JointState, s: &Vec2, dt_s: f64) {
        let ns = s.norm();
        let rate = [ns, ns * x.q.norm(), ns * x.qdot.norm_squared()];
        for i in 0..3 {
            self.b_hat[i] += dt_s * self.mu[i] * rate[i];
        }
    }

    /// `m0` of `M0 = m0·I` (eq. 47), needed by the compensator's `τ_sa`.
    pub(crate) fn m0(&self) -> f64 {
        self.nfsm.m0
    }

    pub(crate) fn reset_estimates(&mut self) {
        self.b_hat = self.b_hat_init;
    }

    /// Takes over estimates `b̂(k)` another instance used (finite ones only).
    pub(crate) fn adopt_estimates(&mut self, b_hat: Option<[f64; 3]>) -> bool {
        match b_hat {
            Some(b) if b.iter().all(|v| v.is_finite()) => {
                self.b_hat = b;
                true
            }
            _ => false,
        }
    }
}

impl Controller for Anfsmc {
    fn name(&self) -> &str {
        ControllerKind::Anfsmc.as_str()
    }

    fn step(&mut self, x: &JointState, r: &ReferenceSample, dt_s: f64) -> ControlOutput {
        let b_hat = self.b_hat;
        let a = self.torque_terms(x, r);
        self.adapt(x, &a.terms.sv.s, dt_s);
        let tau = -a.terms.tau0 + a.terms.tau1 + a.tau2; // (62)
        ControlOutput {
            b_hat: Some(b_hat),
            ..ControlOutput::new(tau, a.terms.sv.e, a.terms.sv.edot, a.terms.sv.s, a.eta)
        }
    }

    fn reset(&mut self) {
        self.reset_estimates();
    }

    /// The memory is `b̂` (eq. 61).
    fn adopt(&mut self, reported: &ControlOutput) -> bool {
        self.adopt_estimates(reported.b_hat)
    }
}
