//! The plant of slidewire: the 2-link rigid manipulator of Sai et al., Section 4.
//!
//! Everything but [`agent`] is a pure library (no clock, no I/O):
//!
//! | module | what | paper |
//! |---|---|---|
//! | [`model`] | `M(q)`, `C(q, q̇)`, `G(q)`, energy, forward dynamics | eq. (83) |
//! | [`disturbance`] | external disturbance `τ_d(t)` | eq. (84) |
//! | [`integrator`] | classic RK4 | — |
//! | [`saturation`] | actuator saturation `sat(τ)` | eq. (3) |
//! | [`safe_torque`] | what the actuator applies when no valid command is known | — |
//! | [`core`] | the [`Plant`] trait any plant implements (state out; a torque in, held for one period; advance) and the [`Plants`] registry (`--plant NAME`) | — |
//! | [`plant`] | the simulated arm [`SimulatedArm`]: reset, step (zero-order hold, RK4 sub-steps), inspect | Section 4 |
//! | [`supervisor`] | command validation and the watchdog | — |
//! | [`agent`] | the plant behind a Zenoh session (the only I/O) | — |
//!
//! `sin` and `cos` come from the pure-Rust `libm` crate, not the platform's C library, so every
//! host computes the same bits (`math`).
//!
//! The paper's reference is: H. Sai, Z. Xu, S. He, E. Zhang, L. Zhu, "Adaptive nonsingular
//! fixed-time sliding mode control for uncertain robotic manipulators under actuator
//! saturation". How its typos are read is fixed by `shared/docs/paper-interpretation.md`.

#[cfg(feature = "agent")]
pub mod agent;
pub mod core;
pub mod disturbance;
pub mod integrator;
mod math;
pub mod model;
pub mod plant;
pub mod safe_torque;
pub mod saturation;
pub mod supervisor;

pub use core::{Plant, PlantEntry, Plants, SIMULATED_ARM, UnknownPlant};
pub use disturbance::Disturbance;
pub use model::ArmParams;
pub use plant::{Actuation, PlantConfig, PlantError, PlantState, SimulatedArm};
pub use safe_torque::SafeTorque;
pub use saturation::saturate;

/// A 2-vector of joint quantities (rad, rad/s, N·m, …).
pub type Vec2 = nalgebra::Vector2<f64>;
/// A 2×2 matrix in joint space.
pub type Mat2 = nalgebra::Matrix2<f64>;
