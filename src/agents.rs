//! The networked commands: `slidewire plant` and `slidewire controller` (each one agent with its
//! own Zenoh session), and the helpers the demo shares with them.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::Context as _;
use slidewire_controller::Registry;
use slidewire_controller::agent::{ControllerAgentConfig, ControllerRunReport, run_controller};
use slidewire_plant::agent::{
    NetworkReport, PlantAgentConfig, PlantRecord, PlantRunReport, RecordSink, run_plant_into,
};
use slidewire_protocol::plausible::is_signal_name;
use slidewire_protocol::session::{SessionOptions, fetch_run_info};
use slidewire_protocol::{AgentKind, Keys};
use tracing::{debug, info};

use crate::metrics::{Metrics, MetricsAccumulator};
use crate::report::{Report, ReportCommand, RunEntry};
use crate::scenario::Scenario;

/// How long one query for the controller's run description waits for answers.
const CONTROLLER_INFO_TIMEOUT: std::time::Duration = std::time::Duration::from_millis(500);

/// Pause between two queries for the controller's run description when nobody answered.
const CONTROLLER_INFO_RETRY: std::time::Duration = std::time::Duration::from_millis(20);

/// Opens a zenoh session for `opts`. A client waits for its router inside `zenoh::open` (up to
/// its `connect/timeout_ms`): say so first, and say what to check when it fails.
pub async fn open_session(opts: &SessionOptions) -> anyhow::Result<zenoh::Session> {
    let config = opts.to_config().context("building the zenoh configuration")?;
    let mode = config.get_json("mode").unwrap_or_default().trim_matches('"').to_owned();
    let dialling = config.get_json("connect/endpoints").unwrap_or_default();
    if mode == "client" {
        info!("client session: connecting to a router at {dialling}");
    }
    let session = zenoh::open(config).await.map_err(|e| {
        let hint = if mode == "client" {
            format!(
                "; a client needs a router listening at {dialling}: check that `slidewire router` \
                 (or zenohd) runs there, that this host reaches that address and port, and, with \
                 TLS or passwords, the certificates and credentials"
            )
        } else {
            String::new()
        };
        anyhow::anyhow!("cannot open the zenoh session ({mode} mode): {e}{hint}")
    })?;
    debug!("{}", slidewire_protocol::session::Reach::of(&session));
    Ok(session)
}

/// The endpoints a session listens on (`tcp/127.0.0.1:41235`, …).
pub async fn locators(session: &zenoh::Session) -> Vec<String> {
    session.info().locators().await.iter().map(ToString::to_string).collect()
}

/// Resolves when SIGINT or SIGTERM arrives.
pub async fn shutdown_signal() {
    let ctrl_c = tokio::signal::ctrl_c();
    #[cfg(unix)]
    {
        match tokio::signal::unix::signal(tokio::signal::unix::SignalKind::terminate()) {
            Ok(mut term) => {
                tokio::select! {
                    _ = ctrl_c => {}
                    _ = term.recv() => {}
                }
            }
            Err(_) => {
                let _ = ctrl_c.await;
            }
        }
    }
    #[cfg(not(unix))]
    {
        let _ = ctrl_c.await;
    }
}

/// Runs `work` on its own OS thread (agents' loops are blocking), setting its stop flag on
/// SIGINT/SIGTERM, and returns its result.
pub async fn run_blocking_until_signal<T, F>(
    name: &str,
    stop: Arc<AtomicBool>,
    work: F,
) -> anyhow::Result<T>
where
    T: Send + 'static,
    F: FnOnce(&AtomicBool) -> T + Send + 'static,
{
    let (tx, rx) = tokio::sync::oneshot::channel();
    let flag = stop.clone();
    std::thread::Builder::new()
        .name(name.to_owned())
        .spawn(move || {
            let _ = tx.send(work(&flag));
        })
        .context("spawning the agent thread")?;
    tokio::pin!(rx);
    tokio::select! {
        result = &mut rx => result.context("the agent thread died"),
        _ = shutdown_signal() => {
            info!("signal received: stopping");
            stop.store(true, Ordering::Relaxed);
            rx.await.context("the agent thread died")
        }
    }
}

