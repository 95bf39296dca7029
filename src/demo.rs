//! `slidewire demo`: the paper's scenario with the plant and the controller as agents on this
//! machine, each with its own Zenoh session on loopback, and the metrics and delay figures of
//! the run.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::AtomicBool;

use anyhow::Context as _;
use serde::Serialize;
use slidewire_controller::{Law, Registry};
use slidewire_dashboard::Output;
use slidewire_dashboard::agent::{Expected, default_rrd_path};
use slidewire_harness::pair::{agent_configs, start_dashboard, start_pair_into};
use slidewire_harness::sink::{PlantSink, TorqueDigest};
use slidewire_plant::agent::{NetworkReport, RecordSink, Timing};
use slidewire_protocol::inject::LinkSpec;
use slidewire_protocol::{Keys, LoopMode};
use slidewire_sim::load::{load_params, load_scenario};
use slidewire_sim::offline::RunOutcome;
use slidewire_sim::studies::{RunReport, RunSpec, run_offline};

use crate::report::{Report, ReportCommand, RunEntry, metrics_table, network_table};

/// What `slidewire demo` runs.
#[derive(Clone, Debug)]
pub struct DemoOptions {
    /// The law.
    pub law: Law,
    /// A scenario file (default: the paper's scenario).
    pub scenario: Option<PathBuf>,
    /// The plant the plant agent serves (default: the paper's simulated arm).
    pub plant: slidewire_plant::PlantEntry,
    /// The laws the parameter file may name and the dashboard draws surfaces of.
    pub laws: Registry,
    /// Actuator limit, N·m.
    pub saturation_nm: Option<f64>,
    /// Real-time loop instead of lockstep.
    pub real_time: bool,
    /// Run length, s (default 10).
    pub duration_s: Option<f64>,
    /// Parameter file.
    pub params: Option<PathBuf>,
    /// JSON report path.
    pub json: Option<PathBuf>,
    /// Injection on the command path (applied by the plant to what it receives).
    pub inject: LinkSpec,
    /// Seed of the injection.
    pub seed: u64,
    /// Key prefix.
    pub prefix: String,
    /// Robot id.
    pub robot: String,
    /// Real-time pacing.
    pub timing: Timing,
    /// Record with a dashboard agent.
    pub dashboard: bool,
    /// Where the dashboard writes (default `recordings/<robot>-<controller>-<UTC>.rrd`).
    pub rrd: Option<PathBuf>,
    /// Stream to a running Rerun viewer at this URL instead of a file.
    pub viewer: Option<String>,
}

/// The `network` object of the demo's report.
#[derive(Clone, Debug, Serialize)]
pub struct DemoNetwork {
    /// The plant's figures.
    #[serde(flatten)]
    pub plant: NetworkReport,
    /// Lockstep without injection: whether every applied torque equals the offline run's, bit
    /// for bit (`null` when not comparable).
    pub offline_bit_identical: Option<bool>,
    /// States the controller received.
    pub controller_states_received: u64,
    /// States the controller refused.
    pub controller_states_rejected: u64,
}

