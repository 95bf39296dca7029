//! Run descriptions → recording properties, a "joined" event, and the arm geometry.
//!
//! Each agent describes its run once ([`RunInfo`]). The recorder writes it as the static
//! properties `/__properties/<r>/<agent>` (`agent`, `protocol_version`, `software_version`;
//! `controller` and `parameters_toml` from the controller; `scenario_json` and the whole
//! `scenario_toml` from the plant), logs
//! an event that the agent joined, and takes the link lengths for drawing the arm from the
//! scenario's `details_json` (`{"arm": {"l1_m": …, "l2_m": …}}`), the actuator limit for the
//! torque views from the scenario, and the sliding surface of the phase planes from the
//! controller's kind and `parameters_toml`. A changed framing (links, limit) re-sends the
//! blueprint.
//!
//! `details_json` comes from the network: it is parsed with `serde_json`, and when it does not
//! parse the arm keeps [`DEFAULT_LINKS_M`](super::DEFAULT_LINKS_M) and `scenario_json` carries
//! the text as a JSON string instead of an object.

use std::collections::BTreeSet;

use serde::Serialize;
use serde_json::Value;
use slidewire_protocol::messages::ScenarioInfo;
use slidewire_protocol::{AgentKind, LoopMode, RunInfo};

use super::{RecordError, Recorder, rerr};

/// The agent's name in entity paths and texts (`plant`, `controller`, `dashboard`).
pub(crate) fn agent_name(kind: AgentKind) -> &'static str {
    match kind {
        AgentKind::Plant => "plant",
        AgentKind::Controller => "controller",
        AgentKind::Dashboard => "dashboard",
    }
}

/// The `scenario_json` property: the scenario's fields in this order, `details` inlined.
#[derive(Serialize)]
struct ScenarioJson<'a> {
    duration_s: f64,
    control_period_s: f64,
    substeps: u32,
    /// `null`: ideal actuator.
    torque_limit_nm: Option<f64>,
    q0_rad: [f64; 2],
    qdot0_rad_s: [f64; 2],
    mode: LoopMode,
    details: &'a Value,
}

impl<'a> ScenarioJson<'a> {
    fn new(s: &ScenarioInfo, details: &'a Value) -> Self {
        Self {
            duration_s: s.duration_s,
            control_period_s: s.control_period_s,
            substeps: s.substeps,
            torque_limit_nm: s.torque_limit_nm,
            q0_rad: s.q0_rad,
            qdot0_rad_s: s.qdot0_rad_s,
            mode: s.mode,
            details,
        }
    }
}

/// A scenario's `details_json` as a JSON value: `null` when empty, the text itself (a JSON
/// string) when it does not parse.
fn details_value(details_json: &str) -> Value {
    if details_json.is_empty() {
        return Value::Null;
    }
    serde_json::from_str(details_json).unwrap_or_else(|_| Value::String(details_json.to_owned()))
}

/// Link lengths from a run description's details (`{"arm": {"l1_m": …, "l2_m": …}}`), m.
fn links_from_details(details: &Value) -> Option<[f64; 2]> {
    Some([details.pointer("/arm/l1_m")?.as_f64()?, details.pointer("/arm/l2_m")?.as_f64()?])
}

/// The agents one robot's recording has described: a description is recorded (its properties
/// and its "joined" event) once per agent instance and run, however often it is answered. The
/// dashboard asks every agent of a robot whenever one of them appears, and on a peer-to-peer
/// bus an answer can come once per route: before, every agent "joined" two or more times.
/// At most [`Introductions::MAX`] are held (then it starts afresh: a forger's flood of made-up
/// instances cannot grow it).
#[derive(Debug, Default)]
pub(super) struct Introductions(BTreeSet<(AgentKind, u64, u64)>);

impl Introductions {
    const MAX: usize = 256;

    /// Whether `info` describes an agent instance and run not described before.
    fn first(&mut self, info: &RunInfo) -> bool {
        if self.0.len() >= Self::MAX {
            self.0.clear();
        }
        self.0.insert((info.agent, info.instance_id, info.run_id))
    }
}

