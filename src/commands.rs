//! The offline commands of the `slidewire` binary: `simulate`, `compare` and `sweep`: each runs
//! its study, prints its tables and writes what was asked (`--json`, `--plots`, `--rrd`).

use std::ops::ControlFlow;
use std::path::{Path, PathBuf};
use std::time::Instant;

use anyhow::Context as _;
use slidewire_controller::{Law, ParamSet, Registry};
use slidewire_plant::PlantEntry;

use slidewire_dashboard::offline::write_offline_rrd;
use slidewire_sim::load::{load_delay_trace, load_params, load_scenario};
use slidewire_sim::offline::CommandPath;
use slidewire_sim::plots::write_figures;
use slidewire_sim::scenario::Scenario;
use slidewire_sim::studies::{
    RunReport, RunResult, RunSpec, paper_studies, run_all, run_offline_with,
};
use slidewire_sweep::{SweepOptions, figures, realtime, table};

use crate::report::{Report, ReportCommand, RunEntry, bounds_table, metrics_table};

/// Options shared by the offline commands.
#[derive(Clone, Debug, Default)]
pub struct OfflineOptions {
    /// A scenario file (default: the paper's scenario).
    pub scenario: Option<PathBuf>,
    /// Run length, s (default: the scenario's).
    pub duration_s: Option<f64>,
    /// A TOML parameter file (default: the paper's values).
    pub params: Option<PathBuf>,
    /// Where to write the JSON report.
    pub json: Option<PathBuf>,
    /// Where to write PNG figures.
    pub plots: Option<PathBuf>,
    /// Where to write a Rerun recording of the runs.
    pub rrd: Option<PathBuf>,
    /// The laws `-c` and the parameter file's tables may name.
    pub laws: Registry,
    /// The plant the runs use (`--plant`; default: the paper's simulated arm).
    pub plant: PlantEntry,
}

impl OfflineOptions {
    fn keep_traces(&self) -> bool {
        self.plots.is_some() || self.rrd.is_some()
    }
}

fn scenario_for(opts: &OfflineOptions) -> anyhow::Result<Scenario> {
    load_scenario(opts.scenario.as_deref(), opts.duration_s)
}

/// `slidewire simulate`: one run, printed and optionally saved. The command is delayed by
/// `delay_samples`, or, with `delay_trace`, follows that trace's `command_from_k` (see
/// [`slidewire_protocol::inject::DelayTrace`]).
pub fn simulate(
    law: Law,
    saturation_nm: Option<f64>,
    delay_samples: usize,
    delay_trace: Option<&Path>,
    opts: &OfflineOptions,
) -> anyhow::Result<Report> {
    let params = load_params(opts.params.as_deref(), &opts.laws)?;
    let scenario = scenario_for(opts)?;
    // --saturation over the scenario's actuator.
    let spec =
        RunSpec::new(law, saturation_nm.or(scenario.plant.torque_limit_nm)).on(opts.plant.clone());
    let path = match delay_trace {
        Some(file) => {
            anyhow::ensure!(delay_samples == 0, "--delay-trace replaces --delay-samples: give one");
            CommandPath::replay(load_delay_trace(file)?)
        }
        None => CommandPath::delay(delay_samples),
    };
    let started = Instant::now();
    let mut trace = Vec::new();
    let keep = opts.keep_traces();
    let report = run_offline_with(&spec, &scenario, &params, &path, &mut |s| {
        if keep {
            trace.push(*s);
        }
        ControlFlow::Continue(())
    })?;
    let elapsed = started.elapsed();
    print!("{}", metrics_table(std::slice::from_ref(&report)));
    if report.fixed_time_bounds.is_some() {
        print!("{}", bounds_table(std::slice::from_ref(&report)));
    }
    if let Some(b) = report.final_b_hat {
        println!("final b̂ = [{:.4}, {:.4}, {:.4}]", b[0], b[1], b[2]);
    }
    if let Some(z) = report.final_zeta {
        println!("final ζ = [{:.6}, {:.6}]", z[0], z[1]);
    }
    println!("{} samples in {:.1} ms", report.samples, elapsed.as_secs_f64() * 1e3);
    let out = Report::new(
        ReportCommand::Simulate,
        &scenario,
        Some(params.effective_all(&opts.laws)),
        vec![RunEntry::from(&report)],
    );
    finish(&out, opts, &scenario, &params, &[RunResult { report, trace }])?;
    Ok(out)
}

