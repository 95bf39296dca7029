"""slidewire from Python: the paper's sliding-mode laws, and your own, on the 2-link arm.

    import slidewire

    run = slidewire.simulate("anfsmc-as", saturation=50.0)
    print(run.report["iae"], run.e[-1])

    class Pd:
        name = "my-pd"
        def step(self, t, q, qdot, q_d, qd_dot, qd_ddot):
            return (-400 * (q[0] - q_d[0]) - 40 * (qdot[0] - qd_dot[0]),
                    -400 * (q[1] - q_d[1]) - 40 * (qdot[1] - qd_dot[1]))

    mine = slidewire.simulate(Pd())

The loop, the arm, the references and the metrics are slidewire's Rust cores (the extension
``slidewire._core``), the same code ``slidewire simulate`` runs: a paper law simulated here gives
the CLI's numbers to the bit.
"""

from __future__ import annotations

from dataclasses import dataclass, field
import json as _json
import os
from typing import Any, Protocol, Sequence, runtime_checkable

import numpy as np

from . import _core

__version__: str = _core.__version__

__all__ = ["Law", "Run", "laws", "scenario", "simulate", "sweep", "__version__"]


@runtime_checkable
class Law(Protocol):
    """What ``simulate`` accepts besides a built-in law's name.

    ``step`` is called once per control period ``T`` with ``t = k·T`` and pairs of floats (joint
    1, joint 2): the measured ``q``, ``q̇`` and the reference ``q_d``, ``q̇_d``, ``q̈_d``. It returns
    the torque command ``(τ1, τ2)`` in N·m (before the actuator's saturation), or
    ``((τ1, τ2), [v1, v2, ...])`` with one value per name of ``signal_names`` (at most 8), which
    the run then records. Optional attributes: ``name`` (default: the class name, lower case),
    ``signal_names`` and ``reset()``, called before the run starts. ``step`` should depend only
    on its arguments and the object's own state, so a run repeated is the same run.
    """

    def step(
        self,
        t: float,
        q: tuple[float, float],
        qdot: tuple[float, float],
        q_d: tuple[float, float],
        qd_dot: tuple[float, float],
        qd_ddot: tuple[float, float],
    ) -> Any: ...


@dataclass(frozen=True)
class Run:
    """One simulated run: every sample as numpy arrays (one row per sample ``k``), its
    ``report`` (the entry ``runs[0]``) and the whole ``document``, which is what
    ``slidewire simulate --json`` writes (schema ``slidewire.report/2``, docs/json-reports.md).

    Arrays of two columns hold joints 1 and 2. ``u`` is what the law computed, ``tau_cmd`` what
    the actuator held over the period (``u`` of an older sample when the command is delayed, or
    the safe torque while ``safe_torque`` is 1) and ``tau`` the applied ``sat(tau_cmd)``.
    ``b_hat`` (adaptive laws), ``zeta``, ``tau_sa`` and ``delta_u`` (ANFSMC-AS) are ``None`` for
    the laws without them; ``signals`` maps a law's own signal names to their columns.
    """

    t: np.ndarray
    q: np.ndarray
    qdot: np.ndarray
    q_d: np.ndarray
    qd_dot: np.ndarray
    qd_ddot: np.ndarray
    e: np.ndarray
    edot: np.ndarray
    s: np.ndarray
    eta: np.ndarray
    u: np.ndarray
    tau_cmd: np.ndarray
    tau: np.ndarray
    safe_torque: np.ndarray
    report: dict[str, Any]
    document: dict[str, Any]
    b_hat: np.ndarray | None = None
    zeta: np.ndarray | None = None
    tau_sa: np.ndarray | None = None
    delta_u: np.ndarray | None = None
    signals: dict[str, np.ndarray] = field(default_factory=dict)

    @property
    def samples(self) -> int:
        """The number of samples run."""
        return len(self.t)


def laws() -> list[tuple[str, str]]:
    """``(name, summary)`` of every built-in law (``slidewire laws``)."""
    return _core.laws()


def scenario(
    *,
    duration: float | None = None,
    path: str | os.PathLike[str] | None = None,
) -> dict[str, Any]:
    """The scenario ``simulate`` runs with the same ``duration`` and scenario file ``path``: the
    paper's Section 4 by default (``slidewire scenario`` prints it as TOML). Its ``nominal``
    entry is the model a law may use (``M0``, ``C0``, ``G0``: masses, inertias, lengths)."""
    text = _core.scenario(duration=duration, scenario=None if path is None else os.fspath(path))
    return _json.loads(text)


