//! Every Zenoh key expression slidewire uses, built in one place (key scheme v2):
//!
//! | key | payload | publisher |
//! |---|---|---|
//! | `<prefix>/<robot>/state` | [`StateSample`](crate::StateSample) | plant |
//! | `<prefix>/<robot>/cmd` | [`Command`](crate::Command) | controller |
//! | `<prefix>/<robot>/telemetry/controller` | [`ControllerTelemetry`](crate::ControllerTelemetry) | controller |
//! | `<prefix>/<robot>/telemetry/plant` | [`PlantTelemetry`](crate::PlantTelemetry) | plant |
//! | `<prefix>/<robot>/info/plant`, `…/info/controller` | [`RunInfo`](crate::RunInfo) (queryable) | plant, controller |
//! | `<prefix>/<robot>/alive/plant` | liveliness token | plant |
//! | `<prefix>/<robot>/alive/controller/<id>` | liveliness token (`id`: 16 hex digits) | each controller |
//! | `<prefix>/_dashboard/<id>/alive` | liveliness token | dashboard |
//!
//! `prefix` defaults to `slidewire` and may have several chunks (`lab/slidewire`); a robot id is
//! one chunk of `[A-Za-z0-9_.-]` that does not start with `_` (reserved). The protocol version is
//! not in the keys: a peer of another version still reaches us and gets a clear
//! [`DecodeError::VersionMismatch`](crate::DecodeError::VersionMismatch).

use crate::messages::AgentKind;

/// Default key prefix.
pub const DEFAULT_PREFIX: &str = "slidewire";
/// Default robot id.
pub const DEFAULT_ROBOT: &str = "arm1";

/// A prefix or robot id that cannot be used in a key expression.
#[derive(Clone, Debug, PartialEq, Eq, thiserror::Error)]
pub enum KeyError {
    /// The prefix is empty or has an invalid chunk.
    #[error(
        "invalid key prefix `{0}`: use chunks of letters, digits, `_`, `-`, `.` separated by `/` (e.g. `slidewire` or `lab/slidewire`)"
    )]
    Prefix(String),
    /// The robot id is not a single valid chunk.
    #[error(
        "invalid robot id `{0}`: use up to 64 letters, digits, `_`, `-`, `.` (not starting with `_`), e.g. `arm1`"
    )]
    Robot(String),
}

fn valid_chunk(c: &str) -> bool {
    !c.is_empty() && c.chars().all(|ch| ch.is_ascii_alphanumeric() || matches!(ch, '_' | '-' | '.'))
}

/// Checks a key prefix.
pub fn validate_prefix(prefix: &str) -> Result<(), KeyError> {
    if prefix.split('/').all(valid_chunk) {
        Ok(())
    } else {
        Err(KeyError::Prefix(prefix.to_owned()))
    }
}

/// Longest robot id, bytes (it is a key chunk, a recording path and a field of every message).
pub const MAX_ROBOT_ID_LEN: usize = 64;

/// Checks a robot id.
pub fn validate_robot(robot: &str) -> Result<(), KeyError> {
    if valid_chunk(robot) && !robot.starts_with('_') && robot.len() <= MAX_ROBOT_ID_LEN {
        Ok(())
    } else {
        Err(KeyError::Robot(robot.to_owned()))
    }
}

fn agent_chunk(agent: AgentKind) -> &'static str {
    match agent {
        AgentKind::Plant => "plant",
        AgentKind::Controller => "controller",
        AgentKind::Dashboard => "dashboard",
    }
}

/// What a key carries, as parsed by [`parse`].
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Topic {
    /// `…/state`.
    State,
    /// `…/cmd`.
    Command,
    /// `…/telemetry/controller`.
    ControllerTelemetry,
    /// `…/telemetry/plant`.
    PlantTelemetry,
    /// `…/info/<agent>`.
    Info(AgentKind),
    /// `…/alive/<agent>`.
    Alive(AgentKind),
}

/// The keys of one robot under one prefix.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct Keys {
    prefix: String,
    robot: String,
}

impl Keys {
    /// Keys for `robot` under `prefix`, both validated.
    pub fn new(prefix: &str, robot: &str) -> Result<Self, KeyError> {
        validate_prefix(prefix)?;
        validate_robot(robot)?;
        Ok(Self { prefix: prefix.to_owned(), robot: robot.to_owned() })
    }

    /// The robot id.
    pub fn robot(&self) -> &str {
        &self.robot
    }

    /// The prefix.
    pub fn prefix(&self) -> &str {
        &self.prefix
    }

    fn key(&self, tail: &str) -> String {
        format!("{}/{}/{tail}", self.prefix, self.robot)
    }

    /// `<prefix>/<robot>/state`.
    pub fn state(&self) -> String {
        self.key("state")
    }

    /// `<prefix>/<robot>/cmd`.
    pub fn command(&self) -> String {
        self.key("cmd")
    }

    /// `<prefix>/<robot>/telemetry/controller`.
    pub fn controller_telemetry(&self) -> String {
        self.key("telemetry/controller")
    }

    /// `<prefix>/<robot>/telemetry/plant`.
    pub fn plant_telemetry(&self) -> String {
        self.key("telemetry/plant")
    }

    /// `<prefix>/<robot>/info/<agent>`.
    pub fn info(&self, agent: AgentKind) -> String {
        self.key(&format!("info/{}", agent_chunk(agent)))
    }

    /// `<prefix>/<robot>/info/*`: every run description of this robot.
    pub fn info_all(&self) -> String {
        self.key("info/*")
    }

    /// `<prefix>/<robot>/alive/plant`: the plant's liveliness token.
    pub fn alive_plant(&self) -> String {
        self.key("alive/plant")
    }

