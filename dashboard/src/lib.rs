//! The slidewire dashboard: every signal of the loop in a Rerun recording.
//!
//! | module | what |
//! |---|---|
//! | [`recorder`] | protocol messages → Rerun entities (the entity list is documented there) |
//! | [`blueprint`] | the default layout and series styles |
//! | [`agent`] | the dashboard agent: Zenoh subscriptions → recorder, flushing, accounting |
//!
//! This is the only crate that uses `rerun`.

pub mod agent;
pub mod blueprint;
pub mod recorder;

pub use agent::{DashboardConfig, DashboardControl, DashboardReport, run_dashboard};
pub use recorder::{Output, Recorder, RobotAccounting};

/// The Rerun application id of every slidewire recording (the recorder's and the blueprint's).
pub const APPLICATION_ID: &str = "slidewire";
