//! ANFTSMC, eq. (87) of Sai et al. (their reference \[29\]): adaptive nonsingular fast terminal
//! sliding mode control.
//!
//! ```text
//! s     = e + k1 Sig^α(e) + k2 Sig^β(ė)                                       (87)
//! τ     = τ_eq + τ_asw
//! τ_eq  = M0(q) q̈_d + C0 q̇ + G0 − M0(q)/(β k2) · |ė|^{2−β} (1 + α k1 |e|^{α−1}) sign(ė)
//! τ_asw = −M0(q) [k s + (b̂0 + b̂1‖q‖ + b̂2‖q̇‖² + η) sign(s)]
//! d/dt b̂0 = λ0 w,  d/dt b̂1 = λ1 w ‖q‖,  d/dt b̂2 = λ2 w ‖q̇‖²,   w = Σ_i |s_i| |ė_i|^{β−1}
//! ```
//!
//! Readings (interpretation doc): "ε1" is `e`; the adaptive laws are time derivatives of `b̂`,
//! integrated by explicit Euler once per period; `M0(q)` is the full nominal inertia matrix;
//! products like `|ė|^{2−β}(…)sign(ė)` are elementwise; `‖q‖`, `‖q̇‖²` are Euclidean. The
//! reported `eta` is the switching magnitude `b̂0 + b̂1‖q‖ + b̂2‖q̇‖² + η`.
//!
//! **α.** Table 2 prints `α = 0.2`, which makes `|e|^{α−1}` singular at `e = 0`; the
//! nonsingular design needs `α > β` (FNTSMC's Γ1 = 2 beside β = 5/3 agrees), so the default
//! is `α = 2`. `α < 1` (e.g. the literal 0.2) is accepted with the guard
//! `|e_i| ← max(|e_i|, singularity_floor)` inside `|e|^{α−1}`.
//!
//! | symbol | field | Table 2 / interpretation doc |
//! |---|---|---|
//! | α | `alpha` | 2 (Table 2: 0.2) |
//! | β | `beta` | 5/3 |
//! | η | `eta` | 0.5 |
//! | k | `k` | 250 |
//! | λ0, λ1, λ2 | `lambda` | 0.01 |
//! | k1, k2 | `k1`, `k2` | 1, 1 |
//! | b̂(0) | `b_hat_init` | 0 |

use serde::{Deserialize, Serialize};
use slidewire_plant::integrator::JointState;
use slidewire_plant::{ArmParams, Vec2};

use super::{ControlOutput, Controller, ControllerKind};
use crate::params::LawParams;
use crate::params::{Check, ParamError};
use crate::reference::ReferenceSample;
use crate::shaping::{Power, sign};

/// α: this project's nonsingular reading (Table 2 prints 0.2).
pub const ALPHA: f64 = 2.0;
/// α as printed in Table 2 (singular at e = 0; needs the guard).
pub const ALPHA_TABLE_2: f64 = 0.2;
/// β, Table 2.
pub const BETA: f64 = 5.0 / 3.0;
/// η, Table 2.
pub const ETA: f64 = 0.5;
/// k, Table 2.
pub const K: f64 = 250.0;
/// λ0 = λ1 = λ2, Table 2.
pub const LAMBDA: [f64; 3] = [0.01, 0.01, 0.01];
/// k1, Table 2.
pub const K1: f64 = 1.0;
/// k2, Table 2.
pub const K2: f64 = 1.0;
/// Guard on `|e|` inside `|e|^{α−1}` when α < 1, rad (this project's choice).
pub const SINGULARITY_FLOOR_RAD: f64 = 1e-6;

/// Parameters of ANFTSMC.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AnftsmcParams {
    /// α. Either > β (nonsingular design) or in (0, 1) with the guard. Default 2.
    pub alpha: f64,
    /// β. In (1, 2). Default 5/3.
    pub beta: f64,
    /// η. > 0. Default 0.5.
    pub eta: f64,
    /// k. > 0. Default 250.
    pub k: f64,
    /// (λ0, λ1, λ2). Each > 0. Default 0.01.
    pub lambda: [f64; 3],
    /// k1. > 0. Default 1.
    pub k1: f64,
    /// k2. > 0. Default 1.
    pub k2: f64,
    /// b̂(0). Each ≥ 0. Default 0.
    pub b_hat_init: [f64; 3],
    /// Floor on `|e_i|` in `|e|^{α−1}` when α < 1, rad. > 0. Default 1e-6.
    pub singularity_floor: f64,
}

impl Default for AnftsmcParams {
    fn default() -> Self {
        Self {
            alpha: ALPHA,
            beta: BETA,
            eta: ETA,
            k: K,
            lambda: LAMBDA,
            k1: K1,
            k2: K2,
            b_hat_init: [0.0; 3],
            singularity_floor: SINGULARITY_FLOOR_RAD,
        }
    }
}

