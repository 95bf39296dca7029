//! Protocol messages → a Rerun recording. No network here: the dashboard agent feeds it what it
//! receives, and offline runs feed it the same messages built from their samples, so every
//! recording is written by this one piece of code.
//!
//! Scalars are buffered per entity and sent as columns (one chunk per entity and flush), which
//! keeps up with many robots at 1 kHz; buffers are emptied at every [`Recorder::flush`], so memory
//! stays bounded by the flush interval.
//!
//! # Entities (per robot `<r>`)
//!
//! Scalar entities hold one series per joint (or per component), named in the recording
//! (`q1`, `q2`, …); each has one row per sample of its source message.
//!
//! | entity | series | unit | source |
//! |---|---|---|---|
//! | `<r>/joints/q`, `q_ref` | q1, q2 / q_d1, q_d2 | rad | state / controller telemetry |
//! | `<r>/joints/qdot`, `qdot_ref` | q̇1, q̇2 / q̇_d1, q̇_d2 | rad/s | state / controller telemetry |
//! | `<r>/joints/e`, `edot` | e1, e2 / ė1, ė2 | rad, rad/s | controller telemetry |
//! | `<r>/joints/tau_cmd`, `tau_applied` | commanded (held) and applied torque per joint | N·m | plant telemetry |
//! | `<r>/controller/s` | s1, s2 | — | controller telemetry |
//! | `<r>/controller/b_hat` | b̂0, b̂1, b̂2 | — | controller telemetry (adaptive laws) |
//! | `<r>/controller/zeta` | ζ1, ζ2, ‖ζ‖ | — | controller telemetry (ANFSMC-AS) |
//! | `<r>/controller/tau_sa`, `delta_u` | per joint | N·m | controller telemetry (ANFSMC-AS) |
//! | `<r>/controller/eta` | η | — | controller telemetry |
//! | `<r>/controller/compute_time_us` | time the law took | µs | controller telemetry |
//! | `<r>/network/delay_us` | round trip, one way state, one way command | µs | plant telemetry (each exchange) |
//! | `<r>/network/clock_offset_us` | controller − plant clock estimate | µs | plant telemetry |
//! | `<r>/plant/period_lateness_us` | lateness of each real-time period | µs | plant telemetry (real time) |
//! | `<r>/plant/status` | watchdog tripped (0/1), deadline misses, late commands, lockstep timeouts, rejected commands | — | plant telemetry, **on change** |
//! | `<r>/arm/links`, `<r>/arm/reference` | the arm and the reference pose (ghost), line strips in the plane | m | state / controller telemetry |
//! | `<r>/events` | watchdog trips, rejections, agents joining and leaving | text | all |
//! | `/__properties/<r>/plant`, `…/controller` | run description: scenario, controller, parameters, protocol version | text | run info |
//! | `dashboard/accounting` | samples and sequence gaps per stream | text | the recorder |
//!
//! Timelines: `sample` (k), `sim_time` (k·T), and `wall_time` (arrival at the dashboard; absent
//! from offline recordings).

use std::collections::BTreeMap;
use std::fmt::Write as _;

use rerun::{RecordingStream, TimeColumn};
use slidewire_protocol::{
    AgentKind, Command, ControllerTelemetry, PlantTelemetry, RunInfo, StateSample, WatchdogState,
};

use crate::blueprint;

/// Default link lengths for drawing the arm when the run description does not give them, m
/// (Section 4).
pub const DEFAULT_LINKS_M: [f64; 2] = [1.0, 0.8];

/// The Rerun application id of every slidewire recording.
pub const APPLICATION_ID: &str = "slidewire";

/// Rows per entity after which its buffer is sent even before the periodic flush.
const MAX_BUFFERED_ROWS: usize = 2000;

/// A recorder could not write.
#[derive(Debug, thiserror::Error)]
#[error("recording: {0}")]
pub struct RecordError(pub String);

fn rerr(e: impl std::fmt::Display) -> RecordError {
    RecordError(e.to_string())
}

