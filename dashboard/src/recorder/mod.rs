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
//! | `<r>/phase/joint1/trajectory`, `joint2/…` | the state (e_i, ė_i), one segment from the previous vertex per row, decimated (`phase.rs`) | rad, rad/s | controller telemetry |
//! | `<r>/phase/joint1/surface`, `joint2/…` | the surface s_i = 0 as a curve ė_i(e_i) (static, redrawn when the run leaves its range) | rad, rad/s | controller run info + telemetry |
//! | `<r>/events` | watchdog trips, rejections, agents joining and leaving, the run's end | text | all |
//! | `/__properties/<r>/plant`, `…/controller` | run description: scenario, controller, parameters, protocol version | text | run info |
//! | `dashboard/accounting` | samples and sequence gaps per stream | text | the recorder |
//!
//! Timelines: `sample` (k), `sim_time` (k·T), and `wall_time` (arrival at the dashboard; absent
//! from offline recordings).
//!
//! # Files
//!
//! | file | what |
//! |---|---|
//! | `mod.rs` | [`Recorder`]: the per-robot table, flush, accounting and finish |
//! | `output.rs` | [`Output`]: file, file without footer or viewer; opening the stream |
//! | `entities.rs` | which message field goes to which entity (the table above) |
//! | `columns.rs` | buffering rows per entity and sending them as columns |
//! | `arm.rs` | drawing the arm: forward kinematics, pose columns, line strips |
//! | `phase.rs` | the phase planes: the surface `s_i = 0` as a curve, the decimated trajectory |
//! | `accounting.rs` | how samples, gaps and disorder are counted per stream |
//! | `events.rs` | text events, and the plant-status changes that raise them |
//! | `run_info.rs` | run descriptions → properties, `scenario_json`, link lengths, actuator limit, the controller's surface |

mod accounting;
mod arm;
mod columns;
mod entities;
mod events;
mod output;
mod phase;
mod run_info;

use std::collections::BTreeMap;

use rerun::RecordingStream;
use slidewire_controller::Registry;

pub use accounting::{RobotAccounting, RunEndCounts, StreamCount, accounting_text};
pub use arm::{DEFAULT_LINKS_M, arm_points};
pub use output::Output;
#[cfg(feature = "agent")]
pub(crate) use run_info::agent_name;

use crate::blueprint::{self, Framing};

pub use crate::APPLICATION_ID;

/// A recorder could not write.
#[derive(Debug, thiserror::Error)]
#[error("recording: {0}")]
pub struct RecordError(pub String);

