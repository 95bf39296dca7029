//! Rigid-body model of the 2-link arm, eq. (83) of Sai et al.
//!
//! | symbol | field | unit |
//! |---|---|---|
//! | l1, l2 | [`ArmParams::l1_m`], [`ArmParams::l2_m`] | m |
//! | m1, m2 | [`ArmParams::m1_kg`], [`ArmParams::m2_kg`] | kg |
//! | I1, I2 | [`ArmParams::i1_kg_m2`], [`ArmParams::i2_kg_m2`] | kg·m² |
//! | g | [`ArmParams::g_m_s2`] | m/s² |
//!
//! Reading of eq. (83) (interpretation doc, "dynamics"): the first "C21" is C12, the "l1"/"l2"
//! added to M11/M22 are the link inertias I1/I2, the equation is in joint space and G is the
//! gravity torque. This `C` gives the correct vector `C q̇` (the Christoffel vector, so energy is
//! conserved), but it is not the Christoffel factorization: `q̇ᵀ(Ṁ − 2C)q̇ = 0` holds while the
//! whole matrix `Ṁ − 2C` is not skew-symmetric.

use serde::{Deserialize, Serialize};

use crate::math::{cos, sin, sin_cos};
use crate::{Mat2, Vec2};

/// Physical parameters of the 2-link arm (eq. 83).
///
/// The true plant and the nominal model (what controllers know) of Section 4 are
/// [`ArmParams::PAPER_TRUE`] and [`ArmParams::PAPER_NOMINAL`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmParams {
    /// Length of link 1, m. Must be > 0. Paper: 1.
    pub l1_m: f64,
    /// Length of link 2, m. Must be > 0. Paper: 0.8.
    pub l2_m: f64,
    /// Mass of link 1, kg. Must be > 0. Paper: 0.5 (true), 0.6 (nominal).
    pub m1_kg: f64,
    /// Mass of link 2, kg. Must be > 0. Paper: 1.5 (true), 1.8 (nominal).
    pub m2_kg: f64,
    /// Inertia of link 1, kg·m². Must be > 0. Paper: 5 (true), 6 (nominal).
    pub i1_kg_m2: f64,
    /// Inertia of link 2, kg·m². Must be > 0. Paper: 5 (true), 6 (nominal).
    pub i2_kg_m2: f64,
    /// Gravitational acceleration, m/s². Must be ≥ 0. Paper: 9.81.
    pub g_m_s2: f64,
}

/// Gravitational acceleration of Section 4, m/s².
pub const GRAVITY_M_S2: f64 = 9.81;

impl ArmParams {
    /// The simulated ("true") arm of Section 4.
    pub const PAPER_TRUE: Self = Self {
        l1_m: 1.0,
        l2_m: 0.8,
        m1_kg: 0.5,
        m2_kg: 1.5,
        i1_kg_m2: 5.0,
        i2_kg_m2: 5.0,
        g_m_s2: GRAVITY_M_S2,
    };

    /// The nominal model of Section 4 (m1⁰ = 0.6, m2⁰ = 1.8, I1⁰ = I2⁰ = 6, same lengths).
    pub const PAPER_NOMINAL: Self = Self {
        l1_m: 1.0,
        l2_m: 0.8,
        m1_kg: 0.6,
        m2_kg: 1.8,
        i1_kg_m2: 6.0,
        i2_kg_m2: 6.0,
        g_m_s2: GRAVITY_M_S2,
    };

    /// Checks that every parameter is finite and in range; names the first that is not.
    pub fn validate(&self) -> Result<(), ArmParamError> {
        let positive = [
            ("l1_m", self.l1_m),
            ("l2_m", self.l2_m),
            ("m1_kg", self.m1_kg),
            ("m2_kg", self.m2_kg),
            ("i1_kg_m2", self.i1_kg_m2),
            ("i2_kg_m2", self.i2_kg_m2),
        ];
        for (name, value) in positive {
            if !(value.is_finite() && value > 0.0) {
                return Err(ArmParamError { name, value, rule: "must be finite and > 0" });
            }
        }
        if !(self.g_m_s2.is_finite() && self.g_m_s2 >= 0.0) {
            return Err(ArmParamError {
                name: "g_m_s2",
                value: self.g_m_s2,
                rule: "must be finite and ≥ 0",
            });
        }
        Ok(())
    }

