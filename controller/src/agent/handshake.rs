//! Start-up: the controller's run description, and the wait for the plant (its run
//! description tells the period, the loop mode and the actuator limit).

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use slidewire_protocol::session::fetch_run_info;
use slidewire_protocol::{AgentKind, RunInfo, ScenarioInfo};
use tracing::{info, warn};

use super::{ControllerAgentConfig, ControllerAgentError};

/// Waits for the plant's run description.
pub(super) fn wait_for_plant(
    session: &zenoh::Session,
    config: &ControllerAgentConfig,
    stop: &AtomicBool,
) -> Result<Option<ScenarioInfo>, ControllerAgentError> {
    let deadline = Instant::now() + config.wait_for_plant;
    let mut logged = false;
    while Instant::now() < deadline && !stop.load(Ordering::Relaxed) {
        let replies = fetch_run_info(
            session,
            &config.keys.info(AgentKind::Plant),
            Duration::from_millis(500),
        )
        .map_err(ControllerAgentError::Zenoh)?;
        for reply in replies {
            match reply {
                Ok(RunInfo { scenario: Some(s), .. }) => return Ok(Some(s)),
                Ok(_) => {}
                Err(e) => warn!(
                    robot = config.keys.robot(),
                    "the plant's run description is unreadable: {e}"
                ),
            }
        }
        if !logged {
            info!(robot = config.keys.robot(), "waiting for the plant");
            logged = true;
        }
        // fetch_run_info returns at once when nobody answers: pace the retries.
        std::thread::sleep(Duration::from_millis(50));
    }
    Ok(None)
}
