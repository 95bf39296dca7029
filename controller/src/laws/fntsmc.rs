//! FNTSMC, eq. (88) of Sai et al. (their reference \[8\]): fast nonsingular terminal sliding
//! mode control with known bounds.
//!
//! ```text
//! S  = e + Sig^{Γ1}(e) + Sig^{Γ2}(ė)                                             (88)
//! τ  = −M0(q) [M2 S + (ζ + M1) S/‖S‖ + F2 + Γ2⁻¹ (I + Γ1 D^{Γ1−I}(e)) Sig^{2I−Γ2}(ė)]
//! ζ  = ‖M0⁻¹(q)‖ (b0 + b1‖q‖ + b2‖q̇‖²)
//! F2 = −M0⁻¹(q) (C0(q, q̇) q̇ + G0(q)) − q̈_d
//! ```
//!
//! Readings (interpretation doc): "(S + M1)" is `(ζ + M1)`; `F2` uses `C0 q̇`; `M0` is the
//! full nominal inertia `M0(q)`; `S/‖S‖ = 0` when `S = 0`. This law's `ζ` is not the
//! compensator's; it is reported as `eta = ζ + M1`, the switching magnitude.
//!
//! | symbol | field | Table 2 |
//! |---|---|---|
//! | Γ1 | `gamma1` | diag{2, 2} |
//! | Γ2 | `gamma2` | diag{5/3, 5/3} |
//! | M1, M2 | `big_m1`, `big_m2` | 2, 2 |
//! | b0, b1, b2 | `b` | 12, 2.2, 2.8 |

use serde::{Deserialize, Serialize};
use slidewire_plant::integrator::JointState;
use slidewire_plant::{ArmParams, Vec2};

use super::{ControlOutput, Controller, ControllerKind};
use crate::params::LawParams;
use crate::params::{Check, ParamError};
use crate::reference::ReferenceSample;
use crate::shaping::{MatrixNorm, Power, sign};

/// Diagonal of Γ1, Table 2.
pub const GAMMA1: [f64; 2] = [2.0, 2.0];
/// Diagonal of Γ2, Table 2.
pub const GAMMA2: [f64; 2] = [5.0 / 3.0, 5.0 / 3.0];
/// M1, Table 2.
pub const BIG_M1: f64 = 2.0;
/// M2, Table 2.
pub const BIG_M2: f64 = 2.0;
/// (b0, b1, b2), Table 2.
pub const B: [f64; 3] = [12.0, 2.2, 2.8];

/// Parameters of FNTSMC.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct FntsmcParams {
    /// Diagonal of Γ1. Each > Γ2's. Default (2, 2).
    pub gamma1: [f64; 2],
    /// Diagonal of Γ2. Each in (1, 2). Default (5/3, 5/3).
    pub gamma2: [f64; 2],
    /// M1. > 0. Default 2.
    pub big_m1: f64,
    /// M2. > 0. Default 2.
    pub big_m2: f64,
    /// (b0, b1, b2). Each > 0. Default (12, 2.2, 2.8).
    pub b: [f64; 3],
    /// Matrix norm for ‖M0⁻¹(q)‖ (item 2). Default: spectral.
    pub matrix_norm: MatrixNorm,
}

impl Default for FntsmcParams {
    fn default() -> Self {
        Self {
            gamma1: GAMMA1,
            gamma2: GAMMA2,
            big_m1: BIG_M1,
            big_m2: BIG_M2,
            b: B,
            matrix_norm: MatrixNorm::Spectral,
        }
    }
}

impl LawParams for FntsmcParams {
    /// Checks every rule; `prefix` is the TOML path of this table.
    fn validate(&self, prefix: &str) -> Result<(), ParamError> {
        let c = Check::new(prefix);
        for g2 in self.gamma2 {
            c.open_interval(
                "gamma2",
                g2,
                1.0,
                2.0,
                "1 < Γ2 < 2 for a nonsingular terminal surface, eq. 88",
            )?;
        }
        for (g1, g2) in self.gamma1.iter().zip(self.gamma2) {
            if !(g1.is_finite() && *g1 > g2) {
                return Err(c.fail(
                    "gamma1",
                    g1,
                    &format!("must be > Γ2 = {g2} (fast terminal surface, eq. 88)"),
                ));
            }
        }
        c.positive("big_m1", self.big_m1, "eq. 88")?;
        c.positive("big_m2", self.big_m2, "eq. 88")?;
        c.positive_diag("b", &self.b, "known bounds of eq. 88")
    }
}

/// The FNTSMC law of eq. (88). It has no memory.
#[derive(Clone, Debug)]
pub struct Fntsmc {
    p: FntsmcParams,
    nominal: ArmParams,
    /// `|·|^{Γ1,i − 1}` and `|·|^{Γ2,i − 1}` per joint.
    gamma1_minus_one: [Power; 2],
    gamma2_minus_one: [Power; 2],
}

impl Fntsmc {
    /// Validates `params`.
    pub fn new(params: FntsmcParams, nominal: ArmParams) -> Result<Self, ParamError> {
        params.validate("fntsmc")?;
        Ok(Self {
            gamma1_minus_one: params.gamma1.map(|g| Power::new(g - 1.0)),
            gamma2_minus_one: params.gamma2.map(|g| Power::new(g - 1.0)),
            p: params,
            nominal,
        })
    }
}

impl Controller for Fntsmc {
    fn name(&self) -> &str {
        ControllerKind::Fntsmc.as_str()
    }

    fn step(&mut self, x: &JointState, r: &ReferenceSample, _dt_s: f64) -> ControlOutput {
        let p = &self.p;
        let e = x.q - r.q;
        let edot = x.qdot - r.qdot;
        let mut s = Vec2::zeros();
        let mut shape = Vec2::zeros(); // Γ2⁻¹ (I + Γ1 D^{Γ1−1}(e)) Sig^{2−Γ2}(ė)
        for i in 0..2 {
            let (g1, g2) = (p.gamma1[i], p.gamma2[i]);
            let ae_pow = self.gamma1_minus_one[i].abs_pow(e[i]); // |e_i|^{Γ1−1}
            let ad = edot[i].abs();
            let ad_pow = self.gamma2_minus_one[i].abs_pow(ad); // |ė_i|^{Γ2−1}
            s[i] = e[i] + ae_pow * e[i] + ad_pow * edot[i];
            let ad_2mg = if ad > 0.0 { ad / ad_pow } else { 0.0 }; // |ė_i|^{2−Γ2}
            shape[i] = (1.0 + g1 * ae_pow) * ad_2mg * sign(edot[i]) / g2;
        }
        let m0 = self.nominal.inertia(&x.q);
        let m0_inv = m0.try_inverse().unwrap_or_else(slidewire_plant::Mat2::zeros);
        let zeta = p.matrix_norm.of(&m0_inv)
            * (p.b[0] + p.b[1] * x.q.norm() + p.b[2] * x.qdot.norm_squared());
        let c0_qdot = self.nominal.coriolis(&x.q, &x.qdot) * x.qdot;
        let f2 = -(m0_inv * (c0_qdot + self.nominal.gravity(&x.q))) - r.qddot;
        let ns = s.norm();
        let unit = if ns > 0.0 { s / ns } else { Vec2::zeros() };
        let eta = zeta + p.big_m1;
        let v = s * p.big_m2 + unit * eta + f2 + shape;
        ControlOutput::new(-(m0 * v), e, edot, s, eta)
    }

    fn reset(&mut self) {}

    /// No memory: nothing to take over.
    fn adopt(&mut self, _reported: &ControlOutput) -> bool {
        true
    }
}
