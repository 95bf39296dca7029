//! The actuator-saturation compensator of Section 3.3, eqs. (71)–(73).
//!
//! ```text
//! ζ̇ = 0                                                            if ‖ζ‖ < ζ0          (71)
//! ζ̇ = −ka Sig^β(ζ) − kb Sig^α(ζ)
//!      − (‖sᵀΩ⁻¹Γ‖ + ½(Δuᵀ Δu + ka ζᵀζ)) / ‖ζ‖² · ζ + kc Δu           otherwise
//! Γ  = diag{|ė_i|^{1−α} Δu_i}                                                            (72)
//! τ_sa = −Kd M0⁻¹ ζ                                                                      (73)
//! ```
//!
//! `Δu = u − sat(u)` is the saturation error of the command `u` (which includes `τ_sa`), formed
//! with the configured actuator limit; `α = 1 − δ` and `β` are the design's (eqs. 17, 22).
//!
//! | symbol | field | Table 1 / interpretation doc item 12 | rule |
//! |---|---|---|---|
//! | ka, kb, kc | `ka`, `kb`, `kc` | 0.5, 1, 0.2 | 0 < kc < ka < 1, kb > 0 |
//! | Ω | `omega` | 0.5·I | positive-definite diagonal |
//! | ζ0 | `zeta_threshold` | 0.006 (dead-zone threshold of eq. 71) | > 0 |
//! | ζ(0) | `zeta_init` | (0.006, 0.006) | finite |
//!
//! # Integration (item 12)
//!
//! The term `−a/‖ζ‖²·ζ`, `a = ‖sᵀΩ⁻¹Γ‖ + ½(ΔuᵀΔu + ka ζᵀζ)`, is stiff: with `Δu ≈ 1000 N·m`
//! and `‖ζ‖ ≈ 0.008`, `a/‖ζ‖² ≈ 10¹⁰ s⁻¹`, so explicit Euler at 1 ms multiplies `ζ` by about
//! `−10⁷` and blows up. The default [`ZetaIntegration::SemiImplicit`] treats that linear
//! damping term implicitly, with its coefficient frozen at `ζ(k)`, and the other terms
//! explicitly:
//!
//! ```text
//! ζ⁺ = (ζ(k) + T (−ka Sig^β(ζ) − kb Sig^α(ζ) + kc Δu)) / (1 + T a(k) / ‖ζ(k)‖²)
//! ```
//!
//! which is unconditionally stable for that term. The dead zone is then honoured as an event:
//! the continuous solution stops where it enters `‖ζ‖ < ζ0` (there `ζ̇ = 0`), so when a step
//! would end inside, `ζ(k+1)` is the point where the segment `ζ(k) → ζ⁺` crosses `‖ζ‖ = ζ0`.
//! Without this the stiff step would jump deep inside the dead zone (to ~10⁻⁸) and freeze
//! there, which the continuous system never does.
//!
//! Along any solution `d/dt ½‖ζ‖² < 0` (eqs. 75–79, as `kc² < ka`), so ‖ζ‖ never grows: from
//! `ζ(0) = (0.006, 0.006)` the compensator reaches the dead-zone boundary in the first sample
//! and stays there, and `τ_sa` stays at a few mN·m.

use serde::{Deserialize, Serialize};
use slidewire_plant::Vec2;

use crate::params::{Check, ParamError};
use crate::shaping::Power;

/// ka, Table 1.
pub const KA: f64 = 0.5;
/// kb, Table 1.
pub const KB: f64 = 1.0;
/// kc, Table 1.
pub const KC: f64 = 0.2;
/// Diagonal of Ω, Table 1 ("0.5·I2").
pub const OMEGA_DIAG: [f64; 2] = [0.5, 0.5];
/// ζ0, the dead-zone threshold of eq. (71) (Section 4.4's "initial auxiliary variable ζ0 =
/// 0.006", item 12).
pub const ZETA_THRESHOLD: f64 = 0.006;
/// ζ(0) (item 12).
pub const ZETA_INIT: [f64; 2] = [0.006, 0.006];

/// How `ζ` is advanced over one control period.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum ZetaIntegration {
    /// Linearly implicit in the stiff `−a/‖ζ‖²·ζ` term, with dead-zone event location. Default.
    #[default]
    SemiImplicit,
    /// Literal explicit Euler of eq. (71) (still with dead-zone event location). Unstable at
    /// the paper's scenario: it exists to show why the default is needed.
    ExplicitEuler,
}

