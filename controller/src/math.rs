//! The transcendental functions of the control laws, from the pure-Rust `libm` crate.
//!
//! `f64::powf`, `exp` and `ln` call the platform's C library (glibc, musl, the macOS libm, the
//! MSVC CRT), whose results differ in the last bit between implementations and versions; LLVM
//! may also constant-fold them with the compiler host's library. `libm` is the same Rust code,
//! made of correctly rounded IEEE 754 operations, on every target, so two hosts that run one
//! lockstep loop compute the same bits as a third that runs it offline (`tests/golden.rs`).
//!
//! `f64::sqrt` is correctly rounded everywhere and stays. `f64::powi` is not used: LLVM expands
//! it into a platform- and optimisation-dependent sequence of products (its documentation calls
//! its precision non-deterministic); integer powers are written as explicit products instead
//! (see [`crate::shaping::Power`]). `clippy.toml` of this crate forbids the platform's
//! functions, `powi` included.

/// `x^y`.
#[inline]
pub(crate) fn powf(x: f64, y: f64) -> f64 {
    libm::pow(x, y)
}

/// `e^x`.
#[inline]
pub(crate) fn exp(x: f64) -> f64 {
    libm::exp(x)
}

/// `ln x` (`ln 0 = −∞`).
#[inline]
pub(crate) fn ln(x: f64) -> f64 {
    libm::log(x)
}

/// `sin x`.
#[inline]
pub(crate) fn sin(x: f64) -> f64 {
    libm::sin(x)
}

/// `cos x`.
#[inline]
pub(crate) fn cos(x: f64) -> f64 {
    libm::cos(x)
}
