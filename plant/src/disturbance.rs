//! External disturbance `τ_d(t)` of eq. (84), with its coefficients as data so that a scenario
//! file can change them (`[disturbance]` of `slidewire scenario`).

use serde::{Deserialize, Serialize};

use crate::Vec2;
use crate::math::{cos, sin};

/// Amplitude of the slow component on joint 1, N·m (eq. 84: `2 sin t`).
pub const JOINT1_SLOW_AMPLITUDE_NM: f64 = 2.0;
/// Angular frequency of the slow component on joint 1, rad/s (eq. 84: `sin t`).
pub const JOINT1_SLOW_OMEGA_RAD_S: f64 = 1.0;
/// Amplitude of the slow component on joint 2, N·m (eq. 84: `cos 2t`).
pub const JOINT2_SLOW_AMPLITUDE_NM: f64 = 1.0;
/// Angular frequency of the slow component on joint 2, rad/s (eq. 84: `cos 2t`).
pub const JOINT2_SLOW_OMEGA_RAD_S: f64 = 2.0;
/// Amplitude of the fast component on both joints, N·m (eq. 84: `0.5 sin(200 π t)`).
pub const FAST_AMPLITUDE_NM: f64 = 0.5;
/// Frequency of the fast component, Hz (eq. 84: `sin(200 π t)`, a 100 Hz sine).
pub const FAST_FREQUENCY_HZ: f64 = 100.0;
/// Angular frequency of the fast component, rad/s: `2π · 100 = 200 π`.
pub const FAST_OMEGA_RAD_S: f64 = 2.0 * std::f64::consts::PI * FAST_FREQUENCY_HZ;

/// The coefficients of eq. (84):
///
/// ```text
/// τ_d1 = a1 sin(ω1 t) + c sin(2π f t)
/// τ_d2 = a2 cos(ω2 t) + c sin(2π f t)
/// ```
///
/// [`Eq84::PAPER`] is `a1 = 2`, `ω1 = 1`, `a2 = 1`, `ω2 = 2`, `c = 0.5`, `f = 100 Hz`.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Eq84 {
    /// `a1`, N·m.
    pub joint1_amplitude_nm: f64,
    /// `ω1`, rad/s.
    pub joint1_omega_rad_s: f64,
    /// `a2`, N·m.
    pub joint2_amplitude_nm: f64,
    /// `ω2`, rad/s.
    pub joint2_omega_rad_s: f64,
    /// `c`, N·m (the same sine on both joints).
    pub fast_amplitude_nm: f64,
    /// `f`, Hz.
    pub fast_frequency_hz: f64,
}

impl Eq84 {
    /// Eq. (84) as printed.
    pub const PAPER: Self = Self {
        joint1_amplitude_nm: JOINT1_SLOW_AMPLITUDE_NM,
        joint1_omega_rad_s: JOINT1_SLOW_OMEGA_RAD_S,
        joint2_amplitude_nm: JOINT2_SLOW_AMPLITUDE_NM,
        joint2_omega_rad_s: JOINT2_SLOW_OMEGA_RAD_S,
        fast_amplitude_nm: FAST_AMPLITUDE_NM,
        fast_frequency_hz: FAST_FREQUENCY_HZ,
    };

    /// The coefficients by name, for checks and messages.
    pub fn fields(&self) -> [(&'static str, f64); 6] {
        [
            ("joint1_amplitude_nm", self.joint1_amplitude_nm),
            ("joint1_omega_rad_s", self.joint1_omega_rad_s),
            ("joint2_amplitude_nm", self.joint2_amplitude_nm),
            ("joint2_omega_rad_s", self.joint2_omega_rad_s),
            ("fast_amplitude_nm", self.fast_amplitude_nm),
            ("fast_frequency_hz", self.fast_frequency_hz),
        ]
    }
}

/// The external disturbance torque added to the actuator torque in the plant.
///
/// In a scenario file: `[disturbance] kind = "none"`, or `kind = "eq84"` with the six
/// coefficients of [`Eq84`].
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "snake_case", deny_unknown_fields)]
pub enum Disturbance {
    /// No disturbance (`τ_d = 0`), e.g. for energy checks.
    None,
    /// Eq. (84) with the given coefficients.
    Eq84(Eq84),
}

impl Default for Disturbance {
    fn default() -> Self {
        Self::PAPER
    }
}

impl Disturbance {
    /// Eq. (84) as printed: `τ_d = [2 sin t + 0.5 sin(200πt), cos 2t + 0.5 sin(200πt)]` N·m.
    pub const PAPER: Self = Self::Eq84(Eq84::PAPER);

    /// `τ_d(t)`, N·m.
    #[inline]
    pub fn torque(&self, t_s: f64) -> Vec2 {
        match self {
            Self::None => Vec2::zeros(),
            Self::Eq84(c) => {
                // 2π·f: 2π is exact in binary, so the product rounds once, as `200.0 * PI` does.
                let omega = 2.0 * std::f64::consts::PI * c.fast_frequency_hz;
                let fast = c.fast_amplitude_nm * sin(omega * t_s);
                Vec2::new(
                    c.joint1_amplitude_nm * sin(c.joint1_omega_rad_s * t_s) + fast,
                    c.joint2_amplitude_nm * cos(c.joint2_omega_rad_s * t_s) + fast,
                )
            }
        }
    }

    /// Checks that every coefficient is finite (amplitudes and frequencies may be any sign);
    /// the error names the field.
    pub fn validate(&self) -> Result<(), (&'static str, f64)> {
        match self {
            Self::None => Ok(()),
            Self::Eq84(c) => match c.fields().into_iter().find(|(_, v)| !v.is_finite()) {
                Some(bad) => Err(bad),
                None => Ok(()),
            },
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn paper_disturbance_closed_form() {
        let d = Disturbance::PAPER;
        assert_eq!(d.torque(0.0), Vec2::new(0.0, 1.0));
        // At t = 1/400 s the 100 Hz term is at its peak.
        let t = 1.0 / 400.0;
        let tau = d.torque(t);
        assert!((tau[0] - (2.0 * sin(t) + 0.5)).abs() < 1e-12);
        assert!((tau[1] - (cos(2.0 * t) + 0.5)).abs() < 1e-12);
        assert_eq!(Disturbance::None.torque(3.0), Vec2::zeros());
    }

    #[test]
    fn coefficients_as_data_give_the_printed_equation_bit_for_bit() {
        // The form the golden digests were taken with: 200π written as one constant.
        let printed = |t: f64| {
            let fast = 0.5 * sin(200.0 * std::f64::consts::PI * t);
            Vec2::new(2.0 * sin(t) + fast, 1.0 * cos(2.0 * t) + fast)
        };
        assert_eq!(FAST_OMEGA_RAD_S, 200.0 * std::f64::consts::PI);
        for k in 0..20_000u32 {
            let t = f64::from(k) * 1e-4;
            assert_eq!(Disturbance::PAPER.torque(t), printed(t), "t = {t}");
        }
    }

    #[test]
    fn a_non_finite_coefficient_is_named() {
        let d = Disturbance::Eq84(Eq84 { fast_frequency_hz: f64::NAN, ..Eq84::PAPER });
        assert_eq!(d.validate().map_err(|(n, _)| n), Err("fast_frequency_hz"));
    }
}