/// Metrics of a networked run, from the plant's records, with the same code as offline runs.
pub fn metrics_of(records: &[PlantRecord], scenario: &Scenario) -> Metrics {
    let mut acc = MetricsAccumulator::new(scenario.settling_tolerance_rad);
    for r in records {
        let e = r.q - scenario.reference.sample(r.t_s).q;
        acc.push(r.t_s, &e, &r.tau_applied_nm);
    }
    acc.finish()
}

/// The network summary printed at the end of a run.
pub fn network_table(n: &NetworkReport) -> String {
    let row = |name: &str, d: &slidewire_protocol::DelaySummary| {
        format!(
            "{name:<22} {:>8} {:>9.1} {:>9.1} {:>9.1} {:>9.1}\n",
            d.count, d.p50_us, d.p90_us, d.p99_us, d.max_us
        )
    };
    let mut out = format!(
        "{:<22} {:>8} {:>9} {:>9} {:>9} {:>9}\n",
        "delay (µs)", "count", "p50", "p90", "p99", "max"
    );
    out += &row("round trip", &n.rtt_us);
    out += &row("one way, state", &n.one_way_state_us);
    out += &row("one way, command", &n.one_way_cmd_us);
    if let Some(l) = &n.period_lateness_us {
        out += &row("period lateness", l);
    }
    out += &format!(
        "mode {}, run {}: {} states sent, {} commands received, {} missed, {} rejected ({}), {} dropped by injection, {} by the command queue\n",
        n.mode,
        n.run_id,
        n.messages_sent,
        n.messages_received,
        n.commands_missed,
        n.messages_rejected,
        n.rejected,
        n.injected_drops,
        n.command_queue_drops
    );
    out += &format!(
        "controllers bound {} time(s), unbound {} time(s), bound at the end: {}\n",
        n.controller_bindings,
        n.unbindings,
        n.bound_controller.as_deref().unwrap_or("none")
    );
    out += &format!(
        "deadline misses {}, late commands {}, lockstep timeouts {}, watchdog trips {}, safe-torque periods {}; {:.0} steps/s over {:.2} s\n",
        n.deadline_misses,
        n.late_commands,
        n.timeouts,
        n.watchdog_trips,
        n.safe_torque_periods,
        n.steps_per_s,
        n.wall_time_s
    );
    out
}

/// Asks the controller of `keys`' robot which law it runs (its run description on
/// `<prefix>/<robot>/info/controller`), again and again until it answers or `done` is set (one
/// last try after that); `None` if no controller answered with a name that can be a law's
/// (1 to 32 characters of `[A-Za-z0-9_-]`: it goes into reports and file names).
fn learn_controller_name(
    session: &zenoh::Session,
    keys: &Keys,
    done: &AtomicBool,
) -> Option<String> {
    let selector = keys.info(AgentKind::Controller);
    loop {
        let last_try = done.load(Ordering::Relaxed);
        match fetch_run_info(session, &selector, CONTROLLER_INFO_TIMEOUT) {
            Ok(replies) => {
                let name = replies
                    .into_iter()
                    .find_map(|r| r.ok().and_then(|info| info.controller))
                    .filter(|name| is_signal_name(name));
                if name.is_some() {
                    return name;
                }
            }
            Err(e) => debug!(robot = keys.robot(), "asking the controller for its kind: {e}"),
        }
        if last_try {
            return None;
        }
        // fetch_run_info returns at once when nobody answers: pace the retries.
        std::thread::sleep(CONTROLLER_INFO_RETRY);
    }
}