    /// `<prefix>/<robot>/alive/controller/<id>`: one controller's liveliness token (a primary
    /// and a standby each have one).
    pub fn alive_controller(&self, controller_id: u64) -> String {
        self.key(&format!("alive/controller/{}", crate::id_hex(controller_id)))
    }

    /// `<prefix>/<robot>/alive/controller/*`: every controller's token.
    pub fn alive_controllers(&self) -> String {
        self.key("alive/controller/*")
    }
}

/// `<prefix>/*/**`: everything of every robot under `prefix` (what a dashboard subscribes to).
pub fn all_robots(prefix: &str) -> String {
    format!("{prefix}/*/**")
}

/// `<prefix>/*/alive/**`: the liveliness tokens of every robot's agents.
pub fn all_alive(prefix: &str) -> String {
    format!("{prefix}/*/alive/**")
}

/// The controller id of an `…/alive/controller/<id>` key.
pub fn controller_id_of(key: &str) -> Option<u64> {
    let hex = key.rsplit_once("/alive/controller/")?.1;
    if hex.len() != 16 || !hex.bytes().all(|b| b.is_ascii_digit() || (b'a'..=b'f').contains(&b)) {
        return None;
    }
    u64::from_str_radix(hex, 16).ok().filter(|&id| id != 0)
}

/// `<prefix>/*/info/*`: every run description under `prefix`.
pub fn all_info(prefix: &str) -> String {
    format!("{prefix}/*/info/*")
}

/// `<prefix>/_dashboard/<id>/alive`: a dashboard's liveliness token.
pub fn dashboard_alive(prefix: &str, id: &str) -> String {
    format!("{prefix}/_dashboard/{id}/alive")
}

/// Splits a key under `prefix` into its robot id and topic; `None` if it is not one of ours.
pub fn parse<'k>(prefix: &str, key: &'k str) -> Option<(&'k str, Topic)> {
    let rest = key.strip_prefix(prefix)?.strip_prefix('/')?;
    let (robot, tail) = rest.split_once('/')?;
    validate_robot(robot).ok()?;
    let topic = match tail {
        "state" => Topic::State,
        "cmd" => Topic::Command,
        "telemetry/controller" => Topic::ControllerTelemetry,
        "telemetry/plant" => Topic::PlantTelemetry,
        "info/plant" => Topic::Info(AgentKind::Plant),
        "info/controller" => Topic::Info(AgentKind::Controller),
        "alive/plant" => Topic::Alive(AgentKind::Plant),
        t if t
            .strip_prefix("alive/controller/")
            .is_some_and(|id| controller_id_of(key).is_some() && !id.contains('/')) =>
        {
            Topic::Alive(AgentKind::Controller)
        }
        _ => return None,
    };
    Some((robot, topic))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn keys_are_namespaced_by_prefix_and_robot() {
        let k = Keys::new("lab/slidewire", "arm-2").unwrap();
        assert_eq!(k.state(), "lab/slidewire/arm-2/state");
        assert_eq!(k.command(), "lab/slidewire/arm-2/cmd");
        assert_eq!(k.controller_telemetry(), "lab/slidewire/arm-2/telemetry/controller");
        assert_eq!(k.plant_telemetry(), "lab/slidewire/arm-2/telemetry/plant");
        assert_eq!(k.info(AgentKind::Plant), "lab/slidewire/arm-2/info/plant");
        assert_eq!(
            k.alive_controller(0xab),
            "lab/slidewire/arm-2/alive/controller/00000000000000ab"
        );
        assert_eq!(all_robots("slidewire"), "slidewire/*/**");
    }

    #[test]
    fn every_key_parses_back() {
        let k = Keys::new(DEFAULT_PREFIX, "r7").unwrap();
        let cases = [
            (k.state(), Topic::State),
            (k.command(), Topic::Command),
            (k.controller_telemetry(), Topic::ControllerTelemetry),
            (k.plant_telemetry(), Topic::PlantTelemetry),
            (k.info(AgentKind::Controller), Topic::Info(AgentKind::Controller)),
            (k.alive_plant(), Topic::Alive(AgentKind::Plant)),
            (k.alive_controller(u64::MAX), Topic::Alive(AgentKind::Controller)),
        ];
        for (key, topic) in cases {
            assert_eq!(parse(DEFAULT_PREFIX, &key), Some(("r7", topic)), "{key}");
        }
        assert_eq!(parse(DEFAULT_PREFIX, "slidewire/r7/unknown"), None);
        assert_eq!(parse(DEFAULT_PREFIX, "other/r7/state"), None);
        assert_eq!(parse(DEFAULT_PREFIX, &dashboard_alive(DEFAULT_PREFIX, "x")), None);
        assert_eq!(controller_id_of(&k.alive_controller(42)), Some(42));
        for bad in ["alive/controller", "alive/controller/xyz", "alive/controller/0000000000000000"]
        {
            let key = format!("slidewire/r7/{bad}");
            assert_eq!(parse(DEFAULT_PREFIX, &key), None, "{key}");
        }
    }

    #[test]
    fn bad_prefixes_and_robot_ids_are_rejected() {
        for p in ["", "a//b", "sw/*", "sw/**", "sw$", "/sw", "sw/"] {
            assert!(matches!(Keys::new(p, "arm1"), Err(KeyError::Prefix(_))), "{p:?}");
        }
        for r in ["", "a/b", "*", "_dashboard", "arm 1", "ärm"] {
            assert!(matches!(Keys::new("slidewire", r), Err(KeyError::Robot(_))), "{r:?}");
        }
    }
}
