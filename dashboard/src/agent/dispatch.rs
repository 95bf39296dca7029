//! The recorder thread's side of the queue: each event is filtered by robot, decoded and handed
//! to the [`Recorder`]; undecodable payloads are counted (and logged as rate-limited events), and
//! the run descriptions of a robot are asked for when it first appears or an agent comes alive.
//!
//! Runs: every sampled message names its run, but a run id in a message is a claim, not proof.
//! Messages of a new run of a robot already recorded (a restarted plant, or a forger) are held,
//! and the plant's run description is asked for; when it confirms the run, the held messages are
//! handed back as [`Handled::NewRun`] (the agent starts a new recording and dispatches them
//! again); when it describes another run, they are refused, counted
//! ([`Dispatch::unconfirmed`]) and noted in the recording, and so is every later message of that
//! run. Held messages the plant never confirms within [`PENDING_TIMEOUT`] are dropped and
//! counted the same way (a later message of that run asks again). Late messages of a run that
//! ended are dropped and counted, never recorded as out of order into the new one.

use std::collections::{BTreeMap, BTreeSet};
use std::time::{Duration, Instant};

use slidewire_protocol::keys::{self, Topic};
use slidewire_protocol::plausible::check_run_info;
use slidewire_protocol::session::fetch_run_info;
use slidewire_protocol::{
    AgentKind, Command, ControllerTelemetry, DecodeError, MessageKind, PlantTelemetry, RunEnd,
    RunInfo, StateSample, decode, id_hex, wire::peek_kind,
};
use tracing::{debug, info, warn};

use super::DashboardConfig;
use super::queue::{Event, QueueTx};
use crate::recorder::{Recorder, agent_name};

/// How long a run-description query waits for answers.
const INFO_QUERY_TIMEOUT: Duration = Duration::from_secs(2);

/// Malformed payloads logged as events before only every [`MALFORMED_EVENT_EVERY`]th is.
const MALFORMED_EVENTS_FIRST: u64 = 10;

/// After the first few, one malformed payload in this many is logged as an event.
const MALFORMED_EVENT_EVERY: u64 = 1000;

/// How long messages of an unconfirmed new run are held for the plant's run description.
pub(super) const PENDING_TIMEOUT: Duration = Duration::from_secs(5);

/// Most messages of unconfirmed runs held per robot (1.6 s of the four streams of a lockstep
/// loop at 10 000 steps/s; the plant's answer takes milliseconds); more are refused.
const PENDING_MESSAGES: usize = 1 << 16;

/// Most refused run ids remembered (a forger drawing ids at random cannot grow it without
/// bound; one forgotten is asked about again).
const REFUSED_RUNS: usize = 1024;

/// The last [`REFUSED_RUNS`] run ids refused: a set to look messages up in (each message of a
/// forged run asks), and their order, to forget the oldest.
#[derive(Default)]
struct Recent {
    ids: BTreeSet<u64>,
    order: std::collections::VecDeque<u64>,
}

impl Recent {
    fn insert(&mut self, id: u64) {
        if !self.ids.insert(id) {
            return;
        }
        self.order.push_back(id);
        if self.order.len() > REFUSED_RUNS
            && let Some(oldest) = self.order.pop_front()
        {
            self.ids.remove(&oldest);
        }
    }

    fn contains(&self, id: u64) -> bool {
        self.ids.contains(&id)
    }
}

/// Messages of new runs of one robot, held until the plant confirms one of them.
struct Pending {
    /// Per run: when its first message came, and its messages in arrival order.
    runs: BTreeMap<u64, (Instant, Vec<Event>)>,
    /// Messages held, over all runs.
    held: usize,
    /// When the run description was last asked for.
    asked_at: Instant,
}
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
    /// Messages of new runs waiting for the plant's confirmation, per robot.
    pending: BTreeMap<String, Pending>,
    /// Runs the plant did not confirm: their messages are refused.
    refused: Recent,
    /// Messages of runs the plant did not confirm, refused.
    unconfirmed: u64,
}

/// What became of one event.
pub(super) enum Handled {
    /// Recorded (or refused and counted).
    Done,
    /// The plant confirmed a new run of a robot already recorded: start a new recording, then
    /// dispatch these events again (its run description, then the messages held for it).
    NewRun {
        /// Robot id.
        robot: String,
        /// The new run.
        run_id: u64,
        /// The events, to dispatch again in order.
        events: Vec<Event>,
    },
}

/// A decoded sampled message.
enum Decoded {
    State(StateSample),
    Command(Command),
    Controller(ControllerTelemetry),
    Plant(PlantTelemetry),
    /// The end of the plant's run, on its telemetry key.
    End(RunEnd),
}

impl Decoded {
    fn robot(&self) -> &str {
        match self {
            Self::State(m) => &m.robot,
            Self::Command(m) => &m.robot,
            Self::Controller(m) => &m.robot,
            Self::Plant(m) => &m.robot,
            Self::End(m) => &m.robot,
        }
    }

