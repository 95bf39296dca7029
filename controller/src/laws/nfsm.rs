//! The design constants that NFSMC, ANFSMC and ANFSMC-AS share (Table 1), and the switching
//! term built from them, eqs. (28)–(31) and (60).
//!
//! | symbol | field | Table 1 / interpretation doc | rule |
//! |---|---|---|---|
//! | m1, m2 | `m1`, `m2` | 0.09, 0.20 (Table 1's 0.2/0.09 swapped, item 1) | 0 < m1 < m2 |
//! | ε0 | `epsilon0` | 0.001 | > 0 |
//! | δ | `delta` | 0.3 | δ ∈ (0, e⁻¹) |
//! | β | `beta` | 1.9 | β > 1 |
//! | v1, v2 | `v1`, `v2` | 2.5, 0.5 | v1 > 1, 0 < v2 < 1 |
//! | C1, C2, Kp, Kd | `c1`, `c2`, `kp`, `kd` | 5·I | positive-definite diagonal |
//!
//! Derived: `σ = (m2 − m1)/(m1 + m2)` (31), `M0 = 2/(m1 + m2)·I` (47),
//! `ε = ε0·sign(‖M0⁻¹‖ − 1)` (30).

use serde::{Deserialize, Serialize};
use slidewire_plant::integrator::JointState;
use slidewire_plant::{ArmParams, Mat2, Vec2};

use crate::math::{exp, powf};
use crate::params::{Check, ParamError};
use crate::reference::ReferenceSample;
use crate::shaping::{MatrixNorm, sign_vec};

use super::surface::{BetaFactor, ReachingLaw, SlidingSurface, SurfaceValue, equivalent_torque};

/// Lower bound m1 of ‖M⁻¹(q)‖ (Table 1 prints 0.2 and 0.09 the wrong way round; item 1).
pub const M1: f64 = 0.09;
/// Upper bound m2 of ‖M⁻¹(q)‖ (item 1).
pub const M2: f64 = 0.20;
/// ε0, Table 1.
pub const EPSILON0: f64 = 0.001;
/// δ, Table 1.
pub const DELTA: f64 = 0.3;
/// β, Table 1.
pub const BETA: f64 = 1.9;
/// v1, Table 1.
pub const V1: f64 = 2.5;
/// v2, Table 1.
pub const V2: f64 = 0.5;
/// Diagonal of C1 = C2 = Kp = Kd, Table 1 ("5·I2").
pub const GAIN_DIAG: [f64; 2] = [5.0, 5.0];

/// How the switching term distributes `η` over the joints (interpretation doc item 9).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Switching {
    /// `τ2 = −sign(s)·η` elementwise, eq. (28). This project's choice.
    #[default]
    Elementwise,
    /// `τ2 = −s/‖s‖·η` (0 when `s = 0`).
    UnitVector,
}

/// Design constants of Sections 3.1–3.3 (Table 1).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct NfsmDesign {
    /// Lower bound m1 of ‖M⁻¹(q)‖. 0 < m1 < m2. Default 0.09.
    pub m1: f64,
    /// Upper bound m2 of ‖M⁻¹(q)‖. Default 0.20.
    pub m2: f64,
    /// ε0 of eq. (30). > 0. Default 0.001.
    pub epsilon0: f64,
    /// δ of eq. (17). In (0, e⁻¹). Default 0.3.
    pub delta: f64,
    /// β of eq. (22). > 1. Default 1.9.
    pub beta: f64,
    /// v1 of eq. (27). > 1. Default 2.5.
    pub v1: f64,
    /// v2 of eq. (27). In (0, 1). Default 0.5.
    pub v2: f64,
    /// Diagonal of C1 (eq. 22). > 0. Default (5, 5).
    pub c1: [f64; 2],
    /// Diagonal of C2 (eq. 22). > 0. Default (5, 5).
    pub c2: [f64; 2],
    /// Diagonal of Kp (eq. 27). > 0. Default (5, 5).
    pub kp: [f64; 2],
    /// Diagonal of Kd (eq. 27). > 0. Default (5, 5).
    pub kd: [f64; 2],
    /// Keep `β` in `d/dt Sig^β` (item 8). Default: included.
    pub beta_factor: BetaFactor,
    /// Elementwise `sign(s)` or `s/‖s‖` (item 9). Default: elementwise.
    pub switching: Switching,
    /// Matrix norm for ‖M0⁻¹‖ (item 2). Default: spectral.
    pub matrix_norm: MatrixNorm,
}

