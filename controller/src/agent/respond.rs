//! The receive path: check a state, step the law, answer with a command and telemetry.

use std::time::Instant;

use slidewire_plant::integrator::JointState;
use slidewire_protocol::inject::LinkEmulator;
use slidewire_protocol::plausible::check_state;
use slidewire_protocol::session::{TelemetryQueue, now_unix_ns};
use slidewire_protocol::{Command, ControllerTelemetry, StateSample, decode, encode, encode_into};
use tracing::{debug, warn};
use zenoh::Wait as _;

use crate::laws::{ControlOutput, Controller};
use crate::reference::Reference;

/// Everything the receive path needs, behind one lock (uncontended: one state at a time).
pub(super) struct Responder {
    pub(super) robot: String,
    pub(super) law: Box<dyn Controller>,
    pub(super) reference: Reference,
    pub(super) dt_s: f64,
    pub(super) telemetry: bool,
    pub(super) cmd_pub: zenoh::pubsub::Publisher<'static>,
    pub(super) telemetry_pub: TelemetryQueue,
    pub(super) buf: Vec<u8>,
    /// Lockstep delay line of states (in samples), if any.
    pub(super) lockstep_line: Option<LinkEmulator<StateSample>>,
    pub(super) last_output: Option<ControlOutput>,
    pub(super) steps: u64,
    pub(super) rejected: u64,
    pub(super) sent: u64,
}

/// A computed command, before it is sent.
pub(super) struct Outgoing {
    pub(super) cmd: Command,
    pub(super) telemetry: Option<ControllerTelemetry>,
}

impl Responder {
    /// Steps the law with `state`, returning the command and telemetry.
    pub(super) fn compute(
        &mut self,
        state: &StateSample,
        answers: &StateSample,
        recv_ns: u64,
    ) -> Outgoing {
        let started = Instant::now();
        let x = JointState { q: state.q_rad.into(), qdot: state.qdot_rad_s.into() };
        let r = self.reference.sample(state.t_s);
        let out = self.law.step(&x, &r, self.dt_s);
        let compute_ns = u64::try_from(started.elapsed().as_nanos()).unwrap_or(u64::MAX);
        self.steps += 1;
        self.last_output = Some(out);
        let telemetry = self.telemetry.then(|| ControllerTelemetry {
            robot: self.robot.clone(),
            k: state.k,
            t_s: state.t_s,
            q_ref_rad: r.q.into(),
            qdot_ref_rad_s: r.qdot.into(),
            e_rad: out.e.into(),
            edot_rad_s: out.edot.into(),
            s: out.s.into(),
            eta: out.eta,
            b_hat: out.b_hat,
            zeta: out.zeta.map(Into::into),
            tau_sa_nm: out.tau_sa_nm.into(),
            delta_u_nm: out.delta_u_nm.map(Into::into),
            tau_cmd_nm: out.tau_nm.into(),
            compute_time_ns: compute_ns,
        });
        Outgoing {
            cmd: self.answer(answers, Some(state.k), Some(out.tau_nm.into()), recv_ns),
            telemetry,
        }
    }

    pub(super) fn answer(
        &self,
        answers: &StateSample,
        from_k: Option<u64>,
        torque: Option<[f64; 2]>,
        recv_ns: u64,
    ) -> Command {
        Command {
            robot: self.robot.clone(),
            k: answers.k,
            computed_from_k: from_k.unwrap_or(answers.k),
            torque_nm: torque,
            state_send_time_ns: answers.send_time_ns,
            recv_time_ns: recv_ns,
            send_time_ns: 0,
        }
    }

    pub(super) fn send(&mut self, mut out: Outgoing) {
        if out.cmd.send_time_ns == 0 {
            out.cmd.send_time_ns = now_unix_ns();
        }
        if encode_into(&out.cmd, &mut self.buf).is_ok() {
            match self.cmd_pub.put(self.buf.as_slice()).wait() {
                Ok(()) => self.sent += 1,
                Err(e) => warn!("command publish failed: {e}"),
            }
        }
        // Published by the telemetry thread: never in front of the next command.
        if let Some(t) = out.telemetry
            && let Ok(bytes) = encode(&t)
        {
            self.telemetry_pub.send(bytes);
        }
    }

    /// Decodes and checks a state sample.
    pub(super) fn accept(&mut self, bytes: &[u8]) -> Option<StateSample> {
        match decode::<StateSample>(bytes) {
            Ok(s) => match check_state(&s, &self.robot, self.dt_s) {
                Ok(()) => Some(s),
                Err(e) => {
                    // Never reaches the law: its adaptive memory would keep the damage.
                    self.rejected += 1;
                    debug!(k = s.k, "rejected implausible state: {e}");
                    None
                }
            },
            Err(e) => {
                self.rejected += 1;
                debug!("rejected state: {e}");
                None
            }
        }
    }

    /// The whole receive path without real-time injection.
    pub(super) fn on_state(&mut self, bytes: &[u8], recv_ns: u64) {
        let Some(state) = self.accept(bytes) else { return };
        let out = match self.lockstep_line.as_mut() {
            None => self.compute(&state, &state, recv_ns),
            Some(line) => {
                let _ = line.push(state.k, state.clone());
                let mut due = Vec::new();
                while let Some(old) = line.pop_due(state.k) {
                    due.push(old);
                }
                let mut last = None;
                for old in &due {
                    last = Some(self.compute(old, &state, recv_ns));
                }
                last.unwrap_or_else(|| Outgoing {
                    cmd: self.answer(&state, None, None, recv_ns),
                    telemetry: None,
                })
            }
        };
        self.send(out);
    }
}
