//! The controllers of slidewire: the three proposed laws of Sai et al. (NFSMC, ANFSMC,
//! ANFSMC-AS) and the three baselines they are compared with (SFSMC, ANFTSMC, FNTSMC).
//!
//! | module | what | paper |
//! |---|---|---|
//! | [`reference`](mod@reference) | desired trajectory `q_d(t)` and its derivatives: eq. (85), a step, sines, CSV | eq. (85) |
//! | [`scenario`] | what a run simulates and the controller is told: the scenario TOML file | Section 4 |
//! | [`shaping`] | `sign`, `Sig^α`, `D^r`, the nonsingular `f`, matrix norms | eqs. (1)–(2), (17)–(24) |
//! | [`laws`] | one type per controller behind the [`Controller`] trait | Sections 3.1–3.3, eqs. (86)–(88) |
//! | [`params`] | parameter errors and checks | Tables 1–2 |
//! | [`registry`] | the laws by name (the paper's six and a user's own), `--params` tables | — |
//! | [`bounds`] | fixed-time bounds `T_r`, `T_s`, `T_as` | eqs. (34), (35), (82) |
//! | [`agent`] | a law behind a Zenoh session (the only I/O) | — |
//!
//! The control law of eq. (74) is in [`laws::anfsmc_as`]. Everything but [`agent`] is pure: no
//! clock, no I/O, no allocation in `step`.

#[cfg(feature = "agent")]
pub mod agent;
pub mod bounds;
pub mod laws;
mod math;
pub mod params;
pub mod phase;
pub mod reference;
pub mod registry;
pub mod scenario;
pub mod shaping;

pub use laws::{ControlOutput, Controller, ControllerKind, Signals};
pub use params::{ParamError, ParamFileError};
pub use reference::{Reference, ReferenceSample};
pub use registry::{Law, LawEntry, LawParams, LawSetup, LawSpec, ParamSet, Registry};
pub use scenario::{DescribedPlant, Scenario, ScenarioError};
pub use slidewire_plant::integrator::JointState;
