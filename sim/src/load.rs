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
    Ok(scenario)
}

/// Reads and checks a `--delay-trace` file.
pub fn load_delay_trace(path: &Path) -> anyhow::Result<Arc<DelayTrace>> {
    let text = std::fs::read_to_string(path)
        .with_context(|| format!("reading --delay-trace {}", path.display()))?;
    let trace = DelayTrace::parse_csv(&text)
        .map_err(|e| anyhow::anyhow!("--delay-trace {}: {e}", path.display()))?;
    Ok(Arc::new(trace))
}
