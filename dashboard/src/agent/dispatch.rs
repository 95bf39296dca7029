//! The recorder thread's side of the queue: each event is filtered by robot, decoded and handed
//! to the [`Recorder`]; undecodable payloads are counted (and logged as rate-limited events), and
//! the run descriptions of a robot are asked for when it first appears or an agent comes alive.
//!
//! Runs: every sampled message names its run. The first message of a new run of a robot already
//! recorded (a restarted plant) is handed back as [`Handled::NewRun`]: the agent then starts a
//! new recording and dispatches it again. Late messages of a run that ended are dropped and
//! counted, never recorded as out of order into the new one.

use std::collections::{BTreeMap, BTreeSet};
use std::time::Duration;

use slidewire_protocol::keys::{self, Topic};
use slidewire_protocol::plausible::check_run_info;
use slidewire_protocol::session::fetch_run_info;
use slidewire_protocol::{
    Command, ControllerTelemetry, PlantTelemetry, StateSample, decode, id_hex,
};
use tracing::{debug, warn};

use super::DashboardConfig;
use super::queue::{Event, QueueTx};
use crate::recorder::{Recorder, agent_name};

/// How long a run-description query waits for answers.
const INFO_QUERY_TIMEOUT: Duration = Duration::from_secs(2);

/// Malformed payloads logged as events before only every [`MALFORMED_EVENT_EVERY`]th is.
const MALFORMED_EVENTS_FIRST: u64 = 10;

/// After the first few, one malformed payload in this many is logged as an event.
const MALFORMED_EVENT_EVERY: u64 = 1000;

/// Hands queued events to the recorder.
pub(super) struct Dispatch<'a> {
    config: &'a DashboardConfig,
    session: &'a zenoh::Session,
    /// Where answers to run-description queries go.
    queue: QueueTx,
    /// Robots whose run descriptions were asked for.
    asked: BTreeSet<String>,
    /// Payloads that did not decode.
    malformed: u64,
    /// The run being recorded, per robot.
    runs: BTreeMap<String, u64>,
    /// Runs that ended (a newer one of the same robot started).
    ended: BTreeSet<u64>,
    /// Messages of ended runs that arrived late, dropped.
    late: u64,
}

/// What became of one event.
pub(super) enum Handled {
    /// Recorded (or refused and counted).
    Done,
    /// The first message of a new run of a robot already recorded: start a new recording, then
    /// dispatch the event again.
    NewRun {
        /// Robot id.
        robot: String,
        /// The new run.
        run_id: u64,
        /// The event, to dispatch again.
        event: Event,
    },
}

/// A decoded sampled message.
enum Decoded {
    State(StateSample),
    Command(Command),
    Controller(ControllerTelemetry),
    Plant(PlantTelemetry),
}

impl Decoded {
    fn robot(&self) -> &str {
        match self {
            Self::State(m) => &m.robot,
            Self::Command(m) => &m.robot,
            Self::Controller(m) => &m.robot,
            Self::Plant(m) => &m.robot,
        }
    }

    fn run_id(&self) -> u64 {
        match self {
            Self::State(m) => m.run_id,
            Self::Command(m) => m.run_id,
            Self::Controller(m) => m.run_id,
            Self::Plant(m) => m.run_id,
        }
    }
}

impl<'a> Dispatch<'a> {
    pub(super) fn new(
        config: &'a DashboardConfig,
        session: &'a zenoh::Session,
        queue: QueueTx,
    ) -> Self {
        Self {
            config,
            session,
            queue,
            asked: BTreeSet::new(),
            malformed: 0,
            runs: BTreeMap::new(),
            ended: BTreeSet::new(),
            late: 0,
        }
    }

    /// Messages of ended runs dropped so far.
    pub(super) fn late(&self) -> u64 {
        self.late
    }

    /// A new recording starts with `run_id` of `robot`: the other robots' runs are learned
    /// again in it, their run descriptions asked for again.
    pub(super) fn start_recording(&mut self, robot: &str, run_id: u64) {
        if let Some(old) = self.runs.insert(robot.to_owned(), run_id) {
            self.ended.insert(old);
        }
        self.runs.retain(|r, _| r == robot);
        self.asked.clear();
    }

    /// Payloads that did not decode so far.
    pub(super) fn malformed(&self) -> u64 {
        self.malformed
    }

    fn wanted(&self, robot: &str) -> bool {
        self.config.robots.is_empty() || self.config.robots.iter().any(|r| r == robot)
    }

