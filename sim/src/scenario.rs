//! A scenario: what one run simulates. The type and its TOML file live in the controller
//! crate ([`slidewire_controller::scenario`]) because a controller agent on another host reads
//! the plant's scenario from the wire and builds its law and reference from it.

pub use slidewire_controller::scenario::{
    MAX_DURATION_S, PAPER_DURATION_S, PAPER_SETTLING_TOLERANCE_RAD, Scenario, ScenarioError,
};