/// Parameters of the compensator.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct CompensatorParams {
    /// ka. 0 < kc < ka < 1. Default 0.5.
    pub ka: f64,
    /// kb. > 0. Default 1.
    pub kb: f64,
    /// kc. 0 < kc < ka. Default 0.2.
    pub kc: f64,
    /// Diagonal of Ω (symmetric positive definite). Default (0.5, 0.5).
    pub omega: [f64; 2],
    /// ζ0, the dead-zone threshold of eq. (71). > 0. Default 0.006.
    pub zeta_threshold: f64,
    /// ζ(0). Default (0.006, 0.006).
    pub zeta_init: [f64; 2],
    /// Integration method. Default: semi-implicit.
    pub integration: ZetaIntegration,
}

impl Default for CompensatorParams {
    fn default() -> Self {
        Self {
            ka: KA,
            kb: KB,
            kc: KC,
            omega: OMEGA_DIAG,
            zeta_threshold: ZETA_THRESHOLD,
            zeta_init: ZETA_INIT,
            integration: ZetaIntegration::SemiImplicit,
        }
    }
}

impl CompensatorParams {
    /// Checks every rule; `prefix` is the TOML path of this table.
    pub fn validate(&self, prefix: &str) -> Result<(), ParamError> {
        let c = Check::new(prefix);
        c.open_interval("ka", self.ka, 0.0, 1.0, "0 < kc < ka < 1, eq. 71")?;
        c.positive("kc", self.kc, "0 < kc < ka < 1, eq. 71")?;
        if self.kc >= self.ka {
            return Err(c.fail(
                "kc",
                self.kc,
                &format!("must be < ka = {} (0 < kc < ka < 1, eq. 71)", self.ka),
            ));
        }
        c.positive("kb", self.kb, "eq. 71")?;
        c.positive_diag("omega", &self.omega, "Ω symmetric positive definite, eq. 71")?;
        c.positive("zeta_threshold", self.zeta_threshold, "dead-zone threshold of eq. 71")?;
        c.finite("zeta_init", &self.zeta_init)
    }
}

/// The compensator state `ζ` and its constants.
#[derive(Clone, Debug)]
pub struct Compensator {
    ka: f64,
    kb: f64,
    kc: f64,
    omega_inv: Vec2,
    zeta_threshold: f64,
    zeta_init: Vec2,
    integration: ZetaIntegration,
    /// `|·|^α`, `α = 1 − δ` of the design.
    alpha: Power,
    /// `|·|^β`, `β` of the design.
    beta: Power,
    /// `|·|^{1−α}` of eq. (72).
    one_minus_alpha: Power,
    /// Diagonal of `Kd M0⁻¹` (eq. 73), with `M0 = m0·I`.
    kd_m0_inv: Vec2,
    /// `ζ(k)`.
    zeta: Vec2,
}

impl Compensator {
    /// A compensator for a design with `α`, `β`, `Kd` and `M0 = m0·I`; `params` must be valid.
    pub(crate) fn new(
        params: &CompensatorParams,
        alpha: f64,
        beta: f64,
        kd: [f64; 2],
        m0: f64,
    ) -> Self {
        Self {
            ka: params.ka,
            kb: params.kb,
            kc: params.kc,
            omega_inv: Vec2::from(params.omega).map(|w| 1.0 / w),
            zeta_threshold: params.zeta_threshold,
            zeta_init: params.zeta_init.into(),
            integration: params.integration,
            alpha: Power::new(alpha),
            beta: Power::new(beta),
            one_minus_alpha: Power::new(1.0 - alpha),
            kd_m0_inv: Vec2::from(kd) / m0,
            zeta: params.zeta_init.into(),
        }
    }

    /// `ζ(k)`.
    pub fn zeta(&self) -> Vec2 {
        self.zeta
    }

    /// `τ_sa = −Kd M0⁻¹ ζ(k)`, eq. (73).
    #[inline]
    pub fn torque(&self) -> Vec2 {
        -self.kd_m0_inv.component_mul(&self.zeta)
    }

    /// Takes over `ζ(k)` another instance used.
    pub fn adopt(&mut self, zeta: Vec2) {
        self.zeta = zeta;
    }

    /// Back to `ζ(0)`.
    pub fn reset(&mut self) {
        self.zeta = self.zeta_init;
    }

    /// Advances `ζ(k) → ζ(k+1)` over `dt_s`, driven by `Δu(k)`, `s(k)`, `ė(k)` (eqs. 71–72).
    #[inline]
    pub fn advance(&mut self, s: &Vec2, edot: &Vec2, delta_u: &Vec2, dt_s: f64) {
        let z = self.zeta;
        let nz2 = z.norm_squared();
        if nz2.sqrt() < self.zeta_threshold {
            return; // dead zone of eq. (71): ζ̇ = 0
        }
        // Γ = diag{|ė_i|^{1−α} Δu_i} (72); sᵀΩ⁻¹Γ is the row (s_i/Ω_i)·Γ_ii.
        let mut s_omega_gamma = Vec2::zeros();
        for i in 0..2 {
            if delta_u[i] != 0.0 {
                let a = edot[i].abs();
                s_omega_gamma[i] = s[i]
                    * self.omega_inv[i]
                    * self.one_minus_alpha.abs_pow_ln(a, crate::math::ln(a))
                    * delta_u[i];
            }
        }
        let a = s_omega_gamma.norm() + 0.5 * (delta_u.norm_squared() + self.ka * nz2);
        let explicit =
            -self.beta.sig_vec(&z) * self.ka - self.alpha.sig_vec(&z) * self.kb + delta_u * self.kc;
        let next = match self.integration {
            ZetaIntegration::SemiImplicit => (z + explicit * dt_s) / (1.0 + dt_s * a / nz2),
            ZetaIntegration::ExplicitEuler => z + (explicit - z * (a / nz2)) * dt_s,
        };
        self.zeta = self.stop_at_dead_zone(&z, &next);
    }

