//! The transcendental functions of the plant, from the pure-Rust `libm` crate.
//!
//! `f64::sin` and friends call the platform's C library (glibc, musl, the macOS libm, the MSVC
//! CRT), whose results differ in the last bit between implementations and versions; LLVM may
//! also constant-fold them with the compiler host's library. `libm` is the same Rust code, made
//! of correctly rounded IEEE 754 operations, on every target, so two hosts that run one
//! lockstep loop compute the same bits as a third that runs it offline (`tests/golden.rs`).
//! `f64::sqrt` is correctly rounded everywhere and stays. `clippy.toml` of this crate forbids
//! the platform's functions.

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

/// `(sin x, cos x)`: one argument reduction for both.
#[inline]
pub(crate) fn sin_cos(x: f64) -> (f64, f64) {
    libm::sincos(x)
}
