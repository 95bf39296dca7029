//! The paper's simulation studies as runs: which controller, which actuator limit, which name.

use std::ops::ControlFlow;

use serde::Serialize;
use slidewire_controller::bounds::FixedTimeBounds;
use slidewire_controller::{Controller, ControllerKind, Law, ParamFileError, ParamSet};
use slidewire_plant::PlantEntry;
use slidewire_plant::plant::PAPER_TORQUE_LIMIT_NM;

use crate::metrics::Metrics;
use crate::offline::{CommandPath, LoopSample, RunError, RunOutcome, run_closed_loop_with};
use crate::scenario::Scenario;

/// One run of a study.
#[derive(Clone, Debug, PartialEq)]
pub struct RunSpec {
    /// Run name in reports (`anfsmc`, `anfsmc_saturated`, …).
    pub name: String,
    /// The law.
    pub law: Law,
    /// Actuator limit, N·m (`None`: ideal actuator).
    pub saturation_nm: Option<f64>,
    /// The plant it runs on (default: the paper's simulated arm).
    pub plant: PlantEntry,
}

impl RunSpec {
    /// A run of `law` with the conventional name: its table name (`anfsmc_as`), plus
    /// `_saturated` for a limited actuator the law is not designed for (a law whose entry runs
    /// it with a limit by default, ANFSMC-AS, keeps its plain name).
    pub fn new(law: Law, saturation_nm: Option<f64>) -> Self {
        let base = law.table();
        let name = if saturation_nm.is_some() && law.default_actuator_limit_nm().is_none() {
            format!("{base}_saturated")
        } else {
            base
        };
        Self { name, law, saturation_nm, plant: PlantEntry::default() }
    }

    /// The same run on `plant`.
    pub fn on(mut self, plant: PlantEntry) -> Self {
        self.plant = plant;
        self
    }

    /// A run of `law` with the actuator its entry asks for by default (ANFSMC-AS: the paper's
    /// ±50 N·m; the others: ideal).
    pub fn with_default_actuator(law: Law) -> Self {
        let limit = law.default_actuator_limit_nm();
        Self::new(law, limit)
    }
}

/// The runs of `slidewire compare`: Section 4.3 (ANFSMC, SFSMC, ANFTSMC, FNTSMC), Section 4.1
/// (NFSMC) and Section 4.4 (ANFSMC with ±50 N·m and no compensation, ANFSMC-AS with ±50 N·m;
/// ANFSMC without saturation is the first run).
pub fn paper_studies() -> Vec<RunSpec> {
    let sat = Some(PAPER_TORQUE_LIMIT_NM);
    vec![
        RunSpec::new(ControllerKind::Anfsmc.law(), None),
        RunSpec::new(ControllerKind::Sfsmc.law(), None),
        RunSpec::new(ControllerKind::Anftsmc.law(), None),
        RunSpec::new(ControllerKind::Fntsmc.law(), None),
        RunSpec::new(ControllerKind::Nfsmc.law(), None),
        RunSpec::new(ControllerKind::Anfsmc.law(), sat),
        RunSpec::new(ControllerKind::AnfsmcAs.law(), sat),
    ]
}

/// The fixed-time bounds of a law's design, when its entry has them (the proposed designs:
/// `None` for the baselines and for a user's law without them).
pub fn bounds_for(law: &Law, params: &ParamSet) -> Option<FixedTimeBounds> {
    params.effective(law).ok().and_then(|t| law.fixed_time_bounds(&t))
}

/// The result of one run, in the shape of the `--json` report.
#[derive(Clone, Debug, PartialEq, Serialize)]
pub struct RunReport {
    /// Run name.
    pub name: String,
    /// Controller (`anfsmc`, `anfsmc-as`, a user's law's name).
    pub controller: Law,
    /// Actuator limit, N·m, or `null`.
    pub saturation: Option<f64>,
    /// Eq. (89) per joint, rad.
    pub iae: [f64; 2],
    /// Eq. (90) per joint, N·m.
    pub eci: [f64; 2],
    /// Eq. (91) per joint, N·m.
    pub aice: [f64; 2],
    /// Settling time per joint, s (`null`: not settled by the end).
    pub settling_time: [Option<f64>; 2],
    /// Peak applied torque per joint, N·m.
    pub max_abs_tau: [f64; 2],
    /// `b̂` at the last sample (adaptive laws), else `null`.
    pub final_b_hat: Option<[f64; 3]>,
    /// `ζ` at the last sample (ANFSMC-AS), else `null`.
    pub final_zeta: Option<[f64; 2]>,
    /// Peak `|e|` after 1 s, rad.
    pub max_abs_e_after_1s: [Option<f64>; 2],
    /// Peak `|e|` after 2 s, rad.
    pub max_abs_e_after_2s: [Option<f64>; 2],
    /// Tolerance of `settling_time`, rad.
    pub settling_tolerance_rad: f64,
    /// Number of samples.
    pub samples: u64,
    /// Command delay of the loop, samples.
    pub delay_samples: usize,
    /// `T_r`, `T_s`, `T_as` of the proposed designs, else `null`.
    pub fixed_time_bounds: Option<FixedTimeBounds>,
    /// The names of the law's own signals, for recordings of the run (not in the report).
    #[serde(skip)]
    pub signal_names: Vec<String>,
    /// The plant it ran on (`arm`: the paper's simulated arm).
    pub plant: String,
}

