//! Sessions and signals: opening a Zenoh session with a message that says what to check, the
//! endpoints it listens on, SIGINT/SIGTERM, an agent's blocking loop on a thread of its own, and
//! asking a robot's controller which law it runs.

use std::sync::Arc;
use std::sync::atomic::{AtomicBool, Ordering};

use anyhow::Context as _;
use slidewire_protocol::plausible::{check_run_info, is_signal_name};
use slidewire_protocol::session::{SessionOptions, fetch_run_info};
use slidewire_protocol::{AgentKind, Keys};
use tracing::{debug, info};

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

/// [`shutdown_signal`] with its handlers installed now, not at its first poll: a signal from
/// this call on is not missed (call it inside a tokio runtime).
pub fn shutdown_signal_armed() -> impl std::future::Future<Output = ()> {
    #[cfg(unix)]
    {
        use tokio::signal::unix::{SignalKind, signal};
        let armed = (signal(SignalKind::interrupt()), signal(SignalKind::terminate()));
        async move {
            match armed {
                (Ok(mut int), Ok(mut term)) => {
                    tokio::select! {
                        _ = int.recv() => {}
                        _ = term.recv() => {}
                    }
                }
                _ => shutdown_signal().await,
            }
        }
    }
    #[cfg(not(unix))]
    {
        shutdown_signal()
    }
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

/// Asks the controller of `keys`' robot which law it runs (its run description on
/// `<prefix>/<robot>/info/controller`), again and again until it answers or `done` is set (one
/// last try after that); `None` if no controller answered with a name that can be a law's
/// (1 to 32 characters of `[A-Za-z0-9_-]`: it goes into reports and file names). With `auth`
/// (the robot's key), only an answer carrying its tag counts, and only a plausible description
/// of this robot's controller ever does: a report never names a forger's law.
pub fn learn_controller_name(
    session: &zenoh::Session,
    keys: &Keys,
    auth: Option<&slidewire_protocol::AuthKey>,
    done: &AtomicBool,
) -> Option<String> {
    let selector = keys.info(AgentKind::Controller);
    loop {
        let last_try = done.load(Ordering::Relaxed);
        match fetch_run_info(session, &selector, CONTROLLER_INFO_TIMEOUT, auth) {
            Ok(replies) => {
                let name = replies
                    .into_iter()
                    .filter_map(Result::ok)
                    .filter(|info| {
                        check_run_info(info, keys.robot(), AgentKind::Controller).is_ok()
                    })
                    .find_map(|info| info.controller)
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
