//! Start-up: the run description the plant serves, its liveliness token, and the wait for a
//! controller (and optionally a dashboard) before the first state is published.

use std::sync::atomic::{AtomicBool, Ordering};
use std::time::{Duration, Instant};

use slidewire_protocol::messages::ScenarioInfo;
use slidewire_protocol::session::{StartupWait, declare_info_queryable, now_unix_ns};
use slidewire_protocol::{AgentKind, PROTOCOL_VERSION, RunInfo};
use zenoh::Wait as _;
use zenoh::sample::SampleKind;

use super::{PlantAgentConfig, PlantAgentError, zerr};

pub(super) fn run_info(config: &PlantAgentConfig, run_id: u64) -> RunInfo {
    RunInfo {
        protocol_version: PROTOCOL_VERSION,
        robot: config.keys.robot().to_owned(),
        agent: AgentKind::Plant,
        run_id,
        instance_id: run_id,
        scenario: Some(ScenarioInfo {
            duration_s: config.samples as f64 * config.plant.control_period_s,
            control_period_s: config.plant.control_period_s,
            substeps: config.plant.substeps,
            torque_limit_nm: config.plant.torque_limit_nm,
            q0_rad: config.plant.q0_rad,
            qdot0_rad_s: config.plant.qdot0_rad_s,
            mode: config.mode,
            details_json: config.details_json.clone(),
            scenario_toml: config.scenario_toml.clone(),
        }),
        controller: None,
        parameters_toml: String::new(),
        started_time_ns: now_unix_ns(),
        software_version: env!("CARGO_PKG_VERSION").to_owned(),
    }
}

/// Waits until a controller's liveliness token is visible and our state publisher has a
/// matching subscriber (so state 0 is not lost).
pub(super) fn wait_for_controller(
    session: &zenoh::Session,
    config: &PlantAgentConfig,
    state_matching: &dyn Fn() -> bool,
    stop: &AtomicBool,
) -> Result<bool, PlantAgentError> {
    let deadline = Instant::now() + config.wait_for_controller;
    let alive = session
        .liveliness()
        .declare_subscriber(config.keys.alive_controllers())
        .history(true)
        .wait()
        .map_err(zerr)?;
    let dashboards = session
        .liveliness()
        .declare_subscriber(slidewire_protocol::keys::dashboard_alive(config.keys.prefix(), "*"))
        .history(true)
        .wait()
        .map_err(zerr)?;
    // Every controller token seen and not gone since (a primary and a standby: two).
    let mut controllers = std::collections::BTreeSet::new();
    let mut track = |s: zenoh::sample::Sample| {
        let id = slidewire_protocol::keys::controller_id_of(s.key_expr().as_str());
        if let Some(id) = id {
            if s.kind() == SampleKind::Put {
                controllers.insert(id);
            } else {
                controllers.remove(&id);
            }
        }
        !controllers.is_empty()
    };
    let mut controller_alive = false;
    let mut dashboard_alive = !config.wait_for_dashboard;
    let mut wait = StartupWait::new("plant", config.keys.robot());
    loop {
        while let Ok(Some(s)) = alive.try_recv() {
            controller_alive = track(s);
        }
        while let Ok(Some(s)) = dashboards.try_recv() {
            dashboard_alive |= s.kind() == SampleKind::Put;
        }
        let matching = state_matching();
        if controller_alive && dashboard_alive && matching {
            return Ok(true);
        }
        let now = Instant::now();
        if now >= deadline || stop.load(Ordering::Relaxed) {
            return Ok(false);
        }
        let mut missing = Vec::new();
        if !controller_alive {
            missing
                .push(format!("a controller (its token on `{}`)", config.keys.alive_controllers()));
        } else if !matching {
            missing.push(format!("the controller's subscription to `{}`", config.keys.state()));
        }
        if !dashboard_alive {
            missing.push(format!(
                "a dashboard (its token on `{}`)",
                slidewire_protocol::keys::dashboard_alive(config.keys.prefix(), "*")
            ));
        }
        wait.report(session, &missing);
        // Wake on the controller's liveliness, or re-check every 20 ms.
        if let Ok(Some(s)) = alive.recv_timeout((deadline - now).min(Duration::from_millis(20))) {
            controller_alive = track(s);
        }
    }
}

/// The plant's liveliness token and run-description queryable, declared once its command
/// subscription exists (a controller that sees them can send commands right away).
pub(super) fn announce(
    session: &zenoh::Session,
    config: &PlantAgentConfig,
    run_id: u64,
) -> Result<(zenoh::liveliness::LivelinessToken, zenoh::query::Queryable<()>), PlantAgentError> {
    let keys = &config.keys;
    // The description first: a controller that sees the token and asks gets this run's.
    let info = declare_info_queryable(
        session,
        keys.info(AgentKind::Plant),
        &run_info(config, run_id),
        config.auth.as_ref(),
    )
    .map_err(PlantAgentError::Zenoh)?;
    let token = session.liveliness().declare_token(keys.alive_plant()).wait().map_err(zerr)?;
    Ok((token, info))
}
