//! The dashboard agent: subscribes to everything of one or more robots under a prefix and
//! records it with the [`Recorder`].
//!
//! Zenoh's receive path is never blocked: the subscription callbacks only copy the payload into a
//! bounded queue with `try_send` (a full queue drops the sample and counts it); decoding and
//! logging happen on the agent's own thread. The recording is flushed at least every
//! `flush_every` (default 1 s), so a dashboard killed mid-run leaves a file readable up to its
//! last flush; on a clean stop (SIGINT/SIGTERM → `stop`) the recording is closed properly.
//!
//! A restarted plant is a new run: the recording so far is closed and a new one starts, in the
//! file [`run_output`] names (`<stem>-run2.rrd`, …; a new recording id for a viewer).
//!
//! # Files
//!
//! | file | what |
//! |---|---|
//! | `mod.rs` | [`run_dashboard`]: subscriptions, the receive/flush loop, shutdown |
//! | `queue.rs` | the bounded queue between zenoh's callbacks and the recorder thread |
//! | `dispatch.rs` | decoding queued events into the recorder; run-description queries |
//! | `control.rs` | [`DashboardControl`]: stopping, and waiting for samples in flight |
//! | `report.rs` | [`DashboardReport`] and [`report_text`] |
//! | `naming.rs` | [`default_rrd_path`] and [`utc_stamp`] |

mod control;
mod dispatch;
mod naming;
mod queue;
mod report;

use std::path::Path;
use std::sync::mpsc::RecvTimeoutError;
use std::time::{Duration, Instant};

use slidewire_protocol::keys;
use slidewire_protocol::session::now_unix_ns;
use tracing::{info, warn};
use zenoh::Wait as _;
use zenoh::sample::SampleKind;

pub use control::{DRAIN_TIMEOUT, DashboardControl, Expected};
pub use naming::{default_rrd_path, utc_stamp};
pub use report::{DashboardReport, report_text};
pub use slidewire_protocol::session::priority::{LOWEST, lower_priority};

use crate::recorder::{Output, RecordError, Recorder};
use dispatch::{Dispatch, Handled};
use queue::Event;

/// Longest wait for the next event, so that a stop is noticed promptly.
const POLL_INTERVAL: Duration = Duration::from_millis(100);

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
    /// The laws whose sliding surfaces the phase planes draw (default: the paper's six).
    pub laws: slidewire_controller::Registry,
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
            laws: slidewire_controller::Registry::paper(),
        }
    }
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

/// Where the `n`th recording of a dashboard goes (`n` from 1): `output` itself for the first,
/// then `<stem>-run<n>.<ext>` beside it; a viewer gets them all (as new recordings).
pub fn run_output(output: &Output, n: u32) -> Output {
    let numbered = |p: &Path| {
        if n <= 1 {
            return p.to_owned();
        }
        let stem = p.file_stem().map_or_else(|| "recording".into(), |s| s.to_string_lossy());
        let ext = p.extension().map_or_else(|| "rrd".into(), |e| e.to_string_lossy());
        p.with_file_name(format!("{stem}-run{n}.{ext}"))
    };
    match output {
        Output::File(p) => Output::File(numbered(p)),
        Output::FileWithoutFooter(p) => Output::FileWithoutFooter(numbered(p)),
        Output::Viewer(u) => Output::Viewer(u.clone()),
    }
}

/// Runs the dashboard until `control` stops it. `ready` is signalled once the subscriptions are
/// declared (agents that wait for a dashboard see its liveliness token after that).
pub fn run_dashboard(
    session: &zenoh::Session,
    config: &DashboardConfig,
    control: &DashboardControl,
    ready: Option<std::sync::mpsc::Sender<()>>,
) -> Result<DashboardReport, DashboardError> {
    let mut recorder = Recorder::create(&config.output, &config.recording_name, true)?
        .with_laws(config.laws.clone());
    let (queue, rx) = queue::queue(config.queue_capacity);
    let data_sub = {
        let queue = queue.clone();
        session
            .declare_subscriber(keys::all_robots(&config.prefix))
            .callback(move |s| {
                queue.push(Event::Sample {
                    key: s.key_expr().as_str().to_owned(),
                    bytes: s.payload().to_bytes().into_owned(),
                    arrival_ns: now_unix_ns(),
                });
            })
            .wait()
            .map_err(zerr)?
    };
    let alive_sub = {
        let queue = queue.clone();
        session
            .liveliness()
            .declare_subscriber(keys::all_alive(&config.prefix))
            .history(true)
            .callback(move |s| {
                queue.push(Event::Alive {
                    key: s.key_expr().as_str().to_owned(),
                    alive: s.kind() == SampleKind::Put,
                });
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
    let mut dispatch = Dispatch::new(config, session, queue.clone());
    // Recordings so far (a new one per new run), and the ones closed.
    let mut recordings = 1u32;
    let mut closed = Vec::new();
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
        let wait = next_flush.saturating_duration_since(Instant::now()).min(POLL_INTERVAL);
        match rx.recv_timeout(wait) {
            Ok(e) => {
                handled += 1;
                if let Handled::NewRun { robot, run_id, events } = dispatch.handle(&mut recorder, e)
                {
                    let closing = run_output(&config.output, recordings).describe();
                    recordings += 1;
                    let next = run_output(&config.output, recordings);
                    info!(
                        robot,
                        output = next.describe(),
                        "new run {} (the plant restarted): new recording",
                        slidewire_protocol::id_hex(run_id)
                    );
                    let name = format!("{} (run {recordings})", config.recording_name);
                    let mut fresh =
                        Recorder::create(&next, &name, true)?.with_laws(config.laws.clone());
                    // The lab's other robots go on in the new file.
                    recorder.hand_over(&robot, &mut fresh)?;
                    let old = std::mem::replace(&mut recorder, fresh);
                    let line =
                        format!("{robot}: run ended, a new one continues in {}\n", next.describe());
                    closed.push((closing, old.finish(&line)?));
                    dispatch.start_recording(&robot, run_id);
                    for event in events {
                        let _ = dispatch.handle(&mut recorder, event);
                    }
                }
            }
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => break,
        }
        dispatch.expire(&mut recorder, Instant::now());
        if Instant::now() >= next_flush {
            // How far behind the recorder is (messages queued, not yet logged).
            max_depth = max_depth.max(queue.queued().saturating_sub(handled));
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
        // A new run this late is not worth a new file: its first messages are left out.
        let _ = dispatch.handle(&mut recorder, e);
    }
    dispatch.abandon_pending(&mut recorder);
    let (queue_drops, queue_event_drops) = (queue.dropped(), queue.dropped_events());
    let malformed = dispatch.malformed();
    let line = report::dashboard_line(queue_drops, queue_event_drops, malformed, max_depth, None);
    let accounting = recorder.finish(&line)?;
    let output = run_output(&config.output, recordings);
    let file_bytes = output.path().and_then(file_size);
    Ok(DashboardReport {
        output: output.describe(),
        earlier_recordings: closed,
        late_run_messages: dispatch.late(),
        unconfirmed_run_messages: dispatch.unconfirmed(),
        accounting,
        queue_drops,
        queue_event_drops,
        malformed,
        max_queue_depth: max_depth,
        file_bytes,
        wall_time_s: started.elapsed().as_secs_f64(),
    })
}

fn file_size(p: &Path) -> Option<u64> {
    std::fs::metadata(p).ok().map(|m| m.len())
}
