//! What the plant decides about the commands it receives, without any I/O: which bytes are a
//! valid command for it, which controller it obeys, and when the watchdog trips. The agent
//! feeds it bytes and times.
//!
//! Binding: the gate obeys one controller per run, the first whose valid command with a torque
//! it accepts (a command without one, "no command yet", binds nobody).
//! Every other controller's commands are refused (`foreign_controller`) until the agent
//! [unbinds](CommandGate::unbind) it: when its liveliness token vanished, or the watchdog
//! tripped (real time), or a lockstep wait timed out. Never two are bound at once.
//!
//! Authority: a gate that holds the robot's key ([`CommandGate::authenticated`]) refuses every
//! command without its tag (`unauthenticated`) before it decodes it: then only a holder of
//! that key can bind, or be applied (PROTOCOL.md, "Authentication").

use slidewire_protocol::plausible::MAX_ABS_TORQUE_NM;
use slidewire_protocol::sequence::{Sequence, SequenceCounts};
use slidewire_protocol::wire::DecodeError;
use slidewire_protocol::{
    AuthError, Command, MessageKind, RejectCounts, Sealer, Unread, WatchdogState, decode, id_hex,
};

use crate::Vec2;

/// A command that passed every check.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ValidCommand {
    /// The controller that sent it (the bound one).
    pub controller_id: u64,
    /// The state sample it answers.
    pub k: u64,
    /// The state sample its torque was computed from.
    pub computed_from_k: u64,
    /// The torque, N·m (`None`: the controller has no command yet).
    pub torque_nm: Option<Vec2>,
    /// Echoed state send time (plant clock), ns.
    pub state_send_time_ns: u64,
    /// Controller receive time (controller clock), ns.
    pub recv_time_ns: u64,
    /// Controller send time (controller clock), ns.
    pub send_time_ns: u64,
}

/// Why a command was refused.
#[derive(Clone, Debug, PartialEq)]
pub enum Rejection {
    /// Without the robot's authentication tag, or with a wrong one.
    Unauthenticated(AuthError),
    /// Not decodable (truncated, garbage, wrong kind, trailing bytes).
    Malformed(DecodeError),
    /// From a peer of another protocol version.
    WrongVersion(DecodeError),
    /// For another robot.
    WrongRobot(String),
    /// NaN or infinite torque.
    NonFinite,
    /// A finite torque beyond [`MAX_ABS_TORQUE_NM`].
    Implausible(f64),
    /// Answers a state of another run.
    WrongRun(u64),
    /// From another controller than the bound one.
    Foreign {
        /// The sender.
        controller_id: u64,
        /// The bound controller.
        bound: u64,
    },
    /// Answers a state older than the newest accepted command.
    Stale {
        /// The command's `k`.
        k: u64,
        /// The newest accepted `k`.
        newest: u64,
    },
    /// Answers a state the plant has not published.
    Future {
        /// The command's `k`.
        k: u64,
        /// The last published `k`.
        published: Option<u64>,
    },
}

impl std::fmt::Display for Rejection {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Self::Unauthenticated(e) => write!(f, "unauthenticated command: {e}"),
            Self::Malformed(e) | Self::WrongVersion(e) => write!(f, "{e}"),
            Self::WrongRobot(r) => write!(f, "command for robot `{r}`"),
            Self::NonFinite => f.write_str("non-finite torque"),
            Self::Implausible(t) => {
                write!(f, "torque {t:e} N·m beyond the plausible ±{MAX_ABS_TORQUE_NM:e}")
            }
            Self::WrongRun(r) => write!(f, "command of run {}", id_hex(*r)),
            Self::Foreign { controller_id: 0, .. } => {
                f.write_str("command from controller id 0, which is nobody's")
            }
            Self::Foreign { controller_id, bound } => write!(
                f,
                "command from controller {} while bound to {}",
                id_hex(*controller_id),
                id_hex(*bound)
            ),
            Self::Stale { k, newest } => {
                write!(f, "stale command for k = {k} (newest accepted {newest})")
            }
            Self::Future { k, published } => {
                write!(f, "command for k = {k}, but the last published state is {published:?}")
            }
        }
    }
}