/// `slidewire compare`: the paper's studies in one go.
pub fn compare(opts: &OfflineOptions) -> anyhow::Result<Report> {
    let params = load_params(opts.params.as_deref(), &opts.laws)?;
    let scenario = scenario_for(opts)?;
    if let Some(limit) = scenario.plant.torque_limit_nm {
        tracing::warn!(
            "the scenario's actuator_limit_nm = {limit} is not used: each of the paper's studies \
             sets its own actuator (ideal, or ±{} N·m for Section 4.4)",
            slidewire_plant::plant::PAPER_TORQUE_LIMIT_NM
        );
    }
    let specs: Vec<_> = paper_studies().into_iter().map(|s| s.on(opts.plant.clone())).collect();
    let started = Instant::now();
    let results = run_all(&specs, &scenario, &params, opts.keep_traces())?;
    let elapsed = started.elapsed();
    let reports: Vec<_> = results.iter().map(|r| r.report.clone()).collect();
    println!(
        "{} runs × {} samples × {} RK4 sub-steps in {:.0} ms\n",
        reports.len(),
        scenario.samples(),
        scenario.plant.substeps,
        elapsed.as_secs_f64() * 1e3
    );
    print!("{}", metrics_table(&reports));
    println!("\nFixed-time bounds (eqs. 34, 35, 82) beside the measured settling times:");
    print!("{}", bounds_table(&reports));
    let out = Report::new(
        ReportCommand::Compare,
        &scenario,
        Some(params.effective_all(&opts.laws)),
        reports.iter().map(RunEntry::from).collect(),
    );
    finish(&out, opts, &scenario, &params, &results)?;
    Ok(out)
}

fn finish(
    report: &Report,
    opts: &OfflineOptions,
    scenario: &Scenario,
    params: &ParamSet,
    runs: &[RunResult],
) -> anyhow::Result<()> {
    if let Some(path) = &opts.json {
        report.write_json(path).with_context(|| format!("writing --json {}", path.display()))?;
        println!("wrote {}", path.display());
    }
    if let Some(dir) = &opts.plots {
        let files = write_figures(dir, runs)?;
        println!("wrote {} figures to {}", files.len(), dir.display());
    }
    if let Some(path) = &opts.rrd {
        write_offline_rrd(path, runs, scenario, params, &opts.laws)?;
        println!("wrote {} (open it with `rerun {}`)", path.display(), path.display());
    }
    Ok(())
}

/// `slidewire sweep`: runs, prints the tables, writes what was asked.
pub fn sweep(opts: &SweepOptions) -> anyhow::Result<Report> {
    let slidewire_sweep::SweepRun { cells: results, report: mut sweep, scenario, params } =
        slidewire_sweep::run_sweep(opts)?;
    let mut interrupted = false;
    if opts.realtime {
        let phase =
            slidewire_sweep::realtime_run::run_realtime_cells(&results, &scenario, &params)?;
        // Each real cell: its real run and its two lockstep predictions.
        sweep.runs += 3 * phase.cells.len() as u64;
        sweep.wall_time_s += phase.wall_time_s;
        sweep.realtime = phase.cells;
        interrupted = phase.interrupted;
    }
    println!(
        "{} cells and {} margin searches: {} runs of {} samples in {:.1} s\n",
        results.len(),
        sweep.margins.len() * 3,
        sweep.runs,
        scenario.samples(),
        sweep.wall_time_s
    );
    print!("{}", table::cells_table(&results, scenario.plant.control_period_s));
    if !sweep.margins.is_empty() {
        println!();
        print!("{}", table::margins_table(&sweep));
    }
    if !sweep.realtime.is_empty() {
        println!();
        print!("{}", realtime::realtime_table(&sweep.realtime, scenario.plant.control_period_s));
    }
    let mut out = Report::of_sweep(&results, sweep, &scenario, params.effective_all(&opts.laws));
    out.interrupted = interrupted;
    if let Some(path) = &opts.json {
        out.write_json(path).with_context(|| format!("writing --json {}", path.display()))?;
        println!("wrote {}", path.display());
    }
    if let Some(dir) = &opts.plots {
        let files = figures::write_sweep_figures(dir, &results, &scenario)?;
        println!("wrote {} figures to {}", files.len(), dir.display());
    }
    if let Some(path) = &opts.rrd {
        let runs: Vec<RunResult> = results
            .iter()
            .map(|r| RunResult {
                report: RunReport { name: r.cell.entity_name(), ..r.report.clone() },
                trace: r.trace.clone(),
            })
            .collect();
        write_offline_rrd(path, &runs, &scenario, &params, &opts.laws)?;
        println!("wrote {} (open it with `rerun {}`)", path.display(), path.display());
    }
    Ok(out)
}
