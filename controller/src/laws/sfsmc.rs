//! SFSMC, eq. (86) of Sai et al. (their reference \[19\]; Table 2 labels it "\[18\]"): a fixed-time
//! sliding mode controller with a known bound, on the same surface as NFSMC.
//!
//! ```text
//! τ  = −η + τ0 + τ1                                                         (86)
//! η  = C1 M0 B(e) ė + β C2 M0 D^{β−1}(e) ė − C0 q̇ − g0 − M0 q̈_d,  B(e) = Ḟ(e)
//! τ0 = −K1 Sig^{v1}(s) − K2 Sig^{v2}(s)
//! τ1 = −b(s) · 1/(1−σ) · (a0 + a1‖q̇‖² + σ‖τ0 − η‖),   b(s) = s/‖s‖ (0 if s = 0)
//! s  = ė + C1 F(e) + C2 Sig^β(e)
//! ```
//!
//! In this law's own naming `η` is the equivalent term (the `τ0` of eq. 26) and `τ0` the
//! reaching term. `f`, `σ` and `M0 = 2/(m1 + m2)·I` are as for NFSMC (interpretation doc). The
//! `eta` reported in [`ControlOutput`] is the switching magnitude `‖τ1‖`.
//!
//! | symbol | field | Table 2 |
//! |---|---|---|
//! | δ (α = 0.7, r = 1.7) | `delta` | 0.3 |
//! | β | `beta` | 1.9 |
//! | C1, C2 | `c1`, `c2` | 3·I |
//! | K1, K2 | `k1`, `k2` | 5·I |
//! | v1, v2 | `v1`, `v2` | 2.5, 0.5 |
//! | a0, a1 | `a0`, `a1` | 12, 2.2 |
//! | m1, m2 | `m1`, `m2` | 0.09, 0.20 (as NFSMC) |

use serde::{Deserialize, Serialize};
use slidewire_plant::integrator::JointState;
use slidewire_plant::{ArmParams, Vec2};

use super::nfsm::{self, validate_inverse_inertia_bounds, validate_surface_powers};
use super::surface::{BetaFactor, ReachingLaw, SlidingSurface, equivalent_torque};
use super::{ControlOutput, Controller, ControllerKind};
use crate::params::LawParams;
use crate::params::{Check, ParamError};
use crate::reference::ReferenceSample;

/// δ, Table 2.
pub const DELTA: f64 = 0.3;
/// β, Table 2.
pub const BETA: f64 = 1.9;
/// Diagonal of C1 = C2, Table 2 ("3·I2").
pub const C_DIAG: [f64; 2] = [3.0, 3.0];
/// Diagonal of K1 = K2, Table 2 ("5·I2").
pub const K_DIAG: [f64; 2] = [5.0, 5.0];
/// v1, Table 2.
pub const V1: f64 = 2.5;
/// v2, Table 2.
pub const V2: f64 = 0.5;
/// a0, Table 2.
pub const A0: f64 = 12.0;
/// a1, Table 2.
pub const A1: f64 = 2.2;

/// Parameters of SFSMC.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct SfsmcParams {
    /// δ of f (eq. 17). In (0, e⁻¹). Default 0.3.
    pub delta: f64,
    /// β. > 1. Default 1.9.
    pub beta: f64,
    /// Diagonal of C1. > 0. Default (3, 3).
    pub c1: [f64; 2],
    /// Diagonal of C2. > 0. Default (3, 3).
    pub c2: [f64; 2],
    /// Diagonal of K1. > 0. Default (5, 5).
    pub k1: [f64; 2],
    /// Diagonal of K2. > 0. Default (5, 5).
    pub k2: [f64; 2],
    /// v1. > 1. Default 2.5.
    pub v1: f64,
    /// v2. In (0, 1). Default 0.5.
    pub v2: f64,
    /// a0. > 0. Default 12.
    pub a0: f64,
    /// a1. > 0. Default 2.2.
    pub a1: f64,
    /// Lower bound of ‖M⁻¹‖ (for σ and M0). Default 0.09.
    pub m1: f64,
    /// Upper bound of ‖M⁻¹‖. Default 0.20.
    pub m2: f64,
    /// Keep `β` in `d/dt Sig^β` (item 8). Default: included.
    pub beta_factor: BetaFactor,
}

impl Default for SfsmcParams {
    fn default() -> Self {
        Self {
            delta: DELTA,
            beta: BETA,
            c1: C_DIAG,
            c2: C_DIAG,
            k1: K_DIAG,
            k2: K_DIAG,
            v1: V1,
            v2: V2,
            a0: A0,
            a1: A1,
            m1: nfsm::M1,
            m2: nfsm::M2,
            beta_factor: BetaFactor::Included,
        }
    }
}

impl LawParams for SfsmcParams {
    /// Checks every rule; `prefix` is the TOML path of this table.
    fn validate(&self, prefix: &str) -> Result<(), ParamError> {
        let c = Check::new(prefix);
        validate_inverse_inertia_bounds(&c, self.m1, self.m2)?;
        validate_surface_powers(&c, self.delta, self.beta, self.v1, self.v2)?;
        c.positive_diag("c1", &self.c1, "eq. 86")?;
        c.positive_diag("c2", &self.c2, "eq. 86")?;
        c.positive_diag("k1", &self.k1, "eq. 86")?;
        c.positive_diag("k2", &self.k2, "eq. 86")?;
        c.positive("a0", self.a0, "eq. 86")?;
        c.positive("a1", self.a1, "eq. 86")
    }
}

/// The SFSMC law of eq. (86). It has no memory.
#[derive(Clone, Debug)]
pub struct Sfsmc {
    surface: SlidingSurface,
    reaching: ReachingLaw,
    a0: f64,
    a1: f64,
    m0: f64,
    sigma: f64,
    nominal: ArmParams,
}

impl Sfsmc {
    /// Validates `params` and precomputes the constants.
    pub fn new(p: SfsmcParams, nominal: ArmParams) -> Result<Self, ParamError> {
        p.validate("sfsmc")?;
        Ok(Self {
            surface: SlidingSurface::new(p.delta, p.beta, p.c1, p.c2, p.beta_factor),
            reaching: ReachingLaw::new(p.k1, p.k2, p.v1, p.v2),
            a0: p.a0,
            a1: p.a1,
            m0: 2.0 / (p.m1 + p.m2),
            sigma: (p.m2 - p.m1) / (p.m1 + p.m2),
            nominal,
        })
    }
}

impl Controller for Sfsmc {
    fn name(&self) -> &str {
        ControllerKind::Sfsmc.as_str()
    }

    fn step(&mut self, x: &JointState, r: &ReferenceSample, _dt_s: f64) -> ControlOutput {
        let sv = self.surface.evaluate(x, r);
        let eta = equivalent_torque(self.m0, &self.nominal, x, r, &sv);
        let tau0 = self.reaching.torque(&sv.s);
        let rho = (self.a0 + self.a1 * x.qdot.norm_squared() + self.sigma * (tau0 - eta).norm())
            / (1.0 - self.sigma);
        let ns = sv.s.norm();
        let tau1 = if ns > 0.0 { -sv.s * (rho / ns) } else { Vec2::zeros() };
        ControlOutput::new(-eta + tau0 + tau1, sv.e, sv.edot, sv.s, rho)
    }

    fn reset(&mut self) {}

    /// No memory: nothing to take over.
    fn adopt(&mut self, _reported: &ControlOutput) -> bool {
        true
    }
}