    /// Inertia matrix `M(q)` of eq. (83):
    ///
    /// ```text
    /// M11 = (m1 + m2) l1² + m2 l2² + 2 m2 l1 l2 cos q2 + I1
    /// M12 = M21 = m2 l2² + m2 l1 l2 cos q2
    /// M22 = m2 l2² + I2
    /// ```
    pub fn inertia(&self, q: &Vec2) -> Mat2 {
        let Self { l1_m: l1, l2_m: l2, m1_kg: m1, m2_kg: m2, i1_kg_m2: i1, i2_kg_m2: i2, .. } =
            *self;
        let c2 = cos(q[1]);
        let m11 = (m1 + m2) * l1 * l1 + m2 * l2 * l2 + 2.0 * m2 * l1 * l2 * c2 + i1;
        let m12 = m2 * l2 * l2 + m2 * l1 * l2 * c2;
        let m22 = m2 * l2 * l2 + i2;
        Mat2::new(m11, m12, m12, m22)
    }

    /// Centrifugal–Coriolis matrix `C(q, q̇)` as printed in eq. (83) (first "C21" read as C12):
    ///
    /// ```text
    /// C11 = −2 m2 l1 l2 sin q2 q̇2     C12 = −m2 l1 l2 sin q2 q̇2
    /// C21 =    m2 l1 l2 sin q2 q̇1     C22 = 0
    /// ```
    pub fn coriolis(&self, q: &Vec2, qdot: &Vec2) -> Mat2 {
        let h = self.m2_kg * self.l1_m * self.l2_m * sin(q[1]);
        Mat2::new(-2.0 * h * qdot[1], -h * qdot[1], h * qdot[0], 0.0)
    }

    /// The Christoffel-symbol factorization of the same Coriolis vector, for checks:
    /// `C = [[−h q̇2, −h (q̇1 + q̇2)], [h q̇1, 0]]`, `h = m2 l1 l2 sin q2`. With this `C`,
    /// `Ṁ − 2C` is skew-symmetric.
    pub fn coriolis_christoffel(&self, q: &Vec2, qdot: &Vec2) -> Mat2 {
        let h = self.m2_kg * self.l1_m * self.l2_m * sin(q[1]);
        Mat2::new(-h * qdot[1], -h * (qdot[0] + qdot[1]), h * qdot[0], 0.0)
    }

    /// Gravity torque `G(q)` of eq. (83):
    ///
    /// ```text
    /// G1 = (m1 + m2) g l1 cos q1 + m2 g l2 cos(q1 + q2)
    /// G2 = m2 g l2 cos(q1 + q2)
    /// ```
    pub fn gravity(&self, q: &Vec2) -> Vec2 {
        let Self { l1_m: l1, l2_m: l2, m1_kg: m1, m2_kg: m2, g_m_s2: g, .. } = *self;
        let c12 = cos(q[0] + q[1]);
        Vec2::new((m1 + m2) * g * l1 * cos(q[0]) + m2 * g * l2 * c12, m2 * g * l2 * c12)
    }

    /// Potential energy `P(q)` whose gradient is `G(q)`, J:
    /// `P = (m1 + m2) g l1 sin q1 + m2 g l2 sin(q1 + q2)`.
    pub fn potential_energy(&self, q: &Vec2) -> f64 {
        let Self { l1_m: l1, l2_m: l2, m1_kg: m1, m2_kg: m2, g_m_s2: g, .. } = *self;
        (m1 + m2) * g * l1 * sin(q[0]) + m2 * g * l2 * sin(q[0] + q[1])
    }

    /// Total mechanical energy `½ q̇ᵀ M(q) q̇ + P(q)`, J.
    pub fn energy(&self, q: &Vec2, qdot: &Vec2) -> f64 {
        0.5 * qdot.dot(&(self.inertia(q) * qdot)) + self.potential_energy(q)
    }