/// Decides whether command bytes are valid for this plant and run, which controller it
/// obeys, and counts refusals and losses.
///
/// Losses: the commands of the states the plant sent are a numbered stream
/// ([`Sequence`] from `k = 0`): a state whose command never arrived, neither accepted nor as a
/// stale one after a newer, is a missed command, counted once the plant has sent
/// [`WINDOW`](slidewire_protocol::sequence::WINDOW) states more (or at the end of the run), so
/// [`commands_missed`](Self::commands_missed) is a running total. States the plant never sent
/// (its own injected loss, states still in its emulated link at the end) are
/// [excused](Self::not_sent).
#[derive(Clone, Debug)]
pub struct CommandGate {
    robot: String,
    run_id: u64,
    bound: Option<u64>,
    bindings: u64,
    newest_accepted_k: Option<u64>,
    rejected: RejectCounts,
    accepted: u64,
    commands: Sequence,
    auth: Option<Sealer>,
}

impl CommandGate {
    /// A gate for `robot` in run `run_id`.
    pub fn new(robot: &str, run_id: u64) -> Self {
        Self {
            robot: robot.to_owned(),
            run_id,
            bound: None,
            bindings: 0,
            newest_accepted_k: None,
            rejected: RejectCounts::default(),
            accepted: 0,
            commands: Sequence::starting_at(0),
            auth: None,
        }
    }

    /// The gate refuses every command without `sealer`'s tag (the robot's key on its command
    /// key expression) as [`Rejection::Unauthenticated`], before decoding it.
    pub fn authenticated(mut self, sealer: Sealer) -> Self {
        self.auth = Some(sealer);
        self
    }

    /// The controller obeyed, if any.
    pub fn bound(&self) -> Option<u64> {
        self.bound
    }

    /// How many times a controller was bound (1 in a run without failover).
    pub fn bindings(&self) -> u64 {
        self.bindings
    }

    /// Forgets the bound controller (it is gone); returns it. The next valid command, from
    /// any controller, binds its sender.
    pub fn unbind(&mut self) -> Option<u64> {
        self.bound.take()
    }

    /// The plant sent state `k` (its command is now expected).
    pub fn sent(&mut self, k: u64) {
        self.commands.expect_through(k);
    }

    /// The plant never sent state `k` (its own injected loss): no command is expected for it.
    pub fn not_sent(&mut self, k: u64) {
        self.commands.excuse(k);
    }

    /// Sent states whose command never arrived, so far (a running total: see the type's docs).
    pub fn commands_missed(&self) -> u64 {
        self.commands.counts().lost
    }

    /// The run is over: every sent state still without a command is missed. Returns the
    /// command stream's final counts (`lost`: commands missed).
    pub fn close(&mut self) -> SequenceCounts {
        self.commands.close(None)
    }

    /// Checks `bytes` (with no attachment) received after the plant published state
    /// `last_published_k`.
    pub fn check(
        &mut self,
        bytes: &[u8],
        last_published_k: Option<u64>,
    ) -> Result<ValidCommand, Rejection> {
        self.check_tagged(bytes, None, last_published_k)
    }

    /// Checks `bytes` with its attachment `tag` (its authentication tag, if any) received
    /// after the plant published state `last_published_k`.
    pub fn check_tagged(
        &mut self,
        bytes: &[u8],
        tag: Option<&[u8]>,
        last_published_k: Option<u64>,
    ) -> Result<ValidCommand, Rejection> {
        let verdict =
            self.authenticate(bytes, tag).and_then(|()| self.classify(bytes, last_published_k));
        match &verdict {
            Ok(cmd) => {
                self.accepted += 1;
                self.commands.see(cmd.k);
                self.newest_accepted_k =
                    Some(self.newest_accepted_k.map_or(cmd.k, |n| n.max(cmd.k)));
                // Only a command with a torque binds: "no command yet" proves a controller is
                // alive, not that it controls the arm.
                if self.bound.is_none() && cmd.torque_nm.is_some() {
                    self.bound = Some(cmd.controller_id);
                    self.bindings += 1;
                }
            }
            Err(Rejection::Unauthenticated(_)) => self.rejected.unauthenticated += 1,
            Err(Rejection::Malformed(_)) => self.rejected.malformed += 1,
            Err(Rejection::WrongVersion(_)) => self.rejected.wrong_version += 1,
            Err(Rejection::WrongRobot(_)) => self.rejected.wrong_robot += 1,
            Err(Rejection::NonFinite) => self.rejected.non_finite += 1,
            Err(Rejection::Implausible(_)) => self.rejected.implausible += 1,
            Err(Rejection::WrongRun(_)) => self.rejected.wrong_run += 1,
            Err(Rejection::Foreign { .. }) => self.rejected.foreign_controller += 1,
            Err(Rejection::Stale { k, .. }) => {
                // It came, late: its state is not also a missed command.
                self.commands.see(*k);
                self.rejected.stale += 1;
            }
            Err(Rejection::Future { .. }) => self.rejected.future += 1,
        }
        verdict
    }

