//! ANFSMC-AS, Section 3.3 of Sai et al.: ANFSMC with the actuator-saturation compensator,
//! eqs. (71)–(74).
//!
//! ```text
//! τ    = −τ0 + τ1 + τ2 + τ_sa                                           (74), item 7: −τ0
//! τ2   = −sign(s)/(1−σ) exp(‖M0⁻¹‖^ε − 1) (b̂0 + b̂1‖q‖ + b̂2‖q̇‖² + σ‖τ1 − τ0‖)
//! τ_sa = −Kd M0⁻¹ ζ                                                     (73)
//! ```
//!
//! `τ0`, `τ1`, `b̂` as in [`super::anfsmc`] and `ζ` as in [`super::compensator`]. At sample `k`
//! the command `u(k)` includes `τ_sa(ζ(k))`; with the configured actuator limit the controller
//! forms `Δu(k) = u(k) − sat(u(k))`, which drives `ζ(k) → ζ(k+1)` (interpretation doc item 12).
//!
//! Eq. (74) prints `+τ0`; only `−τ0` gives the cancellation of eq. (37), so this project uses
//! `−τ0` and offers the literal sign as [`Tau0Sign::Literal`] (item 7).

use serde::{Deserialize, Serialize};
use slidewire_plant::integrator::JointState;
use slidewire_plant::{ArmParams, saturate};

use super::anfsmc::{Anfsmc, AnfsmcParams};
use super::compensator::{Compensator, CompensatorParams};
use super::{ControlOutput, Controller, ControllerKind};
use crate::params::LawParams;
use crate::params::ParamError;
use crate::reference::ReferenceSample;

/// The sign of `τ0` in eq. (74) (interpretation doc item 7).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Tau0Sign {
    /// `τ = −τ0 + …`, as in eqs. (25) and (62). This project's choice.
    #[default]
    Corrected,
    /// `τ = +τ0 + …`, eq. (74) as printed.
    Literal,
}

/// Parameters of ANFSMC-AS.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AnfsmcAsParams {
    /// The ANFSMC part (Table 1).
    pub anfsmc: AnfsmcParams,
    /// The compensator (Table 1, item 12).
    pub compensator: CompensatorParams,
    /// Sign of `τ0` in eq. (74). Default: corrected (`−τ0`).
    pub tau0_sign: Tau0Sign,
}

impl LawParams for AnfsmcAsParams {
    /// Checks every rule; `prefix` is the TOML path of this table.
    fn validate(&self, prefix: &str) -> Result<(), ParamError> {
        self.anfsmc.validate(&format!("{prefix}.anfsmc"))?;
        self.compensator.validate(&format!("{prefix}.compensator"))
    }
}

/// The ANFSMC-AS law of eq. (74). Memory: `b̂` and `ζ`.
#[derive(Clone, Debug)]
pub struct AnfsmcAs {
    anfsmc: Anfsmc,
    compensator: Compensator,
    tau0_sign: f64,
    actuator_limit_nm: Option<f64>,
}

impl AnfsmcAs {
    /// Validates `params`; `actuator_limit_nm` is the limit of eq. (3) the plant applies
    /// (`None`: an ideal actuator, so `Δu = 0` and the compensator only decays).
    pub fn new(
        params: AnfsmcAsParams,
        nominal: ArmParams,
        actuator_limit_nm: Option<f64>,
    ) -> Result<Self, ParamError> {
        params.validate("anfsmc_as")?;
        if let Some(limit) = actuator_limit_nm
            && !(limit.is_finite() && limit > 0.0)
        {
            return Err(ParamError::new("actuator_limit_nm", limit, "must be finite and > 0"));
        }
        let anfsmc = Anfsmc::from_valid(&params.anfsmc, nominal);
        let design = &params.anfsmc.design;
        let compensator = Compensator::new(
            &params.compensator,
            1.0 - design.delta,
            design.beta,
            design.kd,
            anfsmc.m0(),
        );
        let tau0_sign = match params.tau0_sign {
            Tau0Sign::Corrected => -1.0,
            Tau0Sign::Literal => 1.0,
        };
        Ok(Self { anfsmc, compensator, tau0_sign, actuator_limit_nm })
    }
}

impl Controller for AnfsmcAs {
    fn name(&self) -> &str {
        ControllerKind::AnfsmcAs.as_str()
    }

