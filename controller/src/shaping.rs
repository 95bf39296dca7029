//! The shared nonlinear pieces of the control laws: `sign`, `sig^α` (eqs. 1–2), `D^r` (eq. 24),
//! the nonsingular function `f` of eqs. (17)–(21), and the matrix norm of Section 2.1.

use serde::{Deserialize, Serialize};
use slidewire_plant::{Mat2, Vec2};

use crate::math::{exp, ln, powf};

/// `sign(x)`, with `sign(0) = 0`.
#[inline]
pub fn sign(x: f64) -> f64 {
    if x > 0.0 {
        1.0
    } else if x < 0.0 {
        -1.0
    } else {
        0.0
    }
}

/// Elementwise `sign`.
#[inline]
pub fn sign_vec(v: &Vec2) -> Vec2 {
    v.map(sign)
}

/// Eq. (1): `sig^α(x) = |x|^α sign(x)`.
#[inline]
pub fn sig(x: f64, alpha: f64) -> f64 {
    sign(x) * powf(x.abs(), alpha)
}

/// Eq. (2): `Sig^α(x) = [sig^α(x_1), …, sig^α(x_n)]ᵀ`.
#[inline]
pub fn sig_vec(v: &Vec2, alpha: f64) -> Vec2 {
    v.map(|x| sig(x, alpha))
}

/// Eq. (24): the diagonal of `D^r(ξ) = diag{|ξ_i|^r}`, as a vector.
#[inline]
pub fn d_pow(v: &Vec2, r: f64) -> Vec2 {
    v.map(|x| powf(x.abs(), r))
}

/// `|x|^p` for an exponent fixed at construction. The exponents of Tables 1–2 that are
/// multiples of ½ (v2 = 0.5, v1 = 2.5, …) are computed with `sqrt` and products, which is
/// several times faster than `powf` on the controllers' hot path; other exponents use `powf`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Power {
    p: f64,
    kind: PowerKind,
}

#[derive(Clone, Copy, Debug, PartialEq, Eq)]
enum PowerKind {
    /// `p = 0`.
    Zero,
    /// `p = n/2` for a small integer `n ≥ 1`: `|x|^{⌊n/2⌋}·(√|x| if n odd)`.
    HalfInteger(u8),
    /// Anything else.
    General,
}

impl Power {
    /// The power `|x|^p`.
    pub fn new(p: f64) -> Self {
        let twice = 2.0 * p;
        let kind = if p == 0.0 {
            PowerKind::Zero
        } else if twice.fract() == 0.0 && (1.0..=8.0).contains(&twice) {
            PowerKind::HalfInteger(twice as u8)
        } else {
            PowerKind::General
        };
        Self { p, kind }
    }

    /// The exponent.
    pub fn exponent(&self) -> f64 {
        self.p
    }

    /// `|x|^p`.
    #[inline]
    pub fn abs_pow(&self, x: f64) -> f64 {
        let a = x.abs();
        match self.kind {
            PowerKind::Zero => 1.0,
            PowerKind::HalfInteger(n) => {
                let mut r = if n % 2 == 1 { a.sqrt() } else { 1.0 };
                for _ in 0..n / 2 {
                    r *= a;
                }
                r
            }
            PowerKind::General => powf(a, self.p),
        }
    }

    /// `|x|^p` given `a = |x|` and `ln_a = ln |x|`: several powers of one base then cost one
    /// `ln` and one `exp` each instead of one `powf` each (`powf` is about the price of `ln` and
    /// `exp` together). `ln 0 = −∞` gives `0` for `p > 0`, as `powf` does.
    #[inline]
    pub fn abs_pow_ln(&self, a: f64, ln_a: f64) -> f64 {
        match self.kind {
            PowerKind::General => exp(self.p * ln_a),
            _ => self.abs_pow(a),
        }
    }

    /// `sig^p(x) = |x|^p sign(x)`, eq. (1).
    #[inline]
    pub fn sig(&self, x: f64) -> f64 {
        sign(x) * self.abs_pow(x)
    }

    /// `Sig^p(v)`, eq. (2).
    #[inline]
    pub fn sig_vec(&self, v: &Vec2) -> Vec2 {
        v.map(|x| self.sig(x))
    }
}