    /// Asks (on a helper thread) for the run descriptions of `robot`: once, or again if `force`.
    fn ask_info(&mut self, robot: &str, force: bool) {
        if !force && !self.asked.insert(robot.to_owned()) {
            return;
        }
        self.asked.insert(robot.to_owned());
        let (session, queue) = (self.session.clone(), self.queue.clone());
        let selector = format!("{}/{robot}/info/*", self.config.prefix);
        let robot = robot.to_owned();
        let _ = std::thread::Builder::new().name("dashboard-info".into()).spawn(move || {
            match fetch_run_info(&session, &selector, INFO_QUERY_TIMEOUT) {
                Ok(replies) => {
                    for r in replies {
                        // Only a plausible description of this robot, from the agent it claims
                        // to be (its lengths, limits and period are drawn and recorded).
                        match r.map(|info| (check_run_info(&info, &robot, info.agent), info)) {
                            Ok((Ok(()), info)) => queue.push(Event::Info(Box::new(info))),
                            Ok((Err(e), _)) => {
                                warn!("ignoring an implausible run description on {selector}: {e}")
                            }
                            Err(e) => warn!("unreadable run description on {selector}: {e}"),
                        }
                    }
                }
                Err(e) => debug!("run-info query on {selector} failed: {e}"),
            }
        });
    }

    /// Records one event; a recording error is logged here.
    pub(super) fn handle(&mut self, recorder: &mut Recorder, e: Event) -> Handled {
        let result = match e {
            Event::Sample { key, bytes, arrival_ns } => {
                let Some((robot, topic)) = keys::parse(&self.config.prefix, &key) else {
                    return Handled::Done;
                };
                if !self.wanted(robot) {
                    return Handled::Done;
                }
                let robot = robot.to_owned();
                let decoded = match topic {
                    Topic::State => decode::<StateSample>(&bytes).map(Decoded::State),
                    Topic::Command => decode::<Command>(&bytes).map(Decoded::Command),
                    Topic::ControllerTelemetry => {
                        decode::<ControllerTelemetry>(&bytes).map(Decoded::Controller)
                    }
                    Topic::PlantTelemetry => decode::<PlantTelemetry>(&bytes).map(Decoded::Plant),
                    Topic::Info(_) | Topic::Alive(_) => return Handled::Done,
                };
                // The robot of the body must be the robot of the key: a message is recorded
                // under the key it came on, never moved into another robot's tree.
                let decoded = decoded.and_then(|m| {
                    if m.robot() == robot {
                        Ok(m)
                    } else {
                        Err(slidewire_protocol::DecodeError::Malformed {
                            kind: match m {
                                Decoded::State(_) => slidewire_protocol::MessageKind::State,
                                Decoded::Command(_) => slidewire_protocol::MessageKind::Command,
                                Decoded::Controller(_) => {
                                    slidewire_protocol::MessageKind::ControllerTelemetry
                                }
                                Decoded::Plant(_) => {
                                    slidewire_protocol::MessageKind::PlantTelemetry
                                }
                            },
                            reason: format!(
                                "robot `{}` in the body of a message on {key}",
                                m.robot()
                            ),
                        })
                    }
                });
                if let Ok(m) = &decoded {
                    let run_id = m.run_id();
                    if self.ended.contains(&run_id) {
                        self.late += 1;
                        return Handled::Done;
                    }
                    match self.runs.get(&robot) {
                        Some(&current) if current != run_id => {
                            let event = Event::Sample { key, bytes, arrival_ns };
                            return Handled::NewRun { robot, run_id, event };
                        }
                        Some(_) => {}
                        None => {
                            self.runs.insert(robot.clone(), run_id);
                            debug!(robot, "recording run {}", id_hex(run_id));
                        }
                    }
                }
                self.ask_info(&robot, false);
                let wall = Some(arrival_ns);
                let r = decoded.map(|m| match m {
                    Decoded::State(m) => recorder.state(&m, wall),
                    Decoded::Command(m) => recorder.command(&m),
                    Decoded::Controller(m) => recorder.controller_telemetry(&m, wall),
                    Decoded::Plant(m) => recorder.plant_telemetry(&m, wall),
                });
                match r {
                    Ok(r) => r,
                    Err(err) => {
                        self.malformed += 1;
                        // Rate-limited: the first few, then every 1000th.
                        if self.malformed <= MALFORMED_EVENTS_FIRST
                            || self.malformed.is_multiple_of(MALFORMED_EVENT_EVERY)
                        {
                            let text =
                                format!("unreadable message #{} on {key}: {err}", self.malformed);
                            recorder.event(&robot, None, "WARN", &text)
                        } else {
                            Ok(())
                        }
                    }
                }
            }
            Event::Alive { key, alive } => {
                let Some((robot, Topic::Alive(agent))) = keys::parse(&self.config.prefix, &key)
                else {
                    return Handled::Done;
                };
                if !self.wanted(robot) {
                    return Handled::Done;
                }
                let robot = robot.to_owned();
                if alive {
                    self.ask_info(&robot, true);
                }
                let text = format!(
                    "{} agent {}",
                    agent_name(agent),
                    if alive { "is alive" } else { "left" }
                );
                recorder.event(&robot, None, if alive { "INFO" } else { "WARN" }, &text)
            }
            // A late description of a run that ended does not describe the new one.
            Event::Info(info) if self.ended.contains(&info.run_id) => Ok(()),
            Event::Info(info) => recorder.run_info(&info),
        };
        if let Err(err) = result {
            warn!("recording failed: {err}");
        }
        Handled::Done
    }
}
