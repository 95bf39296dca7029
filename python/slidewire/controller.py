"""A controller agent in Python: your law answers a real ``slidewire plant`` over Zenoh.

    python -m slidewire.controller --law mymodule:MyLaw --connect tcp/HOST:7447

``--law MODULE:NAME`` names a class (built with no arguments), a factory function or an object
with the ``step`` of :class:`slidewire.Law` (the same law ``slidewire.simulate`` runs). The
agent speaks protocol version 5 (protocol/PROTOCOL.md) with the package's own codec
(:mod:`slidewire.wire`) over ``eclipse-zenoh`` 1.10.2 (``pip install "./python[agent]"``), and
follows PROTOCOL.md's controller rules as the Rust ``slidewire controller`` does:

- it waits for the plant's run description (``…/info/plant``), builds the reference from the
  scenario it carries, answers ``…/info/controller`` and holds a liveliness token
  ``…/alive/controller/<id>`` (a random ``controller_id`` per process);
- every state is checked before the law sees it, in PROTOCOL.md's order: authentication (with
  ``--auth-key``), decoding, robot, run (a new run waits until the plant confirms it, and the
  law is then reset), plausibility, ``k`` within the run and not jumping ahead, possible motion,
  order (a republished state gets the same command again, a second source is refused);
- roles: the plant's ``bound_controller`` decides who is active; ``--standby`` follows the
  states with shadow commands and takes over when the plant releases the controller it
  followed, when that controller's token vanishes, or after ``--takeover-after`` states with
  nobody bound.

The plausibility checks, the reference, the key expressions, the key file and the loss counting
are the Rust cores' (``slidewire._core``): the Python agent computes exactly what the Rust one
does, and in lockstep a law run here equals ``slidewire.simulate`` of the same law to the bit
(python/tests/test_controller_agent.py). Not here: injected delay and loss (``--inject-*``: use
the plant's, or ``slidewire link``), a law's takeover of the active controller's memory (a
Python law keeps its own, as a Rust law that cannot ``adopt``), ``--wait`` policies (zenoh's
callback answers) and ``--wait-for-dashboard``.

:class:`Responder` is the receive path without I/O (bytes in, messages out), :class:`ControllerAgent`
wires it to Zenoh; both can be embedded in a program of your own.
"""

from __future__ import annotations

import argparse
import importlib
import json
import logging
import math
import os
import queue
import secrets
import struct
import sys
import threading
import time
from dataclasses import dataclass, field
from typing import Any, Callable, Optional

from . import _core, wire

__all__ = ["AgentError", "ControllerAgent", "Responder", "load_law", "main"]

log = logging.getLogger("slidewire.controller")

#: States of an unconfirmed run kept while the agent asks the plant about it (Rust: the same).
PENDING_STATES = 256
#: States a run may lose at once with no time between the arrivals around the gap: beyond it, and
#: beyond twice the periods between the arrivals, a jump ahead is refused (PROTOCOL.md).
LOSS_BURST = 64
#: The largest torque a plant accepts, N·m (``protocol::plausible::MAX_ABS_TORQUE_NM``).
MAX_ABS_TORQUE_NM = 1e6
#: The most signals of its own a law may record.
MAX_SIGNALS = 8
#: How often the main thread looks at the plant's liveliness and at runs to confirm (zenoh's
#: callback answers the states, as the Rust agent's default ``--wait callback`` does).
LIVELINESS_POLL_S = 0.02
#: How long to wait for the plant's command subscriber before answering anyway (Rust: the same).
COMMAND_SUBSCRIBER_WAIT_S = 5.0
#: A run the plant did not confirm is not asked about again for this long.
REFUSED_RUN_RETRY_S = 1.0


class AgentError(RuntimeError):
    """Why the agent could not serve the plant (what to fix is in the message)."""


def _throttled(count: int) -> bool:
    """The first, then every 1000 more (``protocol::throttle::Throttle``)."""
    return count == 1 or (count - 1) % 1000 == 0


def id_hex(i: int) -> str:
    """An id as PROTOCOL.md writes it: 16 lowercase hex digits."""
    return "%016x" % i


def fresh_id() -> int:
    """A random 64-bit id, never 0 (0 means nobody)."""
    while True:
        i = secrets.randbits(64)
        if i:
            return i


# --- the law -----------------------------------------------------------------------------------


def load_law(spec: str) -> Any:
    """The law ``MODULE:NAME`` names (``MODULE`` importable from the current directory too): a
    class is built with no arguments, a function called, an object with ``step`` used as it is."""
    module_name, sep, attr = spec.partition(":")
    if not sep or not module_name or not attr:
        raise AgentError("--law %r: give MODULE:NAME, e.g. mylaws:Pd" % spec)
    if "" not in sys.path and os.getcwd() not in sys.path:
        sys.path.insert(0, os.getcwd())
    try:
        module = importlib.import_module(module_name)
    except ImportError as e:
        raise AgentError("--law %s: cannot import %s: %s" % (spec, module_name, e)) from e
    try:
        obj = getattr(module, attr)
    except AttributeError:
        raise AgentError("--law %s: module %s has no %s" % (spec, module_name, attr)) from None
    if isinstance(obj, type) or (callable(obj) and not hasattr(obj, "step")):
        try:
            obj = obj()
        except Exception as e:
            raise AgentError("--law %s: building the law (%s()) raised %s: %s"
                             % (spec, attr, type(e).__name__, e)) from e
    if not callable(getattr(obj, "step", None)):
        raise AgentError(
            "--law %s: %r has no step(t, q, qdot, q_d, qd_dot, qd_ddot) method" % (spec, obj))
    return obj


