//! `slidewire link`: the command-line shell around [`spawn`](crate::spawn).

use std::time::Duration;

use tracing::info;

use crate::config::{DEFAULT_BACKLOG_BYTES, Direction, LinkConfig, LinkError, Rate, Stall};
use crate::handle::spawn;
use crate::parse::{parse_endpoint, parse_poll, parse_rate, parse_spin, parse_stall, parse_time};
use crate::stats::LinkStats;

/// `--spin`'s default as written on the command line: [`DEFAULT_SPIN`] (a test checks).
const SPIN_DEFAULT_TEXT: &str = "100us";

/// `slidewire link`: a TCP relay that delays, jitters, rate-limits and stalls what Zenoh agents
/// send each other. `--delay`, `--jitter`, `--rate` and `--stall` apply both ways; the `--up-*`
/// (towards `--upstream`) and `--down-*` (back) forms override one direction.
#[derive(clap::Args, Debug)]
pub struct LinkArgs {
    /// Endpoint agents connect to instead of upstream, e.g. tcp/127.0.0.1:7448 (port 0: any
    /// free port; the line `link listening on tcp/…` says which).
    #[arg(long, value_name = "ENDPOINT", value_parser = parse_endpoint)]
    listen: String,
    /// Where each connection is relayed to: a router or a listening peer, e.g.
    /// tcp/127.0.0.1:7447.
    #[arg(long, value_name = "ENDPOINT", value_parser = parse_endpoint)]
    upstream: String,
    /// Fixed delay each way, e.g. 5ms, 250us, 1.5s.
    #[arg(long, value_name = "TIME", default_value = "0", value_parser = parse_time)]
    delay: Duration,
    /// Fixed delay towards upstream (overrides --delay).
    #[arg(long, value_name = "TIME", value_parser = parse_time)]
    up_delay: Option<Duration>,
    /// Fixed delay back from upstream (overrides --delay).
    #[arg(long, value_name = "TIME", value_parser = parse_time)]
    down_delay: Option<Duration>,
    /// Extra delay per chunk drawn uniformly from [0, JITTER] (seeded; order is kept).
    #[arg(long, value_name = "TIME", default_value = "0", value_parser = parse_time)]
    jitter: Duration,
    /// Jitter towards upstream (overrides --jitter).
    #[arg(long, value_name = "TIME", value_parser = parse_time)]
    up_jitter: Option<Duration>,
    /// Jitter back from upstream (overrides --jitter).
    #[arg(long, value_name = "TIME", value_parser = parse_time)]
    down_jitter: Option<Duration>,
    /// Rate each way: 10mbit, 1gbit, 100kbit, 500kbyte (k = 1000), or none.
    #[arg(long, value_name = "RATE", default_value = "none", value_parser = parse_rate)]
    rate: Rate,
    /// Rate towards upstream (overrides --rate).
    #[arg(long, value_name = "RATE", value_parser = parse_rate)]
    up_rate: Option<Rate>,
    /// Rate back from upstream (overrides --rate).
    #[arg(long, value_name = "RATE", value_parser = parse_rate)]
    down_rate: Option<Rate>,
    /// Stalls each way, P:TIME: each chunk, with probability P, holds its direction for TIME
    /// (a retransmission timeout after a lost segment), e.g. 0.001:200ms; or none.
    #[arg(long, value_name = "P:TIME", default_value = "none", value_parser = parse_stall)]
    stall: Stall,
    /// Stalls towards upstream (overrides --stall).
    #[arg(long, value_name = "P:TIME", value_parser = parse_stall)]
    up_stall: Option<Stall>,
    /// Stalls back from upstream (overrides --stall).
    #[arg(long, value_name = "P:TIME", value_parser = parse_stall)]
    down_stall: Option<Stall>,
    /// Seed of the jitter and stall draws (per connection and direction).
    #[arg(long, default_value_t = 0)]
    seed: u64,
    /// Most KiB one direction of a connection holds before it stops reading (TCP's flow
    /// control then slows the sender); keep it above rate × delay.
    #[arg(long, value_name = "KIB", default_value_t = (DEFAULT_BACKLOG_BYTES / 1024) as u32,
          value_parser = clap::value_parser!(u32).range(64..=4_194_303))]
    backlog_kib: u32,
    /// How long before each release the link spins instead of sleeping: precision for CPU (one
    /// core busy for this long per chunk and direction); 0 sleeps only, at most 10ms.
    #[arg(long, value_name = "TIME", default_value = SPIN_DEFAULT_TEXT, value_parser = parse_spin)]
    spin: Duration,
    /// How long a connection with no delay, jitter, rate or stall busy-polls its sockets after
    /// its last byte before it blocks: a loop that answers within TIME never waits for the link
    /// to wake up (tens of µs a direction on a VM), for one core busy per connection while
    /// traffic flows; 0 (the default) blocks at once, at most 10ms. Linux only; ignored (with a
    /// warning) when any delay, jitter, rate or stall is set.
    #[arg(long, value_name = "TIME", default_value = "0", value_parser = parse_poll)]
    poll: Duration,
    /// Log the counters this often (0: only at the end).
    #[arg(long, value_name = "TIME", default_value = "10s", value_parser = parse_time)]
    stats_every: Duration,
}

