"""slidewire.controller: the Python controller agent.

The receive path (:class:`Responder`) is fed encoded states and its output decoded, as the Rust
agent's responder is tested (controller/src/agent/respond.rs); then the agent answers a real
`slidewire plant` over Zenoh (SLIDEWIRE_BIN, set by tests/python_package.rs) and its lockstep
run is `slidewire.simulate` of the same law to the bit, plain and authenticated, and as a hot
standby it takes over from a Rust controller that dies.
"""

import csv
import os
import socket
import subprocess
import sys
import threading
import time

import numpy as np
import pytest

import slidewire
from slidewire import _core, wire
from slidewire.controller import ControllerAgent, Responder, load_law
from laws import Counting, PdGravity

HERE = os.path.dirname(os.path.abspath(__file__))
RUN, ME, OTHER = 0x5EED, 0xAAAA, 0xBBBB
KEY = bytes(range(32))


def run_info(run_id=RUN, duration_s=2.0, mode="Lockstep"):
    return wire.encode("RunInfo", {
        "protocol_version": wire.PROTOCOL_VERSION, "robot": "arm1", "agent": "Plant",
        "run_id": run_id, "instance_id": run_id, "controller": None, "parameters_toml": "",
        "started_time_ns": 1, "software_version": "test",
        "scenario": {
            "duration_s": duration_s, "control_period_s": 1e-3, "substeps": 10,
            "torque_limit_nm": None, "q0_rad": [0.0, 0.0], "qdot0_rad_s": [0.0, 0.0],
            "mode": mode, "details_json": "{}", "scenario_toml": ""},
    })


def state(k, q=(0.1, 0.2), qdot=(0.0, 0.0), bound=0, run_id=RUN, sent=1000):
    return wire.encode("StateSample", {
        "robot": "arm1", "run_id": run_id, "k": k, "t_s": k * 1e-3, "q_rad": list(q),
        "qdot_rad_s": list(qdot), "tau_applied_prev_nm": [0.0, 0.0], "bound_controller": bound,
        "send_time_ns": sent + k})


class Echo:
    """τ = (k, q1): says which state it was stepped with."""

    name = "echo"

    def __init__(self):
        self.steps = 0

    def reset(self):
        self.steps = 0

    def step(self, t, q, qdot, q_d, qd_dot, qd_ddot):
        self.steps += 1
        return (round(t * 1e3), q[0])


def responder(law=None, key=None, **kw):
    keys = dict(_core.keys("slidewire", "arm1", ME))
    return Responder(law or Echo(), robot="arm1", controller_id=ME, keys=keys, key=key,
                     plan=_core.RunPlan(run_info(), "arm1"), clock=lambda: 42, **kw)


def commands(out):
    return [wire.decode(o.payload, expected="Command")[1] for o in out if o.key == "cmd"]


def test_a_state_is_answered_with_the_laws_torque_and_telemetry():
    r = responder()
    out = r.on_state(state(0), None, 500)
    (cmd,) = commands(out)
    assert cmd == {"robot": "arm1", "run_id": RUN, "controller_id": ME, "k": 0,
                   "computed_from_k": 0, "torque_nm": [0.0, 0.1], "state_send_time_ns": 1000,
                   "recv_time_ns": 500, "send_time_ns": 42}
    (t,) = [wire.decode(o.payload, expected="ControllerTelemetry")[1] for o in out
            if o.key == "controller_telemetry"]
    q_d, _, _ = r.plan.reference(0.0)
    assert t["k"] == 0 and t["tau_cmd_nm"] == [0.0, 0.1] and t["q_ref_rad"] == list(q_d)
    assert t["e_rad"] == [0.1 - q_d[0], 0.2 - q_d[1]]
    assert all(o.attachment is None for o in out)


def test_the_reference_is_the_scenarios():
    plan = _core.RunPlan(run_info(), "arm1")
    assert plan.samples == 2000 and plan.period_s == 1e-3 and plan.mode == "lockstep"
    run = slidewire.simulate(Counting(), duration=0.01)
    for k in range(10):
        q_d, qd_dot, qd_ddot = plan.reference(k * 1e-3)
        assert list(q_d) == list(run.q_d[k]) and list(qd_ddot) == list(run.qd_ddot[k])


