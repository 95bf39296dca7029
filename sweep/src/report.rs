//! The `--json` report: its types, the one shape of every command's output (the CLI's and the
//! Python package's; `slidewire::report` re-exports them beside the printed tables).
//!
//!
//! Every command that takes `--json` (`simulate`, `compare`, `sweep`, `demo`, `plant`) writes one
//! shape,
//! [`Report`]; later tooling relies on it, and fields are only ever added. Every key below is
//! always present (`null` where the command has nothing to say), so one script reads the
//! output of any command.
//!
//! ```text
//! {"schema": "slidewire.report/2",
//!  "command": "simulate" | "compare" | "sweep" | "demo" | "plant",
//!  "scenario": {the scenario file's keys: "duration_s", "control_period_s", "substeps",
//!               "actuator_limit_nm" (null: ideal), "safe_torque", "settling_tolerance_rad",
//!               "initial", "arm", "nominal" (null: none), "disturbance", "reference";
//!               "samples": N, "parameters": {every law's effective parameters} | null},
//!  "runs": [{"name": "anfsmc", "controller": "anfsmc" | null, "saturation": 50.0 | null,
//!            "plant": "arm", "samples": N, "iae": [j1, j2], "eci": [j1, j2], "aice": [j1, j2],
//!            "settling_time": [j1 | null, j2 | null], "settling_tolerance_rad": 0.001,
//!            "max_abs_e_after_1s": [j1 | null, j2 | null], "max_abs_e_after_2s": [..],
//!            "max_abs_tau": [j1, j2],
//!            "final_b_hat": [b0, b1, b2] | null, "final_zeta": [z1, z2] | null,
//!            "delay_samples": d,
//!            "fixed_time_bounds": {"t_r_s", "t_s_s", "t_max_s", "t_as_s"} | null,
//!            "cell": {"label", "backend", "delay_samples", "jitter_samples", "loss",
//!                     "misses": "m/K" | null, "seed": n | null, "delay_trace": bool,
//!                     "bounded": bool, "verdict": "bounded" | "outside_bound" | "diverged"
//!                     | "plant_failed", "max_error_rad", "at_s", "message"} | null}],
//!  "network": {the plant's figures: "mode", "rtt_us", ...} | null,
//!  "robots": [{"robot", "run": i | null, "network": {...} | null, "error": null | "why"}]
//!            | null,
//!  "recording": {"output", "bytes", "accounting", "queue_drops", "queue_event_drops",
//!                "malformed"} | null,
//!  "sweep": {"criterion": {"text", "bound_rad", "window_s", "diverged_rad"}, "backend",
//!            "period_s", "seeds", "jitter_at_samples", "miss_window", "limits",
//!            "delay_trace", "runs", "wall_time_s",
//!            "margins": [{"name", "controller", "saturation",
//!                         "delay" | "jitter" | "misses": {"kind", "value": n | null, "limit",
//!                             "at_limit", "probes", "violations", "checked", "runs",
//!                             "note"}}],
//!            "realtime": [{"name", "delay_samples", "jitter_samples",
//!                          "measured": {"min", "p50", "p99"}, "real", "lockstep_at_median",
//!                          "replay" (each {"iae", "verdict", ...}),
//!                          "controller_states_missed"}]} | null,
//!  "interrupted": false,
//!  "error": null | "why the run failed"}
//! ```
//!
//! - `runs`: one entry per run, all with the same keys ([`RunEntry`]). `simulate` and `demo`
//!   write one, `compare` seven, `plant` one, computed from the samples the plant recorded with
//!   the same metrics code as offline runs ([`slidewire_sim::metrics`]).
//! - What the plant cannot know is `null`: it learns the controller's kind from the
//!   controller's run description (`<prefix>/<robot>/info/controller`) while it runs, and
//!   writes `"controller": null` and `"name": "unknown"` if no controller answered; the
//!   controller's parameters (`scenario.parameters`, `fixed_time_bounds`) and its internal state
//!   (`final_b_hat`, `final_zeta`) stay with the controller, so they are `null` there.
//! - `network`: `null` offline; the plant's figures for `plant` and `demo`, the demo adding
//!   `offline_bit_identical`, `controller_states_received` and `controller_states_rejected`.
//! - `robots`: a plant serving several robots (`plant --robots`), else `null`.
//! - `recording`: the dashboard's recording of a `demo`, else `null`.
//! - `runs[].cell`: `sweep` only (one entry per grid cell; its metrics cover the samples run,
//!   fewer than `scenario.samples` for a cell cut short by divergence): the perturbation, in
//!   control samples, and the criterion's verdict; `null` for every other command.
//! - `sweep`: `sweep` only: the criterion, the search settings and the margins per
//!   controller, values in control samples (`value: null`: not bounded even at 0; `at_limit`:
//!   still bounded at `limit`, the margin is `≥ limit`), and `realtime`: the cells run for
//!   real (`--realtime`, else `[]`; a signal leaves out the cell it cut short and the ones after
//!   it, and sets `interrupted`); `null` for every other command.
//! - `interrupted`: the run was stopped early by SIGINT/SIGTERM (networked runs and the real
//!   cells of `sweep --realtime`); `false` offline.
//! - `error`: `null`, or why the run failed: a `plant` whose run fails (its controller gone,
//!   no command applied in a real-time run, a zenoh error, a panic) still writes its report,
//!   every figure up to its last sample (`runs` is empty if no sample ran, `network` `null` if
//!   the loop never started), with the error the command then exits non-zero with.

