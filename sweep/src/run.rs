//! The sweep itself: [`SweepOptions`] in, the grid's cells and the margins out ([`run_sweep`]),
//! without printing or writing anything.

use std::path::PathBuf;
use std::time::Instant;

use serde::Serialize;
use slidewire_controller::{Law, ParamSet, Registry};
use slidewire_protocol::inject::MissPattern;
use tracing::info;

use slidewire_sim::load::{load_delay_trace, load_params, load_scenario};
use slidewire_sim::scenario::Scenario;
use slidewire_sim::studies::{RunSpec, StudyError, par_map};

use crate::cell::{Backend, Cell, CellResult, run_cell};
use crate::criterion::{CriterionReport, Stop, WINDOW_S};
use crate::grid::{Grid, SpanList, sweep_spec};
use crate::margins::{
    ControllerMargins, DELAY_LIMIT, JITTER_LIMIT, MISS_LIMIT, MISS_WINDOW, MarginKind, MarginTask,
};
use crate::progress::Progress;
use crate::realtime;

/// Seeds of a random cell and of every jitter probe, by default.
pub const DEFAULT_SEEDS: u64 = 4;

/// What `slidewire sweep` runs.
#[derive(Clone, Debug)]
pub struct SweepOptions {
    /// Controllers (default: every law of `laws`).
    pub controllers: Vec<Law>,
    /// A scenario file (default: the paper's scenario).
    pub scenario: Option<PathBuf>,
    /// The plant of every cell (default: the paper's simulated arm).
    pub plant: slidewire_plant::PlantEntry,
    /// The laws the parameter file's tables may name (default: the paper's six).
    pub laws: Registry,
    /// Constant delays.
    pub delays: SpanList,
    /// Jitters.
    pub jitters: SpanList,
    /// Loss probabilities.
    pub losses: Vec<f64>,
    /// Miss patterns.
    pub misses: Vec<MissPattern>,
    /// Seeds per random cell and per jitter probe (`0..seeds`).
    pub seeds: u64,
    /// `L` of the jitter margin.
    pub jitter_at: slidewire_protocol::inject::Span,
    /// Search the margins (else the grid only).
    pub margins: bool,
    /// A delay trace file to replay (one more cell per controller).
    pub delay_trace: Option<PathBuf>,
    /// Where cells run.
    pub backend: Backend,
    /// Run length, s (default: the paper's 10 s).
    pub duration_s: Option<f64>,
    /// Parameter file.
    pub params: Option<PathBuf>,
    /// `--json`.
    pub json: Option<PathBuf>,
    /// `--plots`.
    pub plots: Option<PathBuf>,
    /// `--rrd`: every grid cell, one entity tree each.
    pub rrd: Option<PathBuf>,
    /// `--realtime`: run the delay × jitter cells for real too ([`realtime`]).
    pub realtime: bool,
}

impl Default for SweepOptions {
    fn default() -> Self {
        let list = |s: &str| SpanList::parse(s).unwrap_or(SpanList(Vec::new()));
        Self {
            controllers: Registry::paper().laws().to_vec(),
            scenario: None,
            plant: slidewire_plant::PlantEntry::default(),
            laws: Registry::paper(),
            delays: list("0,1,2,5,10,20ms"),
            jitters: list("0"),
            losses: vec![0.0],
            misses: vec![MissPattern::none()],
            seeds: DEFAULT_SEEDS,
            jitter_at: slidewire_protocol::inject::Span::Samples(1),
            margins: true,
            delay_trace: None,
            backend: Backend::Lockstep,
            duration_s: None,
            params: None,
            json: None,
            plots: None,
            rrd: None,
            realtime: false,
        }
    }
}

/// The `sweep` key of the report.
#[derive(Clone, Debug, Serialize)]
pub struct SweepReport {
    /// The criterion every verdict applies.
    pub criterion: CriterionReport,
    /// Where cells ran.
    pub backend: Backend,
    /// Control period, s (every `*_samples` value counts these).
    pub period_s: f64,
    /// Seeds per random cell and per jitter probe.
    pub seeds: u64,
    /// `L` of the jitter margin, samples.
    pub jitter_at_samples: u64,
    /// `K` of the miss tolerance's `m/K`.
    pub miss_window: u64,
    /// Upper limits of the searches, samples.
    pub limits: Limits,
    /// The delay trace replayed, if any.
    pub delay_trace: Option<String>,
    /// Per controller (empty without margins).
    pub margins: Vec<ControllerMargins>,
    /// Runs made (grid cells and probes; with `--realtime`, three per real cell: its real run
    /// and its two lockstep predictions).
    pub runs: u64,
    /// Wall time, s (with `--realtime`, the real-time phase's included).
    pub wall_time_s: f64,
    /// `--realtime`: the cells run for real and their lockstep predictions (else empty).
    pub realtime: Vec<realtime::RealtimeCell>,
}

/// Upper limits of the margin searches.
#[derive(Clone, Copy, Debug, Serialize)]
pub struct Limits {
    /// Delay margin.
    pub delay: u64,
    /// Jitter margin.
    pub jitter: u64,
    /// Miss tolerance.
    pub misses: u64,
}