    /// Forward dynamics `q̈ = M⁻¹(q) (τ_total − C(q, q̇) q̇ − G(q))` with `τ_total = τ + τ_d`.
    ///
    /// Written out for the 2×2 case (one `sin`/`cos` per angle, closed-form inverse): this is
    /// the inner loop of every simulation. `M(q)` is positive definite for any valid
    /// parameters, so the determinant never vanishes.
    #[inline]
    pub fn forward_dynamics(&self, q: &Vec2, qdot: &Vec2, tau_total: &Vec2) -> Vec2 {
        let Self {
            l1_m: l1,
            l2_m: l2,
            m1_kg: m1,
            m2_kg: m2,
            i1_kg_m2: i1,
            i2_kg_m2: i2,
            g_m_s2: g,
        } = *self;
        let (s2, c2) = sin_cos(q[1]);
        let c1 = cos(q[0]);
        let c12 = cos(q[0] + q[1]);
        let m2l1l2 = m2 * l1 * l2;
        let m2l2l2 = m2 * l2 * l2;
        // M(q), eq. (83).
        let m11 = (m1 + m2) * l1 * l1 + m2l2l2 + 2.0 * m2l1l2 * c2 + i1;
        let m12 = m2l2l2 + m2l1l2 * c2;
        let m22 = m2l2l2 + i2;
        // C(q, q̇) q̇ and G(q), eq. (83).
        let h = m2l1l2 * s2;
        let cqd1 = -2.0 * h * qdot[1] * qdot[0] - h * qdot[1] * qdot[1];
        let cqd2 = h * qdot[0] * qdot[0];
        let g2 = m2 * g * l2 * c12;
        let g1 = (m1 + m2) * g * l1 * c1 + g2;
        let r1 = tau_total[0] - cqd1 - g1;
        let r2 = tau_total[1] - cqd2 - g2;
        let det = m11 * m22 - m12 * m12;
        Vec2::new((m22 * r1 - m12 * r2) / det, (m11 * r2 - m12 * r1) / det)
    }
}

/// A physical parameter of the arm is out of range.
#[derive(Clone, Debug, PartialEq, thiserror::Error)]
#[error("invalid arm parameter `{name}` = {value}: {rule}")]
pub struct ArmParamError {
    /// Field name, e.g. `m1_kg`.
    pub name: &'static str,
    /// The rejected value.
    pub value: f64,
    /// The rule it breaks.
    pub rule: &'static str,
}

#[cfg(test)]
mod tests {
    use super::*;

    /// A deterministic grid over the configuration space, wider than one turn.
    fn q_grid() -> impl Iterator<Item = Vec2> {
        (-12..=12)
            .flat_map(|i| (-12..=12).map(move |j| Vec2::new(i as f64 * 0.55, j as f64 * 0.55)))
    }

    #[test]
    fn inertia_is_symmetric_positive_definite_over_a_grid() {
        for arm in [ArmParams::PAPER_TRUE, ArmParams::PAPER_NOMINAL] {
            for q in q_grid() {
                let m = arm.inertia(&q);
                assert_eq!(m[(0, 1)], m[(1, 0)], "M not symmetric at q = {q:?}");
                let eig = m.symmetric_eigenvalues();
                assert!(eig.min() > 1.0, "M not positive definite at q = {q:?}: {eig:?}");
            }
        }
    }

    #[test]
    fn inverse_inertia_bounds_of_the_true_arm_match_the_interpretation_doc() {
        // The doc: eigenvalues of M⁻¹ span about [0.089, 0.197], hence m1 = 0.09, m2 = 0.20.
        let arm = ArmParams::PAPER_TRUE;
        let (mut lo, mut hi) = (f64::INFINITY, 0.0_f64);
        for k in 0..=3600 {
            let q = Vec2::new(0.0, k as f64 * std::f64::consts::TAU / 3600.0);
            let minv = arm.inertia(&q).try_inverse().unwrap_or_else(Mat2::zeros);
            let eig = minv.symmetric_eigenvalues();
            lo = lo.min(eig.min());
            hi = hi.max(eig.max());
        }
        assert!((lo - 0.0885).abs() < 1e-3, "lowest eigenvalue of M⁻¹ {lo}");
        assert!((hi - 0.1967).abs() < 1e-3, "highest eigenvalue of M⁻¹ {hi}");
        assert!(0.09 <= hi && lo <= 0.09 + 1e-2 && hi <= 0.20);
    }

