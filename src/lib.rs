//! slidewire glue: scenarios, offline runs, metrics, reports and figures. The control math
//! lives in `slidewire-plant` and `slidewire-controller`; this crate wires them together and
//! implements the commands of the `slidewire` binary.
//!
//! | module | what |
//! |---|---|
//! | [`scenario`] | what a run simulates (Section 4 by default) |
//! | [`offline`] | the closed loop in-process |
//! | [`metrics`] | IAE, ECI, AICE (eqs. 89–91), settling time, peaks |
//! | [`studies`] | the paper's runs and their reports |
//! | [`report`] | `--json` and the printed tables |
//! | [`plots`] | `--plots` figures |
//! | [`recording`] | `--rrd` recordings of offline runs (through the dashboard's recorder) |
//! | [`commands`] | the `simulate` and `compare` commands |
//! | [`sweep`] | the `sweep` command: robustness to delay, jitter, loss, misses; margins |
//! | [`cli`] | the command line as a library function: [`cli::main`] takes the registry of laws |
//! | [`agents`] | the `plant` and `controller` commands (one Zenoh agent each) |
//! | [`demo`] | `demo`: both agents on loopback, metrics and delays |
//! | [`link`] | `link`: a TCP relay that delays, jitters, rate-limits and stalls Zenoh's traffic |

pub mod agents;
pub mod cli;
pub mod commands;
pub mod demo;
pub mod link;
pub mod metrics;
pub mod offline;
pub mod plots;
pub mod recording;
pub mod report;
pub mod scenario;
pub mod sink;
pub mod studies;
pub mod sweep;
