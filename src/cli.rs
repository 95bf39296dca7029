//! The `slidewire` command line: a thin front door over the library, and the entry point a
//! user's own binary calls with its own laws ([`main`]).
//!
//! ```no_run
//! use slidewire_controller::Registry;
//!
//! fn main() -> std::process::ExitCode {
//!     let laws = Registry::paper(); // .register(your law) here
//!     slidewire::cli::main(laws)
//! }
//! ```

use std::path::PathBuf;
use std::process::ExitCode;
use std::time::Duration;

use clap::{Args, Parser, Subcommand, ValueEnum};
use slidewire_controller::agent::ControllerAgentConfig;
use slidewire_controller::{ControllerKind, Law, Registry};
use slidewire_plant::agent::Timing;
use slidewire_plant::{PlantEntry, Plants, SafeTorque};
use slidewire_protocol::inject::{LinkSpec, Span, parse_span};
use slidewire_protocol::keys::{DEFAULT_PREFIX, DEFAULT_ROBOT};
use slidewire_protocol::session::{LoopWait, Mode, SessionOptions};
use slidewire_protocol::{Keys, LoopMode};
use slidewire_sim::load::{load_delay_trace, load_params, load_scenario};
use slidewire_sweep::SweepOptions;
use slidewire_sweep::grid::{List, Loss, Misses, SpanList};

use crate::commands::{self, OfflineOptions};
use crate::demo::DemoOptions;

/// Run the controllers of Sai et al. (ANFSMC and friends) on a simulated 2-link arm: offline,
/// or as plant and controller agents talking over Zenoh.
#[derive(Parser, Debug)]
#[command(name = "slidewire", version, about, long_about = None)]
struct Cli {
    #[command(subcommand)]
    command: Command,
}

