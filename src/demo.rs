//! `slidewire demo`: the paper's scenario with the plant and the controller as agents on this
//! machine, each with its own Zenoh session on loopback, and the metrics and delay figures of
//! the run.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::Context as _;
use serde::Serialize;
use slidewire_controller::agent::{ControllerAgentConfig, ControllerRunReport, run_controller};
use slidewire_controller::{Law, ParamSet, Registry};
use slidewire_dashboard::agent::{Expected, default_rrd_path};
use slidewire_dashboard::{
    DashboardConfig, DashboardControl, DashboardReport, Output, run_dashboard,
};
use slidewire_plant::agent::{
    NetworkReport, PlantAgentConfig, PlantRunReport, RecordSink, Timing, run_plant_into,
};
use slidewire_protocol::inject::LinkSpec;
use slidewire_protocol::session::SessionOptions;
use slidewire_protocol::{Keys, LoopMode};
use tracing::info;

use crate::agents::{locators, network_table, open_session, shutdown_signal};
use crate::commands::load_params;
use crate::offline::RunOutcome;
use crate::report::{RecordingReport, Report, ReportCommand, RunEntry, metrics_table};
use crate::scenario::Scenario;
use crate::sink::{PlantSink, TorqueDigest};
use crate::studies::{RunReport, RunSpec, run_offline};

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

/// Both agents' results.
pub struct PairOutcome {
    /// The plant's run.
    pub plant: PlantRunReport,
    /// The controller's run.
    pub controller: ControllerRunReport,
}

/// A plant and a controller running on loopback, each with its own zenoh session.
pub struct PairHandle {
    /// Where the plant's session listens (connect here to watch or disturb the loop).
    pub plant_endpoints: Vec<String>,
    /// Where the controller's session listens.
    pub controller_endpoints: Vec<String>,
    stop: Arc<AtomicBool>,
    controller_stop: Arc<AtomicBool>,
    plant_rx: tokio::sync::oneshot::Receiver<
        Result<PlantRunReport, slidewire_plant::agent::PlantAgentError>,
    >,
    controller_rx: tokio::sync::oneshot::Receiver<
        Result<ControllerRunReport, slidewire_controller::agent::ControllerAgentError>,
    >,
    sessions: [zenoh::Session; 2],
    link: Option<crate::link::LinkHandle>,
}

/// Starts a plant and a controller on loopback: the plant listens on `tcp/127.0.0.1:0`, the
/// controller connects to it (and listens too, for observers). The plant stops when its samples
/// are done or `stop` is set.
pub async fn start_pair(
    plant: PlantAgentConfig,
    controller: ControllerAgentConfig,
    stop: Arc<AtomicBool>,
) -> anyhow::Result<PairHandle> {
    start_pair_into(plant, controller, stop, None).await
}

/// [`start_pair`], the plant handing every sample to `sink` as it happens.
pub async fn start_pair_into(
    plant: PlantAgentConfig,
    controller: ControllerAgentConfig,
    stop: Arc<AtomicBool>,
    sink: Option<Box<dyn RecordSink>>,
) -> anyhow::Result<PairHandle> {
    start_pair_linked(plant, controller, stop, sink, None).await
}

