//! The nonsingular fixed-time sliding surface of eq. (22) and the two torque terms built on it
//! that NFSMC, ANFSMC, ANFSMC-AS (eqs. 26–27) and SFSMC (eq. 86) share.
//!
//! | symbol | meaning |
//! |---|---|
//! | `e`, `ė` | position and velocity errors, eq. (16) |
//! | `F(e)`, `Ḟ(e)` | eqs. (20)–(21), built from [`NonsingularF`] |
//! | `C1`, `C2` | positive-definite diagonal surface gains |
//! | `β > 1` | power of the second surface term |
//! | `M0 = m0·I` | constant nominal inertia of eq. (47) |

use serde::{Deserialize, Serialize};
use slidewire_plant::integrator::JointState;
use slidewire_plant::{ArmParams, Vec2};

use crate::reference::ReferenceSample;
use crate::shaping::{NonsingularF, Power};

/// Whether `d/dt Sig^β(e)` keeps its factor `β` (interpretation doc item 8).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum BetaFactor {
    /// `d/dt Sig^β(e) = β D^{β−1}(e) ė`: the exact derivative, so eq. (37) cancels exactly.
    /// This project's choice.
    #[default]
    Included,
    /// Eqs. (23), (26) and (86) as printed: `D^{β−1}(e) ė`, without `β`.
    Literal,
}

/// The surface `s = ė + C1 F(e) + C2 Sig^β(e)` of eq. (22) with its constants.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SlidingSurface {
    /// `f` of eq. (17) for the design's `δ`.
    pub f: NonsingularF,
    /// `β`.
    pub beta: f64,
    /// Diagonal of `C1`.
    pub c1: Vec2,
    /// Diagonal of `C2`.
    pub c2: Vec2,
    /// The factor in front of `C2 D^{β−1}(e) ė`: `β` or `1` (see [`BetaFactor`]).
    pub beta_coef: f64,
    beta_minus_one: Power,
}

/// The surface evaluated at one sample.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct SurfaceValue {
    /// `e = q − q_d`.
    pub e: Vec2,
    /// `ė = q̇ − q̇_d`.
    pub edot: Vec2,
    /// `s` of eq. (22).
    pub s: Vec2,
    /// `C1 Ḟ(e) ė + β C2 D^{β−1}(e) ė`: the part of `ṡ` (eq. 23) other than `ë`.
    pub sdot_shape: Vec2,
}

impl SlidingSurface {
    /// The surface for `δ`, `β`, `C1`, `C2`.
    pub fn new(delta: f64, beta: f64, c1: [f64; 2], c2: [f64; 2], beta_factor: BetaFactor) -> Self {
        let beta_coef = match beta_factor {
            BetaFactor::Included => beta,
            BetaFactor::Literal => 1.0,
        };
        Self {
            f: NonsingularF::new(delta),
            beta,
            c1: c1.into(),
            c2: c2.into(),
            beta_coef,
            beta_minus_one: Power::new(beta - 1.0),
        }
    }

    /// Eqs. (16), (22), (23).
    ///
    /// ```text
    /// s = ė + C1 F(e) + C2 Sig^β(e)                                   (22)
    /// ṡ = ë + C1 Ḟ(e) ė + β C2 D^{β−1}(e) ė                           (23)
    /// ```
    #[inline]
    pub fn evaluate(&self, x: &JointState, r: &ReferenceSample) -> SurfaceValue {
        let e = x.q - r.q;
        let edot = x.qdot - r.qdot;
        let mut s = Vec2::zeros();
        let mut sdot_shape = Vec2::zeros();
        for i in 0..2 {
            // One ln |e_i| serves f, ḟ and |e_i|^{β−1}.
            let ae = e[i].abs();
            let ln_ae = crate::math::ln(ae);
            let (f, fdot) = self.f.value_and_derivative_ln(e[i], ln_ae);
            let d = self.beta_minus_one.abs_pow_ln(ae, ln_ae); // |e_i|^{β−1}
            let sig_beta = d * e[i]; // sig^β(e_i)
            s[i] = edot[i] + self.c1[i] * f + self.c2[i] * sig_beta;
            sdot_shape[i] = (self.c1[i] * fdot + self.beta_coef * self.c2[i] * d) * edot[i];
        }
        SurfaceValue { e, edot, s, sdot_shape }
    }
}