use std::path::Path;

use serde::Serialize;
use slidewire_controller::bounds::FixedTimeBounds;
use slidewire_controller::{Registry, registry::table_name};
use slidewire_sim::metrics::Metrics;
use slidewire_sim::scenario::Scenario;
use slidewire_sim::studies::{RunReport, RunSpec};

/// The value of every report's `schema` key; the suffix grows only when a key changes meaning or
/// goes away (adding keys keeps it).
pub const SCHEMA: &str = "slidewire.report/2";

/// The `name` of a run whose controller is unknown (a plant no controller told its kind).
pub const UNKNOWN_RUN_NAME: &str = "unknown";

/// The command that wrote a report (its `command` key).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum ReportCommand {
    /// `slidewire simulate`.
    Simulate,
    /// `slidewire compare`.
    Compare,
    /// `slidewire sweep`.
    Sweep,
    /// `slidewire demo`.
    Demo,
    /// `slidewire plant`.
    Plant,
}

/// The scenario block of the report: the scenario and the effective controller parameters.
#[derive(Clone, Debug, Serialize)]
pub struct ScenarioReport {
    /// The scenario (without per-run saturation).
    #[serde(flatten)]
    pub scenario: Scenario,
    /// Number of control samples.
    pub samples: u64,
    /// Every registered law's effective parameters, one table per law (`None` from the plant,
    /// which does not know them).
    pub parameters: Option<toml::Table>,
}

/// One entry of `runs`: which run, its metrics (eqs. 89–91 and the rest of [`Metrics`], keys
/// flattened), and what the controller reported.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RunEntry {
    /// Run name (`anfsmc`, `anfsmc_saturated`, …; [`UNKNOWN_RUN_NAME`] when the controller is
    /// unknown).
    pub name: String,
    /// Controller (`anfsmc`, `anfsmc-as`, a user's law), `None` when the writer does not know
    /// it.
    pub controller: Option<String>,
    /// Actuator limit, N·m, or `None` for an ideal actuator.
    pub saturation: Option<f64>,
    /// The plant (`arm`: the paper's simulated arm; a user's, by its registered name).
    pub plant: String,
    /// The metrics, computed by [`MetricsAccumulator`](slidewire_sim::metrics::MetricsAccumulator) for every command.
    #[serde(flatten)]
    pub metrics: Metrics,
    /// `b̂` at the last sample (adaptive laws), else `None`.
    pub final_b_hat: Option<[f64; 3]>,
    /// `ζ` at the last sample (ANFSMC-AS), else `None`.
    pub final_zeta: Option<[f64; 2]>,
    /// Command delay of the loop, samples (0 for networked runs: their delays are in
    /// `network`).
    pub delay_samples: usize,
    /// `T_r`, `T_s`, `T_as` of the proposed designs, else `None`.
    pub fixed_time_bounds: Option<FixedTimeBounds>,
    /// The sweep cell this run is (`sweep` only), else `None`.
    pub cell: Option<CellEntry>,
}

/// What a sweep cell perturbed, and the criterion's verdict on it.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct CellEntry {
    /// `fntsmc d5 j2 s1`, as the tables print it.
    pub label: String,
    /// Where it ran.
    pub backend: crate::cell::Backend,
    /// Constant delay, samples.
    pub delay_samples: u64,
    /// Jitter, samples (delays uniform in `[delay, delay + jitter]`).
    pub jitter_samples: u64,
    /// Loss probability.
    pub loss: f64,
    /// Miss pattern `m/K`, or `None`.
    pub misses: Option<String>,
    /// Seed of jitter and loss; `None` for a deterministic cell.
    pub seed: Option<u64>,
    /// Whether the cell replays the sweep's `--delay-trace` (the other keys are then unused).
    pub delay_trace: bool,
    /// The criterion holds.
    pub bounded: bool,
    /// The verdict and its figures.
    #[serde(flatten)]
    pub verdict: crate::criterion::Verdict,
}

