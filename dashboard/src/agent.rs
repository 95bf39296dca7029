//! The dashboard agent: subscribes to everything of one or more robots under a prefix and
//! records it with the [`Recorder`].
//!
//! Zenoh's receive path is never blocked: the subscription callbacks only copy the payload into a
//! bounded queue with `try_send` (a full queue drops the sample and counts it); decoding and
//! logging happen on the agent's own thread. The recording is flushed at least every
//! `flush_every` (default 1 s), so a dashboard killed mid-run leaves a file readable up to its
//! last flush; on a clean stop (SIGINT/SIGTERM → `stop`) the recording is closed properly.

use std::collections::{BTreeMap, BTreeSet};
use std::path::{Path, PathBuf};
use std::sync::Arc;
use std::sync::atomic::{AtomicBool, AtomicU64, Ordering};
use std::sync::mpsc::{RecvTimeoutError, SyncSender, TrySendError};
use std::time::{Duration, Instant, SystemTime, UNIX_EPOCH};

use slidewire_protocol::keys::{self, Topic};
use slidewire_protocol::session::{fetch_run_info, now_unix_ns};
use slidewire_protocol::{
    AgentKind, Command, ControllerTelemetry, PlantTelemetry, StateSample, decode,
};
use tracing::{debug, info, warn};
use zenoh::Wait as _;
use zenoh::sample::SampleKind;

use crate::recorder::{Output, RecordError, Recorder, RobotAccounting, accounting_text};

/// Everything the dashboard needs.
#[derive(Clone, Debug)]
pub struct DashboardConfig {
    /// Key prefix.
    pub prefix: String,
    /// Robots to record (empty: every robot under the prefix).
    pub robots: Vec<String>,
    /// Where to write.
    pub output: Output,
    /// Flush the recording at least this often.
    pub flush_every: Duration,
    /// Capacity of the queue between zenoh's callbacks and the recorder, messages.
    pub queue_capacity: usize,
    /// Recording name shown by the viewer.
    pub recording_name: String,
}

impl DashboardConfig {
    /// Defaults for `prefix` and `output`.
    pub fn new(prefix: &str, output: Output) -> Self {
        Self {
            prefix: prefix.to_owned(),
            robots: Vec::new(),
            output,
            flush_every: Duration::from_secs(1),
            queue_capacity: 1 << 17,
            recording_name: "slidewire".to_owned(),
        }
    }
}

/// What a dashboard run recorded.
#[derive(Clone, Debug, Default)]
pub struct DashboardReport {
    /// Samples, gaps and disorder per robot and stream.
    pub accounting: BTreeMap<String, RobotAccounting>,
    /// Samples dropped because the queue was full (the recorder could not keep up).
    pub queue_drops: u64,
    /// Payloads that did not decode.
    pub malformed: u64,
    /// The most messages ever waiting in the queue at a flush (how far behind the recorder was).
    pub max_queue_depth: u64,
    /// Size of the file written, bytes.
    pub file_bytes: Option<u64>,
    /// Wall time recorded, s.
    pub wall_time_s: f64,
}