    /// The tag, where the gate holds the key: after the length check (a payload longer than
    /// any command is refused unread, as decoding would), before decoding.
    fn authenticate(&self, bytes: &[u8], tag: Option<&[u8]>) -> Result<(), Rejection> {
        let Some(sealer) = &self.auth else { return Ok(()) };
        sealer.check(MessageKind::Command, bytes, tag).map_err(|e| match e {
            Unread::TooLong(e) => Rejection::Malformed(e),
            Unread::Unauthenticated(e) => Rejection::Unauthenticated(e),
        })
    }

    fn classify(
        &self,
        bytes: &[u8],
        last_published_k: Option<u64>,
    ) -> Result<ValidCommand, Rejection> {
        let cmd: Command = decode(bytes).map_err(|e| match e {
            DecodeError::VersionMismatch { .. } => Rejection::WrongVersion(e),
            other => Rejection::Malformed(other),
        })?;
        if cmd.robot != self.robot {
            return Err(Rejection::WrongRobot(cmd.robot));
        }
        if cmd.run_id != self.run_id {
            return Err(Rejection::WrongRun(cmd.run_id));
        }
        let torque = match cmd.torque_nm {
            Some(t) if !t.iter().all(|x| x.is_finite()) => return Err(Rejection::NonFinite),
            Some(t) if t.iter().any(|x| x.abs() > MAX_ABS_TORQUE_NM) => {
                return Err(Rejection::Implausible(if t[0].abs() > t[1].abs() {
                    t[0]
                } else {
                    t[1]
                }));
            }
            Some(t) => Some(Vec2::from(t)),
            None => None,
        };
        if last_published_k.is_none_or(|p| cmd.k > p) || cmd.computed_from_k > cmd.k {
            return Err(Rejection::Future { k: cmd.k, published: last_published_k });
        }
        // Id 0 is nobody's (states say `bound_controller` 0 when nobody is bound): never bound.
        if cmd.controller_id == 0 {
            return Err(Rejection::Foreign { controller_id: 0, bound: self.bound.unwrap_or(0) });
        }
        if let Some(bound) = self.bound
            && cmd.controller_id != bound
        {
            return Err(Rejection::Foreign { controller_id: cmd.controller_id, bound });
        }
        if let Some(newest) = self.newest_accepted_k
            && cmd.k < newest
        {
            return Err(Rejection::Stale { k: cmd.k, newest });
        }
        Ok(ValidCommand {
            controller_id: cmd.controller_id,
            k: cmd.k,
            computed_from_k: cmd.computed_from_k,
            torque_nm: torque,
            state_send_time_ns: cmd.state_send_time_ns,
            recv_time_ns: cmd.recv_time_ns,
            send_time_ns: cmd.send_time_ns,
        })
    }

    /// Refusals so far, by reason.
    pub fn rejected(&self) -> RejectCounts {
        self.rejected
    }

    /// Commands accepted so far.
    pub fn accepted(&self) -> u64 {
        self.accepted
    }
}

/// The plant's watchdog: no fresh command for `timeout_ns` → tripped (safe torque); the next
/// fresh one resets it. Fresh: a valid command with a torque answering a newer state than the
/// last one that fed it; a duplicate or resend of the newest answer proves nothing new (a
/// controller stuck replaying its last command trips it).
#[derive(Clone, Debug)]
pub struct Watchdog {
    timeout_ns: u64,
    last_valid_ns: u64,
    last_fed_k: Option<u64>,
    state: WatchdogState,
    trips: u64,
}

/// A watchdog state change.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum WatchdogEvent {
    /// It tripped: no valid command for longer than the timeout.
    Tripped,
    /// A valid command arrived again.
    Recovered,
}

impl Watchdog {
    /// A watchdog armed at `now_ns` (as if a command had just arrived).
    pub fn new(timeout_ns: u64, now_ns: u64) -> Self {
        Self {
            timeout_ns,
            last_valid_ns: now_ns,
            last_fed_k: None,
            state: WatchdogState::Ok,
            trips: 0,
        }
    }

    /// Records, at `now_ns`, a valid command with a torque answering state `k`; ignored unless
    /// `k` is newer than the last answer that fed it.
    pub fn feed(&mut self, k: u64, now_ns: u64) -> Option<WatchdogEvent> {
        if self.last_fed_k.is_some_and(|last| k <= last) {
            return None;
        }
        self.last_fed_k = Some(k);
        self.last_valid_ns = now_ns;
        if self.state == WatchdogState::Tripped {
            self.state = WatchdogState::Ok;
            return Some(WatchdogEvent::Recovered);
        }
        None
    }