def test_a_republished_state_is_answered_again_without_stepping_the_law():
    law = Echo()
    r = responder(law)
    r.on_state(state(0), None, 500)
    again = commands(r.on_state(state(0, sent=7000), None, 900))
    assert law.steps == 1 and r.counts.states_repeated == 1
    assert again[0]["torque_nm"] == [0.0, 0.1]
    assert again[0]["state_send_time_ns"] == 7000 and again[0]["recv_time_ns"] == 900


def test_a_second_source_an_older_state_and_a_jump_are_refused_and_the_run_goes_on():
    law = Echo()
    r = responder(law)
    r.on_state(state(0), None, 0)
    r.on_state(state(1), None, 1_000_000)
    assert commands(r.on_state(state(1, q=(0.1000001, 0.2)), None, 1_000_000)) == []
    assert r.counts.states_second_source == 1
    assert commands(r.on_state(state(0), None, 2_000_000)) == []  # older than the last answered
    # 10⁸ samples ahead, a millisecond later: a forgery, not loss.
    assert commands(r.on_state(state(10**8 - 1, run_id=RUN), None, 3_000_000)) == []
    assert r.counts.states_jumping_ahead == 1
    (cmd,) = commands(r.on_state(state(2), None, 3_000_000))
    assert cmd["k"] == 2 and law.steps == 3
    assert r.counts.states_rejected == 3


def test_implausible_states_and_impossible_motion_never_reach_the_law():
    law = Echo()
    r = responder(law)
    r.on_state(state(0), None, 0)
    assert commands(r.on_state(state(1, q=(float("nan"), 0.2)), None, 10**6)) == []
    assert commands(r.on_state(state(1, q=(5.0, 0.2)), None, 10**6)) == []  # 4.9 rad in 1 ms
    assert r.counts.states_impossible_motion == 1
    assert commands(r.on_state(b"SW\x04\x01garbage", None, 10**6)) == []
    assert commands(r.on_state(state(1, run_id=RUN) + b"\0", None, 10**6)) == []
    assert law.steps == 1 and r.counts.states_rejected == 4
    assert commands(r.on_state(state(1), None, 10**6))[0]["k"] == 1


def test_with_a_key_only_tagged_states_are_answered_and_every_message_is_tagged():
    r = responder(key=KEY)
    keys = r.keys
    assert commands(r.on_state(state(0), None, 0)) == []
    assert commands(r.on_state(state(0), wire.auth_tag(KEY, keys["cmd"], state(0)), 0)) == []
    assert r.counts.states_unauthenticated == 2
    out = r.on_state(state(0), wire.auth_tag(KEY, keys["state"], state(0)), 0)
    assert [o.key for o in out] == ["cmd", "controller_telemetry"]
    for o in out:
        assert wire.auth_verify(KEY, keys[o.key], o.payload, o.attachment)


def test_a_new_run_waits_for_the_plant_and_starts_the_law_afresh():
    law = Echo()
    r = responder(law)
    r.on_state(state(0), None, 0)
    r.on_state(state(1), None, 10**6)
    new = 0x1234
    assert commands(r.on_state(state(0, run_id=new), None, 2 * 10**6)) == []
    assert r.pending_run == new
    out = commands(r.start_run(_core.RunPlan(run_info(run_id=new), "arm1")))
    assert [c["run_id"] for c in out] == [new] and out[0]["k"] == 0
    assert law.steps == 1 and r.counts.runs == 2  # reset, then stepped with the new run's k = 0
    r.refuse_pending(0x999)  # nothing waits for it: nothing changes
    assert r.counts.states_rejected == 0


