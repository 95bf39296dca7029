//! The sweep's progress on stderr: an [`indicatif`] bar when stderr is a terminal, a log line
//! (`tracing`, info level) every few seconds otherwise.

use std::io::IsTerminal as _;
use std::sync::Mutex;
use std::sync::atomic::{AtomicU64, Ordering};
use std::time::{Duration, Instant};

use indicatif::{ProgressBar, ProgressDrawTarget, ProgressStyle};
use tracing::info;

/// How often a log line is written when stderr is not a terminal.
const LOG_EVERY: Duration = Duration::from_secs(5);

/// The bar's layout: phase, bar, tasks done, runs so far, elapsed time.
const TEMPLATE: &str = "sweep: {prefix} [{bar:30}] {pos}/{len} tasks, {msg} runs, {elapsed}";

/// Counters the workers bump; [`Progress::show`] displays them while a phase runs.
#[derive(Debug, Default)]
pub struct Progress {
    runs: AtomicU64,
    tasks_done: AtomicU64,
    bar: Mutex<Option<ProgressBar>>,
}

impl Progress {
    /// One more run finished.
    pub fn run_done(&self) {
        let runs = self.runs.fetch_add(1, Ordering::Relaxed) + 1;
        if let Some(bar) = self.bar() {
            bar.set_message(runs.to_string());
        }
    }

    /// One more task (a grid cell, a margin search) finished.
    pub fn task_done(&self) {
        self.tasks_done.fetch_add(1, Ordering::Relaxed);
        if let Some(bar) = self.bar() {
            bar.inc(1);
        }
    }

    /// Runs finished so far.
    pub fn runs(&self) -> u64 {
        self.runs.load(Ordering::Relaxed)
    }

    fn bar(&self) -> Option<ProgressBar> {
        self.bar.lock().ok().and_then(|b| b.clone())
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
        info!("sweep: {phase}: {tasks} tasks");
        if std::io::stderr().is_terminal() {
            let bar =
                ProgressBar::with_draw_target(Some(tasks as u64), ProgressDrawTarget::stderr());
            if let Ok(style) = ProgressStyle::with_template(TEMPLATE) {
                bar.set_style(style.progress_chars("=> "));
            }
            bar.set_prefix(phase.to_owned());
            bar.set_message(self.runs().to_string());
            bar.enable_steady_tick(Duration::from_millis(200));
            if let Ok(mut slot) = self.bar.lock() {
                *slot = Some(bar.clone());
            }
            let result = work();
            bar.finish_and_clear();
            if let Ok(mut slot) = self.bar.lock() {
                *slot = None;
            }
            return result;
        }
        let (done_tx, done_rx) = std::sync::mpsc::channel::<()>();
        std::thread::scope(|scope| {
            scope.spawn(move || {
                while let Err(std::sync::mpsc::RecvTimeoutError::Timeout) =
                    done_rx.recv_timeout(LOG_EVERY)
                {
                    info!(
                        "sweep: {phase} {}/{tasks}, {} runs, {:.1} s",
                        self.tasks_done.load(Ordering::Relaxed),
                        self.runs(),
                        started.elapsed().as_secs_f64()
                    );
                }
            });
            let result = work();
            drop(done_tx);
            result
        })
    }
}