impl Recorder {
    /// A run description: static recording properties, and the arm geometry for drawing; an
    /// agent instance's repeated description of the same run is recorded once.
    pub fn run_info(&mut self, info: &RunInfo) -> Result<(), RecordError> {
        let robot = info.robot.as_str();
        let agent = agent_name(info.agent);
        let details = info.scenario.as_ref().map(|s| details_value(&s.details_json));
        let law = info.controller.as_ref().map(|c| self.laws.get(c).map_err(|e| e.to_string()));
        let log = self.robot(robot)?;
        if !log.introductions.first(info) {
            return Ok(());
        }
        if let Some(links) = details.as_ref().and_then(links_from_details) {
            log.links_m = links;
        }
        if let Some(s) = &info.scenario {
            log.torque_limit_nm = s.torque_limit_nm.filter(|l| l.is_finite() && *l > 0.0);
            // The run's length (what the recording's accounting expects of the plant's
            // streams); only the plant's description says what it runs.
            if info.agent == slidewire_protocol::AgentKind::Plant && s.control_period_s > 0.0 {
                let n = (s.duration_s / s.control_period_s).round();
                log.accounting.run_samples = (n.is_finite() && n >= 1.0).then_some(n as u64);
            }
        }
        let surface = law.map(|l| log.phase.set_controller(l, &info.parameters_toml));
        let mut values = rerun::AnyValues::default()
            .with_component::<rerun::components::Text>("agent", [agent])
            .with_component::<rerun::components::Text>(
                "protocol_version",
                [info.protocol_version.to_string()],
            )
            .with_component::<rerun::components::Text>(
                "software_version",
                [info.software_version.clone()],
            )
            .with_component::<rerun::components::Text>(
                "instance_id",
                [slidewire_protocol::id_hex(info.instance_id)],
            );
        if info.run_id != 0 {
            values = values.with_component::<rerun::components::Text>(
                "run_id",
                [slidewire_protocol::id_hex(info.run_id)],
            );
        }
        if let Some(c) = &info.controller {
            values = values
                .with_component::<rerun::components::Text>("controller", [c.clone()])
                .with_component::<rerun::components::Text>(
                "parameters_toml",
                [info.parameters_toml.clone()],
            );
        }
        if let (Some(s), Some(details)) = (&info.scenario, &details) {
            let scenario = serde_json::to_string(&ScenarioJson::new(s, details)).map_err(rerr)?;
            values = values.with_component::<rerun::components::Text>("scenario_json", [scenario]);
        }
        if let Some(s) = info.scenario.as_ref().filter(|s| !s.scenario_toml.is_empty()) {
            // The whole scenario file, as the controller read it (bounded by the plausibility
            // check of run descriptions).
            values = values.with_component::<rerun::components::Text>(
                "scenario_toml",
                [s.scenario_toml.clone()],
            );
        }
        self.rec.send_property(format!("{robot}/{agent}"), &values).map_err(rerr)?;
        self.send_layout()?;
        if let Some(Err(e)) = surface {
            let text = format!("no sliding surface in the phase planes: {e}");
            self.event(robot, None, "WARN", &text)?;
        }
        let text = match (&info.controller, &info.scenario) {
            (Some(c), _) => {
                format!("{agent} joined: controller {c}, protocol v{}", info.protocol_version)
            }
            (None, Some(s)) => format!(
                "{agent} joined: {:?} loop, {} s at {} s, actuator limit {:?} N·m, protocol v{}",
                s.mode, s.duration_s, s.control_period_s, s.torque_limit_nm, info.protocol_version
            ),
            _ => format!("{agent} joined, protocol v{}", info.protocol_version),
        };
        self.event(robot, None, "INFO", &text)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn links(details_json: &str) -> Option<[f64; 2]> {
        links_from_details(&details_value(details_json))
    }

    fn scenario(details_json: &str) -> ScenarioInfo {
        ScenarioInfo {
            duration_s: 10.0,
            control_period_s: 0.001,
            substeps: 4,
            torque_limit_nm: Some(50.0),
            q0_rad: [0.5, -0.25],
            qdot0_rad_s: [0.0, 0.0],
            mode: LoopMode::RealTime,
            details_json: details_json.to_owned(),
            scenario_toml: String::new(),
        }
    }

    fn scenario_json(s: &ScenarioInfo) -> String {
        let details = details_value(&s.details_json);
        serde_json::to_string(&ScenarioJson::new(s, &details)).unwrap()
    }

    #[test]
    fn an_agent_described_twice_is_introduced_once_per_run() {
        let plant = RunInfo {
            agent: AgentKind::Plant,
            robot: "arm1".into(),
            instance_id: 0xaa,
            run_id: 0x11,
            protocol_version: slidewire_protocol::PROTOCOL_VERSION,
            software_version: String::new(),
            controller: None,
            parameters_toml: String::new(),
            scenario: Some(scenario("")),
            started_time_ns: 1,
        };
        let mut seen = Introductions::default();
        assert!(seen.first(&plant));
        assert!(!seen.first(&plant), "the same answer again (another route, another query)");
        let controller =
            RunInfo { agent: AgentKind::Controller, instance_id: 0xbb, ..plant.clone() };
        assert!(seen.first(&controller));
        assert!(seen.first(&RunInfo { instance_id: 0xcc, ..controller.clone() }), "a standby");
        assert!(seen.first(&RunInfo { run_id: 0x12, ..plant.clone() }), "the plant's next run");
        for i in 0..Introductions::MAX as u64 {
            seen.first(&RunInfo { instance_id: 1000 + i, ..controller.clone() });
        }
        assert!(seen.0.len() <= Introductions::MAX);
    }

    #[test]
    fn link_lengths_are_read_from_details() {
        let d = r#"{"arm":{"l1_m":1.5,"l2_m":0.25,"m1_kg":0.5},"disturbance":"paper"}"#;
        assert_eq!(links(d), Some([1.5, 0.25]));
        assert_eq!(links(r#"{"arm": {"l2_m": 2, "l1_m": 1}}"#), Some([1.0, 2.0]));
        assert_eq!(links("{}"), None);
        assert_eq!(links(""), None);
        assert_eq!(links(r#"{"arm":{"l1_m":"1.5","l2_m":0.25}}"#), None);
    }

    #[test]
    fn malformed_details_give_no_link_lengths() {
        for d in [
            "{",
            r#"{"arm":{"l1_m":1.5,"l2_m":"#,
            r#"{"arm":{"l1_m":1.5,"l2_m":0.25}"#,
            "\"l1_m\":",
            "not json at all",
            "\u{0}\u{ffff}",
            r#"{"arm":{"l1_m":1e999,"l2_m":1}}"#,
        ] {
            assert_eq!(links(d), None, "{d:?}");
            assert_eq!(details_value(d), Value::String(d.to_owned()), "{d:?}");
        }
    }

    #[test]
    fn scenario_json_keeps_its_fields_and_inlines_the_details() {
        let d = r#"{"arm":{"l1_m":1.5,"l2_m":0.25},"disturbance":"paper"}"#;
        assert_eq!(
            scenario_json(&scenario(d)),
            r#"{"duration_s":10.0,"control_period_s":0.001,"substeps":4,"torque_limit_nm":50.0,"q0_rad":[0.5,-0.25],"qdot0_rad_s":[0.0,0.0],"mode":"RealTime","details":{"arm":{"l1_m":1.5,"l2_m":0.25},"disturbance":"paper"}}"#
        );
        let ideal = ScenarioInfo { torque_limit_nm: None, ..scenario("") };
        let v: Value = serde_json::from_str(&scenario_json(&ideal)).unwrap();
        assert_eq!((&v["torque_limit_nm"], &v["details"]), (&Value::Null, &Value::Null));
        let v: Value = serde_json::from_str(&scenario_json(&scenario("{oops"))).unwrap();
        assert_eq!(v["details"], "{oops");
    }
}