/// The nonsingular function of eqs. (17)–(19), with its constants precomputed:
///
/// ```text
/// f(x) = k1 sig^r(x) + k2 δ^{|x|} x     if |x| < δ          (17)
///        sig^α(x)                        if |x| ≥ δ
/// r = 2 − δ,  α = 1 − δ,  δ ∈ (0, e⁻¹)
/// k1 = (−1 − ln δ) / (α − δ ln δ),  k2 = δ^{2α−2} / (α − δ ln δ)      (18)
/// ḟ(x) = k1 r |x|^{r−1} + k2 (|x| ln δ + 1) δ^{|x|}   if |x| < δ      (19)
///        α |x|^{α−1}                                  if |x| ≥ δ
/// ```
///
/// `ḟ` is the derivative `df/dx` (the paper writes it as a time derivative, Lemma 3); the
/// matrix `Ḟ(e)` of eq. (21) is `diag{ḟ(e_i)}`, so `d/dt F(e) = Ḟ(e) ė`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct NonsingularF {
    /// `δ`, the switching point (and the size of the final error domain).
    pub delta: f64,
    /// `r = 2 − δ`.
    pub r: f64,
    /// `α = 1 − δ`.
    pub alpha: f64,
    /// `k1` of eq. (18).
    pub k1: f64,
    /// `k2` of eq. (18).
    pub k2: f64,
    ln_delta: f64,
}

impl NonsingularF {
    /// Constants of eqs. (17)–(18) for `δ` (valid for `δ ∈ (0, e⁻¹)`, checked by the
    /// parameter validation of the laws).
    pub fn new(delta: f64) -> Self {
        let ln_delta = ln(delta);
        let r = 2.0 - delta;
        let alpha = 1.0 - delta;
        let den = alpha - delta * ln_delta;
        Self {
            delta,
            r,
            alpha,
            k1: (-1.0 - ln_delta) / den,
            k2: powf(delta, 2.0 * alpha - 2.0) / den,
            ln_delta,
        }
    }

    /// `(f(x), ḟ(x))`, sharing the one power both need.
    #[inline]
    pub fn value_and_derivative(&self, x: f64) -> (f64, f64) {
        let ax = x.abs();
        self.value_and_derivative_ln(x, ln(ax))
    }

    /// `(f(x), ḟ(x))` given `ln |x|` (shared with other powers of `|x|`).
    #[inline]
    pub fn value_and_derivative_ln(&self, x: f64, ln_ax: f64) -> (f64, f64) {
        let ax = x.abs();
        if ax < self.delta {
            // |x|^{r−1} = |x|^{1−δ} = |x|^α, and sig^r(x) = |x|^{r−1}·x.
            let p = if ax == 0.0 { 0.0 } else { exp(self.alpha * ln_ax) };
            let d_ax = exp(ax * self.ln_delta); // δ^{|x|}
            let value = self.k1 * p * x + self.k2 * d_ax * x;
            let deriv = self.k1 * self.r * p + self.k2 * (ax * self.ln_delta + 1.0) * d_ax;
            (value, deriv)
        } else {
            // |x|^{α−1}; sig^α(x) = |x|^{α−1}·x.
            let p = exp((self.alpha - 1.0) * ln_ax);
            (x * p, self.alpha * p)
        }
    }

    /// `f(x)` of eq. (17).
    #[inline]
    pub fn value(&self, x: f64) -> f64 {
        self.value_and_derivative(x).0
    }

    /// `ḟ(x)` of eq. (19).
    #[inline]
    pub fn derivative(&self, x: f64) -> f64 {
        self.value_and_derivative(x).1
    }
}

/// How `‖A‖` of a matrix is read (Section 2.1, interpretation doc item 2).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "snake_case")]
pub enum MatrixNorm {
    /// The spectral norm (largest singular value). This project's choice.
    #[default]
    Spectral,
    /// The paper's literal definition `‖A‖ = tr(AᵀA)` (the squared Frobenius norm).
    TraceAtA,
}

