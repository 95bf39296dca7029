//! The control laws, one type per controller, behind the [`Controller`] trait.
//!
//! | controller | type | paper |
//! |---|---|---|
//! | NFSMC | [`nfsmc::Nfsmc`] | Section 3.1, eqs. (17)–(31) |
//! | ANFSMC | [`anfsmc::Anfsmc`] | Section 3.2, eqs. (60)–(62) |
//! | ANFSMC-AS | [`anfsmc_as::AnfsmcAs`] | Section 3.3, eqs. (71)–(74) |
//! | SFSMC | [`sfsmc::Sfsmc`] | eq. (86), Table 2 |
//! | ANFTSMC | [`anftsmc::Anftsmc`] | eq. (87), Table 2 |
//! | FNTSMC | [`fntsmc::Fntsmc`] | eq. (88), Table 2 |
//!
//! Shared pieces: [`surface`] (the NFSM surface, eqs. 22–24, and the terms of eqs. 26–27 that
//! NFSMC, ANFSMC, ANFSMC-AS and SFSMC have in common), [`nfsm`] (the design constants and the
//! switching gain of Sections 3.1–3.3) and [`compensator`] (eqs. 71–73).
//!
//! Discrete-time convention (interpretation doc): `step` at sample `k` reads `q(t_k)`, `q̇(t_k)`
//! and the reference at `t_k`, computes the torque from its memory as it is at `k` (`b̂(k)`,
//! `ζ(k)`), and only then advances that memory to `k + 1`. `step` never reads a clock,
//! allocates, logs or panics.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};
use slidewire_plant::Vec2;
use slidewire_plant::integrator::JointState;

use crate::reference::ReferenceSample;

pub mod anfsmc;
pub mod anfsmc_as;
pub mod anftsmc;
pub mod compensator;
pub mod fntsmc;
pub mod nfsm;
pub mod nfsmc;
pub mod sfsmc;
pub mod surface;

pub use anfsmc::AnfsmcParams;
pub use anfsmc_as::AnfsmcAsParams;
pub use anftsmc::AnftsmcParams;
pub use compensator::CompensatorParams;
pub use fntsmc::FntsmcParams;
pub use nfsm::NfsmDesign;
pub use nfsmc::NfsmcParams;
pub use sfsmc::SfsmcParams;

/// What every controller returns at each sample: the torque command and the signals worth
/// plotting.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ControlOutput {
    /// The torque command `u` sent to the actuator, N·m. It is not saturated: the actuator
    /// (the plant) applies `sat(u)`, eq. (3).
    pub tau_nm: Vec2,
    /// Position error `e = q − q_d`, rad (eq. 16).
    pub e: Vec2,
    /// Velocity error `ė = q̇ − q̇_d`, rad/s (eq. 16).
    pub edot: Vec2,
    /// The law's sliding variable (`s` of eq. 22, or its own surface for the baselines).
    pub s: Vec2,
    /// The switching gain: `η` of eq. (29) / `η_a` of eq. (60), or the baseline's equivalent
    /// (see each law).
    pub eta: f64,
    /// Saturation compensation `τ_sa` of eq. (73), N·m (zero for the laws without it).
    pub tau_sa_nm: Vec2,
    /// Adaptive estimates `(b̂0, b̂1, b̂2)` used at this sample, for the adaptive laws.
    pub b_hat: Option<[f64; 3]>,
    /// Compensator state `ζ` used at this sample (ANFSMC-AS).
    pub zeta: Option<Vec2>,
    /// Saturation error `Δu = u − sat(u)` that drives `ζ` (ANFSMC-AS), N·m.
    pub delta_u_nm: Option<Vec2>,
    /// The law's own signals, in the order of [`Controller::signal_names`] (recorded as
    /// `<robot>/controller/signals/<name>`). Empty for the paper's laws, whose signals are
    /// the fields above.
    pub signals: Signals,
}

/// The most signals of its own a law may record per sample.
pub const MAX_SIGNALS: usize = 8;

/// A law's own signals at one sample: up to [`MAX_SIGNALS`] values, stored inline (no
/// allocation in `step`).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct Signals {
    values: [f64; MAX_SIGNALS],
    len: usize,
}

impl Signals {
    /// The first [`MAX_SIGNALS`] values of `values`.
    pub fn from_slice(values: &[f64]) -> Self {
        let mut s = Self::default();
        let n = values.len().min(MAX_SIGNALS);
        s.values[..n].copy_from_slice(&values[..n]);
        s.len = n;
        s
    }

    /// The values.
    pub fn as_slice(&self) -> &[f64] {
        &self.values[..self.len]
    }
}

impl ControlOutput {
    /// The output of a law without adaptive estimates or compensator (those fields `None`,
    /// `τ_sa = 0`); the laws that have them set them with struct update syntax.
    pub fn new(tau_nm: Vec2, e: Vec2, edot: Vec2, s: Vec2, eta: f64) -> Self {
        Self {
            tau_nm,
            e,
            edot,
            s,
            eta,
            tau_sa_nm: Vec2::zeros(),
            b_hat: None,
            zeta: None,
            delta_u_nm: None,
            signals: Signals::default(),
        }
    }

    /// The same output with the law's own signals (see [`Controller::signal_names`]).
    pub fn with_signals(mut self, values: &[f64]) -> Self {
        self.signals = Signals::from_slice(values);
        self
    }
}

