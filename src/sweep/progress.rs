//! The sweep's progress on stderr: a line rewritten in place when stderr is a terminal, a few
//! log lines (`tracing`, info level) otherwise.

use std::io::{IsTerminal as _, Write as _};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{RecvTimeoutError, channel};
use std::time::{Duration, Instant};

use tracing::info;

/// How often the terminal line is redrawn.
const REDRAW: Duration = Duration::from_millis(200);
/// How often a log line is written when stderr is not a terminal.
const LOG_EVERY: Duration = Duration::from_secs(5);

/// Counters the workers bump; [`Progress::show`] displays them while a phase runs.
#[derive(Debug, Default)]
pub struct Progress {
    runs: AtomicU64,
    tasks_done: AtomicU64,
}

impl Progress {
    /// One more run finished.
    pub fn run_done(&self) {
        self.runs.fetch_add(1, Ordering::Relaxed);
    }

    /// One more task (a grid cell, a margin search) finished.
    pub fn task_done(&self) {
        self.tasks_done.fetch_add(1, Ordering::Relaxed);
    }

    /// Runs finished so far.
    pub fn runs(&self) -> u64 {
        self.runs.load(Ordering::Relaxed)
    }

    /// Runs `work` (phase `phase` of `tasks` tasks) while showing the counters; returns its
    /// result.
    pub fn show<R>(
        &self,
        phase: &str,
        tasks: usize,
        started: Instant,
        work: impl FnOnce() -> R,
    ) -> R {
        self.tasks_done.store(0, Ordering::Relaxed);
        let terminal = std::io::stderr().is_terminal();
        info!("sweep: {phase}: {tasks} tasks");
        let line = || {
            format!(
                "sweep: {phase} {}/{tasks}, {} runs, {:.1} s",
                self.tasks_done.load(Ordering::Relaxed),
                self.runs(),
                started.elapsed().as_secs_f64()
            )
        };
        let (done_tx, done_rx) = channel::<()>();
        std::thread::scope(|scope| {
            scope.spawn(move || {
                let every = if terminal { REDRAW } else { LOG_EVERY };
                loop {
                    match done_rx.recv_timeout(every) {
                        Err(RecvTimeoutError::Timeout) if terminal => {
                            let mut err = std::io::stderr().lock();
                            let _ = write!(err, "\r\x1b[K{}", line());
                            let _ = err.flush();
                        }
                        Err(RecvTimeoutError::Timeout) => info!("{}", line()),
                        Ok(()) | Err(RecvTimeoutError::Disconnected) => break,
                    }
                }
                if terminal {
                    let _ = write!(std::io::stderr().lock(), "\r\x1b[K");
                }
            });
            let result = work();
            drop(done_tx);
            result
        })
    }
}
