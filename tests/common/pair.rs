//! Plant and controller agents of one test process on loopback: a fresh robot per test, the
//! configurations the in-process tests share, and one bounded run of the pair.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::time::Duration;

use slidewire::harness::pair::{PairOutcome, agent_configs, run_pair};
use slidewire::sim::scenario::Scenario;
use slidewire_controller::agent::ControllerAgentConfig;
use slidewire_controller::{ControllerKind, ParamSet};
use slidewire_plant::agent::PlantAgentConfig;
use slidewire_protocol::{Keys, LoopMode};

static NEXT_ROBOT: AtomicU64 = AtomicU64::new(0);

/// A fresh robot id per test, so concurrent tests never hear each other.
pub fn keys(tag: &str) -> Keys {
    let n = NEXT_ROBOT.fetch_add(1, Ordering::Relaxed);
    Keys::new("slidewire-test", &format!("{tag}-{}-{n}", std::process::id())).unwrap()
}

/// The agents' configurations for `kind` on `scenario`, with the plant recording every sample
/// and start-up waits long enough for a loaded machine.
pub fn configs(
    tag: &str,
    kind: ControllerKind,
    scenario: &Scenario,
    mode: LoopMode,
) -> (PlantAgentConfig, ControllerAgentConfig) {
    let (mut plant, mut controller) =
        agent_configs(scenario, &keys(tag), kind.law(), ParamSet::defaults(), mode);
    plant.wait_for_controller = Duration::from_secs(20);
    plant.record = true;
    plant.lockstep_timeout = Duration::from_secs(5);
    controller.wait_for_plant = Duration::from_secs(20);
    (plant, controller)
}

/// Runs the pair to the end of the plant's run (120 s at most).
pub async fn pair(plant: PlantAgentConfig, controller: ControllerAgentConfig) -> PairOutcome {
    tokio::time::timeout(
        Duration::from_secs(120),
        run_pair(plant, controller, Arc::new(AtomicBool::new(false))),
    )
    .await
    .expect("networked run timed out")
    .unwrap()
}