impl Default for NfsmDesign {
    fn default() -> Self {
        Self {
            m1: M1,
            m2: M2,
            epsilon0: EPSILON0,
            delta: DELTA,
            beta: BETA,
            v1: V1,
            v2: V2,
            c1: GAIN_DIAG,
            c2: GAIN_DIAG,
            kp: GAIN_DIAG,
            kd: GAIN_DIAG,
            beta_factor: BetaFactor::Included,
            switching: Switching::Elementwise,
            matrix_norm: MatrixNorm::Spectral,
        }
    }
}

/// The rules on `m1`, `m2` shared with SFSMC: `0 < m1 < m2`.
pub(crate) fn validate_inverse_inertia_bounds(
    c: &Check<'_>,
    m1: f64,
    m2: f64,
) -> Result<(), ParamError> {
    c.positive("m1", m1, "a lower bound of ‖M⁻¹(q)‖")?;
    c.positive("m2", m2, "an upper bound of ‖M⁻¹(q)‖")?;
    if m1 >= m2 {
        return Err(c.fail("m1", m1, &format!("must be < m2 = {m2}: m1 ≤ ‖M⁻¹(q)‖ ≤ m2 (eq. 31)")));
    }
    Ok(())
}

/// The rules on `δ`, `β`, `v1`, `v2` shared with SFSMC.
pub(crate) fn validate_surface_powers(
    c: &Check<'_>,
    delta: f64,
    beta: f64,
    v1: f64,
    v2: f64,
) -> Result<(), ParamError> {
    c.open_interval("delta", delta, 0.0, exp(-1.0), "δ ∈ (0, e⁻¹), eq. 17")?;
    c.greater("beta", beta, 1.0, "β > 1, eq. 22")?;
    c.greater("v1", v1, 1.0, "v1 > 1, eq. 27")?;
    c.open_interval("v2", v2, 0.0, 1.0, "0 < v2 < 1, eq. 27")
}

impl NfsmDesign {
    /// Checks every rule; `prefix` is the TOML path of this table.
    pub fn validate(&self, prefix: &str) -> Result<(), ParamError> {
        let c = Check::new(prefix);
        validate_inverse_inertia_bounds(&c, self.m1, self.m2)?;
        c.positive("epsilon0", self.epsilon0, "ε0 > 0, eq. 30")?;
        validate_surface_powers(&c, self.delta, self.beta, self.v1, self.v2)?;
        c.positive_diag("c1", &self.c1, "eq. 22")?;
        c.positive_diag("c2", &self.c2, "eq. 22")?;
        c.positive_diag("kp", &self.kp, "eq. 27")?;
        c.positive_diag("kd", &self.kd, "eq. 27")
    }

    /// `σ = (m2 − m1)/(m1 + m2)`, eq. (31).
    pub fn sigma(&self) -> f64 {
        (self.m2 - self.m1) / (self.m1 + self.m2)
    }

    /// The scalar `m0` of `M0 = m0·I = 2/(m1 + m2)·I`, eq. (47).
    pub fn m0(&self) -> f64 {
        2.0 / (self.m1 + self.m2)
    }
}