fn collect<T>(results: Vec<Result<T, StudyError>>) -> anyhow::Result<Vec<T>> {
    results.into_iter().map(|r| r.map_err(anyhow::Error::from)).collect()
}

/// What [`run_sweep`] ran and found, with the scenario and parameters it loaded (so a caller
/// that prints, writes or runs more cells reads the files once).
#[derive(Clone, Debug)]
pub struct SweepRun {
    /// Every grid cell, in grid order.
    pub cells: Vec<CellResult>,
    /// The criterion, the margins and the run counts.
    pub report: SweepReport,
    /// The scenario every cell ran.
    pub scenario: Scenario,
    /// The laws' parameters every cell ran with.
    pub params: ParamSet,
}

/// The whole sweep, without printing or writing: grid cells, then margins.
pub fn run_sweep(opts: &SweepOptions) -> anyhow::Result<SweepRun> {
    let params = load_params(opts.params.as_deref(), &opts.laws)?;
    let scenario = load_scenario(opts.scenario.as_deref(), opts.duration_s)?;
    if scenario.duration_s <= WINDOW_S {
        let given = match (opts.duration_s, &opts.scenario) {
            (Some(d), _) => format!("--duration {d}"),
            (None, Some(file)) => {
                format!("duration_s = {} of {}", scenario.duration_s, file.display())
            }
            (None, None) => format!("the scenario's {} s", scenario.duration_s),
        };
        anyhow::bail!(
            "the criterion judges the last {WINDOW_S} s of a run: {given} must be longer (give a longer --duration)"
        );
    }
    anyhow::ensure!(opts.seeds >= 1, "--seeds must be at least 1");
    anyhow::ensure!(!opts.controllers.is_empty(), "--controllers is empty");
    let period_s = scenario.plant.control_period_s;
    let period = std::time::Duration::from_secs_f64(period_s);
    let trace = opts.delay_trace.as_deref().map(load_delay_trace).transpose()?;
    let grid = Grid {
        // The scenario's actuator for every law, or each law's own default when it sets none.
        specs: opts
            .controllers
            .iter()
            .map(|law| match scenario.plant.torque_limit_nm {
                Some(limit) => RunSpec::new(law.clone(), Some(limit)),
                None => sweep_spec(law.clone()),
            })
            .map(|spec| spec.on(opts.plant.clone()))
            .collect(),
        delays: opts.delays.samples(period_s),
        jitters: opts.jitters.samples(period_s),
        losses: opts.losses.clone(),
        misses: opts.misses.clone(),
        seeds: opts.seeds,
        trace,
    };
    let started = Instant::now();
    let progress = Progress::default();
    let cells: Vec<Cell> =
        grid.cells().into_iter().map(|c| Cell { backend: opts.backend, ..c }).collect();
    let keep = opts.rrd.is_some();
    let results = progress.show("cells", cells.len(), started, || {
        par_map(&cells, |cell| {
            let r = run_cell(cell, &scenario, &params, Stop::AtDivergence, keep);
            progress.run_done();
            progress.task_done();
            r
        })
    });
    let results = collect(results)?;
    let jitter_at = opts.jitter_at.samples(period);
    let mut margins = Vec::new();
    if opts.margins {
        let tasks: Vec<MarginTask> =
            grid.specs
                .iter()
                .flat_map(|spec| {
                    [MarginKind::Jitter, MarginKind::Delay, MarginKind::Misses].map(|kind| {
                        MarginTask { spec: spec.clone(), kind, jitter_at, seeds: opts.seeds }
                    })
                })
                .collect();
        let found = progress.show("margins", tasks.len(), started, || {
            par_map(&tasks, |task| {
                let m = task.run(&scenario, &params, &results, &|| progress.run_done());
                if let Ok(m) = &m {
                    info!(
                        "{} {:?} margin: {} samples ({} runs)",
                        task.spec.name,
                        task.kind,
                        m.text(),
                        m.runs
                    );
                }
                progress.task_done();
                m
            })
        });
        let found = collect(found)?;
        for (spec, chunk) in grid.specs.iter().zip(found.chunks(3)) {
            let [jitter, delay, misses] = chunk else { continue };
            margins.push(ControllerMargins {
                name: spec.name.clone(),
                controller: spec.law.clone(),
                saturation: spec.saturation_nm,
                delay: delay.clone(),
                jitter: jitter.clone(),
                misses: misses.clone(),
            });
        }
    }
    let report = SweepReport {
        criterion: CriterionReport::current(),
        backend: opts.backend,
        period_s,
        seeds: opts.seeds,
        jitter_at_samples: jitter_at,
        miss_window: MISS_WINDOW,
        limits: Limits { delay: DELAY_LIMIT, jitter: JITTER_LIMIT, misses: MISS_LIMIT },
        delay_trace: opts.delay_trace.as_ref().map(|p| p.display().to_string()),
        margins,
        runs: progress.runs(),
        wall_time_s: started.elapsed().as_secs_f64(),
        realtime: Vec::new(),
    };
    Ok(SweepRun { cells: results, report, scenario, params })
}