/// `slidewire demo`.
pub async fn demo(opts: &DemoOptions) -> anyhow::Result<Report<DemoNetwork>> {
    let params = load_params(opts.params.as_deref(), &opts.laws)?;
    let scenario = load_scenario(opts.scenario.as_deref(), opts.duration_s)?
        .with_saturation(opts.saturation_nm);
    let keys = Keys::new(&opts.prefix, &opts.robot)?;
    let mode = if opts.real_time { LoopMode::RealTime } else { LoopMode::Lockstep };
    let (mut plant, mut controller) =
        agent_configs(&scenario, &keys, opts.law.clone(), params.clone(), mode);
    plant.model = opts.plant.clone();
    plant.inject_in = opts.inject;
    plant.seed = opts.seed;
    plant.timing = opts.timing;
    plant.wait_for_dashboard = opts.dashboard;
    controller.wait_for_dashboard = opts.dashboard;
    controller.seed = opts.seed;
    println!(
        "demo: {} on robot `{}`, {}, {} mode, {} samples{}",
        opts.law.title(),
        opts.robot,
        match opts.saturation_nm {
            Some(limit) => format!("actuator limit ±{limit} N·m"),
            None => "ideal actuator".to_owned(),
        },
        if opts.real_time { "real-time" } else { "lockstep" },
        scenario.samples(),
        if opts.inject.is_ideal() {
            String::new()
        } else {
            format!(", injected on the command path: {:?}", opts.inject)
        }
    );
    let samples = plant.samples;
    // Metrics and the bit-identity check are streamed: a demo of any length keeps no
    // per-sample records.
    plant.record = false;
    let sink = Arc::new(std::sync::Mutex::new(PlantSink::new(
        scenario.reference.clone(),
        scenario.settling_tolerance_rad,
        None,
    )?));
    let into: Box<dyn RecordSink> = Box::new(sink.clone());
    let handle =
        start_pair_into(plant, controller, Arc::new(AtomicBool::new(false)), Some(into)).await?;
    let dashboard = if opts.dashboard {
        let output = match (&opts.viewer, &opts.rrd) {
            (Some(url), _) => Output::Viewer(url.clone()),
            (None, Some(path)) => Output::File(path.clone()),
            (None, None) => Output::File(default_rrd_path(
                &opts.robot,
                opts.law.name(),
                std::time::SystemTime::now(),
            )),
        };
        let mut endpoints = handle.plant_endpoints.clone();
        endpoints.extend(handle.controller_endpoints.iter().cloned());
        Some(
            start_dashboard(
                endpoints,
                &opts.prefix,
                output,
                &format!("{} {}", opts.robot, opts.law),
                &opts.laws,
            )
            .await?,
        )
    } else {
        None
    };
    let outcome = handle.join().await;
    let recording = match dashboard {
        Some(d) => {
            // Every stream, up to what its agent says it sent last, and the run's end (an
            // interrupted run's too: its streams end where the plant says).
            let expect = match &outcome {
                Ok(o) => {
                    let last = sink.lock().ok().and_then(|s| s.last_k);
                    let complete = (!o.plant.interrupted).then(|| samples.saturating_sub(1));
                    vec![Expected {
                        robot: opts.robot.clone(),
                        state: o.plant.network.last_state_k,
                        command: o.controller.last_command_k,
                        controller_telemetry: o.controller.last_telemetry_k,
                        plant_telemetry: last.or(complete),
                        run_end: true,
                    }]
                }
                Err(_) => Vec::new(),
            };
            Some(d.finish(expect).await?)
        }
        None => None,
    };
    let outcome = outcome?;
    let spec = RunSpec::new(opts.law.clone(), opts.saturation_nm).on(opts.plant.clone());
    let (metrics, digest) = {
        let mut s = sink.lock().map_err(|_| anyhow::anyhow!("the plant's sink was poisoned"))?;
        // The demo writes no trace.
        (s.finish().0, s.digest)
    };
    let last = outcome.controller.last_output;
    let run = RunReport::new(
        &spec,
        &params,
        &RunOutcome {
            metrics,
            final_b_hat: last.and_then(|o| o.b_hat),
            final_zeta: last.and_then(|o| o.zeta).map(Into::into),
            // Not recorded from here: the dashboard has the controller's own telemetry.
            signal_names: Vec::new(),
        },
        0,
    );
    // Lockstep without injection must be the offline run, bit for bit: check it.
    let offline_bit_identical =
        (mode == LoopMode::Lockstep && opts.inject.is_ideal() && !outcome.plant.interrupted)
            .then(|| {
                let mut offline = TorqueDigest::default();
                run_offline(&spec, &scenario, &params, 0, &mut |s| offline.push(&s.tau_applied_nm))
                    .ok()?;
                Some(offline == digest)
            })
            .flatten();
    print!("\n{}", metrics_table(std::slice::from_ref(&run)));
    println!();
    print!("{}", network_table(&outcome.plant.network));
    if let Some(same) = offline_bit_identical {
        println!("torques bit-identical to the offline run: {}", if same { "yes" } else { "NO" });
    }
    if let Some(r) = &recording {
        print!("\n{}", slidewire_dashboard::agent::report_text(&r.1));
        println!("recording: {} (open it with `rerun {}`)", r.0.output, r.0.output);
    }
    let mut report = Report::new(
        ReportCommand::Demo,
        &scenario,
        Some(params.effective_all(&opts.laws)),
        vec![RunEntry::from(&run)],
    );
    report.recording = recording.map(|r| r.0);
    report.interrupted = outcome.plant.interrupted;
    report.network = Some(DemoNetwork {
        plant: outcome.plant.network.clone(),
        offline_bit_identical,
        controller_states_received: outcome.controller.states_received,
        controller_states_rejected: outcome.controller.states_rejected,
    });
    if let Some(path) = &opts.json {
        report.write_json(path).with_context(|| format!("writing --json {}", path.display()))?;
        println!("wrote {}", path.display());
    }
    Ok(report)
}
