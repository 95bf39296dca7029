//! Text events on `<r>/events`, and the changes of the plant's status that raise them.
//!
//! The plant's telemetry carries cumulative counters (watchdog, deadline misses, late commands,
//! lockstep timeouts, rejected commands). [`StatusWatch`] remembers the last values so that
//! `<r>/plant/status` gets a row only when one of them changes, and a watchdog trip or recovery,
//! new rejections, or a change of the controller the plant obeys, become a text event. The
//! controllers' telemetry carries their refused states ([`RefusalWatch`]): new ones become an
//! event too, so a user who opens the recording sees forged states as well as forged commands.
//! Refusals are told as a flood's leading and trailing edges ([`Tally`]): at once, then at most
//! once per [`REFUSAL_EVENT_EVERY`] samples with what was refused meanwhile, so an attacker
//! cannot fill the recording with events and the last event of an attack has its total.

use std::collections::BTreeMap;

use slidewire_protocol::{ControllerTelemetry, PlantTelemetry, WatchdogState, id_hex};

use super::{RecordError, Recorder, Stamp, now_ns, rerr};

/// The series of `<r>/plant/status`: watchdog tripped (0/1), deadline misses, late commands,
/// lockstep timeouts, rejected commands.
pub(super) type StatusRow = [f64; 5];

/// One text event: a Rerun log level (`INFO`, `WARN`) and the text.
pub(super) struct TextEvent {
    pub(super) level: &'static str,
    pub(super) text: String,
}

/// What one plant telemetry message changed.
pub(super) struct StatusChange {
    /// The new `<r>/plant/status` row, if a counter changed (or for the first message).
    pub(super) row: Option<StatusRow>,
    /// Events to log, in order.
    pub(super) events: Vec<TextEvent>,
}

/// A running total of refusals as last told in an event: `(total, k)` of the last event.
#[derive(Clone, Copy, Debug, Default)]
pub(super) struct Tally {
    told: u64,
    at: Option<u64>,
}

impl Tally {
    /// When `total` grew since the last event and one is due at sample `k` (the first at once,
    /// then [`REFUSAL_EVENT_EVERY`] samples after the last, or when `k` went back: a new run):
    /// the refusals since then and the sample they are counted from (0 for the first), and
    /// remembers this event.
    fn due(&mut self, total: u64, k: u64) -> Option<(u64, u64)> {
        let due = self.at.is_none_or(|at| k >= at.saturating_add(REFUSAL_EVENT_EVERY) || k < at);
        if total <= self.told || !due {
            return None;
        }
        let since = (total - self.told, self.at.unwrap_or(0));
        (self.told, self.at) = (total, Some(k));
        Some(since)
    }
}

/// The plant's status as last recorded, per robot.
pub(super) struct StatusWatch {
    last_watchdog: WatchdogState,
    rejected: Tally,
    last_status: Option<StatusRow>,
    last_bound: u64,
}

impl Default for StatusWatch {
    fn default() -> Self {
        Self {
            last_watchdog: WatchdogState::Ok,
            rejected: Tally::default(),
            last_status: None,
            last_bound: 0,
        }
    }
}

impl StatusWatch {
    /// Compares `m` with the last status and remembers it.
    pub(super) fn update(&mut self, m: &PlantTelemetry) -> StatusChange {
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
        let row = (self.last_status != Some(status)).then_some(status);
        self.last_status = Some(status);
        let mut events = Vec::new();
        if m.watchdog != self.last_watchdog {
            events.push(match m.watchdog {
                WatchdogState::Tripped => TextEvent {
                    level: "WARN",
                    text: format!("watchdog tripped at k = {}: safe torque", m.k),
                },
                WatchdogState::Ok => {
                    TextEvent { level: "INFO", text: format!("watchdog recovered at k = {}", m.k) }
                }
            });
            self.last_watchdog = m.watchdog;
        }
        if m.bound_controller != self.last_bound {
            events.push(match m.bound_controller {
                0 => TextEvent {
                    level: "WARN",
                    text: format!(
                        "controller {} unbound at k = {}: it is gone",
                        id_hex(self.last_bound),
                        m.k
                    ),
                },
                id => TextEvent {
                    level: "INFO",
                    text: format!("plant bound to controller {} at k = {}", id_hex(id), m.k),
                },
            });
            self.last_bound = m.bound_controller;
        }
        if let Some((new, since)) = self.rejected.due(rejected, m.k) {
            events.push(TextEvent {
                level: "WARN",
                text: format!(
                    "{new} command(s) rejected since k = {since} (total {rejected}: {})",
                    m.rejected
                ),
            });
        }
        StatusChange { row, events }
    }
}

/// Controllers whose refusals are followed per robot: ids come from the network, so the map is
/// bounded (a flood of made-up ids is not followed beyond it).
const MAX_WATCHED_CONTROLLERS: usize = 64;

/// Samples between two refusal events of one controller (the first is told at once).
const REFUSAL_EVENT_EVERY: u64 = 1000;

/// Each controller's refused states as last told.
#[derive(Default)]
pub(super) struct RefusalWatch {
    told: BTreeMap<u64, Tally>,
}