/// Samples, gaps and disorder of one stream.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct StreamCount {
    /// Messages recorded.
    pub received: u64,
    /// Sample indices skipped (`k` jumped by more than one).
    pub gaps: u64,
    /// Messages whose `k` was not above the previous one.
    pub out_of_order: u64,
    last_k: Option<u64>,
}

impl StreamCount {
    /// The highest sample index seen.
    pub fn last_k(&self) -> Option<u64> {
        self.last_k
    }

    fn see(&mut self, k: u64) {
        self.received += 1;
        match self.last_k {
            Some(last) if k > last => self.gaps += k - last - 1,
            Some(_) => self.out_of_order += 1,
            None => {}
        }
        self.last_k = Some(self.last_k.map_or(k, |l| l.max(k)));
    }
}

/// Per-robot accounting of the four sampled streams.
#[derive(Clone, Debug, Default, PartialEq, Eq, serde::Serialize)]
pub struct RobotAccounting {
    /// `…/state`.
    pub state: StreamCount,
    /// `…/cmd`.
    pub command: StreamCount,
    /// `…/telemetry/controller`.
    pub controller_telemetry: StreamCount,
    /// `…/telemetry/plant`.
    pub plant_telemetry: StreamCount,
}

impl RobotAccounting {
    /// Gaps over all streams.
    pub fn gaps(&self) -> u64 {
        self.state.gaps
            + self.command.gaps
            + self.controller_telemetry.gaps
            + self.plant_telemetry.gaps
    }
}

/// A buffered column of one scalar entity with `width` series.
#[derive(Default)]
struct Column {
    width: usize,
    sample: Vec<i64>,
    sim_s: Vec<f64>,
    wall_ns: Vec<i64>,
    values: Vec<f64>,
}

/// A buffered column of arm poses.
#[derive(Default)]
struct PoseColumn {
    sample: Vec<i64>,
    sim_s: Vec<f64>,
    wall_ns: Vec<i64>,
    strips: Vec<Vec<[f32; 2]>>,
}

struct RobotLog {
    /// Keyed by the entity path below the robot (`joints/q`, …).
    scalars: BTreeMap<&'static str, Column>,
    arm: PoseColumn,
    ghost: PoseColumn,
    links_m: [f64; 2],
    accounting: RobotAccounting,
    last_watchdog: WatchdogState,
    last_rejected: u64,
    last_status: Option<[f64; 5]>,
}

impl RobotLog {
    fn new() -> Self {
        Self {
            scalars: BTreeMap::new(),
            arm: PoseColumn::default(),
            ghost: PoseColumn::default(),
            links_m: DEFAULT_LINKS_M,
            accounting: RobotAccounting::default(),
            last_watchdog: WatchdogState::Ok,
            last_rejected: 0,
            last_status: None,
        }
    }
}

/// When a message was taken: sample index, simulated time, arrival wall time (ns since the
/// Unix epoch; `None` offline).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Stamp {
    /// Sample index.
    pub k: u64,
    /// Simulated time, s.
    pub t_s: f64,
    /// Arrival at the dashboard, Unix ns.
    pub wall_ns: Option<u64>,
}

/// Writes slidewire messages into a Rerun recording.
pub struct Recorder {
    rec: RecordingStream,
    robots: BTreeMap<String, RobotLog>,
    wall_timeline: bool,
}

/// Joint positions → the elbow and the tip in the plane (x right, y up; q1 from the x axis).
pub fn arm_points(q: [f64; 2], links_m: [f64; 2]) -> Vec<[f32; 2]> {
    let elbow = [links_m[0] * q[0].cos(), links_m[0] * q[0].sin()];
    let tip =
        [elbow[0] + links_m[1] * (q[0] + q[1]).cos(), elbow[1] + links_m[1] * (q[0] + q[1]).sin()];
    vec![[0.0, 0.0], [elbow[0] as f32, elbow[1] as f32], [tip[0] as f32, tip[1] as f32]]
}

