//! The dashboard agent: subscribes to everything of one or more robots under a prefix and
//! records it with the [`Recorder`].
//!
//! Zenoh's receive path is never blocked: the subscription callbacks only copy the payload into a
//! bounded queue with `try_send` (a full queue drops the sample and counts it); decoding and
//! logging happen on the agent's own thread. The recording is flushed at least every
//! `flush_every` (default 1 s), so a dashboard killed mid-run leaves a file readable up to its
//! last flush; on a clean stop (SIGINT/SIGTERM → `stop`) the recording is closed properly.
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

pub use control::{DRAIN_TIMEOUT, DashboardControl};
pub use naming::{default_rrd_path, utc_stamp};
pub use report::{DashboardReport, report_text};

use crate::recorder::{Output, RecordError, Recorder};
use dispatch::Dispatch;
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

/// Runs the dashboard until `control` stops it. `ready` is signalled once the subscriptions are
/// declared (agents that wait for a dashboard see its liveliness token after that).
pub fn run_dashboard(
    session: &zenoh::Session,
    config: &DashboardConfig,
    control: &DashboardControl,
    ready: Option<std::sync::mpsc::Sender<()>>,
) -> Result<DashboardReport, DashboardError> {
    let mut recorder = Recorder::create(&config.output, &config.recording_name, true)?;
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
                dispatch.handle(&mut recorder, e);
            }
            Err(RecvTimeoutError::Timeout) => {}
            Err(RecvTimeoutError::Disconnected) => break,
        }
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
        dispatch.handle(&mut recorder, e);
    }
    let queue_drops = queue.dropped();
    let malformed = dispatch.malformed();
    let line = report::dashboard_line(queue_drops, malformed, max_depth, None);
    let accounting = recorder.finish(&line)?;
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
