//! External disturbance `τ_d(t)` of eq. (84).

use serde::{Deserialize, Serialize};

use crate::Vec2;
use crate::math::{cos, sin};

/// Amplitude of the slow component on joint 1, N·m (eq. 84: `2 sin t`).
pub const JOINT1_SLOW_AMPLITUDE_NM: f64 = 2.0;
/// Amplitude of the slow component on joint 2, N·m (eq. 84: `cos 2t`).
pub const JOINT2_SLOW_AMPLITUDE_NM: f64 = 1.0;
/// Amplitude of the fast component on both joints, N·m (eq. 84: `0.5 sin(200 π t)`).
pub const FAST_AMPLITUDE_NM: f64 = 0.5;
/// Angular frequency of the fast component, rad/s: `200 π` (a 100 Hz sine).
pub const FAST_OMEGA_RAD_S: f64 = 200.0 * std::f64::consts::PI;

/// The external disturbance torque added to the actuator torque in the plant.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum Disturbance {
    /// No disturbance (`τ_d = 0`), e.g. for energy checks.
    None,
    /// Eq. (84): `τ_d = [2 sin t + 0.5 sin(200πt), cos 2t + 0.5 sin(200πt)]` N·m.
    #[default]
    Paper,
}

impl Disturbance {
    /// `τ_d(t)`, N·m.
    #[inline]
    pub fn torque(&self, t_s: f64) -> Vec2 {
        match self {
            Self::None => Vec2::zeros(),
            Self::Paper => {
                let fast = FAST_AMPLITUDE_NM * sin(FAST_OMEGA_RAD_S * t_s);
                Vec2::new(
                    JOINT1_SLOW_AMPLITUDE_NM * sin(t_s) + fast,
                    JOINT2_SLOW_AMPLITUDE_NM * cos(2.0 * t_s) + fast,
                )
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_disturbance_closed_form() {
        let d = Disturbance::Paper;
        assert_eq!(d.torque(0.0), Vec2::new(0.0, 1.0));
        // At t = 1/400 s the 100 Hz term is at its peak.
        let t = 1.0 / 400.0;
        let tau = d.torque(t);
        assert!((tau[0] - (2.0 * sin(t) + 0.5)).abs() < 1e-12);
        assert!((tau[1] - (cos(2.0 * t) + 0.5)).abs() < 1e-12);
        assert_eq!(Disturbance::None.torque(3.0), Vec2::zeros());
    }
}