def test_a_standby_shadows_then_takes_over_when_the_plant_releases_the_active_controller():
    law = Echo()
    r = responder(law, standby=True)
    assert commands(r.on_state(state(0, bound=OTHER), None, 0)) == []
    assert commands(r.on_state(state(1, bound=OTHER), None, 10**6)) == []
    assert law.steps == 2 and r.counts.shadow_steps == 2
    (cmd,) = commands(r.on_state(state(2, bound=0), None, 2 * 10**6))
    assert cmd["k"] == 2 and r.counts.takeovers == 1 and r.role == "active"


def test_a_standby_takes_over_at_once_when_the_active_controllers_token_vanishes():
    r = responder(standby=True)
    r.on_state(state(0, bound=OTHER), None, 0)
    assert commands(r.bound_controller_left(0x777)) == []  # not the one it follows
    (cmd,) = commands(r.bound_controller_left(OTHER))
    assert cmd["k"] == 0 and cmd["torque_nm"] == [0.0, 0.1] and r.counts.takeovers == 1


def test_a_standby_started_alone_takes_over_after_takeover_after_states():
    r = responder(standby=True, takeover_after=3)
    assert commands(r.on_state(state(0), None, 0)) == []
    assert commands(r.on_state(state(1), None, 10**6)) == []
    assert [c["k"] for c in commands(r.on_state(state(2), None, 2 * 10**6))] == [2]


def test_an_active_controller_stands_down_when_the_plant_binds_another():
    r = responder()
    assert len(commands(r.on_state(state(0), None, 0))) == 1
    assert commands(r.on_state(state(1, bound=OTHER), None, 10**6)) == []
    assert r.counts.stand_downs == 1


def test_states_waiting_for_a_run_that_never_starts_are_refused_not_forgotten():
    r = responder()
    r.on_state(state(0), None, 0)
    r.on_state(state(0, run_id=0x111), None, 1)
    r.on_state(state(1, run_id=0x111), None, 2)
    assert r.counts.states_rejected == 0 and r.pending_run == 0x111
    r.on_state(state(0, run_id=0x222), None, 3)
    assert r.counts.states_rejected == 2 and r.pending_run == 0x222
    assert commands(r.start_run(_core.RunPlan(run_info(run_id=0x333), "arm1"))) == []
    assert r.counts.states_rejected == 3 and r.pending_run is None


class Signals:
    name = "signals"
    signal_names = ["gain", "ratio"]

    def __init__(self, values):
        self.values = values

    def step(self, t, q, qdot, q_d, qd_dot, qd_ddot):
        return (0.0, 0.0), self.values


def test_a_laws_signals_are_checked_as_the_dashboard_checks_them():
    out = responder(Signals([1.0, 2.0])).on_state(state(0), None, 0)
    (t,) = [wire.decode(o.payload)[1] for o in out if o.key == "controller_telemetry"]
    assert t["signals"] == [{"name": "gain", "value": 1.0}, {"name": "ratio", "value": 2.0}]
    # A non-finite value: the command goes out, the telemetry (which would be refused) does not.
    r = responder(Signals([1.0, float("nan")]))
    assert [o.key for o in r.on_state(state(0), None, 0)] == ["cmd"]
    assert r.counts.telemetry_suppressed == 1
    for names in (["a b"], ["x" * 33], ["same", "same"], [""]):
        law = Signals([0.0] * len(names))
        law.signal_names = names
        with pytest.raises(Exception, match="signal_names"):
            responder(law)


def test_a_laws_name_is_one_the_plant_believes_and_not_one_of_ours():
    for name in ("PD gravity", "pd.v2", "", "x" * 33):
        law = Signals([0.0, 0.0])
        law.name = name
        with pytest.raises(Exception, match="the law's name"):
            responder(law)
    law = Signals([0.0, 0.0])
    law.name = "anfsmc"
    with pytest.raises(Exception, match="one of slidewire's own laws"):
        responder(law)
    law = Signals([0.0])
    law.signal_names = "gain"
    with pytest.raises(Exception, match="give a list of names"):
        responder(law)


class Publisher:
    """A zenoh publisher stand-in that fails when told to."""

    def __init__(self, fails=False):
        self.fails, self.put_count = fails, 0

    def put(self, payload, attachment=None):
        if self.fails:
            raise RuntimeError("refused")
        self.put_count += 1