class _Law:
    """A user's law as the agent steps it: ``step`` looked up once, its return checked (the
    shapes ``slidewire.simulate`` accepts)."""

    def __init__(self, law: Any):
        self.object = law
        self.name = str(getattr(law, "name", type(law).__name__.lower()))
        # The plant names its run (and its report's controller) by it, and believes only a
        # name it could be: one of our own would pass the law off as the paper's.
        if not _core.is_signal_name(self.name):
            raise AgentError("the law's name %r: give it a `name` of 1-32 letters, digits, `_` "
                             "or `-` (the plant names its run by it)" % self.name)
        if self.name in dict(_core.laws()):
            raise AgentError("the law's name %r is one of slidewire's own laws: give yours a "
                             "`name` of its own" % self.name)
        names = getattr(law, "signal_names", ())
        if isinstance(names, (str, bytes)):
            raise AgentError("%s.signal_names is %r: give a list of names, e.g. [%r]"
                             % (self.name, names, names))
        self.signal_names = [str(n) for n in names]
        if len(self.signal_names) > MAX_SIGNALS:
            raise AgentError("%s.signal_names has %d names: at most %d"
                             % (self.name, len(self.signal_names), MAX_SIGNALS))
        # They become entity paths of the recording: the dashboard refuses telemetry otherwise.
        bad = [n for n in self.signal_names if not _core.is_signal_name(n)]
        if bad or len(set(self.signal_names)) != len(self.signal_names):
            raise AgentError(
                "%s.signal_names %r: give at most %d distinct names of 1-32 letters, digits, "
                "`_` or `-`" % (self.name, bad or self.signal_names, MAX_SIGNALS))
        self.resets = callable(getattr(law, "reset", None))
        self._step = law.step

    def reset(self) -> None:
        if self.resets:
            self.object.reset()

    def step(self, t, q, qdot, q_d, qd_dot, qd_ddot):
        out = self._step(t, q, qdot, q_d, qd_dot, qd_ddot)
        try:
            if len(out) == 2 and not hasattr(out[0], "__len__"):
                tau, signals = (float(out[0]), float(out[1])), []
            else:
                (a, b), signals = out
                tau, signals = (float(a), float(b)), [float(v) for v in signals]
        except (TypeError, ValueError):
            raise TypeError(
                "%s.step returned %r: give the torque as two numbers (tau1, tau2), or "
                "((tau1, tau2), [signal, ...]) with one value per name of signal_names"
                % (self.name, out)) from None
        if len(signals) != len(self.signal_names):
            raise ValueError("%s.step returned %d signals, signal_names has %d names"
                             % (self.name, len(signals), len(self.signal_names)))
        return tau, signals


# --- the receive path --------------------------------------------------------------------------

ACTIVE, STANDBY = "active", "standby"


class Outgoing:
    """A message to publish: on ``key`` (``"cmd"`` or ``"controller_telemetry"``), its
    ``payload`` and the authentication tag to attach (``attachment``, ``None`` without a key).

    Telemetry is encoded when first read: the agent publishes the command first, so the
    command never waits for its telemetry's encoding (the Rust agent hands telemetry to a
    thread of its own for the same reason)."""

    __slots__ = ("key", "k", "_payload", "_make", "_seal")

    def __init__(self, key: str, payload: Optional[bytes] = None, *,
                 make: Optional[Callable[[], bytes]] = None,
                 seal: Optional[Callable[[bytes], Optional[bytes]]] = None,
                 k: Optional[int] = None):
        self.key, self._payload, self._make, self._seal = key, payload, make, seal
        # The sample it answers or describes: the report's last_*_k once it is published.
        self.k = k

    @property
    def payload(self) -> bytes:
        if self._payload is None:
            self._payload = self._make()
        return self._payload

    @property
    def attachment(self) -> Optional[bytes]:
        return None if self._seal is None else self._seal(self.payload)


@dataclass
class Counts:
    """What the receive path counted (the Rust agent's ``ControllerRunReport`` fields)."""

    steps: int = 0
    shadow_steps: int = 0
    states_repeated: int = 0
    takeovers: int = 0
    stand_downs: int = 0
    implausible_commands: int = 0
    states_jumping_ahead: int = 0
    states_impossible_motion: int = 0
    states_second_source: int = 0
    states_unauthenticated: int = 0
    runs: int = 1
    last_command_k: Optional[int] = None
    last_telemetry_k: Optional[int] = None
    states_received: int = 0
    states_rejected: int = 0
    commands_sent: int = 0
    telemetry_sent: int = 0
    # Telemetry not sent because a law's signal was not finite (the dashboard would refuse it).
    telemetry_suppressed: int = 0
    # Telemetry zenoh refused to publish (the Rust agent's telemetry `failed`).
    telemetry_failed: int = 0
    publish_failures: int = 0
    missed_before: int = field(default=0, repr=False)


