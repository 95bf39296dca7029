//! One cell of the sweep: a controller on the paper's scenario with one command-path
//! perturbation and one seed, run in lockstep and judged by the criterion.

use std::sync::Arc;

use serde::Serialize;
use slidewire_controller::ParamSet;
use slidewire_protocol::inject::{DelayTrace, LinkSpec, MissPattern, Span};

use crate::criterion::{Judge, Stop, Verdict};
use slidewire_sim::offline::{CommandPath, LoopSample};
use slidewire_sim::scenario::Scenario;
use slidewire_sim::studies::{RunReport, RunSpec, StudyError, run_offline_with};

/// Where a grid cell runs: in-process lockstep (every cell of the grid and every probe). The
/// real runs of `--realtime` are not grid cells: they are reported apart, in `sweep.realtime`
/// ([`crate::realtime::RealtimeCell`]).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize)]
#[serde(rename_all = "snake_case")]
#[non_exhaustive]
pub enum Backend {
    /// The offline loop, whose command path is the lockstep plant's (bit for bit).
    #[default]
    Lockstep,
}

/// One run's perturbation of the command path, in control samples.
#[derive(Clone, Debug, PartialEq)]
pub struct Cell {
    /// Controller and actuator.
    pub spec: RunSpec,
    /// Constant delay, samples.
    pub delay: u64,
    /// Extra delay, uniform in `[0, jitter]` samples per command.
    pub jitter: u64,
    /// Loss probability.
    pub loss: f64,
    /// Deadline misses.
    pub misses: MissPattern,
    /// Seed of jitter and loss (`None`: the cell is deterministic, no seed matters).
    pub seed: Option<u64>,
    /// A delay trace replayed instead of the link (`jitter`, `loss`, `misses` unused).
    pub trace: Option<Arc<DelayTrace>>,
    /// Where it runs.
    pub backend: Backend,
}

impl Cell {
    /// A cell of `spec` with a constant delay and nothing else.
    pub fn delayed(spec: RunSpec, delay: u64) -> Self {
        Self {
            spec,
            delay,
            jitter: 0,
            loss: 0.0,
            misses: MissPattern::none(),
            seed: None,
            trace: None,
            backend: Backend::Lockstep,
        }
    }

    /// Whether a seed changes anything.
    pub fn is_random(&self) -> bool {
        self.trace.is_none() && (self.jitter > 0 || self.loss > 0.0)
    }

    /// The command path of this cell.
    pub fn path(&self) -> CommandPath {
        if let Some(trace) = &self.trace {
            return CommandPath::replay(trace.clone());
        }
        let samples = |n: u64| if n == 0 { Span::Zero } else { Span::Samples(n) };
        CommandPath {
            link: LinkSpec {
                delay: samples(self.delay),
                jitter: samples(self.jitter),
                loss: self.loss,
            },
            seed: self.seed.unwrap_or(0),
            misses: self.misses,
            trace: None,
        }
    }

    /// A name for tables and recordings: `fntsmc d5 j2 p0.01 m3/100 s1` (zero parts left out),
    /// or `fntsmc trace`.
    pub fn label(&self) -> String {
        let mut s = self.spec.name.clone();
        if self.trace.is_some() {
            s += " trace";
            return s;
        }
        s += &format!(" d{}", self.delay);
        if self.jitter > 0 {
            s += &format!(" j{}", self.jitter);
        }
        if self.loss > 0.0 {
            s += &format!(" p{}", self.loss);
        }
        if !self.misses.is_none() {
            s += &format!(" m{}", self.misses);
        }
        if let Some(seed) = self.seed {
            s += &format!(" s{seed}");
        }
        s
    }

    /// [`Cell::label`] as one entity-path-safe word (recordings: one entity tree per cell).
    pub fn entity_name(&self) -> String {
        self.label().replace(' ', "_").replace('/', "of")
    }
}

/// A cell's outcome.
#[derive(Clone, Debug)]
pub struct CellResult {
    /// The cell.
    pub cell: Cell,
    /// Its metrics (over the samples run: fewer than the scenario's when cut short).
    pub report: RunReport,
    /// The criterion's verdict.
    pub verdict: Verdict,
    /// The samples, when kept.
    pub trace: Vec<LoopSample>,
}

/// Runs `cell` on `scenario` and judges it, stopping as `stop` says; keeps the samples with
/// `keep_trace`.
pub fn run_cell(
    cell: &Cell,
    scenario: &Scenario,
    params: &ParamSet,
    stop: Stop,
    keep_trace: bool,
) -> Result<CellResult, StudyError> {
    let mut judge = Judge::new(scenario.duration_s, stop);
    let mut trace = Vec::new();
    let mut last_k = None;
    let result = run_offline_with(&cell.spec, scenario, params, &cell.path(), &mut |s| {
        last_k = Some(s.k);
        if keep_trace {
            trace.push(*s);
        }
        judge.sample(s)
    });
    let (report, verdict) = match result {
        Ok(report) => {
            let verdict = judge.verdict(None);
            (report, verdict)
        }
        // The plant refused a non-finite command or state: a verdict, not an error of the sweep.
        Err(StudyError::Run { source: slidewire_sim::offline::RunError::Plant(e), .. }) => {
            let verdict = judge.verdict(Some(e.to_string()));
            // Metrics up to the failure are not returned by the loop; report the cell as run
            // for zero samples of metrics, with the verdict saying where it stopped.
            let report = failed_report(cell, scenario, params, last_k)?;
            (report, verdict)
        }
        Err(e) => return Err(e),
    };
    Ok(CellResult { cell: cell.clone(), report, verdict, trace })
}

/// The report of a cell whose plant failed: its metrics over the samples before the failure,
/// recomputed by running the same (deterministic) cell again up to there.
fn failed_report(
    cell: &Cell,
    scenario: &Scenario,
    params: &ParamSet,
    last_k: Option<u64>,
) -> Result<RunReport, StudyError> {
    let until = last_k.unwrap_or(0);
    run_offline_with(&cell.spec, scenario, params, &cell.path(), &mut |s| {
        if s.k + 1 >= until {
            std::ops::ControlFlow::Break(())
        } else {
            std::ops::ControlFlow::Continue(())
        }
    })
}