/// `τ0` of eq. (26) with `M0 = m0·I` (eq. 47), and `C0`, `G0` of the nominal model:
///
/// ```text
/// τ0 = C1 M0 Ḟ(e) ė + β C2 M0 D^{β−1}(e) ė − C0(q, q̇) q̇ − G0(q) − M0 q̈_d      (26)
/// ```
///
/// SFSMC's `η` of eq. (86) is the same expression (with `B(e) = Ḟ(e)`).
#[inline]
pub fn equivalent_torque(
    m0: f64,
    nominal: &ArmParams,
    x: &JointState,
    r: &ReferenceSample,
    sv: &SurfaceValue,
) -> Vec2 {
    let c0_qdot = nominal.coriolis(&x.q, &x.qdot) * x.qdot;
    (sv.sdot_shape - r.qddot) * m0 - c0_qdot - nominal.gravity(&x.q)
}

/// The fixed-time reaching law of eq. (27): `τ1 = −Kp Sig^{v1}(s) − Kd Sig^{v2}(s)`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReachingLaw {
    /// Diagonal of `Kp`.
    pub kp: Vec2,
    /// Diagonal of `Kd`.
    pub kd: Vec2,
    /// `|·|^{v1}`, `v1 > 1`.
    pub v1: Power,
    /// `|·|^{v2}`, `0 < v2 < 1`.
    pub v2: Power,
}

impl ReachingLaw {
    /// The law with gains `Kp`, `Kd` and powers `v1`, `v2`.
    pub fn new(kp: [f64; 2], kd: [f64; 2], v1: f64, v2: f64) -> Self {
        Self { kp: kp.into(), kd: kd.into(), v1: Power::new(v1), v2: Power::new(v2) }
    }

    /// `τ1` of eq. (27).
    #[inline]
    pub fn torque(&self, s: &Vec2) -> Vec2 {
        -self.kp.component_mul(&self.v1.sig_vec(s)) - self.kd.component_mul(&self.v2.sig_vec(s))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::math::exp;
    use crate::reference::Reference;

    #[test]
    fn sdot_shape_is_the_time_derivative_of_the_non_ė_terms() {
        // Along q(t) = q_d(t) + e(t) with a smooth e(t), d/dt (C1 F(e) + C2 Sig^β(e)) must equal
        // sdot_shape when β is included.
        let surf = SlidingSurface::new(0.3, 1.9, [5.0, 4.0], [5.0, 3.0], BetaFactor::Included);
        let traj = |t: f64| Vec2::new(0.8 * exp(-2.0 * t) - 0.1, -0.5 * libm::cos(1.3 * t) + 0.2);
        let dtraj = |t: f64| Vec2::new(-1.6 * exp(-2.0 * t), 0.65 * libm::sin(1.3 * t));
        let shape = |e: Vec2| {
            Vec2::new(
                surf.c1[0] * surf.f.value(e[0]) + surf.c2[0] * crate::shaping::sig(e[0], 1.9),
                surf.c1[1] * surf.f.value(e[1]) + surf.c2[1] * crate::shaping::sig(e[1], 1.9),
            )
        };
        let r = Reference::PAPER.sample(0.0);
        let h = 1e-6;
        for i in 1..200 {
            let t = i as f64 * 0.01;
            let x = JointState { q: r.q + traj(t), qdot: r.qdot + dtraj(t) };
            let sv = surf.evaluate(&x, &r);
            let numeric = (shape(traj(t + h)) - shape(traj(t - h))) / (2.0 * h);
            assert!((numeric - sv.sdot_shape).norm() < 1e-5 * (1.0 + numeric.norm()), "t = {t}");
        }
    }

    #[test]
    fn surface_vanishes_on_the_reference() {
        let surf = SlidingSurface::new(0.3, 1.9, [5.0, 5.0], [5.0, 5.0], BetaFactor::Included);
        let r = Reference::PAPER.sample(0.7);
        let sv = surf.evaluate(&JointState { q: r.q, qdot: r.qdot }, &r);
        assert_eq!(sv.s, Vec2::zeros());
        assert_eq!(sv.sdot_shape, Vec2::zeros());
    }
}