/// [`start_pair_into`], the controller reaching the plant through a link emulator started with
/// `link` (its `listen` and `upstream` are set here: loopback, and the plant's endpoint). "Up"
/// is then the command path, "down" the state path. The controller is a client of the plant's
/// session (it listens nowhere and gossips nothing), so the two never meet past the link.
pub async fn start_pair_linked(
    plant: PlantAgentConfig,
    controller: ControllerAgentConfig,
    stop: Arc<AtomicBool>,
    sink: Option<Box<dyn RecordSink>>,
    link: Option<crate::link::LinkConfig>,
) -> anyhow::Result<PairHandle> {
    let plant_session = open_session(&SessionOptions::listening("tcp/127.0.0.1:0")).await?;
    let plant_endpoints = locators(&plant_session).await;
    anyhow::ensure!(!plant_endpoints.is_empty(), "the plant session has no listening endpoint");
    let (link, controller_opts) = match link {
        None => (
            None,
            SessionOptions {
                listen: vec!["tcp/127.0.0.1:0".into()],
                connect: plant_endpoints.clone(),
                ..SessionOptions::default()
            },
        ),
        Some(mut config) => {
            let upstream = plant_endpoints[0].trim_start_matches("tcp/").to_owned();
            config.listen = "127.0.0.1:0".to_owned();
            config.upstream = upstream;
            let handle = crate::link::spawn(config).await.context("starting the link")?;
            let at = format!("tcp/{}", handle.local_addr());
            // A client: a peer would learn the plant's own endpoint by gossip and connect to
            // it straight past the link.
            let opts = SessionOptions {
                mode: Some(slidewire_protocol::session::Mode::Client),
                ..SessionOptions::connecting([at])
            };
            (Some(handle), opts)
        }
    };
    let controller_session = open_session(&controller_opts).await?;
    let controller_endpoints = locators(&controller_session).await;
    let controller_stop = Arc::new(AtomicBool::new(false));
    let (plant_tx, plant_rx) = tokio::sync::oneshot::channel();
    let (ctrl_tx, controller_rx) = tokio::sync::oneshot::channel();
    {
        let (s, stop) = (controller_session.clone(), controller_stop.clone());
        std::thread::Builder::new()
            .name("controller".into())
            .spawn(move || {
                let _ = ctrl_tx.send(run_controller(&s, &controller, &stop));
            })
            .context("spawning the controller")?;
    }
    {
        let (s, stop) = (plant_session.clone(), stop.clone());
        std::thread::Builder::new()
            .name("plant".into())
            .spawn(move || {
                let _ = plant_tx.send(run_plant_into(&s, &plant, &stop, sink));
            })
            .context("spawning the plant")?;
    }
    Ok(PairHandle {
        plant_endpoints,
        controller_endpoints,
        stop,
        controller_stop,
        plant_rx,
        controller_rx,
        sessions: [plant_session, controller_session],
        link,
    })
}

impl PairHandle {
    /// Waits for the plant to finish (SIGINT/SIGTERM stop it early), then stops the controller.
    pub async fn join(self) -> anyhow::Result<PairOutcome> {
        let Self { stop, controller_stop, plant_rx, controller_rx, sessions, link, .. } = self;
        tokio::pin!(plant_rx);
        let plant_result = tokio::select! {
            r = &mut plant_rx => r,
            _ = shutdown_signal() => {
                info!("signal received: stopping");
                stop.store(true, Ordering::Relaxed);
                plant_rx.await
            }
        };
        controller_stop.store(true, Ordering::Relaxed);
        let controller_result = controller_rx.await;
        // The link first, then the controller's session: a controller left dialling a closed
        // plant through a live link would make the link log refused connections.
        if let Some(link) = link {
            link.shutdown().await;
        }
        for s in sessions.into_iter().rev() {
            let _ = s.close().await;
        }
        let plant = plant_result.context("the plant thread died")?;
        let controller = controller_result.context("the controller thread died")?;
        match (plant, controller) {
            (Ok(plant), Ok(controller)) => Ok(PairOutcome { plant, controller }),
            // A controller that refused the run is why the plant then found no controller: its
            // reason comes first.
            (Err(p), Err(c)) => Err(anyhow::anyhow!("{c} (and then the plant stopped: {p})")),
            (Err(p), Ok(_)) => Err(p.into()),
            (Ok(_), Err(c)) => Err(c.into()),
        }
    }
}

/// [`start_pair`], then [`PairHandle::join`].
pub async fn run_pair(
    plant: PlantAgentConfig,
    controller: ControllerAgentConfig,
    stop: Arc<AtomicBool>,
) -> anyhow::Result<PairOutcome> {
    start_pair(plant, controller, stop).await?.join().await
}

/// A dashboard agent running on its own session and thread.
pub struct DashboardHandle {
    control: Arc<DashboardControl>,
    rx: tokio::sync::oneshot::Receiver<
        Result<DashboardReport, slidewire_dashboard::agent::DashboardError>,
    >,
    session: zenoh::Session,
    output: Output,
}

