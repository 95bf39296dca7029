//! The recorder thread's side of the queue: each event is filtered by robot, decoded and handed
//! to the [`Recorder`]; undecodable payloads are counted (and logged as rate-limited events), and
//! the run descriptions of a robot are asked for when it first appears or an agent comes alive.

use std::collections::BTreeSet;
use std::time::Duration;

use slidewire_protocol::keys::{self, Topic};
use slidewire_protocol::session::fetch_run_info;
use slidewire_protocol::{Command, ControllerTelemetry, PlantTelemetry, StateSample, decode};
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
}

impl<'a> Dispatch<'a> {
    pub(super) fn new(
        config: &'a DashboardConfig,
        session: &'a zenoh::Session,
        queue: QueueTx,
    ) -> Self {
        Self { config, session, queue, asked: BTreeSet::new(), malformed: 0 }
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
        let _ = std::thread::Builder::new().name("dashboard-info".into()).spawn(move || {
            match fetch_run_info(&session, &selector, INFO_QUERY_TIMEOUT) {
                Ok(replies) => {
                    for r in replies {
                        match r {
                            Ok(info) => queue.push(Event::Info(Box::new(info))),
                            Err(e) => warn!("unreadable run description on {selector}: {e}"),
                        }
                    }
                }
                Err(e) => debug!("run-info query on {selector} failed: {e}"),
            }
        });
    }

    /// Records one event; a recording error is logged here.
    pub(super) fn handle(&mut self, recorder: &mut Recorder, e: Event) {
        let result = match e {
            Event::Sample { key, bytes, arrival_ns } => {
                let Some((robot, topic)) = keys::parse(&self.config.prefix, &key) else { return };
                if !self.wanted(robot) {
                    return;
                }
                let robot = robot.to_owned();
                self.ask_info(&robot, false);
                let wall = Some(arrival_ns);
                let r = match topic {
                    Topic::State => decode::<StateSample>(&bytes).map(|m| recorder.state(&m, wall)),
                    Topic::Command => decode::<Command>(&bytes).map(|m| recorder.command(&m)),
                    Topic::ControllerTelemetry => decode::<ControllerTelemetry>(&bytes)
                        .map(|m| recorder.controller_telemetry(&m, wall)),
                    Topic::PlantTelemetry => {
                        decode::<PlantTelemetry>(&bytes).map(|m| recorder.plant_telemetry(&m, wall))
                    }
                    Topic::Info(_) | Topic::Alive(_) => return,
                };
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
                    return;
                };
                if !self.wanted(robot) {
                    return;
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
            Event::Info(info) => recorder.run_info(&info),
        };
        if let Err(err) = result {
            warn!("recording failed: {err}");
        }
    }
}
