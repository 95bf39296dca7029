//! What the plant decides about the commands it receives, without any I/O: which bytes are a
//! valid command for it, and when the watchdog trips. The agent feeds it bytes and times.

use slidewire_protocol::wire::DecodeError;
use slidewire_protocol::{Command, RejectCounts, WatchdogState, decode};

use crate::Vec2;

/// A command that passed every check.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ValidCommand {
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
#[derive(Clone, Debug, PartialEq, Eq)]
pub enum Rejection {
    /// Not decodable (truncated, garbage, wrong kind, trailing bytes).
    Malformed(DecodeError),
    /// From a peer of another protocol version.
    WrongVersion(DecodeError),
    /// For another robot.
    WrongRobot(String),
    /// NaN or infinite torque.
    NonFinite,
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
            Self::Malformed(e) | Self::WrongVersion(e) => write!(f, "{e}"),
            Self::WrongRobot(r) => write!(f, "command for robot `{r}`"),
            Self::NonFinite => f.write_str("non-finite torque"),
            Self::Stale { k, newest } => {
                write!(f, "stale command for k = {k} (newest accepted {newest})")
            }
            Self::Future { k, published } => {
                write!(f, "command for k = {k}, but the last published state is {published:?}")
            }
        }
    }
}

/// Decides whether command bytes are valid for this plant, and counts refusals.
#[derive(Clone, Debug)]
pub struct CommandGate {
    robot: String,
    newest_accepted_k: Option<u64>,
    rejected: RejectCounts,
    accepted: u64,
}

impl CommandGate {
    /// A gate for `robot`.
    pub fn new(robot: &str) -> Self {
        Self {
            robot: robot.to_owned(),
            newest_accepted_k: None,
            rejected: RejectCounts::default(),
            accepted: 0,
        }
    }

    /// Checks `bytes` received after the plant published state `last_published_k`.
    pub fn check(
        &mut self,
        bytes: &[u8],
        last_published_k: Option<u64>,
    ) -> Result<ValidCommand, Rejection> {
        let verdict = self.classify(bytes, last_published_k);
        match &verdict {
            Ok(cmd) => {
                self.accepted += 1;
                self.newest_accepted_k = Some(cmd.k);
            }
            Err(Rejection::Malformed(_)) => self.rejected.malformed += 1,
            Err(Rejection::WrongVersion(_)) => self.rejected.wrong_version += 1,
            Err(Rejection::WrongRobot(_)) => self.rejected.wrong_robot += 1,
            Err(Rejection::NonFinite) => self.rejected.non_finite += 1,
            Err(Rejection::Stale { .. }) => self.rejected.stale += 1,
            Err(Rejection::Future { .. }) => self.rejected.future += 1,
        }
        verdict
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
        let torque = match cmd.torque_nm {
            Some(t) if t.iter().all(|x| x.is_finite()) => Some(Vec2::from(t)),
            Some(_) => return Err(Rejection::NonFinite),
            None => None,
        };
        if last_published_k.is_none_or(|p| cmd.k > p) || cmd.computed_from_k > cmd.k {
            return Err(Rejection::Future { k: cmd.k, published: last_published_k });
        }
        if let Some(newest) = self.newest_accepted_k
            && cmd.k < newest
        {
            return Err(Rejection::Stale { k: cmd.k, newest });
        }
        Ok(ValidCommand {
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

/// The plant's watchdog: no valid command for `timeout_ns` → tripped (safe torque); the next
/// valid command resets it.
#[derive(Clone, Debug)]
pub struct Watchdog {
    timeout_ns: u64,
    last_valid_ns: u64,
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
        Self { timeout_ns, last_valid_ns: now_ns, state: WatchdogState::Ok, trips: 0 }
    }

    /// Records a valid command at `now_ns`.
    pub fn feed(&mut self, now_ns: u64) -> Option<WatchdogEvent> {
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

    fn cmd(robot: &str, k: u64, torque: Option<[f64; 2]>) -> Vec<u8> {
        encode(&Command {
            robot: robot.into(),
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
        let mut gate = CommandGate::new("arm1");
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
        let r = gate.rejected();
        assert_eq!(
            (r.malformed, r.wrong_version, r.wrong_robot, r.non_finite, r.stale, r.future),
            (1, 1, 1, 2, 1, 2)
        );
        assert_eq!(r.total(), 8);
        assert_eq!(gate.accepted(), 1);
        // The loop goes on: a good command is still accepted.
        assert!(gate.check(&cmd("arm1", 6, None), Some(6)).is_ok());
    }

    #[test]
    fn watchdog_trips_after_the_timeout_and_recovers_on_the_next_command() {
        let mut w = Watchdog::new(20, 0);
        assert_eq!(w.check(20), None);
        assert_eq!(w.check(21), Some(WatchdogEvent::Tripped));
        assert_eq!(w.state(), WatchdogState::Tripped);
        assert_eq!(w.check(100), None, "trips once");
        assert_eq!(w.feed(101), Some(WatchdogEvent::Recovered));
        assert_eq!(w.state(), WatchdogState::Ok);
        assert_eq!(w.check(121), None);
        assert_eq!(w.check(122), Some(WatchdogEvent::Tripped));
        assert_eq!(w.trips(), 2);
    }
}
