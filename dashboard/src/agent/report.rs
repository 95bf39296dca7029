//! What a dashboard run recorded ([`DashboardReport`]) and its text ([`report_text`]).

use std::collections::BTreeMap;

use crate::recorder::{RobotAccounting, accounting_text};

/// What a dashboard run recorded.
#[derive(Clone, Debug, Default)]
pub struct DashboardReport {
    /// The recording written last (the only one unless a plant restarted).
    pub output: String,
    /// Recordings closed earlier because a new run started, with their accounting.
    pub earlier_recordings: Vec<(String, BTreeMap<String, RobotAccounting>)>,
    /// Messages of a run that had ended, arrived after the new one started: dropped.
    pub late_run_messages: u64,
    /// Messages of a run the plant did not confirm (a forged run id, a second plant, or a new
    /// run whose description never came): refused, each noted in the recording's events.
    pub unconfirmed_run_messages: u64,
    /// Samples, gaps and disorder per robot and stream (of the last recording).
    pub accounting: BTreeMap<String, RobotAccounting>,
    /// Samples dropped because the queue was full (the recorder could not keep up).
    pub queue_drops: u64,
    /// Agent events (liveliness changes, run descriptions) dropped because the queue was full.
    pub queue_event_drops: u64,
    /// Payloads refused as malformed: they did not decode, named another robot than their key,
    /// or could not be their run's (a sample index beyond its length, or beyond 2^62).
    pub malformed: u64,
    /// The most messages ever waiting in the queue at a flush (how far behind the recorder was).
    pub max_queue_depth: u64,
    /// Size of the file written, bytes.
    pub file_bytes: Option<u64>,
    /// Wall time recorded, s.
    pub wall_time_s: f64,
}

/// The dashboard's own line below the accounting: queue drops (samples, and agent events when
/// any), malformed payloads, queue depth, and the bytes written when known.
pub(super) fn dashboard_line(
    queue_drops: u64,
    queue_event_drops: u64,
    malformed: u64,
    max_queue_depth: u64,
    file_bytes: Option<u64>,
) -> String {
    let events = if queue_event_drops > 0 {
        format!(" and {queue_event_drops} agent events (liveliness, run descriptions)")
    } else {
        String::new()
    };
    format!(
        "dashboard: {queue_drops} samples{events} dropped (queue full), {malformed} malformed payloads, at most {max_queue_depth} messages queued{}\n",
        file_bytes.map_or_else(String::new, |b| format!(", {b} bytes written"))
    )
}

/// The accounting as text (what the dashboard prints at the end).
pub fn report_text(r: &DashboardReport) -> String {
    let line = dashboard_line(
        r.queue_drops,
        r.queue_event_drops,
        r.malformed,
        r.max_queue_depth,
        r.file_bytes,
    );
    accounting_text(&r.accounting, &line)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn the_dashboard_line_says_bytes_only_when_known() {
        assert_eq!(
            dashboard_line(1, 0, 2, 3, None),
            "dashboard: 1 samples dropped (queue full), 2 malformed payloads, at most 3 messages queued\n"
        );
        assert_eq!(
            dashboard_line(1, 4, 2, 3, None),
            "dashboard: 1 samples and 4 agent events (liveliness, run descriptions) dropped (queue full), 2 malformed payloads, at most 3 messages queued\n"
        );
        let r = DashboardReport { file_bytes: Some(10), ..DashboardReport::default() };
        assert_eq!(
            report_text(&r),
            "dashboard: 0 samples dropped (queue full), 0 malformed payloads, at most 0 messages queued, 10 bytes written\n"
        );
    }
}