/// Where a recording goes.
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Output {
    /// An `.rrd` file (parent directories are created).
    File(std::path::PathBuf),
    /// An `.rrd` file without the footer: the file sink then keeps no per-chunk index in
    /// memory (which grows by a few hundred bytes per chunk, ≈ 60 MB per robot-hour at 1 kHz),
    /// for long runs. Readable as it is (`rerun`, the stream reader); `rerun rrd optimize`
    /// adds the footer afterwards.
    FileWithoutFooter(std::path::PathBuf),
    /// A running Rerun viewer, e.g. `rerun+http://127.0.0.1:9876/proxy`.
    Viewer(String),
}

impl Output {
    /// The file or URL, for messages.
    pub fn describe(&self) -> String {
        match self {
            Self::File(p) | Self::FileWithoutFooter(p) => p.display().to_string(),
            Self::Viewer(u) => u.clone(),
        }
    }

    /// The file written, if any.
    pub fn path(&self) -> Option<&std::path::Path> {
        match self {
            Self::File(p) | Self::FileWithoutFooter(p) => Some(p),
            Self::Viewer(_) => None,
        }
    }
}

impl Recorder {
    /// A recorder writing to `output`. `wall_timeline`: messages carry arrival times
    /// (networked).
    pub fn create(
        output: &Output,
        recording_name: &str,
        wall_timeline: bool,
    ) -> Result<Self, RecordError> {
        let builder = rerun::RecordingStreamBuilder::new(APPLICATION_ID)
            .recording_name(recording_name.to_owned());
        if let Some(dir) =
            output.path().and_then(|p| p.parent()).filter(|d| !d.as_os_str().is_empty())
        {
            std::fs::create_dir_all(dir)
                .map_err(|e| RecordError(format!("cannot create {}: {e}", dir.display())))?;
        }
        let rec = match output {
            Output::File(path) => builder
                .save(path)
                .map_err(|e| RecordError(format!("cannot create {}: {e}", path.display())))?,
            Output::FileWithoutFooter(path) => {
                let options = rerun::sink::FileSinkOptions { write_footer: false };
                let sink = rerun::sink::FileSink::with_options(path, options)
                    .map_err(|e| RecordError(format!("cannot create {}: {e}", path.display())))?;
                let rec = builder.buffered().map_err(rerr)?;
                rec.set_sink(Box::new(sink));
                rec
            }
            Output::Viewer(url) => builder
                .connect_grpc_opts(url.as_str())
                .map_err(|e| RecordError(format!("cannot connect to the viewer at {url}: {e}")))?,
        };
        Ok(Self::new(rec, wall_timeline))
    }

    /// Records into `rec`. `wall_timeline`: messages carry arrival times (networked).
    pub fn new(rec: RecordingStream, wall_timeline: bool) -> Self {
        rec.set_log_time_enabled(false);
        Self { rec, robots: BTreeMap::new(), wall_timeline }
    }

    /// The underlying stream.
    pub fn stream(&self) -> &RecordingStream {
        &self.rec
    }

    /// Robots seen so far.
    pub fn robots(&self) -> impl Iterator<Item = &str> {
        self.robots.keys().map(String::as_str)
    }

    fn robot(&mut self, robot: &str) -> Result<&mut RobotLog, RecordError> {
        if !self.robots.contains_key(robot) {
            blueprint::log_series_styles(&self.rec, robot).map_err(rerr)?;
            self.robots.insert(robot.to_owned(), RobotLog::new());
            let names: Vec<String> = self.robots.keys().cloned().collect();
            blueprint::send(&self.rec, &names).map_err(rerr)?;
        }
        // Inserted above when missing.
        self.robots.get_mut(robot).ok_or_else(|| RecordError("robot table".into()))
    }

    /// Appends one row of `values` to the entity `<robot>/<path>`.
    fn push(log: &mut RobotLog, path: &'static str, at: &Stamp, values: &[f64]) {
        let c = log.scalars.entry(path).or_default();
        c.width = values.len();
        c.sample.push(at.k as i64);
        c.sim_s.push(at.t_s);
        c.wall_ns.push(at.wall_ns.map_or(0, |w| w as i64));
        c.values.extend_from_slice(values);
    }

