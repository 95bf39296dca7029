//! Starting a link ([`spawn`]) and the handle that reads its counters and stops it.

use std::net::SocketAddr;
use std::sync::Arc;
use std::sync::atomic::Ordering;

use crate::config::{LinkConfig, LinkError, MAX_POLL, MAX_SPIN, READ_CHUNK_BYTES};
use crate::relay;
use crate::stats::{Counters, LinkStats};
use slidewire_protocol::inject::MAX_SPAN;

/// A running link; dropping it (or [`shutdown`](Self::shutdown)) closes the listener and every
/// connection.
#[derive(Debug)]
pub struct LinkHandle {
    local_addr: SocketAddr,
    counters: Arc<Counters>,
    stop: Option<tokio::sync::oneshot::Sender<()>>,
    task: tokio::task::JoinHandle<()>,
}

impl LinkHandle {
    /// The address the link listens on (the port chosen when asked for 0).
    pub fn local_addr(&self) -> SocketAddr {
        self.local_addr
    }

    /// The counters now.
    pub fn stats(&self) -> LinkStats {
        let c = &self.counters;
        LinkStats {
            connections: c.connections.load(Ordering::Relaxed),
            open: c.open.load(Ordering::Relaxed),
            upstream_failures: c.upstream_failures.load(Ordering::Relaxed),
            polled: c.polled.load(Ordering::Relaxed),
            up: c.up.snapshot(),
            down: c.down.snapshot(),
        }
    }

    /// Closes the listener and every connection (and waits until they are closed); returns the
    /// final counters.
    pub async fn shutdown(mut self) -> LinkStats {
        if let Some(stop) = self.stop.take() {
            let _ = stop.send(());
        }
        let _ = (&mut self.task).await;
        self.stats()
    }
}

impl Drop for LinkHandle {
    fn drop(&mut self) {
        self.task.abort();
    }
}

/// Binds `config.listen` and relays every connection it accepts to `config.upstream`, on the
/// current tokio runtime, until the handle is shut down or dropped.
///
/// Refuses (as the CLI's parsers do) a stall probability outside `[0, 1]`, a delay, jitter or
/// stall longer than [`MAX_SPAN`] (an hour: longer ones overflowed the schedule's arithmetic
/// and panicked a direction's thread), a spin longer than [`MAX_SPIN`], a poll longer than
/// [`MAX_POLL`], and a backlog outside its bounds.
pub async fn spawn(config: LinkConfig) -> Result<LinkHandle, LinkError> {
    for (name, d) in [("up", &config.up), ("down", &config.down)] {
        if !(0.0..=1.0).contains(&d.stall.probability) {
            return Err(LinkError::Config(format!(
                "{name}: stall probability {} is not in [0, 1]",
                d.stall.probability
            )));
        }
        for (what, span) in
            [("delay", d.delay), ("jitter", d.jitter), ("stall duration", d.stall.duration)]
        {
            if span > MAX_SPAN {
                return Err(LinkError::Config(format!(
                    "{name}: {what} of {span:?} is longer than the {MAX_SPAN:?} a link may hold"
                )));
            }
        }
    }
    if config.spin > MAX_SPIN {
        return Err(LinkError::Config(format!(
            "a spin of {:?} before each release: give at most {MAX_SPIN:?} (it keeps a core busy)",
            config.spin
        )));
    }
    if config.poll > MAX_POLL {
        return Err(LinkError::Config(format!(
            "a poll of {:?} after a connection's last byte: give at most {MAX_POLL:?} (it keeps a core busy)",
            config.poll
        )));
    }
    if config.backlog_bytes < READ_CHUNK_BYTES || u32::try_from(config.backlog_bytes).is_err() {
        return Err(LinkError::Config(format!(
            "backlog of {} bytes: give between {READ_CHUNK_BYTES} and {} bytes",
            config.backlog_bytes,
            u32::MAX
        )));
    }
    if !config.poll.is_zero() && !relay::polled(&config) {
        tracing::warn!(
            "a poll of {:?} is ignored: it applies on Linux to a link with no delay, jitter, rate \
             or stall either way; this one blocks as usual",
            config.poll
        );
    }
    let listener = tokio::net::TcpListener::bind(&config.listen)
        .await
        .map_err(|source| LinkError::Bind { addr: config.listen.clone(), source })?;
    let local_addr = listener
        .local_addr()
        .map_err(|source| LinkError::Bind { addr: config.listen.clone(), source })?;
    let counters = Arc::new(Counters::default());
    let (stop, stopped) = tokio::sync::oneshot::channel();
    let task = tokio::spawn(relay::accept_loop(
        listener,
        Arc::new(config),
        Arc::clone(&counters),
        stopped,
    ));
    Ok(LinkHandle { local_addr, counters, stop: Some(stop), task })
}