#[derive(Subcommand, Debug)]
enum Command {
    /// The paper's scenario over Zenoh on this machine: plant and controller agents with their
    /// own sessions on loopback; prints the metrics and the delay figures.
    Demo {
        /// Controller: a registered law (`laws` lists them): the paper's nfsmc, anfsmc,
        /// anfsmc-as, sfsmc, anftsmc, fntsmc, and those of the program's own registry.
        #[arg(long, short, default_value = "anfsmc-as")]
        controller: String,
        /// Symmetric actuator limit in N·m (eq. 3). Default: 50 (the paper's Section 4.4) for
        /// anfsmc-as, whose compensator exists for a saturated actuator; none for the others.
        #[arg(long, value_name = "NM", conflicts_with = "no_saturation", value_parser = parse_limit)]
        saturation: Option<f64>,
        /// An ideal actuator, also for anfsmc-as.
        #[arg(long)]
        no_saturation: bool,
        /// Pace the plant on the wall clock (1 kHz) instead of lockstep.
        #[arg(long)]
        realtime: bool,
        /// Real-time pacing of the plant: spin (least jitter, one core busy), hybrid or sleep.
        #[arg(long, value_enum, default_value = "spin")]
        timing: TimingArg,
        /// Where the dashboard writes the recording (default:
        /// recordings/<robot>-<controller>-<UTC time>.rrd).
        #[arg(long, value_name = "PATH")]
        rrd: Option<PathBuf>,
        /// Stream to a running Rerun viewer instead of a file, e.g.
        /// rerun+http://127.0.0.1:9876/proxy.
        #[arg(long, value_name = "URL", conflicts_with = "rrd")]
        viewer: Option<String>,
        /// Run without the dashboard (no recording).
        #[arg(long, conflicts_with_all = ["rrd", "viewer"])]
        no_dashboard: bool,
        #[command(flatten)]
        common: CommonArgs,
        #[command(flatten)]
        inject: InjectArgs,
        #[command(flatten)]
        names: NameArgs,
    },
    /// The dashboard agent: records every robot under the prefix into a Rerun recording until
    /// SIGINT/SIGTERM.
    Dashboard {
        /// Output file (default: recordings/<robot>-<controller>-<UTC time>.rrd for one --robot,
        /// else recordings/<prefix>-<UTC time>.rrd).
        #[arg(long, value_name = "PATH")]
        rrd: Option<PathBuf>,
        /// Stream to a running Rerun viewer instead, e.g. rerun+http://127.0.0.1:9876/proxy.
        #[arg(long, value_name = "URL", conflicts_with = "rrd")]
        viewer: Option<String>,
        /// Record only these robots (repeatable; default: all).
        #[arg(long = "robot", value_name = "ID")]
        robots: Vec<String>,
        /// Key-expression prefix.
        #[arg(long, default_value = DEFAULT_PREFIX)]
        prefix: String,
        /// Flush the recording at least this often.
        #[arg(long, value_name = "DURATION", default_value = "1s", value_parser = parse_flush_every)]
        flush_every: Duration,
        /// Write no RRD footer: memory stays flat on long runs (the footer's chunk index grows
        /// by ≈ 60 MB per robot-hour); add it afterwards with `rerun rrd optimize`.
        #[arg(long)]
        no_footer: bool,
        /// Run at this nice value (0-19; 19 the lowest priority), below the control loops of a
        /// shared host: a lab's late commands fell from 1.7 % to 0.5-0.6 % with 19 here
        /// (docs/performance.md). What a starved dashboard drops is counted in its accounting.
        #[arg(long, value_name = "N", value_parser = clap::value_parser!(u8).range(0..=19))]
        nice: Option<u8>,
        #[command(flatten)]
        zenoh: ZenohArgs,
    },
    /// Run one controller offline (in-process) on the paper's scenario and print its metrics.
    Simulate {
        /// Controller: a registered law (`laws` lists them): the paper's nfsmc, anfsmc,
        /// anfsmc-as, sfsmc, anftsmc, fntsmc, and those of the program's own registry.
        #[arg(long, short)]
        controller: String,
        /// Symmetric actuator limit in N·m (eq. 3); the paper's saturation study uses 50.
        #[arg(long, value_name = "NM", value_parser = parse_limit)]
        saturation: Option<f64>,
        /// Delay the command by this many control samples (the plant applies u(k − d)).
        #[arg(long, value_name = "SAMPLES", default_value_t = 0)]
        delay_samples: usize,
        /// Replay the delays of a plant's --trace CSV: period k applies the command of the state
        /// its `command_from_k` names (empty: the safe torque).
        #[arg(long, value_name = "FILE", conflicts_with = "delay_samples")]
        delay_trace: Option<PathBuf>,
        #[command(flatten)]
        common: CommonArgs,
        /// Write PNG figures into this directory.
        #[arg(long, value_name = "DIR")]
        plots: Option<PathBuf>,
        /// Write a Rerun recording of the run (same entities as the dashboard's).
        #[arg(long, value_name = "PATH")]
        rrd: Option<PathBuf>,
    },
    /// Run the paper's studies (Sections 4.1, 4.3, 4.4) offline and print one table.
    Compare {
        #[command(flatten)]
        common: CommonArgs,
        /// Write PNG figures into this directory.
        #[arg(long, value_name = "DIR")]
        plots: Option<PathBuf>,
        /// Write a Rerun recording of every run (one entity tree per run name).
        #[arg(long, value_name = "PATH")]
        rrd: Option<PathBuf>,
    },
    /// The robustness study: every controller in lockstep with the command delayed, jittered,
    /// lost or missed, judged bounded or not; delay margin, jitter margin and miss tolerance
    /// per controller by bisection. See the README's "Robustness sweep".
    Sweep(SweepArgs),
    /// The plant agent: simulates the arm and serves it over Zenoh.
    Plant {
        /// A scenario TOML file (see `slidewire scenario`); the controller learns it from the
        /// plant's run description. Default: the paper's Section 4.
        #[arg(long, value_name = "FILE")]
        scenario: Option<PathBuf>,
        /// The plant this agent serves (`plants` lists them): `arm`, the paper's simulated arm,
        /// or one of the program's own (a simulator, a robot's driver).
        #[arg(long, value_name = "NAME", default_value = slidewire_plant::SIMULATED_ARM)]
        plant: String,
        /// Symmetric actuator limit in N·m, over the scenario's (the plant owns it; the
        /// controller learns it).
        #[arg(long, value_name = "NM", value_parser = parse_limit)]
        saturation: Option<f64>,
        /// Pace on the wall clock instead of lockstep.
        #[arg(long)]
        realtime: bool,
        /// Real-time pacing: spin (the only one that meets 0.1 % deadline misses and 100 µs
        /// p99 jitter here; one core busy), hybrid (sleep, then spin the last --spin-margin) or
        /// sleep (no CPU cost, OS wake-up jitter of ~0.1-1 ms).
        #[arg(long, value_enum, default_value = "spin")]
        timing: TimingArg,
        /// Hybrid timing: how long to spin before each deadline.
        #[arg(long, value_name = "DURATION", default_value = "200us", value_parser = parse_duration)]
        spin_margin: Duration,
        /// Real time: run the pacing thread in SCHED_FIFO at this priority (1-99; ros2_control
        /// uses 50), so no ordinary thread delays its wake-ups, and every other thread of the
        /// plant (zenoh's receive and transmit threads, telemetry) one below it, so the loop's
        /// messages do not wait behind ordinary threads either. Needs root, CAP_SYS_NICE or
        /// `ulimit -r`; refused, the plant says so and runs in the ordinary class.
        #[arg(long, value_name = "PRIORITY", requires = "realtime", value_parser = clap::value_parser!(u8).range(1..=99))]
        rt_priority: Option<u8>,
        /// Serve several robots from this one process (comma-separated ids, e.g.
        /// arm1,arm2,arm3), instead of --robot: a lab on one host. Each robot has its own keys,
        /// run, controller and counts; in real time one pacing thread runs them all. Not with
        /// --trace or --auth-key (one robot's file each: run one plant per robot for those).
        #[arg(long, value_name = "ID,...", value_delimiter = ',', num_args = 1.., conflicts_with_all = ["robot", "trace", "auth_key"])]
        robots: Vec<String>,
        /// Lockstep: how long to wait for each command before applying the safe torque.
        #[arg(long, value_name = "DURATION", default_value = "500ms", value_parser = parse_duration)]
        lockstep_timeout: Duration,
        /// Lockstep: no command from any controller for this long (over consecutive timeouts)
        /// ends the run with an error: the controller is gone.
        #[arg(long, value_name = "DURATION", default_value = "5s", value_parser = parse_duration)]
        give_up: Duration,
        /// Lockstep: how the plant waits for each command. adaptive (a thread of its own spins
        /// for a bounded time learned from the recent round trips, then parks), spin (spins
        /// until each command: one core busy), park (a thread wake-up per command), callback
        /// (zenoh's receive callback runs the loop) or callback-spin (the callback runs the
        /// loop and the plant's thread spins beside it, one core busy, so zenoh's threads wake
        /// on a running core; the default, adaptive for a lab of several --robots). See
        /// docs/performance.md.
        #[arg(long, value_enum, default_value = "callback-spin", conflicts_with = "realtime")]
        wait: WaitArg,
        /// Same as --wait spin (kept for scripts written before --wait).
        #[arg(long, conflicts_with_all = ["realtime", "wait"])]
        busy_poll: bool,
        /// Send the states batched, not express (zenoh may hold them up to its batching time, a
        /// millisecond). Default: express; with several --robots in real time each tick's states
        /// leave together in one batch, the last express (docs/performance.md, "A lab on one
        /// host").
        #[arg(long)]
        batched: bool,
        /// Real time: no valid command for this long trips the watchdog (safe torque).
        #[arg(long, value_name = "DURATION", default_value = "20ms", value_parser = parse_duration)]
        watchdog: Duration,
        /// Real time: a period starting later than this after its deadline is a deadline miss.
        #[arg(long, value_name = "DURATION", default_value = "100us", value_parser = parse_duration)]
        deadline_tolerance: Duration,
        /// What the actuator applies without a valid command (default: the scenario's; the
        /// paper's is zero).
        #[arg(long, value_enum)]
        safe_torque: Option<SafeTorqueArg>,
        /// How long to wait for a controller before starting.
        #[arg(long, value_name = "DURATION", default_value = "30s", value_parser = parse_duration)]
        wait_for_controller: Duration,
        /// Also wait for a dashboard before starting (it records from the first sample).
        #[arg(long)]
        wait_for_dashboard: bool,
        /// Run length in seconds (default: the paper's 10 s).
        #[arg(long, value_name = "S")]
        duration: Option<f64>,
        /// Write the metrics and network figures as JSON.
        #[arg(long, value_name = "PATH")]
        json: Option<PathBuf>,
        /// Write every sample as CSV (floats in round-trip form): k, t, q, q̇, the command held
        /// and the torque applied, the state the command was computed from and the controller
        /// that sent it (both empty: a safe-torque period).
        #[arg(long, value_name = "PATH")]
        trace: Option<PathBuf>,
        /// Lockstep: replay the command delays of a --trace CSV (period k applies the command
        /// of the state its `command_from_k` names) instead of --inject-in-*.
        #[arg(long, value_name = "FILE", conflicts_with = "realtime")]
        delay_trace: Option<PathBuf>,
        #[command(flatten)]
        auth: AuthArgs,
        #[command(flatten)]
        zenoh: ZenohArgs,
        #[command(flatten)]
        inject: InjectArgs,
        #[command(flatten)]
        names: NameArgs,
    },
    /// The controller agent: answers the plant's states with torques over Zenoh.
    Controller {
        /// Controller: a registered law (`laws` lists them): the paper's nfsmc, anfsmc,
        /// anfsmc-as, sfsmc, anftsmc, fntsmc, and those of the program's own registry.
        #[arg(long, short, default_value = "anfsmc-as")]
        controller: String,
        /// TOML file overriding controller parameters (see `slidewire params`).
        #[arg(long, value_name = "FILE")]
        params: Option<PathBuf>,
        /// How long to wait for the plant.
        #[arg(long, value_name = "DURATION", default_value = "30s", value_parser = parse_duration)]
        wait_for_plant: Duration,
        /// Keep running when the plant leaves (serve its next run: the law starts afresh).
        #[arg(long)]
        stay: bool,
        /// Without --stay: how long a plant that left mid-run (a router restart, a network cut)
        /// may take to come back before the controller ends (one that finished its run ends it
        /// at once).
        #[arg(long, value_name = "DURATION", default_value = "30s", value_parser = parse_duration)]
        plant_grace: Duration,
        /// Hot standby: follow the states and keep the law warm (shadow commands), publish
        /// nothing until the active controller is gone, then take over.
        #[arg(long)]
        standby: bool,
        /// Standby: the active controller's leaving (its token vanished, or the plant released
        /// it after a watchdog trip) is acted on at once; a standby that never saw any
        /// controller bound (started alone) takes over after this many states without one.
        #[arg(long, value_name = "STATES", default_value_t = 5, value_parser = clap::value_parser!(u32).range(1..=100_000))]
        takeover_after: u32,
        /// Wait for a dashboard before answering states (it records from the first sample).
        #[arg(long)]
        wait_for_dashboard: bool,
        /// Who answers each state: callback (zenoh's receive callback, the default: the fastest
        /// in every benchmark run, see the README's Speed section), callback-spin (the callback
        /// answers and the controller's thread spins beside it, one core busy: for a controller
        /// with a host of its own), or a thread of the controller's own that waits adaptive, spin
        /// or park (see `slidewire plant --help`).
        #[arg(long, value_enum, default_value = "callback")]
        wait: WaitArg,
        /// Send the commands batched, not express (see `slidewire plant --help`, --batched).
        #[arg(long)]
        batched: bool,
        /// Run every thread of the controller (zenoh's receive and transmit threads, the
        /// answering and telemetry threads) in SCHED_FIFO at this priority (1-99), so a state
        /// or command does not wait behind ordinary threads: beside a plant with
        /// `--rt-priority N`, give N-1. Needs root, CAP_SYS_NICE or `ulimit -r`; refused, the
        /// controller says so and runs in the ordinary class.
        #[arg(long, value_name = "PRIORITY", value_parser = clap::value_parser!(u8).range(1..=99))]
        rt_priority: Option<u8>,
        /// Serve several robots from this one process (comma-separated ids, e.g.
        /// arm1,arm2,arm3), instead of --robot: one controller per robot, each with its own id,
        /// law state and counts, on one session (the lab of `plant --robots`). Not with
        /// --auth-key (one robot's key: run one controller per robot for that).
        #[arg(long, value_name = "ID,...", value_delimiter = ',', num_args = 1.., conflicts_with_all = ["robot", "auth_key"])]
        robots: Vec<String>,
        #[command(flatten)]
        auth: AuthArgs,
        #[command(flatten)]
        zenoh: ZenohArgs,
        #[command(flatten)]
        inject: InjectArgs,
        #[command(flatten)]
        names: NameArgs,
    },
    /// A Zenoh router (what `zenohd` runs, without plugins): agents in client mode meet through
    /// it, and its access control decides who may publish what (see config/secure/ and the
    /// README's "Securing a deployment"). `zenohd` 1.10.2 works in its place.
    Router {
        /// A zenoh JSON5 configuration file (e.g. config/secure/router.json5); the flags
        /// override it. Without a file and without --listen, listens on tcp/0.0.0.0:7447.
        #[arg(long, value_name = "FILE")]
        zenoh_config: Option<PathBuf>,
        /// Endpoint to listen on, e.g. tcp/0.0.0.0:7447 or tls/192.168.1.10:7447 (repeatable).
        #[arg(long, value_name = "ENDPOINT")]
        listen: Vec<String>,
        /// Another router to connect to (repeatable).
        #[arg(long, value_name = "ENDPOINT")]
        connect: Vec<String>,
        /// How zenoh's threads are laid out: `zenoh` (its own, zenohd's: receive workers and
        /// a transmit thread apart) or `one-worker` (one thread receives, routes and transmits
        /// for every link, as the loop agents run: a message through the router wakes one
        /// thread, not two; docs/performance.md, "Through a router"). With one worker, a link whose
        /// queue is full (a slow subscriber) holds every link: up to 1 ms for a message that may
        /// be dropped (the loop's, telemetry), up to 5 s for one that may not. For a few robots,
        /// not for a router many hosts share. ZENOH_RUNTIME, if set, overrides it.
        #[arg(long, value_enum, default_value_t = RouterRuntime::Zenoh)]
        runtime: RouterRuntime,
    },
    /// Secure deployments: `secure init` writes the certificates, logins, router
    /// configuration and per-robot keys of one (see the README's "Securing a deployment").
    #[command(subcommand)]
    Secure(SecureCommand),
    /// A link emulator: a TCP relay between Zenoh agents that delays, jitters, rate-limits and
    /// stalls their traffic (see the README's "Link emulator").
    Link(slidewire_link::LinkArgs),
    /// List the registered laws: the paper's six and the program's own.
    Laws,
    /// List the registered plants: the paper's simulated arm and the program's own.
    Plants,
    /// Print a scenario as a TOML file: the paper's Section 4, or --scenario FILE checked field
    /// by field (a CSV reference inline): a starting point for your own arm and scenario.
    Scenario {
        /// A scenario file to check and print.
        #[arg(long, value_name = "FILE")]
        scenario: Option<PathBuf>,
    },
    /// Print the effective controller parameters as a TOML file (the paper's values, or those
    /// of --params merged over them): a starting point for your own parameter file.
    Params {
        /// TOML file to merge over the paper's values.
        #[arg(long, value_name = "FILE")]
        params: Option<PathBuf>,
    },
}