    fn push_pose(col: &mut PoseColumn, at: &Stamp, q: [f64; 2], links: [f64; 2]) {
        col.sample.push(at.k as i64);
        col.sim_s.push(at.t_s);
        col.wall_ns.push(at.wall_ns.map_or(0, |w| w as i64));
        col.strips.push(arm_points(q, links));
    }

    /// A state sample: joint positions and velocities, and the arm's pose.
    pub fn state(&mut self, m: &StateSample, wall_ns: Option<u64>) -> Result<(), RecordError> {
        let at = Stamp { k: m.k, t_s: m.t_s, wall_ns };
        let robot = m.robot.clone();
        let log = self.robot(&robot)?;
        log.accounting.state.see(m.k);
        Self::push(log, "joints/q", &at, &m.q_rad);
        Self::push(log, "joints/qdot", &at, &m.qdot_rad_s);
        let links = log.links_m;
        Self::push_pose(&mut log.arm, &at, m.q_rad, links);
        self.maybe_flush(&robot)
    }

    /// A command (counted; its torque is recorded from the plant's telemetry, which says what
    /// was actually applied when).
    pub fn command(&mut self, m: &Command) -> Result<(), RecordError> {
        let robot = m.robot.clone();
        self.robot(&robot)?.accounting.command.see(m.k);
        Ok(())
    }

    /// The controller's signals.
    pub fn controller_telemetry(
        &mut self,
        m: &ControllerTelemetry,
        wall_ns: Option<u64>,
    ) -> Result<(), RecordError> {
        let at = Stamp { k: m.k, t_s: m.t_s, wall_ns };
        let robot = m.robot.clone();
        let log = self.robot(&robot)?;
        log.accounting.controller_telemetry.see(m.k);
        Self::push(log, "joints/q_ref", &at, &m.q_ref_rad);
        Self::push(log, "joints/qdot_ref", &at, &m.qdot_ref_rad_s);
        Self::push(log, "joints/e", &at, &m.e_rad);
        Self::push(log, "joints/edot", &at, &m.edot_rad_s);
        Self::push(log, "controller/s", &at, &m.s);
        Self::push(log, "controller/eta", &at, &[m.eta]);
        Self::push(log, "controller/compute_time_us", &at, &[m.compute_time_ns as f64 / 1e3]);
        if let Some(b) = m.b_hat {
            Self::push(log, "controller/b_hat", &at, &b);
        }
        if let Some(z) = m.zeta {
            Self::push(log, "controller/zeta", &at, &[z[0], z[1], z[0].hypot(z[1])]);
            Self::push(log, "controller/tau_sa", &at, &m.tau_sa_nm);
        }
        if let Some(du) = m.delta_u_nm {
            Self::push(log, "controller/delta_u", &at, &du);
        }
        let links = log.links_m;
        Self::push_pose(&mut log.ghost, &at, m.q_ref_rad, links);
        self.maybe_flush(&robot)
    }

