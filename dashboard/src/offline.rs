//! Rerun recordings of offline runs, through the dashboard's own recorder: each sample is turned
//! into the messages the agents would have sent, so a networked recording and an offline one
//! have the same entities and meaning.

use std::path::Path;

use crate::{Output, Recorder};
use anyhow::Context as _;
use slidewire_controller::{ParamSet, Reference, Registry};
use slidewire_protocol::messages::ScenarioInfo;
use slidewire_protocol::{
    AgentKind, ControllerTelemetry, EndReason, LoopMode, PROTOCOL_VERSION, PlantTelemetry,
    RejectCounts, RunEnd, RunInfo, Signal, StateSample, WatchdogState,
};

use slidewire_sim::offline::LoopSample;
use slidewire_sim::scenario::Scenario;
use slidewire_sim::studies::RunResult;

/// The run id and controller id of an offline run's messages (no plant or controller process
/// drew one: any fixed non-zero value will do).
pub const OFFLINE_ID: u64 = 1;

/// The run description a plant of `scenario` would publish, for robot `robot`.
pub fn plant_info(
    robot: &str,
    scenario: &Scenario,
    saturation_nm: Option<f64>,
    mode: LoopMode,
) -> RunInfo {
    RunInfo {
        protocol_version: PROTOCOL_VERSION,
        robot: robot.to_owned(),
        agent: AgentKind::Plant,
        run_id: OFFLINE_ID,
        instance_id: OFFLINE_ID,
        scenario: Some(ScenarioInfo {
            duration_s: scenario.duration_s,
            control_period_s: scenario.plant.control_period_s,
            substeps: scenario.plant.substeps,
            torque_limit_nm: saturation_nm,
            q0_rad: scenario.plant.q0_rad,
            qdot0_rad_s: scenario.plant.qdot0_rad_s,
            mode,
            details_json: scenario_details(scenario),
            scenario_toml: scenario.clone().with_saturation(saturation_nm).to_toml_string(),
        }),
        controller: None,
        parameters_toml: String::new(),
        started_time_ns: 0,
        software_version: env!("CARGO_PKG_VERSION").to_owned(),
    }
}

/// The free-form part of the scenario the plant describes (`details_json`).
pub fn scenario_details(scenario: &Scenario) -> String {
    serde_json::json!({
        "arm": scenario.plant.arm,
        "nominal": scenario.nominal,
        "disturbance": scenario.plant.disturbance,
        "reference": match &scenario.reference {
            // The rows are in `scenario_toml`; the summary says how many.
            Reference::Csv(table) => serde_json::json!({"kind": "csv", "rows": table.rows()}),
            other => serde_json::to_value(other).unwrap_or_default(),
        },
        "safe_torque": scenario.safe_torque,
    })
    .to_string()
}

/// The messages of one offline sample, as the agents would publish them.
pub fn sample_messages(
    robot: &str,
    s: &LoopSample,
    prev_applied: [f64; 2],
    signal_names: &[String],
) -> (StateSample, ControllerTelemetry, PlantTelemetry) {
    let c = &s.control;
    let state = StateSample {
        robot: robot.to_owned(),
        run_id: OFFLINE_ID,
        k: s.k,
        t_s: s.t_s,
        q_rad: s.x.q.into(),
        qdot_rad_s: s.x.qdot.into(),
        tau_applied_prev_nm: prev_applied,
        bound_controller: OFFLINE_ID,
        send_time_ns: 0,
    };
    let controller = ControllerTelemetry {
        robot: robot.to_owned(),
        run_id: OFFLINE_ID,
        controller_id: OFFLINE_ID,
        k: s.k,
        t_s: s.t_s,
        q_ref_rad: s.reference.q.into(),
        qdot_ref_rad_s: s.reference.qdot.into(),
        e_rad: c.e.into(),
        edot_rad_s: c.edot.into(),
        s: c.s.into(),
        eta: c.eta,
        b_hat: c.b_hat,
        zeta: c.zeta.map(Into::into),
        tau_sa_nm: c.tau_sa_nm.into(),
        delta_u_nm: c.delta_u_nm.map(Into::into),
        tau_cmd_nm: c.tau_nm.into(),
        compute_time_ns: 0,
        states_missed: 0,
        states_rejected: 0,
        state_queue_drops: 0,
        signals: signal_names
            .iter()
            .zip(c.signals.as_slice())
            .map(|(name, &value)| Signal { name: name.clone(), value })
            .collect(),
    };
    let plant = PlantTelemetry {
        robot: robot.to_owned(),
        run_id: OFFLINE_ID,
        k: s.k,
        t_s: s.t_s,
        tau_cmd_nm: s.tau_cmd_nm.into(),
        tau_applied_nm: s.tau_applied_nm.into(),
        // What the command path delivered (a jittered, lossy or replayed cell is not `k − d`).
        command_from_k: s.command_from_k,
        watchdog: WatchdogState::Ok,
        rtt_us: None,
        one_way_state_us: None,
        one_way_cmd_us: None,
        clock_offset_us: None,
        period_lateness_us: None,
        deadline_misses: 0,
        late_commands: 0,
        timeouts: 0,
        watchdog_trips: 0,
        rejected: RejectCounts::default(),
        bound_controller: OFFLINE_ID,
        commands_missed: 0,
        command_queue_drops: 0,
        rtt_summary: None,
    };
    (state, controller, plant)
}

/// Writes `runs` (with their traces) into one `.rrd`, one robot entity tree per run name.
pub fn write_offline_rrd(
    path: &Path,
    runs: &[RunResult],
    scenario: &Scenario,
    params: &ParamSet,
    laws: &Registry,
) -> anyhow::Result<()> {
    let mut recorder =
        Recorder::create(&Output::File(path.to_owned()), "slidewire offline runs", false)
            .with_context(|| format!("creating --rrd {}", path.display()))?
            .with_laws(laws.clone());
    for run in runs {
        let robot = run.report.name.as_str();
        let described = plant_info(robot, scenario, run.report.saturation, LoopMode::Lockstep);
        let run_samples = described.scenario.as_ref().map(ScenarioInfo::samples);
        recorder.run_info(&described)?;
        recorder.run_info(&RunInfo {
            agent: AgentKind::Controller,
            scenario: None,
            controller: Some(run.report.controller.name().to_owned()),
            parameters_toml: params.effective_toml(&run.report.controller)?,
            ..plant_info(robot, scenario, None, LoopMode::Lockstep)
        })?;
        let mut prev = [0.0; 2];
        for s in &run.trace {
            let (state, controller, plant) =
                sample_messages(robot, s, prev, &run.report.signal_names);
            recorder.state(&state, None)?;
            recorder.controller_telemetry(&controller, None)?;
            recorder.plant_telemetry(&plant, None)?;
            prev = s.tau_applied_nm.into();
        }
        // Where the run ended: a run that diverged stopped short of the scenario.
        let samples = run.trace.len() as u64;
        recorder.run_end(&RunEnd {
            robot: robot.to_owned(),
            run_id: OFFLINE_ID,
            states: samples,
            samples,
            reason: if Some(samples) == run_samples {
                EndReason::Completed
            } else {
                EndReason::Failed
            },
        })?;
        recorder.flush()?;
    }
    recorder.finish("offline runs\n")?;
    Ok(())
}