/// The design of Sections 3.1–3.3 with every derived constant precomputed.
#[derive(Clone, Debug)]
pub(crate) struct Nfsm {
    pub(crate) surface: SlidingSurface,
    reaching: ReachingLaw,
    /// `m0` of eq. (47).
    pub(crate) m0: f64,
    /// `σ` of eq. (31).
    sigma: f64,
    /// `exp(‖M0⁻¹‖^ε − 1)/(1 − σ)`: constant because `M0` is.
    eta_gain: f64,
    switching: Switching,
    pub(crate) nominal: ArmParams,
}

/// The terms of eqs. (22), (26), (27) at one sample.
#[derive(Clone, Copy, Debug)]
pub(crate) struct NfsmTerms {
    pub(crate) sv: SurfaceValue,
    /// `τ0` of eq. (26).
    pub(crate) tau0: Vec2,
    /// `τ1` of eq. (27).
    pub(crate) tau1: Vec2,
}

impl Nfsm {
    pub(crate) fn new(d: &NfsmDesign, nominal: ArmParams) -> Self {
        let m0 = d.m0();
        let m0_inv_norm = d.matrix_norm.of(&(Mat2::identity() / m0));
        // ε = ε0·sign(‖M0⁻¹‖ − 1), eq. (30).
        let eps = d.epsilon0 * crate::shaping::sign(m0_inv_norm - 1.0);
        let sigma = d.sigma();
        Self {
            surface: SlidingSurface::new(d.delta, d.beta, d.c1, d.c2, d.beta_factor),
            reaching: ReachingLaw::new(d.kp, d.kd, d.v1, d.v2),
            m0,
            sigma,
            eta_gain: exp(powf(m0_inv_norm, eps) - 1.0) / (1.0 - sigma),
            switching: d.switching,
            nominal,
        }
    }

    /// `s`, `τ0`, `τ1` of eqs. (22), (26), (27).
    #[inline]
    pub(crate) fn terms(&self, x: &JointState, r: &ReferenceSample) -> NfsmTerms {
        let sv = self.surface.evaluate(x, r);
        let tau0 = equivalent_torque(self.m0, &self.nominal, x, r, &sv);
        let tau1 = self.reaching.torque(&sv.s);
        NfsmTerms { sv, tau0, tau1 }
    }

    /// The switching gain of eq. (29) (known `b`) or eq. (60) (estimates `b̂`):
    ///
    /// ```text
    /// η = 1/(1 − σ) · exp(‖M0⁻¹‖^ε − 1) · (b0 + b1‖q‖ + b2‖q̇‖² + σ‖τ1 − τ0‖)
    /// ```
    #[inline]
    pub(crate) fn eta(&self, b: &[f64; 3], x: &JointState, t: &NfsmTerms) -> f64 {
        let bound = b[0] + b[1] * x.q.norm() + b[2] * x.qdot.norm_squared();
        self.eta_gain * (bound + self.sigma * (t.tau1 - t.tau0).norm())
    }

    /// `τ2 = −sign(s)·η` (eq. 28) or `−s/‖s‖·η`.
    #[inline]
    pub(crate) fn switching_torque(&self, s: &Vec2, eta: f64) -> Vec2 {
        match self.switching {
            Switching::Elementwise => -sign_vec(s) * eta,
            Switching::UnitVector => {
                let n = s.norm();
                if n > 0.0 { -s * (eta / n) } else { Vec2::zeros() }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn derived_constants_of_table_1() {
        let d = NfsmDesign::default();
        assert!((d.sigma() - 0.379_310_344_827_586_2).abs() < 1e-12, "σ = {}", d.sigma());
        assert!((d.m0() - 6.896_551_724_137_931).abs() < 1e-12);
        let n = Nfsm::new(&d, ArmParams::PAPER_NOMINAL);
        // ‖M0⁻¹‖ = 0.145 < 1 → ε = −0.001; gain = exp(0.145^−0.001 − 1)/(1 − σ).
        let expected = exp(powf(0.145, -0.001) - 1.0) / (1.0 - d.sigma());
        assert!((n.eta_gain - expected).abs() < 1e-12);
    }
}
