//! The networked commands: `slidewire plant`, `controller`, `router` and `dashboard` (each one
//! agent with its own Zenoh session), their printed summaries and `--json` reports.

use std::path::PathBuf;
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::Context as _;
use slidewire_controller::Registry;
use slidewire_controller::agent::{ControllerAgentConfig, ControllerRunReport, run_controllers};
use slidewire_harness::session::{
    learn_controller_name, locators, open_session, run_blocking_until_signal, shutdown_signal,
};
use slidewire_harness::sink::PlantSink;
use slidewire_plant::agent::{
    PlantAgentConfig, PlantRunFailed, PlantRunReport, RecordSink, run_plants,
};
use slidewire_protocol::plausible::is_signal_name;
use slidewire_protocol::session::SessionOptions;
use slidewire_protocol::session::priority::realtime_threads;
use slidewire_sim::scenario::Scenario;
use tracing::{info, warn};

use crate::report::{Report, ReportCommand, RobotEntry, RunEntry, metrics_lines, network_table};

/// `slidewire plant`: runs the plant agent of each robot in `configs` (one, or a lab of them
/// from one process: [`run_plants`]) until the scenario ends or a signal arrives. The `--json`
/// report has one run per robot, measured from the plant's samples; each controller's kind is
/// asked of the controller while the plant runs. `trace` is for a plant of one robot.
pub async fn plant(
    session_opts: &SessionOptions,
    configs: Vec<PlantAgentConfig>,
    scenario: &Scenario,
    json: Option<PathBuf>,
    trace: Option<PathBuf>,
    laws: &Registry,
) -> anyhow::Result<Vec<PlantRunReport>> {
    anyhow::ensure!(!configs.is_empty(), "no robot to serve");
    anyhow::ensure!(
        configs.len() == 1 || trace.is_none(),
        "--trace writes one robot's samples: give it to a plant of one robot"
    );
    let session = open_session(session_opts).await?;
    // --rt-priority: the loop puts its pacing thread there and the plant's others one below
    // (`PlantAgentConfig::rt_priority`).
    let names: Vec<String> = configs.iter().map(|c| c.keys.robot().to_owned()).collect();
    for l in locators(&session).await {
        println!("plant {} listening on {l}", names.join(","));
    }
    let plant_name = configs[0].model.name().to_owned();
    let plant_done = Arc::new(AtomicBool::new(false));
    let mut sinks = Vec::with_capacity(configs.len());
    let mut kinds = Vec::with_capacity(configs.len());
    let mut robots: Vec<(PlantAgentConfig, Option<Box<dyn RecordSink>>)> = Vec::new();
    for mut config in configs {
        // Metrics and trace are streamed: a run of any length keeps no per-sample records.
        config.record = false;
        let sink = Arc::new(std::sync::Mutex::new(PlantSink::new(
            scenario.reference.clone(),
            scenario.settling_tolerance_rad,
            trace.as_deref(),
        )?));
        kinds.push(json.is_some().then(|| {
            let (s, keys, done) = (session.clone(), config.keys.clone(), plant_done.clone());
            let auth = config.auth.clone();
            tokio::task::spawn_blocking(move || {
                learn_controller_name(&s, &keys, auth.as_ref(), &done)
            })
        }));
        let into: Box<dyn RecordSink> = Box::new(sink.clone());
        sinks.push(sink);
        robots.push((config, Some(into)));
    }
    let stop = Arc::new(AtomicBool::new(false));
    let s = session.clone();
    let result =
        run_blocking_until_signal("plant", stop, move |stop| run_plants(&s, robots, stop)).await;
    plant_done.store(true, Ordering::Relaxed);
    // However a run ended (done, a signal, the controller gone, a zenoh error, a panic), its
    // record is kept: the trace is closed with every row, the summary printed, the report
    // written with the error in it; an error then makes the exit status non-zero.
    let ended: Vec<(Option<PlantRunReport>, Option<anyhow::Error>)> = match result {
        Ok(runs) => runs
            .into_iter()
            .map(|run| match run {
                Ok(report) => (Some(report), None),
                Err(PlantRunFailed { error, report }) => {
                    (report.map(|r| *r), Some(anyhow::Error::new(error)))
                }
            })
            .collect(),
        Err(died) => {
            let why = format!("{died:#}");
            names.iter().map(|_| (None, Some(anyhow::anyhow!("{why}")))).collect()
        }
    };
    let lab = names.len() > 1;
    // Only a plant of one robot writes a trace.
    let mut trace_failed: Option<anyhow::Error> = None;
    let mut runs = Vec::new();
    let mut entries = Vec::new();
    for (((robot, (report, error)), sink), kind) in names.iter().zip(&ended).zip(&sinks).zip(kinds)
    {
        let (metrics, rows, trace_drops, ran) = {
            // Poisoned only by a panic in the sink itself: what it holds is still the run's.
            let mut sink = sink.lock().unwrap_or_else(std::sync::PoisonError::into_inner);
            let (metrics, rows) = sink.finish();
            (metrics, rows, sink.trace_drops, sink.last_k.is_some())
        };
        // A trace that could not be written fails the command, after the report is written
        // with the failure in it (and the run's own error, if it had one, first).
        let rows = rows.unwrap_or_else(|e| {
            tracing::error!("{e:#}");
            trace_failed = Some(e);
            None
        });
        let error = match (error, &trace_failed) {
            (Some(run), Some(trace)) => Some(format!("{run:#}; {trace:#}")),
            (Some(run), None) => Some(format!("{run:#}")),
            (None, Some(trace)) => Some(format!("{trace:#}")),
            (None, None) => None,
        };
        if ran {
            print!("{}", metrics_lines(&metrics, if lab { robot } else { "plant" }));
        }
        if let (false, Some(report)) = (lab, report) {
            print!("{}", network_table(&report.network));
        }
        if let (Some(path), Some(rows)) = (&trace, rows) {
            println!(
                "wrote {} ({rows} samples, {trace_drops} dropped by the writer)",
                path.display()
            );
        }
        let run = if ran && json.is_some() {
            // The task only fails if it panicked: then the kind is as unknown as if nobody
            // answered.
            let controller = match kind {
                Some(kind) => kind.await.ok().flatten(),
                None => None,
            };
            runs.push(RunEntry::measured_at_plant(
                &plant_name,
                controller,
                laws,
                scenario.plant.torque_limit_nm,
                metrics,
            ));
            Some(runs.len() - 1)
        } else {
            None
        };
        entries.push(RobotEntry {
            robot: robot.clone(),
            run,
            network: report.as_ref().map(|r| r.network.clone()),
            error,
        });
    }
    if lab {
        print!("{}", lab_table(&entries));
    }
    let failed: Vec<String> = entries
        .iter()
        .filter_map(|e| e.error.as_ref().map(|why| format!("robot `{}`: {why}", e.robot)))
        .collect();
    if let Some(path) = &json {
        let mut doc = Report::new(ReportCommand::Plant, scenario, None, runs);
        doc.interrupted = ended.iter().any(|(r, _)| r.as_ref().is_some_and(|r| r.interrupted));
        if lab {
            doc.error = (!failed.is_empty()).then(|| failed.join("; "));
            doc.robots = Some(entries);
        } else if let Some(only) = entries.pop() {
            (doc.network, doc.error) = (only.network, only.error);
        }
        doc.write_json(path).with_context(|| format!("writing --json {}", path.display()))?;
        println!("wrote {}", path.display());
    }
    let _ = session.close().await;
    let mut reports = Vec::with_capacity(ended.len());
    for (report, error) in ended {
        match (report, error) {
            (_, Some(error)) if !lab => return Err(error),
            (Some(report), None) => reports.push(report),
            (None, None) => anyhow::bail!("the plant's run left no report"),
            (_, Some(_)) => {}
        }
    }
    if let Some(e) = trace_failed {
        return Err(e);
    }
    if !failed.is_empty() {
        anyhow::bail!("{} of {} robots failed: {}", failed.len(), names.len(), failed.join("; "));
    }
    Ok(reports)
}