    fn run_id(&self) -> u64 {
        match self {
            Self::State(m) => m.run_id,
            Self::Command(m) => m.run_id,
            Self::Controller(m) => m.run_id,
            Self::Plant(m) => m.run_id,
            Self::End(m) => m.run_id,
        }
    }

    /// Whether it can be its run's, by the recording so far: a sampled message's `k`
    /// ([`Recorder::check_k`]), a run end's counts ([`Recorder::check_end`]).
    fn check(&self, recorder: &Recorder) -> Result<(), String> {
        let k = match self {
            Self::State(m) => m.k,
            Self::Command(m) => m.k,
            Self::Controller(m) => m.k,
            Self::Plant(m) => m.k,
            Self::End(m) => return recorder.check_end(&m.robot, m),
        };
        recorder.check_k(self.robot(), k)
    }

    fn kind(&self) -> MessageKind {
        match self {
            Self::State(_) => MessageKind::State,
            Self::Command(_) => MessageKind::Command,
            Self::Controller(_) => MessageKind::ControllerTelemetry,
            Self::Plant(_) => MessageKind::PlantTelemetry,
            Self::End(_) => MessageKind::RunEnd,
        }
    }

    /// Refused as malformed, for `reason`.
    fn refused(&self, reason: String) -> DecodeError {
        DecodeError::Malformed { kind: self.kind(), reason }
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
            pending: BTreeMap::new(),
            refused: Recent::default(),
            unconfirmed: 0,
        }
    }

    /// Messages of runs the plant did not confirm, refused so far.
    pub(super) fn unconfirmed(&self) -> u64 {
        self.unconfirmed
    }

    /// Holds `event` (a message of the unconfirmed run `run_id` of `robot`) until the plant's run
    /// description says whether that run is its own; asks for it with the first one held.
    fn hold(&mut self, robot: &str, run_id: u64, event: Event) {
        let now = Instant::now();
        if !self.pending.contains_key(robot) {
            info!(robot, "messages of a new run {}: asking the plant", id_hex(run_id));
            self.pending.insert(
                robot.to_owned(),
                Pending { runs: BTreeMap::new(), held: 0, asked_at: now },
            );
            self.ask_info(robot, true);
        }
        let Some(p) = self.pending.get_mut(robot) else { return };
        if p.held >= PENDING_MESSAGES {
            self.unconfirmed += 1;
            return;
        }
        p.held += 1;
        p.runs.entry(run_id).or_insert_with(|| (now, Vec::new())).1.push(event);
    }

    /// Refuses the held messages of `runs` of `robot` (`why`), noting it in the recording.
    fn refuse_runs(
        &mut self,
        recorder: &mut Recorder,
        robot: &str,
        runs: BTreeMap<u64, (Instant, Vec<Event>)>,
        why: &str,
        remember: bool,
    ) {
        for (run_id, (_, events)) in runs {
            self.unconfirmed += events.len() as u64;
            if remember {
                self.refused.insert(run_id);
            }
            let text = format!(
                "refused {} message(s) of run {}: {why} (a forged run id, or a second plant for this robot)",
                events.len(),
                id_hex(run_id)
            );
            warn!(robot, "{text}");
            if let Err(e) = recorder.event(robot, None, "WARN", &text) {
                warn!("recording failed: {e}");
            }
        }
    }

    /// The plant of `robot` described its run `info` (answering a query sent at `asked_at`):
    /// the held run it names is confirmed (the new run, `info` first), the others held since
    /// before the query are refused. `Err(info)`: no held run is the plant's; the description
    /// comes back to be recorded as usual (it may be megabytes: it is never copied).
    fn resolve(
        &mut self,
        recorder: &mut Recorder,
        info: Box<RunInfo>,
        asked_at: Instant,
    ) -> Result<Handled, Box<RunInfo>> {
        let (robot, run_id) = (info.robot.clone(), info.run_id);
        let Some(p) = self.pending.get_mut(&robot) else { return Err(info) };
        if let Some((_, events)) = p.runs.remove(&run_id) {
            // Every other run held is not the plant's.
            let rest = std::mem::take(&mut p.runs);
            self.pending.remove(&robot);
            let why = format!("the plant's run is {}", id_hex(run_id));
            self.refuse_runs(recorder, &robot, rest, &why, true);
            let mut replay = vec![Event::Info { info, asked_at }];
            replay.extend(events);
            return Ok(Handled::NewRun { robot, run_id, events: replay });
        }
        // The plant runs another run: refuse what was held since before it was asked.
        let (answered, later): (BTreeMap<_, _>, BTreeMap<_, _>) =
            std::mem::take(&mut p.runs).into_iter().partition(|(_, (first, _))| *first <= asked_at);
        p.held = later.values().map(|(_, e)| e.len()).sum();
        p.runs = later;
        let again = !p.runs.is_empty();
        if again {
            p.asked_at = Instant::now();
        } else {
            self.pending.remove(&robot);
        }
        let why = format!("the plant's run is {}", id_hex(info.run_id));
        self.refuse_runs(recorder, &robot, answered, &why, true);
        if again {
            self.ask_info(&robot, true);
        }
        Err(info)
    }

    /// Drops what was held longer than [`PENDING_TIMEOUT`] without the plant's word (counted;
    /// a later message of such a run asks again).
    pub(super) fn expire(&mut self, recorder: &mut Recorder, now: Instant) {
        let stale: Vec<String> = self
            .pending
            .iter()
            .filter(|(_, p)| now.saturating_duration_since(p.asked_at) > PENDING_TIMEOUT)
            .map(|(r, _)| r.clone())
            .collect();
        for robot in stale {
            if let Some(p) = self.pending.remove(&robot) {
                let why = format!("its plant did not confirm it within {PENDING_TIMEOUT:?}");
                self.refuse_runs(recorder, &robot, p.runs, &why, false);
            }
        }
    }

    /// The recording ends: what is still held was never confirmed.
    pub(super) fn abandon_pending(&mut self, recorder: &mut Recorder) {
        for (robot, p) in std::mem::take(&mut self.pending) {
            self.refuse_runs(
                recorder,
                &robot,
                p.runs,
                "the recording ended before the plant confirmed it",
                false,
            );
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
        let asked_at = Instant::now();
        let _ = std::thread::Builder::new().name("dashboard-info".into()).spawn(move || {
            match fetch_run_info(&session, &selector, INFO_QUERY_TIMEOUT, None) {
                Ok(replies) => {
                    for r in replies {
                        // Only a plausible description of this robot, from the agent it claims
                        // to be (its lengths, limits and period are drawn and recorded).
                        match r.map(|info| (check_run_info(&info, &robot, info.agent), info)) {
                            Ok((Ok(()), info)) => {
                                queue.push(Event::Info { info: Box::new(info), asked_at })
                            }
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
                    // The plant's telemetry stream ends with its run's end.
                    Topic::PlantTelemetry if peek_kind(&bytes) == Ok(MessageKind::RunEnd) => {
                        decode::<RunEnd>(&bytes).map(Decoded::End)
                    }
                    Topic::PlantTelemetry => decode::<PlantTelemetry>(&bytes).map(Decoded::Plant),
                    Topic::Info(_) | Topic::Alive(_) => return Handled::Done,
                };
                // The robot of the body must be the robot of the key: a message is recorded
                // under the key it came on, never moved into another robot's tree. Its sample
                // index must be one its run can have: one forged `k` far ahead would count every
                // sample up to it as missing.
                let decoded = decoded.and_then(|m| {
                    if m.robot() != robot {
                        let why =
                            format!("robot `{}` in the body of a message on {key}", m.robot());
                        return Err(m.refused(why));
                    }
                    match m.check(recorder) {
                        Ok(()) => Ok(m),
                        Err(why) => Err(m.refused(why)),
                    }
                });
                if let Ok(m) = &decoded {
                    let run_id = m.run_id();
                    if self.ended.contains(&run_id) {
                        self.late += 1;
                        return Handled::Done;
                    }
                    if self.refused.contains(run_id) {
                        self.unconfirmed += 1;
                        return Handled::Done;
                    }
                    match self.runs.get(&robot) {
                        Some(&current) if current != run_id => {
                            self.hold(&robot, run_id, Event::Sample { key, bytes, arrival_ns });
                            return Handled::Done;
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
                    Decoded::End(m) => recorder.run_end(&m),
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
                } else if agent == AgentKind::Plant {
                    recorder.plant_left(&robot);
                }
                let text = format!(
                    "{} agent {}",
                    agent_name(agent),
                    if alive { "is alive" } else { "left" }
                );
                recorder.event(&robot, None, if alive { "INFO" } else { "WARN" }, &text)
            }
            // A late description of a run that ended does not describe the new one.
            Event::Info { info, .. } if self.ended.contains(&info.run_id) => Ok(()),
            // The plant's word on runs held for its confirmation.
            Event::Info { info, asked_at }
                if info.agent == AgentKind::Plant && self.pending.contains_key(&info.robot) =>
            {
                match self.resolve(recorder, info, asked_at) {
                    Ok(new_run) => return new_run,
                    Err(info) => recorder.run_info(&info),
                }
            }
            Event::Info { info, .. } => recorder.run_info(&info),
        };
        if let Err(err) = result {
            warn!("recording failed: {err}");
        }
        Handled::Done
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_refused_runs_remembered_are_the_last_ones_each_once() {
        let mut r = Recent::default();
        for id in 0..REFUSED_RUNS as u64 {
            r.insert(id);
            r.insert(id);
        }
        assert_eq!((r.ids.len(), r.order.len()), (REFUSED_RUNS, REFUSED_RUNS));
        assert!(r.contains(0));
        // One more forgets the oldest, and only it.
        r.insert(u64::MAX);
        assert!(!r.contains(0) && r.contains(1) && r.contains(u64::MAX));
        assert_eq!((r.ids.len(), r.order.len()), (REFUSED_RUNS, REFUSED_RUNS));
    }
}