impl RunReport {
    /// Assembles the report of `spec` from its outcome.
    pub fn new(
        spec: &RunSpec,
        params: &ParamSet,
        outcome: &RunOutcome,
        delay_samples: usize,
    ) -> Self {
        let Metrics {
            samples,
            iae,
            eci,
            aice,
            settling_time,
            settling_tolerance_rad,
            max_abs_e_after_1s,
            max_abs_e_after_2s,
            max_abs_tau,
        } = outcome.metrics.clone();
        Self {
            plant: spec.plant.name().to_owned(),
            name: spec.name.clone(),
            controller: spec.law.clone(),
            saturation: spec.saturation_nm,
            iae,
            eci,
            aice,
            settling_time,
            max_abs_tau,
            final_b_hat: outcome.final_b_hat,
            final_zeta: outcome.final_zeta,
            max_abs_e_after_1s,
            max_abs_e_after_2s,
            settling_tolerance_rad,
            samples,
            delay_samples,
            fixed_time_bounds: bounds_for(&spec.law, params),
            signal_names: outcome.signal_names.clone(),
        }
    }
}

/// A run could not be set up or failed.
#[derive(Debug, thiserror::Error)]
pub enum StudyError {
    /// Bad controller parameters.
    #[error("run `{run}`: cannot build the controller")]
    Params {
        /// Run name.
        run: String,
        /// The violated rule.
        source: ParamFileError,
    },
    /// The run failed.
    #[error("run `{run}` failed")]
    Run {
        /// Run name.
        run: String,
        /// What failed.
        source: RunError,
    },
}

/// Builds the controller of `spec` for `scenario`.
pub fn build_controller(
    spec: &RunSpec,
    scenario: &Scenario,
    params: &ParamSet,
) -> Result<Box<dyn Controller>, StudyError> {
    let setup = scenario.law_setup(spec.saturation_nm);
    params
        .build(&spec.law, &setup)
        .map_err(|source| StudyError::Params { run: spec.name.clone(), source })
}

/// Runs one spec offline; `on_sample` sees every sample.
pub fn run_offline(
    spec: &RunSpec,
    scenario: &Scenario,
    params: &ParamSet,
    delay_samples: usize,
    on_sample: &mut dyn FnMut(&LoopSample),
) -> Result<RunReport, StudyError> {
    run_offline_with(spec, scenario, params, &CommandPath::delay(delay_samples), &mut |s| {
        on_sample(s);
        ControlFlow::Continue(())
    })
}

/// Runs one spec offline over the command `path`; `on_sample` sees every sample and may end
/// the run early (the report then covers the samples run).
pub fn run_offline_with(
    spec: &RunSpec,
    scenario: &Scenario,
    params: &ParamSet,
    path: &CommandPath,
    on_sample: &mut dyn FnMut(&LoopSample) -> ControlFlow<()>,
) -> Result<RunReport, StudyError> {
    let mut controller = build_controller(spec, scenario, params)?;
    let run_scenario = scenario.clone().with_saturation(spec.saturation_nm);
    let outcome =
        run_closed_loop_with(&run_scenario, &spec.plant, controller.as_mut(), path, on_sample)
            .map_err(|source| StudyError::Run { run: spec.name.clone(), source })?;
    let delay_samples = path.delay_samples(scenario.plant.control_period_s);
    Ok(RunReport::new(spec, params, &outcome, delay_samples))
}

/// A finished run: its report and, when asked for, every sample.
#[derive(Clone, Debug)]
pub struct RunResult {
    /// Metrics and bounds.
    pub report: RunReport,
    /// The samples (empty unless traces were kept).
    pub trace: Vec<LoopSample>,
}

/// Runs every spec offline, in parallel over the machine's cores, keeping the spec order.
/// With `keep_traces`, every run's samples are returned too (for figures and recordings).
pub fn run_all(
    specs: &[RunSpec],
    scenario: &Scenario,
    params: &ParamSet,
    keep_traces: bool,
) -> Result<Vec<RunResult>, StudyError> {
    let run_one = |spec: &RunSpec| {
        let mut trace = Vec::new();
        let report = run_offline(spec, scenario, params, 0, &mut |s| {
            if keep_traces {
                trace.push(*s);
            }
        })?;
        Ok(RunResult { report, trace })
    };
    par_map(specs, run_one).into_iter().collect()
}

/// Maps `f` over `items` on rayon's thread pool (one worker per core), keeping the item order.
/// A panic in `f` is raised again here, after the other items finished.
pub fn par_map<T: Sync, R: Send>(items: &[T], f: impl Fn(&T) -> R + Sync + Send) -> Vec<R> {
    use rayon::prelude::*;
    items.par_iter().map(f).collect()
}