/// `slidewire plant`: runs the plant agent until the scenario ends or a signal arrives. The
/// `--json` report has one run, measured from the plant's samples; the controller's kind is
/// asked of the controller while the plant runs.
pub async fn plant(
    session_opts: &SessionOptions,
    config: PlantAgentConfig,
    scenario: &Scenario,
    json: Option<PathBuf>,
    trace: Option<PathBuf>,
    laws: &Registry,
) -> anyhow::Result<PlantRunReport> {
    let session = open_session(session_opts).await?;
    for l in locators(&session).await {
        println!("plant {} listening on {l}", config.keys.robot());
    }
    let plant_name = config.model.name().to_owned();
    // Metrics and trace are streamed: a run of any length keeps no per-sample records.
    let mut config = config;
    config.record = false;
    let sink = Arc::new(std::sync::Mutex::new(crate::sink::PlantSink::new(
        scenario.reference.clone(),
        scenario.settling_tolerance_rad,
        trace.as_deref(),
    )?));
    let plant_done = Arc::new(AtomicBool::new(false));
    let controller_kind = json.is_some().then(|| {
        let (s, keys, done) = (session.clone(), config.keys.clone(), plant_done.clone());
        tokio::task::spawn_blocking(move || learn_controller_name(&s, &keys, &done))
    });
    let stop = Arc::new(AtomicBool::new(false));
    let s = session.clone();
    let into: Box<dyn RecordSink> = Box::new(sink.clone());
    let result = run_blocking_until_signal("plant", stop, move |stop| {
        run_plant_into(&s, &config, stop, Some(into))
    })
    .await;
    plant_done.store(true, Ordering::Relaxed);
    let report = result??;
    let (metrics, rows, trace_drops) = {
        let mut sink = sink.lock().map_err(|_| anyhow::anyhow!("the plant's sink was poisoned"))?;
        let (metrics, rows) = sink.finish()?;
        (metrics, rows, sink.trace_drops)
    };
    print!("{}", crate::report::metrics_lines(&metrics, "plant"));
    print!("{}", network_table(&report.network));
    if let (Some(path), Some(rows)) = (&trace, rows) {
        println!("wrote {} ({rows} samples, {trace_drops} dropped by the writer)", path.display());
    }
    if let (Some(path), Some(kind)) = (&json, controller_kind) {
        // The task only fails if it panicked: then the kind is as unknown as if nobody answered.
        let controller = kind.await.ok().flatten();
        let run = RunEntry::measured_at_plant(
            &plant_name,
            controller,
            laws,
            scenario.plant.torque_limit_nm,
            metrics,
        );
        let mut doc = Report::new(ReportCommand::Plant, scenario, None, vec![run]);
        doc.network = Some(report.network.clone());
        doc.interrupted = report.interrupted;
        doc.write_json(path).with_context(|| format!("writing --json {}", path.display()))?;
        println!("wrote {}", path.display());
    }
    let _ = session.close().await;
    Ok(report)
}

/// `slidewire router`: a router-mode session until SIGINT/SIGTERM. Without a configuration
/// file and without `listen`, it listens where `zenohd` does by default, `tcp/0.0.0.0:7447`.
pub async fn router(
    config_file: Option<PathBuf>,
    mut listen: Vec<String>,
    connect: Vec<String>,
) -> anyhow::Result<()> {
    if listen.is_empty() && config_file.is_none() {
        listen.push("tcp/0.0.0.0:7447".to_owned());
    }
    let opts = SessionOptions {
        config_file,
        mode: Some(slidewire_protocol::session::Mode::Router),
        listen,
        connect,
        ..SessionOptions::default()
    };
    let session = open_session(&opts).await?;
    for l in locators(&session).await {
        println!("router listening on {l}");
    }
    info!(zid = %session.zid(), "router running; SIGINT or SIGTERM stops it");
    shutdown_signal().await;
    info!("signal received: stopping");
    let _ = session.close().await;
    Ok(())
}

/// `slidewire controller`: runs the controller agent until the plant leaves or a signal arrives.
pub async fn controller(
    session_opts: &SessionOptions,
    config: ControllerAgentConfig,
) -> anyhow::Result<ControllerRunReport> {
    let session = open_session(session_opts).await?;
    for l in locators(&session).await {
        println!("controller {} listening on {l}", config.keys.robot());
    }
    let stop = Arc::new(AtomicBool::new(false));
    let s = session.clone();
    let report = run_blocking_until_signal("controller", stop, move |stop| {
        run_controller(&s, &config, stop)
    })
    .await??;
    println!(
        "controller {}: {} states received, {} rejected, {} missed, {} law steps ({} shadow), {} commands sent, {} dropped by injection, {} takeovers, {} runs",
        report.controller_id,
        report.states_received,
        report.states_rejected,
        report.states_missed,
        report.steps,
        report.shadow_steps,
        report.commands_sent,
        report.injected_drops,
        report.takeovers,
        report.runs
    );
    let _ = session.close().await;
    Ok(report)
}

