//! The `--json` report and the printed tables.
//!
//! JSON schema (later tooling relies on it; fields are only ever added):
//!
//! ```text
//! {"scenario": {...},
//!  "runs": [{"name": "anfsmc", "controller": "anfsmc", "saturation": null | 50.0,
//!            "iae": [j1, j2], "eci": [j1, j2], "aice": [j1, j2],
//!            "settling_time": [j1 | null, j2 | null], "max_abs_tau": [j1, j2],
//!            "final_b_hat": [b0, b1, b2] | null, "final_zeta": [z1, z2] | null,
//!            "max_abs_e_after_1s": [..], "max_abs_e_after_2s": [..], "settling_tolerance_rad": ..,
//!            "samples": N, "delay_samples": d,
//!            "fixed_time_bounds": {"t_r_s", "t_s_s", "t_max_s", "t_as_s"} | null}],
//!  "network": {...}   (networked runs only)}
//! ```

use std::fmt::Write as _;
use std::path::Path;

use serde::Serialize;
use slidewire_controller::ControllerParams;

use crate::scenario::Scenario;
use crate::studies::RunReport;

/// The scenario block of the report: the scenario and the effective controller parameters.
#[derive(Clone, Debug, Serialize)]
pub struct ScenarioReport {
    /// The scenario (without per-run saturation).
    #[serde(flatten)]
    pub scenario: Scenario,
    /// Number of control samples.
    pub samples: u64,
    /// Every controller's effective parameters.
    pub parameters: ControllerParams,
}

/// A whole report.
#[derive(Clone, Debug, Serialize)]
pub struct Report<N: Serialize = ()> {
    /// What was run.
    pub scenario: ScenarioReport,
    /// One entry per run.
    pub runs: Vec<RunReport>,
    /// Network figures of a networked run.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub network: Option<N>,
    /// The dashboard's recording, when one was made.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub recording: Option<RecordingReport>,
}

/// What the dashboard recorded.
#[derive(Clone, Debug, Serialize)]
pub struct RecordingReport {
    /// The `.rrd` file (or viewer URL).
    pub output: String,
    /// File size, bytes.
    pub bytes: Option<u64>,
    /// Samples, gaps and disorder per robot and stream.
    pub accounting: std::collections::BTreeMap<String, slidewire_dashboard::RobotAccounting>,
    /// Samples the dashboard dropped because it could not keep up.
    pub queue_drops: u64,
    /// Payloads it could not decode.
    pub malformed: u64,
}

impl<N: Serialize> Report<N> {
    /// A report without network figures.
    pub fn new(scenario: &Scenario, params: &ControllerParams, runs: Vec<RunReport>) -> Self {
        Self {
            scenario: ScenarioReport {
                scenario: scenario.clone(),
                samples: scenario.samples(),
                parameters: params.clone(),
            },
            runs,
            network: None,
            recording: None,
        }
    }

    /// Writes the report as pretty JSON to `path` (creating parent directories).
    pub fn write_json(&self, path: &Path) -> Result<(), std::io::Error> {
        if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
            std::fs::create_dir_all(dir)?;
        }
        let text = serde_json::to_string_pretty(self).map_err(std::io::Error::other)?;
        std::fs::write(path, text + "\n")
    }
}

fn opt(v: Option<f64>, prec: usize) -> String {
    v.map_or_else(|| "—".to_owned(), |x| format!("{x:.prec$}"))
}

/// The metrics table: rows are runs; columns IAE, ECI, AICE, settling time and max |τ| per
/// joint, and the fixed-time bound `T_r + T_s` beside the settling times.
pub fn metrics_table(runs: &[RunReport]) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{:<18} {:>9} {:>9} | {:>8} {:>8} | {:>8} {:>8} | {:>7} {:>7} {:>8} | {:>8} {:>8}",
        "run",
        "IAE1 rad",
        "IAE2 rad",
        "ECI1 Nm",
        "ECI2 Nm",
        "AICE1",
        "AICE2",
        "ts1 s",
        "ts2 s",
        "Tr+Ts s",
        "max|τ1|",
        "max|τ2|"
    );
    let _ = writeln!(out, "{}", "-".repeat(132));
    for r in runs {
        let bound = r.fixed_time_bounds.map(|b| b.t_max_s);
        let _ = writeln!(
            out,
            "{:<18} {:>9.3e} {:>9.3e} | {:>8.3} {:>8.3} | {:>8.4} {:>8.4} | {:>7} {:>7} {:>8} | {:>8.1} {:>8.1}",
            r.name,
            r.iae[0],
            r.iae[1],
            r.eci[0],
            r.eci[1],
            r.aice[0],
            r.aice[1],
            opt(r.settling_time[0], 3),
            opt(r.settling_time[1], 3),
            opt(bound, 2),
            r.max_abs_tau[0],
            r.max_abs_tau[1],
        );
    }
    let _ = writeln!(
        out,
        "ts: first time after which |e_i| stays below {} rad; — = not settled.",
        runs.first().map_or(1e-3, |r| r.settling_tolerance_rad)
    );
    out
}

/// The fixed-time bounds of the proposed designs beside their measured settling times.
pub fn bounds_table(runs: &[RunReport]) -> String {
    let mut out = String::new();
    let _ = writeln!(
        out,
        "{:<18} {:>8} {:>8} {:>8} {:>8} | {:>9} {:>9}  within Tr+Ts",
        "run", "Tr s", "Ts s", "Tr+Ts s", "Tas s", "ts1 s", "ts2 s"
    );
    for r in runs {
        let Some(b) = r.fixed_time_bounds else { continue };
        let within = r.settling_time.iter().all(|t| t.is_some_and(|t| t <= b.t_max_s));
        let _ = writeln!(
            out,
            "{:<18} {:>8.3} {:>8.3} {:>8.3} {:>8} | {:>9} {:>9}  {}",
            r.name,
            b.t_r_s,
            b.t_s_s,
            b.t_max_s,
            opt(b.t_as_s, 3),
            opt(r.settling_time[0], 3),
            opt(r.settling_time[1], 3),
            if within { "yes" } else { "no" },
        );
    }
    out
}

/// Writes any JSON value to `path` (creating parent directories).
pub fn write_json_value(path: &Path, value: &serde_json::Value) -> Result<(), std::io::Error> {
    if let Some(dir) = path.parent().filter(|d| !d.as_os_str().is_empty()) {
        std::fs::create_dir_all(dir)?;
    }
    let text = serde_json::to_string_pretty(value).map_err(std::io::Error::other)?;
    std::fs::write(path, text + "\n")
}

/// A short human summary of one run's metrics.
pub fn metrics_lines(m: &crate::metrics::Metrics, name: &str) -> String {
    format!(
        "{name}: {} samples; IAE {:.4e} / {:.4e} rad, ECI {:.3} / {:.3} N·m, AICE {:.4} / {:.4} N·m, settling {} / {} s, max |τ| {:.1} / {:.1} N·m\n",
        m.samples,
        m.iae[0],
        m.iae[1],
        m.eci[0],
        m.eci[1],
        m.aice[0],
        m.aice[1],
        opt(m.settling_time[0], 3),
        opt(m.settling_time[1], 3),
        m.max_abs_tau[0],
        m.max_abs_tau[1],
    )
}
