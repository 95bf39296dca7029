//! The slidewire dashboard: every signal of the loop in a Rerun recording.
//!
//! | module | what |
//! |---|---|
//! | [`recorder`] | protocol messages → Rerun entities (the entity list is documented there) |
//! | [`blueprint`] | the default layout and series styles |
//! | [`offline`] | offline runs (`slidewire simulate --rrd`, the Python package) through the same recorder |
//! | [`agent`] | the dashboard agent: Zenoh subscriptions → recorder, flushing, accounting (feature `agent`) |
//!
//! This is the only crate that uses `rerun`.

#[cfg(feature = "agent")]
pub mod agent;
pub mod blueprint;
pub mod offline;
pub mod recorder;

#[cfg(feature = "agent")]
pub use agent::{DashboardConfig, DashboardControl, DashboardReport, run_dashboard};
pub use recorder::{Output, Recorder, RobotAccounting};

/// The Rerun application id of every slidewire recording (the recorder's and the blueprint's).
pub const APPLICATION_ID: &str = "slidewire";