    /// If `next` lies inside the dead zone, the point where the segment `from → next` first
    /// crosses `‖ζ‖ = ζ0`; otherwise `next`.
    fn stop_at_dead_zone(&self, from: &Vec2, next: &Vec2) -> Vec2 {
        let r2 = self.zeta_threshold * self.zeta_threshold;
        if next.norm_squared() >= r2 {
            return *next;
        }
        // ‖from + λ d‖² = ζ0², smallest root λ ∈ [0, 1]; ‖from‖ ≥ ζ0 > ‖next‖ ensures one.
        let d = next - from;
        let (a, b, c) = (d.norm_squared(), from.dot(&d), from.norm_squared() - r2);
        if a == 0.0 {
            return *next;
        }
        let disc = (b * b - a * c).max(0.0);
        let lambda = ((-b - disc.sqrt()) / a).clamp(0.0, 1.0);
        from + d * lambda
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn paper() -> Compensator {
        // α = 1 − δ = 0.7, β = 1.9, Kd = 5·I, m0 = 2/(0.09 + 0.20).
        Compensator::new(&CompensatorParams::default(), 0.7, 1.9, [5.0, 5.0], 2.0 / 0.29)
    }

    #[test]
    fn stays_finite_and_stops_on_the_dead_zone_boundary_under_a_huge_saturation_error() {
        let mut c = paper();
        let z0 = c.zeta();
        c.advance(&Vec2::new(1.4, -0.8), &Vec2::new(0.0, 0.0), &Vec2::new(950.0, -1200.0), 1e-3);
        let z1 = c.zeta();
        assert!(z1.iter().all(|x| x.is_finite()));
        assert!((z1.norm() - ZETA_THRESHOLD).abs() < 1e-12, "‖ζ(1)‖ = {}", z1.norm());
        // The stiff collapse is radial: ζ keeps (almost exactly) its direction.
        assert!((z1.normalize() - z0.normalize()).norm() < 1e-6);
        // Inside/at the dead zone it no longer moves.
        for _ in 0..1000 {
            c.advance(&Vec2::new(0.3, 0.1), &Vec2::new(2.0, -1.0), &Vec2::new(500.0, 20.0), 1e-3);
        }
        assert!((c.zeta() - z1).norm() < 1e-12);
    }

    #[test]
    fn norm_never_grows_without_saturation_either() {
        let params = CompensatorParams { zeta_init: [0.5, -0.3], ..CompensatorParams::default() };
        let mut c = Compensator::new(&params, 0.7, 1.9, [5.0, 5.0], 2.0 / 0.29);
        let mut last = c.zeta().norm();
        for _ in 0..5000 {
            c.advance(&Vec2::new(0.1, 0.1), &Vec2::new(0.1, 0.1), &Vec2::zeros(), 1e-3);
            let n = c.zeta().norm();
            assert!(n <= last + 1e-15);
            last = n;
        }
        assert!(
            (last - ZETA_THRESHOLD).abs() < 1e-9,
            "ends on the dead-zone boundary, ‖ζ‖ = {last}"
        );
    }

    #[test]
    fn explicit_euler_blows_up_as_the_interpretation_doc_warns() {
        let params = CompensatorParams {
            integration: ZetaIntegration::ExplicitEuler,
            ..CompensatorParams::default()
        };
        let mut c = Compensator::new(&params, 0.7, 1.9, [5.0, 5.0], 2.0 / 0.29);
        c.advance(&Vec2::new(1.4, -0.8), &Vec2::zeros(), &Vec2::new(950.0, -1200.0), 1e-3);
        assert!(c.zeta().norm() > 1e3, "explicit Euler gave ‖ζ‖ = {}", c.zeta().norm());
    }

    #[test]
    fn compensation_torque_is_minus_kd_m0_inverse_zeta() {
        let c = paper();
        let expected = -Vec2::from(ZETA_INIT) * (5.0 * 0.29 / 2.0);
        assert!((c.torque() - expected).norm() < 1e-15);
    }
}
