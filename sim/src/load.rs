//! The files a user hands a command: `--scenario`, `--params` and `--delay-trace`, read and
//! checked, each error naming the flag and the file.

use std::path::Path;
use std::sync::Arc;

use anyhow::Context as _;
use slidewire_controller::{ParamSet, Registry};
use slidewire_protocol::inject::DelayTrace;

use crate::scenario::Scenario;

/// Loads the parameter file against the registered laws, or every law's own defaults.
pub fn load_params(path: Option<&Path>, laws: &Registry) -> anyhow::Result<ParamSet> {
    match path {
        None => Ok(ParamSet::defaults()),
        Some(p) => ParamSet::from_toml_file(p, laws)
            .with_context(|| format!("loading --params {}", p.display())),
    }
}

/// The scenario of `--scenario FILE` (default: the paper's) with `--duration` over it, checked
/// field by field.
pub fn load_scenario(path: Option<&Path>, duration_s: Option<f64>) -> anyhow::Result<Scenario> {
    let mut scenario = match path {
        None => Scenario::paper(),
        Some(p) => Scenario::from_toml_file(p)
            .with_context(|| format!("loading --scenario {}", p.display()))?,
    };
    if let Some(d) = duration_s {
        scenario = scenario.with_duration(d);
        scenario.validate().context("check --duration")?;
    }
    check_wire_bounds(&scenario).with_context(|| match path {
        Some(p) => format!("loading --scenario {}", p.display()),
        None => "check --duration".to_owned(),
    })?;
    Ok(scenario)
}

/// The bounds every agent holds a plant's run description to (PROTOCOL.md, "Limits": a period
/// of 10 µs to 1 s, at most 10 000 sub-steps, …): a scenario the plant agent would refuse to
/// describe, and a controller to run, is refused offline too, so that `scenario`, `simulate` and
/// `plant` agree on what runs (`simulate` ran a 5 µs period that `plant` refused).
pub fn check_wire_bounds(s: &Scenario) -> anyhow::Result<()> {
    let info = slidewire_protocol::ScenarioInfo {
        duration_s: s.duration_s,
        control_period_s: s.plant.control_period_s,
        substeps: s.plant.substeps,
        torque_limit_nm: s.plant.torque_limit_nm,
        q0_rad: s.plant.q0_rad,
        qdot0_rad_s: s.plant.qdot0_rad_s,
        mode: slidewire_protocol::LoopMode::Lockstep,
        details_json: String::new(),
        scenario_toml: s.to_toml_string(),
    };
    slidewire_protocol::plausible::check_scenario(&info)
        .map_err(|e| anyhow::anyhow!("{e}: no plant agent runs this scenario"))
}

/// Reads and checks a `--delay-trace` file.
pub fn load_delay_trace(path: &Path) -> anyhow::Result<Arc<DelayTrace>> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("reading --delay-trace {}", path.display()))?;
    let trace = DelayTrace::parse_csv(&text)
        .map_err(|e| anyhow::anyhow!("--delay-trace {}: {e}", path.display()))?;
    Ok(Arc::new(trace))
}