impl CellEntry {
    /// The entry of one sweep cell.
    pub fn of(r: &crate::cell::CellResult) -> Self {
        let c = &r.cell;
        Self {
            label: c.label(),
            backend: c.backend,
            delay_samples: c.delay,
            jitter_samples: c.jitter,
            loss: c.loss,
            misses: (!c.misses.is_none()).then(|| c.misses.to_string()),
            seed: c.seed,
            delay_trace: c.trace.is_some(),
            bounded: r.verdict.is_bounded(),
            verdict: r.verdict.clone(),
        }
    }
}

impl From<&RunReport> for RunEntry {
    fn from(r: &RunReport) -> Self {
        // Destructured whole: a field added to `RunReport` must be placed here.
        let RunReport {
            name,
            controller,
            saturation,
            iae,
            eci,
            aice,
            settling_time,
            max_abs_tau,
            final_b_hat,
            final_zeta,
            max_abs_e_after_1s,
            max_abs_e_after_2s,
            settling_tolerance_rad,
            samples,
            delay_samples,
            fixed_time_bounds,
            // Not part of the report: what a recording of the run names its signals.
            signal_names: _,
            plant,
        } = r.clone();
        Self {
            plant,
            name,
            controller: Some(controller.name().to_owned()),
            saturation,
            metrics: Metrics {
                samples,
                iae,
                eci,
                aice,
                settling_time,
                settling_tolerance_rad,
                max_abs_e_after_1s,
                max_abs_e_after_2s,
                max_abs_tau,
            },
            final_b_hat,
            final_zeta,
            delay_samples,
            fixed_time_bounds,
            cell: None,
        }
    }
}

impl RunEntry {
    /// A run measured at the plant, which knows its actuator limit and its samples'
    /// `metrics` but of the controller at most its law's name: named like the offline run of
    /// that law ([`RunSpec::new`]; a law `laws` does not know is named the same way from its
    /// name), or [`UNKNOWN_RUN_NAME`]; parameters, bounds and the controller's final state are
    /// `None`.
    pub fn measured_at_plant(
        plant: &str,
        controller: Option<String>,
        laws: &Registry,
        saturation_nm: Option<f64>,
        metrics: Metrics,
    ) -> Self {
        let name = match controller.as_deref().map(|c| (c, laws.get(c))) {
            None => UNKNOWN_RUN_NAME.to_owned(),
            Some((_, Ok(law))) => RunSpec::new(law, saturation_nm).name,
            Some((c, Err(_))) if saturation_nm.is_some() => format!("{}_saturated", table_name(c)),
            Some((c, Err(_))) => table_name(c),
        };
        Self {
            name,
            controller,
            saturation: saturation_nm,
            plant: plant.to_owned(),
            metrics,
            final_b_hat: None,
            final_zeta: None,
            delay_samples: 0,
            fixed_time_bounds: None,
            cell: None,
        }
    }
}

/// One robot of a plant process serving several (`slidewire plant --robots`).
#[derive(Clone, Debug, Serialize)]
pub struct RobotEntry<N: Serialize> {
    /// The robot's id.
    pub robot: String,
    /// Its index in `runs`, `None` if it ran no sample.
    pub run: Option<usize>,
    /// Its network figures (`None` if its loop never started).
    pub network: Option<N>,
    /// Why its run failed, `None` if it did not.
    pub error: Option<String>,
}

/// A whole report: the one shape of every command's `--json` (module docs).
#[derive(Clone, Debug, Serialize)]
pub struct Report<N: Serialize = (), R: Serialize = ()> {
    /// Always [`SCHEMA`].
    pub schema: &'static str,
    /// Which command wrote it.
    pub command: ReportCommand,
    /// What was run.
    pub scenario: ScenarioReport,
    /// One entry per run.
    pub runs: Vec<RunEntry>,
    /// Network figures of a networked run, else `None` (and `None` from a plant serving several
    /// robots: each robot's are in `robots`).
    pub network: Option<N>,
    /// A plant serving several robots (`plant --robots`): each robot's id, its run's index in
    /// `runs` (`None`: it ran no sample), network figures and error, in the order the robots
    /// were given. `None` for every other command (and for a plant of one robot).
    pub robots: Option<Vec<RobotEntry<N>>>,
    /// The dashboard's recording, when one was made (`R`: the harness's `RecordingReport`).
    pub recording: Option<R>,
    /// The robustness sweep's criterion and margins (`sweep` only).
    pub sweep: Option<crate::SweepReport>,
    /// Whether a signal stopped the run early.
    pub interrupted: bool,
    /// Why the run failed (the error the command exits non-zero with), `None` if it did not.
    pub error: Option<String>,
}