/// Where `slidewire dashboard` records: `--rrd`, `--viewer`, and whether the file gets its
/// footer (`--no-footer`).
#[derive(Clone, Debug)]
pub struct DashboardDestination {
    /// The `.rrd` file (default: named after the robot and its controller, or the prefix).
    pub rrd: Option<PathBuf>,
    /// A running viewer to stream to instead.
    pub viewer: Option<String>,
    /// Write the footer (its chunk index grows with the run).
    pub footer: bool,
}

/// `slidewire dashboard`: records until SIGINT/SIGTERM, then prints the accounting.
pub async fn dashboard(
    session_opts: &SessionOptions,
    prefix: &str,
    robots: Vec<String>,
    destination: DashboardDestination,
    flush_every: std::time::Duration,
    laws: &Registry,
) -> anyhow::Result<slidewire_dashboard::DashboardReport> {
    let DashboardDestination { rrd, viewer, footer } = destination;
    use slidewire_dashboard::agent::{default_rrd_path, report_text, utc_stamp};
    use slidewire_dashboard::{DashboardConfig, DashboardControl, Output, run_dashboard};
    slidewire_protocol::keys::validate_prefix(prefix)?;
    for r in &robots {
        slidewire_protocol::keys::validate_robot(r)?;
    }
    let session = open_session(session_opts).await?;
    for l in locators(&session).await {
        println!("dashboard listening on {l}");
    }
    let file = |p: PathBuf| if footer { Output::File(p) } else { Output::FileWithoutFooter(p) };
    let output = match (viewer, rrd) {
        (Some(url), _) => Output::Viewer(url),
        (None, Some(path)) => file(path),
        (None, None) => file(match robots.as_slice() {
            [robot] => {
                // Name the file after the controller, if the robot's controller answers.
                let selector = slidewire_protocol::Keys::new(prefix, robot)?
                    .info(slidewire_protocol::AgentKind::Controller);
                let s = session.clone();
                let controller = tokio::task::spawn_blocking(move || {
                    slidewire_protocol::session::fetch_run_info(
                        &s,
                        &selector,
                        std::time::Duration::from_secs(2),
                    )
                })
                .await
                .ok()
                .and_then(Result::ok)
                .and_then(|replies| {
                    // Only a name of `[A-Za-z0-9_-]` goes into the file name: nothing from the
                    // network becomes a path unchecked.
                    replies.into_iter().find_map(|r| {
                        let name = r.ok()?.controller?;
                        is_signal_name(&name).then_some(name)
                    })
                })
                .unwrap_or_else(|| "unknown".to_owned());
                default_rrd_path(robot, &controller, std::time::SystemTime::now())
            }
            _ => PathBuf::from("recordings").join(format!(
                "{}-{}.rrd",
                prefix.replace('/', "_"),
                utc_stamp(std::time::SystemTime::now())
            )),
        }),
    };
    let mut config = DashboardConfig::new(prefix, output.clone());
    config.robots = robots;
    config.flush_every = flush_every;
    config.laws = laws.clone();
    let control = Arc::new(DashboardControl::default());
    let (tx, rx) = tokio::sync::oneshot::channel();
    {
        let (s, control) = (session.clone(), control.clone());
        std::thread::Builder::new()
            .name("dashboard".into())
            .spawn(move || {
                let _ = tx.send(run_dashboard(&s, &config, &control, None));
            })
            .context("spawning the dashboard")?;
    }
    println!("dashboard recording to {}", output.describe());
    tokio::pin!(rx);
    let report = tokio::select! {
        r = &mut rx => r,
        _ = shutdown_signal() => {
            info!("signal received: closing the recording");
            control.stop();
            rx.await
        }
    }
    .context("the dashboard thread died")??;
    // A restarted plant started a new recording: the earlier ones first.
    for (file, accounting) in &report.earlier_recordings {
        print!("{}", slidewire_dashboard::recorder::accounting_text(accounting, ""));
        println!("wrote {file} (an earlier run)");
    }
    print!("{}", report_text(&report));
    if report.late_run_messages > 0 {
        println!("{} late messages of an ended run were dropped", report.late_run_messages);
    }
    if output.path().is_some() {
        let p = &report.output;
        println!("wrote {p} (open it with `rerun {p}`)");
        if !footer {
            println!("no footer: add one with `rerun rrd optimize {p} -o <out.rrd>`");
        }
    }
    let _ = session.close().await;
    Ok(report)
}