class Responder:
    """The controller's receive path, without I/O: a state's bytes (and its attachment and
    arrival time) in, the command and telemetry to publish out. Mirrors the Rust agent's
    ``Responder`` (controller/src/agent/respond.rs) rule for rule; PROTOCOL.md states them.

    ``plan`` is the confirmed run (:class:`slidewire._core.RunPlan`); ``key`` the robot's 32-byte
    authentication key, if it has one; ``clock`` gives the send times (Unix ns)."""

    def __init__(self, law: Any, *, robot: str, controller_id: int, plan: Any,
                 keys: dict[str, str], standby: bool = False, takeover_after: int = 5,
                 key: Optional[bytes] = None, telemetry: bool = True,
                 clock: Callable[[], int] = time.time_ns):
        self.law = law if isinstance(law, _Law) else _Law(law)
        self.robot = robot
        self.controller_id = controller_id
        self.keys = keys
        self.key = key
        self.telemetry = telemetry
        self.clock = clock
        self.standby = standby
        self.takeover_after = max(1, takeover_after)
        self.role = STANDBY if standby else ACTIVE
        self.counts = Counts()
        self.pending: list[tuple[dict, int]] = []
        self.pending_run: Optional[int] = None
        self.last_output: Optional[tuple[float, float]] = None
        self._implausible_streak = 0
        self._begin(plan)

    # -- runs

    def _begin(self, plan: Any) -> None:
        self.plan = plan
        self.run_id = plan.run_id
        self.states = _core.Sequence()
        self.last_k: Optional[int] = None
        self.last_at: Optional[int] = None
        self.last_state: Optional[dict] = None
        self.last_cmd: Optional[dict] = None
        self.unbound_streak = 0
        self.followed = 0
        # A run starts from the law's initial memory.
        self.law.reset()

    def start_run(self, plan: Any) -> list[Outgoing]:
        """Starts the confirmed run ``plan`` with a fresh law and answers its waiting states.
        A standby that took over starts it active (standing by again would cost the restarted
        run its takeover wait on the safe torque)."""
        self.counts.missed_before += self.states.close()
        self.counts.runs += 1
        self.role = STANDBY if self.standby and self.role == STANDBY else ACTIVE
        self._begin(plan)
        waiting = self.pending if self.pending_run == plan.run_id else []
        if not waiting:
            self.counts.states_rejected += len(self.pending)  # of another run than this one
        self.pending, self.pending_run = [], None
        out: list[Outgoing] = []
        for state, recv_ns in waiting:
            out += self._on_decoded(state, recv_ns)
        return out

    def refuse_pending(self, run_id: int) -> None:
        """The plant does not confirm ``run_id``: its waiting states are refused."""
        if self.pending_run == run_id:
            self.counts.states_rejected += len(self.pending)
            self.pending, self.pending_run = [], None

    def run_complete(self) -> bool:
        """Whether the last state of the run was answered."""
        return self.last_k is not None and self.last_k + 1 >= self.plan.samples

    def states_missed(self) -> int:
        """States of every run so far that never arrived (a running total)."""
        return self.counts.missed_before + self.states.lost

    # -- states

    def _refuse(self, why: str) -> None:
        self.counts.states_rejected += 1
        log.debug("robot %s: rejected state: %s", self.robot, why)

    def _refuse_evidence(self, counter: str, k: int, why: str, what: str, cause: str) -> None:
        self._refuse("k = %d: %s" % (k, why))
        n = getattr(self.counts, counter) + 1
        setattr(self.counts, counter, n)
        if _throttled(n):
            log.warning("robot %s: refused %d state(s) so far %s: k = %d: %s (%s)",
                        self.robot, n, what, k, why, cause)

    def on_state(self, payload: bytes, attachment: Optional[bytes], recv_ns: int) -> list[Outgoing]:
        """The whole receive path of one sample of the state key."""
        self.counts.states_received += 1
        if len(payload) > wire.MAX_LOOP_MESSAGE_LEN:
            self._refuse("%d bytes, longer than any state" % len(payload))
            return []
        if self.key is not None and not wire.auth_verify(self.key, self.keys["state"], payload,
                                                         attachment):
            self._refuse("unauthenticated")
            self.counts.states_unauthenticated += 1
            if _throttled(self.counts.states_unauthenticated):
                log.warning("robot %s: refused %d unauthenticated state(s) so far (a sender "
                            "without this robot's key: a forger, or a plant started without "
                            "--auth-key)", self.robot, self.counts.states_unauthenticated)
            return []
        try:
            _, state = wire.decode(payload, expected="StateSample")
        except wire.DecodeError as e:
            self._refuse(str(e))
            return []
        return self._on_decoded(state, recv_ns)

    def _on_decoded(self, s: dict, recv_ns: int) -> list[Outgoing]:
        if s["robot"] != self.robot:
            self._refuse("for robot %r" % s["robot"])
            return []
        if s["run_id"] != self.run_id:
            if self.pending_run != s["run_id"]:
                # States of an earlier unconfirmed run are refused, not forgotten.
                self.counts.states_rejected += len(self.pending)
                self.pending, self.pending_run = [], s["run_id"]
                log.info("robot %s: states of a new run %s: asking the plant", self.robot,
                         id_hex(s["run_id"]))
            if len(self.pending) < PENDING_STATES:
                self.pending.append((s, recv_ns))
            else:
                self._refuse("of the unconfirmed run %s" % id_hex(s["run_id"]))
            return []
        k = s["k"]
        why = _core.check_state(self.robot, self.plan.period_s, run_id=s["run_id"], k=k,
                                t_s=s["t_s"], q=s["q_rad"], qdot=s["qdot_rad_s"],
                                tau_prev=s["tau_applied_prev_nm"])
        if why is not None:
            self._refuse("k = %d: %s" % (k, why))
            return []
        why = self._jump(k, recv_ns)
        if why is not None:
            self._refuse_evidence("states_jumping_ahead", k, why, "that jump ahead of the run",
                                  "a forged state, or a second plant for this robot")
            return []
        last = self.last_state
        if last is not None and k > last["k"]:
            why = _core.check_motion(last["q_rad"], last["qdot_rad_s"], s["q_rad"],
                                     s["qdot_rad_s"], (k - last["k"]) * self.plan.period_s)
            if why is not None:
                self._refuse_evidence(
                    "states_impossible_motion", k, "%s (since k = %d)" % (why, last["k"]),
                    "whose motion since the last state is physically impossible",
                    "a forged state, or a plant whose states are not one arm's")
                return []
        if last is not None and k == last["k"] and not _same_motion(last, s):
            self._refuse_evidence(
                "states_second_source", k, "another state than the one already received for "
                "this k", "that differ from the state already received for the same k",
                "a second source of states for this run: a forger, or a second plant with its "
                "run id")
            return []
        self.states.see(k)
        if self.last_k is not None and k < self.last_k:
            self._refuse("k = %d after k = %d" % (k, self.last_k))
            return []
        if self.last_k is not None and k == self.last_k:
            # The plant published it again: the same command again, the law not stepped twice.
            self.counts.states_repeated += 1
            out = self._decide_role(s)
            return out + self._resend_last(s, recv_ns)
        self.last_k, self.last_at, self.last_state = k, recv_ns, s
        out = self._decide_role(s)
        return out + self._compute(s, recv_ns)

    def _jump(self, k: int, recv_ns: int) -> Optional[str]:
        if k >= self.plan.samples:
            return "beyond the run's %d samples" % self.plan.samples
        if self.last_k is not None and self.last_at is not None and k > self.last_k:
            elapsed_s = max(0, recv_ns - self.last_at) * 1e-9
            explained = LOSS_BURST + 2.0 * elapsed_s / self.plan.period_s
            jump = k - self.last_k
            if jump > explained:
                return ("%d samples after k = %d, %.1f ms later (loss explains %.0f at most)"
                        % (jump, self.last_k, elapsed_s * 1e3, explained))
        return None

    # -- the law, and what goes out

    def _compute(self, s: dict, recv_ns: int) -> list[Outgoing]:
        started = time.perf_counter_ns()
        q, qdot = tuple(s["q_rad"]), tuple(s["qdot_rad_s"])
        q_d, qd_dot, qd_ddot = self.plan.reference(s["t_s"])
        tau, signals = self.law.step(s["t_s"], q, qdot, q_d, qd_dot, qd_ddot)
        compute_ns = time.perf_counter_ns() - started
        self.counts.steps += 1
        self.last_output = tau
        self._check_output(s["k"], tau)
        cmd = self._command(s, tau, recv_ns)
        self.last_cmd = cmd
        if self.role == STANDBY:
            self.counts.shadow_steps += 1
            return []
        out = [self._send(cmd)]
        if self.telemetry and all(map(math.isfinite, signals)):
            e = (q[0] - q_d[0], q[1] - q_d[1])
            edot = (qdot[0] - qd_dot[0], qdot[1] - qd_dot[1])
            t = {
                "robot": self.robot, "run_id": s["run_id"], "controller_id": self.controller_id,
                "k": s["k"], "t_s": s["t_s"], "q_ref_rad": list(q_d),
                "qdot_ref_rad_s": list(qd_dot), "e_rad": list(e), "edot_rad_s": list(edot),
                # A Python law has no sliding variable of ours: `s` records e (as simulate does).
                "s": list(e), "eta": 0.0, "b_hat": None, "zeta": None, "tau_sa_nm": [0.0, 0.0],
                "delta_u_nm": None, "tau_cmd_nm": list(tau), "compute_time_ns": compute_ns,
                "states_missed": self.states_missed(),
                "states_rejected": self.counts.states_rejected, "state_queue_drops": 0,
                "signals": [{"name": n, "value": v}
                            for n, v in zip(self.law.signal_names, signals)],
            }
            out.append(Outgoing(
                "controller_telemetry", make=lambda: wire.encode("ControllerTelemetry", t),
                seal=lambda p: self._tag("controller_telemetry", p), k=s["k"]))
        elif self.telemetry:
            # A non-finite signal: the dashboard would refuse the whole message.
            self.counts.telemetry_suppressed += 1
        return out

    def _command(self, answers: dict, tau, recv_ns: int) -> dict:
        return {
            "robot": self.robot, "run_id": answers["run_id"],
            "controller_id": self.controller_id, "k": answers["k"],
            "computed_from_k": answers["k"], "torque_nm": list(tau),
            "state_send_time_ns": answers["send_time_ns"], "recv_time_ns": recv_ns,
            "send_time_ns": 0,
        }

    def _tag(self, key: str, payload: bytes) -> Optional[bytes]:
        return None if self.key is None else wire.auth_tag(self.key, self.keys[key], payload)

    def _send(self, cmd: dict) -> Outgoing:
        cmd["send_time_ns"] = self.clock()
        payload = wire.encode("Command", cmd)
        return Outgoing("cmd", payload, seal=lambda p: self._tag("cmd", p), k=cmd["k"])

    def _resend_last(self, again: Optional[dict], recv_ns: int = 0) -> list[Outgoing]:
        """The command of the last state again, if active. ``again``: the state republished (the
        round trip measured is then this exchange's)."""
        if self.role != ACTIVE or self.last_cmd is None:
            return []
        cmd = dict(self.last_cmd)
        if again is not None:
            cmd["state_send_time_ns"], cmd["recv_time_ns"] = again["send_time_ns"], recv_ns
        self.last_cmd = cmd
        return [self._send(cmd)]

    def _check_output(self, k: int, tau) -> None:
        plausible = all(math.isfinite(v) and abs(v) <= MAX_ABS_TORQUE_NM for v in tau)
        if plausible:
            if self._implausible_streak:
                log.info("robot %s: k = %d: the law's torques are plausible again after %d "
                         "implausible one(s)", self.robot, k, self._implausible_streak)
                self._implausible_streak = 0
            return
        self.counts.implausible_commands += 1
        self._implausible_streak += 1
        n = self.counts.implausible_commands
        if self._implausible_streak == 1 or n % 1000 == 0:
            log.warning("robot %s: k = %d: the law computed the torque [%g, %g] N·m, beyond the "
                        "plausible ±%g: the plant refuses it (%d so far; forged states, or a "
                        "diverged law)", self.robot, k, tau[0], tau[1], MAX_ABS_TORQUE_NM, n)

    # -- roles

    def _decide_role(self, s: dict) -> list[Outgoing]:
        bound = s["bound_controller"]
        if bound == self.controller_id:
            self.unbound_streak = 0
            self.role = ACTIVE
        elif bound != 0:
            self.unbound_streak = 0
            self.followed = bound
            if self.role == ACTIVE:
                self.role = STANDBY
                self.counts.stand_downs += 1
                log.warning("robot %s: k = %d: the plant is bound to controller %s: standing by "
                            "(shadow commands, nothing published)", self.robot, s["k"],
                            id_hex(bound))
        else:
            self.unbound_streak += 1
            released = self.followed != 0
            patient = self.standby and self.unbound_streak < self.takeover_after
            if self.role == STANDBY and (released or not patient):
                why = ("the plant released controller %s" % id_hex(self.followed) if released
                       else "no controller bound for %d states" % self.unbound_streak)
                self.followed = 0
                self._take_over(s["k"], why)
        return []

    def _take_over(self, k: int, why: str) -> None:
        self.role = ACTIVE
        self.counts.takeovers += 1
        log.warning("robot %s: k = %d: taking over (%s): publishing commands", self.robot, k, why)

    def bound_controller_left(self, controller_id: int) -> list[Outgoing]:
        """The controller the plant was bound to lost its liveliness token: a standby takes over
        at once, answering the last state with the command it already computed for it."""
        if self.role == STANDBY and controller_id == self.followed:
            self.followed = 0
            self._take_over(self.last_k or 0, "controller %s left" % id_hex(controller_id))
            return self._resend_last(None)
        return []

    def report(self) -> dict:
        """The run's counts, named as the Rust agent's report names them."""
        c = self.counts
        return {
            "controller_id": id_hex(self.controller_id), "law": self.law.name,
            "steps": c.steps, "shadow_steps": c.shadow_steps,
            "states_missed": self.states_missed(), "states_repeated": c.states_repeated,
            "takeovers": c.takeovers, "stand_downs": c.stand_downs,
            "implausible_commands": c.implausible_commands,
            "states_jumping_ahead": c.states_jumping_ahead,
            "states_impossible_motion": c.states_impossible_motion,
            "states_second_source": c.states_second_source,
            "states_unauthenticated": c.states_unauthenticated, "runs": c.runs,
            "last_command_k": c.last_command_k, "last_telemetry_k": c.last_telemetry_k,
            "states_received": c.states_received, "states_rejected": c.states_rejected,
            "commands_sent": c.commands_sent, "telemetry_sent": c.telemetry_sent,
            "telemetry_suppressed": c.telemetry_suppressed,
            "telemetry_failed": c.telemetry_failed, "publish_failures": c.publish_failures,
            "role": self.role,
        }