impl<N: Serialize, R: Serialize> Report<N, R> {
    /// A report of `command` without network figures, recording or interruption.
    pub fn new(
        command: ReportCommand,
        scenario: &Scenario,
        parameters: Option<toml::Table>,
        runs: Vec<RunEntry>,
    ) -> Self {
        Self {
            schema: SCHEMA,
            command,
            scenario: ScenarioReport {
                scenario: scenario.clone(),
                samples: scenario.samples(),
                parameters,
            },
            runs,
            network: None,
            robots: None,
            recording: None,
            sweep: None,
            interrupted: false,
            error: None,
        }
    }

    /// The report of `slidewire sweep`: one run entry per grid cell, with its cell, and the
    /// sweep's criterion and margins.
    pub fn of_sweep(
        cells: &[crate::cell::CellResult],
        sweep: crate::SweepReport,
        scenario: &Scenario,
        parameters: toml::Table,
    ) -> Self {
        let runs = cells
            .iter()
            .map(|r| RunEntry { cell: Some(CellEntry::of(r)), ..RunEntry::from(&r.report) })
            .collect();
        let mut report = Self::new(ReportCommand::Sweep, scenario, Some(parameters), runs);
        report.sweep = Some(sweep);
        report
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

#[cfg(test)]
mod tests {
    use super::*;
    use slidewire_controller::{ControllerKind, ParamSet};
    use slidewire_sim::studies::run_offline;

    fn short_run(kind: ControllerKind, saturation_nm: Option<f64>) -> RunReport {
        let scenario = Scenario::paper().with_duration(0.05);
        let spec = RunSpec::new(kind.law(), saturation_nm);
        run_offline(&spec, &scenario, &ParamSet::defaults(), 0, &mut |_| {}).unwrap()
    }

    #[test]
    fn a_run_entry_keeps_every_key_and_value_of_the_run_report() {
        for (kind, saturation) in
            [(ControllerKind::AnfsmcAs, Some(50.0)), (ControllerKind::Sfsmc, None)]
        {
            let run = short_run(kind, saturation);
            let mut entry = serde_json::to_value(RunEntry::from(&run)).unwrap();
            // Plus `cell`, the sweep's, null for a run that is no sweep cell.
            let cell = entry.as_object_mut().unwrap().remove("cell");
            assert_eq!(cell, Some(serde_json::Value::Null), "{kind}");
            assert_eq!(entry, serde_json::to_value(&run).unwrap(), "{kind}");
        }
    }

    #[test]
    fn a_run_measured_at_the_plant_has_the_keys_of_an_offline_run() {
        let offline = RunEntry::from(&short_run(ControllerKind::Anfsmc, Some(50.0)));
        let keys = |entry: &RunEntry| -> Vec<String> {
            let v = serde_json::to_value(entry).unwrap();
            let mut k: Vec<String> = v.as_object().unwrap().keys().cloned().collect();
            k.sort();
            k
        };
        for (controller, name) in [
            (Some("anfsmc"), "anfsmc_saturated"),
            (Some("anfsmc-as"), "anfsmc_as"),
            (Some("my-law"), "my_law_saturated"),
            (None, UNKNOWN_RUN_NAME),
        ] {
            let controller = controller.map(str::to_owned);
            let entry = RunEntry::measured_at_plant(
                slidewire_plant::SIMULATED_ARM,
                controller.clone(),
                &Registry::paper(),
                Some(50.0),
                offline.metrics.clone(),
            );
            assert_eq!(entry.name, name);
            assert_eq!(entry.controller, controller);
            assert_eq!(keys(&entry), keys(&offline));
        }
    }

    #[test]
    fn every_report_key_is_present_even_when_empty() {
        let report = Report::<()>::new(ReportCommand::Plant, &Scenario::paper(), None, Vec::new());
        let v = serde_json::to_value(&report).unwrap();
        let mut keys: Vec<&str> = v.as_object().unwrap().keys().map(String::as_str).collect();
        keys.sort_unstable();
        assert_eq!(
            keys,
            [
                "command",
                "error",
                "interrupted",
                "network",
                "recording",
                "robots",
                "runs",
                "scenario",
                "schema",
                "sweep"
            ]
        );
        assert_eq!(v["schema"], SCHEMA);
        assert_eq!(v["command"], "plant");
        assert!(v["scenario"]["parameters"].is_null() && v["network"].is_null());
        assert!(v["robots"].is_null());
    }
}