/// The dashboard failed.
#[derive(Debug, thiserror::Error)]
pub enum DashboardError {
    /// The recording could not be created or written.
    #[error(transparent)]
    Record(#[from] RecordError),
    /// A zenoh declaration failed.
    #[error("zenoh: {0}")]
    Zenoh(String),
}

fn zerr(e: impl std::fmt::Display) -> DashboardError {
    DashboardError::Zenoh(e.to_string())
}

/// What zenoh's callbacks hand to the recorder thread. Kept small (the rare run description is
/// boxed): the bounded queue allocates `queue_capacity` slots of this size up front.
enum Event {
    Sample { key: String, bytes: Vec<u8>, arrival_ns: u64 },
    Alive { key: String, alive: bool },
    Info(Box<slidewire_protocol::RunInfo>),
}

/// `recordings/<robot>-<controller>-<UTC time>.rrd`, e.g.
/// `recordings/arm1-anfsmc-as-20261214T172300Z.rrd`.
pub fn default_rrd_path(robot: &str, controller: &str, at: SystemTime) -> PathBuf {
    PathBuf::from("recordings").join(format!("{robot}-{controller}-{}.rrd", utc_stamp(at)))
}

/// `YYYYMMDDThhmmssZ` for `at` (proleptic Gregorian, UTC).
pub fn utc_stamp(at: SystemTime) -> String {
    let secs = at.duration_since(UNIX_EPOCH).map_or(0, |d| d.as_secs());
    let (days, rem) = ((secs / 86_400) as i64, secs % 86_400);
    // Days since 1970-01-01 to a civil date (H. Hinnant's algorithm).
    let z = days + 719_468;
    let era = z.div_euclid(146_097);
    let doe = z.rem_euclid(146_097);
    let yoe = (doe - doe / 1460 + doe / 36_524 - doe / 146_096) / 365;
    let doy = doe - (365 * yoe + yoe / 4 - yoe / 100);
    let mp = (5 * doy + 2) / 153;
    let day = doy - (153 * mp + 2) / 5 + 1;
    let month = if mp < 10 { mp + 3 } else { mp - 9 };
    let year = yoe + era * 400 + i64::from(month <= 2);
    format!("{year:04}{month:02}{day:02}T{:02}{:02}{:02}Z", rem / 3600, rem % 3600 / 60, rem % 60)
}

/// How a dashboard is told to stop.
#[derive(Debug, Default)]
pub struct DashboardControl {
    stop: AtomicBool,
    expect: std::sync::Mutex<Vec<(String, u64)>>,
}

impl DashboardControl {
    /// Stop now (what is already queued is still recorded).
    pub fn stop(&self) {
        self.stop.store(true, Ordering::Relaxed);
    }

    /// Stop once every `(robot, k)` has been recorded up to sample `k` on its state and plant
    /// telemetry streams (or after `DRAIN_TIMEOUT`): nothing in flight is lost.
    pub fn stop_after(&self, expect: Vec<(String, u64)>) {
        if let Ok(mut e) = self.expect.lock() {
            *e = expect;
        }
        self.stop();
    }

    fn stopping(&self) -> bool {
        self.stop.load(Ordering::Relaxed)
    }