def _same_motion(a: dict, b: dict) -> bool:
    """The same state to the bit (a republish: its send time and binding may differ)."""

    def bits(s):
        return struct.pack("<7d", s["t_s"], *s["q_rad"], *s["qdot_rad_s"],
                           *s["tau_applied_prev_nm"])

    return a["k"] == b["k"] and bits(a) == bits(b)


# --- the agent: the receive path on Zenoh ------------------------------------------------------


def _import_zenoh():
    try:
        import zenoh
    except ImportError:
        raise AgentError(
            "the Python controller agent needs eclipse-zenoh 1.10.2: pip install "
            "'eclipse-zenoh==1.10.2' (or install the package with its extra: pip install "
            "'./python[agent]')") from None
    return zenoh


class ControllerAgent:
    """A controller agent: ``run()`` serves the plant of ``robot`` until its run ends (or, with
    ``stay``, until ``stop`` is set), and returns the counts of :meth:`Responder.report`.

    Session options are the Rust agents' (``--connect``, ``--listen``, ``--mode``,
    ``--zenoh-config``; multicast scouting off; without a configuration file, an agent listens
    only where it is told to)."""

    def __init__(self, law: Any, *, robot: str = "arm1", prefix: str = "slidewire",
                 connect: tuple[str, ...] = (), listen: tuple[str, ...] = (),
                 mode: Optional[str] = None, zenoh_config: Optional[str] = None,
                 auth_key: Optional[str] = None, standby: bool = False, takeover_after: int = 5,
                 wait_for_plant_s: float = 30.0, stay: bool = False, plant_grace_s: float = 30.0,
                 telemetry: bool = True):
        self.law = _Law(law)
        self.robot, self.prefix = robot, prefix
        self.connect, self.listen, self.mode = list(connect), list(listen), mode
        self.zenoh_config = zenoh_config
        self.key = None if auth_key is None else _core.load_auth_key(auth_key)
        self.standby, self.takeover_after = standby, takeover_after
        self.wait_for_plant_s, self.stay, self.plant_grace_s = wait_for_plant_s, stay, plant_grace_s
        self.telemetry = telemetry
        self.controller_id = fresh_id()
        try:
            self.keys = dict(_core.keys(prefix, robot, self.controller_id))
        except ValueError as e:
            raise AgentError(str(e)) from None
        self.stop = threading.Event()
        # A signal (Ctrl-C) ended the run: its counts are still logged and returned.
        self.interrupted = False
        self._failure: Optional[BaseException] = None
        self._lock = threading.Lock()
        self.responder: Optional[Responder] = None

    def _config(self, zenoh):
        conf = zenoh.Config.from_file(self.zenoh_config) if self.zenoh_config else zenoh.Config()
        try:
            if self.mode:
                conf.insert_json5("mode", '"%s"' % self.mode)
            if self.listen:
                conf.insert_json5("listen/endpoints", _json_list(self.listen))
            elif not self.zenoh_config:
                conf.insert_json5("listen/endpoints", "[]")
            if self.connect:
                conf.insert_json5("connect/endpoints", _json_list(self.connect))
            conf.insert_json5("scouting/multicast/enabled", "false")
        except Exception as e:  # zenoh raises its own ZError
            raise AgentError("zenoh configuration: %s" % e) from None
        return conf

    def _publish(self, out: list[Outgoing]) -> None:
        """Publishes ``out`` in order; a failed publish is warned of (the first, then every
        1000th) and counted, and the run goes on (as the Rust agent's)."""
        counts = self.responder.counts
        for o in out:
            command = o.key == "cmd"
            try:
                payload = o.payload
                (self._cmd_pub if command else self._telemetry_pub).put(
                    payload, attachment=o.attachment)
            except Exception as e:  # zenoh's ZError, or an encoding refusal of the telemetry
                if command:
                    counts.publish_failures += 1
                    if _throttled(counts.publish_failures):
                        log.warning("robot %s: %d command publish(es) failed so far: %s",
                                    self.robot, counts.publish_failures, e)
                else:
                    counts.telemetry_failed += 1
                continue
            # As the Rust agent's: the last sample of each stream that went out.
            if command:
                counts.commands_sent += 1
                counts.last_command_k = o.k
            else:
                counts.telemetry_sent += 1
                counts.last_telemetry_k = o.k

    def _fetch_plan(self, session) -> Optional[Any]:
        """The plant's run description, checked (and authenticated, with a key); ``None``
        when no plausible one answered."""
        # Every queryable, no consolidation: a forger's reply must not hide the plant's.
        for reply in session.get(self.keys["info_plant"], target=self._zenoh.QueryTarget.ALL,
                                 consolidation=self._zenoh.ConsolidationMode.NONE, timeout=0.5):
            sample = reply.ok
            if sample is None:
                continue
            payload = sample.payload.to_bytes()
            tag = None if sample.attachment is None else sample.attachment.to_bytes()
            if self.key is not None and not wire.auth_verify(self.key, self.keys["info_plant"],
                                                             payload, tag):
                log.warning("robot %s: ignoring an unauthenticated plant run description",
                            self.robot)
                continue
            try:
                return _core.RunPlan(payload, self.robot)
            except _core.UnservableScenario as e:
                raise AgentError("robot %s: the law %s cannot serve the plant's run: %s"
                                 % (self.robot, self.law.name, e)) from None
            except ValueError as e:
                log.warning("robot %s: ignoring the plant's run description: %s", self.robot, e)
        return None

    def run(self) -> dict:
        zenoh = self._zenoh = _import_zenoh()
        try:
            session = zenoh.open(self._config(zenoh))
        except Exception as e:
            raise AgentError("cannot open a zenoh session: %s" % e) from None
        try:
            return self._serve(zenoh, session)
        finally:
            session.close()

    def _serve(self, zenoh, session) -> dict:
        keys = self.keys
        started_ns = time.time_ns()
        info = wire.encode("RunInfo", {
            "protocol_version": wire.PROTOCOL_VERSION, "robot": self.robot,
            "agent": "Controller", "run_id": 0, "instance_id": self.controller_id,
            "scenario": None, "controller": self.law.name,
            "parameters_toml": str(getattr(self.law.object, "parameters_toml", "")),
            "started_time_ns": started_ns,
            "software_version": "slidewire-python " + _core.__version__,
        })
        info_tag = None if self.key is None else wire.auth_tag(self.key, keys["info_controller"],
                                                              info)

        def answer(query):
            query.reply(keys["info_controller"], info, attachment=info_tag)

        _info = session.declare_queryable(keys["info_controller"], answer)
        deadline = time.monotonic() + self.wait_for_plant_s
        plan = None
        while plan is None and not self.stop.is_set():
            plan = self._fetch_plan(session)
            if plan is None:
                if time.monotonic() >= deadline:
                    raise AgentError(
                        "no plant of robot %s answered %s within %.0f s: start `slidewire plant`, "
                        "or check --robot, --prefix and --connect" % (self.robot, keys["info_plant"],
                                                                      self.wait_for_plant_s))
                time.sleep(0.05)
        if plan is None:
            return {}
        if not self.law.resets:
            log.warning("robot %s: the law %s has no reset(): a new run of the plant starts it "
                        "with the memory of the last one", self.robot, self.law.name)
        log.info("robot %s: controller %s (%s, id %s) serving run %s: %s, T = %g s, limit %s",
                 self.robot, self.law.name, STANDBY if self.standby else "primary",
                 id_hex(self.controller_id), id_hex(plan.run_id), plan.mode, plan.period_s,
                 plan.torque_limit_nm)
        self._cmd_pub = session.declare_publisher(
            keys["cmd"], congestion_control=zenoh.CongestionControl.DROP,
            priority=zenoh.Priority.REAL_TIME, express=True)
        self._telemetry_pub = session.declare_publisher(
            keys["controller_telemetry"], congestion_control=zenoh.CongestionControl.DROP)
        # The plant's command subscriber should hear the first command: wait for it a little.
        matched_by = time.monotonic() + COMMAND_SUBSCRIBER_WAIT_S
        while not _matching(self._cmd_pub) and not self.stop.is_set():
            if time.monotonic() >= matched_by:
                log.warning("robot %s: nobody subscribes to %s yet: answering anyway",
                            self.robot, keys["cmd"])
                break
            time.sleep(0.005)
        self.responder = Responder(
            self.law, robot=self.robot, controller_id=self.controller_id, plan=plan, keys=keys,
            standby=self.standby, takeover_after=self.takeover_after, key=self.key,
            telemetry=self.telemetry)

        def guarded(work):
            if self._failure is not None:
                return
            try:
                with self._lock:
                    out = work()
                    self._publish([o for o in out if o.key == "cmd"])
                # Telemetry after the lock: the next state never waits for it.
                self._publish([o for o in out if o.key != "cmd"])
            except BaseException as e:  # the law's own error ends the run, raised from run()
                self._failure = e
                self.stop.set()

        def on_state(sample):
            recv_ns = time.time_ns()
            payload = sample.payload.to_bytes()
            tag = None if sample.attachment is None else sample.attachment.to_bytes()
            guarded(lambda: self.responder.on_state(payload, tag, recv_ns))

        def on_controller(sample):
            if sample.kind == zenoh.SampleKind.DELETE:
                other = _core.controller_id_of(str(sample.key_expr))
                if other is not None and other != self.controller_id:
                    guarded(lambda: self.responder.bound_controller_left(other))

        events: queue.Queue = queue.Queue()
        # zenoh-python runs the callback on a Python thread of its own (answering on zenoh's
        # receive thread instead, `indirect=False`, measured no faster: docs/python.md).
        _states = session.declare_subscriber(keys["state"], on_state)
        _controllers = session.liveliness().declare_subscriber(keys["alive_controllers"],
                                                               on_controller)
        # Alive means ready: the state subscription is declared before the token.
        _token = session.liveliness().declare_token(keys["alive_controller"])
        _plant = session.liveliness().declare_subscriber(
            keys["alive_plant"], lambda s: events.put(s.kind == zenoh.SampleKind.PUT),
            history=True)
        log.info("robot %s: controller answering", self.robot)
        try:
            self._watch(session, events)
        except KeyboardInterrupt:
            self.stop.set()
            self.interrupted = True
            log.info("robot %s: interrupted", self.robot)
        _states.undeclare()
        with self._lock:
            self.responder.states.close()
            report = self.responder.report()
        if self._failure is not None:
            raise self._failure
        log.info("robot %s: controller done: %d steps, %d commands sent, %d states rejected, "
                 "%d missed", self.robot, report["steps"], report["commands_sent"],
                 report["states_rejected"], report["states_missed"])
        return report

    def _watch(self, session, events: queue.Queue) -> None:
        """Until the run should end: the plant's comings and goings, and new runs to confirm."""
        plant_seen, left_at = False, None
        refused: Optional[tuple[int, float]] = None
        while not self.stop.is_set():
            try:
                alive = events.get(timeout=LIVELINESS_POLL_S)
            except queue.Empty:
                alive = None
            if alive is True:
                plant_seen = True
                if left_at is not None:
                    log.info("robot %s: the plant is back", self.robot)
                    left_at = None
                refused = self._follow_plant(session, None, refused)
            elif alive is False:
                with self._lock:
                    complete = self.responder.run_complete()
                if self.stay or not plant_seen:
                    log.info("robot %s: the plant left", self.robot)
                elif complete:
                    log.info("robot %s: the plant left at the end of its run", self.robot)
                    return
                else:
                    log.warning("robot %s: the plant left mid-run: waiting up to %g s for it to "
                                "come back", self.robot, self.plant_grace_s)
                    left_at = time.monotonic()
            if left_at is not None and time.monotonic() - left_at >= self.plant_grace_s:
                log.warning("robot %s: the plant did not come back within %g s: ending",
                            self.robot, self.plant_grace_s)
                return
            with self._lock:
                pending = self.responder.pending_run
            if pending is not None:
                refused = self._follow_plant(session, pending, refused)

    def _follow_plant(self, session, expected: Optional[int], refused):
        """Asks the plant for its run; starts it if it is new (and, with ``expected``, only if it
        is that one: otherwise the states claiming it are refused)."""
        if expected is not None and refused is not None and refused[0] == expected \
                and time.monotonic() - refused[1] < REFUSED_RUN_RETRY_S:
            with self._lock:
                self.responder.refuse_pending(expected)
            return refused
        plan = self._fetch_plan(session)
        with self._lock:
            current = self.responder.run_id
        why = None
        if plan is not None and plan.run_id == current:
            if expected is not None:
                why = "the plant says its run is still the current one"
        elif plan is not None and expected is not None and plan.run_id != expected:
            why = "the plant's run is %s" % id_hex(plan.run_id)
        elif plan is not None:
            log.info("robot %s: new run %s: scenario re-read, law reset to its initial state",
                     self.robot, id_hex(plan.run_id))
            try:
                with self._lock:
                    self._publish(self.responder.start_run(plan))
            except Exception as e:  # the law's, replaying the new run's waiting states
                self._failure = e
                self.stop.set()
        elif expected is not None:
            why = "no plant run description answered"
        if why is not None:
            log.warning("robot %s: refusing states of run %s: %s (forged, or a plant that is "
                        "gone)", self.robot, id_hex(expected), why)
            with self._lock:
                self.responder.refuse_pending(expected)
            return (expected, time.monotonic())
        return refused