def test_the_last_k_of_each_stream_is_the_last_one_published():
    agent = ControllerAgent(Signals([1.0, 2.0]))
    agent.responder = responder(Signals([1.0, 2.0]))
    agent._cmd_pub, agent._telemetry_pub = Publisher(fails=True), Publisher(fails=True)
    agent._publish(agent.responder.on_state(state(0), None, 0))
    c = agent.responder.counts
    # Nothing went out: nothing is reported as the last sent.
    assert (c.last_command_k, c.last_telemetry_k) == (None, None)
    assert (c.publish_failures, c.telemetry_failed, c.telemetry_suppressed) == (1, 1, 0)
    agent._cmd_pub, agent._telemetry_pub = Publisher(), Publisher()
    agent._publish(agent.responder.on_state(state(1), None, 0))
    assert (c.last_command_k, c.last_telemetry_k) == (1, 1)
    assert (c.commands_sent, c.telemetry_sent) == (1, 1)


def test_a_scenario_the_agent_cannot_serve_is_told_apart_from_an_implausible_description():
    info = wire.decode(run_info())[1]
    info["scenario"]["scenario_toml"] = "not = [a scenario"
    with pytest.raises(_core.UnservableScenario, match="cannot be served"):
        _core.RunPlan(wire.encode("RunInfo", info), "arm1")
    with pytest.raises(ValueError, match="implausible") as caught:
        _core.RunPlan(run_info(run_id=0), "arm1")
    assert not isinstance(caught.value, _core.UnservableScenario)
    with pytest.raises(ValueError, match="robot"):
        _core.RunPlan(run_info(), "arm2")


def test_a_law_is_loaded_from_module_colon_name():
    sys.path.insert(0, HERE)
    assert isinstance(load_law("laws:PdGravity"), PdGravity)
    with pytest.raises(Exception, match="MODULE:NAME"):
        load_law("laws.PdGravity")
    with pytest.raises(Exception, match="has no Nope"):
        load_law("laws:Nope")


# --- on the real wire, against the Rust plant --------------------------------------------------


def slidewire_bin():
    binary = os.environ.get("SLIDEWIRE_BIN")
    if not binary:
        pytest.skip("SLIDEWIRE_BIN is not set (the suite sets it)")
    pytest.importorskip("zenoh", reason="eclipse-zenoh is not installed (pip install './python[agent]')")
    return binary


def free_port():
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


def read_trace(path):
    with open(path) as f:
        rows = list(csv.DictReader(f))
    col = lambda *names: np.array([[float(r[n]) for n in names] for r in rows])  # noqa: E731
    return {"k": [int(r["k"]) for r in rows], "q": col("q1_rad", "q2_rad"),
            "tau_cmd": col("tau_cmd1_nm", "tau_cmd2_nm"),
            "from": [r["command_from_controller"] for r in rows]}


