//! The robustness study of `slidewire sweep`, as a library. Every controller of the paper on the paper's
//! scenario, in lockstep, with the command path perturbed (constant delay, jitter, loss,
//! deadline misses, or a replayed delay trace), judged by one criterion, and the margins of
//! each controller found by bisection.
//!
//! | file | what |
//! |---|---|
//! | [`run`] | [`SweepOptions`] → [`run_sweep`]: the grid, then the margins; [`SweepReport`] |
//! | [`criterion`] | *bounded tracking*: the bound, the window, divergence, the verdict |
//! | [`cell`] | one run: a perturbation and a seed |
//! | [`grid`] | the command line's lists and the cells they span |
//! | [`bisect`] | the largest value at which a predicate holds, and its monotonicity check |
//! | [`margins`] | delay margin, jitter margin, miss tolerance |
//! | [`progress`] | progress on stderr |
//! | [`realtime_run`] | the runner of real cells (feature `realtime`: Zenoh agents and the link) |
//! | [`table`] | the printed tables |
//! | [`report`] | the `--json` report's types: the one schema of every command's output |
//! | [`figures`] | `--plots` |
//! | [`realtime`] | `--realtime`: cells run for real through the link emulator, beside lockstep (the runner needs the `realtime` feature) |
//!
//! Cells run in parallel (rayon's pool, [`slidewire_sim::studies::par_map`]), each exactly
//! repeatable for its seed: the command path is the lockstep plant's own ([`CommandPath`]).
//!
//! The crate has no Zenoh unless its `realtime` feature is on.
//!
//! [`CommandPath`]: slidewire_sim::offline::CommandPath

pub mod bisect;
pub mod cell;
pub mod criterion;
pub mod figures;
pub mod grid;
pub mod margins;
pub mod progress;
pub mod realtime;
#[cfg(feature = "realtime")]
pub mod realtime_run;
pub mod report;
pub mod run;
pub mod table;

pub use run::{DEFAULT_SEEDS, Limits, SweepOptions, SweepReport, SweepRun, run_sweep};