    fn drained(&self, recorder: &Recorder) -> bool {
        let Ok(expect) = self.expect.lock() else { return true };
        let acc = recorder.accounting();
        expect.iter().all(|(robot, k)| {
            acc.get(robot).is_some_and(|a| {
                a.state.last_k().is_some_and(|l| l >= *k)
                    && a.plant_telemetry.last_k().is_some_and(|l| l >= *k)
            })
        })
    }
}

/// How long a stopping dashboard waits for expected samples still in flight.
pub const DRAIN_TIMEOUT: Duration = Duration::from_secs(5);

/// Runs the dashboard until `control` stops it. `ready` is signalled once the subscriptions are
/// declared (agents that wait for a dashboard see its liveliness token after that).
pub fn run_dashboard(
    session: &zenoh::Session,
    config: &DashboardConfig,
    control: &DashboardControl,
    ready: Option<std::sync::mpsc::Sender<()>>,
) -> Result<DashboardReport, DashboardError> {
    let mut recorder = Recorder::create(&config.output, &config.recording_name, true)?;
    let (tx, rx) = std::sync::mpsc::sync_channel::<Event>(config.queue_capacity);
    let drops = Arc::new(AtomicU64::new(0));
    let queued = Arc::new(AtomicU64::new(0));
    let push = {
        let (drops, queued) = (drops.clone(), queued.clone());
        move |tx: &SyncSender<Event>, e: Event| match tx.try_send(e) {
            Ok(()) => {
                queued.fetch_add(1, Ordering::Relaxed);
            }
            Err(TrySendError::Full(_)) => {
                drops.fetch_add(1, Ordering::Relaxed);
            }
            Err(TrySendError::Disconnected(_)) => {}
        }
    };
    let data_sub = {
        let (tx, push) = (tx.clone(), push.clone());
        session
            .declare_subscriber(keys::all_robots(&config.prefix))
            .callback(move |s| {
                let e = Event::Sample {
                    key: s.key_expr().as_str().to_owned(),
                    bytes: s.payload().to_bytes().into_owned(),
                    arrival_ns: now_unix_ns(),
                };
                push(&tx, e);
            })
            .wait()
            .map_err(zerr)?
    };
    let alive_sub = {
        let (tx, push) = (tx.clone(), push.clone());
        session
            .liveliness()
            .declare_subscriber(keys::all_alive(&config.prefix))
            .history(true)
            .callback(move |s| {
                let e = Event::Alive {
                    key: s.key_expr().as_str().to_owned(),
                    alive: s.kind() == SampleKind::Put,
                };
                push(&tx, e);
            })
            .wait()
            .map_err(zerr)?
    };
    // Declared after the subscriptions: an agent that sees this token knows we listen.
    let _token = session
        .liveliness()
        .declare_token(keys::dashboard_alive(&config.prefix, &session.zid().to_string()))
        .wait()
        .map_err(zerr)?;
    if let Some(r) = ready {
        let _ = r.send(());
    }
    info!(prefix = config.prefix, output = ?config.output, "dashboard recording");
    let started = Instant::now();
    let mut state = Loop { config, session, tx, push, asked: BTreeSet::new(), malformed: 0 };
    let mut next_flush = Instant::now() + config.flush_every;
    let mut drain_deadline = None;
    let (mut handled, mut max_depth) = (0u64, 0u64);
    loop {
        if control.stopping() {
            let deadline = *drain_deadline.get_or_insert_with(|| Instant::now() + DRAIN_TIMEOUT);
            if control.drained(&recorder) {
                break;
            }
            if Instant::now() >= deadline {
                warn!("stopping before every expected sample arrived");
                break;
            }
        }
        let wait =
            next_flush.saturating_duration_since(Instant::now()).min(Duration::from_millis(100));
        match rx.recv_timeout(wait) {
            Ok(e) => {
                handled += 1;
                state.handle(&mut recorder, e);
            }
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => break,
        }
        if Instant::now() >= next_flush {
            // How far behind the recorder is (messages queued, not yet logged).
            max_depth = max_depth.max(queued.load(Ordering::Relaxed).saturating_sub(handled));
            if let Err(e) = recorder.flush() {
                warn!("flushing the recording failed: {e}");
            }
            next_flush += config.flush_every;
        }
    }
    // Whatever arrived before the stop is still recorded.
    drop(data_sub);
    drop(alive_sub);
    while let Ok(e) = rx.try_recv() {
        state.handle(&mut recorder, e);
    }
    let queue_drops = drops.load(Ordering::Relaxed);
    let extra = format!(
        "dashboard: {queue_drops} samples dropped (queue full), {} malformed payloads, at most {max_depth} messages queued\n",
        state.malformed
    );
    let malformed = state.malformed;
    let accounting = recorder.finish(&extra)?;
    let file_bytes = config.output.path().and_then(file_size);
    Ok(DashboardReport {
        accounting,
        queue_drops,
        malformed,
        max_queue_depth: max_depth,
        file_bytes,
        wall_time_s: started.elapsed().as_secs_f64(),
    })
}

fn file_size(p: &Path) -> Option<u64> {
    std::fs::metadata(p).ok().map(|m| m.len())
}

struct Loop<'a, P> {
    config: &'a DashboardConfig,
    session: &'a zenoh::Session,
    tx: SyncSender<Event>,
    push: P,
    asked: BTreeSet<String>,
    malformed: u64,
}

impl<P: Fn(&SyncSender<Event>, Event) + Clone + Send + 'static> Loop<'_, P> {
    fn wanted(&self, robot: &str) -> bool {
        self.config.robots.is_empty() || self.config.robots.iter().any(|r| r == robot)
    }

    /// Asks (on a helper thread) for the run descriptions of `robot`.
    fn ask_info(&mut self, robot: &str, force: bool) {
        if !force && !self.asked.insert(robot.to_owned()) {
            return;
        }
        self.asked.insert(robot.to_owned());
        let (session, tx, push) = (self.session.clone(), self.tx.clone(), self.push.clone());
        let selector = format!("{}/{robot}/info/*", self.config.prefix);
        let _ = std::thread::Builder::new().name("dashboard-info".into()).spawn(move || {
            match fetch_run_info(&session, &selector, Duration::from_secs(2)) {
                Ok(replies) => {
                    for r in replies {
                        match r {
                            Ok(info) => push(&tx, Event::Info(Box::new(info))),
                            Err(e) => warn!("unreadable run description on {selector}: {e}"),
                        }
                    }
                }
                Err(e) => debug!("run-info query on {selector} failed: {e}"),
            }
        });
    }

