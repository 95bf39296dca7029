//! Which message field goes to which entity: the sampled messages (state, command, controller
//! and plant telemetry) → rows of the scalar entities, the arm poses and the stream accounting;
//! the run's end → an event and where the plant's streams end.
//! The entity table is in the [`recorder`](super) module documentation.

use slidewire_protocol::{
    Command, ControllerTelemetry, EndReason, PlantTelemetry, RunEnd, StateSample,
};

use super::{RecordError, Recorder, Stamp};

impl Recorder {
    /// A state sample: joint positions and velocities, and the arm's pose.
    pub fn state(&mut self, m: &StateSample, wall_ns: Option<u64>) -> Result<(), RecordError> {
        let at = Stamp { k: m.k, t_s: m.t_s, wall_ns };
        let log = self.robot(&m.robot)?;
        log.accounting.state.see(m.k);
        log.push("joints/q", &at, &m.q_rad);
        log.push("joints/qdot", &at, &m.qdot_rad_s);
        let links = log.links_m;
        log.arm.push(&at, m.q_rad, links);
        self.maybe_flush(&m.robot)
    }

    /// The plant's run ended (checked with [`check_end`](Self::check_end)): its streams end
    /// where it says, and the recording's events say how.
    pub fn run_end(&mut self, m: &RunEnd) -> Result<(), RecordError> {
        let log = self.robot(&m.robot)?;
        log.accounting.ended(m);
        let of = log.accounting.run_samples.map_or_else(String::new, |n| format!(" of {n}"));
        let (level, how) = match m.reason {
            EndReason::Completed => ("INFO", "completed"),
            EndReason::Interrupted => ("WARN", "interrupted"),
            EndReason::Failed => ("ERROR", "failed"),
        };
        let text = format!(
            "the plant's run {how} after {}{of} samples ({} states published)",
            m.samples, m.states
        );
        self.event(&m.robot, None, level, &text)
    }

    /// A command (counted; its torque is recorded from the plant's telemetry, which says what
    /// was actually applied when).
    pub fn command(&mut self, m: &Command) -> Result<(), RecordError> {
        self.robot(&m.robot)?.accounting.command.see(m.k);
        Ok(())
    }

    /// The controller's signals, the phase planes, and the reference pose (ghost).
    pub fn controller_telemetry(
        &mut self,
        m: &ControllerTelemetry,
        wall_ns: Option<u64>,
    ) -> Result<(), RecordError> {
        let at = Stamp { k: m.k, t_s: m.t_s, wall_ns };
        let log = self.robot(&m.robot)?;
        log.accounting.controller_telemetry.see(m.k);
        log.push("joints/q_ref", &at, &m.q_ref_rad);
        log.push("joints/qdot_ref", &at, &m.qdot_ref_rad_s);
        log.push("joints/e", &at, &m.e_rad);
        log.push("joints/edot", &at, &m.edot_rad_s);
        log.push("controller/s", &at, &m.s);
        log.push("controller/eta", &at, &[m.eta]);
        log.push("controller/compute_time_us", &at, &[m.compute_time_ns as f64 / 1e3]);
        if let Some(b) = m.b_hat {
            log.push("controller/b_hat", &at, &b);
        }
        if let Some(z) = m.zeta {
            log.push("controller/zeta", &at, &[z[0], z[1], z[0].hypot(z[1])]);
            log.push("controller/tau_sa", &at, &m.tau_sa_nm);
        }
        if let Some(du) = m.delta_u_nm {
            log.push("controller/delta_u", &at, &du);
        }
        // A law's own signals become entity paths: only checked names are recorded, and a
        // refusal is counted (and told once per robot in the events).
        let mut refused = None;
        match slidewire_protocol::plausible::check_signals(&m.signals) {
            Ok(()) => {
                for sig in &m.signals {
                    log.push_named(&format!("controller/signals/{}", sig.name), &at, &[sig.value]);
                }
            }
            Err(e) => {
                log.accounting.refused_signals += 1;
                if log.accounting.refused_signals == 1 {
                    refused = Some(format!("controller telemetry: signals not recorded: {e}"));
                }
            }
        }
        log.phase.push(&at, m.e_rad, m.edot_rad_s);
        let links = log.links_m;
        log.ghost.push(&at, m.q_ref_rad, links);
        let refusals = log.refusals.update(m);
        if let Some(text) = refused {
            self.event(&m.robot, Some(&at), "WARN", &text)?;
        }
        if let Some(e) = refusals {
            self.event(&m.robot, Some(&at), e.level, &e.text)?;
        }
        self.maybe_flush(&m.robot)
    }

    /// The plant's view of one period: torques, delays, counters; events on changes.
    pub fn plant_telemetry(
        &mut self,
        m: &PlantTelemetry,
        wall_ns: Option<u64>,
    ) -> Result<(), RecordError> {
        let at = Stamp { k: m.k, t_s: m.t_s, wall_ns };
        let log = self.robot(&m.robot)?;
        log.accounting.plant_telemetry.see(m.k);
        log.push("joints/tau_cmd", &at, &m.tau_cmd_nm);
        log.push("joints/tau_applied", &at, &m.tau_applied_nm);
        if let (Some(rtt), Some(up), Some(down)) = (m.rtt_us, m.one_way_state_us, m.one_way_cmd_us)
        {
            log.push("network/delay_us", &at, &[rtt, up, down]);
        }
        if let Some(offset) = m.clock_offset_us {
            log.push("network/clock_offset_us", &at, &[offset]);
        }
        if let Some(late) = m.period_lateness_us {
            log.push("plant/period_lateness_us", &at, &[late]);
        }
        let change = log.status.update(m);
        if let Some(row) = change.row {
            log.push("plant/status", &at, &row);
        }
        for e in change.events {
            self.event(&m.robot, Some(&at), e.level, &e.text)?;
        }
        self.maybe_flush(&m.robot)
    }
}