    /// The plant's view of one period: torques, delays, counters; events on changes.
    pub fn plant_telemetry(
        &mut self,
        m: &PlantTelemetry,
        wall_ns: Option<u64>,
    ) -> Result<(), RecordError> {
        let at = Stamp { k: m.k, t_s: m.t_s, wall_ns };
        let robot = m.robot.clone();
        let log = self.robot(&robot)?;
        log.accounting.plant_telemetry.see(m.k);
        Self::push(log, "joints/tau_cmd", &at, &m.tau_cmd_nm);
        Self::push(log, "joints/tau_applied", &at, &m.tau_applied_nm);
        if let (Some(rtt), Some(up), Some(down)) = (m.rtt_us, m.one_way_state_us, m.one_way_cmd_us)
        {
            Self::push(log, "network/delay_us", &at, &[rtt, up, down]);
        }
        if let Some(offset) = m.clock_offset_us {
            Self::push(log, "network/clock_offset_us", &at, &[offset]);
        }
        if let Some(late) = m.period_lateness_us {
            Self::push(log, "plant/period_lateness_us", &at, &[late]);
        }
        let tripped = m.watchdog == WatchdogState::Tripped;
        let rejected = m.rejected.total();
        let status = [
            f64::from(u8::from(tripped)),
            m.deadline_misses as f64,
            m.late_commands as f64,
            m.timeouts as f64,
            rejected as f64,
        ];
        // Cumulative counters: a row when something changes (and the first one).
        if log.last_status != Some(status) {
            Self::push(log, "plant/status", &at, &status);
            log.last_status = Some(status);
        }
        let mut events = Vec::new();
        if m.watchdog != log.last_watchdog {
            events.push(match m.watchdog {
                WatchdogState::Tripped => {
                    ("WARN", format!("watchdog tripped at k = {}: safe torque", m.k))
                }
                WatchdogState::Ok => ("INFO", format!("watchdog recovered at k = {}", m.k)),
            });
            log.last_watchdog = m.watchdog;
        }
        if rejected > log.last_rejected {
            let r = m.rejected;
            events.push((
                "WARN",
                format!(
                    "{} command(s) rejected (total {rejected}: {} malformed, {} other version, {} other robot, {} non-finite, {} stale, {} future)",
                    rejected - log.last_rejected,
                    r.malformed,
                    r.wrong_version,
                    r.wrong_robot,
                    r.non_finite,
                    r.stale,
                    r.future
                ),
            ));
            log.last_rejected = rejected;
        }
        for (level, text) in events {
            self.event(&robot, Some(&at), level, &text)?;
        }
        self.maybe_flush(&robot)
    }

    /// A run description: static recording properties, and the arm geometry for drawing.
    pub fn run_info(&mut self, info: &RunInfo) -> Result<(), RecordError> {
        let robot = info.robot.clone();
        let agent = match info.agent {
            AgentKind::Plant => "plant",
            AgentKind::Controller => "controller",
            AgentKind::Dashboard => "dashboard",
        };
        let log = self.robot(&robot)?;
        if let Some(s) = &info.scenario
            && let Some(links) = links_from_details(&s.details_json)
        {
            log.links_m = links;
        }
        let mut values = rerun::AnyValues::default()
            .with_component::<rerun::components::Text>("agent", [agent])
            .with_component::<rerun::components::Text>(
                "protocol_version",
                [info.protocol_version.to_string()],
            )
            .with_component::<rerun::components::Text>(
                "software_version",
                [info.software_version.clone()],
            );
        if let Some(c) = &info.controller {
            values = values
                .with_component::<rerun::components::Text>("controller", [c.clone()])
                .with_component::<rerun::components::Text>(
                "parameters_toml",
                [info.parameters_toml.clone()],
            );
        }
        if let Some(s) = &info.scenario {
            let scenario = format!(
                "{{\"duration_s\":{},\"control_period_s\":{},\"substeps\":{},\"torque_limit_nm\":{},\"q0_rad\":{:?},\"qdot0_rad_s\":{:?},\"mode\":\"{:?}\",\"details\":{}}}",
                s.duration_s,
                s.control_period_s,
                s.substeps,
                s.torque_limit_nm.map_or_else(|| "null".to_owned(), |l| l.to_string()),
                s.q0_rad,
                s.qdot0_rad_s,
                s.mode,
                if s.details_json.is_empty() { "null" } else { &s.details_json }
            );
            values = values.with_component::<rerun::components::Text>("scenario_json", [scenario]);
        }
        self.rec.send_property(format!("{robot}/{agent}"), &values).map_err(rerr)?;
        let text = match (&info.controller, &info.scenario) {
            (Some(c), _) => {
                format!("{agent} joined: controller {c}, protocol v{}", info.protocol_version)
            }
            (None, Some(s)) => format!(
                "{agent} joined: {:?} loop, {} s at {} s, actuator limit {:?} N·m, protocol v{}",
                s.mode, s.duration_s, s.control_period_s, s.torque_limit_nm, info.protocol_version
            ),
            _ => format!("{agent} joined, protocol v{}", info.protocol_version),
        };
        self.event(&robot, None, "INFO", &text)
    }