    fn handle(&mut self, recorder: &mut Recorder, e: Event) {
        let result = match e {
            Event::Sample { key, bytes, arrival_ns } => {
                let Some((robot, topic)) = keys::parse(&self.config.prefix, &key) else { return };
                if !self.wanted(robot) {
                    return;
                }
                let robot = robot.to_owned();
                self.ask_info(&robot, false);
                let wall = Some(arrival_ns);
                let r = match topic {
                    Topic::State => decode::<StateSample>(&bytes).map(|m| recorder.state(&m, wall)),
                    Topic::Command => decode::<Command>(&bytes).map(|m| recorder.command(&m)),
                    Topic::ControllerTelemetry => decode::<ControllerTelemetry>(&bytes)
                        .map(|m| recorder.controller_telemetry(&m, wall)),
                    Topic::PlantTelemetry => {
                        decode::<PlantTelemetry>(&bytes).map(|m| recorder.plant_telemetry(&m, wall))
                    }
                    Topic::Info(_) | Topic::Alive(_) => return,
                };
                match r {
                    Ok(r) => r,
                    Err(err) => {
                        self.malformed += 1;
                        // Rate-limited: the first few, then every 1000th.
                        if self.malformed <= 10 || self.malformed.is_multiple_of(1000) {
                            let text =
                                format!("unreadable message #{} on {key}: {err}", self.malformed);
                            recorder.event(&robot, None, "WARN", &text)
                        } else {
                            Ok(())
                        }
                    }
                }
            }
            Event::Alive { key, alive } => {
                let Some((robot, Topic::Alive(agent))) = keys::parse(&self.config.prefix, &key)
                else {
                    return;
                };
                if !self.wanted(robot) {
                    return;
                }
                let robot = robot.to_owned();
                let name = match agent {
                    AgentKind::Plant => "plant",
                    AgentKind::Controller => "controller",
                    AgentKind::Dashboard => "dashboard",
                };
                if alive {
                    self.ask_info(&robot, true);
                }
                let text = format!("{name} agent {}", if alive { "is alive" } else { "left" });
                recorder.event(&robot, None, if alive { "INFO" } else { "WARN" }, &text)
            }
            Event::Info(info) => recorder.run_info(&info),
        };
        if let Err(err) = result {
            warn!("recording failed: {err}");
        }
    }
}

/// The accounting as text (what the dashboard prints at the end).
pub fn report_text(r: &DashboardReport) -> String {
    let extra = format!(
        "dashboard: {} samples dropped (queue full), {} malformed payloads, at most {} messages queued{}\n",
        r.queue_drops,
        r.malformed,
        r.max_queue_depth,
        r.file_bytes.map_or_else(String::new, |b| format!(", {b} bytes written"))
    );
    accounting_text(&r.accounting, &extra)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn utc_stamps() {
        assert_eq!(utc_stamp(UNIX_EPOCH), "19700101T000000Z");
        let t = UNIX_EPOCH + Duration::from_secs(1_797_269_000); // 2026-12-14T17:23:20Z
        assert_eq!(utc_stamp(t), "20261214T172320Z");
        let leap = UNIX_EPOCH + Duration::from_secs(951_782_400); // 2000-02-29
        assert_eq!(utc_stamp(leap), "20000229T000000Z");
        assert_eq!(
            default_rrd_path("arm1", "anfsmc-as", t),
            PathBuf::from("recordings/arm1-anfsmc-as-20261214T172320Z.rrd")
        );
    }

    #[test]
    fn the_queue_slots_stay_small() {
        // 2^17 slots: 8 MiB at 64 B, where an unboxed run description made it 28 MiB.
        assert!(std::mem::size_of::<Event>() <= 64, "{} B", std::mem::size_of::<Event>());
    }
}