def _column(raw: bytes, width: int) -> np.ndarray:
    a = np.frombuffer(raw, dtype="<f8").copy()
    return a if width == 1 else a.reshape(-1, width)


def simulate(
    law: str | Law,
    *,
    duration: float | None = None,
    saturation: float | None = None,
    delay_samples: int = 0,
    scenario: str | os.PathLike[str] | None = None,
    params: str | os.PathLike[str] | None = None,
    json: str | os.PathLike[str] | None = None,
    rrd: str | os.PathLike[str] | None = None,
) -> Run:
    """Runs ``law`` offline on the paper's scenario (Section 4), or on ``scenario`` (a TOML
    file, as ``slidewire scenario`` writes), as ``slidewire simulate`` does.

    ``law``: a built-in law's name (``laws()``) or a Python object with ``step`` (``Law``).
    ``duration``: seconds, over the scenario's. ``saturation``: the actuator limit in N·m
    (eq. 3) over the scenario's (``None``: the scenario's, ideal by default). ``delay_samples``:
    the command reaches the actuator that many control periods late. ``params``: a ``--params``
    TOML file of the built-in laws' parameters (Tables 1–2 by default). ``json``: also write
    the report to this file, byte for byte as ``slidewire simulate --json`` does. ``rrd``: also
    write a Rerun recording of the run, as ``slidewire simulate --rrd`` does (the dashboard's
    entities; open it with ``rerun FILE``).

    Raises ``ValueError`` for bad arguments or files, and whatever the law's ``step`` raised (the
    run stops at that sample).
    """
    columns, report, signal_names = _core.simulate(
        law,
        duration=duration,
        saturation=saturation,
        delay_samples=delay_samples,
        scenario=None if scenario is None else os.fspath(scenario),
        params=None if params is None else os.fspath(params),
        json=None if json is None else os.fspath(json),
        rrd=None if rrd is None else os.fspath(rrd),
    )
    arrays = {name: _column(raw, width) for name, (raw, width) in columns.items()}
    own = arrays.pop("signals", None)
    if own is not None:
        own = own.reshape(len(arrays["t"]), len(signal_names))
    signals = {} if own is None else {n: own[:, i].copy() for i, n in enumerate(signal_names)}
    document = _json.loads(report)
    return Run(report=document["runs"][0], document=document, signals=signals, **arrays)


def sweep(
    controllers: Sequence[str | Law] | None = None,
    *,
    delays: str = "0,1,2,5,10,20ms",
    jitters: str = "0",
    losses: str = "0",
    misses: str = "0",
    seeds: int = 4,
    jitter_at: str = "1ms",
    margins: bool = True,
    delay_trace: str | os.PathLike[str] | None = None,
    duration: float | None = None,
    scenario: str | os.PathLike[str] | None = None,
    params: str | os.PathLike[str] | None = None,
    json: str | os.PathLike[str] | None = None,
) -> dict[str, Any]:
    """The robustness sweep of ``slidewire sweep`` (README, "Robustness"), with its options:
    every controller (built-in names or ``Law`` objects; default: the six) in lockstep with the
    command delayed, jittered, lost or missed, each cell judged by the bounded-tracking
    criterion, and, with ``margins``, each controller's delay margin, jitter margin and miss
    tolerance by bisection. The lists take the CLI's syntax (``"0,1,2,5,10,20ms"``: samples, or
    times with a unit). A Python law runs as its own ``copy.deepcopy`` in every cell.

    Returns the report ``slidewire sweep --json`` writes (and writes it to ``json``): one
    ``runs`` entry per grid cell (its ``cell`` has the verdict), the margins under
    ``sweep.margins``.
    """
    text = _core.sweep(
        None if controllers is None else list(controllers),
        delays=delays,
        jitters=jitters,
        losses=losses,
        misses=misses,
        seeds=seeds,
        jitter_at=jitter_at,
        margins=margins,
        delay_trace=None if delay_trace is None else os.fspath(delay_trace),
        duration=duration,
        scenario=None if scenario is None else os.fspath(scenario),
        params=None if params is None else os.fspath(params),
        json=None if json is None else os.fspath(json),
    )
    return _json.loads(text)