impl LawParams for AnftsmcParams {
    /// Checks every rule; `prefix` is the TOML path of this table.
    fn validate(&self, prefix: &str) -> Result<(), ParamError> {
        let c = Check::new(prefix);
        c.open_interval(
            "beta",
            self.beta,
            1.0,
            2.0,
            "1 < β < 2 for a nonsingular terminal surface, eq. 87",
        )?;
        c.positive("alpha", self.alpha, "eq. 87")?;
        if self.alpha < 1.0 {
            c.positive(
                "singularity_floor",
                self.singularity_floor,
                "α < 1 makes |e|^{α−1} singular at e = 0",
            )?;
        } else if self.alpha <= self.beta {
            return Err(c.fail(
                "alpha",
                self.alpha,
                &format!(
                    "must be > β = {} (nonsingular design), or < 1 with a singularity floor",
                    self.beta
                ),
            ));
        }
        c.positive("eta", self.eta, "eq. 87")?;
        c.positive("k", self.k, "eq. 87")?;
        c.positive_diag("lambda", &self.lambda, "adaptation gains of eq. 87")?;
        c.positive("k1", self.k1, "eq. 87")?;
        c.positive("k2", self.k2, "eq. 87")?;
        c.non_negative("b_hat_init", &self.b_hat_init, "estimates of positive bounds")
    }
}

/// The ANFTSMC law of eq. (87). Memory: `b̂`.
#[derive(Clone, Debug)]
pub struct Anftsmc {
    p: AnftsmcParams,
    nominal: ArmParams,
    b_hat: [f64; 3],
    /// `|·|^{α−1}`, `|·|^α`, `|·|^{β−1}`.
    alpha_minus_one: Power,
    alpha_pow: Power,
    beta_minus_one: Power,
}

impl Anftsmc {
    /// Validates `params`.
    pub fn new(params: AnftsmcParams, nominal: ArmParams) -> Result<Self, ParamError> {
        params.validate("anftsmc")?;
        Ok(Self {
            b_hat: params.b_hat_init,
            alpha_minus_one: Power::new(params.alpha - 1.0),
            alpha_pow: Power::new(params.alpha),
            beta_minus_one: Power::new(params.beta - 1.0),
            p: params,
            nominal,
        })
    }
}

impl Controller for Anftsmc {
    fn name(&self) -> &str {
        ControllerKind::Anftsmc.as_str()
    }

    fn step(&mut self, x: &JointState, r: &ReferenceSample, dt_s: f64) -> ControlOutput {
        let p = &self.p;
        let (alpha, beta) = (p.alpha, p.beta);
        let e = x.q - r.q;
        let edot = x.qdot - r.qdot;
        let mut s = Vec2::zeros();
        let mut shape = Vec2::zeros(); // |ė|^{2−β}(1 + α k1 |e|^{α−1}) sign(ė)
        let mut w = 0.0; // Σ |s_i| |ė_i|^{β−1}
        for i in 0..2 {
            let ae = e[i].abs();
            let ad = edot[i].abs();
            let ae_guarded = if alpha < 1.0 { ae.max(p.singularity_floor) } else { ae };
            let ae_pow = self.alpha_minus_one.abs_pow(ae_guarded); // |e_i|^{α−1}
            let ad_pow = self.beta_minus_one.abs_pow(ad); // |ė_i|^{β−1}
            // sig^α(e) = |e|^{α−1}·e (with the true |e| when no guard is active).
            let sig_alpha_e = if alpha < 1.0 { self.alpha_pow.sig(e[i]) } else { ae_pow * e[i] };
            s[i] = e[i] + p.k1 * sig_alpha_e + p.k2 * ad_pow * edot[i];
            // |ė|^{2−β} = |ė| / |ė|^{β−1} (0 when ė = 0).
            let ad_2mb = if ad > 0.0 { ad / ad_pow } else { 0.0 };
            shape[i] = ad_2mb * (1.0 + alpha * p.k1 * ae_pow) * sign(edot[i]);
            w += s[i].abs() * ad_pow;
        }
        let m0 = self.nominal.inertia(&x.q);
        let c0_qdot = self.nominal.coriolis(&x.q, &x.qdot) * x.qdot;
        let tau_eq =
            m0 * r.qddot + c0_qdot + self.nominal.gravity(&x.q) - m0 * shape / (beta * p.k2);
        let b = self.b_hat;
        let rho = b[0] + b[1] * x.q.norm() + b[2] * x.qdot.norm_squared() + p.eta;
        let tau_asw = -(m0 * (s * p.k + s.map(sign) * rho));
        // Adaptive laws, explicit Euler.
        let rate = [w, w * x.q.norm(), w * x.qdot.norm_squared()];
        for i in 0..3 {
            self.b_hat[i] += dt_s * p.lambda[i] * rate[i];
        }
        ControlOutput { b_hat: Some(b), ..ControlOutput::new(tau_eq + tau_asw, e, edot, s, rho) }
    }

    fn reset(&mut self) {
        self.b_hat = self.p.b_hat_init;
    }

    /// The memory is `b̂`, eq. (87)'s adaptive gains.
    fn adopt(&mut self, reported: &ControlOutput) -> bool {
        match reported.b_hat {
            Some(b) if b.iter().all(|v| v.is_finite()) => {
                self.b_hat = b;
                true
            }
            _ => false,
        }
    }
}