    /// Checks the timeout at `now_ns`.
    pub fn check(&mut self, now_ns: u64) -> Option<WatchdogEvent> {
        if self.state == WatchdogState::Ok
            && now_ns.saturating_sub(self.last_valid_ns) > self.timeout_ns
        {
            self.state = WatchdogState::Tripped;
            self.trips += 1;
            return Some(WatchdogEvent::Tripped);
        }
        None
    }

    /// The current state.
    pub fn state(&self) -> WatchdogState {
        self.state
    }

    /// Trips so far.
    pub fn trips(&self) -> u64 {
        self.trips
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use slidewire_protocol::encode;

    const RUN: u64 = 0xfeed;
    const CTRL: u64 = 0xc0;

    fn cmd(robot: &str, k: u64, torque: Option<[f64; 2]>) -> Vec<u8> {
        cmd_from(CTRL, RUN, robot, k, torque)
    }

    fn cmd_from(ctrl: u64, run: u64, robot: &str, k: u64, torque: Option<[f64; 2]>) -> Vec<u8> {
        encode(&Command {
            robot: robot.into(),
            run_id: run,
            controller_id: ctrl,
            k,
            computed_from_k: k,
            torque_nm: torque,
            state_send_time_ns: 1,
            recv_time_ns: 2,
            send_time_ns: 3,
        })
        .unwrap()
    }

    #[test]
    fn accepts_a_valid_command_and_counts_every_kind_of_refusal() {
        let mut gate = CommandGate::new("arm1", RUN);
        assert_eq!(
            gate.check(&cmd("arm1", 5, Some([1.0, 2.0])), Some(5)).unwrap().torque_nm,
            Some(Vec2::new(1.0, 2.0))
        );
        assert!(matches!(gate.check(b"garbage", Some(5)), Err(Rejection::Malformed(_))));
        let mut other_version = cmd("arm1", 5, Some([1.0, 2.0]));
        other_version[2] = 9;
        assert!(matches!(gate.check(&other_version, Some(5)), Err(Rejection::WrongVersion(_))));
        assert!(matches!(
            gate.check(&cmd("arm2", 5, Some([1.0, 2.0])), Some(5)),
            Err(Rejection::WrongRobot(_))
        ));
        assert_eq!(
            gate.check(&cmd("arm1", 5, Some([f64::NAN, 2.0])), Some(5)),
            Err(Rejection::NonFinite)
        );
        assert_eq!(
            gate.check(&cmd("arm1", 5, Some([f64::INFINITY, 2.0])), Some(5)),
            Err(Rejection::NonFinite)
        );
        assert!(matches!(
            gate.check(&cmd("arm1", 4, Some([1.0, 2.0])), Some(5)),
            Err(Rejection::Stale { .. })
        ));
        assert!(matches!(
            gate.check(&cmd("arm1", 6, Some([1.0, 2.0])), Some(5)),
            Err(Rejection::Future { .. })
        ));
        assert!(matches!(
            gate.check(&cmd("arm1", 0, Some([1.0, 2.0])), None),
            Err(Rejection::Future { .. })
        ));
        // Finite but absurd torques never reach an actuator, ideal or not.
        assert_eq!(
            gate.check(&cmd("arm1", 5, Some([0.0, -2e6])), Some(5)),
            Err(Rejection::Implausible(-2e6))
        );
        assert_eq!(
            gate.check(&cmd_from(CTRL, RUN + 1, "arm1", 5, Some([1.0, 2.0])), Some(5)),
            Err(Rejection::WrongRun(RUN + 1))
        );
        assert_eq!(
            gate.check(&cmd_from(0xbad, RUN, "arm1", 5, Some([1.0, 2.0])), Some(5)),
            Err(Rejection::Foreign { controller_id: 0xbad, bound: CTRL })
        );
        let r = gate.rejected();
        assert_eq!(
            (r.malformed, r.wrong_version, r.wrong_robot, r.non_finite, r.stale, r.future),
            (1, 1, 1, 2, 1, 2)
        );
        assert_eq!((r.implausible, r.wrong_run, r.foreign_controller), (1, 1, 1));
        assert_eq!(r.total(), 11);
        assert_eq!(gate.accepted(), 1);
        // The loop goes on: a good command is still accepted.
        assert!(gate.check(&cmd("arm1", 6, None), Some(6)).is_ok());
    }

    #[test]
    fn an_authenticated_gate_obeys_only_holders_of_the_robots_key() {
        use slidewire_protocol::AuthKey;
        const KEY: &str = "slidewire/arm1/cmd";
        let key = AuthKey::from_bytes([3; 32]);
        let mut gate = CommandGate::new("arm1", RUN).authenticated(Sealer::new(key.clone(), KEY));
        let forged = cmd_from(0xbad, RUN, "arm1", 5, Some([40.0, 40.0]));
        // A forger who copies every id but holds no key: refused before anything else, and
        // it binds nobody, whatever its tag.
        let wrong = AuthKey::from_bytes([4; 32]).tag(KEY, &forged);
        let other_robot = key.tag("slidewire/arm2/cmd", &forged);
        for tag in [None, Some(&wrong[..]), Some(&other_robot[..]), Some(&wrong[..5])] {
            assert!(matches!(
                gate.check_tagged(&forged, tag, Some(5)),
                Err(Rejection::Unauthenticated(_))
            ));
        }
        // Garbage without a tag is unauthenticated too (never decoded); one longer than any
        // command is refused unread.
        assert!(matches!(gate.check(b"garbage", Some(5)), Err(Rejection::Unauthenticated(_))));
        let huge = vec![0u8; MessageKind::Command.max_len() + 1];
        assert!(matches!(gate.check(&huge, Some(5)), Err(Rejection::Malformed(_))));
        assert_eq!(
            (gate.bound(), gate.rejected().unauthenticated, gate.rejected().malformed),
            (None, 5, 1)
        );
        // The robot's controller, tagged: accepted and bound; its bytes altered: refused.
        let real = cmd("arm1", 5, Some([1.0, 2.0]));
        let tag = key.tag(KEY, &real);
        assert!(gate.check_tagged(&real, Some(&tag), Some(5)).is_ok());
        assert_eq!(gate.bound(), Some(CTRL));
        let mut altered = real.clone();
        let last = altered.len() - 1;
        altered[last] ^= 1;
        assert!(matches!(
            gate.check_tagged(&altered, Some(&tag), Some(5)),
            Err(Rejection::Unauthenticated(_))
        ));
        assert_eq!((gate.accepted(), gate.rejected().total()), (1, 7));
        // A gate without a key ignores attachments.
        let mut open = CommandGate::new("arm1", RUN);
        assert!(open.check_tagged(&real, Some(&wrong), Some(5)).is_ok());
    }

    #[test]
    fn the_gate_obeys_one_controller_until_it_is_unbound() {
        let mut gate = CommandGate::new("arm1", RUN);
        assert_eq!(gate.bound(), None);
        assert!(gate.check(&cmd_from(1, RUN, "arm1", 0, Some([0.0; 2])), Some(0)).is_ok());
        assert_eq!(gate.bound(), Some(1));
        // A second controller is refused, however valid its commands.
        for k in 1..5 {
            assert!(matches!(
                gate.check(&cmd_from(2, RUN, "arm1", k, Some([0.0; 2])), Some(k)),
                Err(Rejection::Foreign { controller_id: 2, bound: 1 })
            ));
            assert!(gate.check(&cmd_from(1, RUN, "arm1", k, Some([0.0; 2])), Some(k)).is_ok());
        }
        assert_eq!(gate.rejected().foreign_controller, 4);
        // Controller 1 is gone: the next valid command binds its sender, and only it.
        assert_eq!(gate.unbind(), Some(1));
        assert!(gate.check(&cmd_from(2, RUN, "arm1", 5, Some([0.0; 2])), Some(5)).is_ok());
        assert_eq!(gate.bound(), Some(2));
        assert!(gate.check(&cmd_from(1, RUN, "arm1", 6, Some([0.0; 2])), Some(6)).is_err());
        assert_eq!(gate.bindings(), 2);
    }

    #[test]
    fn a_command_that_never_arrived_is_missed_once_and_for_good() {
        use slidewire_protocol::sequence::WINDOW;
        let mut gate = CommandGate::new("arm1", RUN);
        // States 0..=9 sent; 0 and 1 unanswered, 2 answered, 3..=5 unanswered, 6 answered
        // twice, 7 answered after 8 (stale, but it came), 9 unanswered.
        for k in 0..=9 {
            gate.sent(k);
        }
        for k in [2, 6, 6, 8] {
            assert!(gate.check(&cmd("arm1", k, None), Some(9)).is_ok());
        }
        assert!(matches!(gate.check(&cmd("arm1", 7, None), Some(9)), Err(Rejection::Stale { .. })));
        // Not decided yet: a late command may still come within the window.
        assert_eq!(gate.commands_missed(), 0);
        let mut last = 0;
        for k in 10..3 * WINDOW {
            gate.sent(k);
            assert!(gate.check(&cmd("arm1", k, None), Some(k)).is_ok());
            assert!(gate.commands_missed() >= last, "went down at k = {k}");
            last = gate.commands_missed();
        }
        assert_eq!(gate.commands_missed(), 6);
        assert_eq!(gate.close().lost, 6);
        assert_eq!(gate.rejected().stale, 1);
    }

    #[test]
    fn states_the_plant_never_sent_are_not_missed_commands() {
        let mut gate = CommandGate::new("arm1", RUN);
        for k in 0..100 {
            if k % 4 == 0 {
                gate.not_sent(k);
            } else {
                gate.sent(k);
                if k % 4 != 3 {
                    assert!(gate.check(&cmd("arm1", k, None), Some(k)).is_ok());
                }
            }
        }
        let c = gate.close();
        assert_eq!((c.received, c.lost), (50, 25));
        // The tail: sent, never answered.
        let mut gate = CommandGate::new("arm1", RUN);
        for k in 0..10 {
            gate.sent(k);
        }
        assert_eq!(gate.commands_missed(), 0);
        assert_eq!(gate.close().lost, 10);
        assert_eq!(CommandGate::new("arm1", RUN).close().lost, 0);
    }

    #[test]
    fn a_command_without_a_torque_binds_nobody() {
        let mut gate = CommandGate::new("arm1", RUN);
        assert!(gate.check(&cmd_from(1, RUN, "arm1", 0, None), Some(0)).is_ok());
        assert_eq!((gate.bound(), gate.bindings()), (None, 0));
        // Another controller's torque binds it; the first one's later answers are refused.
        assert!(gate.check(&cmd_from(2, RUN, "arm1", 1, Some([0.0; 2])), Some(1)).is_ok());
        assert_eq!(gate.bound(), Some(2));
        assert!(matches!(
            gate.check(&cmd_from(1, RUN, "arm1", 2, None), Some(2)),
            Err(Rejection::Foreign { controller_id: 1, bound: 2 })
        ));
    }

    #[test]
    fn watchdog_trips_after_the_timeout_and_recovers_on_the_next_command() {
        let mut w = Watchdog::new(20, 0);
        assert_eq!(w.check(20), None);
        assert_eq!(w.check(21), Some(WatchdogEvent::Tripped));
        assert_eq!(w.state(), WatchdogState::Tripped);
        assert_eq!(w.check(100), None, "trips once");
        assert_eq!(w.feed(5, 101), Some(WatchdogEvent::Recovered));
        assert_eq!(w.state(), WatchdogState::Ok);
        assert_eq!(w.check(121), None);
        assert_eq!(w.check(122), Some(WatchdogEvent::Tripped));
        assert_eq!(w.trips(), 2);
    }

    #[test]
    fn a_replayed_answer_does_not_feed_the_watchdog() {
        let mut w = Watchdog::new(20, 0);
        assert_eq!(w.feed(7, 10), None);
        // The same answer again, and an older one, keep nothing alive.
        for now in [15, 25, 29] {
            assert_eq!(w.feed(7, now), None);
            assert_eq!(w.feed(6, now), None);
        }
        assert_eq!(w.check(31), Some(WatchdogEvent::Tripped), "20 ns after the fresh answer");
        assert_eq!(w.feed(7, 32), None, "a replay does not recover it either");
        assert_eq!(w.feed(8, 33), Some(WatchdogEvent::Recovered));
    }

    #[test]
    fn controller_id_zero_is_nobody_and_is_never_bound() {
        let mut gate = CommandGate::new("arm1", RUN);
        assert!(matches!(
            gate.check(&cmd_from(0, RUN, "arm1", 0, Some([1.0; 2])), Some(0)),
            Err(Rejection::Foreign { controller_id: 0, bound: 0 })
        ));
        assert_eq!((gate.bound(), gate.rejected().foreign_controller), (None, 1));
        // A run id of 0 is no run's.
        assert!(matches!(
            gate.check(&cmd_from(CTRL, 0, "arm1", 0, Some([1.0; 2])), Some(0)),
            Err(Rejection::WrongRun(0))
        ));
    }
}
