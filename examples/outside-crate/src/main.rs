//! A law from a crate of its own, outside the workspace: PD with no model at all, `-c pd`.

use serde::{Deserialize, Serialize};
use slidewire_controller::{
    ControlOutput, Controller, JointState, LawEntry, LawParams, ReferenceSample, Registry,
};
use slidewire_plant::Vec2;

#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
struct PdParams {
    kp: f64,
    kd: f64,
}

impl Default for PdParams {
    fn default() -> Self {
        Self { kp: 900.0, kd: 120.0 }
    }
}

impl LawParams for PdParams {}

struct Pd(PdParams);

impl Controller for Pd {
    fn name(&self) -> &str {
        "pd"
    }
    fn step(&mut self, x: &JointState, r: &ReferenceSample, _dt_s: f64) -> ControlOutput {
        let (e, edot) = (x.q - r.q, x.qdot - r.qdot);
        let tau: Vec2 = -e * self.0.kp - edot * self.0.kd;
        ControlOutput::new(tau, e, edot, e, 0.0)
    }
    fn reset(&mut self) {}
    fn signal_names(&self) -> Vec<String> {
        Vec::new()
    }
}

fn main() -> std::process::ExitCode {
    let mut laws = Registry::paper();
    laws.register(LawEntry::new("pd", "PD, no model", |p, _| Ok(Pd(p))));
    slidewire::cli::main(laws)
}