    /// A text event on `<robot>/events` (`at`: when in the run, if known).
    pub fn event(
        &mut self,
        robot: &str,
        at: Option<&Stamp>,
        level: &str,
        text: &str,
    ) -> Result<(), RecordError> {
        self.rec.reset_time();
        if let Some(at) = at {
            self.rec.set_time_sequence("sample", at.k as i64);
            self.rec.set_duration_secs("sim_time", at.t_s);
            if let Some(w) = at.wall_ns {
                self.rec.set_timestamp_nanos_since_epoch("wall_time", w as i64);
            }
        } else if self.wall_timeline {
            self.rec.set_timestamp_nanos_since_epoch("wall_time", now_ns());
        }
        let r =
            self.rec.log(format!("{robot}/events"), &rerun::TextLog::new(text).with_level(level));
        self.rec.reset_time();
        r.map_err(rerr)
    }

    fn maybe_flush(&mut self, robot: &str) -> Result<(), RecordError> {
        let full = self.robots.get(robot).is_some_and(|l| {
            l.arm.sample.len() >= MAX_BUFFERED_ROWS
                || l.scalars.values().any(|c| c.values.len() >= MAX_BUFFERED_ROWS)
        });
        if full { self.send_robot(robot) } else { Ok(()) }
    }

    fn time_columns(
        &self,
        sample: &mut Vec<i64>,
        sim: &mut Vec<f64>,
        wall: &mut Vec<i64>,
    ) -> Vec<TimeColumn> {
        let mut cols = vec![
            TimeColumn::new_sequence("sample", std::mem::take(sample)),
            TimeColumn::new_duration_secs("sim_time", std::mem::take(sim)),
        ];
        let wall = std::mem::take(wall);
        if self.wall_timeline {
            cols.push(TimeColumn::new_timestamp_nanos_since_epoch("wall_time", wall));
        }
        cols
    }

    fn send_robot(&mut self, robot: &str) -> Result<(), RecordError> {
        let Some(mut log) = self.robots.remove(robot) else { return Ok(()) };
        let result = (|| {
            for (path, c) in log.scalars.iter_mut().filter(|(_, c)| !c.values.is_empty()) {
                let rows = c.sample.len();
                let times = self.time_columns(&mut c.sample, &mut c.sim_s, &mut c.wall_ns);
                let values = std::mem::take(&mut c.values);
                let cols = rerun::Scalars::new(values)
                    .columns(std::iter::repeat_n(c.width, rows))
                    .map_err(rerr)?;
                self.rec.send_columns(format!("{robot}/{path}"), times, cols).map_err(rerr)?;
            }
            for (path, col, color) in [
                ("arm/links", &mut log.arm, rerun::Color::from_rgb(255, 160, 40)),
                (
                    "arm/reference",
                    &mut log.ghost,
                    rerun::Color::from_unmultiplied_rgba(160, 160, 160, 110),
                ),
            ] {
                if col.strips.is_empty() {
                    continue;
                }
                let n = col.strips.len();
                let times = self.time_columns(&mut col.sample, &mut col.sim_s, &mut col.wall_ns);
                let strips = std::mem::take(&mut col.strips);
                let arch = rerun::LineStrips2D::new(strips);
                let cols = arch.columns(std::iter::repeat_n(1, n)).map_err(rerr)?;
                self.rec.send_columns(format!("{robot}/{path}"), times, cols).map_err(rerr)?;
                // Style once per batch is cheap and keeps late joiners' files self-contained.
                self.rec
                    .log_static(
                        format!("{robot}/{path}"),
                        &rerun::LineStrips2D::update_fields()
                            .with_colors([color])
                            .with_radii([0.025]),
                    )
                    .map_err(rerr)?;
            }
            Ok(())
        })();
        self.robots.insert(robot.to_owned(), log);
        result
    }