/// `slidewire secure …`.
#[derive(Subcommand, Debug)]
enum SecureCommand {
    /// Write everything a secure deployment needs into a new directory (outside the
    /// repository; secrets with mode 0600): a CA, the router's certificate and configuration
    /// (TLS, mutual TLS, a random password per login, access control per robot and role), each
    /// robot's plant and controller configuration with its own certificate, login and
    /// authentication key, and the dashboard's. Nothing existing is overwritten.
    Init {
        /// The robots, comma-separated (e.g. arm1,arm2).
        #[arg(long, value_name = "IDS", value_delimiter = ',', required = true)]
        robots: Vec<String>,
        /// The new directory to write (it must not exist).
        #[arg(long, value_name = "DIR")]
        out: PathBuf,
        /// The router's endpoint, which every client dials (its host goes into the router's
        /// certificate).
        #[arg(long, value_name = "ENDPOINT", default_value = "tls/127.0.0.1:7447")]
        listen: String,
        /// Another address or DNS name of the router for its certificate (repeatable).
        #[arg(long = "name", value_name = "HOST")]
        names: Vec<String>,
        /// Key prefix of the deployment.
        #[arg(long, default_value = slidewire_protocol::keys::DEFAULT_PREFIX)]
        prefix: String,
    },
}

/// `slidewire sweep`. Lists are comma-separated; in a delay list a bare number takes the unit
/// of the last item (`0,1,2,5,10,20ms` is all milliseconds), else it counts samples.
#[derive(Args, Debug)]
struct SweepArgs {
    /// Controllers, comma-separated, or `all` for every registered law (anfsmc-as runs with
    /// the paper's ±50 N·m actuator, the others ideal).
    #[arg(long, value_name = "LIST", default_value = "all")]
    controllers: String,
    /// Constant command delays of the grid.
    #[arg(long, value_name = "LIST", default_value = "0,1,2,5,10,20ms", value_parser = SpanList::parse)]
    delays: SpanList,
    /// Jitters of the grid: each command's delay is uniform in [delay, delay + jitter].
    #[arg(long, value_name = "LIST", default_value = "0", value_parser = SpanList::parse)]
    jitter: SpanList,
    /// Loss probabilities of the grid.
    #[arg(long, value_name = "LIST", default_value = "0", value_parser = List::<Loss>::parse)]
    loss: List<Loss>,
    /// Deadline-miss patterns of the grid: m/K misses the last m commands of every K samples
    /// (0: none).
    #[arg(long, value_name = "LIST", default_value = "0", value_parser = List::<Misses>::parse)]
    misses: List<Misses>,
    /// Seeds per random cell (jitter or loss) and per jitter-margin probe: 0..N.
    #[arg(long, value_name = "N", default_value_t = slidewire_sweep::DEFAULT_SEEDS, value_parser = clap::value_parser!(u64).range(1..=1000))]
    seeds: u64,
    /// The constant delay L of the jitter margin (delays in [L, L + J]).
    #[arg(long, value_name = "DELAY", default_value = "1ms", value_parser = parse_span)]
    jitter_at: Span,
    /// The grid only: no margin searches.
    #[arg(long)]
    no_margins: bool,
    /// Replay a plant --trace CSV's command delays: one more cell per controller.
    #[arg(long, value_name = "FILE")]
    delay_trace: Option<PathBuf>,
    #[command(flatten)]
    common: CommonArgs,
    /// Write the figures (IAE against delay, delay × jitter map) into this directory.
    #[arg(long, value_name = "DIR")]
    plots: Option<PathBuf>,
    /// Write a Rerun recording of every grid cell (one entity tree per cell).
    #[arg(long, value_name = "PATH")]
    rrd: Option<PathBuf>,
    /// Also run every controller × delay × jitter cell for real, one after the other: the
    /// plant paced at 1 kHz, the controller reaching it through `slidewire link` with the
    /// cell's delay and jitter on the command path; beside each, the lockstep runs at the
    /// delay the plant measured. Each takes --duration of wall time.
    #[arg(long)]
    realtime: bool,
}