impl LinkArgs {
    /// The link these arguments describe.
    pub fn config(&self) -> LinkConfig {
        let direction = |delay: Option<Duration>,
                         jitter: Option<Duration>,
                         rate: Option<Rate>,
                         stall: Option<Stall>| Direction {
            delay: delay.unwrap_or(self.delay),
            jitter: jitter.unwrap_or(self.jitter),
            rate: rate.unwrap_or(self.rate),
            stall: stall.unwrap_or(self.stall),
        };
        LinkConfig {
            listen: self.listen.clone(),
            upstream: self.upstream.clone(),
            up: direction(self.up_delay, self.up_jitter, self.up_rate, self.up_stall),
            down: direction(self.down_delay, self.down_jitter, self.down_rate, self.down_stall),
            seed: self.seed,
            backlog_bytes: self.backlog_kib as usize * 1024,
            spin: self.spin,
            poll: self.poll,
        }
    }
}

/// Runs the link until `shutdown` resolves (the binary passes SIGINT or SIGTERM); prints `link
/// listening on tcp/ADDR` when ready and the counters when it stops.
pub async fn run(
    args: LinkArgs,
    shutdown: impl std::future::Future<Output = ()>,
) -> Result<LinkStats, LinkError> {
    let config = args.config();
    info!("up (towards {}): {}", config.upstream, config.up);
    info!("down: {}", config.down);
    let upstream = config.upstream.clone();
    let link = spawn(config).await?;
    let signal = shutdown;
    tokio::pin!(signal);
    // Polled once before the line that says the link is ready: its signal handlers are then
    // installed (a script that sends SIGTERM on that line killed the link with the default
    // action, without its counters).
    let stopped =
        std::future::poll_fn(|cx| std::task::Poll::Ready(signal.as_mut().poll(cx).is_ready()))
            .await;
    println!("link listening on tcp/{}", link.local_addr());
    info!("relaying to tcp/{upstream}; SIGINT or SIGTERM stops it");
    if stopped {
        // Signalled before it was ready: stop at once.
    } else if args.stats_every.is_zero() {
        signal.await;
    } else {
        let mut every = tokio::time::interval(args.stats_every);
        every.set_missed_tick_behavior(tokio::time::MissedTickBehavior::Delay);
        every.tick().await;
        loop {
            tokio::select! {
                _ = &mut signal => break,
                _ = every.tick() => info!("{}", link.stats()),
            }
        }
    }
    info!("signal received: stopping");
    let stats = link.shutdown().await;
    println!("link stats: {stats}");
    Ok(stats)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::config::DEFAULT_SPIN;

    #[test]
    fn the_spin_flag_defaults_to_the_library_default() {
        assert_eq!(parse_time(SPIN_DEFAULT_TEXT), Ok(DEFAULT_SPIN));
    }
}