    /// Sends every buffered column and flushes the recording to its sink.
    pub fn flush(&mut self) -> Result<(), RecordError> {
        let names: Vec<String> = self.robots.keys().cloned().collect();
        for r in names {
            self.send_robot(&r)?;
        }
        self.rec.flush_blocking().map_err(rerr)
    }

    /// Per-robot accounting so far.
    pub fn accounting(&self) -> BTreeMap<String, RobotAccounting> {
        self.robots.iter().map(|(r, l)| (r.clone(), l.accounting.clone())).collect()
    }

    /// Flushes, logs the accounting into the recording, and closes it (the file gets its footer).
    pub fn finish(mut self, extra: &str) -> Result<BTreeMap<String, RobotAccounting>, RecordError> {
        self.flush()?;
        let accounting = self.accounting();
        let text = accounting_text(&accounting, extra);
        if self.wall_timeline {
            self.rec.set_timestamp_nanos_since_epoch("wall_time", now_ns());
        }
        self.rec
            .log("dashboard/accounting", &rerun::TextLog::new(text.clone()).with_level("INFO"))
            .map_err(rerr)?;
        self.rec
            .send_property(
                "accounting",
                &rerun::AnyValues::default()
                    .with_component::<rerun::components::Text>("summary", [text]),
            )
            .map_err(rerr)?;
        self.rec.flush_blocking().map_err(rerr)?;
        drop(self.rec);
        Ok(accounting)
    }
}

/// The accounting as printed at the end of a run.
pub fn accounting_text(accounting: &BTreeMap<String, RobotAccounting>, extra: &str) -> String {
    let mut out = String::new();
    for (robot, a) in accounting {
        for (name, s) in [
            ("state", a.state),
            ("cmd", a.command),
            ("telemetry/controller", a.controller_telemetry),
            ("telemetry/plant", a.plant_telemetry),
        ] {
            let _ = writeln!(
                out,
                "{robot}/{name}: {} samples, {} gaps, {} out of order",
                s.received, s.gaps, s.out_of_order
            );
        }
    }
    out.push_str(extra);
    out
}

fn now_ns() -> i64 {
    i64::try_from(slidewire_protocol::session::now_unix_ns()).unwrap_or(i64::MAX)
}

/// Link lengths from a run description's `details_json` (`{"arm": {"l1_m": …, "l2_m": …}}`).
fn links_from_details(details: &str) -> Option<[f64; 2]> {
    let find = |key: &str| -> Option<f64> {
        let at = details.find(&format!("\"{key}\""))?;
        let rest = &details[at + key.len() + 2..];
        let rest = rest.trim_start().strip_prefix(':')?.trim_start();
        let end = rest
            .find(|c: char| !(c.is_ascii_digit() || matches!(c, '.' | '-' | 'e' | 'E' | '+')))
            .unwrap_or(rest.len());
        rest[..end].parse().ok()
    };
    Some([find("l1_m")?, find("l2_m")?])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn stream_counts_gaps_and_disorder() {
        let mut s = StreamCount::default();
        for k in [0, 1, 2, 5, 6, 6, 4, 7] {
            s.see(k);
        }
        assert_eq!((s.received, s.gaps, s.out_of_order), (8, 2, 2));
    }

    #[test]
    fn arm_points_are_forward_kinematics() {
        let p = arm_points([0.0, std::f64::consts::FRAC_PI_2], [1.0, 0.8]);
        assert_eq!(p[0], [0.0, 0.0]);
        assert!((p[1][0] - 1.0).abs() < 1e-6 && p[1][1].abs() < 1e-6);
        assert!((p[2][0] - 1.0).abs() < 1e-6 && (p[2][1] - 0.8).abs() < 1e-6);
    }

    #[test]
    fn link_lengths_are_read_from_details() {
        let d = r#"{"arm":{"l1_m":1.5,"l2_m":0.25,"m1_kg":0.5},"disturbance":"paper"}"#;
        assert_eq!(links_from_details(d), Some([1.5, 0.25]));
        assert_eq!(links_from_details("{}"), None);
    }
}
