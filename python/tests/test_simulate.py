"""slidewire.simulate: the paper's laws as the CLI runs them, and laws written in Python.

Run by the suite (tests/python_package.rs) with SLIDEWIRE_BIN and PD_GRAVITY_BIN pointing at
the workspace's `slidewire` and `pd-gravity` binaries; `pytest python/tests` alone skips the
comparisons with them.
"""

import json
import os
import subprocess

import numpy as np
import pytest

import slidewire
from laws import Counting, PdGravity


def cli(env_var, *args, tmp_path):
    binary = os.environ.get(env_var)
    if not binary:
        pytest.skip(f"{env_var} is not set (the suite sets it)")
    out = tmp_path / "report.json"
    subprocess.run([binary, *args, "--json", str(out)], check=True, capture_output=True)
    return json.loads(out.read_text())


def test_the_six_laws_are_there():
    names = [n for n, _ in slidewire.laws()]
    assert names == ["nfsmc", "anfsmc", "anfsmc-as", "sfsmc", "anftsmc", "fntsmc"]


@pytest.mark.parametrize(
    "law,saturation", [("anfsmc-as", 50.0), ("anftsmc", None), ("nfsmc", None)]
)
def test_a_paper_law_gives_the_clis_report_to_the_bit(law, saturation, tmp_path):
    args = ["simulate", "-c", law, "--duration", "3"]
    if saturation is not None:
        args += ["--saturation", str(saturation)]
    document = cli("SLIDEWIRE_BIN", *args, tmp_path=tmp_path)
    run = slidewire.simulate(law, duration=3.0, saturation=saturation)
    assert run.report == document["runs"][0]  # floats compared exactly: the same cores, bits
    assert run.document == document


def test_the_json_file_is_the_clis_byte_for_byte(tmp_path):
    binary = os.environ.get("SLIDEWIRE_BIN")
    if not binary:
        pytest.skip("SLIDEWIRE_BIN is not set (the suite sets it)")
    theirs, ours = tmp_path / "cli.json", tmp_path / "py.json"
    subprocess.run([binary, "simulate", "-c", "anfsmc-as", "--saturation", "50", "--duration",
                    "2", "--json", str(theirs)], check=True, capture_output=True)
    slidewire.simulate("anfsmc-as", saturation=50.0, duration=2.0, json=ours)
    assert ours.read_bytes() == theirs.read_bytes()


def test_the_arrays_are_the_run_sample_by_sample():
    run = slidewire.simulate("anfsmc-as", duration=2.0, saturation=50.0)
    assert run.samples == 2000 == run.report["samples"]
    assert run.q.shape == (2000, 2) and run.b_hat.shape == (2000, 3) and run.zeta.shape == (2000, 2)
    np.testing.assert_array_equal(run.t, np.arange(2000) * 1e-3)
    np.testing.assert_array_equal(run.e, run.q - run.q_d)
    # The applied torque is sat(τ_cmd) of eq. (3), and the actuator's peak is the report's.
    np.testing.assert_array_equal(run.tau, np.clip(run.tau_cmd, -50.0, 50.0))
    assert list(np.abs(run.tau).max(axis=0)) == run.report["max_abs_tau"]
    assert list(run.b_hat[-1]) == run.report["final_b_hat"]
    assert run.safe_torque.sum() == 0
    # No adaptive estimates or compensator for a law without them.
    plain = slidewire.simulate("sfsmc", duration=0.5)
    assert plain.b_hat is None and plain.zeta is None and plain.signals == {}


def test_a_python_law_tracks_and_records_its_signals():
    run = slidewire.simulate(PdGravity())
    assert run.report["controller"] == "py-pd-gravity" and run.samples == 10000
    assert max(run.report["max_abs_e_after_1s"]) < 0.05, run.report
    assert set(run.signals) == {"gravity_1", "gravity_2"}
    assert run.signals["gravity_2"].shape == (10000,)
    # Deterministic: the same law twice is the same run, bit for bit.
    again = slidewire.simulate(PdGravity())
    np.testing.assert_array_equal(run.q, again.q)
    assert run.report == again.report


def test_a_python_law_equals_the_same_law_in_rust(tmp_path):
    # examples/pd-gravity's law in Rust against PdGravity: the same loop around both; the
    # only difference is the cosine (libm in Rust, the C library in Python), a few ulps.
    rust = cli("PD_GRAVITY_BIN", "simulate", "-c", "pd-gravity", tmp_path=tmp_path)["runs"][0]
    py = slidewire.simulate(PdGravity()).report
    for key in ("iae", "eci", "aice", "max_abs_tau"):
        np.testing.assert_allclose(py[key], rust[key], rtol=1e-9, err_msg=key)


def test_reset_comes_first_and_t_is_k_times_the_period():
    law = Counting()
    run = slidewire.simulate(law, duration=0.25)
    assert law.resets == 1
    assert law.times == list(run.t)
    assert law.times[:3] == [0.0, 0.001, 0.002]


def test_a_delayed_command_holds_the_safe_torque_then_the_old_one():
    run = slidewire.simulate("anfsmc", duration=1.0, delay_samples=5)
    assert run.report["delay_samples"] == 5
    assert run.safe_torque[:5].all() and not run.safe_torque[5:].any()
    np.testing.assert_array_equal(run.tau_cmd[5:], run.u[:-5])


class Raises:
    def step(self, t, *state):
        if t >= 0.5:
            raise ZeroDivisionError("the law's own bug")
        return (0.0, 0.0)


def test_an_exception_in_step_stops_the_run_and_is_raised():
    with pytest.raises(ZeroDivisionError, match="the law's own bug"):
        slidewire.simulate(Raises())


class WrongShape:
    def step(self, *args):
        return 3.0


class TooManySignals:
    signal_names = ["a"]

    def step(self, *args):
        return (0.0, 0.0), [1.0, 2.0]


class Named:
    name = "anfsmc"

    def step(self, *args):
        return (0.0, 0.0)


def test_bad_laws_and_arguments_say_what_to_fix():
    with pytest.raises(TypeError, match=r"give the torque as two numbers"):
        slidewire.simulate(WrongShape())
    with pytest.raises(ValueError, match="2 signals, signal_names has 1"):
        slidewire.simulate(TooManySignals())
    with pytest.raises(ValueError, match="built-in law's name"):
        slidewire.simulate(Named())
    # Signal names as the agent and the recording check them (a repeated one lost a column).
    for names in (["a", "a"], ["a b"], ["x" * 33]):
        law = TooManySignals()
        law.signal_names = names
        with pytest.raises(ValueError, match="distinct names"):
            slidewire.simulate(law)
    with pytest.raises(ValueError, match="unknown controller `nope`"):
        slidewire.simulate("nope")
    with pytest.raises(TypeError, match="an object with"):
        slidewire.simulate(42)
    with pytest.raises(ValueError, match="no-such.toml"):
        slidewire.simulate("anfsmc", scenario="no-such.toml")