def _matching(publisher) -> bool:
    """Whether a subscriber matches ``publisher`` (a ``MatchingStatus`` or a bool, by version)."""
    status = publisher.matching_status
    return bool(getattr(status, "matching", status))


def _json_list(items) -> str:
    return json.dumps(list(items))


# --- the command line --------------------------------------------------------------------------


def _states_arg(text: str) -> int:
    n = int(text)
    if not 1 <= n <= 100_000:
        raise argparse.ArgumentTypeError("%d: give 1 to 100000 states" % n)
    return n


def _parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="python -m slidewire.controller",
        description="A controller agent whose law is Python: answers a `slidewire plant`'s states "
                    "with torques over Zenoh (protocol version 5, PROTOCOL.md).",
        epilog="Example: python -m slidewire.controller --law mylaws:Pd --connect "
               "tcp/127.0.0.1:7447 (with `slidewire plant --listen tcp/127.0.0.1:7447`).")
    p.add_argument("--law", required=True, metavar="MODULE:NAME",
                   help="the law: a class (built with no arguments), a factory or an object with "
                        "step(t, q, qdot, q_d, qd_dot, qd_ddot), as slidewire.simulate takes it")
    p.add_argument("--robot", default="arm1", help="robot id (one key chunk; default arm1)")
    p.add_argument("--prefix", default="slidewire", help="key-expression prefix")
    p.add_argument("--connect", action="append", default=[], metavar="ENDPOINT",
                   help="endpoint to connect to, e.g. tcp/192.168.1.10:7447 (repeatable)")
    p.add_argument("--listen", action="append", default=[], metavar="ENDPOINT",
                   help="endpoint to listen on (repeatable)")
    p.add_argument("--mode", choices=["peer", "client"], help="session mode (zenoh's default: peer)")
    p.add_argument("--zenoh-config", metavar="FILE",
                   help="a zenoh JSON5 configuration file (TLS, user and password of a secure "
                        "deployment); the flags above override it")
    p.add_argument("--auth-key", metavar="FILE",
                   help="the robot's authentication key (64 hex digits, a file only its owner may "
                        "read): states without its tag are refused, and what this agent "
                        "publishes carries it")
    p.add_argument("--standby", action="store_true",
                   help="hot standby: shadow commands, publish nothing until the active "
                        "controller is gone, then take over")
    p.add_argument("--takeover-after", type=_states_arg, default=5, metavar="STATES",
                   help="standby started alone: take over after this many states with nobody "
                        "bound (default 5)")
    p.add_argument("--wait-for-plant", type=float, default=30.0, metavar="SECONDS",
                   help="how long to wait for the plant (default 30)")
    p.add_argument("--stay", action="store_true",
                   help="keep running when the plant leaves (serve its next run, law reset)")
    p.add_argument("--plant-grace", type=float, default=30.0, metavar="SECONDS",
                   help="without --stay: how long a plant that left mid-run may take to come "
                        "back (default 30)")
    p.add_argument("--no-telemetry", action="store_true",
                   help="publish no controller telemetry (the dashboard then has no e, s, τ of "
                        "the controller)")
    p.add_argument("-v", "--verbose", action="count", default=0,
                   help="more log (-v: debug, which names every refused state)")
    return p