impl SweepArgs {
    fn into_options(self, laws: &Registry, plants: &Plants) -> anyhow::Result<SweepOptions> {
        let a = self;
        let controllers = if a.controllers == "all" {
            laws.laws().to_vec()
        } else {
            laws.parse_list(&a.controllers).map_err(|e| anyhow::anyhow!("--controllers: {e}"))?
        };
        Ok(SweepOptions {
            controllers,
            plant: plant(plants, &a.common.plant)?,
            scenario: a.common.scenario,
            laws: laws.clone(),
            delays: a.delays,
            jitters: a.jitter,
            losses: a.loss.0.into_iter().map(|l| l.0).collect(),
            misses: a.misses.0.into_iter().map(|m| m.0).collect(),
            seeds: a.seeds,
            jitter_at: a.jitter_at,
            margins: !a.no_margins,
            delay_trace: a.delay_trace,
            duration_s: a.common.duration,
            params: a.common.params,
            json: a.common.json,
            plots: a.plots,
            rrd: a.rrd,
            realtime: a.realtime,
            ..SweepOptions::default()
        })
    }
}

#[derive(Args, Debug)]
struct CommonArgs {
    /// A scenario TOML file: arm, nominal model, disturbance, reference, initial state, period,
    /// actuator (see `slidewire scenario`). Default: the paper's Section 4.
    #[arg(long, value_name = "FILE")]
    scenario: Option<PathBuf>,
    /// Run length in seconds (default: the scenario's; the paper's is 10 s).
    #[arg(long, value_name = "S")]
    duration: Option<f64>,
    /// The plant (`plants` lists them): `arm`, the paper's simulated arm, or one of the
    /// program's own.
    #[arg(long, value_name = "NAME", default_value = slidewire_plant::SIMULATED_ARM)]
    plant: String,
    /// TOML file overriding controller parameters (see `slidewire params`).
    #[arg(long, value_name = "FILE")]
    params: Option<PathBuf>,
    /// Write the metrics as JSON to this file.
    #[arg(long, value_name = "PATH")]
    json: Option<PathBuf>,
}