impl RefusalWatch {
    /// An event when `m`'s controller refused states since its last one (at most one per
    /// [`REFUSAL_EVENT_EVERY`] samples each).
    pub(super) fn update(&mut self, m: &ControllerTelemetry) -> Option<TextEvent> {
        if !self.told.contains_key(&m.controller_id) && self.told.len() >= MAX_WATCHED_CONTROLLERS {
            return None;
        }
        let tally = self.told.entry(m.controller_id).or_default();
        let (new, since) = tally.due(m.states_rejected, m.k)?;
        let text = format!(
            "controller {} refused {new} state(s) since k = {since} (total {}): forged, implausible, out-of-order or of an unconfirmed run; its log says why",
            id_hex(m.controller_id),
            m.states_rejected
        );
        Some(TextEvent { level: "WARN", text })
    }
}

impl Recorder {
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
}

#[cfg(test)]
mod tests {
    use super::*;

    fn telemetry(k: u64, watchdog: WatchdogState, stale: u64) -> PlantTelemetry {
        let mut m = super::super::test_messages::plant_telemetry("arm1", k);
        (m.watchdog, m.command_from_k, m.bound_controller, m.t_s) = (watchdog, None, 0, 0.0);
        m.rejected.stale = stale;
        m
    }

    #[test]
    fn a_controller_s_refused_states_are_told_at_once_then_at_most_every_thousand_samples() {
        let telemetry = |id: u64, k: u64, rejected: u64| ControllerTelemetry {
            robot: "arm1".into(),
            run_id: 1,
            controller_id: id,
            k,
            t_s: 0.0,
            q_ref_rad: [0.0; 2],
            qdot_ref_rad_s: [0.0; 2],
            e_rad: [0.0; 2],
            edot_rad_s: [0.0; 2],
            s: [0.0; 2],
            eta: 0.0,
            b_hat: None,
            zeta: None,
            tau_sa_nm: [0.0; 2],
            delta_u_nm: None,
            tau_cmd_nm: [0.0; 2],
            compute_time_ns: 0,
            states_missed: 0,
            states_rejected: rejected,
            state_queue_drops: 0,
            signals: Vec::new(),
        };
        let mut w = RefusalWatch::default();
        assert!(w.update(&telemetry(7, 0, 0)).is_none());
        let first = w.update(&telemetry(7, 5, 1)).unwrap();
        assert_eq!(first.level, "WARN");
        assert!(
            first.text.starts_with(
                "controller 0000000000000007 refused 1 state(s) since k = 0 (total 1)"
            ),
            "{}",
            first.text
        );
        // A flood: one event per thousand samples, with what it refused meanwhile.
        assert!((6..1005).all(|k| w.update(&telemetry(7, k, k)).is_none()));
        let later = w.update(&telemetry(7, 1005, 1005)).unwrap();
        assert!(
            later.text.contains("refused 1004 state(s) since k = 5 (total 1005)"),
            "{}",
            later.text
        );
        // Another controller is followed on its own.
        assert!(w.update(&telemetry(8, 1006, 2)).is_some());
        // Made-up ids beyond the bound are not followed.
        for id in 100..200 {
            let _ = w.update(&telemetry(id, 0, 1));
        }
        assert_eq!(w.told.len(), MAX_WATCHED_CONTROLLERS);
    }

    #[test]
    fn status_rows_and_events_only_on_change() {
        let mut w = StatusWatch::default();
        let first = w.update(&telemetry(0, WatchdogState::Ok, 0));
        assert_eq!(first.row, Some([0.0; 5]));
        assert!(first.events.is_empty());
        let same = w.update(&telemetry(1, WatchdogState::Ok, 0));
        assert!(same.row.is_none() && same.events.is_empty());
        let tripped = w.update(&telemetry(2, WatchdogState::Tripped, 3));
        assert_eq!(tripped.row, Some([1.0, 0.0, 0.0, 0.0, 3.0]));
        let texts: Vec<_> = tripped.events.iter().map(|e| (e.level, e.text.as_str())).collect();
        assert_eq!(texts[0], ("WARN", "watchdog tripped at k = 2: safe torque"));
        assert!(
            texts[1].1.starts_with("3 command(s) rejected since k = 0 (total 3: 0 malformed"),
            "{texts:?}"
        );
        let recovered = w.update(&telemetry(3, WatchdogState::Ok, 3));
        assert_eq!(recovered.events.len(), 1);
        assert_eq!(recovered.events[0].text, "watchdog recovered at k = 3");
        // A flood of rejected commands: every change is a status row, but an event comes at
        // most once per thousand samples, with what was rejected meanwhile (the last one has
        // the total).
        let flood: Vec<_> =
            (4..2500).map(|k| w.update(&telemetry(k, WatchdogState::Ok, k))).collect();
        assert!(flood.iter().all(|c| c.row.is_some()));
        let told: Vec<&str> =
            flood.iter().flat_map(|c| c.events.iter().map(|e| e.text.as_str())).collect();
        assert_eq!(told.len(), 2, "{told:?}");
        assert!(
            told[0].starts_with("999 command(s) rejected since k = 2 (total 1002:"),
            "{told:?}"
        );
        assert!(
            told[1].starts_with("1000 command(s) rejected since k = 1002 (total 2002:"),
            "{told:?}"
        );
    }
}
