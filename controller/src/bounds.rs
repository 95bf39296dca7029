//! The fixed-time bounds of Theorems 1–3: reaching time `T_r` (eq. 34), sliding time `T_s`
//! (eq. 35) and the compensator's convergence time `T_as` (eq. 82), as printed, with `n = 2`.
//!
//! ```text
//! T_r ≤ 2 (m1+m2)^{−(1+v1)/2} / (λmin{Kp} n^{(1−v1)/2} (v1 − 1))
//!     + 2 (m1+m2)^{−(1+v2)/2} / (λmin{Kd} (1 − v2))                         (34)
//! T_s ≤ 2^{(1−α)/2} / ((1 − α) λmin(C1)) + (2/n)^{(1−β)/2} / ((β − 1) λmin(C2))   (35)
//! T_as ≤ n^{(β−1)/2} 2^{(1−β)/2} / (ka (β − 1)) + 2^{(1−α)/2} / (kb (1 − α))      (82)
//! ```
//!
//! `T_s` bounds the time to reach the domain `‖e‖ ≤ δ`, after which the error decays
//! exponentially (Remark 1): a settling time to a tolerance much smaller than `δ` may exceed
//! `T_r + T_s` without contradicting the theorem.

use serde::Serialize;

use crate::laws::{CompensatorParams, NfsmDesign};
use crate::math::powf;

/// Number of joints.
pub const N_JOINTS: f64 = 2.0;

/// The bounds of one design, s.
#[derive(Clone, Copy, Debug, PartialEq, Serialize)]
pub struct FixedTimeBounds {
    /// Reaching time bound `T_r`, eq. (34), s.
    pub t_r_s: f64,
    /// Sliding time bound `T_s`, eq. (35), s.
    pub t_s_s: f64,
    /// `T_r + T_s`, eq. (33), s.
    pub t_max_s: f64,
    /// Compensator bound `T_as`, eq. (82), s (ANFSMC-AS only).
    pub t_as_s: Option<f64>,
}

fn min2(v: &[f64; 2]) -> f64 {
    v[0].min(v[1])
}

/// `T_r` of eq. (34).
pub fn reaching_time_s(d: &NfsmDesign) -> f64 {
    let (n, m) = (N_JOINTS, d.m1 + d.m2);
    2.0 * powf(m, -(1.0 + d.v1) / 2.0) / (min2(&d.kp) * powf(n, (1.0 - d.v1) / 2.0) * (d.v1 - 1.0))
        + 2.0 * powf(m, -(1.0 + d.v2) / 2.0) / (min2(&d.kd) * (1.0 - d.v2))
}

/// `T_s` of eq. (35), with `α = 1 − δ`.
pub fn sliding_time_s(d: &NfsmDesign) -> f64 {
    let alpha = 1.0 - d.delta;
    powf(2.0, (1.0 - alpha) / 2.0) / ((1.0 - alpha) * min2(&d.c1))
        + powf(2.0 / N_JOINTS, (1.0 - d.beta) / 2.0) / ((d.beta - 1.0) * min2(&d.c2))
}

/// `T_as` of eq. (82), with the design's `α = 1 − δ` and `β`.
pub fn compensator_time_s(d: &NfsmDesign, c: &CompensatorParams) -> f64 {
    let (alpha, beta, n) = (1.0 - d.delta, d.beta, N_JOINTS);
    powf(n, (beta - 1.0) / 2.0) * powf(2.0, (1.0 - beta) / 2.0) / (c.ka * (beta - 1.0))
        + powf(2.0, (1.0 - alpha) / 2.0) / (c.kb * (1.0 - alpha))
}

/// `T_r`, `T_s`, `T_r + T_s` and optionally `T_as` for one design.
pub fn fixed_time_bounds(
    d: &NfsmDesign,
    compensator: Option<&CompensatorParams>,
) -> FixedTimeBounds {
    let (t_r_s, t_s_s) = (reaching_time_s(d), sliding_time_s(d));
    FixedTimeBounds {
        t_r_s,
        t_s_s,
        t_max_s: t_r_s + t_s_s,
        t_as_s: compensator.map(|c| compensator_time_s(d, c)),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn bounds_for_table_1() {
        let d = NfsmDesign::default();
        let b = fixed_time_bounds(&d, Some(&CompensatorParams::default()));
        // Worked by hand from eqs. (34), (35), (82) with m1 + m2 = 0.29, n = 2.
        let t_r = 2.0 * powf(0.29, -1.75) / (5.0 * powf(2.0, -0.75) * 1.5)
            + 2.0 * powf(0.29, -0.75) / (5.0 * 0.5);
        let t_s = powf(2.0, 0.15) / (0.3 * 5.0) + 1.0 / (0.9 * 5.0);
        let t_as = 1.0 / (0.5 * 0.9) + powf(2.0, 0.15) / 0.3;
        assert!(
            (b.t_r_s - t_r).abs() < 1e-12 && (b.t_r_s - 5.94).abs() < 0.01,
            "T_r = {}",
            b.t_r_s
        );
        assert!(
            (b.t_s_s - t_s).abs() < 1e-12 && (b.t_s_s - 0.962).abs() < 0.001,
            "T_s = {}",
            b.t_s_s
        );
        assert!((b.t_as_s.unwrap() - t_as).abs() < 1e-12, "T_as = {:?}", b.t_as_s);
        assert_eq!(b.t_max_s, b.t_r_s + b.t_s_s);
    }

    #[test]
    fn larger_gains_give_smaller_bounds() {
        let d = NfsmDesign::default();
        let fast = NfsmDesign {
            kp: [50.0, 50.0],
            kd: [50.0, 50.0],
            c1: [50.0; 2],
            c2: [50.0; 2],
            ..d.clone()
        };
        assert!(reaching_time_s(&fast) < reaching_time_s(&d) / 5.0);
        assert!(sliding_time_s(&fast) < sliding_time_s(&d) / 5.0);
    }
}
