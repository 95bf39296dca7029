//! Reference trajectory of eq. (85), with analytic first and second derivatives.
//!
//! ```text
//! q_d1 = 1.25 − 7/5 e^{−t} + 7/20 e^{−4t}
//! q_d2 = 1.25 +     e^{−t} −  1/4 e^{−4t}
//! ```

use serde::{Deserialize, Serialize};
use slidewire_plant::Vec2;

use crate::math::exp;

/// Offset of both joints' references, rad (eq. 85).
pub const OFFSET_RAD: f64 = 1.25;
/// Coefficients of `e^{−t}` for joints 1 and 2, rad (eq. 85: −7/5 and 1).
pub const SLOW_COEF_RAD: [f64; 2] = [-7.0 / 5.0, 1.0];
/// Coefficients of `e^{−4t}` for joints 1 and 2, rad (eq. 85: 7/20 and −1/4).
pub const FAST_COEF_RAD: [f64; 2] = [7.0 / 20.0, -1.0 / 4.0];
/// Rate of the fast exponential, 1/s (eq. 85: `e^{−4t}`).
pub const FAST_RATE_1_S: f64 = 4.0;

/// Desired position, velocity and acceleration at one instant.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ReferenceSample {
    /// `q_d`, rad.
    pub q: Vec2,
    /// `q̇_d`, rad/s.
    pub qdot: Vec2,
    /// `q̈_d`, rad/s².
    pub qddot: Vec2,
}

/// A reference trajectory.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Reference {
    /// Eq. (85).
    #[default]
    Paper,
}

impl Reference {
    /// The reference at `t_s`.
    #[inline]
    pub fn sample(&self, t_s: f64) -> ReferenceSample {
        match self {
            Self::Paper => {
                let slow = exp(-t_s);
                let fast = exp(-FAST_RATE_1_S * t_s);
                let a = Vec2::from(SLOW_COEF_RAD);
                let b = Vec2::from(FAST_COEF_RAD);
                let r = FAST_RATE_1_S;
                ReferenceSample {
                    q: Vec2::repeat(OFFSET_RAD) + a * slow + b * fast,
                    qdot: -a * slow - b * (r * fast),
                    qddot: a * slow + b * (r * r * fast),
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn initial_values_and_limits() {
        let r0 = Reference::Paper.sample(0.0);
        assert!((r0.q - Vec2::new(0.2, 2.0)).norm() < 1e-15);
        assert!(r0.qdot.norm() < 1e-15);
        assert!((r0.qddot - Vec2::new(-1.4 + 5.6, 1.0 - 4.0)).norm() < 1e-14);
        let r = Reference::Paper.sample(50.0);
        assert!((r.q - Vec2::repeat(1.25)).norm() < 1e-12);
    }

    #[test]
    fn derivatives_match_finite_differences() {
        let h = 1e-6;
        for i in 0..100 {
            let t = i as f64 * 0.05;
            let (m, p) = (Reference::Paper.sample(t - h), Reference::Paper.sample(t + h));
            let r = Reference::Paper.sample(t);
            assert!(((p.q - m.q) / (2.0 * h) - r.qdot).norm() < 1e-8);
            assert!(((p.qdot - m.qdot) / (2.0 * h) - r.qddot).norm() < 1e-8);
        }
    }
}