/// Zenoh connection (the same flags on every agent).
#[derive(Args, Debug)]
struct ZenohArgs {
    /// A zenoh JSON5 configuration file; the flags below override it.
    #[arg(long, value_name = "FILE")]
    zenoh_config: Option<PathBuf>,
    /// Session mode.
    #[arg(long, value_enum)]
    mode: Option<ModeArg>,
    /// Endpoint to listen on, e.g. tcp/127.0.0.1:7447 (repeatable).
    #[arg(long, value_name = "ENDPOINT")]
    listen: Vec<String>,
    /// Endpoint to connect to, e.g. tcp/192.168.1.10:7447 (repeatable).
    #[arg(long, value_name = "ENDPOINT")]
    connect: Vec<String>,
    /// Turn multicast scouting on (off by default).
    #[arg(long)]
    multicast_scouting: bool,
    /// Use zenoh's low-latency transport (no QoS queues, no fragmentation); effective on a
    /// link when both ends set it. Experimental: about 15 % less round trip on loopback, but
    /// seen to deadlock with many sessions in one process.
    #[arg(long)]
    low_latency: bool,
}

impl From<ZenohArgs> for SessionOptions {
    fn from(a: ZenohArgs) -> Self {
        Self {
            config_file: a.zenoh_config,
            mode: a.mode.map(|m| match m {
                ModeArg::Peer => Mode::Peer,
                ModeArg::Client => Mode::Client,
                ModeArg::Router => Mode::Router,
            }),
            listen: a.listen,
            connect: a.connect,
            multicast_scouting: a.multicast_scouting,
            low_latency: a.low_latency,
        }
    }
}

/// End-to-end authentication of the robot's messages (PROTOCOL.md, "Authentication").
#[derive(Args, Debug)]
struct AuthArgs {
    /// The robot's authentication key: a file of 64 hexadecimal digits that only its owner may
    /// read (`slidewire secure init` writes one per robot). Every message this agent publishes
    /// carries its tag, and the robot's messages without it are refused. Give the plant and
    /// every controller of the robot the same file, and nobody else; without it, anyone who
    /// reaches the bus can command the arm unless a router's access control stops them.
    #[arg(long, value_name = "FILE")]
    auth_key: Option<PathBuf>,
}

impl AuthArgs {
    fn load(&self, robot: &str) -> anyhow::Result<Option<slidewire_protocol::AuthKey>> {
        let Some(path) = &self.auth_key else { return Ok(None) };
        let key = slidewire_protocol::AuthKey::load(path)?;
        tracing::info!(robot, key = %path.display(), "messages authenticated with the robot's key");
        Ok(Some(key))
    }
}

/// Latency injection. Delays accept `5ms`, `250us`, `1.5s` or a number of samples (`3`,
/// `3samples`); in lockstep a time is rounded to samples of the control period.
#[derive(Args, Debug)]
struct InjectArgs {
    /// Fixed delay on what this agent sends (demo: on the command path).
    #[arg(long, value_name = "DELAY", default_value = "0", value_parser = parse_span)]
    inject_delay: Span,
    /// Extra uniform delay in [0, JITTER] per message (seeded).
    #[arg(long, value_name = "JITTER", default_value = "0", value_parser = parse_span)]
    inject_jitter: Span,
    /// Probability that a message is dropped.
    #[arg(long, value_name = "P", default_value_t = 0.0)]
    inject_loss: f64,
    /// Fixed delay on what this agent receives.
    #[arg(long, value_name = "DELAY", default_value = "0", value_parser = parse_span)]
    inject_in_delay: Span,
    /// Extra uniform delay on what this agent receives.
    #[arg(long, value_name = "JITTER", default_value = "0", value_parser = parse_span)]
    inject_in_jitter: Span,
    /// Probability that a received message is dropped.
    #[arg(long, value_name = "P", default_value_t = 0.0)]
    inject_in_loss: f64,
    /// Seed of the injected jitter and loss. With --robots, each robot draws from a stream of
    /// its own derived from this seed and its id (`slidewire::cli::lab_seed`).
    #[arg(long, default_value_t = 0)]
    seed: u64,
}

impl InjectArgs {
    fn outbound(&self) -> LinkSpec {
        LinkSpec { delay: self.inject_delay, jitter: self.inject_jitter, loss: self.inject_loss }
    }
    fn inbound(&self) -> LinkSpec {
        LinkSpec {
            delay: self.inject_in_delay,
            jitter: self.inject_in_jitter,
            loss: self.inject_in_loss,
        }
    }
    fn validate(&self) -> anyhow::Result<()> {
        self.outbound().validate().map_err(|e| anyhow::anyhow!("--inject-loss: {e}"))?;
        self.inbound().validate().map_err(|e| anyhow::anyhow!("--inject-in-loss: {e}"))
    }
}

