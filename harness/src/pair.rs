//! A plant and a controller agent on loopback, each with its own Zenoh session (optionally
//! through the link emulator), and a dashboard beside them: what `slidewire demo`, the real-time
//! sweep and the tests run.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::Context as _;
use serde::Serialize;
use slidewire_controller::agent::{ControllerAgentConfig, ControllerRunReport, run_controller};
use slidewire_controller::{Law, ParamSet, Registry};
use slidewire_dashboard::agent::Expected;
use slidewire_dashboard::{
    DashboardConfig, DashboardControl, DashboardReport, Output, run_dashboard,
};
use slidewire_plant::agent::{PlantAgentConfig, PlantRunReport, RecordSink, run_plant_into};
use slidewire_protocol::session::SessionOptions;
use slidewire_protocol::{Keys, LoopMode};
use slidewire_sim::scenario::Scenario;
use tracing::info;

use crate::session::{locators, open_session, shutdown_signal};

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
    /// Agent events (liveliness changes, run descriptions) it dropped for the same reason.
    pub queue_event_drops: u64,
    /// Payloads it could not decode.
    pub malformed: u64,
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
        Result<PlantRunReport, slidewire_plant::agent::PlantRunFailed>,
    >,
    controller_rx: tokio::sync::oneshot::Receiver<
        Result<ControllerRunReport, slidewire_controller::agent::ControllerAgentError>,
    >,
    sessions: [zenoh::Session; 2],
    link: Option<slidewire_link::LinkHandle>,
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
    link: Option<slidewire_link::LinkConfig>,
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
            let handle = slidewire_link::spawn(config).await.context("starting the link")?;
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
                queue_event_drops: report.queue_event_drops,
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
    plant.details_json = slidewire_dashboard::offline::scenario_details(scenario);
    plant.scenario_toml = scenario.to_toml_string();
    let mut controller = ControllerAgentConfig::new(keys.clone(), law);
    controller.params = params;
    (plant, controller)
}