impl MatrixNorm {
    /// `‖A‖` for a 2×2 matrix.
    #[inline]
    pub fn of(&self, a: &Mat2) -> f64 {
        let tr = a.norm_squared(); // tr(AᵀA)
        match self {
            Self::TraceAtA => tr,
            Self::Spectral => {
                // σ_max² = (tr(AᵀA) + sqrt(tr(AᵀA)² − 4 det(A)²)) / 2 for 2×2 matrices.
                let det = a.determinant();
                let disc = (tr * tr - 4.0 * det * det).max(0.0);
                (0.5 * (tr + disc.sqrt())).sqrt()
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn sig_and_sign_basics() {
        assert_eq!(sign(0.0), 0.0);
        assert_eq!(sign(-3.0), -1.0);
        assert!((sig(-4.0, 0.5) + 2.0).abs() < 1e-15);
        assert_eq!(sig(0.0, 0.5), 0.0);
        assert_eq!(
            sig_vec(&Vec2::new(8.0, -8.0), 1.0 / 3.0).map(|x| (x * 1e12).round()),
            Vec2::new(2e12, -2e12)
        );
        assert!((d_pow(&Vec2::new(-4.0, 9.0), 0.5) - Vec2::new(2.0, 3.0)).norm() < 1e-15);
    }

    #[test]
    fn power_shortcuts_agree_with_powf() {
        for p in [0.5, 1.0, 1.5, 2.0, 2.5, 1.9, 5.0 / 3.0, 0.7, 4.0] {
            let pw = Power::new(p);
            for x in [0.0, 1e-9, 0.003, 0.3, 1.0, 2.7, -4.2, 123.0] {
                let (got, want) = (pw.sig(x), sig(x, p));
                assert!(
                    (got - want).abs() <= 1e-14 * want.abs().max(1e-300),
                    "p={p} x={x}: {got} vs {want}"
                );
            }
        }
        assert_eq!(Power::new(2.5).kind, PowerKind::HalfInteger(5));
        assert_eq!(Power::new(0.0).abs_pow(0.0), 1.0);
        for p in [0.5, 0.9, 1.9, 0.3] {
            let pw = Power::new(p);
            for x in [0.0f64, 1e-12, 0.2, 7.5] {
                let (a, b) = (pw.abs_pow_ln(x, ln(x)), powf(x, p));
                assert!((a - b).abs() <= 1e-14 * b.max(1e-300), "p={p} x={x}: {a} vs {b}");
            }
        }
        assert_eq!(Power::new(1.9).kind, PowerKind::General);
    }

    #[test]
    fn f_constants_for_the_paper_delta() {
        let f = NonsingularF::new(0.3);
        assert!((f.r - 1.7).abs() < 1e-15 && (f.alpha - 0.7).abs() < 1e-15);
        assert!((f.k1 - 0.192_211_055_897_761_4).abs() < 1e-12, "k1 = {}", f.k1);
        assert!((f.k2 - 1.940_588_014_735_942_7).abs() < 1e-12, "k2 = {}", f.k2);
    }

    #[test]
    fn f_is_continuously_differentiable_at_the_switching_point() {
        for delta in [0.05, 0.1, 0.2, 0.3, 0.36] {
            let f = NonsingularF::new(delta);
            for side in [1.0, -1.0] {
                let x = side * delta;
                let (inside, d_inside) = {
                    let xi = x * (1.0 - 1e-12);
                    f.value_and_derivative(xi)
                };
                let (outside, d_outside) = f.value_and_derivative(x);
                assert!(
                    (inside - outside).abs() < 1e-10,
                    "f jumps at ±δ = {x}: {inside} vs {outside}"
                );
                assert!(
                    (d_inside - d_outside).abs() < 1e-9,
                    "ḟ jumps at ±δ = {x}: {d_inside} vs {d_outside}"
                );
            }
        }
    }

    #[test]
    fn f_derivative_matches_a_numerical_derivative() {
        let f = NonsingularF::new(0.3);
        let h = 1e-7;
        for i in -400..=400 {
            let x = i as f64 * 0.0025 + 1e-4; // dense near and across ±δ, avoid x = 0 exactly
            let numeric = (f.value(x + h) - f.value(x - h)) / (2.0 * h);
            let tol = 1e-5 * (1.0 + numeric.abs());
            assert!(
                (numeric - f.derivative(x)).abs() < tol,
                "x = {x}: {numeric} vs {}",
                f.derivative(x)
            );
        }
        // Nonsingular: the derivative is finite at the origin (it is k2).
        assert!((f.derivative(0.0) - f.k2).abs() < 1e-15);
        assert!(f.value(0.0) == 0.0);
    }

    #[test]
    fn f_is_odd() {
        let f = NonsingularF::new(0.3);
        for x in [0.01, 0.2, 0.3, 0.9, 4.0] {
            assert_eq!(f.value(-x), -f.value(x));
            assert_eq!(f.derivative(-x), f.derivative(x));
        }
    }

    #[test]
    fn spectral_norm_matches_singular_values() {
        let mats = [
            Mat2::new(3.0, 1.0, -2.0, 0.5),
            Mat2::identity() * 0.145,
            Mat2::new(0.0, 2.0, 0.0, 0.0),
        ];
        for a in mats {
            let sv = a.singular_values();
            assert!((MatrixNorm::Spectral.of(&a) - sv.max()).abs() < 1e-12);
            assert!((MatrixNorm::TraceAtA.of(&a) - (a.transpose() * a).trace()).abs() < 1e-12);
        }
    }
}