/// Starts a dashboard connected to `endpoints`, recording everything under `prefix` into
/// `output`; returns once it listens (its liveliness token is declared).
pub async fn start_dashboard(
    endpoints: Vec<String>,
    prefix: &str,
    output: Output,
    recording_name: &str,
    laws: &Registry,
) -> anyhow::Result<DashboardHandle> {
    let session = open_session(&SessionOptions::connecting(endpoints)).await?;
    let mut config = DashboardConfig::new(prefix, output.clone());
    config.recording_name = recording_name.to_owned();
    config.laws = laws.clone();
    let control = Arc::new(DashboardControl::default());
    let (tx, rx) = tokio::sync::oneshot::channel();
    let (ready_tx, ready_rx) = std::sync::mpsc::channel();
    {
        let (s, control) = (session.clone(), control.clone());
        std::thread::Builder::new()
            .name("dashboard".into())
            .spawn(move || {
                let _ = tx.send(run_dashboard(&s, &config, &control, Some(ready_tx)));
            })
            .context("spawning the dashboard")?;
    }
    // Ready, or failed (the sender is dropped with an error in `rx`).
    let _ = tokio::task::spawn_blocking(move || {
        ready_rx.recv_timeout(std::time::Duration::from_secs(30))
    })
    .await;
    Ok(DashboardHandle { control, rx, session, output })
}

impl DashboardHandle {
    /// Stops the dashboard once every stream is recorded up to what is expected of it (nothing
    /// in flight is lost), and returns what it recorded.
    pub async fn finish(
        self,
        expect: Vec<Expected>,
    ) -> anyhow::Result<(RecordingReport, DashboardReport)> {
        self.control.stop_after(expect);
        let report = self.rx.await.context("the dashboard thread died")??;
        let _ = self.session.close().await;
        let output = self.output.describe();
        Ok((
            RecordingReport {
                output,
                bytes: report.file_bytes,
                accounting: report.accounting.clone(),
                queue_drops: report.queue_drops,
                malformed: report.malformed,
            },
            report,
        ))
    }
}

/// The agent configurations for `scenario`.
pub fn agent_configs(
    scenario: &Scenario,
    keys: &Keys,
    law: Law,
    params: ParamSet,
    mode: LoopMode,
) -> (PlantAgentConfig, ControllerAgentConfig) {
    let mut plant = PlantAgentConfig::new(keys.clone(), scenario.plant.clone(), scenario.samples());
    plant.nominal = scenario.nominal;
    plant.mode = mode;
    plant.safe_torque = scenario.safe_torque;
    plant.details_json = crate::recording::scenario_details(scenario);
    plant.scenario_toml = scenario.to_toml_string();
    let mut controller = ControllerAgentConfig::new(keys.clone(), law);
    controller.params = params;
    (plant, controller)
}

/// `slidewire demo`.
pub async fn demo(opts: &DemoOptions) -> anyhow::Result<Report<DemoNetwork>> {
    let params = load_params(opts.params.as_ref(), &opts.laws)?;
    let scenario = crate::commands::load_scenario(opts.scenario.as_deref(), opts.duration_s)?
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
            // Every stream, up to what its agent says it sent last.
            let expect = match &outcome {
                Ok(o) if !o.plant.interrupted => {
                    let last = sink.lock().ok().and_then(|s| s.last_k);
                    vec![Expected {
                        robot: opts.robot.clone(),
                        state: o.plant.network.last_state_k,
                        command: o.controller.last_command_k,
                        controller_telemetry: o.controller.last_telemetry_k,
                        plant_telemetry: last.or(Some(samples.saturating_sub(1))),
                    }]
                }
                _ => Vec::new(),
            };
            Some(d.finish(expect).await?)
        }
        None => None,
    };
    let outcome = outcome?;
    let spec = RunSpec::new(opts.law.clone(), opts.saturation_nm).on(opts.plant.clone());
    let (metrics, digest) = {
        let mut s = sink.lock().map_err(|_| anyhow::anyhow!("the plant's sink was poisoned"))?;
        (s.finish()?.0, s.digest)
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
