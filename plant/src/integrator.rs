//! Classic fourth-order Runge–Kutta for the arm's state `x = (q, q̇)`.

use crate::Vec2;

/// State of a second-order joint-space system: positions and velocities.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct JointState {
    /// Joint positions `q`, rad.
    pub q: Vec2,
    /// Joint velocities `q̇`, rad/s.
    pub qdot: Vec2,
}

/// One classic RK4 step of `q̇ = v, v̇ = a(t, q, v)` over `h_s` seconds:
///
/// ```text
/// k1 = f(t, x), k2 = f(t + h/2, x + h/2 k1), k3 = f(t + h/2, x + h/2 k2), k4 = f(t + h, x + h k3)
/// x⁺ = x + h/6 (k1 + 2 k2 + 2 k3 + k4)
/// ```
#[inline]
pub fn rk4_step<A>(accel: &A, t_s: f64, x: &JointState, h_s: f64) -> JointState
where
    A: Fn(f64, &Vec2, &Vec2) -> Vec2,
{
    let half = 0.5 * h_s;
    let a1 = accel(t_s, &x.q, &x.qdot);
    let (q2, v2) = (x.q + x.qdot * half, x.qdot + a1 * half);
    let a2 = accel(t_s + half, &q2, &v2);
    let (q3, v3) = (x.q + v2 * half, x.qdot + a2 * half);
    let a3 = accel(t_s + half, &q3, &v3);
    let (q4, v4) = (x.q + v3 * h_s, x.qdot + a3 * h_s);
    let a4 = accel(t_s + h_s, &q4, &v4);
    let sixth = h_s / 6.0;
    JointState {
        q: x.q + (x.qdot + v2 * 2.0 + v3 * 2.0 + v4) * sixth,
        qdot: x.qdot + (a1 + a2 * 2.0 + a3 * 2.0 + a4) * sixth,
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn harmonic_oscillator_has_fourth_order_error() {
        // q̈ = −ω² q, q(0) = 1, q̇(0) = 0  →  q(t) = cos ωt.
        let omega = 3.0;
        let accel = |_t: f64, q: &Vec2, _v: &Vec2| -q * (omega * omega);
        let run = |steps: usize| {
            let h = 2.0 / steps as f64;
            let mut x = JointState { q: Vec2::new(1.0, 0.5), qdot: Vec2::zeros() };
            for k in 0..steps {
                x = rk4_step(&accel, k as f64 * h, &x, h);
            }
            (x.q[0] - crate::math::cos(omega * 2.0)).abs()
        };
        let (coarse, fine) = (run(100), run(200));
        assert!(coarse < 1e-5, "RK4 error {coarse}");
        let order = libm::log2(coarse / fine);
        assert!((order - 4.0).abs() < 0.2, "observed order {order}");
    }

    #[test]
    fn time_argument_is_passed_at_the_stage_times() {
        // q̈ = t  →  q(h) = h³/6 exactly for RK4 (polynomial of degree ≤ 4 in t).
        let accel = |t: f64, _q: &Vec2, _v: &Vec2| Vec2::new(t, 0.0);
        let x0 = JointState { q: Vec2::zeros(), qdot: Vec2::zeros() };
        let x = rk4_step(&accel, 0.0, &x0, 0.5);
        assert!((x.q[0] - (0.5 * 0.5 * 0.5) / 6.0).abs() < 1e-15);
        assert!((x.qdot[0] - 0.125).abs() < 1e-15);
    }
}