def plant(binary, port, tmp_path, *extra, duration=2.0):
    trace, report = tmp_path / "trace.csv", tmp_path / "plant.json"
    proc = subprocess.Popen(
        [binary, "plant", "--listen", f"tcp/127.0.0.1:{port}", "--duration", str(duration),
         "--lockstep-timeout", "10s", "--wait-for-controller", "60s", "--trace", str(trace),
         "--json", str(report), *extra],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    return proc, trace, report


def python_agent(port, *extra):
    return subprocess.Popen(
        [sys.executable, "-m", "slidewire.controller", "--law", "laws:PdGravity", "--connect",
         f"tcp/127.0.0.1:{port}", *extra],
        cwd=HERE, stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)


def finish(proc, name, timeout=180):
    try:
        out, _ = proc.communicate(timeout=timeout)
    except subprocess.TimeoutExpired:
        proc.kill()
        out, _ = proc.communicate()
        pytest.fail(f"{name} did not end within {timeout} s:\n{out}")
    assert proc.returncode == 0, f"{name} exited {proc.returncode}:\n{out}"
    return out


def assert_the_offline_run(trace, report, duration):
    import json

    offline = slidewire.simulate(PdGravity(), duration=duration)
    t = read_trace(trace)
    assert t["k"] == list(range(offline.samples))
    # Bit for bit: the same law, the same arm, the same reference, over the wire.
    assert np.array_equal(t["tau_cmd"], offline.tau_cmd)
    assert np.array_equal(t["q"], offline.q)
    doc = json.loads(report.read_text())
    net = doc["network"]
    assert net["timeouts"] == 0 and net["safe_torque_periods"] == 0 and net["commands_missed"] == 0
    assert sum(net["rejected"].values()) == 0
    for metric in ("iae", "eci", "aice", "max_abs_tau"):
        assert doc["runs"][0][metric] == offline.report[metric], metric
    assert doc["runs"][0]["controller"] == "py-pd-gravity"
    return doc


def test_in_lockstep_the_python_agent_is_the_offline_run_to_the_bit(tmp_path):
    binary = slidewire_bin()
    port = free_port()
    p, trace, report = plant(binary, port, tmp_path)
    c = python_agent(port)
    log = finish(c, "the Python agent")
    finish(p, "the plant")
    doc = assert_the_offline_run(trace, report, 2.0)
    assert doc["network"]["controller_bindings"] == 1
    assert "controller done: 2000 steps, 2000 commands sent, 0 states rejected, 0 missed" in log


def test_authenticated_both_ways_with_the_rust_plant(tmp_path):
    binary = slidewire_bin()
    key = tmp_path / "arm1.key"
    key.write_text("# test key\n" + KEY.hex() + "\n")
    key.chmod(0o600)
    port = free_port()
    p, trace, report = plant(binary, port, tmp_path, "--auth-key", str(key), duration=1.0)
    c = python_agent(port, "--auth-key", str(key))
    finish(c, "the Python agent")
    finish(p, "the plant")
    assert_the_offline_run(trace, report, 1.0)


def test_a_python_standby_takes_over_from_a_rust_controller_that_dies(tmp_path):
    # Real time: the run lasts its 10 s whenever the standby joins. The standby takes over only
    # when the plant releases the controller it followed or that one's token vanishes (never
    # for "nobody bound for a while": --takeover-after is out of reach).
    binary = slidewire_bin()
    port = free_port()
    trace, report = tmp_path / "trace.csv", tmp_path / "plant.json"
    p = subprocess.Popen(
        [binary, "plant", "--realtime", "--listen", f"tcp/127.0.0.1:{port}", "--duration", "10",
         "--wait-for-controller", "60s", "--trace", str(trace), "--json", str(report)],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    rust = subprocess.Popen(
        [binary, "controller", "-c", "anfsmc", "--connect", f"tcp/127.0.0.1:{port}"],
        stdout=subprocess.PIPE, stderr=subprocess.STDOUT, text=True)
    agent = ControllerAgent(PdGravity(), connect=(f"tcp/127.0.0.1:{port}",), standby=True,
                            takeover_after=100_000)
    result = {}
    thread = threading.Thread(target=lambda: result.update(agent.run()), daemon=True)
    thread.start()
    # Wait (bounded) until the standby follows the Rust controller, then kill that one.
    deadline = time.monotonic() + 60
    while not (agent.responder and agent.responder.followed and
               agent.responder.counts.shadow_steps >= 200):
        assert thread.is_alive(), f"the standby ended early: {result}"
        assert time.monotonic() < deadline, "the standby never followed the Rust controller"
        time.sleep(0.01)
    rust.kill()
    rust.communicate()
    thread.join(timeout=120)
    assert not thread.is_alive(), "the Python agent did not end with the plant's run"
    finish(p, "the plant")
    assert result["takeovers"] == 1 and result["commands_sent"] > 0, result
    t = read_trace(trace)
    ours = result["controller_id"]
    assert t["from"][-1] == ours, "the run ends on the Python controller's commands"
    assert ours not in t["from"][:100], "it began on the Rust controller's"
