//! Actuator saturation, eq. (3): `sat(x) = sign(x)·x_max if |x| ≥ x_max, x otherwise`.

use crate::Vec2;

/// Applies eq. (3) per joint with the symmetric limit `limit_nm` (N·m); `None` means an
/// ideal actuator. A non-finite input is passed through unchanged (the plant rejects it
/// before it gets here).
#[inline]
pub fn saturate(tau_nm: &Vec2, limit_nm: Option<f64>) -> Vec2 {
    match limit_nm {
        None => *tau_nm,
        Some(x_max) => tau_nm.map(|x| if x.abs() >= x_max { x_max.copysign(x) } else { x }),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn clips_symmetrically_and_passes_small_values() {
        let tau = Vec2::new(-1000.0, 12.5);
        assert_eq!(saturate(&tau, Some(50.0)), Vec2::new(-50.0, 12.5));
        assert_eq!(saturate(&Vec2::new(50.0, -50.0), Some(50.0)), Vec2::new(50.0, -50.0));
        assert_eq!(saturate(&tau, None), tau);
    }
}