/// One line per robot of a plant serving several: what a lab's operator checks first.
fn lab_table(entries: &[RobotEntry<slidewire_plant::agent::NetworkReport>]) -> String {
    let mut out = format!(
        "{:<12} {:>8} {:>9} {:>9} {:>9} {:>10} {:>10} {:>9}\n",
        "robot", "samples", "misses", "late", "safe", "rtt p50", "rtt p99", "rejected"
    );
    for e in entries {
        match &e.network {
            Some(n) => {
                let pct = |x: u64| 100.0 * x as f64 / n.samples_run.max(1) as f64;
                out += &format!(
                    "{:<12} {:>8} {:>8.2}% {:>8.2}% {:>9} {:>8.0}µs {:>8.0}µs {:>9}\n",
                    e.robot,
                    n.samples_run,
                    pct(n.deadline_misses),
                    pct(n.late_commands),
                    n.safe_torque_periods,
                    n.rtt_us.p50_us,
                    n.rtt_us.p99_us,
                    n.messages_rejected
                );
            }
            None => out += &format!("{:<12} (did not run)\n", e.robot),
        }
        if let Some(why) = &e.error {
            out += &format!("{:<12} failed: {why}\n", "");
        }
    }
    out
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

/// `slidewire controller`: runs the controller agent of each robot in `configs` (one, or one
/// per robot of a lab from one process: [`run_controllers`]) until its plant leaves or a
/// signal arrives, and prints each one's counts.
pub async fn controller(
    session_opts: &SessionOptions,
    configs: Vec<ControllerAgentConfig>,
    rt_priority: Option<u8>,
) -> anyhow::Result<Vec<ControllerRunReport>> {
    let session = open_session(session_opts).await?;
    // --rt-priority: every thread of the controller (zenoh's among them; threads spawned later
    // inherit it) in SCHED_FIFO; refused, it runs in the ordinary class.
    if let Some(p) = rt_priority {
        match realtime_threads(p) {
            Ok(n) => info!(priority = p, threads = n, "controller: its threads in SCHED_FIFO"),
            Err(e) => warn!("controller: {e}; its threads run in the ordinary class"),
        }
    }
    let names: Vec<String> = configs.iter().map(|c| c.keys.robot().to_owned()).collect();
    for l in locators(&session).await {
        println!("controller {} listening on {l}", names.join(","));
    }
    let stop = Arc::new(AtomicBool::new(false));
    let s = session.clone();
    let runs = run_blocking_until_signal("controller", stop, move |stop| {
        run_controllers(&s, &configs, stop)
    })
    .await?;
    let mut reports = Vec::with_capacity(runs.len());
    let mut failed = Vec::new();
    for (robot, run) in names.iter().zip(runs) {
        match run {
            Ok(report) => {
                let who = if names.len() > 1 { format!(" of {robot}") } else { String::new() };
                println!(
                    "controller {}{who}: {} states received, {} rejected, {} missed, {} law steps ({} shadow), {} commands sent, {} dropped by injection, {} takeovers, {} memory adoptions, {} runs; refused as not this run's: {} jumping ahead, {} impossible motions, {} from a second source; {} unauthenticated",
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
                reports.push(report);
            }
            Err(e) if names.len() == 1 => {
                let _ = session.close().await;
                return Err(e.into());
            }
            Err(e) => failed.push(format!("robot `{robot}`: {e}")),
        }
    }
    let _ = session.close().await;
    if !failed.is_empty() {
        anyhow::bail!(
            "{} of {} controllers failed: {}",
            failed.len(),
            names.len(),
            failed.join("; ")
        );
    }
    Ok(reports)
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
