//! The I/O of the link: accepting, connecting upstream, and one task pair (reader, writer) per
//! direction of each connection. The release times come from [`Schedule`].

use std::io;
use std::sync::Arc;
use std::sync::atomic::{AtomicU64, Ordering};

use slidewire_protocol::inject::stream_seed;
use tokio::io::{AsyncReadExt, AsyncWriteExt};
use tokio::net::tcp::{OwnedReadHalf, OwnedWriteHalf};
use tokio::net::{TcpListener, TcpStream};
use tokio::sync::{Semaphore, mpsc};
use tokio::task::JoinSet;
use tokio::time::Instant;
use tracing::{debug, info, trace, warn};

use crate::config::{LinkConfig, READ_CHUNK_BYTES};
use crate::schedule::Schedule;
use crate::stats::{Counters, DirectionCounters};

/// Accepts until `stop` fires (or is dropped), then closes every connection and returns. Each
/// connection runs in the set, so aborting this task (dropping the set) also closes them all.
pub(crate) async fn accept_loop(
    listener: TcpListener,
    config: Arc<LinkConfig>,
    counters: Arc<Counters>,
    mut stop: tokio::sync::oneshot::Receiver<()>,
) {
    let mut connections = JoinSet::new();
    let mut index: u64 = 0;
    loop {
        tokio::select! {
            _ = &mut stop => {
                connections.shutdown().await;
                return;
            }
            accepted = listener.accept() => match accepted {
                Ok((socket, peer)) => {
                    counters.connections.fetch_add(1, Ordering::Relaxed);
                    let config = Arc::clone(&config);
                    let counters = Arc::clone(&counters);
                    connections.spawn(connection(socket, peer, index, config, counters));
                    index += 1;
                }
                // A failed accept (e.g. out of file descriptors) concerns that one client.
                Err(e) => warn!("accepting a connection failed: {e}"),
            },
            Some(_) = connections.join_next(), if !connections.is_empty() => {}
        }
    }
}

/// One accepted connection: connect upstream, relay both directions until both have ended or
/// either fails.
async fn connection(
    downstream: TcpStream,
    peer: std::net::SocketAddr,
    index: u64,
    config: Arc<LinkConfig>,
    counters: Arc<Counters>,
) {
    let upstream = match TcpStream::connect(&config.upstream).await {
        Ok(s) => s,
        Err(e) => {
            counters.upstream_failures.fetch_add(1, Ordering::Relaxed);
            warn!("connection {index} from {peer}: cannot reach upstream {}: {e}", config.upstream);
            return;
        }
    };
    // Each chunk is released when due: Nagle's algorithm would hold small ones back.
    for s in [&downstream, &upstream] {
        if let Err(e) = s.set_nodelay(true) {
            debug!("connection {index}: cannot set TCP_NODELAY: {e}");
        }
    }
    info!("connection {index} from {peer} relayed to {}", config.upstream);
    let _open = Open::count(&counters);
    let (down_read, down_write) = downstream.into_split();
    let (up_read, up_write) = upstream.into_split();
    let origin = Instant::now();
    let up = pipe(
        down_read,
        up_write,
        Schedule::new(
            &config.up,
            seed(&config, index, "up/jitter"),
            seed(&config, index, "up/stall"),
        ),
        config.backlog_bytes,
        origin,
        &counters.up,
    );
    let down = pipe(
        up_read,
        down_write,
        Schedule::new(
            &config.down,
            seed(&config, index, "down/jitter"),
            seed(&config, index, "down/stall"),
        ),
        config.backlog_bytes,
        origin,
        &counters.down,
    );
    match tokio::try_join!(up, down) {
        Ok(_) => info!("connection {index} closed"),
        Err(e) => info!("connection {index} closed: {e}"),
    }
}

/// Counts a connection as open while it lives (also when its task is aborted).
struct Open<'a>(&'a Counters);

impl<'a> Open<'a> {
    fn count(counters: &'a Counters) -> Self {
        counters.open.fetch_add(1, Ordering::Relaxed);
        Self(counters)
    }
}

impl Drop for Open<'_> {
    fn drop(&mut self) {
        self.0.open.fetch_sub(1, Ordering::Relaxed);
    }
}

fn seed(config: &LinkConfig, index: u64, stream: &str) -> u64 {
    stream_seed(config.seed, &format!("link/{index}/{stream}"))
}

/// A chunk on its way: its bytes and when it leaves.
struct Chunk {
    bytes: Vec<u8>,
    due: Instant,
}

/// One direction: `reader` stamps and schedules chunks, `writer` releases them when due. At most
/// `backlog` bytes are between the two (a semaphore of bytes: the reader takes a read's worth
/// before reading, gives back what it did not read, the writer gives back what it wrote).
async fn pipe(
    mut from: OwnedReadHalf,
    mut to: OwnedWriteHalf,
    mut schedule: Schedule,
    backlog: usize,
    origin: Instant,
    counters: &DirectionCounters,
) -> io::Result<()> {
    // `spawn` checked that the backlog fits a u32 and holds one read.
    let room = Semaphore::new(backlog);
    let read_permits = u32::try_from(READ_CHUNK_BYTES).unwrap_or(u32::MAX);
    let (tx, mut rx) = mpsc::unbounded_channel::<Option<Chunk>>();
    let held = AtomicU64::new(0);
    let reader = async {
        let mut buf = vec![0u8; READ_CHUNK_BYTES];
        loop {
            let Ok(permit) = room.acquire_many(read_permits).await else {
                return Ok::<(), io::Error>(());
            };
            permit.forget();
            let n = from.read(&mut buf).await?;
            room.add_permits(READ_CHUNK_BYTES - n);
            if n == 0 {
                let _ = tx.send(None);
                return Ok(());
            }
            let now = Instant::now();
            let release = schedule.release(now.duration_since(origin), n);
            if release.stalled {
                counters.stalls.fetch_add(1, Ordering::Relaxed);
            }
            let backlog = held.fetch_add(n as u64, Ordering::Relaxed) + n as u64;
            counters.max_backlog_bytes.fetch_max(backlog, Ordering::Relaxed);
            trace!(bytes = n, stalled = release.stalled, "chunk in");
            let chunk = Chunk { bytes: buf[..n].to_vec(), due: origin + release.at };
            if tx.send(Some(chunk)).is_err() {
                return Ok(());
            }
        }
    };
    // `None` on the channel: end of stream, passed on after every chunk before it.
    let writer = async {
        while let Some(Some(chunk)) = rx.recv().await {
            // tokio's timer never wakes early; the loop guards the lower bound anyway.
            while Instant::now() < chunk.due {
                tokio::time::sleep_until(chunk.due).await;
            }
            to.write_all(&chunk.bytes).await?;
            let n = chunk.bytes.len();
            held.fetch_sub(n as u64, Ordering::Relaxed);
            room.add_permits(n);
            counters.bytes.fetch_add(n as u64, Ordering::Relaxed);
            counters.chunks.fetch_add(1, Ordering::Relaxed);
        }
        to.shutdown().await
    };
    tokio::try_join!(reader, writer).map(drop)
}