def main(argv: Optional[list[str]] = None) -> int:
    args = _parser().parse_args(argv)
    level = logging.DEBUG if args.verbose else logging.INFO
    logging.basicConfig(level=level, format="%(asctime)s %(levelname)s %(name)s: %(message)s")
    try:
        agent = ControllerAgent(
            load_law(args.law), robot=args.robot, prefix=args.prefix,
            connect=tuple(args.connect), listen=tuple(args.listen), mode=args.mode,
            zenoh_config=args.zenoh_config, auth_key=args.auth_key, standby=args.standby,
            takeover_after=args.takeover_after, wait_for_plant_s=args.wait_for_plant,
            stay=args.stay, plant_grace_s=args.plant_grace, telemetry=not args.no_telemetry)
        try:
            agent.run()
        except KeyboardInterrupt:
            agent.stop.set()
            log.info("interrupted")
            return 130
        except Exception as e:
            if e is not agent._failure:
                raise
            # The law's own error: its traceback is what the user needs.
            log.error("the law %s raised %s; the controller stopped", agent.law.name,
                      type(e).__name__, exc_info=e)
            return 1
    except (AgentError, ValueError) as e:
        log.error("%s", e)
        return 1
    except Exception:
        log.exception("the controller stopped on an unexpected error")
        return 1
    return 130 if agent.interrupted else 0


if __name__ == "__main__":
    sys.exit(main())