    #[test]
    fn passivity_quadratic_form_vanishes_but_matrix_is_not_skew() {
        let arm = ArmParams::PAPER_TRUE;
        let fd_step = 1e-6;
        let mut max_asym: f64 = 0.0;
        for (n, q) in q_grid().enumerate() {
            let qdot = Vec2::new(0.7 * ((n % 7) as f64 - 3.0), 0.4 * ((n % 5) as f64 - 2.0) + 0.1);
            // Ṁ by a central finite difference along q̇.
            let mdot = (arm.inertia(&(q + qdot * fd_step)) - arm.inertia(&(q - qdot * fd_step)))
                / (2.0 * fd_step);
            let n_mat = mdot - 2.0 * arm.coriolis(&q, &qdot);
            let quad = qdot.dot(&(n_mat * qdot));
            let scale = 1.0 + qdot.norm_squared() * mdot.norm();
            assert!(quad.abs() < 1e-6 * scale, "q̇ᵀ(Ṁ − 2C)q̇ = {quad} at q = {q:?}");
            let n_chr = mdot - 2.0 * arm.coriolis_christoffel(&q, &qdot);
            assert!((n_chr + n_chr.transpose()).norm() < 1e-6 * scale, "Christoffel form not skew");
            max_asym = max_asym.max((n_mat + n_mat.transpose()).norm());
        }
        // The paper's C is not the Christoffel factorization: Ṁ − 2C is not skew-symmetric.
        assert!(max_asym > 1.0, "expected the paper's Ṁ − 2C not to be skew, got {max_asym}");
    }

    #[test]
    fn coriolis_vector_equals_the_christoffel_vector() {
        let arm = ArmParams::PAPER_TRUE;
        for (n, q) in q_grid().enumerate() {
            let qdot = Vec2::new(1.3 - (n % 11) as f64 * 0.2, (n % 3) as f64 - 1.0);
            // Christoffel symbols c_ijk = ½ (∂M_ij/∂q_k + ∂M_ik/∂q_j − ∂M_jk/∂q_i), by FD.
            let h = 1e-6;
            let dm = |k: usize| {
                let mut e = Vec2::zeros();
                e[k] = h;
                (arm.inertia(&(q + e)) - arm.inertia(&(q - e))) / (2.0 * h)
            };
            let dmk = [dm(0), dm(1)];
            let mut expected = Vec2::zeros();
            for i in 0..2 {
                for j in 0..2 {
                    for k in 0..2 {
                        let c = 0.5 * (dmk[k][(i, j)] + dmk[j][(i, k)] - dmk[i][(j, k)]);
                        expected[i] += c * qdot[j] * qdot[k];
                    }
                }
            }
            let got = arm.coriolis(&q, &qdot) * qdot;
            assert!((got - expected).norm() < 1e-6, "C q̇ {got:?} vs Christoffel {expected:?}");
        }
    }

    #[test]
    fn gravity_is_the_gradient_of_the_potential() {
        let arm = ArmParams::PAPER_TRUE;
        let h = 1e-6;
        for q in q_grid() {
            let grad = Vec2::new(
                (arm.potential_energy(&(q + Vec2::x() * h))
                    - arm.potential_energy(&(q - Vec2::x() * h)))
                    / (2.0 * h),
                (arm.potential_energy(&(q + Vec2::y() * h))
                    - arm.potential_energy(&(q - Vec2::y() * h)))
                    / (2.0 * h),
            );
            assert!((grad - arm.gravity(&q)).norm() < 1e-6);
        }
    }

    #[test]
    fn forward_dynamics_matches_the_matrix_form() {
        let arm = ArmParams::PAPER_TRUE;
        for (n, q) in q_grid().enumerate() {
            let qdot = Vec2::new((n % 9) as f64 - 4.0, 0.3 * (n % 4) as f64);
            let tau = Vec2::new(10.0 - n as f64 * 0.03, 2.5);
            let m = arm.inertia(&q);
            let rhs = tau - arm.coriolis(&q, &qdot) * qdot - arm.gravity(&q);
            let expected = m.lu().solve(&rhs).unwrap_or_else(Vec2::zeros);
            let got = arm.forward_dynamics(&q, &qdot, &tau);
            assert!((got - expected).norm() < 1e-12 * (1.0 + expected.norm()));
        }
    }

    #[test]
    fn validation_names_the_bad_parameter() {
        let mut arm = ArmParams::PAPER_TRUE;
        arm.m2_kg = -1.0;
        let err = arm.validate().unwrap_err();
        assert_eq!(err.name, "m2_kg");
        arm = ArmParams::PAPER_TRUE;
        arm.l1_m = f64::NAN;
        assert_eq!(arm.validate().unwrap_err().name, "l1_m");
        assert!(ArmParams::PAPER_NOMINAL.validate().is_ok());
    }
}