    fn step(&mut self, x: &JointState, r: &ReferenceSample, dt_s: f64) -> ControlOutput {
        let b_hat = self.anfsmc.b_hat();
        let zeta = self.compensator.zeta();
        let a = self.anfsmc.torque_terms(x, r);
        let tau_sa = self.compensator.torque(); // (73)
        let u = a.terms.tau0 * self.tau0_sign + a.terms.tau1 + a.tau2 + tau_sa; // (74)
        let delta_u = u - saturate(&u, self.actuator_limit_nm);
        self.anfsmc.adapt(x, &a.terms.sv.s, dt_s); // (61)
        self.compensator.advance(&a.terms.sv.s, &a.terms.sv.edot, &delta_u, dt_s); // (71)
        ControlOutput {
            tau_sa_nm: tau_sa,
            b_hat: Some(b_hat),
            zeta: Some(zeta),
            delta_u_nm: Some(delta_u),
            ..ControlOutput::new(u, a.terms.sv.e, a.terms.sv.edot, a.terms.sv.s, a.eta)
        }
    }

    fn reset(&mut self) {
        self.anfsmc.reset_estimates();
        self.compensator.reset();
    }

    /// The memory is `b̂` (eq. 61) and `ζ` (eq. 71); both or neither are taken over.
    fn adopt(&mut self, reported: &ControlOutput) -> bool {
        match reported.zeta {
            Some(z) if z.iter().all(|v| v.is_finite()) && reported.b_hat.is_some() => {
                self.anfsmc.adopt_estimates(reported.b_hat) && {
                    self.compensator.adopt(z);
                    true
                }
            }
            _ => false,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use slidewire_plant::Vec2;

    #[test]
    fn a_law_that_adopts_another_s_memory_continues_it_to_the_bit() {
        let nominal = ArmParams::PAPER_NOMINAL;
        let mut active = AnfsmcAs::new(AnfsmcAsParams::default(), nominal, Some(50.0)).unwrap();
        let mut late = AnfsmcAs::new(AnfsmcAsParams::default(), nominal, Some(50.0)).unwrap();
        let reference = crate::reference::Reference::PAPER;
        let state = |k: u32| {
            let t = f64::from(k) * 1e-3;
            JointState {
                q: Vec2::new(1.0 - 0.3 * libm::sin(t), 1.5 + 0.2 * t),
                qdot: Vec2::new(-0.3 * libm::cos(t), 0.2),
            }
        };
        // The active law runs from k = 0; the late one joins at k = 500 (its b̂, ζ from 0).
        let mut outputs = Vec::new();
        for k in 0..1000 {
            let r = reference.sample(f64::from(k) * 1e-3);
            outputs.push(active.step(&state(k), &r, 1e-3));
            if k >= 500 {
                late.step(&state(k), &r, 1e-3);
            }
        }
        let at = 900;
        assert_ne!(late.anfsmc.b_hat(), outputs[at].b_hat.unwrap(), "the memories drifted");
        assert!(late.adopt(&outputs[at]));
        let mut again = AnfsmcAs::new(AnfsmcAsParams::default(), nominal, Some(50.0)).unwrap();
        assert!(!again.adopt(&ControlOutput { zeta: None, ..outputs[at] }), "b̂ without ζ");
        for k in at..1000 {
            let r = reference.sample(k as f64 * 1e-3);
            let out = late.step(&state(k as u32), &r, 1e-3);
            assert_eq!(out.tau_nm.map(f64::to_bits), outputs[k].tau_nm.map(f64::to_bits), "k {k}");
        }
    }

    #[test]
    fn without_saturation_error_it_is_anfsmc_plus_the_compensation_torque() {
        let nominal = ArmParams::PAPER_NOMINAL;
        let mut plain = Anfsmc::new(AnfsmcParams::default(), nominal).unwrap();
        let mut with_as = AnfsmcAs::new(AnfsmcAsParams::default(), nominal, None).unwrap();
        let x = JointState { q: Vec2::new(1.0, 1.5), qdot: Vec2::new(0.1, -0.2) };
        let r = crate::reference::Reference::PAPER.sample(0.0);
        let a = plain.step(&x, &r, 1e-3);
        let b = with_as.step(&x, &r, 1e-3);
        assert_eq!(b.delta_u_nm, Some(Vec2::zeros()));
        assert!((b.tau_nm - (a.tau_nm + b.tau_sa_nm)).norm() < 1e-12);
        assert!(b.tau_sa_nm.norm() > 0.0 && b.tau_sa_nm.norm() < 0.01);
    }
}