fn rerr(e: impl std::fmt::Display) -> RecordError {
    RecordError(e.to_string())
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

/// What the recorder keeps per robot: buffered columns, geometry, accounting, last status.
struct RobotLog {
    /// Keyed by the entity path below the robot (`joints/q`, …).
    scalars: BTreeMap<std::borrow::Cow<'static, str>, columns::Column>,
    /// `arm/links`.
    arm: arm::PoseColumn,
    /// `arm/reference`.
    ghost: arm::PoseColumn,
    /// For drawing, from the run description (else [`DEFAULT_LINKS_M`]).
    links_m: [f64; 2],
    /// The actuator limit of the run description, for the torque views.
    torque_limit_nm: Option<f64>,
    /// `phase/joint<i>/…`.
    phase: phase::PhasePlanes,
    accounting: RobotAccounting,
    /// Its streams end here at the highest sample recorded: a new run of the robot ended this
    /// one early, or (another robot's new run split the recording) it goes on in the next file.
    cut_short: bool,
    status: events::StatusWatch,
    refusals: events::RefusalWatch,
    /// The agents described so far.
    introductions: run_info::Introductions,
}

impl RobotLog {
    fn new() -> Self {
        Self {
            scalars: BTreeMap::new(),
            arm: arm::PoseColumn::default(),
            ghost: arm::PoseColumn::default(),
            links_m: DEFAULT_LINKS_M,
            torque_limit_nm: None,
            phase: phase::PhasePlanes::default(),
            accounting: RobotAccounting::default(),
            cut_short: false,
            status: events::StatusWatch::default(),
            refusals: events::RefusalWatch::default(),
            introductions: run_info::Introductions::default(),
        }
    }

    /// What this robot's views are framed by.
    fn framing(&self) -> Framing {
        Framing { links_m: self.links_m, torque_limit_nm: self.torque_limit_nm }
    }
}

/// Writes slidewire messages into a Rerun recording.
pub struct Recorder {
    rec: RecordingStream,
    robots: BTreeMap<String, RobotLog>,
    wall_timeline: bool,
    /// The robots and framings of the blueprint last sent.
    layout: Vec<(String, Framing)>,
    /// The laws whose sliding surfaces can be drawn (a controller's run description names one).
    laws: Registry,
}

impl Recorder {
    /// Records into `rec`. `wall_timeline`: messages carry arrival times (networked).
    pub fn new(rec: RecordingStream, wall_timeline: bool) -> Self {
        rec.set_log_time_enabled(false);
        Self {
            rec,
            robots: BTreeMap::new(),
            wall_timeline,
            layout: Vec::new(),
            laws: Registry::paper(),
        }
    }

    /// The laws this recorder knows (default: the paper's six); a controller of a law it does
    /// not know is recorded all the same, without its sliding surface.
    pub fn with_laws(mut self, laws: Registry) -> Self {
        self.laws = laws;
        self
    }

    /// The underlying stream.
    pub fn stream(&self) -> &RecordingStream {
        &self.rec
    }

    /// Robots seen so far.
    pub fn robots(&self) -> impl Iterator<Item = &str> {
        self.robots.keys().map(String::as_str)
    }

    /// Whether a message of `robot` with sample index `k` can be its run's
    /// (`accounting::check_k`; a robot not recorded yet: below 2^62).
    pub fn check_k(&self, robot: &str, k: u64) -> Result<(), String> {
        accounting::check_k(self.robots.get(robot).and_then(|l| l.accounting.run_samples), k)
    }

    /// Whether `end` can be the end of `robot`'s run ([`RobotAccounting::check_end`]).
    pub fn check_end(&self, robot: &str, end: &slidewire_protocol::RunEnd) -> Result<(), String> {
        match self.robots.get(robot) {
            Some(log) => log.accounting.check_end(robot, end),
            None => RobotAccounting::default().check_end(robot, end),
        }
    }

    /// The log of `robot`; a new robot gets its series styles and the blueprint is re-sent.
    fn robot(&mut self, robot: &str) -> Result<&mut RobotLog, RecordError> {
        if !self.robots.contains_key(robot) {
            blueprint::log_series_styles(&self.rec, robot).map_err(rerr)?;
            self.robots.insert(robot.to_owned(), RobotLog::new());
            self.send_layout()?;
        }
        // Inserted above when missing.
        self.robots.get_mut(robot).ok_or_else(|| RecordError("robot table".into()))
    }

    /// Sends the blueprint again if a robot appeared or a robot's framing changed since the
    /// last one.
    fn send_layout(&mut self) -> Result<(), RecordError> {
        let layout: Vec<(String, Framing)> =
            self.robots.iter().map(|(r, l)| (r.clone(), l.framing())).collect();
        if layout != self.layout {
            blueprint::send(&self.rec, &layout).map_err(rerr)?;
            self.layout = layout;
        }
        Ok(())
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

    /// A new run of `robot` started: this recording's run of it ended early, so its streams
    /// are not expected up to the described run's last sample.
    pub fn run_cut_short(&mut self, robot: &str) {
        if let Some(log) = self.robots.get_mut(robot) {
            log.cut_short = true;
        }
    }

    /// The plant of `robot` left (its liveliness token went away): if it has not said where its
    /// run ended, the accounting says that its tail may never have run.
    pub fn plant_left(&mut self, robot: &str) {
        if let Some(log) = self.robots.get_mut(robot) {
            log.accounting.plant_left_without_end |= log.accounting.run_end.is_none();
        }
    }

    /// A new run of `robot` goes on in the recording `next`: here, `robot`'s run was cut short
    /// ([`run_cut_short`](Self::run_cut_short)); every other robot whose run has not ended
    /// goes on in `next`, so its plant streams end here at the highest sample recorded (their
    /// tail is in `next`) and `next` expects them from the sample after it (not from `k = 0`).
    /// Without this, each of a lab's other robots showed a false tail gap in this file and a
    /// false head gap in the next.
    pub fn hand_over(&mut self, robot: &str, next: &mut Recorder) -> Result<(), RecordError> {
        self.run_cut_short(robot);
        for (other, log) in self.robots.iter_mut().filter(|(r, _)| r.as_str() != robot) {
            if log.accounting.run_end.is_some() {
                continue;
            }
            log.cut_short = true;
            let from = |s: &StreamCount| s.last_k().map_or(0, |k| k + 1);
            let (state, telemetry) =
                (from(&log.accounting.state), from(&log.accounting.plant_telemetry));
            let samples = log.accounting.run_samples;
            let carried = &mut next.robot(other)?.accounting;
            carried.state = StreamCount::starting_at(state);
            carried.plant_telemetry = StreamCount::starting_at(telemetry);
            carried.run_samples = samples;
        }
        Ok(())
    }

    /// Flushes, logs the accounting into the recording, and closes it (the file gets its footer).
    /// The accounting is closed first: every sample of a stream missing from the recording is a
    /// gap, up to the run's last sample when the plant described the run (and no new run cut it
    /// short).
    pub fn finish(mut self, extra: &str) -> Result<BTreeMap<String, RobotAccounting>, RecordError> {
        self.flush()?;
        for log in self.robots.values_mut() {
            log.accounting.close(!log.cut_short);
        }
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

/// Now, ns since the Unix epoch (saturating).
fn now_ns() -> i64 {
    i64::try_from(slidewire_protocol::now_unix_ns()).unwrap_or(i64::MAX)
}

/// Messages for the recorder's tests.
#[cfg(test)]
pub(crate) mod test_messages {
    use slidewire_protocol::{PlantTelemetry, RejectCounts, WatchdogState};

    /// Plant telemetry of `robot`'s run 1 at `k`: a command applied, nothing counted.
    pub(crate) fn plant_telemetry(robot: &str, k: u64) -> PlantTelemetry {
        PlantTelemetry {
            robot: robot.into(),
            run_id: 1,
            k,
            t_s: k as f64 * 1e-3,
            tau_cmd_nm: [0.0, 0.0],
            tau_applied_nm: [0.0, 0.0],
            command_from_k: Some(k),
            watchdog: WatchdogState::Ok,
            rtt_us: None,
            one_way_state_us: None,
            one_way_cmd_us: None,
            clock_offset_us: None,
            period_lateness_us: None,
            deadline_misses: 0,
            late_commands: 0,
            timeouts: 0,
            watchdog_trips: 0,
            rejected: RejectCounts::default(),
            bound_controller: 2,
            commands_missed: 0,
            command_queue_drops: 0,
            rtt_summary: None,
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use slidewire_protocol::{LoopMode, StateSample};
    use test_messages::plant_telemetry as telemetry;

    fn state(robot: &str, k: u64) -> StateSample {
        StateSample {
            robot: robot.into(),
            run_id: 1,
            k,
            t_s: k as f64 * 1e-3,
            q_rad: [0.1, 0.2],
            qdot_rad_s: [0.0, 0.0],
            tau_applied_prev_nm: [0.0, 0.0],
            bound_controller: 2,
            send_time_ns: 1,
        }
    }

    fn recorder(path: &std::path::Path) -> Recorder {
        Recorder::create(&Output::File(path.to_owned()), "split", true).unwrap()
    }

    fn feed(r: &mut Recorder, robot: &str, ks: std::ops::Range<u64>) {
        for k in ks {
            r.state(&state(robot, k), None).unwrap();
            r.plant_telemetry(&telemetry(robot, k), None).unwrap();
        }
    }

    /// One robot of a lab restarts: its old run is cut short in the first file, and the other
    /// robot's run, which goes on, is whole across the two files (it showed a false tail gap
    /// in the first and a false head gap in the second).
    #[test]
    fn a_robot_s_restart_splits_the_recording_without_gaps_in_the_other_robots() {
        let dir = std::env::temp_dir().join(format!("slidewire-split-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let mut first = recorder(&dir.join("a.rrd"));
        for robot in ["arm1", "arm2"] {
            let mut info = crate::offline::plant_info(
                robot,
                &slidewire_sim::scenario::Scenario::paper().with_duration(1.0),
                None,
                LoopMode::RealTime,
            );
            info.run_id = 1;
            first.run_info(&info).unwrap();
        }
        feed(&mut first, "arm1", 0..300);
        feed(&mut first, "arm2", 0..400);
        let mut second = recorder(&dir.join("b.rrd"));
        first.hand_over("arm1", &mut second).unwrap();
        let before = first.finish("").unwrap();
        feed(&mut second, "arm2", 400..1000);
        let after = second.finish("").unwrap();
        let _ = std::fs::remove_dir_all(&dir);
        // arm1's first run was cut short at 300: no tail gap.
        assert_eq!((before["arm1"].state.received, before["arm1"].gaps()), (300, 0));
        // arm2 goes on: 400 samples here, the other 600 of its 1000 in the next file.
        assert_eq!((before["arm2"].state.received, before["arm2"].gaps()), (400, 0));
        assert_eq!((after["arm2"].state.received, after["arm2"].gaps()), (600, 0));
        assert_eq!(after["arm2"].plant_telemetry.received, 600);
        assert_eq!(after["arm2"].run_samples, Some(1000));
        // arm1's new run had not sent anything yet: it is not in the second file.
        assert!(!after.contains_key("arm1"));
    }
}
