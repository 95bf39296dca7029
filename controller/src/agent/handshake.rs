//! Start-up: the controller's run description, and the wait for the plant (its run
//! description tells the period, the loop mode and the actuator limit).

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use slidewire_protocol::plausible::check_run_info;
use slidewire_protocol::session::{StartupWait, fetch_run_info};
use slidewire_protocol::{AgentKind, RunInfo, ScenarioInfo};
use tracing::warn;
use zenoh::Wait as _;
use zenoh::sample::SampleKind;

use super::{ControllerAgentConfig, ControllerAgentError, zerr};

/// The plant's current run: its id and scenario.
#[derive(Clone, Debug)]
pub(super) struct PlantRun {
    pub(super) run_id: u64,
    pub(super) scenario: ScenarioInfo,
}

/// Asks the plant for its run description once; `None` if no plausible one came back.
pub(super) fn fetch_plant_run(
    session: &zenoh::Session,
    config: &ControllerAgentConfig,
) -> Result<Option<PlantRun>, ControllerAgentError> {
    let replies = fetch_run_info(
        session,
        &config.keys.info(AgentKind::Plant),
        Duration::from_millis(500),
        config.auth.as_ref(),
    )
    .map_err(ControllerAgentError::Zenoh)?;
    let robot = config.keys.robot();
    for reply in replies {
        match reply.map(|info| (check_run_info(&info, robot, AgentKind::Plant), info)) {
            Ok((Ok(()), RunInfo { scenario: Some(scenario), run_id, .. })) => {
                return Ok(Some(PlantRun { run_id, scenario }));
            }
            Ok((Ok(()), _)) => {}
            Ok((Err(e), _)) => warn!(robot, "ignoring an implausible plant run description: {e}"),
            Err(e) => warn!(robot, "the plant's run description is unreadable: {e}"),
        }
    }
    Ok(None)
}

/// Waits for the plant's run description.
pub(super) fn wait_for_plant(
    session: &zenoh::Session,
    config: &ControllerAgentConfig,
    stop: &AtomicBool,
) -> Result<Option<PlantRun>, ControllerAgentError> {
    let deadline = Instant::now() + config.wait_for_plant;
    let mut wait = StartupWait::new("controller", config.keys.robot());
    while Instant::now() < deadline && !stop.load(Ordering::Relaxed) {
        if let Some(run) = fetch_plant_run(session, config)? {
            return Ok(Some(run));
        }
        wait.report(session, &[missing_plant(session, config)]);
        // fetch_run_info returns at once when nobody answers: pace the retries.
        std::thread::sleep(Duration::from_millis(50));
    }
    Ok(None)
}

/// The plant this controller waits for, and the plants of other robots it does see (a wrong
/// `--robot` shows as one of those).
pub(super) fn missing_plant(session: &zenoh::Session, config: &ControllerAgentConfig) -> String {
    let keys = &config.keys;
    let others: Vec<String> =
        plants_seen(session, keys.prefix()).into_iter().filter(|r| r != keys.robot()).collect();
    let seen = if others.is_empty() {
        String::new()
    } else {
        format!("; plants of other robots answer: {}", others.join(", "))
    };
    format!(
        "the plant of robot `{}` (its run description at `{}`){seen}",
        keys.robot(),
        keys.info(AgentKind::Plant)
    )
}

/// The robots whose plant's liveliness token this session sees (asked once, 200 ms at most).
fn plants_seen(session: &zenoh::Session, prefix: &str) -> Vec<String> {
    let Ok(replies) = session
        .liveliness()
        .get(format!("{prefix}/*/alive/plant"))
        .timeout(Duration::from_millis(200))
        .wait()
    else {
        return Vec::new();
    };
    let mut robots = Vec::new();
    while let Ok(Some(reply)) = replies.recv_timeout(Duration::from_millis(250)) {
        if let Ok(sample) = reply.result()
            && let Some(robot) = sample
                .key_expr()
                .as_str()
                .strip_prefix(prefix)
                .and_then(|k| k.strip_prefix('/'))
                .and_then(|k| k.strip_suffix("/alive/plant"))
            && slidewire_protocol::keys::validate_robot(robot).is_ok()
        {
            robots.push(robot.to_owned());
        }
    }
    robots.sort();
    robots.dedup();
    robots
}

/// Waits (as long as for the plant) for a dashboard's liveliness token, so that it records the
/// controller's telemetry from the first sample. Returns `false` when stopped meanwhile.
pub(super) fn wait_for_dashboard(
    session: &zenoh::Session,
    config: &ControllerAgentConfig,
    stop: &AtomicBool,
) -> Result<bool, ControllerAgentError> {
    let keys = &config.keys;
    let dashboards = session
        .liveliness()
        .declare_subscriber(slidewire_protocol::keys::dashboard_alive(keys.prefix(), "*"))
        .history(true)
        .wait()
        .map_err(zerr)?;
    let deadline = Instant::now() + config.wait_for_plant;
    let mut wait = StartupWait::new("controller", keys.robot());
    let missing = [format!(
        "a dashboard (its token on `{}`)",
        slidewire_protocol::keys::dashboard_alive(keys.prefix(), "*")
    )];
    loop {
        match dashboards.recv_timeout(Duration::from_millis(50)) {
            Ok(Some(s)) if s.kind() == SampleKind::Put => return Ok(true),
            _ if stop.load(Ordering::Relaxed) => return Ok(false),
            _ if Instant::now() >= deadline => {
                warn!(
                    robot = keys.robot(),
                    "no dashboard appeared within {:?}; running without one. {}",
                    config.wait_for_plant,
                    StartupWait::diagnosis(session)
                );
                return Ok(true);
            }
            _ => wait.report(session, &missing),
        }
    }
}

/// The plant subscribes to commands before it answers queries: waits (5 s at most) until that
/// subscription has reached us, so the first command is not lost.
pub(super) fn wait_for_command_subscriber(
    cmd_pub: &zenoh::pubsub::Publisher<'static>,
) -> Result<(), ControllerAgentError> {
    let deadline = Instant::now() + Duration::from_secs(5);
    while !cmd_pub.matching_status().wait().map_err(zerr)?.matching() && Instant::now() < deadline {
        std::thread::sleep(Duration::from_millis(2));
    }
    Ok(())
}
