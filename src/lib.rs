//! The `slidewire` binary as a library: the command line ([`cli::main_with`] takes a user's own
//! laws and plants) and the reports it prints and writes. Everything it runs lives in crates of
//! one concern, re-exported here so a user's program needs one dependency:
//!
//! | crate (re-exported as) | what |
//! |---|---|
//! | [`sim`] (`slidewire-sim`) | scenarios, the offline loop, metrics (eqs. 89–91), studies, figures; no Zenoh |
//! | [`sweep`] (`slidewire-sweep`) | the robustness study: grid, criterion, margins; real-time cells behind a feature |
//! | [`link`] (`slidewire-link`) | the link emulator: a TCP relay with delay, jitter, rate and stalls |
//! | [`harness`] (`slidewire-harness`) | sessions, the plant-controller pair on loopback, sinks, offline recordings |
//!
//! | module | what |
//! |---|---|
//! | [`cli`] | the command line as a library function |
//! | [`commands`] | `simulate`, `compare`, `sweep`: run, print, write |
//! | [`agents`] | `plant`, `controller`, `router`, `dashboard`: one Zenoh agent each |
//! | [`demo`] | `demo`: both agents on loopback, metrics and delays |
//! | [`report`] | `--json` (one schema for every command) and the printed tables |

pub mod agents;
pub mod cli;
pub mod commands;
pub mod demo;
pub mod refusals;
pub mod report;
pub mod secure;

pub use slidewire_harness as harness;
pub use slidewire_link as link;
pub use slidewire_sim as sim;
pub use slidewire_sweep as sweep;