/// A sampled controller: state and reference in, torque and signals out. The paper's six
/// laws implement it, and so does a user's own law (register it with
/// [`Registry::register`](crate::registry::Registry::register) to run it through every
/// command).
///
/// The contract, which the lockstep loop's bit-identity with the offline run relies on:
/// - `step` at sample `k` receives the state `x = (q(t_k), q̇(t_k))` and the reference at
///   `t_k`, returns the torque computed from the memory as it is at `k`, and only then
///   advances that memory to `k + 1` by `dt_s`;
/// - `step` reads no clock, does no I/O, never allocates and never panics: a law that cannot
///   compute a finite torque returns a non-finite one, which the plant refuses and counts;
/// - the result depends only on the inputs and the memory (no randomness, no global state), so
///   a run repeated is the same run bit for bit;
/// - `reset` brings the memory back to its initial value (a new run starts from it).
pub trait Controller: Send {
    /// The law's name: its registry name (`anfsmc-as`, `pd-gravity`).
    fn name(&self) -> &str;

    /// One sample: the torque for the state `x` at reference `r`, then the internal memory
    /// advances by the control period `dt_s`.
    fn step(&mut self, x: &JointState, r: &ReferenceSample, dt_s: f64) -> ControlOutput;

    /// Back to the initial memory (`b̂(0)`, `ζ(0)`).
    fn reset(&mut self);

    /// Takes over the memory of another instance of this law: `reported` is what that
    /// instance's `step` at some sample `k` returned (as its telemetry carries it), so its
    /// `b_hat` and `zeta` are the estimates `b̂(k)`, `ζ(k)` it used there. After `adopt`, this
    /// law's memory is the other's at `k`: stepping the states from `k` on gives the other's
    /// torques to the bit. A hot standby uses it to continue exactly where the active
    /// controller is, instead of from its own later start (a bumpless takeover).
    ///
    /// Returns whether the memory was taken over. The default returns `false` (the standby
    /// then keeps its own memory): a law with memory implements it, from the fields of
    /// [`ControlOutput`] or its own [`signals`](ControlOutput::signals); a law without memory
    /// returns `true`.
    fn adopt(&mut self, reported: &ControlOutput) -> bool {
        let _ = reported;
        false
    }

    /// The names of the signals of its own the law records (the values are
    /// [`ControlOutput::signals`], in this order; at most [`MAX_SIGNALS`]). Called once when a
    /// run starts, never per sample. Each name is one key chunk: letters, digits, `_`, `-`.
    fn signal_names(&self) -> Vec<String> {
        Vec::new()
    }
}

/// The six controllers of the paper: a shorthand for the paper's own studies and tests. Nothing
/// outside the paper's studies matches on it: the agents, the sweep, the recorder and the
/// reports take a [`Law`](crate::registry::Law) from a [`Registry`](crate::registry::Registry).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
pub enum ControllerKind {
    /// NFSMC, Section 3.1.
    #[serde(rename = "nfsmc")]
    Nfsmc,
    /// ANFSMC, Section 3.2.
    #[serde(rename = "anfsmc")]
    Anfsmc,
    /// ANFSMC-AS, Section 3.3.
    #[serde(rename = "anfsmc-as")]
    AnfsmcAs,
    /// SFSMC, eq. (86).
    #[serde(rename = "sfsmc")]
    Sfsmc,
    /// ANFTSMC, eq. (87).
    #[serde(rename = "anftsmc")]
    Anftsmc,
    /// FNTSMC, eq. (88).
    #[serde(rename = "fntsmc")]
    Fntsmc,
}

impl ControllerKind {
    /// All kinds, in the paper's order.
    pub const ALL: [Self; 6] =
        [Self::Nfsmc, Self::Anfsmc, Self::AnfsmcAs, Self::Sfsmc, Self::Anftsmc, Self::Fntsmc];

    /// The command-line name (`anfsmc-as`, …).
    pub fn as_str(&self) -> &'static str {
        match self {
            Self::Nfsmc => "nfsmc",
            Self::Anfsmc => "anfsmc",
            Self::AnfsmcAs => "anfsmc-as",
            Self::Sfsmc => "sfsmc",
            Self::Anftsmc => "anftsmc",
            Self::Fntsmc => "fntsmc",
        }
    }

    /// The name the paper uses (`ANFSMC-AS`, …).
    pub fn paper_name(&self) -> &'static str {
        match self {
            Self::Nfsmc => "NFSMC",
            Self::Anfsmc => "ANFSMC",
            Self::AnfsmcAs => "ANFSMC-AS",
            Self::Sfsmc => "SFSMC",
            Self::Anftsmc => "ANFTSMC",
            Self::Fntsmc => "FNTSMC",
        }
    }
}

impl fmt::Display for ControllerKind {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.as_str())
    }
}

impl FromStr for ControllerKind {
    type Err = UnknownController;

    fn from_str(s: &str) -> Result<Self, Self::Err> {
        Self::ALL
            .into_iter()
            .find(|k| k.as_str() == s || k.as_str().replace('-', "_") == s)
            .ok_or_else(|| UnknownController {
                name: s.to_owned(),
                known: "nfsmc, anfsmc, anfsmc-as, sfsmc, anftsmc, fntsmc".into(),
            })
    }
}

/// No registered law has this name.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
#[error("unknown controller `{name}`: the registered laws are {known}")]
pub struct UnknownController {
    /// The name given.
    pub name: String,
    /// The registered names, comma-separated.
    pub known: String,
}
