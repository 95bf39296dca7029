//! The networked commands: `slidewire plant`, `controller`, `router` and `dashboard` (each one
//! agent with its own Zenoh session), their printed summaries and `--json` reports.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::Context as _;
use slidewire_controller::Registry;
use slidewire_controller::agent::{ControllerAgentConfig, ControllerRunReport, run_controller};
use slidewire_harness::session::{
    learn_controller_name, locators, open_session, run_blocking_until_signal, shutdown_signal,
};
use slidewire_harness::sink::PlantSink;
use slidewire_plant::agent::{
    PlantAgentConfig, PlantRunFailed, PlantRunReport, RecordSink, run_plant_into,
};
use slidewire_protocol::plausible::is_signal_name;
use slidewire_protocol::session::SessionOptions;
use slidewire_sim::scenario::Scenario;
use tracing::info;

use crate::report::{Report, ReportCommand, RunEntry, metrics_lines, network_table};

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
    let sink = Arc::new(std::sync::Mutex::new(PlantSink::new(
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
    // However the run ended (done, a signal, the controller gone, a zenoh error, a panic), its
    // record is kept: the trace is closed with every row, the summary printed, the report
    // written with the error in it; the error then makes the exit status non-zero.
    let (report, error) = match result {
        Ok(Ok(report)) => (Some(report), None),
        Ok(Err(PlantRunFailed { error, report })) => {
            (report.map(|r| *r), Some(anyhow::Error::new(error)))
        }
        Err(died) => (None, Some(died)),
    };
    let (metrics, rows, trace_drops, ran) = {
        // Poisoned only by a panic in the sink itself: what it holds is still the run's.
        let mut sink = sink.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
        let (metrics, rows) = sink.finish()?;
        (metrics, rows, sink.trace_drops, sink.last_k.is_some())
    };
    if ran {
        print!("{}", metrics_lines(&metrics, "plant"));
    }
    if let Some(report) = &report {
        print!("{}", network_table(&report.network));
    }
    if let (Some(path), Some(rows)) = (&trace, rows) {
        println!("wrote {} ({rows} samples, {trace_drops} dropped by the writer)", path.display());
    }
    if let (Some(path), Some(kind)) = (&json, controller_kind) {
        // The task only fails if it panicked: then the kind is as unknown as if nobody answered.
        let controller = kind.await.ok().flatten();
        let runs = if ran {
            vec![RunEntry::measured_at_plant(
                &plant_name,
                controller,
                laws,
                scenario.plant.torque_limit_nm,
                metrics,
            )]
        } else {
            Vec::new()
        };
        let mut doc = Report::new(ReportCommand::Plant, scenario, None, runs);
        doc.network = report.as_ref().map(|r| r.network.clone());
        doc.interrupted = report.as_ref().is_some_and(|r| r.interrupted);
        doc.error = error.as_ref().map(|e| format!("{e:#}"));
        doc.write_json(path).with_context(|| format!("writing --json {}", path.display()))?;
        println!("wrote {}", path.display());
    }
    let _ = session.close().await;
    match (report, error) {
        (Some(report), None) => Ok(report),
        (_, Some(error)) => Err(error),
        (None, None) => anyhow::bail!("the plant's run left no report"),
    }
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
    crate::refusals::log_summary();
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
        "controller {}: {} states received, {} rejected, {} missed, {} law steps ({} shadow), {} commands sent, {} dropped by injection, {} takeovers, {} memory adoptions, {} runs; refused as not this run's: {} jumping ahead, {} impossible motions, {} from a second source; {} unauthenticated",
        report.controller_id,
        report.states_received,
        report.states_rejected,
        report.states_missed,
        report.steps,
        report.shadow_steps,
        report.commands_sent,
        report.injected_drops,
        report.takeovers,
        report.memory_adoptions,
        report.runs,
        report.states_jumping_ahead,
        report.states_impossible_motion,
        report.states_second_source,
        report.states_unauthenticated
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
                        None,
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
    if report.unconfirmed_run_messages > 0 {
        println!(
            "{} messages of runs the plant did not confirm were refused (see the recording's events)",
            report.unconfirmed_run_messages
        );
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
