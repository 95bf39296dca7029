//! slidewire's offline side: what a run simulates, the closed loop in-process, the metrics, the
//! paper's studies and their figures. No Zenoh: the networked side (`slidewire-harness`) calls
//! this crate's loop and metrics, so a networked run and an offline run share one
//! implementation of each.
//!
//! | module | what |
//! |---|---|
//! | [`scenario`] | what a run simulates (Section 4 of the paper by default) |
//! | [`load`] | `--scenario`, `--params` and `--delay-trace` files, checked |
//! | [`offline`] | the closed loop in-process |
//! | [`metrics`] | IAE, ECI, AICE (eqs. 89–91), settling time, peaks |
//! | [`studies`] | runs by name: the paper's studies, a run spec, runs in parallel (rayon) |
//! | [`plots`] | `--plots` figures of runs |

pub mod load;
pub mod metrics;
pub mod offline;
pub mod plots;
pub mod scenario;
pub mod studies;