#[derive(Args, Debug)]
struct NameArgs {
    /// Robot id (one key chunk, e.g. arm1).
    #[arg(long, default_value = DEFAULT_ROBOT)]
    robot: String,
    /// Key-expression prefix.
    #[arg(long, default_value = DEFAULT_PREFIX)]
    prefix: String,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum ModeArg {
    Peer,
    Client,
    Router,
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum TimingArg {
    Sleep,
    Hybrid,
    Spin,
}

impl From<TimingArg> for Timing {
    fn from(t: TimingArg) -> Self {
        match t {
            TimingArg::Sleep => Timing::Sleep,
            TimingArg::Hybrid => Timing::Hybrid,
            TimingArg::Spin => Timing::Spin,
        }
    }
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum WaitArg {
    Adaptive,
    Spin,
    Park,
    Callback,
    CallbackSpin,
}

impl From<WaitArg> for LoopWait {
    fn from(w: WaitArg) -> Self {
        match w {
            WaitArg::Adaptive => LoopWait::Adaptive,
            WaitArg::Spin => LoopWait::Spin,
            WaitArg::Park => LoopWait::Park,
            WaitArg::Callback => LoopWait::Callback,
            WaitArg::CallbackSpin => LoopWait::CallbackSpin,
        }
    }
}

#[derive(Clone, Copy, Debug, ValueEnum)]
enum SafeTorqueArg {
    /// Zero torque.
    Zero,
    /// Hold against gravity with the nominal model.
    GravityHold,
}

/// The comment `slidewire scenario` puts above the file.
const SCENARIO_HEADER: &str = "\
# A slidewire scenario (`--scenario FILE` on simulate, compare, sweep, demo, plant).
# Every field is required but `actuator_limit_nm` (absent: an ideal actuator) and `[nominal]`
# (absent: the laws get no nominal model, and those that need one refuse the scenario).
# safe_torque: \"zero\" or \"gravity_hold\".  [disturbance] kind: \"eq84\" (these coefficients) or
# \"none\".  [reference] kind: \"eq85\"; \"step\" (from_rad, to_rad, at_s); \"sines\" (offset_rad and
# [[reference.terms]] of amplitude_rad, frequency_hz, phase_rad); \"csv\" (path, relative to
# this file, or data inline: a header q_d1,q_d2,qdot_d1,qdot_d2,qddot_d1,qddot_d2 and a row per
# control period). Two joints only. Units are in the names (s, rad, N·m, kg, m).
";

use slidewire_protocol::inject::parse_time as parse_duration;

/// `--saturation NM`: an actuator limit, finite and above zero (0 does not mean "no limit").
fn parse_limit(text: &str) -> Result<f64, String> {
    match text.trim().parse::<f64>() {
        Ok(v) if v.is_finite() && v > 0.0 => Ok(v),
        Ok(_) => Err(format!(
            "{text}: give a limit above 0 in N·m (the paper's is 50); for an ideal actuator leave --saturation out (or give --no-saturation to the demo)"
        )),
        Err(e) => Err(format!("{text}: {e}: give a limit in N·m, e.g. 50")),
    }
}

/// The dashboard's `--flush-every`: 10 ms at least (each flush writes every stream's buffers;
/// 0 would flush on every message and spin a core).
fn parse_flush_every(text: &str) -> Result<Duration, String> {
    let every = parse_duration(text)?;
    if every < Duration::from_millis(10) {
        return Err(format!("{text}: flush at most every 10ms (e.g. 1s, the default)"));
    }
    Ok(every)
}

fn offline(
    common: CommonArgs,
    plots: Option<PathBuf>,
    rrd: Option<PathBuf>,
    laws: &Registry,
    plants: &Plants,
) -> anyhow::Result<OfflineOptions> {
    Ok(OfflineOptions {
        plant: plant(plants, &common.plant)?,
        scenario: common.scenario,
        duration_s: common.duration,
        params: common.params,
        json: common.json,
        plots,
        rrd,
        laws: laws.clone(),
    })
}

/// The plant `--plant` names.
fn plant(plants: &Plants, name: &str) -> anyhow::Result<PlantEntry> {
    plants.get(name).map_err(|e| anyhow::anyhow!("--plant: {e}"))
}

/// The law `-c` names.
fn law(laws: &Registry, name: &str) -> anyhow::Result<Law> {
    laws.get(name).map_err(|e| anyhow::anyhow!("--controller: {e}"))
}

async fn run(cli: Cli, laws: &Registry, plants: &Plants) -> anyhow::Result<()> {
    match cli.command {
        Command::Simulate {
            controller,
            saturation,
            delay_samples,
            delay_trace,
            common,
            plots,
            rrd,
        } => commands::simulate(
            law(laws, &controller)?,
            saturation,
            delay_samples,
            delay_trace.as_deref(),
            &offline(common, plots, rrd, laws, plants)?,
        )
        .map(drop),
        Command::Sweep(args) => commands::sweep(&args.into_options(laws, plants)?).map(drop),
        Command::Compare { common, plots, rrd } => {
            commands::compare(&offline(common, plots, rrd, laws, plants)?).map(drop)
        }
        Command::Dashboard { rrd, viewer, robots, prefix, flush_every, no_footer, nice, zenoh } => {
            if let Some(n) = nice {
                let threads = slidewire_dashboard::agent::lower_priority(n)
                    .map_err(|e| anyhow::anyhow!("--nice {n}: {e}"))?;
                tracing::info!("dashboard at nice {n} ({threads} threads)");
            }
            let session = zenoh.into();
            let destination =
                crate::agents::DashboardDestination { rrd, viewer, footer: !no_footer };
            crate::agents::dashboard(&session, &prefix, robots, destination, flush_every, laws)
                .await
                .map(drop)
        }
        Command::Secure(SecureCommand::Init { robots, out, listen, names, prefix }) => {
            let opts = crate::secure::InitOptions { robots, out, listen, names, prefix };
            let dir = crate::secure::init(&opts)?;
            print!("{}", crate::secure::next_steps(&opts, &dir));
            Ok(())
        }
        Command::Router { zenoh_config, listen, connect, .. } => {
            crate::agents::router(zenoh_config, listen, connect).await
        }
        Command::Link(args) => {
            slidewire_link::run(args, slidewire_harness::session::shutdown_signal())
                .await
                .map(drop)?;
            Ok(())
        }
        Command::Plants => {
            for p in plants.entries() {
                println!("{:<12} {}", p.name(), p.summary());
            }
            Ok(())
        }
        Command::Laws => {
            for l in laws.laws() {
                println!("{:<12} {:<10} {}", l.name(), l.title(), l.summary());
            }
            Ok(())
        }
        Command::Scenario { scenario } => {
            let s = load_scenario(scenario.as_deref(), None)?;
            print!("{SCENARIO_HEADER}{}", s.to_toml_string());
            Ok(())
        }
        Command::Params { params } => {
            load_params(params.as_deref(), laws).map(|p| print!("{}", p.to_toml_string(laws)))
        }
        Command::Demo {
            controller,
            saturation,
            no_saturation,
            realtime,
            timing,
            rrd,
            viewer,
            no_dashboard,
            common,
            inject,
            names,
        } => {
            inject.validate()?;
            anyhow::ensure!(
                inject.inbound().is_ideal(),
                "the demo injects on the command path with --inject-delay, --inject-jitter and \
                 --inject-loss; --inject-in-* are per-agent options of `slidewire plant` and \
                 `slidewire controller`"
            );
            let law = law(laws, &controller)?;
            // --saturation, else the scenario's actuator, else the law's default.
            let scenario_limit = match &common.scenario {
                Some(file) => load_scenario(Some(file), None)?.plant.torque_limit_nm,
                None => None,
            };
            let saturation = match (saturation, no_saturation) {
                (Some(limit), _) => Some(limit),
                (None, false) => scenario_limit.or(law.default_actuator_limit_nm()),
                (None, true) => None,
            };
            let opts = DemoOptions {
                law,
                plant: plant(plants, &common.plant)?,
                scenario: common.scenario,
                laws: laws.clone(),
                saturation_nm: saturation,
                real_time: realtime,
                duration_s: common.duration,
                params: common.params,
                json: common.json,
                inject: inject.outbound(),
                seed: inject.seed,
                prefix: names.prefix,
                robot: names.robot,
                timing: timing.into(),
                dashboard: !no_dashboard,
                rrd,
                viewer,
            };
            crate::demo::demo(&opts).await.map(drop)
        }
        Command::Plant {
            scenario,
            plant: plant_name,
            saturation,
            realtime,
            timing,
            spin_margin,
            rt_priority,
            robots,
            lockstep_timeout,
            give_up,
            wait,
            busy_poll,
            batched,
            watchdog,
            deadline_tolerance,
            safe_torque,
            wait_for_controller,
            wait_for_dashboard,
            duration,
            json,
            trace,
            delay_trace,
            auth,
            zenoh,
            inject,
            names,
        } => {
            inject.validate()?;
            let mut scenario = load_scenario(scenario.as_deref(), duration)?;
            if saturation.is_some() {
                scenario = scenario.with_saturation(saturation);
            }
            if let Some(safe) = safe_torque {
                scenario.safe_torque = match safe {
                    SafeTorqueArg::Zero => SafeTorque::Zero,
                    SafeTorqueArg::GravityHold => SafeTorque::GravityHold,
                };
            }
            scenario.validate()?;
            let robots = if robots.is_empty() { vec![names.robot.clone()] } else { robots };
            let keys = Keys::new(&names.prefix, &robots[0])?;
            let mode = if realtime { LoopMode::RealTime } else { LoopMode::Lockstep };
            let (mut config, _) = slidewire_harness::pair::agent_configs(
                &scenario,
                &keys,
                ControllerKind::Anfsmc.law(),
                Default::default(),
                mode,
            );
            config.model = plant(plants, &plant_name)?;
            config.timing = timing.into();
            config.spin_margin = spin_margin;
            config.rt_priority = rt_priority;
            config.lockstep_timeout = lockstep_timeout;
            config.lockstep_give_up = give_up;
            config.lockstep_wait = if busy_poll { LoopWait::Spin } else { wait.into() };
            config.express = !batched;
            config.watchdog_timeout = watchdog;
            config.deadline_tolerance = deadline_tolerance;
            config.wait_for_controller = wait_for_controller;
            config.wait_for_dashboard = wait_for_dashboard;
            config.inject_out = inject.outbound();
            config.inject_in = inject.inbound();
            config.seed = inject.seed;
            config.auth = auth.load(&names.robot)?;
            if let Some(file) = delay_trace {
                anyhow::ensure!(
                    inject.inbound().is_ideal(),
                    "--delay-trace replaces --inject-in-*: give one"
                );
                let trace = load_delay_trace(&file)?;
                anyhow::ensure!(
                    trace.len() as u64 >= scenario.samples(),
                    "--delay-trace {} has {} periods, the run {}: shorten it with --duration",
                    file.display(),
                    trace.len(),
                    scenario.samples()
                );
                config.inject_in_trace = Some(trace);
            }
            let configs =
                per_robot(&robots, &names.prefix, inject.seed, &config, |c, keys, seed| {
                    c.keys = keys;
                    c.seed = seed;
                })?;
            crate::agents::plant(&zenoh.into(), configs, &scenario, json, trace, laws)
                .await
                .map(drop)
        }
        Command::Controller {
            controller,
            params,
            wait_for_plant,
            stay,
            plant_grace,
            standby,
            takeover_after,
            wait_for_dashboard,
            wait,
            batched,
            rt_priority,
            robots,
            auth,
            zenoh,
            inject,
            names,
        } => {
            inject.validate()?;
            let robots = if robots.is_empty() { vec![names.robot.clone()] } else { robots };
            let keys = Keys::new(&names.prefix, &robots[0])?;
            let mut config = ControllerAgentConfig::new(keys, law(laws, &controller)?);
            config.params = load_params(params.as_deref(), laws)?;
            config.wait_for_plant = wait_for_plant;
            config.exit_when_plant_leaves = !stay;
            config.plant_grace = plant_grace;
            config.standby = standby;
            config.takeover_after = takeover_after;
            config.wait_for_dashboard = wait_for_dashboard;
            config.wait = wait.into();
            config.express = !batched;
            config.inject_in = inject.inbound();
            config.inject_out = inject.outbound();
            config.seed = inject.seed;
            config.auth = auth.load(&names.robot)?;
            let configs =
                per_robot(&robots, &names.prefix, inject.seed, &config, |c, keys, seed| {
                    c.keys = keys;
                    c.seed = seed;
                })?;
            crate::agents::controller(&zenoh.into(), configs, rt_priority).await.map(drop)
        }
    }
}

/// One copy of `config` per robot of `--robots`, each robot named once; `set` gives it the
/// robot's keys and its injection seed: `seed` itself for one robot, and in a lab of several
/// [`lab_seed`]`(seed, robot)`, so that no two robots draw the same jitter and losses.
fn per_robot<C: Clone>(
    robots: &[String],
    prefix: &str,
    seed: u64,
    config: &C,
    set: impl Fn(&mut C, Keys, u64),
) -> anyhow::Result<Vec<C>> {
    let mut configs = Vec::with_capacity(robots.len());
    for (i, robot) in robots.iter().enumerate() {
        anyhow::ensure!(
            !robots[..i].contains(robot),
            "--robots names `{robot}` twice: give each robot once"
        );
        let mut c = config.clone();
        let seed = if robots.len() > 1 { lab_seed(seed, robot) } else { seed };
        set(&mut c, Keys::new(prefix, robot)?, seed);
        configs.push(c);
    }
    Ok(configs)
}

/// The injection seed of `robot` in a lab (`--robots`) run with `--seed seed`: a stream of
/// its own, named by the robot (not by its place in the list, so reordering `--robots` keeps
/// every robot's draws), the same on the plant's and the controller's side.
pub fn lab_seed(seed: u64, robot: &str) -> u64 {
    slidewire_protocol::inject::stream_seed(seed, &format!("robot/{robot}"))
}

/// How `slidewire router` lays out zenoh's threads (`--runtime`).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, clap::ValueEnum)]
pub enum RouterRuntime {
    /// zenoh's own (zenohd's): two receive workers, transmission on a thread of its own.
    #[default]
    Zenoh,
    /// One worker receives, routes and transmits for every link
    /// (`slidewire_protocol::session::LOOP_RUNTIME`, the loop agents' own).
    OneWorker,
}

/// Runs the `slidewire` command line with the laws of `laws`: every command (`simulate`,
/// `compare`, `sweep`, `demo`, `plant`, `controller`, `dashboard`, `params`, `laws`, …) takes
/// `-c` from it, and `--params` tables are checked against it. A user's binary registers its
/// own laws beside the paper's and calls this from its `main`.
pub fn main(laws: Registry) -> ExitCode {
    main_with(laws, Plants::paper())
}

/// [`main`] with the plants of `plants` too: `--plant NAME` on `simulate`, `compare`, `sweep`,
/// `demo` and `plant` picks one (a user's simulator, or a robot's driver, beside the paper's
/// simulated `arm`).
pub fn main_with(laws: Registry, plants: Plants) -> ExitCode {
    let cli = Cli::parse();
    // ANSI colours only on a terminal, and never when NO_COLOR is set to anything non-empty
    // (https://no-color.org): logs redirected to a file or a pipe stay plain text.
    let colour = std::env::var_os("NO_COLOR").is_none_or(|v| v.is_empty())
        && std::io::IsTerminal::is_terminal(&std::io::stderr());
    {
        use tracing_subscriber::layer::SubscriberExt as _;
        use tracing_subscriber::util::SubscriberInitExt as _;
        use tracing_subscriber::{EnvFilter, Layer as _};
        let filter = EnvFilter::try_from_default_env().unwrap_or_else(|_| "info,zenoh=warn".into());
        let print = tracing_subscriber::fmt::layer()
            .with_writer(std::io::stderr)
            .with_ansi(colour)
            .with_filter(filter);
        // A router's refusals at the default level (src/refusals.rs): zenoh logs them at
        // trace and debug only. The other agents leave those zenoh events off.
        let refusals = matches!(cli.command, Command::Router { .. }).then(crate::refusals::layer);
        tracing_subscriber::registry().with(print).with(refusals).try_init().ok();
    }
    // The loop agents' zenoh runtime (slidewire_protocol::session::LOOP_RUNTIME, or
    // BURST_RUNTIME for a controller of several robots), unless the user set ZENOH_RUNTIME:
    // zenoh reads it once, at its first use, from the environment.
    let loop_agent = match &cli.command {
        Command::Plant { .. } | Command::Demo { .. } => Some(false),
        Command::Controller { robots, .. } => Some(robots.len() > 1),
        Command::Router { runtime: RouterRuntime::OneWorker, .. } => Some(false),
        _ => None,
    };
    match loop_agent.map(slidewire_protocol::session::loop_runtime) {
        Some(Some(runtime)) => {
            // SAFETY: nothing but this thread runs yet (the command line is parsed and the log
            // set up, no runtime or session started), so no thread reads the environment
            // meanwhile.
            #[allow(unsafe_code)]
            unsafe {
                std::env::set_var(slidewire_protocol::session::ZENOH_RUNTIME_ENV, runtime);
            }
        }
        // The user's ZENOH_RUNTIME is kept; a router asked for --runtime says it is not used.
        Some(None) if matches!(cli.command, Command::Router { .. }) => {
            tracing::warn!("ZENOH_RUNTIME is set: it lays out the router's threads, not --runtime");
        }
        _ => {}
    }
    let runtime =
        match tokio::runtime::Builder::new_multi_thread().worker_threads(2).enable_all().build() {
            Ok(rt) => rt,
            Err(e) => {
                eprintln!("error: cannot start the async runtime: {e}");
                return ExitCode::FAILURE;
            }
        };
    match runtime.block_on(run(cli, &laws, &plants)) {
        Ok(()) => ExitCode::SUCCESS,
        Err(e) => {
            eprintln!("error: {e:#}");
            ExitCode::FAILURE
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn seeds(robots: &[&str], seed: u64) -> Vec<(String, u64)> {
        let robots: Vec<String> = robots.iter().map(|r| (*r).to_owned()).collect();
        per_robot(&robots, "slidewire", seed, &(String::new(), 0), |c, keys, seed| {
            *c = (keys.robot().to_owned(), seed);
        })
        .unwrap()
    }

    #[test]
    fn a_limit_of_zero_or_a_flush_on_every_message_is_refused_with_what_to_give() {
        assert_eq!(parse_limit("50"), Ok(50.0));
        for bad in ["0", "-5", "nan", "inf"] {
            assert!(parse_limit(bad).unwrap_err().contains("leave --saturation out"), "{bad}");
        }
        assert!(parse_limit("fifty").unwrap_err().contains("e.g. 50"));
        assert_eq!(parse_flush_every("1s"), Ok(Duration::from_secs(1)));
        assert!(parse_flush_every("0").unwrap_err().contains("at most every 10ms"));
        assert!(parse_flush_every("5ms").is_err() && parse_flush_every("10ms").is_ok());
    }

    #[test]
    fn each_robot_of_a_lab_draws_its_own_injection_and_one_robot_the_seed_given() {
        assert_eq!(seeds(&["arm1"], 7), [("arm1".to_owned(), 7)]);
        let lab = seeds(&["arm1", "arm2", "arm3"], 7);
        let mut distinct: Vec<u64> = lab.iter().map(|(_, s)| *s).collect();
        distinct.sort_unstable();
        distinct.dedup();
        assert_eq!(distinct.len(), 3, "{lab:?}");
        assert!(lab.iter().all(|(r, s)| *s == lab_seed(7, r) && *s != 7), "{lab:?}");
        // Named by the robot: reordering --robots keeps every robot's draws; another seed moves them.
        let reordered = seeds(&["arm3", "arm1", "arm2"], 7);
        assert!(reordered.iter().all(|e| lab.contains(e)), "{reordered:?}");
        assert_ne!(seeds(&["arm1", "arm2"], 8)[0].1, lab[0].1);
        // Twice the same robot is refused.
        let twice = vec!["arm1".to_owned(), "arm1".to_owned()];
        assert!(per_robot(&twice, "slidewire", 0, &0u64, |_, _, _| {}).is_err());
    }
}
